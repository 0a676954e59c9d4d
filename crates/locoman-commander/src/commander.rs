//! The robot commander: the FSM with the mode commanders (stance, locomotion,
//! loco-manipulation, single foot, single gripper, bimanual), turning requests, velocities and
//! offsets into a [`Directive`] every tick.
//!
//! Switchers: stance → locomotion starts the gait at once; locomotion → stance commands zero
//! velocity, waits at least `STOP_SETTLE_S`, and ends at the first instant the gait has all four
//! feet down, anchoring the stance pose at the locomotion torso target (no jump). Stance ↔
//! single foot / single gripper run the switch tables of [`crate::switchers`]. In the single-arm
//! modes the foot (or gripper) target is its pose at mode entry plus the commanded offset
//! (world frame; approached at [`OFFSET_RATES`]), and torso offsets apply around the mode's
//! torso pose. Loco-manipulation (docs/reference-notes.md §8): on entry the right gripper's world orientation is
//! slerped to [`LOCO_MANIPULATION_GRIPPER_RPY`] (relative to the heading) in 1.5 s on four feet,
//! held 0.2 s, then the robot trots with the gripper orientation held in the heading frame;
//! going back to stance stops as locomotion does while the arm's joints blend to their reset
//! angles in [`LOCO_MANIPULATION_ARM_BLEND_S`]. Stance ↔ bimanual: the stand-up and sit-down of
//! [`crate::bimanual`], joint-level; seated, the two grippers follow their entry poses plus
//! the bimanual offsets.
//!
//! Each mode's commander lives in its own file under `modes/`, behind one trait (enter the
//! mode from stance, tick in it, leave it back to stance); the [`Commander`] owns the active one
//! while its mode lasts, and the commands its setters write (docs/commander.md, "How the code is
//! laid out").

use crate::bimanual::{BimanualCommander, BimanualTransitions};
use crate::directive::Directive;
use crate::fsm::{Fsm, FsmState, Mode, ModeRequest, Refusal};
use crate::mission::{TorsoOffset, JAW_RANGE, JAW_RESET, MAX_SPEED, MAX_TORSO_OFFSET};
use crate::modes::shared::Shared;
use crate::modes::{ActiveMode, Step};
use crate::planners::PoseSpline;
use crate::VelocityCommand;
use locoman_model::Model;

/// Shortest time the robot trots on the spot before stopping, s.
pub const STOP_SETTLE_S: f64 = 0.5;
/// Rates at which stance torso offsets are approached, m/s and rad/s.
pub const OFFSET_RATES: (f64, f64) = (0.05, 0.2);

/// Largest foot offset in single-foot mode (m, per axis) and gripper offsets in single-gripper
/// mode (m, rad); larger requests are clamped to these. The turn allows a quarter turn of the
/// jaws about their own axis (to grasp a vertical handle, say).
pub const MAX_MANIPULATION_OFFSET: (f64, f64) = (0.15, 1.6);

/// Largest gripper offsets in bimanual mode (m per axis, rad per angle). Seated, the front limbs
/// reach from about 0.2 m to 1 m above the ground (paper Fig. 10: socks grasped about 1 m up), so
/// the translation range is wider than in the single-arm modes.
pub const MAX_BIMANUAL_OFFSET: (f64, f64) = (0.4, 1.6);

/// Loco-manipulation: the right gripper's orientation target, rpy in the heading frame (rad).
/// The reference's `[0, −π, 0]` (jaws straight down) puts the jaws against the thigh when the
/// knee flexes in swing, in our collision model; 0.5 rad further unfolded (`joint_1` ≈ −1.8 rad
/// while standing) keeps them clear.
pub const LOCO_MANIPULATION_GRIPPER_RPY: [f64; 3] = [0.0, -std::f64::consts::PI + 0.5, 0.0];
/// Loco-manipulation entry: slerp time and hold, s.
pub const LOCO_MANIPULATION_ENTRY_S: (f64, f64) = (1.5, 0.2);
/// Loco-manipulation exit: time to blend the arm joints to their reset angles, s. The reference
/// blends linearly in 0.5 s; that asks more arm acceleration than the controller's safety limit
/// (60 rad/s²) allows, so we blend with the smooth Bézier profile in 1.0 s.
pub const LOCO_MANIPULATION_ARM_BLEND_S: f64 = 1.0;

