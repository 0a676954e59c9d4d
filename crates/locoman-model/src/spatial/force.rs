use super::{Vec3, Vec6};

/// A spatial force (wrench or momentum): `linear` force (N) and `angular` moment (N·m) about the
/// origin of the frame it is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Linear part (force), N.
    pub linear: Vec3,
    /// Angular part (moment about the frame origin), N·m.
    pub angular: Vec3,
}

spatial_vector_ops!(Force);
