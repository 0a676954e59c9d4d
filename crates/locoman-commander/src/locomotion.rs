//! The locomotion mode commander (docs/reference-notes.md §10): velocity commands in, whole-body controller
//! commands out. The torso target moves at the commanded body-frame velocity and yaw rate
//! (level, at a fixed height); the trot scheduler sets the contacts and the Raibert planner the
//! swing feet. Works on any state (ground truth or estimated): foot positions come from forward
//! kinematics of the given configuration.
//!
//! The commanded velocity is shaped before it is tracked: it approaches the operator's command
//! at no more than [`MAX_ACCELERATION`], that acceleration itself changing at no more than
//! [`MAX_JERK`] (per axis), so that a legal command step (0 → the full 0.5 m/s of `MAX_SPEED`)
//! is a smooth ramp of about 1.5 s, not a jump the trot cannot follow. The torso target carries
//! the ramp's acceleration as feed-forward. The torso's horizontal target
//! is held within [`TORSO_LEASH_M`] of the torso (velocity tracking after a push, not a return
//! to the old path).

use crate::planners::shaping::JerkLimited;
use crate::planners::{GaitParams, LegPhase, RaibertParams, SwingPlanner, TrotGait};
use locoman_control::wbic::{OrientationTarget, PointTarget, PoseTarget, WbcCommand};
use locoman_dynamics::algorithm::kinematics;
use locoman_dynamics::Data;
use locoman_model::spatial::{matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Vec3};
use locoman_model::{FrameIndex, Model};

/// A velocity command, base heading frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed, m/s.
    pub vx: f64,
    /// Leftward speed, m/s.
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

/// The locomotion commander.
pub struct LocomotionCommander {
    model: Model,
    data: Data,
    feet: [FrameIndex; 4],
    gait: TrotGait,
    swing: SwingPlanner,
    position: Vec3,
    yaw: f64,
    started: bool,
    height_target: Option<f64>,
    nominal_foot_height: f64,
    nominal_frequency: f64,
    /// The velocity being tracked, per axis (forward, leftward, yaw): the command after
    /// shaping.
    shaped: [JerkLimited; 3],
    acceleration: VelocityCommand,
    jerk: VelocityCommand,
}

/// The default largest rates of change of the tracked velocity: forward m/s², leftward m/s²,
/// yaw rad/s² (0 → 0.5 m/s in 1.25 s, 0 → 0.3 m/s sideways in 1 s).
pub const MAX_ACCELERATION: VelocityCommand = VelocityCommand {
    vx: 0.4,
    vy: 0.3,
    yaw_rate: 1.0,
};

/// The default largest rates of change of the tracked acceleration (jerk): forward m/s³,
/// leftward m/s³, yaw rad/s³. The acceleration builds up in 0.2 s (0.15 s sideways, 0.2 s in
/// yaw) instead of jumping.
pub const MAX_JERK: VelocityCommand = VelocityCommand {
    vx: 2.0,
    vy: 2.0,
    yaw_rate: 5.0,
};

/// Largest horizontal distance between the torso's position target and the torso in
/// locomotion, m. The target integrates the commanded velocity; beyond this it is dragged along
/// with the robot. The trot tracks velocity, not a path: with an unbounded target, a 5 N·s
/// sideways push at 0.3 m/s tipped the robot over in 3 of 4 directions×seeds as the torso task
/// hauled it back; with the 2 cm leash every push of the sweep is survived (`locoman
/// robustness`, docs/robustness.md).
pub const TORSO_LEASH_M: f64 = 0.02;

/// Range of the commanded torso height in locomotion, m above the ground (docs/reference-notes.md §10).
pub const HEIGHT_RANGE: (f64, f64) = (0.15, 0.40);
/// Rate at which a new torso height is approached, m/s.
pub const HEIGHT_RATE: f64 = 0.05;
/// Torso height at which the swing apex is the planner's nominal one, m; the apex scales with
/// the height (docs/reference-notes.md §10: apex = h / 0.28 · 0.08).
pub const NOMINAL_HEIGHT: f64 = 0.28;

