//! [`ControllerOutput`]: what every controller of this crate hands the joint-level PD, the
//! whole-body controller and the seated bimanual one alike.

use locoman_model::spatial::Vec3;

/// A controller's output for the joint-level PD (actuated joints, model order): a target for
/// every joint.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ControllerOutput {
    /// Position targets, rad.
    pub q_des: Vec<f64>,
    /// Velocity targets, rad/s.
    pub dq_des: Vec<f64>,
    /// Feed-forward torques, N·m.
    pub tau_ff: Vec<f64>,
    /// Contact forces of the stance feet (world frame, N), in FR, FL, RR, RL order; empty for a
    /// controller without a contact QP (the seated one).
    pub contact_forces: Vec<Vec3>,
    /// The generalized acceleration the torques realise (base in the base frame); empty for a
    /// controller that does not solve for it (the seated one).
    pub ddq: Vec<f64>,
}
