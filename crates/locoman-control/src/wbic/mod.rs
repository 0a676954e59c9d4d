//! The unified whole-body impulse controller (paper §IV-D, appendix B).
//!
//! One tick, given the state `(q, v)` and a typed [`WbcCommand`]:
//! 1. rigid-body terms: `M` (CRBA, factorised tree-sparse), `h = C v + g`, task Jacobians in
//!    LOCAL_WORLD_ALIGNED and their drifts `J̇ q̇` **in the same frame** (classical acceleration);
//! 2. the prioritised tasks (torso position, torso orientation, swing feet / manipulated
//!    grippers, gripper orientations), projected into the contact null space `N₀` and each
//!    other's null spaces: `Δq`, `q̇_cmd` (Eq. 1, 5) with SVD pseudo-inverses and `q̈_cmd`
//!    (Eq. 6) with dynamically consistent ones (Cholesky of `M`, no explicit `M⁻¹`);
//!    task accelerations are PD with the damping sign of Eq. 2 (`+Kd (ẋ_des − ẋ)`),
//!    orientation errors by the SO(3) log map;
//! 3. the QP of Eq. 7 over the base-acceleration relaxation `δ` and the stance forces `f`:
//!    the full floating-base rows `M_b q̈ + h_b = J_c,bᵀ f` (the coupling `M_bj q̈_j` included),
//!    friction pyramids and normal-force bounds, solved by [`crate::qp::GoldfarbIdnani`];
//! 4. torques by Eq. 8, `τ = M q̈ + h − J_cᵀ f`, clipped to the actuator limits, and joint PD
//!    targets `q_des = q + Δq`, `q̇_des = q̇_cmd` for Eq. 9.
//!
//! Where we differ from the public reference code (spec §6.9), and why:
//! * Kd terms of swing-foot and gripper tasks have the paper's sign (the code anti-damps).
//! * `J̇q̇` is taken in LOCAL_WORLD_ALIGNED like the Jacobians (the code mixes in LOCAL).
//! * The QP keeps the base–joint coupling `M_bj q̈_j` of Eq. 7 (the code drops it), and the
//!   dynamics equality is exact (the code relaxes it to ±1e-4).
//! * Orientation errors are `log(R_des Rᵀ)` (the code takes the rpy of the error rotation).
//! * Null-space projectors are accumulated as `N_i = N_{i−1}(I − J_pre⁺ J_pre)` (the
//!   standard recursion of Kim et al.), and swing-foot / gripper tasks use their full
//!   Jacobians (the code zeroes the base columns).
//! * Torques are clipped to the actuator limits (the code never clips).
//!
//! Not yet here (see the issue note): the allocation-free variant of the hierarchy (it uses
//! nalgebra's SVD, which allocates) and the per-mode task tables of the commander.

mod pinv;

pub use pinv::{dynamically_consistent_pinv, pinv, PINV_TOLERANCE};

use crate::qp::{GoldfarbIdnani, QpError, QpProblem};
use locoman_dynamics::algorithm::{cholesky, crba, frames, kinematics, rnea};
use locoman_dynamics::{Data, DynamicsError, ReferenceFrame};
use locoman_model::spatial::{log_so3, Mat3, Vec3};
use locoman_model::{FrameIndex, Model};
use nalgebra::{DMatrix, DVector};

/// Desired position, velocity and acceleration of a point, world frame (m, m/s, m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointTarget {
    /// Position, m.
    pub position: Vec3,
    /// Velocity, m/s.
    pub velocity: Vec3,
    /// Acceleration, m/s².
    pub acceleration: Vec3,
}

impl PointTarget {
    /// A point held still.
    pub fn hold(position: Vec3) -> Self {
        Self {
            position,
            velocity: Vec3::zeros(),
            acceleration: Vec3::zeros(),
        }
    }
}

