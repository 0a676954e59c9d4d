//! What every mode commander reads and writes: the robot's kinematics, the stance torso target
//! (anchor plus the approached offset, or a torso path), the manipulation offset, the
//! velocity and height commands, and the bimanual commander. The [`crate::Commander`]'s setters
//! write these; the mode commanders of [`super`] turn them into controller commands.

use super::Step;
use crate::bimanual::BimanualCommander;
use crate::commander::OFFSET_RATES;
use crate::directive::Directive;
use crate::fsm::Side;
use crate::mission::TorsoOffset;
use crate::planners::{GaitParams, PoseSpline, RaibertParams, SwitchSample};
use crate::{LocomotionCommander, VelocityCommand};
use locoman_control::wbic::{OrientationTarget, PointTarget, PoseTarget, WbcCommand};
use locoman_dynamics::algorithm::kinematics;
use locoman_dynamics::Data;
use locoman_model::assets::ARM_RESET_Q;
use locoman_model::spatial::{matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Mat3, Vec3};
use locoman_model::{FrameIndex, Model, RobotLayout};

/// Frames and joint slots the single-arm modes need (from the model's layout).
pub(crate) struct Limbs {
    pub feet: [FrameIndex; 4],
    pub eefs: [FrameIndex; 2],
    /// `q` index of each arm's joints 1..3.
    pub arm_q: [[usize; 3]; 2],
}

/// Measured feet (FR, FL, RR, RL; world, m), gripper poses (right, left; world) and arm
/// joints (rad).
pub(crate) type LimbState = ([Vec3; 4], [(Vec3, Mat3); 2], [[f64; 3]; 2]);

/// The state shared by the mode commanders (see the module doc).
pub(crate) struct Shared {
    pub model: Model,
    data: Data,
    q_scratch: Vec<f64>,
    /// `None` for a model without grippers: the single-arm modes are refused.
    pub limbs: Option<Limbs>,
    /// `None` for a model the stand-up cannot drive: bimanual is refused.
    pub bimanual: Option<BimanualCommander>,
    /// Manipulation offset: target, value approached at [`OFFSET_RATES`], rate.
    pub manip_target: TorsoOffset,
    pub manip_offset: TorsoOffset,
    pub manip_rate: TorsoOffset,
    /// The operator's path for the manipulated limb and the time along it, s.
    pub manipulation_path: Option<(PoseSpline, f64)>,
    /// The operator's torso path and the time along it, s.
    pub torso_path: Option<(PoseSpline, f64)>,
    /// Stance anchor: torso position (world, m) and heading (rad); `None` anchors afresh at
    /// the next tick's pose.
    pub anchor: Option<(Vec3, f64)>,
    /// Torso offset: target, value approached at [`OFFSET_RATES`], rate.
    pub offset_target: TorsoOffset,
    pub offset: TorsoOffset,
    pub offset_rate: TorsoOffset,
    pub velocity: VelocityCommand,
    pub height: Option<f64>,
}

impl Shared {
    pub fn new(model: &Model, bimanual: Option<BimanualCommander>) -> Self {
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
            bimanual,
            manip_target: TorsoOffset::default(),
            manip_offset: TorsoOffset::default(),
            manip_rate: TorsoOffset::default(),
            manipulation_path: None,
            torso_path: None,
            anchor: None,
            offset_target: TorsoOffset::default(),
            offset: TorsoOffset::default(),
            offset_rate: TorsoOffset::default(),
            velocity: VelocityCommand::default(),
            height: None,
        }
    }

    /// A fresh gait at the commanded height (`None` for a model without legs).
    pub fn new_gait(&self) -> Option<LocomotionCommander> {
        let mut gait =
            LocomotionCommander::new(&self.model, GaitParams::default(), RaibertParams::default())?;
        gait.set_height(self.height);
        Some(gait)
    }

    /// Clears the manipulation offset (target and value).
    pub fn reset_manipulation_offset(&mut self) {
        self.manip_offset = TorsoOffset::default();
        self.manip_target = TorsoOffset::default();
    }

    /// Advances the manipulation offset towards its target by one tick.
    pub fn approach_manipulation(&mut self, dt: f64) {
        approach(
            &mut self.manip_offset,
            &mut self.manip_rate,
            self.manip_target,
            dt,
        );
    }

    fn approach(&mut self, dt: f64) {
        approach(
            &mut self.offset,
            &mut self.offset_rate,
            self.offset_target,
            dt,
        );
        self.approach_manipulation(dt);
    }

    /// The stance command: the torso at [`Self::torso_target`], the arms at `arms`.
    pub fn stance_command(
        &mut self,
        q: &[f64],
        dt: f64,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        let torso = self.torso_target(q, dt);
        WbcCommand::stance(&torso, arms)
    }

    /// [`Self::stance_command`] with the arms folded, as a directive.
    pub fn stance_directive(&mut self, q: &[f64], dt: f64) -> Directive {
        let arms = self.folded_arms(q);
        Directive::WholeBody(self.stance_command(q, dt, arms))
    }

    /// The torso target (anchor + offset) as x y z roll pitch yaw, without advancing.
    pub fn torso_pose6(&self, q: &[f64]) -> [f64; 6] {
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
    pub fn torso_target(&mut self, q: &[f64], dt: f64) -> PoseTarget {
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

    /// Ends a torso path, re-anchoring stance at the pose last sampled from it.
    pub fn end_torso_path(&mut self) {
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

    /// Anchors stance at torso position `p` (world, m) and heading `yaw` (rad), offsets cleared.
    pub fn anchor_stance(&mut self, p: Vec3, yaw: f64) {
        self.anchor = Some((p, yaw));
        self.offset = TorsoOffset::default();
        self.offset_target = TorsoOffset::default();
    }

    /// Clears the stance anchor and offsets: stance anchors afresh at the next tick's pose.
    pub fn unanchor_stance(&mut self) {
        self.anchor = None;
        self.offset = TorsoOffset::default();
        self.offset_target = TorsoOffset::default();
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
    pub fn arms_at(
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

    /// Orientation targets that hold both arms folded at [`ARM_RESET_Q`]: the arms no mode
    /// moves.
    pub fn folded_arms(&mut self, q: &[f64]) -> [OrientationTarget; 2] {
        self.arms_at(
            q,
            ARM_RESET_Q,
            [OrientationTarget::hold(Mat3::identity()); 2],
        )
    }

    /// Measured feet (FR, FL, RR, RL), grippers and arm joints at `q`.
    pub fn limbs_at(&mut self, q: &[f64]) -> Option<LimbState> {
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
    pub fn switch_command(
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
            WbcCommand::single_foot(&torso, side, foot, held)
        } else {
            WbcCommand::stance(&torso, held)
        }
    }

    /// `Step::Finished` with the stance command (arms folded): a switch that has nothing to do.
    pub fn finished_in_stance(&mut self, q: &[f64], dt: f64) -> Step {
        Step::Finished(self.stance_directive(q, dt))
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
pub(crate) fn approach(
    cur: &mut TorsoOffset,
    rate: &mut TorsoOffset,
    target: TorsoOffset,
    dt: f64,
) {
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
