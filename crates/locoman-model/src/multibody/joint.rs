use crate::spatial::{skew, Force, Mat3, Motion, Se3, Vec3};

/// The kind of a joint of the tree, with its axis expressed in the joint frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// 6-DoF free flyer: `q = [x, y, z, qx, qy, qz, qw]` (position in the parent frame, unit
    /// quaternion), `v = [v; ω]` expressed in the joint (body) frame, as Pinocchio's.
    FreeFlyer,
    /// Rotation about a unit `axis`, rad; `bounded` is false for URDF `continuous` joints,
    /// which still take one angle in `q` (unlike Pinocchio's `(cos, sin)` pair).
    Revolute {
        /// Unit axis in the joint frame.
        axis: Vec3,
        /// False for a continuous (unbounded) joint.
        bounded: bool,
    },
    /// Translation along a unit `axis`, m.
    Prismatic {
        /// Unit axis in the joint frame.
        axis: Vec3,
    },
}

impl JointKind {
    /// Number of configuration coordinates.
    #[inline]
    pub fn nq(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 7,
            _ => 1,
        }
    }

    /// Number of velocity coordinates.
    #[inline]
    pub fn nv(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 6,
            _ => 1,
        }
    }

    /// The joint transform `M_J(q)` (from the joint's moving frame to its fixed frame), reading
    /// the joint's own slice of `q`.
    #[inline]
    pub fn transform(&self, q: &[f64]) -> Se3 {
        match *self {
            JointKind::FreeFlyer => Se3::new(
                crate::spatial::quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
                Vec3::new(q[0], q[1], q[2]),
            ),
            JointKind::Revolute { axis, .. } => {
                let (s, c) = q[0].sin_cos();
                let k = skew(&axis);
                Se3::new(Mat3::identity() + k * s + k * k * (1.0 - c), Vec3::zeros())
            }
            JointKind::Prismatic { axis } => Se3::new(Mat3::identity(), axis * q[0]),
        }
    }

    /// `placement · M_J(q)`: the joint's placement in its parent at configuration `q` (reading
    /// the joint's own slice of `q`). Axis-aligned revolute joints take a fast path that touches
    /// only the two columns the rotation changes.
    #[inline]
    pub fn compose(&self, placement: &Se3, q: &[f64]) -> Se3 {
        match *self {
            JointKind::Revolute { axis, .. } => {
                let (s, c) = q[0].sin_cos();
                let r = &placement.rotation;
                let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
                let rotation = if axis == Vec3::x() {
                    Mat3::from_columns(&[c0.into_owned(), c1 * c + c2 * s, c2 * c - c1 * s])
                } else if axis == Vec3::y() {
                    Mat3::from_columns(&[c0 * c - c2 * s, c1.into_owned(), c0 * s + c2 * c])
                } else if axis == Vec3::z() {
                    Mat3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into_owned()])
                } else {
                    let k = skew(&axis);
                    r * (Mat3::identity() + k * s + k * k * (1.0 - c))
                };
                Se3::new(rotation, placement.translation)
            }
            JointKind::Prismatic { axis } => Se3::new(
                placement.rotation,
                placement.translation + placement.rotation * (axis * q[0]),
            ),
            JointKind::FreeFlyer => placement * &self.transform(q),
        }
    }

    /// The joint twist `S(q) v_J` in the joint's moving frame, from its slice of `v`.
    #[inline]
    pub fn motion(&self, v: &[f64]) -> Motion {
        match *self {
            JointKind::FreeFlyer => {
                Motion::new(Vec3::new(v[0], v[1], v[2]), Vec3::new(v[3], v[4], v[5]))
            }
            JointKind::Revolute { axis, .. } => Motion::new(Vec3::zeros(), axis * v[0]),
            JointKind::Prismatic { axis } => Motion::new(axis * v[0], Vec3::zeros()),
        }
    }

    /// Column `k` of the motion subspace `S` (in the joint's moving frame).
    #[inline]
    pub fn subspace_column(&self, k: usize) -> Motion {
        match *self {
            JointKind::FreeFlyer => {
                let mut m = Motion::zero();
                if k < 3 {
                    m.linear[k] = 1.0;
                } else {
                    m.angular[k - 3] = 1.0;
                }
                m
            }
            JointKind::Revolute { axis, .. } => Motion::new(Vec3::zeros(), axis),
            JointKind::Prismatic { axis } => Motion::new(axis, Vec3::zeros()),
        }
    }

    /// Column `k` of the motion subspace expressed in the world, `o_m_i · S_k`, where `o_m_i`
    /// is the joint's world placement (one column of the world joint Jacobian).
    #[inline]
    pub fn world_subspace_column(&self, o_m_i: &Se3, k: usize) -> Motion {
        match *self {
            JointKind::Revolute { axis, .. } => {
                let angular = o_m_i.rotation * axis;
                Motion::new(o_m_i.translation.cross(&angular), angular)
            }
            JointKind::Prismatic { axis } => Motion::new(o_m_i.rotation * axis, Vec3::zeros()),
            JointKind::FreeFlyer => {
                if k < 3 {
                    Motion::new(o_m_i.rotation.column(k).into_owned(), Vec3::zeros())
                } else {
                    let angular = o_m_i.rotation.column(k - 3).into_owned();
                    Motion::new(o_m_i.translation.cross(&angular), angular)
                }
            }
        }
    }

    /// Component `k` of `Sᵀ f`: the generalized force that wrench `f` (in the joint frame)
    /// exerts along the joint's `k`-th velocity coordinate.
    #[inline]
    pub fn project_force(&self, f: &Force, k: usize) -> f64 {
        match *self {
            JointKind::FreeFlyer => {
                if k < 3 {
                    f.linear[k]
                } else {
                    f.angular[k - 3]
                }
            }
            JointKind::Revolute { axis, .. } => axis.dot(&f.angular),
            JointKind::Prismatic { axis } => axis.dot(&f.linear),
        }
    }

    /// Short name for summaries.
    pub fn label(&self) -> &'static str {
        match self {
            JointKind::FreeFlyer => "free-flyer",
            JointKind::Revolute { bounded: true, .. } => "revolute",
            JointKind::Revolute { bounded: false, .. } => "continuous",
            JointKind::Prismatic { .. } => "prismatic",
        }
    }
}

/// Limits of a 1-DoF joint, as read from the URDF `<limit>` element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit, rad or m (`-inf` when unbounded).
    pub lower: f64,
    /// Upper position limit, rad or m (`+inf` when unbounded).
    pub upper: f64,
    /// Effort limit, N·m or N (`+inf` when not given).
    pub effort: f64,
    /// Velocity limit, rad/s or m/s (`+inf` when not given).
    pub velocity: f64,
}

impl JointLimits {
    /// No limits at all.
    pub fn unbounded() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: f64::INFINITY,
            velocity: f64::INFINITY,
        }
    }
}