/// Desired orientation world←frame, angular velocity and acceleration (world axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationTarget {
    /// Rotation world←frame.
    pub rotation: Mat3,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
    /// Angular acceleration, rad/s².
    pub angular_acceleration: Vec3,
}

impl OrientationTarget {
    /// An orientation held still.
    pub fn hold(rotation: Mat3) -> Self {
        Self {
            rotation,
            angular_velocity: Vec3::zeros(),
            angular_acceleration: Vec3::zeros(),
        }
    }
}

/// Kp/Kd of one task (same gain on each axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Stiffness, 1/s².
    pub kp: f64,
    /// Damping, 1/s.
    pub kd: f64,
}

/// Task gains (paper Table V; spec §3.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskGains {
    /// Torso position.
    pub torso_position: Gains,
    /// Torso orientation.
    pub torso_orientation: Gains,
    /// Swing-foot position.
    pub foot_position: Gains,
    /// Gripper position.
    pub gripper_position: Gains,
    /// Gripper orientation.
    pub gripper_orientation: Gains,
}

impl TaskGains {
    /// The manipulation-mode gains (stance, single foot, single gripper, bimanual).
    pub fn manipulation() -> Self {
        Self {
            torso_position: Gains { kp: 100.0, kd: 1.0 },
            torso_orientation: Gains { kp: 100.0, kd: 1.0 },
            foot_position: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            gripper_position: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            gripper_orientation: Gains {
                kp: 100.0,
                kd: 10.0,
            },
        }
    }

    /// The locomotion-mode gains.
    pub fn locomotion() -> Self {
        Self {
            torso_position: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            torso_orientation: Gains {
                kp: 100.0,
                kd: 10.0,
            },
            ..Self::manipulation()
        }
    }
}

/// Limits checked before anything reaches the actuators (spec §6.7; per mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyLimits {
    /// Largest |Δq| of a joint, rad.
    pub max_delta_q: f64,
    /// Largest |q̇_des| of a joint, rad/s.
    pub max_dq: f64,
    /// Largest |q̈_cmd| of a joint (before clipping), rad/s².
    pub max_ddq: f64,
    /// Reject `q_des` outside the joint position limits.
    pub check_position_limits: bool,
}

impl SafetyLimits {
    /// Manipulation modes: 0.5 rad, 100 rad/s, 60 rad/s², position limits checked.
    pub fn manipulation() -> Self {
        Self {
            max_delta_q: 0.5,
            max_dq: 100.0,
            max_ddq: 60.0,
            check_position_limits: true,
        }
    }

    /// Locomotion modes: 3 rad, 1000 rad/s, 1000 rad/s².
    pub fn locomotion() -> Self {
        Self {
            max_delta_q: 3.0,
            max_dq: 1000.0,
            max_ddq: 1000.0,
            check_position_limits: false,
        }
    }
}

/// What the controller should do this tick.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcCommand {
    /// Torso (base frame) position target.
    pub torso_position: PointTarget,
    /// Torso orientation target.
    pub torso_orientation: OrientationTarget,
    /// Which feet are in contact (FR, FL, RR, RL).
    pub contacts: [bool; 4],
    /// Targets of the feet not in contact (ignored for stance feet; a swing foot without a
    /// target is an error).
    pub swing_feet: [Option<PointTarget>; 4],
    /// Position targets of manipulated grippers (right, left); `None` = not manipulating.
    pub gripper_positions: [Option<PointTarget>; 2],
    /// Orientation targets of both grippers (they hold the arms in every mode).
    pub gripper_orientations: [OrientationTarget; 2],
    /// Task gains.
    pub gains: TaskGains,
    /// Safety limits of the current mode.
    pub limits: SafetyLimits,
}

/// Tunable parts of the controller (defaults from spec §3.4).
#[derive(Debug, Clone, PartialEq)]
pub struct WbcConfig {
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
}