/// How much faster the trot steps at torso height `z` (m) than at [`NOMINAL_HEIGHT`]:
/// `√(NOMINAL_HEIGHT / z)` below it, 1 at or above it. A lower torso falls sideways faster
/// (an inverted pendulum's time constant goes as `√(z/g)`), so the diagonal pairs must swap
/// sooner: at 0.18 m the 2 Hz trot rocks the trunk by ±0.15 rad and bobs it by 14 mm, at the
/// scaled 2.5 Hz by ±0.01 rad and 3 mm (MuJoCo, flat floor of friction 0.8).
pub fn crouch_frequency_scale(z: f64) -> f64 {
    if z.is_finite() && z > 0.0 {
        (NOMINAL_HEIGHT / z).sqrt().max(1.0)
    } else {
        1.0
    }
}

impl LocomotionCommander {
    /// A commander for a quadruped model, its feet from the model's
    /// [`RobotLayout`](locoman_model::RobotLayout) (`None` if it has no legged layout).
    pub fn new(model: &Model, gait: GaitParams, raibert: RaibertParams) -> Option<Self> {
        let feet = locoman_model::RobotLayout::from_model(model).ok()?.feet();
        Some(Self {
            model: model.clone(),
            data: Data::new(model),
            feet,
            gait: TrotGait::new(gait),
            swing: SwingPlanner::new(raibert),
            position: Vec3::zeros(),
            yaw: 0.0,
            started: false,
            height_target: None,
            nominal_foot_height: raibert.foot_height,
            nominal_frequency: gait.frequency,
            shaped: [JerkLimited::default(); 3],
            acceleration: MAX_ACCELERATION,
            jerk: MAX_JERK,
        })
    }

    /// Sets the largest rates of change of the tracked velocity (see [`MAX_ACCELERATION`]) and
    /// of its acceleration (see [`MAX_JERK`]); each must be positive and finite, or the call
    /// changes nothing and returns `false`.
    pub fn set_limits(&mut self, acceleration: VelocityCommand, jerk: VelocityCommand) -> bool {
        let ok = [acceleration, jerk]
            .iter()
            .flat_map(|l| [l.vx, l.vy, l.yaw_rate])
            .all(|a| a.is_finite() && a > 0.0);
        if ok {
            (self.acceleration, self.jerk) = (acceleration, jerk);
        }
        ok
    }

    /// The velocity being tracked now: the last command after shaping.
    pub fn tracked_velocity(&self) -> VelocityCommand {
        let [vx, vy, yaw_rate] = self.shaped.map(|s| s.value);
        VelocityCommand { vx, vy, yaw_rate }
    }

    /// Moves the tracked velocity towards `cmd` within the acceleration and jerk limits over
    /// `dt` ([`JerkLimited`]); returns the acceleration taken (forward, leftward, yaw), per s.
    fn shape(&mut self, cmd: VelocityCommand, dt: f64) -> [f64; 3] {
        let (a, j) = (self.acceleration, self.jerk);
        let goals = [
            (cmd.vx, a.vx, j.vx),
            (cmd.vy, a.vy, j.vy),
            (cmd.yaw_rate, a.yaw_rate, j.yaw_rate),
        ];
        let mut out = [0.0; 3];
        for ((s, (goal, max_a, max_j)), o) in self.shaped.iter_mut().zip(goals).zip(&mut out) {
            *o = s.step(goal, max_a, max_j, dt);
        }
        out
    }

    /// Sets the torso height target, m above the ground (world z = 0), clamped to
    /// [`HEIGHT_RANGE`]; approached at [`HEIGHT_RATE`]. `None` keeps the height trotting began at.
    pub fn set_height(&mut self, height: Option<f64>) {
        self.height_target = height
            .filter(|h| h.is_finite())
            .map(|h| h.clamp(HEIGHT_RANGE.0, HEIGHT_RANGE.1));
    }

