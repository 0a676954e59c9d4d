//! [`LogFrame`]: what the log keeps of one tick, copied out of the runtime's
//! [`TickRecord`] (and the simulator's ground truth, where there is one) on the control thread
//! into buffers that are reused, so that the conversion to messages, the compression and the
//! file or socket happen on the log's own thread.

use locoman_commander::{Directive, FsmState, Mode, ModeRequest, VelocityCommand};
use locoman_control::wbic::WbcError;
use locoman_estimation::ActiveEstimator;
use locoman_model::spatial::{Mat3, Vec3};
use locoman_robot::{GroundTruth, RobotCommand, SensorReadings};
use locoman_runtime::{CommandSource, TickRecord};

/// The controller's targets of one tick, in the controller's (estimated) world, m.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Targets {
    /// Torso position and orientation targets (whole-body ticks).
    pub torso: Option<(Vec3, Mat3)>,
    /// Which feet the plan has in contact FR, FL, RR, RL (whole-body ticks).
    pub feet_in_contact: Option<[bool; 4]>,
    /// Swing feet position targets.
    pub swing_feet: [Option<Vec3>; 4],
    /// Right and left gripper position targets, when manipulating.
    pub gripper_positions: [Option<Vec3>; 2],
    /// Right and left gripper orientation targets (world←gripper).
    pub gripper_rotations: [Option<Mat3>; 2],
}

impl Targets {
    /// The targets of a commander's directive (none for joint targets or no directive).
    pub fn of(directive: Option<&Directive>) -> Self {
        match directive {
            Some(Directive::WholeBody(c)) => Self {
                torso: Some((c.torso_position.position, c.torso_orientation.rotation)),
                feet_in_contact: Some(c.contacts),
                swing_feet: c.swing_feet.map(|f| f.map(|f| f.position)),
                gripper_positions: c.gripper_positions.map(|g| g.map(|g| g.position)),
                gripper_rotations: c.gripper_orientations.map(|o| Some(o.rotation)),
            },
            Some(Directive::Seated(s)) => Self {
                gripper_positions: s.grippers.map(|g| Some(g.position.position)),
                gripper_rotations: s.grippers.map(|g| Some(g.orientation.rotation)),
                ..Self::default()
            },
            Some(Directive::Joints(_)) | None => Self::default(),
        }
    }
}

/// The simulator's truth at one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TruthFrame {
    /// Full configuration (model convention: base position, quaternion `xyzw`, joints).
    pub q: Vec<f64>,
    /// Full velocity (base twist in the base frame, joint rates).
    pub v: Vec<f64>,
    /// Normal force on each foot FR, FL, RR, RL, N.
    pub foot_forces: [f64; 4],
    /// Whether a part of the robot other than feet, arms and grippers touches something.
    pub body_contact: bool,
    /// Whether the trunk touches something.
    pub torso_contact: bool,
}

/// One tick as the log keeps it.
#[derive(Debug, Clone)]
pub struct LogFrame {
    /// Ticks since the runtime started.
    pub tick: u64,
    /// Time since the runtime started, s.
    pub time: f64,
    /// Control period, s.
    pub dt: f64,
    /// Time since the commander took over, s (`None` while settling).
    pub mission_time: Option<f64>,
    /// The readings the tick ran on.
    pub readings: SensorReadings,
    /// Whether `estimate_q`, `estimate_v` hold the state the controllers ran on.
    pub has_estimate: bool,
    /// The estimator that produced it.
    pub estimator: Option<ActiveEstimator>,
    /// Estimated configuration.
    pub estimate_q: Vec<f64>,
    /// Estimated velocity.
    pub estimate_v: Vec<f64>,
    /// The commander's state.
    pub state: FsmState,
    /// The mode request of this tick and its outcome.
    pub request: Option<ModeRequest>,
    /// The commanded base velocity.
    pub velocity: VelocityCommand,
    /// Jaw targets, rad.
    pub jaws: [f64; 2],
    /// The controller's targets.
    pub targets: Targets,
    /// The command sent to the robot.
    pub command: RobotCommand,
    /// How the command came about.
    pub source: CommandSource,
    /// Why the controller refused, if it did.
    pub refusal: Option<WbcError>,
    /// Wall time of the pipeline, s.
    pub compute_s: f64,
    /// The simulator's truth (`None` on hardware).
    pub truth: Option<TruthFrame>,
    /// Poses of the scene's objects (world, m), in the order of
    /// [`crate::RecorderConfig::scene_objects`]; empty when not given.
    pub scene_poses: Vec<(Vec3, Mat3)>,
}

