//! The unified whole-body impulse controller (paper §IV-D, appendix B).
//!
//! One tick, given the state `(q, v)` and a typed [`WbcCommand`]:
//! 1. rigid-body terms: `M` (CRBA, factorised tree-sparse), `h = C v + g`, task Jacobians in
//!    LOCAL_WORLD_ALIGNED and their drifts `J̇ q̇` **in the same frame** (classical acceleration);
//! 2. the prioritised tasks (torso position, torso orientation, swing feet / manipulated
//!    grippers, gripper orientations), projected into the contact null space `N₀` and each
//!    other's null spaces: `Δq`, `q̇_cmd` (Eq. 1, 5) with SVD pseudo-inverses and `q̈_cmd`
//!    (Eq. 6) with dynamically consistent ones (the tree-sparse factor of `M`, no explicit
//!    `M⁻¹`, no projector formed: `hierarchy.rs` says how);
//!    task accelerations are PD with the damping sign of Eq. 2 (`+Kd (ẋ_des − ẋ)`),
//!    orientation errors by the SO(3) log map;
//! 3. the QP of Eq. 7 over the base-acceleration relaxation `δ` and the stance forces `f`:
//!    the full floating-base rows `M_b q̈ + h_b = J_c,bᵀ f` (the coupling `M_bj q̈_j` included),
//!    friction pyramids and normal-force bounds, solved by [`crate::qp::GoldfarbIdnani`] over
//!    the forces alone once the equalities are eliminated (`contact_qp.rs`);
//! 4. torques by Eq. 8, `τ = M q̈ + h − J_cᵀ f`, clipped to the actuator limits, and joint PD
//!    targets `q_des = q + Δq`, `q̇_des = q̇_cmd` for Eq. 9.
//!
//! Joint position limits: a joint whose target `q + Δq` leaves its range joins a joint-limit task
//! ahead of all the others (`Δq = q_limit − q`, `q̇ = 0`; targets only, not `q̈`) and the
//! hierarchy is solved again; what remains outside is clamped. So no tick is refused for a
//! position limit, and every `q_des` lies inside its range (docs/controller.md).
//!
//! Where we differ from the public reference code (docs/reference-notes.md §12), and why:
//! * Kd terms of swing-foot and gripper tasks have the paper's sign (the code anti-damps).
//! * `J̇q̇` is taken in LOCAL_WORLD_ALIGNED like the Jacobians (the code mixes in LOCAL).
//! * The QP keeps the base–joint coupling `M_bj q̈_j` of Eq. 7 (the code drops it), and the
//!   dynamics equality is exact (the code relaxes it to ±1e-4).
//! * Orientation errors are `log(R_des Rᵀ)` (the code takes the rpy of the error rotation).
//! * Null-space projectors are accumulated as `N_i = N_{i−1}(I − J_pre⁺ J_pre)` (the
//!   standard recursion of Kim et al., evaluated as `N_{i−1} − J_pre⁺ J_pre`), where the code
//!   multiplies in the projector of each task against the previous one alone; swing-foot and
//!   gripper tasks use their full Jacobians (the code zeroes the base columns).
//! * Torques are clipped to the actuator limits (the code never clips).
//! * Joint position limits are held by a task, in every mode (the code refuses a target past a
//!   limit in the manipulation modes and does not look in locomotion).
//!
//! The tick runs in stages, one file each in `wbic/`, over buffers allocated once:
//! `rigid_body.rs` (`M`, its factor, `h`, the kinematics), `contact_set.rs` (stance-foot
//! Jacobians and drifts), `tasks.rs` (the task stack), `hierarchy.rs` (the contact null space
//! in `null_space/`, the whole stack at once in `stacked.rs` or level by level in
//! `levels.rs`, the passes of the joint-limit task in `joint_limits.rs`), `safety.rs`,
//! `contact_qp.rs` and `torques.rs`
//! ([`WbcStage`]). Each stage's wall time can be recorded
//! ([`WholeBodyController::set_stage_timing`]; `locoman bench wbc --stages` prints them).
//!
//! Nothing allocates per tick: every matrix is sized once for the largest stack, and the
//! pseudo-inverses run on preallocated buffers (`pinv.rs`; [`pinv`] is the SVD reference).

