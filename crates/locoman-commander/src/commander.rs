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

use crate::bimanual::{BimanualCommander, BimanualTransitions, Progress};
use crate::directive::Directive;
use crate::fsm::{Fsm, FsmState, Mode, ModeRequest, Refusal, Side};
use crate::mission::{TorsoOffset, JAW_RANGE, JAW_RESET, MAX_SPEED, MAX_TORSO_OFFSET};
use crate::planners::{
    GaitParams, PoseSpline, RaibertParams, SwitchPlanner, SwitchSample, SwitchStart,
};
use crate::switchers::{self, leg_of, Manipulated};
use crate::{LocomotionCommander, VelocityCommand};
use locoman_control::wbic::{OrientationTarget, PointTarget, PoseTarget, WbcCommand};
use locoman_dynamics::algorithm::kinematics;
use locoman_dynamics::Data;
use locoman_model::assets::ARM_RESET_Q;
use locoman_model::spatial::{
    exp_so3, log_so3, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Mat3, Vec3,
};
use locoman_model::{FrameIndex, Model, RobotLayout};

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

/// Loco-manipulation state: the gripper's start rotation and its target in the heading frame.
struct LocoManipulation {
    elapsed: f64,
    start_w: Mat3,
    heading_yaw: f64,
    target_h: Mat3,
    exit_arm_q: Option<[[f64; 3]; 2]>,
}

/// Frames and joint slots the single-arm modes need.
struct Limbs {
    feet: [FrameIndex; 4],
    eefs: [FrameIndex; 2],
    /// `q` index of each arm's joints 1..3.
    arm_q: [[usize; 3]; 2],
}

/// Measured feet (FR, FL, RR, RL; world, m), gripper poses (right, left; world) and arm
/// joints (rad).
type LimbState = ([Vec3; 4], [(Vec3, Mat3); 2], [[f64; 3]; 2]);

/// State of a single-arm mode (and of its switches).
struct Manipulation {
    what: Manipulated,
    side: Side,
    planner: Option<SwitchPlanner>,
    /// Torso pose of the mode (x y z roll pitch yaw, world).
    torso: [f64; 6],
    stance_height: f64,
    foot_home: Vec3,
    gripper_home: (Vec3, Mat3),
}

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

/// The commander (see the module doc).
pub struct Commander {
    model: Model,
    data: Data,
    q_scratch: Vec<f64>,
    limbs: Option<Limbs>,
    manipulation: Option<Manipulation>,
    loco_manipulation: Option<LocoManipulation>,
    manip_target: TorsoOffset,
    manip_offset: TorsoOffset,
    manip_rate: TorsoOffset,
    manipulation_path: Option<(PoseSpline, f64)>,
    jaws: [f64; 2],
    torso_path: Option<(PoseSpline, f64)>,
    fsm: Fsm,
    /// Mode requests taken so far, and the last one with its outcome.
    requests: u64,
    last_request: Option<ModeRequest>,
    locomotion: Option<LocomotionCommander>,
    anchor: Option<(Vec3, f64)>,
    offset_target: TorsoOffset,
    offset: TorsoOffset,
    offset_rate: TorsoOffset,
    velocity: VelocityCommand,
    height: Option<f64>,
    stopping_for: f64,
    bimanual: Option<BimanualCommander>,
}

impl Commander {
    /// A commander in stance.
    pub fn new(model: &Model) -> Self {
        let limbs = RobotLayout::from_model(model).ok().and_then(|layout| {
            let arms = layout.arms().ok()?;
            Some(Limbs {
                feet: layout.feet(),
                eefs: arms.each_ref().map(|a| a.gripper),
                arm_q: arms.each_ref().map(|a| a.q),
            })
        });
        Self {
            model: model.clone(),
            data: Data::new(model),
            q_scratch: vec![0.0; model.nq],
            limbs,
            manipulation: None,
            loco_manipulation: None,
            manip_target: TorsoOffset::default(),
            manip_offset: TorsoOffset::default(),
            manip_rate: TorsoOffset::default(),
            manipulation_path: None,
            jaws: [JAW_RESET; 2],
            torso_path: None,
            fsm: Fsm::new(),
            requests: 0,
            last_request: None,
            locomotion: None,
            anchor: None,
            offset_target: TorsoOffset::default(),
            offset: TorsoOffset::default(),
            offset_rate: TorsoOffset::default(),
            velocity: VelocityCommand::default(),
            height: None,
            stopping_for: 0.0,
            bimanual: BimanualTransitions::embedded(model)
                .ok()
                .and_then(|t| BimanualCommander::new(model, t)),
        }
    }