impl Default for WbcConfig {
    fn default() -> Self {
        Self {
            friction: 0.6,
            normal_force: (0.0, 400.0),
            base_weights: [20.0, 20.0, 5.0, 1.0, 1.0, 0.2],
            force_weight: 1e-5,
            base_acc_limits: (
                [-5.0, -5.0, -10.0, -10.0, -10.0, -10.0],
                [5.0, 5.0, 30.0, 10.0, 10.0, 10.0],
            ),
            joint_acc_limit: 10.0,
        }
    }
}

/// The controller's output for the joint-level PD (actuated joints, model order).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WbcOutput {
    /// Position targets, rad.
    pub q_des: Vec<f64>,
    /// Velocity targets, rad/s.
    pub dq_des: Vec<f64>,
    /// Feed-forward torques, N·m.
    pub tau_ff: Vec<f64>,
    /// Contact forces of the stance feet (world frame, N), in FR, FL, RR, RL order.
    pub contact_forces: Vec<Vec3>,
    /// The generalized acceleration the torques realise (base in the base frame).
    pub ddq: Vec<f64>,
}

/// Why a tick produced no new command (the last safe one stands).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WbcError {
    /// The state or command is invalid.
    #[error("bad input: {reason}")]
    BadInput {
        /// What is wrong.
        reason: String,
    },
    /// The dynamics refused the state.
    #[error("dynamics: {0}")]
    Dynamics(#[from] DynamicsError),
    /// The contact QP failed.
    #[error("contact QP: {0}")]
    Qp(#[from] QpError),
    /// A safety limit would be exceeded.
    #[error("safety: joint `{joint}` {what} = {value} exceeds {limit}")]
    Unsafe {
        /// The joint.
        joint: String,
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The limit.
        limit: f64,
    },
}

/// One task of the stack.
struct Task {
    jacobian: DMatrix<f64>,
    error: DVector<f64>,
    velocity: DVector<f64>,
    acceleration: DVector<f64>,
    drift: DVector<f64>,
}

/// The whole-body controller for one model. Frames: the torso is the free flyer's frame
/// (`root_joint`), feet `1_FR_foot` … `4_RL_foot`, grippers `1_FR_eef`, `2_FL_eef`.
pub struct WholeBodyController {
    model: Model,
    data: Data,
    qp: GoldfarbIdnani,
    config: WbcConfig,
    torso: FrameIndex,
    feet: [FrameIndex; 4],
    grippers: Option<[FrameIndex; 2]>,
    last_safe: Option<WbcOutput>,
    jac: DMatrix<f64>,
}

const FEET: [&str; 4] = ["1_FR_foot", "2_FL_foot", "3_RR_foot", "4_RL_foot"];
const GRIPPERS: [&str; 2] = ["1_FR_eef", "2_FL_eef"];

impl WholeBodyController {
    /// A controller for a floating-base quadruped model (LocoMan or Go1).
    pub fn new(model: &Model, config: WbcConfig) -> Result<Self, WbcError> {
        let bad = |reason: String| WbcError::BadInput { reason };
        if model.free_flyers.first() != Some(&1) {
            return Err(bad("the model needs a floating base".into()));
        }
        let frame = |name: &str| {
            model
                .frame_id(name)
                .ok_or_else(|| bad(format!("the model has no frame `{name}`")))
        };
        let feet = [
            frame(FEET[0])?,
            frame(FEET[1])?,
            frame(FEET[2])?,
            frame(FEET[3])?,
        ];
        let grippers = match (model.frame_id(GRIPPERS[0]), model.frame_id(GRIPPERS[1])) {
            (Some(a), Some(b)) => Some([a, b]),
            _ => None,
        };
        Ok(Self {
            model: model.clone(),
            data: Data::new(model),
            qp: GoldfarbIdnani::new(18, 36),
            config,
            torso: frame("root_joint")?,
            feet,
            grippers,
            last_safe: None,
            jac: DMatrix::zeros(6, model.nv),
        })
    }

    /// The last command that passed every check (what the robot should keep doing when a tick
    /// fails).
    pub fn last_safe(&self) -> Option<&WbcOutput> {
        self.last_safe.as_ref()
    }

    /// World rotation of a gripper whose arm joints were at `arm_q` (its leg as now): the
    /// orientation target that holds an arm at joint angles through the orientation task.
    pub fn gripper_rotation_for_arm_angles(
        &mut self,
        q: &[f64],
        gripper: usize,
        arm_q: [f64; 3],
    ) -> Result<Mat3, WbcError> {
        let Some(grippers) = self.grippers else {
            return Err(WbcError::BadInput {
                reason: "the model has no grippers".into(),
            });
        };
        let prefix = if gripper == 0 { "1_FR" } else { "2_FL" };
        let mut qa = q.to_vec();
        for (k, value) in arm_q.iter().enumerate() {
            let name = format!("{prefix}_joint_{}", k + 1);
            let j = self
                .model
                .joint_id(&name)
                .ok_or_else(|| WbcError::BadInput {
                    reason: format!("no joint {name}"),
                })?;
            qa[self.model.joint(j).idx_q] = *value;
        }
        kinematics::forward_kinematics(&self.model, &mut self.data, &qa)?;
        let f = &self.model.frames[grippers[gripper]];
        Ok(self.data.o_m_i[f.parent_joint].rotation * f.placement.rotation)
    }

    fn frame_pose(&self, frame: FrameIndex) -> (Vec3, Mat3) {
        let f = &self.model.frames[frame];
        let m = self.data.o_m_i[f.parent_joint] * f.placement;
        (m.translation, m.rotation)
    }

    /// Rows `rows` (0 = linear, 3 = angular) of a frame's LWA Jacobian, its drift and velocity.
    fn frame_terms(
        &mut self,
        frame: FrameIndex,
        rows: usize,
    ) -> Result<(DMatrix<f64>, Vec3, Vec3), WbcError> {
        frames::frame_jacobian(
            &self.model,
            &self.data,
            frame,
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        )?;
        let drift = frames::frame_classical_acceleration(
            &self.model,
            &self.data,
            frame,
            ReferenceFrame::LocalWorldAligned,
        )?;
        let vel = frames::frame_velocity(
            &self.model,
            &self.data,
            frame,
            ReferenceFrame::LocalWorldAligned,
        )?;
        let j = self.jac.rows(rows, 3).into_owned();
        if rows == 0 {
            Ok((j, drift.linear, vel.linear))
        } else {
            Ok((j, drift.angular, vel.angular))
        }
    }

    fn point_task(
        &mut self,
        frame: FrameIndex,
        t: &PointTarget,
        g: Gains,
    ) -> Result<Task, WbcError> {
        let (j, drift, vel) = self.frame_terms(frame, 0)?;
        let (p, _) = self.frame_pose(frame);
        let e = t.position - p;
        let acc = t.acceleration + e * g.kp + (t.velocity - vel) * g.kd;
        Ok(Task {
            jacobian: j,
            error: DVector::from_column_slice(e.as_slice()),
            velocity: DVector::from_column_slice(t.velocity.as_slice()),
            acceleration: DVector::from_column_slice(acc.as_slice()),
            drift: DVector::from_column_slice(drift.as_slice()),
        })
    }

    fn orientation_task(
        &mut self,
        frame: FrameIndex,
        t: &OrientationTarget,
        g: Gains,
    ) -> Result<Task, WbcError> {
        let (j, drift, omega) = self.frame_terms(frame, 3)?;
        let (_, r) = self.frame_pose(frame);
        let e = log_so3(&(t.rotation * r.transpose()));
        let acc = t.angular_acceleration + e * g.kp + (t.angular_velocity - omega) * g.kd;
        Ok(Task {
            jacobian: j,
            error: DVector::from_column_slice(e.as_slice()),
            velocity: DVector::from_column_slice(t.angular_velocity.as_slice()),
            acceleration: DVector::from_column_slice(acc.as_slice()),
            drift: DVector::from_column_slice(drift.as_slice()),
        })
    }

    /// Runs one tick. On error nothing new is returned: keep [`Self::last_safe`].
    pub fn compute(
        &mut self,
        q: &[f64],
        v: &[f64],
        cmd: &WbcCommand,
    ) -> Result<&WbcOutput, WbcError> {
        let model = self.model.clone();
        let nv = model.nv;
        validate_command(cmd)?;
        // Rigid-body terms at (q, v); FK with a = 0 makes frame accelerations the drifts.
        crba::crba(&model, &mut self.data, q)?;
        cholesky::decompose(&model, &mut self.data)?;
        let m = self.data.mass_matrix.clone();
        let h = rnea::nonlinear_effects(&model, &mut self.data, q, v)?.clone();
        kinematics::forward_kinematics_acceleration(&model, &mut self.data, q, v, &vec![0.0; nv])?;
        let vd = DVector::from_column_slice(v);

        // Contact Jacobian and drift of the stance feet.
        let stance: Vec<usize> = (0..4).filter(|&k| cmd.contacts[k]).collect();
        let nc = stance.len();
        let mut jc = DMatrix::zeros(3 * nc, nv);
        let mut jc_drift = DVector::zeros(3 * nc);
        for (row, &leg) in stance.iter().enumerate() {
            let (j, drift, _) = self.frame_terms(self.feet[leg], 0)?;
            jc.rows_mut(3 * row, 3).copy_from(&j);
            jc_drift
                .rows_mut(3 * row, 3)
                .copy_from(&DVector::from_column_slice(drift.as_slice()));
        }

        // The task stack, in priority order.
        let mut tasks = vec![
            self.point_task(self.torso, &cmd.torso_position, cmd.gains.torso_position)?,
            self.orientation_task(
                self.torso,
                &cmd.torso_orientation,
                cmd.gains.torso_orientation,
            )?,
        ];
        let mut stacked: Option<Task> = None;
        let push_stacked = |t: Task, stacked: &mut Option<Task>| match stacked {
            None => *stacked = Some(t),
            Some(s) => {
                let rows = s.jacobian.nrows();
                let mut j = DMatrix::zeros(rows + 3, nv);
                j.rows_mut(0, rows).copy_from(&s.jacobian);
                j.rows_mut(rows, 3).copy_from(&t.jacobian);
                let cat = |a: &DVector<f64>, b: &DVector<f64>| {
                    let mut v = DVector::zeros(a.len() + b.len());
                    v.rows_mut(0, a.len()).copy_from(a);
                    v.rows_mut(a.len(), b.len()).copy_from(b);
                    v
                };
                *stacked = Some(Task {
                    jacobian: j,
                    error: cat(&s.error, &t.error),
                    velocity: cat(&s.velocity, &t.velocity),
                    acceleration: cat(&s.acceleration, &t.acceleration),
                    drift: cat(&s.drift, &t.drift),
                });
            }
        };
        for (leg, foot_name) in FEET.iter().enumerate() {
            if cmd.contacts[leg] {
                continue;
            }
            let manipulated_gripper = leg < 2 && cmd.gripper_positions[leg].is_some();
            match (&cmd.swing_feet[leg], manipulated_gripper) {
                (Some(t), _) => {
                    let task = self.point_task(self.feet[leg], t, cmd.gains.foot_position)?;
                    push_stacked(task, &mut stacked);
                }
                (None, true) => {}
                (None, false) => {
                    return Err(WbcError::BadInput {
                        reason: format!("foot {foot_name} is in swing without a target"),
                    })
                }
            }
        }
        if let Some(grippers) = self.grippers {
            for (k, target) in cmd.gripper_positions.iter().enumerate() {
                if let Some(t) = target {
                    let task = self.point_task(grippers[k], t, cmd.gains.gripper_position)?;
                    push_stacked(task, &mut stacked);
                }
            }
        }
        if let Some(t) = stacked {
            tasks.push(t);
        }
        if let Some(grippers) = self.grippers {
            for (k, target) in cmd.gripper_orientations.iter().enumerate() {
                tasks.push(self.orientation_task(
                    grippers[k],
                    target,
                    cmd.gains.gripper_orientation,
                )?);
            }
        }

        // Hierarchy (Eq. 1, 5, 6) inside the contact null space.
        let eye = DMatrix::<f64>::identity(nv, nv);
        let (mut n_kin, mut n_dyn, mut ddq) = if nc > 0 {
            let jc_pinv = pinv(&jc);
            let jc_bar = dynamically_consistent_pinv(&model, &self.data, &jc);
            (
                &eye - &jc_pinv * &jc,
                &eye - &jc_bar * &jc,
                &jc_bar * (-&jc_drift),
            )
        } else {
            (eye.clone(), eye.clone(), DVector::zeros(nv))
        };
        let mut dq = DVector::zeros(nv);
        let mut qdot = DVector::zeros(nv);
        for t in &tasks {
            let j_pre = &t.jacobian * &n_kin;
            let j_pre_pinv = pinv(&j_pre);
            dq += &j_pre_pinv * (&t.error - &t.jacobian * &dq);
            qdot += &j_pre_pinv * (&t.velocity - &t.jacobian * &qdot);
            let j_dyn = &t.jacobian * &n_dyn;
            let j_dyn_bar = dynamically_consistent_pinv(&model, &self.data, &j_dyn);
            ddq += &j_dyn_bar * (&t.acceleration - &t.drift - &t.jacobian * &ddq);
            n_kin = &n_kin * (&eye - &j_pre_pinv * &j_pre);
            n_dyn = &n_dyn * (&eye - &j_dyn_bar * &j_dyn);
        }
        let _ = &vd;

        // Safety checks on the raw commands.
        let joints: Vec<_> = model.actuated_joints().cloned().collect();
        for j in &joints {
            let k = j.idx_v;
            let (lim, name) = (&cmd.limits, &j.name);
            let check = |what: &'static str, value: f64, limit: f64| {
                if !value.is_finite() || value.abs() > limit {
                    Err(WbcError::Unsafe {
                        joint: name.clone(),
                        what,
                        value,
                        limit,
                    })
                } else {
                    Ok(())
                }
            };
            check("|Δq|", dq[k], lim.max_delta_q)?;
            check("|q̇_des|", qdot[k], lim.max_dq)?;
            check("|q̈_cmd|", ddq[k], lim.max_ddq)?;
            if lim.check_position_limits {
                let target = q[j.idx_q] + dq[k];
                if target < j.limits.lower || target > j.limits.upper {
                    return Err(WbcError::Unsafe {
                        joint: name.clone(),
                        what: "q_des",
                        value: target,
                        limit: if target < j.limits.lower {
                            j.limits.lower
                        } else {
                            j.limits.upper
                        },
                    });
                }
            }
        }

        // Clip accelerations (spec §3.4).
        let (lo, hi) = self.config.base_acc_limits;
        for k in 0..6 {
            ddq[k] = ddq[k].clamp(lo[k], hi[k]);
        }
        for k in 6..nv {
            ddq[k] = ddq[k].clamp(-self.config.joint_acc_limit, self.config.joint_acc_limit);
        }

        // Contact QP (Eq. 7): x = [δ (6); f (3 nc)].
        let nx = 6 + 3 * nc;
        let mut g = DMatrix::zeros(nx, nx);
        for k in 0..6 {
            g[(k, k)] = self.config.base_weights[k];
        }
        for k in 6..nx {
            g[(k, k)] = self.config.force_weight;
        }
        let grad = DVector::zeros(nx);
        // M_bb δ − J_c,bᵀ f = −(M_b q̈_cmd + h_b)
        let mut ae = DMatrix::zeros(6, nx);
        ae.view_mut((0, 0), (6, 6))
            .copy_from(&m.view((0, 0), (6, 6)));
        if nc > 0 {
            ae.view_mut((0, 6), (6, 3 * nc))
                .copy_from(&(-jc.columns(0, 6).transpose()));
        }
        let be = -(m.rows(0, 6) * &ddq + h.rows(0, 6));
        let mu = self.config.friction;
        let (fmin, fmax) = self.config.normal_force;
        let mut ai = DMatrix::zeros(6 * nc, nx);
        let mut bi = DVector::zeros(6 * nc);
        for c in 0..nc {
            let (x, y, z) = (6 + 3 * c, 7 + 3 * c, 8 + 3 * c);
            let r = 6 * c;
            ai[(r, z)] = 1.0;
            bi[r] = fmin;
            ai[(r + 1, z)] = -1.0;
            bi[r + 1] = -fmax;
            for (k, (col, sign)) in [(x, 1.0), (x, -1.0), (y, 1.0), (y, -1.0)]
                .iter()
                .enumerate()
            {
                ai[(r + 2 + k, *col)] = *sign;
                ai[(r + 2 + k, z)] = mu;
            }
        }
        let problem = QpProblem {
            hessian: &g,
            gradient: &grad,
            eq_matrix: &ae,
            eq_rhs: &be,
            ineq_matrix: &ai,
            ineq_rhs: &bi,
        };
        let sol = DVector::from_column_slice(self.qp.solve(&problem)?);
        for k in 0..6 {
            ddq[k] += sol[k];
        }
        let f = sol.rows(6, 3 * nc).into_owned();

        // Torques (Eq. 8), clipped.
        let tau = &m * &ddq + &h
            - if nc > 0 {
                jc.transpose() * &f
            } else {
                DVector::zeros(nv)
            };
        let mut out = WbcOutput::default();
        for j in &joints {
            let k = j.idx_v;
            out.q_des.push(q[j.idx_q] + dq[k]);
            out.dq_des.push(qdot[k]);
            let limit = if j.limits.effort.is_finite() && j.limits.effort > 0.0 {
                j.limits.effort
            } else {
                f64::INFINITY
            };
            out.tau_ff.push(tau[k].clamp(-limit, limit));
        }
        out.contact_forces = (0..nc)
            .map(|c| Vec3::new(f[3 * c], f[3 * c + 1], f[3 * c + 2]))
            .collect();
        out.ddq = ddq.as_slice().to_vec();
        self.last_safe = Some(out);
        Ok(self.last_safe.as_ref().expect("just set"))
    }
}

fn validate_command(cmd: &WbcCommand) -> Result<(), WbcError> {
    let finite3 = |v: &Vec3| v.iter().all(|x| x.is_finite());
    let point =
        |p: &PointTarget| finite3(&p.position) && finite3(&p.velocity) && finite3(&p.acceleration);
    let orient = |o: &OrientationTarget| {
        o.rotation.iter().all(|x| x.is_finite())
            && finite3(&o.angular_velocity)
            && finite3(&o.angular_acceleration)
            && (o.rotation.transpose() * o.rotation - Mat3::identity()).amax() < 1e-6
    };
    let ok = point(&cmd.torso_position)
        && orient(&cmd.torso_orientation)
        && cmd.swing_feet.iter().flatten().all(point)
        && cmd.gripper_positions.iter().flatten().all(point)
        && cmd.gripper_orientations.iter().all(orient);
    if !ok {
        return Err(WbcError::BadInput {
            reason: "a target is not finite or a rotation is not orthonormal".into(),
        });
    }
    if !cmd.contacts.iter().any(|c| *c) {
        return Err(WbcError::BadInput {
            reason: "no foot in contact".into(),
        });
    }
    Ok(())
}