impl Default for LogFrame {
    fn default() -> Self {
        Self {
            tick: 0,
            time: 0.0,
            dt: 0.0,
            mission_time: None,
            readings: SensorReadings::default(),
            has_estimate: false,
            estimator: None,
            estimate_q: Vec::new(),
            estimate_v: Vec::new(),
            state: FsmState::In(Mode::Stance),
            request: None,
            velocity: VelocityCommand::default(),
            jaws: [0.0; 2],
            targets: Targets::default(),
            command: RobotCommand {
                joints: Vec::new(),
                gripper_jaws: [0.0; 2],
            },
            source: CommandSource::Stand,
            refusal: None,
            compute_s: 0.0,
            truth: None,
            scene_poses: Vec::new(),
        }
    }
}

/// Copies `src` into `dst`, reusing `dst`'s buffer once it is large enough.
fn copy_into<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    dst.clear();
    dst.extend_from_slice(src);
}

impl LogFrame {
    /// Fills this frame from the runtime's `record` and the simulator's `truth` (`None` on
    /// hardware, or an empty one), reusing its buffers: no allocation once they have grown to
    /// the robot's size (a refusal's message aside).
    pub fn fill(
        &mut self,
        record: &TickRecord,
        truth: Option<&GroundTruth>,
        scene_poses: &[(Vec3, Mat3)],
    ) {
        copy_into(&mut self.scene_poses, scene_poses);
        self.tick = record.tick;
        self.time = record.time;
        self.dt = record.dt;
        self.mission_time = record.mission_time;
        let r = &record.readings;
        self.readings.time = r.time;
        copy_into(&mut self.readings.q, &r.q);
        copy_into(&mut self.readings.dq, &r.dq);
        copy_into(&mut self.readings.tau, &r.tau);
        self.readings.imu = r.imu;
        self.readings.foot_forces = r.foot_forces;
        self.readings.gripper_jaws = r.gripper_jaws;
        self.has_estimate = record.has_estimate;
        self.estimator = record.estimator;
        copy_into(&mut self.estimate_q, &record.estimate_q);
        copy_into(&mut self.estimate_v, &record.estimate_v);
        self.state = record.state;
        match (&record.request, &mut self.request) {
            (None, r) => *r = None,
            (Some(a), Some(b)) if a == b => {}
            (Some(a), r) => *r = Some(a.clone()),
        }
        self.velocity = record.velocity;
        self.jaws = record.jaws;
        self.targets = Targets::of(record.directive.as_ref());
        copy_into(&mut self.command.joints, &record.command.joints);
        self.command.gripper_jaws = record.command.gripper_jaws;
        self.source = record.source;
        match (&record.refusal, &mut self.refusal) {
            (None, r) => *r = None,
            (Some(a), Some(b)) if a == b => {}
            (Some(a), r) => *r = Some(a.clone()),
        }
        self.compute_s = record.compute_s;
        match truth.filter(|t| !t.q.is_empty()) {
            None => self.truth = None,
            Some(t) => {
                let f = self.truth.get_or_insert_with(TruthFrame::default);
                copy_into(&mut f.q, &t.q);
                copy_into(&mut f.v, &t.v);
                f.foot_forces = t.foot_forces;
                f.body_contact = t.body_contact;
                f.torso_contact = t.touching("trunk");
            }
        }
    }
}