mod command;
mod config;
mod contact_qp;
mod contact_set;
mod error;
mod hierarchy;
mod joint_limits;
mod levels;
mod null_space;
mod pinv;
mod rigid_body;
mod safety;
mod short_vectors;
mod stacked;
mod stages;
mod tasks;
mod torques;

pub use crate::output::ControllerOutput;
pub use command::{
    Gains, OrientationTarget, PointTarget, PoseTarget, SafetyLimits, TaskGains, WbcCommand,
};
pub use config::{QpSolver, WbcConfig};
pub use error::{SafetyQuantity, WbcError};
pub use pinv::{pinv, PINV_TOLERANCE};
pub use safety::DELTA_Q_CLAMP_BAND;
pub use stages::WbcStage;

use crate::qp::QpError;
use contact_qp::ContactQp;
use contact_set::ContactSet;
use hierarchy::Hierarchy;
use joint_limits::{JointLimitTask, MAX_LIMIT_PASSES};
use locoman_dynamics::algorithm::kinematics;
use locoman_dynamics::Data;
use locoman_model::spatial::Mat3;
use locoman_model::Model;
use locoman_model::Side;
use nalgebra::DVector;
use stages::StageClock;
use tasks::{TaskFrames, TaskStack};

/// A gripper of the model: its frame and its arm's `joint_1..3` slots in `q`.
#[derive(Debug, Clone, Copy)]
struct Gripper {
    frame: locoman_model::FrameIndex,
    arm_q: [usize; 3],
}

/// The whole-body controller for one model. Frames: the torso is the free flyer's frame
/// (`root_joint`); feet and grippers are those of the model's
/// [`RobotLayout`](locoman_model::layout::RobotLayout) (a Go1 without arms has no gripper
/// tasks).
///
/// ```
/// use locoman_control::wbic::{
///     OrientationTarget, PointTarget, PoseTarget, WbcCommand, WbcConfig, WholeBodyController,
/// };
/// use locoman_model::assets::{self, ARM_RESET_Q};
/// use locoman_model::spatial::{Mat3, Vec3};
/// use locoman_model::Side;
///
/// let model = assets::locoman();
/// let mut wbc = WholeBodyController::new(&model, WbcConfig::default())?;
/// let q = assets::standing_configuration(&model, 0.28);
/// let v = vec![0.0; model.nv];
/// // Hold the torso where it stands and both arms folded.
/// let torso = PoseTarget {
///     position: PointTarget::hold(Vec3::new(0.0, 0.0, 0.28)),
///     orientation: OrientationTarget::hold(Mat3::identity()),
/// };
/// let arms = Side::BOTH.map(|side| {
///     let r = wbc.gripper_rotation_for_arm_angles(&q, side, ARM_RESET_Q[side.index()]);
///     OrientationTarget::hold(r.unwrap())
/// });
/// let out = wbc.compute(&q, &v, &WbcCommand::stance(&torso, arms))?;
/// assert_eq!(out.tau_ff.len(), 18);
/// // The four feet carry the robot's weight.
/// let fz: f64 = out.contact_forces.iter().map(|f| f.z).sum();
/// assert!((fz - model.total_mass() * 9.81).abs() < 1.0, "{fz} N");
/// # Ok::<(), locoman_control::wbic::WbcError>(())
/// ```
///
/// Every buffer is allocated in [`WholeBodyController::new`]; a tick allocates nothing (see
/// `tests/no_alloc.rs`).
pub struct WholeBodyController {
    model: Model,
    data: Data,
    config: WbcConfig,
    frames: TaskFrames,
    grippers: Option<[Gripper; 2]>,
    /// Velocity index of each actuated joint (where its armature goes on the diagonal).
    armature_dofs: Vec<usize>,
    zero_v: Vec<f64>,
    q_scratch: Vec<f64>,
    contacts: ContactSet,
    stack: TaskStack,
    limits: JointLimitTask,
    hierarchy: Hierarchy,
    qp: ContactQp,
    tau: DVector<f64>,
    forces: DVector<f64>,
    output: ControllerOutput,
    last_safe: ControllerOutput,
    has_safe: bool,
    clock: StageClock,
}

