//! Reactive script steps: the gripper moved by what the script measures ([`Align`]), and the
//! locomotion height set from a measured clearance ([`Crouch`]). In simulation the poses are
//! read off MuJoCo; on the robot they are what a camera (the vision platform) would measure.

use locoman_commander::{Commander, TorsoOffset};
use locoman_model::layout::Side;
use locoman_model::spatial::{wrap_angle, Mat3, Vec3};
use locoman_sim::mujoco::MjtObj;
use locoman_sim::SimRobot;

use super::{jaw_centre, ScenarioError};

/// What an [`Align`] step brings to its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlignPoint {
    /// The right gripper's jaw centre.
    JawCentre,
    /// A point of a free scene object (held in the jaws), m in the object's frame, and an axis
    /// of the object (its frame) to line up with the target's.
    Object {
        /// The scene object.
        name: &'static str,
        /// The point, object frame, m.
        point: [f64; 3],
        /// The axis, object frame (unit).
        axis: [f64; 3],
    },
}

/// A reactive step of a scenario's script: from `from_s` to `until_s` of mission time, every
/// [`ALIGN_PERIOD_S`] the script measures `point` and the target — `target` in the frame of
/// the scene body `body` — and moves the right gripper's manipulation offset by a fraction
/// ([`ALIGN_GAIN`]) of the error, at most [`ALIGN_MAX_STEP`] per update: a slow integral
/// servo that takes out tracking errors, a grasp that sat off-centre or a handle that is not
/// where the script was written for. For an object's point it also turns the gripper to line
/// the object's axis up with `target_axis` (the body's frame). In simulation the poses are read
/// off MuJoCo; on the robot they are what a camera (the vision platform) would measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Align {
    /// Start, s of mission time.
    pub from_s: f64,
    /// End, s of mission time.
    pub until_s: f64,
    /// What is moved to the target.
    pub point: AlignPoint,
    /// The scene body the target is given on (a MuJoCo body's name, or else a geom's: an
    /// obstacle's).
    pub body: &'static str,
    /// The target, m in `body`'s frame.
    pub target: [f64; 3],
    /// The direction the object's axis must take, `body`'s frame (unit; unused for
    /// [`AlignPoint::JawCentre`]).
    pub target_axis: [f64; 3],
}

/// A reactive crouch: at mission time `at_s` the script measures the underside of the scene
/// geom `obstacle` (the lowest point of its box; on the robot, a depth camera's job) and sets
/// the locomotion height `margin` below it. When that is below the lowest height the commander
/// trots at ([`locoman_commander::locomotion::HEIGHT_RANGE`]), the run stops there with the
/// reason: the robot does not fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crouch {
    /// When, s of mission time.
    pub at_s: f64,
    /// The obstacle to pass under (a scene geom).
    pub obstacle: &'static str,
    /// From the obstacle's underside down to the commanded torso height, m: the trunk's upper
    /// half (5.7 cm) and the room left above it.
    pub margin: f64,
}

/// The lowest point of the box geom `name`, world z, m (`None`: no such geom).
pub fn underside(robot: &SimRobot, name: &str) -> Option<f64> {
    let sim = robot.mujoco();
    let id = sim.mj.name_to_id(MjtObj::mjOBJ_GEOM, name)?;
    let (p, r) = sim.geom_pose(id);
    let half = sim.mj.geom_size()[id];
    Some(p.z - (0..3).map(|i| r[(2, i)].abs() * half[i]).sum::<f64>())
}

/// A seated script's anchor (the bimanual scenarios): the mission's gripper offsets are
/// written for grippers that arrive in the seat at `design` from the scene body `body`. On the
/// first tick seated, the script measures where both grippers really are against the body,
/// and from then on shifts every bimanual offset the mission sets by the difference
/// ([`SeatAnchorState`]): the task stays where the body is, wherever the stand-up put the seat.
/// In simulation the poses are read off MuJoCo; on the robot, a camera would measure the body
/// against the grippers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeatAnchor {
    /// The scene body (or obstacle geom) the task is done on.
    pub body: &'static str,
    /// The body's position minus each gripper's (right, left) on arrival in the seat, in the
    /// run the mission was written for, world frame, m.
    pub design: [[f64; 3]; 2],
    /// Each gripper's pitch on arrival in that run ([`gripper_pitch`]), rad: the seat's tilt
    /// varies with the landing, and the grippers' turns are made from their arrival poses.
    pub design_pitch: [f64; 2],
}

/// The turn of a gripper's x axis about the world y axis (from world x towards −z), rad: how
/// far it is pitched, whatever the seat's tilt.
pub fn gripper_pitch(r: &Mat3) -> f64 {
    (-r[(2, 0)]).atan2(r[(0, 0)])
}