    /// The next controller command for state `(q, v)` (model convention), `dt` after the last,
    /// with the arms held by `arms`. The first call latches the torso target at the current pose
    /// and starts the tracked velocity from rest; `cmd` is shaped (see the module docs).
    pub fn command(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        cmd: VelocityCommand,
        arms: [OrientationTarget; 2],
    ) -> WbcCommand {
        let (tp, tr) = (
            Vec3::new(q[0], q[1], q[2]),
            quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
        );
        if !self.started {
            self.position = tp;
            self.yaw = matrix_to_rpy(&tr).z;
            self.started = true;
            self.shaped = [JerkLimited::default(); 3];
        }
        // The torso's horizontal target stays within TORSO_LEASH_M of the torso: after a push
        // the trot goes on from where the robot is instead of hauling it back to the old path.
        let lead = Vec3::new(self.position.x - tp.x, self.position.y - tp.y, 0.0);
        if lead.norm() > TORSO_LEASH_M {
            let keep = lead * (TORSO_LEASH_M / lead.norm());
            self.position.x = tp.x + keep.x;
            self.position.y = tp.y + keep.y;
        }
        let [ax, ay, ayaw] = self.shape(cmd, dt.max(0.0));
        let cmd = self.tracked_velocity();
        let r_des = rpy_to_matrix(0.0, 0.0, self.yaw);
        let vz = match self.height_target {
            Some(h) => ((h - self.position.z) / dt.max(1e-6)).clamp(-HEIGHT_RATE, HEIGHT_RATE),
            None => 0.0,
        };
        self.swing.set_foot_height(
            self.nominal_foot_height * (self.position.z / NOMINAL_HEIGHT).min(1.0),
        );
        self.gait
            .set_frequency(self.nominal_frequency * crouch_frequency_scale(self.position.z));
        let v_des = r_des * Vec3::new(cmd.vx, cmd.vy, 0.0) + Vec3::new(0.0, 0.0, vz);
        let w_des = Vec3::new(0.0, 0.0, cmd.yaw_rate);
        self.gait.advance(dt);
        let legs = self.gait.legs();
        let tv_w = tr * Vec3::new(v[0], v[1], v[2]);
        let tw_b = Vec3::new(v[3], v[4], v[5]);
        let fk_ok = kinematics::forward_kinematics(&self.model, &mut self.data, q).is_ok();
        let mut contacts = [true; 4];
        let mut feet = [None; 4];
        for leg in 0..4 {
            match legs[leg] {
                LegPhase::Stance(_) => self.swing.land(leg),
                LegPhase::Swing(s) if fk_ok => {
                    contacts[leg] = false;
                    let f = &self.model.frames[self.feet[leg]];
                    let now = self.data.o_m_i[f.parent_joint].act_point(&f.placement.translation);
                    feet[leg] = Some(self.swing.target(
                        leg,
                        s,
                        self.gait.swing_duration(),
                        self.gait.stance_duration(),
                        tp,
                        &tr,
                        tv_w,
                        tw_b,
                        now,
                    ));
                }
                LegPhase::Swing(_) => {}
            }
        }
        let torso = PoseTarget {
            position: PointTarget {
                position: self.position,
                velocity: v_des,
                acceleration: r_des * Vec3::new(ax, ay, 0.0),
            },
            orientation: OrientationTarget {
                rotation: r_des,
                angular_velocity: w_des,
                angular_acceleration: Vec3::new(0.0, 0.0, ayaw),
            },
        };
        self.position += v_des * dt;
        self.yaw += cmd.yaw_rate * dt;
        WbcCommand::locomotion(&torso, contacts, feet, arms)
    }

    /// Whether the gait has all four feet in stance now (a moment to stop).
    pub fn all_feet_down(&self) -> bool {
        self.gait.legs().iter().all(|l| l.in_contact())
    }

    /// The torso target position (world) and heading (rad) the commander is tracking.
    pub fn torso_target(&self) -> (Vec3, f64) {
        (self.position, self.yaw)
    }
}