impl WholeBodyController {
    /// A controller for a floating-base quadruped model (LocoMan or Go1).
    pub fn new(model: &Model, config: WbcConfig) -> Result<Self, WbcError> {
        let bad = |reason: String| WbcError::BadInput { reason };
        if model.free_flyers.first() != Some(&1) {
            return Err(bad("the model needs a floating base".into()));
        }
        let torso = model
            .frame_id("root_joint")
            .ok_or_else(|| bad("the model has no frame `root_joint`".into()))?;
        let layout = locoman_model::layout::RobotLayout::from_model(model)?;
        let grippers = layout.arms().ok().map(|arms| {
            arms.each_ref().map(|a| Gripper {
                frame: a.gripper,
                arm_q: a.q,
            })
        });
        let n = model.nv;
        let joints = model.actuated_joints().count();
        let armature = &config.joint_armature;
        if !(armature.is_empty() || armature.len() == joints)
            || armature.iter().any(|a| !(a.is_finite() && *a >= 0.0))
        {
            return Err(bad(format!(
                "joint_armature has {} values (want 0 or {joints}, each finite and ≥ 0)",
                armature.len()
            )));
        }
        let armature_dofs = model.actuated_joints().map(|j| j.idx_v).collect();
        let output = ControllerOutput {
            q_des: Vec::with_capacity(joints),
            dq_des: Vec::with_capacity(joints),
            tau_ff: Vec::with_capacity(joints),
            contact_forces: Vec::with_capacity(4),
            ddq: Vec::with_capacity(n),
        };
        let qp = ContactQp::new(&config);
        Ok(Self {
            model: model.clone(),
            data: Data::new(model),
            config,
            frames: TaskFrames {
                torso,
                feet: layout.feet(),
                grippers: grippers.map(|g| g.map(|g| g.frame)),
            },
            grippers,
            armature_dofs,
            zero_v: vec![0.0; n],
            q_scratch: vec![0.0; model.nq],
            contacts: ContactSet::new(n),
            stack: TaskStack::new(n),
            limits: JointLimitTask::new(n),
            hierarchy: Hierarchy::new(model, &layout.feet()),
            qp,
            tau: DVector::zeros(n),
            forces: DVector::zeros(12),
            last_safe: output.clone(),
            output,
            has_safe: false,
            clock: StageClock::default(),
        })
    }

    /// The last command that passed every check (what the robot should keep doing when a tick
    /// fails).
    pub fn last_safe(&self) -> Option<&ControllerOutput> {
        self.has_safe.then_some(&self.last_safe)
    }

    /// Records each stage's wall time from the next tick on (off by default; a tick then
    /// reads the clock eight times).
    pub fn set_stage_timing(&mut self, on: bool) {
        self.clock.set_enabled(on);
    }

    /// Wall time of each stage of the last tick, s, in [`WbcStage::ALL`] order (`None`
    /// unless [`Self::set_stage_timing`] is on). A stage a refused tick did not reach reads 0.
    pub fn stage_seconds(&self) -> Option<&[f64; WbcStage::COUNT]> {
        self.clock.enabled.then_some(&self.clock.seconds)
    }