    /// Where the FSM is.
    pub fn state(&self) -> FsmState {
        self.fsm.state()
    }

    /// Requests a mode. Single-arm modes need a model with feet, grippers and arms
    /// ([`Refusal::Unavailable`] otherwise).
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

    fn take_request(&mut self, mode: Mode) -> Result<(), Refusal> {
        let to = mode;
        if matches!(
            to,
            Mode::SingleFoot(_) | Mode::SingleGripper(_) | Mode::LocoManipulation
        ) && self.limbs.is_none()
        {
            return Err(Refusal::Unavailable {
                mode: to,
                reason: format!("robot `{}` has no grippers", self.model.name),
            });
        }
        if to == Mode::Bimanual && (self.limbs.is_none() || self.bimanual.is_none()) {
            return Err(Refusal::Unavailable {
                mode: to,
                reason: "the model lacks the legs, arms or grippers the stand-up drives".into(),
            });
        }
        self.fsm.request(to)?;
        self.stopping_for = 0.0;
        self.manipulation_path = None;
        self.end_torso_path();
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
        self.manip_target = o.clamped(MAX_MANIPULATION_OFFSET);
        if let Some(b) = self.bimanual.as_mut() {
            b.set_offsets([self.manip_target; 2]);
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
        if let Some(b) = self.bimanual.as_mut() {
            b.set_offsets(o.map(|x| x.clamped(MAX_BIMANUAL_OFFSET)));
        }
        Ok(())
    }

    /// The bimanual gripper offset targets (right, left).
    pub fn bimanual_offsets(&self) -> [TorsoOffset; 2] {
        self.bimanual
            .as_ref()
            .map_or([TorsoOffset::default(); 2], |b| b.offset_targets())
    }

    /// Adds `d` to the manipulation offset target (a teleop increment), then clamps as
    /// [`Self::set_manipulation_offset`].
    pub fn nudge_manipulation_offset(&mut self, d: TorsoOffset) -> Result<(), CommandError> {
        finite6("manipulation", &d)?;
        self.set_manipulation_offset(self.manip_target + d)
    }

    /// The manipulation offset target now.
    pub fn manipulation_offset(&self) -> TorsoOffset {
        self.manip_target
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
        self.velocity = VelocityCommand {
            vx: v.vx.clamp(-mx, mx),
            vy: v.vy.clamp(-my, my),
            yaw_rate: v.yaw_rate.clamp(-mw, mw),
        };
        Ok(())
    }

    /// Adds `dv` to the velocity command (a teleop increment), then clamps as
    /// [`Self::set_velocity`].
    pub fn nudge_velocity(&mut self, dv: VelocityCommand) -> Result<(), CommandError> {
        let v = self.velocity;
        self.set_velocity(VelocityCommand {
            vx: v.vx + dv.vx,
            vy: v.vy + dv.vy,
            yaw_rate: v.yaw_rate + dv.yaw_rate,
        })
    }

    /// The velocity command now.
    pub fn velocity(&self) -> VelocityCommand {
        self.velocity
    }

    /// Makes the manipulated limb follow `path` (world frame, times from now): the gripper's
    /// pose in single-gripper mode, the foot's position (the path's orientation is ignored) in
    /// single-foot mode, instead of the entry pose plus offset. The limb holds the path's last
    /// pose afterwards; `None` returns to the offset target. Cleared at every mode request.
    pub fn set_manipulation_path(&mut self, path: Option<PoseSpline>) {
        self.manipulation_path = path.map(|p| (p, 0.0));
    }

    /// Makes the torso follow `path` (world frame, times from now) in stance and the
    /// single-arm modes, instead of the anchor plus offset; it holds the path's last pose
    /// afterwards. `None`, or any mode request, ends the path: the torso then holds the pose it
    /// was last commanded (the anchor moves there and the offsets are cleared, so nothing jumps).
    pub fn set_torso_path(&mut self, path: Option<PoseSpline>) {
        self.end_torso_path();
        self.torso_path = path.map(|p| (p, 0.0));
    }

    /// Ends a torso path, re-anchoring stance at the pose last sampled from it.
    fn end_torso_path(&mut self) {
        if let Some((path, t)) = self.torso_path.take() {
            let pose = path.sample(t + path.span().0);
            let rpy = matrix_to_rpy(&pose.orientation.rotation);
            self.anchor_stance(pose.position.position, rpy.z);
            let hold = TorsoOffset {
                roll: rpy.x,
                pitch: rpy.y,
                ..TorsoOffset::default()
            };
            self.offset = hold;
            self.offset_target = hold;
        }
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
        self.height = height;
        if let Some(l) = self.locomotion.as_mut() {
            l.set_height(height);
        }
        Ok(())
    }

    /// The commanded locomotion height, m (`None`: the height trotting begins at).
    pub fn locomotion_height(&self) -> Option<f64> {
        self.height
    }

    /// Sets the torso offset target (stance and the single-arm modes; approached at
    /// [`OFFSET_RATES`]), clamped to [`crate::mission::MAX_TORSO_OFFSET`]. A non-finite value
    /// is an error and changes nothing.
    pub fn set_torso_offset(&mut self, o: TorsoOffset) -> Result<(), CommandError> {
        finite6("torso", &o)?;
        self.offset_target = o.clamped(MAX_TORSO_OFFSET);
        Ok(())
    }

    /// Adds `d` to the torso offset target (a teleop increment), then clamps as
    /// [`Self::set_torso_offset`].
    pub fn nudge_torso_offset(&mut self, d: TorsoOffset) -> Result<(), CommandError> {
        finite6("torso", &d)?;
        self.set_torso_offset(self.offset_target + d)
    }

    /// The torso offset target now.
    pub fn torso_offset(&self) -> TorsoOffset {
        self.offset_target
    }

    fn approach(&mut self, dt: f64) {
        approach(
            &mut self.offset,
            &mut self.offset_rate,
            self.offset_target,
            dt,
        );
        approach(
            &mut self.manip_offset,
            &mut self.manip_rate,
            self.manip_target,
            dt,
        );
    }

    fn stance_command(&mut self, q: &[f64], dt: f64, arms: [OrientationTarget; 2]) -> WbcCommand {
        let torso = self.torso_target(q, dt);
        WbcCommand::stance(&torso, arms)
    }

    /// The torso target (anchor + offset) as x y z roll pitch yaw, without advancing.
    fn torso_pose6(&self, q: &[f64]) -> [f64; 6] {
        let (p0, yaw0) = self.anchor.unwrap_or_else(|| {
            (
                Vec3::new(q[0], q[1], q[2]),
                matrix_to_rpy(&quat_xyzw_to_matrix(q[3], q[4], q[5], q[6])).z,
            )
        });
        let o = self.offset;
        let p = p0 + rpy_to_matrix(0.0, 0.0, yaw0) * Vec3::new(o.x, o.y, o.z);
        [p.x, p.y, p.z, o.roll, o.pitch, yaw0 + o.yaw]
    }

    /// The stance-style torso target: the torso path if one is set, else anchor plus the
    /// approached offset.
    fn torso_target(&mut self, q: &[f64], dt: f64) -> PoseTarget {
        if let Some((path, t)) = self.torso_path.as_mut() {
            *t += dt;
            return path.sample(*t + path.span().0);
        }
        let (p0, yaw0) = *self.anchor.get_or_insert_with(|| {
            (
                Vec3::new(q[0], q[1], q[2]),
                matrix_to_rpy(&quat_xyzw_to_matrix(q[3], q[4], q[5], q[6])).z,
            )
        });
        self.approach(dt);
        let heading = rpy_to_matrix(0.0, 0.0, yaw0);
        let (o, r) = (self.offset, self.offset_rate);
        let rotation: Mat3 = heading * rpy_to_matrix(o.roll, o.pitch, o.yaw);
        PoseTarget {
            position: PointTarget {
                position: p0 + heading * Vec3::new(o.x, o.y, o.z),
                velocity: heading * Vec3::new(r.x, r.y, r.z),
                acceleration: Vec3::zeros(),
            },
            // Small-angle feed-forward of the offset rates.
            orientation: OrientationTarget {
                rotation,
                angular_velocity: heading * Vec3::new(r.roll, r.pitch, r.yaw),
                angular_acceleration: Vec3::zeros(),
            },
        }
    }

    /// Forward kinematics of `q` with the arms at `arm_q` (`None`: as in `q`).
    fn fk(&mut self, q: &[f64], arm_q: Option<[[f64; 3]; 2]>) -> bool {
        self.q_scratch.copy_from_slice(q);
        if let (Some(l), Some(a)) = (&self.limbs, arm_q) {
            for (slots, values) in l.arm_q.iter().zip(a.iter()) {
                for (slot, value) in slots.iter().zip(values.iter()) {
                    self.q_scratch[*slot] = *value;
                }
            }
        }
        kinematics::forward_kinematics(&self.model, &mut self.data, &self.q_scratch).is_ok()
    }

    /// World pose of a frame after [`Self::fk`].
    fn frame_pose(&self, frame: FrameIndex) -> (Vec3, Mat3) {
        let f = &self.model.frames[frame];
        let m = &self.data.o_m_i[f.parent_joint];
        (
            m.act_point(&f.placement.translation),
            m.rotation * f.placement.rotation,
        )
    }

    /// Orientation targets that hold both arms at joint angles `arm_q` (their legs as in `q`).
    fn arms_at(
        &mut self,
        q: &[f64],
        arm_q: [[f64; 3]; 2],
        fallback: [OrientationTarget; 2],
    ) -> [OrientationTarget; 2] {
        let Some(eefs) = self.limbs.as_ref().map(|l| l.eefs) else {
            return fallback;
        };
        if !self.fk(q, Some(arm_q)) {
            return fallback;
        }
        [
            OrientationTarget::hold(self.frame_pose(eefs[0]).1),
            OrientationTarget::hold(self.frame_pose(eefs[1]).1),
        ]
    }

    /// Measured feet (FR, FL, RR, RL), grippers and arm joints at `q`.
    fn limbs_at(&mut self, q: &[f64]) -> Option<LimbState> {
        let (feet, eefs, idx) = {
            let l = self.limbs.as_ref()?;
            (l.feet, l.eefs, l.arm_q)
        };
        if !self.fk(q, None) {
            return None;
        }
        let f = feet.map(|f| self.frame_pose(f).0);
        let e = eefs.map(|e| self.frame_pose(e));
        let a = idx.map(|j| j.map(|i| q[i]));
        Some((f, e, a))
    }

    /// The command for a switch-table sample.
    fn switch_command(
        &mut self,
        q: &[f64],
        side: Side,
        s: &SwitchSample,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        let t = s.torso;
        let torso = PoseTarget {
            position: PointTarget {
                position: Vec3::new(t[0][0], t[0][1], t[0][2]),
                velocity: Vec3::new(t[1][0], t[1][1], t[1][2]),
                acceleration: Vec3::new(t[2][0], t[2][1], t[2][2]),
            },
            orientation: OrientationTarget {
                rotation: rpy_to_matrix(t[0][3], t[0][4], t[0][5]),
                angular_velocity: Vec3::new(t[1][3], t[1][4], t[1][5]),
                angular_acceleration: Vec3::new(t[2][3], t[2][4], t[2][5]),
            },
        };
        let held = self.arms_at(q, s.arm_q, arms);
        if s.foot_lifted {
            let foot = PointTarget {
                position: s.foot[0],
                velocity: s.foot[1],
                acceleration: s.foot[2],
            };
            WbcCommand::single_foot(&torso, leg_of(side), foot, held)
        } else {
            WbcCommand::stance(&torso, held)
        }
    }

    /// The right gripper's loco-manipulation target now (world), with the left arm as given.
    fn loco_manipulation_arms(
        &mut self,
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> [OrientationTarget; 2] {
        approach(
            &mut self.manip_offset,
            &mut self.manip_rate,
            self.manip_target,
            dt,
        );
        let (Some(lm), Some(l)) = (self.loco_manipulation.as_ref(), self.locomotion.as_ref())
        else {
            return arms;
        };
        let (_, yaw) = l.torso_target();
        let heading = rpy_to_matrix(0.0, 0.0, yaw);
        let o = self.manip_offset;
        let r = self.manip_rate;
        [
            OrientationTarget {
                rotation: heading * rpy_to_matrix(o.roll, o.pitch, o.yaw) * lm.target_h,
                angular_velocity: Vec3::new(0.0, 0.0, self.velocity.yaw_rate)
                    + heading * Vec3::new(r.roll, r.pitch, r.yaw),
                angular_acceleration: Vec3::zeros(),
            },
            arms[1],
        ]
    }

    /// Stance → loco-manipulation: slerp the right gripper to its target on four feet, then
    /// start the gait.
    fn enter_loco_manipulation(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        if self.loco_manipulation.is_none() {
            let Some((_, eefs, _)) = self.limbs_at(q) else {
                self.fsm.finish_transition();
                return self.stance_command(q, dt, arms);
            };
            let yaw = self.torso_pose6(q)[5];
            let [r, p, y] = LOCO_MANIPULATION_GRIPPER_RPY;
            self.loco_manipulation = Some(LocoManipulation {
                elapsed: 0.0,
                start_w: eefs[0].1,
                heading_yaw: yaw,
                target_h: rpy_to_matrix(r, p, y),
                exit_arm_q: None,
            });
        }
        let (move_s, hold_s) = LOCO_MANIPULATION_ENTRY_S;
        let lm = self.loco_manipulation.as_mut().expect("set above");
        lm.elapsed += dt;
        let phi = (lm.elapsed / move_s).min(1.0);
        let target_w = rpy_to_matrix(0.0, 0.0, lm.heading_yaw) * lm.target_h;
        let delta = log_so3(&(target_w * lm.start_w.transpose()));
        let rate = if phi < 1.0 {
            delta / move_s
        } else {
            Vec3::zeros()
        };
        let gripper = OrientationTarget {
            rotation: exp_so3(&(delta * phi)) * lm.start_w,
            angular_velocity: rate,
            angular_acceleration: Vec3::zeros(),
        };
        let done = lm.elapsed >= move_s + hold_s;
        let cmd = self.stance_command(q, dt, [gripper, arms[1]]);
        if done {
            self.manip_offset = TorsoOffset::default();
            self.manip_target = TorsoOffset::default();
            self.start_gait();
            self.fsm.finish_transition();
            self.anchor = None;
            let arms = self.loco_manipulation_arms(dt, arms);
            if let Some(l) = self.locomotion.as_mut() {
                return l.command(q, v, dt, self.velocity, arms);
            }
        }
        cmd
    }

    /// Loco-manipulation → stance: stop as locomotion does, blending the right arm's joints to
    /// their reset angles.
    fn leave_loco_manipulation(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        self.stopping_for += dt;
        let measured = self.limbs_at(q).map(|(_, _, a)| a);
        let start = match self.loco_manipulation.as_mut() {
            Some(lm) => *lm.exit_arm_q.get_or_insert(measured.unwrap_or(ARM_RESET_Q)),
            None => ARM_RESET_Q,
        };
        let ratio = (self.stopping_for / LOCO_MANIPULATION_ARM_BLEND_S).min(1.0);
        let (smooth, _, _) = crate::planners::bezier_profile(ratio);
        let mut blended = ARM_RESET_Q;
        for (b, s) in blended[0].iter_mut().zip(start[0].iter()) {
            *b = s + smooth * (*b - s);
        }
        let held = self.arms_at(q, blended, arms);
        self.stop_trotting(q, v, dt, held, ratio >= 1.0, arms)
    }

    /// Locomotion or loco-manipulation → stance, after `stopping_for` was advanced: trots on the
    /// spot at zero velocity with the arms at `held`; once `ready`, at least [`STOP_SETTLE_S`]
    /// in, the tracked velocity ramped down to rest and at an instant with four feet down, anchors stance at the gait's torso target (no
    /// jump) and returns the stance command with `arms`.
    fn stop_trotting(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        held: [OrientationTarget; 2],
        ready: bool,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        let Some(l) = self.locomotion.as_mut() else {
            self.loco_manipulation = None;
            self.fsm.finish_transition();
            return self.stance_command(q, dt, arms);
        };
        let cmd = l.command(q, v, dt, VelocityCommand::default(), held);
        let at_rest = l.tracked_velocity() == VelocityCommand::default();
        if ready && self.stopping_for >= STOP_SETTLE_S && at_rest && l.all_feet_down() {
            let (p, yaw) = l.torso_target();
            self.anchor_stance(p, yaw);
            self.locomotion = None;
            self.loco_manipulation = None;
            self.fsm.finish_transition();
            return self.stance_command(q, dt, arms);
        }
        cmd
    }

    /// Anchors stance at torso position `p` (world, m) and heading `yaw` (rad), offsets cleared.
    fn anchor_stance(&mut self, p: Vec3, yaw: f64) {
        self.anchor = Some((p, yaw));
        self.offset = TorsoOffset::default();
        self.offset_target = TorsoOffset::default();
    }

    /// Clears the stance anchor and offsets: stance anchors afresh at the next tick's pose.
    fn unanchor_stance(&mut self) {
        self.anchor = None;
        self.offset = TorsoOffset::default();
        self.offset_target = TorsoOffset::default();
    }

    /// Starts the gait: a fresh locomotion commander at the commanded height.
    fn start_gait(&mut self) {
        self.locomotion =
            LocomotionCommander::new(&self.model, GaitParams::default(), RaibertParams::default());
        if let Some(l) = self.locomotion.as_mut() {
            l.set_height(self.height);
        }
    }

    /// Stance → single foot / gripper: runs the entry table, then settles in the mode.
    fn enter_manipulation(
        &mut self,
        q: &[f64],
        dt: f64,
        what: Manipulated,
        side: Side,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        if self.manipulation.is_none() {
            let torso = self.torso_pose6(q);
            let Some((feet, _, arm_q)) = self.limbs_at(q) else {
                self.fsm.finish_transition();
                return self.stance_command(q, dt, arms);
            };
            let foot = feet[leg_of(side)];
            let start = SwitchStart { torso, foot, arm_q };
            self.manipulation = Some(Manipulation {
                what,
                side,
                planner: Some(SwitchPlanner::new(
                    start,
                    switchers::enter(what, side, torso, foot),
                )),
                torso,
                stance_height: torso[2],
                foot_home: foot,
                gripper_home: (Vec3::zeros(), Mat3::identity()),
            });
        }
        let sample = match self.manipulation.as_mut().and_then(|m| m.planner.as_mut()) {
            Some(p) => p.step(dt),
            None => return self.stance_command(q, dt, arms),
        };
        let cmd = self.switch_command(q, side, &sample, arms);
        if sample.finished {
            let gripper = self.limbs_at(q).map(|(_, e, _)| e[leg_of(side)]);
            let t = sample.torso[0];
            if let Some(m) = self.manipulation.as_mut() {
                m.planner = None;
                m.torso = t;
                m.foot_home = sample.foot[0];
                if let Some(g) = gripper {
                    m.gripper_home = g;
                }
            }
            self.anchor_stance(Vec3::new(t[0], t[1], t[2]), t[5]);
            self.manip_offset = TorsoOffset::default();
            self.manip_target = TorsoOffset::default();
            self.fsm.finish_transition();
        }
        cmd
    }

    /// In a single-arm mode: torso as in stance around the mode's pose, foot or gripper at its
    /// entry pose plus the manipulation offset.
    fn manipulation_command(
        &mut self,
        q: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        let torso = self.torso_target(q, dt);
        let Some(m) = self.manipulation.as_ref() else {
            return WbcCommand::stance(&torso, arms);
        };
        let (o, r) = (self.manip_offset, self.manip_rate);
        let leg = leg_of(m.side);
        match m.what {
            Manipulated::Foot if self.manipulation_path.is_some() => {
                let (path, t) = self.manipulation_path.as_mut().expect("checked");
                *t += dt;
                let foot = path.sample(*t + path.span().0).position;
                WbcCommand::single_foot(&torso, leg, foot, arms)
            }
            Manipulated::Foot => {
                let foot = PointTarget {
                    position: m.foot_home + Vec3::new(o.x, o.y, o.z),
                    velocity: Vec3::new(r.x, r.y, r.z),
                    acceleration: Vec3::zeros(),
                };
                WbcCommand::single_foot(&torso, leg, foot, arms)
            }
            Manipulated::Gripper if self.manipulation_path.is_some() => {
                let (path, t) = self.manipulation_path.as_mut().expect("checked");
                *t += dt;
                let gripper = path.sample(*t + path.span().0);
                WbcCommand::single_gripper(&torso, leg, &gripper, arms[1 - leg])
            }
            Manipulated::Gripper => {
                let gripper = offset_pose(m.gripper_home, o, r);
                WbcCommand::single_gripper(&torso, leg, &gripper, arms[1 - leg])
            }
        }
    }

    /// Single foot / gripper → stance: runs the exit table, then anchors stance where it ends.
    fn leave_manipulation(
        &mut self,
        q: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        let needs_plan = self
            .manipulation
            .as_ref()
            .is_some_and(|m| m.planner.is_none());
        if needs_plan {
            let torso_now = self.torso_pose6(q);
            let limbs = self.limbs_at(q);
            if let (Some(m), Some((feet, _, arm_q))) = (self.manipulation.as_mut(), limbs) {
                let start = SwitchStart {
                    torso: torso_now,
                    foot: feet[leg_of(m.side)],
                    arm_q,
                };
                let table =
                    switchers::leave(m.what, m.side, torso_now, m.torso, m.stance_height, feet);
                m.planner = Some(SwitchPlanner::new(start, table));
            }
        }
        let Some((side, sample)) = self
            .manipulation
            .as_mut()
            .and_then(|m| Some((m.side, m.planner.as_mut()?.step(dt))))
        else {
            self.manipulation = None;
            self.fsm.finish_transition();
            return self.stance_command(q, dt, arms);
        };
        let cmd = self.switch_command(q, side, &sample, arms);
        if sample.finished {
            let t = sample.torso[0];
            self.anchor_stance(Vec3::new(t[0], t[1], t[2]), t[5]);
            self.manipulation = None;
            self.fsm.finish_transition();
        }
        cmd
    }

    /// The controller command for this tick at state `(q, v)` (model convention), `dt` after the
    /// last. Arms that no mode moves are held folded at
    /// [`locoman_model::assets::ARM_RESET_Q`].
    pub fn tick(&mut self, q: &[f64], v: &[f64], dt: f64) -> Directive {
        match self.fsm.state() {
            FsmState::Switching {
                from: Mode::Stance,
                to: Mode::Bimanual,
            } => return self.stand_up(q, v, dt),
            FsmState::In(Mode::Bimanual) => {
                if let Some(b) = self.bimanual.as_mut() {
                    return b.seated(dt, approach);
                }
            }
            FsmState::Switching {
                from: Mode::Bimanual,
                to: Mode::Stance,
            } => return self.sit_down(q, v, dt),
            _ => {}
        }
        let folded = self.arms_at(
            q,
            ARM_RESET_Q,
            [OrientationTarget::hold(Mat3::identity()); 2],
        );
        Directive::WholeBody(self.tick_with(q, v, dt, folded))
    }

    /// Stance → bimanual: the stand-up; seated on success, back in stance if the rise failed.
    fn stand_up(&mut self, q: &[f64], v: &[f64], dt: f64) -> Directive {
        let Some(b) = self.bimanual.as_mut() else {
            self.fsm.abort_transition();
            return self.tick(q, v, dt);
        };
        if b.is_idle() {
            b.start_stand_up(q);
            self.manip_target = TorsoOffset::default();
            b.set_offsets([TorsoOffset::default(); 2]);
        }
        let (directive, progress) = b.tick(q, dt);
        match progress {
            Progress::Seated => {
                let grippers = self.limbs_at(q).map(|(_, e, _)| e);
                if let (Some(b), Some(homes)) = (self.bimanual.as_mut(), grippers) {
                    b.seat(homes);
                }
                self.fsm.finish_transition();
            }
            Progress::Failed => {
                self.fsm.abort_transition();
                self.unanchor_stance();
            }
            Progress::Running | Progress::Down => {}
        }
        directive
    }

    /// Bimanual → stance: the sit-down; stance anchored where it ends.
    fn sit_down(&mut self, q: &[f64], v: &[f64], dt: f64) -> Directive {
        let Some(b) = self.bimanual.as_mut() else {
            self.fsm.finish_transition();
            return self.tick(q, v, dt);
        };
        if b.is_in_seat() {
            b.start_sit_down(q);
        }
        let (directive, progress) = b.tick(q, dt);
        if progress == Progress::Down {
            self.fsm.finish_transition();
            self.unanchor_stance();
        }
        directive
    }

    /// [`Self::tick`] with `arms` holding the arms no mode moves.
    fn tick_with(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        match self.fsm.state() {
            FsmState::In(Mode::Stance) => self.stance_command(q, dt, arms),
            FsmState::Switching {
                from: Mode::Stance,
                to: Mode::Locomotion,
            } => {
                self.start_gait();
                self.fsm.finish_transition();
                self.anchor = None;
                self.tick_with(q, v, dt, arms)
            }
            FsmState::In(Mode::Locomotion) => match self.locomotion.as_mut() {
                Some(l) => l.command(q, v, dt, self.velocity, arms),
                None => self.stance_command(q, dt, arms),
            },
            FsmState::Switching {
                from: Mode::Locomotion,
                to: Mode::Stance,
            } => {
                self.stopping_for += dt;
                self.stop_trotting(q, v, dt, arms, true, arms)
            }
            FsmState::Switching {
                from: Mode::Stance,
                to: Mode::SingleFoot(side),
            } => self.enter_manipulation(q, dt, Manipulated::Foot, side, arms),
            FsmState::Switching {
                from: Mode::Stance,
                to: Mode::SingleGripper(side),
            } => self.enter_manipulation(q, dt, Manipulated::Gripper, side, arms),
            FsmState::Switching {
                from: Mode::Stance,
                to: Mode::LocoManipulation,
            } => self.enter_loco_manipulation(q, v, dt, arms),
            FsmState::In(Mode::LocoManipulation) => {
                let arms = self.loco_manipulation_arms(dt, arms);
                match self.locomotion.as_mut() {
                    Some(l) => l.command(q, v, dt, self.velocity, arms),
                    None => self.stance_command(q, dt, arms),
                }
            }
            FsmState::Switching {
                from: Mode::LocoManipulation,
                to: Mode::Stance,
            } => self.leave_loco_manipulation(q, v, dt, arms),
            FsmState::In(Mode::SingleFoot(_) | Mode::SingleGripper(_)) => {
                self.manipulation_command(q, dt, arms)
            }
            FsmState::Switching {
                from: Mode::SingleFoot(_) | Mode::SingleGripper(_),
                to: Mode::Stance,
            } => self.leave_manipulation(q, dt, arms),
            // Modes without a commander yet are refused at request time; nothing reaches here.
            _ => {
                self.fsm.finish_transition();
                self.stance_command(q, dt, arms)
            }
        }
    }
}

/// The 6D target `home` moved by offset `o` (translation added, rotation `rpy(o) · R` applied
/// in the world frame), with the offset's `rate` fed forward (small-angle).
pub(crate) fn offset_pose(home: (Vec3, Mat3), o: TorsoOffset, rate: TorsoOffset) -> PoseTarget {
    let (p, rot) = home;
    PoseTarget {
        position: PointTarget {
            position: p + Vec3::new(o.x, o.y, o.z),
            velocity: Vec3::new(rate.x, rate.y, rate.z),
            acceleration: Vec3::zeros(),
        },
        orientation: OrientationTarget {
            rotation: rpy_to_matrix(o.roll, o.pitch, o.yaw) * rot,
            angular_velocity: Vec3::new(rate.roll, rate.pitch, rate.yaw),
            angular_acceleration: Vec3::zeros(),
        },
    }
}

/// Moves `cur` towards `target` at most [`OFFSET_RATES`] (m/s, rad/s) and records the rate.
fn approach(cur: &mut TorsoOffset, rate: &mut TorsoOffset, target: TorsoOffset, dt: f64) {
    let step = |cur: &mut f64, rate: &mut f64, target: f64, max: f64| {
        let d = (target - *cur).clamp(-max * dt, max * dt);
        *cur += d;
        *rate = if dt > 0.0 { d / dt } else { 0.0 };
    };
    let (lin, ang) = OFFSET_RATES;
    step(&mut cur.x, &mut rate.x, target.x, lin);
    step(&mut cur.y, &mut rate.y, target.y, lin);
    step(&mut cur.z, &mut rate.z, target.z, lin);
    step(&mut cur.roll, &mut rate.roll, target.roll, ang);
    step(&mut cur.pitch, &mut rate.pitch, target.pitch, ang);
    step(&mut cur.yaw, &mut rate.yaw, target.yaw, ang);
}