/// A mode command the commander cannot take (nothing changes).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// A field is NaN or infinite.
    #[error("{field} = {value} is not a finite number; the command is ignored")]
    NotFinite {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

fn finite6(name: &'static str, o: &TorsoOffset) -> Result<(), CommandError> {
    match o.fields().into_iter().find(|(_, v, _)| !v.is_finite()) {
        Some((_, value, _)) => Err(CommandError::NotFinite { field: name, value }),
        None => Ok(()),
    }
}

/// The commander (see the module doc): the FSM, the active mode's commander with its state
/// (created when its request is accepted, dropped once back in stance), and the commands the
/// setters write, which every mode reads.
pub struct Commander {
    fsm: Fsm,
    active: ActiveMode,
    shared: Shared,
    jaws: [f64; 2],
    /// Mode requests taken so far, and the last one with its outcome.
    requests: u64,
    last_request: Option<ModeRequest>,
}

impl Commander {
    /// A commander in stance.
    ///
    /// ```
    /// use locoman_commander::{Commander, FsmState, Mode};
    ///
    /// let model = locoman_model::assets::locoman();
    /// let mut commander = Commander::new(&model);
    /// commander.request(Mode::Locomotion).unwrap();
    /// let q = locoman_model::assets::standing_configuration(&model, 0.28);
    /// let v = vec![0.0; model.nv];
    /// let _directive = commander.tick(&q, &v, 0.0025);
    /// assert_eq!(commander.state(), FsmState::In(Mode::Locomotion));
    /// // Mid-transition (or from any mode but stance) other modes are refused.
    /// assert!(commander.request(Mode::Bimanual).is_err());
    /// ```
    pub fn new(model: &Model) -> Self {
        let bimanual = BimanualTransitions::embedded(model)
            .ok()
            .and_then(|t| BimanualCommander::new(model, t));
        Self {
            fsm: Fsm::new(),
            active: ActiveMode::stance(),
            shared: Shared::new(model, bimanual),
            jaws: [JAW_RESET; 2],
            requests: 0,
            last_request: None,
        }
    }

    /// Where the FSM is.
    pub fn state(&self) -> FsmState {
        self.fsm.state()
    }

    /// Requests a mode. Modes this robot cannot have (single-arm modes without grippers, say)
    /// are refused with [`Refusal::Unavailable`].
    pub fn request(&mut self, mode: Mode) -> Result<(), Refusal> {
        let result = self.take_request(mode);
        self.requests += 1;
        self.last_request = Some(ModeRequest {
            mode,
            refusal: result.as_ref().err().cloned(),
        });
        result
    }

    /// Mode requests taken since the start (accepted or refused).
    pub fn requests(&self) -> u64 {
        self.requests
    }

    /// The last mode request and its outcome.
    pub fn last_request(&self) -> Option<&ModeRequest> {
        self.last_request.as_ref()
    }

    fn take_request(&mut self, to: Mode) -> Result<(), Refusal> {
        // Back to stance, the active mode leaves; any other mode gets a fresh commander.
        let entering = match to {
            Mode::Stance => None,
            _ => Some(
                ActiveMode::new(to, &self.shared)
                    .map_err(|reason| Refusal::Unavailable { mode: to, reason })?,
            ),
        };
        self.fsm.request(to)?;
        if let Some(mode) = entering {
            self.active = mode;
        }
        self.shared.manipulation_path = None;
        self.shared.end_torso_path();
        Ok(())
    }

    /// Sets the manipulation offset: in single-foot mode `x, y, z` move the foot, in
    /// single-gripper mode `x, y, z` move the gripper and `roll, pitch, yaw` turn it (applied in
    /// the world frame), from their poses at mode entry; in loco-manipulation `roll, pitch, yaw`
    /// turn the gripper's orientation target (applied in the heading frame). Clamped to
    /// [`MAX_MANIPULATION_OFFSET`]; reset to zero at each mode entry. A non-finite value is an
    /// error and changes nothing.
    pub fn set_manipulation_offset(&mut self, o: TorsoOffset) -> Result<(), CommandError> {
        finite6("manipulation", &o)?;
        self.shared.manip_target = o.clamped(MAX_MANIPULATION_OFFSET);
        if let Some(b) = self.shared.bimanual.as_mut() {
            b.set_offsets([self.shared.manip_target; 2]);
        }
        Ok(())
    }

    /// Sets the bimanual gripper offsets (right, left): `x, y, z` move each gripper and
    /// `roll, pitch, yaw` turn it (world frame) from its pose on reaching the seat, approached
    /// at [`OFFSET_RATES`] and clamped to [`MAX_BIMANUAL_OFFSET`]; reset to zero at each
    /// stand-up. ([`Self::set_manipulation_offset`] in bimanual mode moves both grippers by
    /// the same offset.) A non-finite value is an error and changes nothing.
    pub fn set_bimanual_offsets(&mut self, o: [TorsoOffset; 2]) -> Result<(), CommandError> {
        finite6("bimanual.right", &o[0])?;
        finite6("bimanual.left", &o[1])?;
        if let Some(b) = self.shared.bimanual.as_mut() {
            b.set_offsets(o.map(|x| x.clamped(MAX_BIMANUAL_OFFSET)));
        }
        Ok(())
    }

    /// The bimanual gripper offset targets (right, left).
    pub fn bimanual_offsets(&self) -> [TorsoOffset; 2] {
        self.shared
            .bimanual
            .as_ref()
            .map_or([TorsoOffset::default(); 2], |b| b.offset_targets())
    }

    /// Adds `d` to the manipulation offset target (a teleop increment), then clamps as
    /// [`Self::set_manipulation_offset`].
    pub fn nudge_manipulation_offset(&mut self, d: TorsoOffset) -> Result<(), CommandError> {
        finite6("manipulation", &d)?;
        self.set_manipulation_offset(self.shared.manip_target + d)
    }

    /// The manipulation offset target now.
    pub fn manipulation_offset(&self) -> TorsoOffset {
        self.shared.manip_target
    }

    /// The manipulation offset the mode tracks now: the target as approached at
    /// [`OFFSET_RATES`] (what the foot or gripper task is given).
    pub fn manipulation_offset_tracked(&self) -> TorsoOffset {
        self.shared.manip_offset
    }

    /// Sets the locomotion velocity (used in locomotion), clamped to
    /// [`crate::mission::MAX_SPEED`]. A non-finite value is an error and changes nothing.
    pub fn set_velocity(&mut self, v: VelocityCommand) -> Result<(), CommandError> {
        for (field, value) in [("vx", v.vx), ("vy", v.vy), ("yaw_rate", v.yaw_rate)] {
            if !value.is_finite() {
                return Err(CommandError::NotFinite { field, value });
            }
        }
        let (mx, my, mw) = MAX_SPEED;
        self.shared.velocity = VelocityCommand {
            vx: v.vx.clamp(-mx, mx),
            vy: v.vy.clamp(-my, my),
            yaw_rate: v.yaw_rate.clamp(-mw, mw),
        };
        Ok(())
    }

    /// Adds `dv` to the velocity command (a teleop increment), then clamps as
    /// [`Self::set_velocity`].
    pub fn nudge_velocity(&mut self, dv: VelocityCommand) -> Result<(), CommandError> {
        let v = self.shared.velocity;
        self.set_velocity(VelocityCommand {
            vx: v.vx + dv.vx,
            vy: v.vy + dv.vy,
            yaw_rate: v.yaw_rate + dv.yaw_rate,
        })
    }

    /// The velocity command now.
    pub fn velocity(&self) -> VelocityCommand {
        self.shared.velocity
    }

    /// Makes the manipulated limb follow `path` (world frame, times from now): the gripper's
    /// pose in single-gripper mode, the foot's position (the path's orientation is ignored) in
    /// single-foot mode, instead of the entry pose plus offset. The limb holds the path's last
    /// pose afterwards; `None` returns to the offset target. Cleared at every mode request.
    pub fn set_manipulation_path(&mut self, path: Option<PoseSpline>) {
        self.shared.manipulation_path = path.map(|p| (p, 0.0));
    }

    /// Makes the torso follow `path` (world frame, times from now) in stance and the
    /// single-arm modes, instead of the anchor plus offset; it holds the path's last pose
    /// afterwards. `None`, or any mode request, ends the path: the torso then holds the pose it
    /// was last commanded (the anchor moves there and the offsets are cleared, so nothing jumps).
    pub fn set_torso_path(&mut self, path: Option<PoseSpline>) {
        self.shared.end_torso_path();
        self.shared.torso_path = path.map(|p| (p, 0.0));
    }

    /// Sets the jaw servo targets `[right, left]`, rad (larger = more open), clamped to
    /// [`JAW_RANGE`]; they hold in every mode until changed. A non-finite value is an error and
    /// changes nothing.
    pub fn set_jaws(&mut self, jaws: [f64; 2]) -> Result<(), CommandError> {
        for (field, value) in [("jaws.right", jaws[0]), ("jaws.left", jaws[1])] {
            if !value.is_finite() {
                return Err(CommandError::NotFinite { field, value });
            }
        }
        self.jaws = jaws.map(|j| j.clamp(JAW_RANGE.0, JAW_RANGE.1));
        Ok(())
    }

    /// The jaw servo targets `[right, left]`, rad.
    pub fn jaws(&self) -> [f64; 2] {
        self.jaws
    }

    /// Sets the torso height for locomotion and loco-manipulation, m above the ground (clamped
    /// to [`crate::locomotion::HEIGHT_RANGE`]; `None`: the height trotting begins at). Going
    /// back to stance keeps the height reached.
    pub fn set_locomotion_height(&mut self, height: Option<f64>) -> Result<(), CommandError> {
        if let Some(h) = height.filter(|h| !h.is_finite()) {
            return Err(CommandError::NotFinite {
                field: "height",
                value: h,
            });
        }
        self.shared.height = height;
        if let Some(gait) = self.active.gait_mut() {
            gait.set_height(height);
        }
        Ok(())
    }

    /// The commanded locomotion height, m (`None`: the height trotting begins at).
    pub fn locomotion_height(&self) -> Option<f64> {
        self.shared.height
    }

    /// Sets the torso offset target (stance and the single-arm modes; approached at
    /// [`OFFSET_RATES`]), clamped to [`crate::mission::MAX_TORSO_OFFSET`]. A non-finite value
    /// is an error and changes nothing.
    pub fn set_torso_offset(&mut self, o: TorsoOffset) -> Result<(), CommandError> {
        finite6("torso", &o)?;
        self.shared.offset_target = o.clamped(MAX_TORSO_OFFSET);
        Ok(())
    }

    /// Adds `d` to the torso offset target (a teleop increment), then clamps as
    /// [`Self::set_torso_offset`].
    pub fn nudge_torso_offset(&mut self, d: TorsoOffset) -> Result<(), CommandError> {
        finite6("torso", &d)?;
        self.set_torso_offset(self.shared.offset_target + d)
    }

    /// The torso offset target now.
    pub fn torso_offset(&self) -> TorsoOffset {
        self.shared.offset_target
    }

    /// The directive for this tick at state `(q, v)` (model convention), `dt` after the last:
    /// the active mode's commander enters, runs or leaves its mode as the FSM state says. Arms
    /// that no mode moves are held folded at [`locoman_model::assets::ARM_RESET_Q`].
    pub fn tick(&mut self, q: &[f64], v: &[f64], dt: f64) -> Directive {
        let mode = self.active.commander();
        let (step, leaving) = match self.fsm.state() {
            FsmState::In(_) => return mode.tick(&mut self.shared, q, v, dt),
            FsmState::Switching {
                to: Mode::Stance, ..
            } => (mode.leave(&mut self.shared, q, v, dt), true),
            FsmState::Switching { .. } => (mode.enter(&mut self.shared, q, v, dt), false),
        };
        match step {
            Step::Running(d) => d,
            Step::Finished(d) => {
                self.fsm.finish_transition();
                if leaving {
                    self.active = ActiveMode::stance();
                }
                d
            }
            Step::Aborted(d) => {
                self.fsm.abort_transition();
                self.active = ActiveMode::stance();
                d
            }
        }
    }
}