    /// World rotation of the gripper on `side` were its arm joints at `arm_q` (its leg as now):
    /// the orientation target that holds an arm at joint angles through the orientation task.
    pub fn gripper_rotation_for_arm_angles(
        &mut self,
        q: &[f64],
        side: Side,
        arm_q: [f64; 3],
    ) -> Result<Mat3, WbcError> {
        let Some(gripper) = self.grippers.map(|g| g[side.index()]) else {
            return Err(WbcError::BadInput {
                reason: "the model has no grippers".into(),
            });
        };
        if q.len() != self.model.nq {
            return Err(WbcError::BadInput {
                reason: "configuration of the wrong length".into(),
            });
        }
        self.q_scratch.copy_from_slice(q);
        for (slot, value) in gripper.arm_q.iter().zip(arm_q) {
            self.q_scratch[*slot] = value;
        }
        kinematics::forward_kinematics(&self.model, &mut self.data, &self.q_scratch)?;
        Ok(tasks::frame_pose(&self.model, &self.data, gripper.frame).1)
    }

    /// The output of the last [`WholeBodyController::compute`] that succeeded (all zero
    /// before the first).
    pub fn output(&self) -> &ControllerOutput {
        &self.output
    }

    /// Runs one tick. On error nothing new is returned: keep [`Self::last_safe`]. Position
    /// targets are kept inside the joint limits (the joint-limit task, see the module docs),
    /// never refused for them.
    pub fn compute(
        &mut self,
        q: &[f64],
        v: &[f64],
        cmd: &WbcCommand,
    ) -> Result<&ControllerOutput, WbcError> {
        command::validate_command(cmd)?;
        self.clock.start();
        let (model, data) = (&self.model, &mut self.data);
        rigid_body::rigid_body_terms(
            model,
            data,
            q,
            v,
            &self.armature_dofs,
            &self.config.joint_armature,
            &self.zero_v,
        )?;
        self.clock.lap(WbcStage::RigidBody);
        self.contacts
            .gather(model, data, &self.frames.feet, &cmd.contacts)?;
        self.clock.lap(WbcStage::ContactSet);
        self.stack.build(model, data, &self.frames, cmd)?;
        self.clock.lap(WbcStage::Tasks);

        // Hierarchy (Eq. 1, 5, 6) inside the contact null space; then joints whose targets
        // leave their range are held at the limit by a task ahead of all others and the
        // hierarchy is solved again (at most MAX_LIMIT_PASSES times, each adding joints).
        let h = &mut self.hierarchy;
        h.solve_contacts(model, data, &self.contacts);
        h.solve(&self.stack, 0);
        let mut limited = 0;
        for _ in 0..MAX_LIMIT_PASSES {
            let added =
                self.limits
                    .hold_joints_at_limits(model, q, &h.delta_q, limited, &mut self.stack);
            if added == limited {
                break;
            }
            limited = added;
            h.solve(&self.stack, limited);
        }
        self.clock.lap(WbcStage::Hierarchy);

        safety::check_commands(model, q, &cmd.limits, &mut h.delta_q, &h.qdot, &h.ddq)?;
        safety::clip_accelerations(&self.config, &mut h.ddq);
        self.clock.lap(WbcStage::Safety);

        let (mass, nle) = (&data.mass_matrix, &data.nle);
        self.qp.solve(
            &self.config,
            mass,
            nle,
            &self.contacts,
            &mut h.ddq,
            &mut self.forces,
        )?;
        self.clock.lap(WbcStage::ContactQp);

        torques::inverse_dynamics(
            mass,
            nle,
            &self.contacts,
            &h.ddq,
            &self.forces,
            &mut self.tau,
        );
        let nc = self.contacts.count;
        torques::write_output(model, q, h, &self.tau, &self.forces, nc, &mut self.output);
        // Reuses the buffers (ControllerOutput's clone_from).
        self.last_safe.clone_from(&self.output);
        self.has_safe = true;
        self.clock.lap(WbcStage::Torques);
        Ok(&self.output)
    }
}
