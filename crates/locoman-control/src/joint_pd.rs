//! The joint PD side of every controller, for every backend alike: the gain sets of the
//! reference (per mode, per joint), the joint-level command built from controller targets
//! ([`pd_command`]), and the PD stand — the reference standing pose with the feed-forward
//! torques that hold the robot's weight on its four feet ([`stand_command`]), what a run holds
//! while it settles.

use locoman_dynamics::algorithm::{frames, kinematics, rnea};
use locoman_dynamics::{Data, ReferenceFrame};
pub use locoman_model::layout::actuated_roles;
use locoman_model::layout::{ArmJoint, JointRole, RobotLayout};
use locoman_model::Model;
use locoman_robot::{JointCommand, RobotCommand};
use nalgebra::{DMatrix, DVector};

/// Feed-forward joint torques (actuated order) that hold the robot static at `q` with the four
/// feet of its [`RobotLayout`] in contact: `τ = g_j − J_jᵀ f`, with the smallest foot forces `f`
/// that balance the base, `J_bᵀ f = g_b`. A model without a floating base or without feet gets
/// plain gravity compensation, `τ = g_j`.
pub fn standing_feedforward(model: &Model, q: &[f64]) -> Vec<f64> {
    let mut data = Data::new(model);
    let g = rnea::gravity(model, &mut data, q)
        .expect("valid configuration")
        .clone();
    kinematics::forward_kinematics(model, &mut data, q).expect("valid configuration");
    let feet: Vec<usize> = RobotLayout::from_model(model)
        .map(|l| l.feet().to_vec())
        .unwrap_or_default();
    let mut jc = DMatrix::zeros(3 * feet.len(), model.nv);
    let mut jac = DMatrix::zeros(6, model.nv);
    for (k, &f) in feet.iter().enumerate() {
        frames::frame_jacobian(model, &data, f, ReferenceFrame::LocalWorldAligned, &mut jac)
            .expect("frame exists");
        jc.rows_mut(3 * k, 3).copy_from(&jac.rows(0, 3));
    }
    let nb = model.nv - model.actuated_joints().count();
    if nb == 0 || feet.is_empty() {
        return model.actuated_joints().map(|j| g[j.idx_v]).collect();
    }
    let jb = jc.columns(0, nb).transpose();
    let forces = jb
        .clone()
        .svd(true, true)
        .solve(&g.rows(0, nb), 1e-12)
        .unwrap_or_else(|_| DVector::zeros(3 * feet.len()));
    let tau = g - jc.transpose() * forces;
    model.actuated_joints().map(|j| tau[j.idx_v]).collect()
}

/// The joint PD gain sets of the reference (docs/controller.md), per leg
/// `[hip, thigh, calf, arm_1, arm_2, arm_3]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainSet {
    /// Reset / stand-up: legs 200 / 2.
    Reset,
    /// Stance and manipulation modes: legs 60 / 2.
    Manipulation,
    /// Locomotion modes: legs 30 / 1.
    Locomotion,
}

/// `(Kp, Kd)` of an actuated joint with role `role` (from [`RobotLayout::actuated_roles`]) in
/// a gain set: the manipulator joints take `(50, 5, 0.05)` / `(0.1, 0.01, 0.0001)` in every
/// set, every other joint (the legs) the set's leg gains.
pub fn joint_gains(set: GainSet, role: Option<JointRole>) -> (f64, f64) {
    match role {
        Some(JointRole::Arm(_, ArmJoint::First)) => (50.0, 0.1),
        Some(JointRole::Arm(_, ArmJoint::Second)) => (5.0, 0.01),
        Some(JointRole::Arm(_, ArmJoint::Third)) => (0.05, 0.0001),
        Some(JointRole::Leg(..)) | None => match set {
            GainSet::Reset => (200.0, 2.0),
            GainSet::Manipulation => (60.0, 2.0),
            GainSet::Locomotion => (30.0, 1.0),
        },
    }
}

/// The stand command for configuration `q` (targets = its joint angles, the reset gains, the
/// weight-holding feed-forward of [`standing_feedforward`]).
///
/// ```
/// use locoman_control::joint_pd::stand_command;
/// use locoman_model::assets;
///
/// let model = assets::locoman();
/// let q = assets::standing_configuration(&model, 0.28);
/// let cmd = stand_command(&model, &q);
/// assert_eq!(cmd.joints.len(), 18);
/// // Leg motors take the reset gains; the arm servos keep their own.
/// assert_eq!((cmd.joints[0].kp, cmd.joints[0].kd), (200.0, 2.0));
/// assert_eq!(cmd.joints[3].kp, 50.0);
/// ```
pub fn stand_command(model: &Model, q: &[f64]) -> RobotCommand {
    let q_des: Vec<f64> = model.actuated_joints().map(|j| q[j.idx_q]).collect();
    let zeros = vec![0.0; q_des.len()];
    pd_command(
        &actuated_roles(model),
        &q_des,
        &zeros,
        &standing_feedforward(model, q),
        GainSet::Reset,
    )
}