/// What a [`SeatAnchor`] measured and last set.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeatAnchorState {
    /// Added to each gripper's offset (right, left): translation (world, m) and pitch (rad);
    /// `None` until seated.
    correction: Option<[(Vec3, f64); 2]>,
    /// The offsets as last set (shifted), to tell a new mission step from them.
    last_set: [TorsoOffset; 2],
}

impl SeatAnchorState {
    /// One tick seated: on the first it measures the grippers against the anchor's body; on
    /// every tick it shifts any offsets the mission has set on `commander` since the last one.
    pub fn apply(
        &mut self,
        anchor: &SeatAnchor,
        robot: &SimRobot,
        commander: &mut Commander,
    ) -> Result<(), ScenarioError> {
        let correction = match self.correction {
            Some(c) => c,
            None => {
                let c = measure_seat(anchor, robot).ok_or_else(|| {
                    ScenarioError::Measure(format!(
                        "no {} or gripper to anchor the seat on",
                        anchor.body
                    ))
                })?;
                tracing::info!(
                    "seated: the bimanual offsets shift by {c:?} (m, rad) to the {}",
                    anchor.body
                );
                self.correction = Some(c);
                c
            }
        };
        let current = commander.bimanual_offsets();
        if current == self.last_set {
            return Ok(());
        }
        let shifted: [TorsoOffset; 2] = std::array::from_fn(|k| {
            let (d, pitch) = correction[k];
            TorsoOffset {
                x: current[k].x + d.x,
                y: current[k].y + d.y,
                z: current[k].z + d.z,
                pitch: current[k].pitch + pitch,
                ..current[k]
            }
        });
        commander.set_bimanual_offsets(shifted)?;
        self.last_set = commander.bimanual_offsets();
        Ok(())
    }
}

/// Each gripper's (right, left) correction for `anchor`: translation and pitch from where it
/// is against the body to where it was in the designed run. `None` when the body or a
/// gripper is missing.
fn measure_seat(anchor: &SeatAnchor, robot: &SimRobot) -> Option<[(Vec3, f64); 2]> {
    let (body, _) = frame_pose(robot, anchor.body)?;
    let mut c = [(Vec3::zeros(), 0.0); 2];
    for (k, side) in [Side::Right, Side::Left].into_iter().enumerate() {
        let g = robot.gripper_pose(side)?;
        c[k] = (
            (body - g.translation) - Vec3::from(anchor.design[k]),
            wrap_angle(anchor.design_pitch[k] - gripper_pitch(&g.rotation)),
        );
    }
    Some(c)
}

/// Update period of [`Align`] steps, s.
pub const ALIGN_PERIOD_S: f64 = 0.05;
/// Fraction of the measured error an [`Align`] update adds to the gripper's offset.
pub const ALIGN_GAIN: f64 = 0.15;
/// Largest change of an [`Align`] update: translation (m) and turn (rad); at
/// [`ALIGN_PERIOD_S`] that is at most 4 cm/s and 0.2 rad/s.
pub const ALIGN_MAX_STEP: (f64, f64) = (0.002, 0.01);

/// The world pose of the MuJoCo body `name`, or else of the geom `name` (a static obstacle is
/// a geom of the world body).
fn frame_pose(robot: &SimRobot, name: &str) -> Option<(Vec3, Mat3)> {
    let sim = robot.mujoco();
    sim.body_pose(name).or_else(|| {
        let id = sim.mj.name_to_id(MjtObj::mjOBJ_GEOM, name)?;
        Some(sim.geom_pose(id))
    })
}

/// One update of reactive step `a` on the manipulation offset `offset`: the next offset and the
/// error it measured, (m, rad). `None` when the point or the target body is missing.
pub fn align_update(
    robot: &SimRobot,
    a: &Align,
    offset: TorsoOffset,
) -> Option<(TorsoOffset, (f64, f64))> {
    let (body_p, body_r) = frame_pose(robot, a.body)?;
    let target = body_p + body_r * Vec3::from(a.target);
    let (point, turn) = match a.point {
        AlignPoint::JawCentre => (jaw_centre(robot)?, Vec3::zeros()),
        AlignPoint::Object { name, point, axis } => {
            let (p, r) = robot.mujoco().body_pose(name)?;
            let have = r * Vec3::from(axis);
            let want = body_r * Vec3::from(a.target_axis).normalize();
            // The small turn that takes `have` onto `want` (world frame).
            (p + r * Vec3::from(point), have.cross(&want))
        }
    };
    let error = target - point;
    let clamp = |v: Vec3, max: f64| {
        let n = v.norm();
        if n > max {
            v * (max / n)
        } else {
            v
        }
    };
    let dp = clamp(error * ALIGN_GAIN, ALIGN_MAX_STEP.0);
    let dr = clamp(turn * ALIGN_GAIN, ALIGN_MAX_STEP.1);
    let next = offset + TorsoOffset::new(dp.into(), dr.into());
    Some((next, (error.norm(), turn.norm().asin())))
}
