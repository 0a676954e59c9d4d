//! Tunable parts of the controller: the QP solver, friction, force bounds, QP weights,
//! acceleration clips and the actuators' armature.

/// Which QP solver the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpSolver {
    /// The dense Goldfarb–Idnani solver (allocation-free; the default).
    #[default]
    GoldfarbIdnani,
    /// clarabel (feature `clarabel`; allocates; for benchmarks).
    #[cfg(feature = "clarabel")]
    Clarabel,
}

/// Tunable parts of the controller (defaults from docs/reference-notes.md §3).
#[derive(Debug, Clone, PartialEq)]
pub struct WbcConfig {
    /// The QP solver.
    pub qp_solver: QpSolver,
    /// Friction coefficient of the pyramids.
    pub friction: f64,
    /// Normal force bounds per stance foot, N.
    pub normal_force: (f64, f64),
    /// QP weights on the base-acceleration relaxation `[lin x, y, z, ang x, y, z]`.
    pub base_weights: [f64; 6],
    /// QP weight on the contact forces.
    pub force_weight: f64,
    /// Base acceleration clip (body frame, `[lin; ang]`), lower and upper.
    pub base_acc_limits: ([f64; 6], [f64; 6]),
    /// Joint acceleration clip, rad/s².
    pub joint_acc_limit: f64,
    /// Reflected rotor inertia per actuated joint (actuated order; empty: none), kg·m², added
    /// to the mass matrix's diagonal (Pinocchio's `armature`): the actuators' inertia, which
    /// the URDF's links do not carry.
    pub joint_armature: Vec<f64>,
}

impl Default for WbcConfig {
    fn default() -> Self {
        Self {
            qp_solver: QpSolver::GoldfarbIdnani,
            friction: 0.6,
            normal_force: (0.0, 400.0),
            base_weights: [20.0, 20.0, 5.0, 1.0, 1.0, 0.2],
            force_weight: 1e-5,
            base_acc_limits: (
                [-5.0, -5.0, -10.0, -10.0, -10.0, -10.0],
                [5.0, 5.0, 30.0, 10.0, 10.0, 10.0],
            ),
            joint_acc_limit: 10.0,
            joint_armature: Vec::new(),
        }
    }
}