/// Joint-level PD command for desired joint positions (rad), velocities (rad/s) and
/// feed-forward torques (N·m), each in actuated-joint order (e.g. a whole-body controller's
/// output), with the gains of `set` for joints of roles `roles` (actuated order, usually
/// [`RobotLayout::actuated_roles`]); gripper jaws at their closed reset angle.
pub fn pd_command(
    roles: &[Option<JointRole>],
    q_des: &[f64],
    dq_des: &[f64],
    tau_ff: &[f64],
    set: GainSet,
) -> RobotCommand {
    let mut out = RobotCommand {
        joints: Vec::with_capacity(roles.len()),
        gripper_jaws: [0.0; 2],
    };
    pd_command_into(roles, q_des, dq_des, tau_ff, set, &mut out);
    out
}

/// [`pd_command`] into `out`, reusing its joint buffer (no allocation once it has room for
/// every joint): the control loop's form.
pub fn pd_command_into(
    roles: &[Option<JointRole>],
    q_des: &[f64],
    dq_des: &[f64],
    tau_ff: &[f64],
    set: GainSet,
    out: &mut RobotCommand,
) {
    out.joints.clear();
    out.joints.extend(roles.iter().enumerate().map(|(i, role)| {
        let (kp, kd) = joint_gains(set, *role);
        JointCommand {
            q_des: q_des.get(i).copied().unwrap_or(f64::NAN),
            dq_des: dq_des.get(i).copied().unwrap_or(f64::NAN),
            tau_ff: tau_ff.get(i).copied().unwrap_or(f64::NAN),
            kp,
            kd,
        }
    }));
    out.gripper_jaws = [0.02, 0.02];
}

/// Coulomb friction of the leg motors fed forward: each leg joint's `τ_ff` gains
/// `coulomb · tanh(q̇_des / smoothing)`, the friction the joint will meet moving as commanded
/// (smoothed through zero so that a joint held still gets none, and no chatter). The arm servos
/// run their own position loops and get none. Off (`coulomb = 0`) for ideal actuators; on the
/// Go1, the 0.2 N·m of friction its joints are modelled with (docs/experiments.md). It cannot
/// help a joint that sticks at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionCompensation {
    /// Friction torque fed forward at speed, N·m.
    pub coulomb: f64,
    /// Joint speed over which it ramps up through zero, rad/s.
    pub smoothing: f64,
}

impl FrictionCompensation {
    /// No compensation.
    pub const OFF: Self = Self {
        coulomb: 0.0,
        smoothing: 0.05,
    };
    /// For the Go1's motors: 0.2 N·m (their modelled friction), ramping over 0.05 rad/s.
    pub const GO1: Self = Self {
        coulomb: 0.2,
        smoothing: 0.05,
    };

    /// Adds the compensation to the leg joints of `command` (roles in actuated order).
    ///
    /// ```
    /// use locoman_control::joint_pd::{actuated_roles, pd_command, FrictionCompensation, GainSet};
    ///
    /// let model = locoman_model::assets::locoman();
    /// let roles = actuated_roles(&model);
    /// let n = roles.len();
    /// let mut c = pd_command(&roles, &vec![0.0; n], &vec![1.0; n], &vec![0.0; n], GainSet::Manipulation);
    /// FrictionCompensation::GO1.apply(&roles, &mut c);
    /// assert!((c.joints[0].tau_ff - 0.2).abs() < 1e-6); // a leg joint, at speed
    /// assert_eq!(c.joints[3].tau_ff, 0.0); // an arm servo
    /// ```
    pub fn apply(&self, roles: &[Option<JointRole>], command: &mut RobotCommand) {
        if self.coulomb == 0.0 {
            return;
        }
        for (role, j) in roles.iter().zip(command.joints.iter_mut()) {
            if matches!(role, Some(JointRole::Leg(..))) && j.dq_des.is_finite() {
                j.tau_ff += self.coulomb * (j.dq_des / self.smoothing).tanh();
            }
        }
    }
}

/// The stand command at the standing configuration for a base at `base_height` (m): what a run
/// holds while a freshly placed robot settles onto its feet.
pub fn stand_command_at(model: &Model, base_height: f64) -> RobotCommand {
    stand_command(
        model,
        &locoman_model::assets::standing_configuration(model, base_height),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_base_model_gets_gravity_compensation_instead_of_a_panic() {
        let model = locoman_model::urdf::load_urdf_str(
            locoman_model::assets::LOCOMAN_URDF,
            locoman_model::BaseKind::Fixed,
        )
        .unwrap();
        let q = model.neutral_configuration();
        let tau = standing_feedforward(&model, &q);
        assert_eq!(tau.len(), model.actuated_joints().count());
        assert!(tau.iter().all(|t| t.is_finite()));
    }

    #[test]
    fn arm_servos_keep_their_gains_in_every_set_and_legs_change() {
        let model = locoman_model::assets::locoman();
        let roles = actuated_roles(&model);
        for (k, j) in model.actuated_joints().enumerate() {
            let gains = [GainSet::Reset, GainSet::Manipulation, GainSet::Locomotion]
                .map(|set| joint_gains(set, roles[k]));
            if j.name.contains("joint_") {
                assert!(gains.iter().all(|g| *g == gains[0]), "{}", j.name);
            } else {
                assert_eq!(
                    gains,
                    [(200.0, 2.0), (60.0, 2.0), (30.0, 1.0)],
                    "{}",
                    j.name
                );
            }
        }
    }
}
