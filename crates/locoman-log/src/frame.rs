//! [`LogFrame`]: what the log keeps of one tick, copied out of the runtime's
//! [`TickRecord`] (and the simulator's ground truth, where there is one) on the control thread
//! into buffers that are reused, so that the conversion to messages, the compression and the
//! file or socket happen on the log's own thread.

use locoman_commander::Directive;
use locoman_model::spatial::{Mat3, Vec3};
use locoman_robot::GroundTruth;
use locoman_runtime::TickRecord;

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
    /// Whether a thigh or calf rests on the floor.
    pub leg_floor_contact: bool,
    /// Whether any other part of the body touches something.
    pub other_body_contact: bool,
}

/// One tick as the log keeps it: the runtime's record (its directive left out: the targets
/// stand for it), the controller's targets, the simulator's truth and the scene's poses.
#[derive(Debug, Clone)]
pub struct LogFrame {
    /// The runtime's record of the tick (`directive` always `None`).
    pub record: TickRecord,
    /// The controller's targets.
    pub targets: Targets,
    /// The simulator's truth (`None` on hardware).
    pub truth: Option<TruthFrame>,
    /// Poses of the scene's objects (world, m), in the order of
    /// [`crate::RecorderConfig::scene_objects`]; empty when not given.
    pub scene_poses: Vec<(Vec3, Mat3)>,
}

impl LogFrame {
    /// A frame sized for `model`.
    pub fn new(model: &locoman_model::Model) -> Self {
        Self {
            record: TickRecord::new(model),
            targets: Targets::default(),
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

/// `*dst = src.clone()`, skipped when equal (a refusal or a request repeats over ticks).
fn clone_changed<T: Clone + PartialEq>(dst: &mut Option<T>, src: &Option<T>) {
    if dst != src {
        dst.clone_from(src);
    }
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
        let dst = &mut self.record;
        dst.tick = record.tick;
        dst.time = record.time;
        dst.dt = record.dt;
        dst.mission_time = record.mission_time;
        let (r, d) = (&record.readings, &mut dst.readings);
        d.time = r.time;
        copy_into(&mut d.q, &r.q);
        copy_into(&mut d.dq, &r.dq);
        copy_into(&mut d.tau, &r.tau);
        d.imu = r.imu;
        d.foot_forces = r.foot_forces;
        d.gripper_jaws = r.gripper_jaws;
        dst.has_estimate = record.has_estimate;
        dst.estimator = record.estimator;
        copy_into(&mut dst.estimate_q, &record.estimate_q);
        copy_into(&mut dst.estimate_v, &record.estimate_v);
        dst.state = record.state;
        clone_changed(&mut dst.request, &record.request);
        dst.velocity = record.velocity;
        dst.jaws = record.jaws;
        dst.directive = None;
        copy_into(&mut dst.command.joints, &record.command.joints);
        dst.command.gripper_jaws = record.command.gripper_jaws;
        dst.source = record.source;
        clone_changed(&mut dst.refusal, &record.refusal);
        dst.compute_s = record.compute_s;
        self.targets = Targets::of(record.directive.as_ref());
        match truth.filter(|t| !t.q.is_empty()) {
            None => self.truth = None,
            Some(t) => {
                let f = self.truth.get_or_insert_with(TruthFrame::default);
                copy_into(&mut f.q, &t.q);
                copy_into(&mut f.v, &t.v);
                f.foot_forces = t.foot_forces;
                f.body_contact = t.body_contact;
                f.torso_contact = t.touching("trunk");
                f.leg_floor_contact = t.leg_floor_contact;
                f.other_body_contact = t.other_body_contact;
            }
        }
    }
}
