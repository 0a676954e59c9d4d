//! [`Publisher`]: the log's channels on one Foxglove context, and the conversion of a
//! [`LogFrame`] into their messages. Whatever sinks the context has — the MCAP file, the
//! WebSocket live server, both — receive the same messages.
//!
//! | topic | schema | rate |
//! |---|---|---|
//! | `/locoman/controller` | [`Controller`] | every tick |
//! | `/locoman/joints` | [`Joints`] | every tick |
//! | `/locoman/sensors` | [`Sensors`] | every tick |
//! | `/locoman/base` | [`BaseStates`] | every tick |
//! | `/tf` | `foxglove.FrameTransforms` | [`PublisherConfig::transform_hz`] |
//! | `/robot` | `foxglove.SceneUpdate` | once a second (so a late viewer sees it) |
//! | `/scene` | `foxglove.SceneUpdate` | with `/tf`, when the run has scene objects |
//! | `/log` | `foxglove.Log` | on events: mode requests (refused ones as warnings), mode switches, command source changes, refusals |
//!
//! The transforms place every body in `world` from the true state where there is one (the
//! estimate otherwise), and the frame `estimate` at the estimated base; the scene draws the
//! URDF's collision shapes in the bodies' frames, so Foxglove's 3D panel shows the robot.

use crate::frame::LogFrame;
use crate::messages::{Base, BaseStates, Controller, Joints, Sensors};
use foxglove::messages::{
    log::Level, Color, CubePrimitive, CylinderPrimitive, FrameTransforms, Log, Pose, Quaternion,
    SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::{Channel, Context};
use locoman_dynamics::algorithm::kinematics::{forward_kinematics, update_frame_placements};
use locoman_dynamics::Data;
use locoman_model::multibody::{FrameKind, Shape};
use locoman_model::spatial::{
    log_so3, matrix_to_quat_xyzw, matrix_to_rpy, quat_xyzw_to_matrix, Mat3, Se3, Vec3,
};
use locoman_model::Model;
use locoman_runtime::CommandSource;
use resolution as res;
use std::sync::Arc;

/// Topic names, for readers and tests.
pub mod topics {
    /// [`crate::messages::Controller`].
    pub const CONTROLLER: &str = "/locoman/controller";
    /// [`crate::messages::Joints`].
    pub const JOINTS: &str = "/locoman/joints";
    /// [`crate::messages::Sensors`].
    pub const SENSORS: &str = "/locoman/sensors";
    /// [`crate::messages::BaseStates`].
    pub const BASE: &str = "/locoman/base";
    /// `foxglove.FrameTransforms`.
    pub const TF: &str = "/tf";
    /// `foxglove.SceneUpdate`.
    pub const ROBOT: &str = "/robot";
    /// `foxglove.SceneUpdate` of the scene's objects.
    pub const SCENE: &str = "/scene";
    /// `foxglove.Log`.
    pub const LOG: &str = "/log";
    /// The channels with one message per tick.
    pub const PER_TICK: [&str; 4] = [CONTROLLER, JOINTS, SENSORS, BASE];
}

/// How often the slower channels are written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublisherConfig {
    /// Rate of `/tf`, Hz of log time (every tick when at or above the control rate).
    pub transform_hz: f64,
    /// Period of the `/robot` scene, s.
    pub scene_period_s: f64,
}

impl Default for PublisherConfig {
    fn default() -> Self {
        Self {
            transform_hz: 30.0,
            scene_period_s: 1.0,
        }
    }
}

/// The frame name of the world.
pub const WORLD_FRAME: &str = "world";
/// The frame of the estimated base.
pub const ESTIMATE_FRAME: &str = "estimate";

/// The channels and the buffers of their messages.
pub struct Publisher {
    model: Model,
    data: Data,
    config: PublisherConfig,
    /// Each joint's body frame name (index 0, the universe, is the world).
    body_names: Vec<String>,
    gripper_frames: [Option<usize>; 2],
    floating: bool,
    /// Configuration indices of the actuated joints.
    joint_q: Vec<usize>,
    controller_ch: Channel<Controller>,
    joints_ch: Channel<Joints>,
    sensors_ch: Channel<Sensors>,
    base_ch: Channel<BaseStates>,
    tf_ch: Channel<FrameTransforms>,
    robot_ch: Channel<SceneUpdate>,
    scene_ch: Channel<SceneUpdate>,
    log_ch: Channel<Log>,
    controller: Controller,
    joints: Joints,
    sensors: Sensors,
    base: BaseStates,
    tf: FrameTransforms,
    scene: SceneUpdate,
    /// The scene's objects, one entity each (their poses set per message).
    objects: SceneUpdate,
    next_tf_s: f64,
    next_scene_s: f64,
    /// What the last tick was, for the `/log` events.
    last_mode: String,
    last_source: Option<CommandSource>,
    refusing: bool,
    /// Messages written, per channel order above (for the caller's summary).
    pub messages: u64,
}

/// Binary steps the logged values are rounded to, as powers of two: far below what any of the
/// robot's sensors resolve, and the rounded `float`s end in zero bits that the chunks' zstd
/// compresses away (a 62 s tour: about half the size). `log.csv` (`--csv`) keeps every digit.
pub mod resolution {
    /// Positions and angles, m and rad: 2⁻¹⁴ ≈ 61 µm, 61 µrad (12 µm at a foot).
    pub const POSITION: i32 = 14;
    /// Unit quaternions' components: 2⁻¹⁵ (≈ 61 µrad).
    pub const QUATERNION: i32 = 15;
    /// Velocities, m/s and rad/s: 2⁻¹⁰ ≈ 1 mm/s, 1 mrad/s.
    pub const VELOCITY: i32 = 10;
    /// Torques and forces, N·m and N: 2⁻⁸ ≈ 4 mN·m, 4 mN (the Go1 command's own torque step
    /// is 1/256 N·m).
    pub const EFFORT: i32 = 8;
    /// Accelerations, m/s²: 2⁻⁶ ≈ 16 mm/s² (below the IMU's noise).
    pub const ACCELERATION: i32 = 6;
    /// Gains: 2⁻⁸.
    pub const GAIN: i32 = 8;
}

/// `x` rounded to steps of 2^-`bits`, as a `float` (exact below 2^(24 - bits)); NaN stays NaN.
pub fn quantize(x: f64, bits: i32) -> f32 {
    let scale = (bits as f64).exp2();
    ((x * scale).round() / scale) as f32
}

fn qa<const N: usize>(a: [f64; N], bits: i32) -> [f32; N] {
    a.map(|x| quantize(x, bits))
}

fn f3(v: &Vec3) -> [f32; 3] {
    qa([v.x, v.y, v.z], resolution::POSITION)
}

fn quat(r: &Mat3) -> Quaternion {
    let [x, y, z, w] = matrix_to_quat_xyzw(r);
    Quaternion { x, y, z, w }
}

fn stamp(ns: u64) -> Option<Timestamp> {
    Some(Timestamp::new(
        (ns / 1_000_000_000) as u32,
        (ns % 1_000_000_000) as u32,
    ))
}

impl Publisher {
    /// Channels for runs of `model` on `ctx`.
    pub fn new(
        model: &Model,
        ctx: &Arc<Context>,
        config: PublisherConfig,
        scene_objects: Vec<Shape>,
    ) -> Self {
        let body_names: Vec<String> = (0..model.njoints())
            .map(|j| {
                if j == 0 {
                    return WORLD_FRAME.to_string();
                }
                model
                    .frames
                    .iter()
                    .find(|f| f.parent_joint == j && f.kind == FrameKind::Body)
                    .map(|f| f.name.clone())
                    .unwrap_or_else(|| model.joint(j).name.clone())
            })
            .collect();
        let names: Vec<String> = model.actuated_joints().map(|j| j.name.clone()).collect();
        let n = names.len();
        let floating = !model.free_flyers.is_empty();
        let scene = robot_scene(model, &body_names);
        let scene_color = Color {
            r: 0.55,
            g: 0.42,
            b: 0.25,
            a: 0.8,
        };
        let objects = SceneUpdate {
            deletions: Vec::new(),
            entities: scene_objects
                .iter()
                .enumerate()
                .map(|(k, shape)| {
                    let mut e = SceneEntity {
                        frame_id: WORLD_FRAME.to_string(),
                        id: format!("scene/{k}"),
                        ..SceneEntity::default()
                    };
                    add_shape(&mut e, shape, &Se3::identity(), scene_color);
                    e
                })
                .collect(),
        };
        Self {
            data: Data::new(model),
            config,
            body_names,
            gripper_frames: match locoman_model::RobotLayout::from_model(model)
                .map(|l| l.grippers())
            {
                Ok(Ok(g)) => g.map(Some),
                _ => [None; 2],
            },
            floating,
            joint_q: model.actuated_joints().map(|j| j.idx_q).collect(),
            controller_ch: ctx.channel_builder(topics::CONTROLLER).build(),
            joints_ch: ctx.channel_builder(topics::JOINTS).build(),
            sensors_ch: ctx.channel_builder(topics::SENSORS).build(),
            base_ch: ctx.channel_builder(topics::BASE).build(),
            tf_ch: ctx.channel_builder(topics::TF).build(),
            robot_ch: ctx.channel_builder(topics::ROBOT).build(),
            scene_ch: ctx.channel_builder(topics::SCENE).build(),
            log_ch: ctx.channel_builder(topics::LOG).build(),
            controller: Controller::default(),
            joints: Joints {
                name: names,
                position: vec![0.0; n],
                velocity: vec![0.0; n],
                effort: vec![0.0; n],
                position_command: vec![0.0; n],
                velocity_command: vec![0.0; n],
                effort_command: vec![0.0; n],
                kp: vec![0.0; n],
                kd: vec![0.0; n],
                true_position: Vec::with_capacity(n),
            },
            sensors: Sensors::default(),
            base: BaseStates::default(),
            tf: FrameTransforms::default(),
            scene,
            objects,
            next_tf_s: f64::NEG_INFINITY,
            next_scene_s: f64::NEG_INFINITY,
            last_mode: String::new(),
            last_source: None,
            refusing: false,
            messages: 0,
            model: model.clone(),
        }
    }

    /// Writes `frame`'s messages, stamped `log_time_ns` (ns since the Unix epoch).
    pub fn publish(&mut self, frame: &LogFrame, log_time_ns: u64) {
        self.publish_controller(frame, log_time_ns);
        self.publish_joints(frame, log_time_ns);
        self.publish_sensors(frame, log_time_ns);
        self.publish_base(frame, log_time_ns);
        if frame.record.time + 1e-9 >= self.next_tf_s {
            self.publish_transforms(frame, log_time_ns);
            self.publish_objects(frame, log_time_ns);
            self.next_tf_s = next_time(
                self.next_tf_s,
                frame.record.time,
                1.0 / self.config.transform_hz.max(1e-3),
            );
        }
        if frame.record.time + 1e-9 >= self.next_scene_s {
            for e in &mut self.scene.entities {
                e.timestamp = stamp(log_time_ns);
            }
            self.robot_ch.log_with_time(&self.scene, log_time_ns);
            self.messages += 1;
            self.next_scene_s = next_time(
                self.next_scene_s,
                frame.record.time,
                self.config.scene_period_s,
            );
        }
        self.publish_events(frame, log_time_ns);
    }

    fn publish_controller(&mut self, f: &LogFrame, ns: u64) {
        use std::fmt::Write as _;
        let t = &mut self.controller;
        t.tick = f.record.tick;
        t.time = f.record.time;
        t.mission_time = f.record.mission_time.unwrap_or(-1.0);
        t.dt = f.record.dt as f32;
        t.mode.clear();
        let _ = write!(t.mode, "{}", f.record.state);
        t.request.clear();
        t.request_refusal.clear();
        if let Some(r) = &f.record.request {
            let _ = write!(t.request, "{}", r.mode);
            if let Some(why) = &r.refusal {
                let _ = write!(t.request_refusal, "{why}");
            }
        }
        t.source.clear();
        t.source.push_str(source_name(f.record.source));
        t.refusal.clear();
        if let Some(r) = &f.record.refusal {
            let _ = write!(t.refusal, "{r}");
        }
        t.estimator.clear();
        t.estimator.push_str(match f.record.estimator {
            Some(locoman_estimation::ActiveEstimator::Kalman) => "kalman",
            Some(locoman_estimation::ActiveEstimator::Kinematic { .. }) => "kinematic",
            Some(locoman_estimation::ActiveEstimator::Seated) => "seated",
            None => "",
        });
        t.velocity_command = qa(
            [
                f.record.velocity.vx,
                f.record.velocity.vy,
                f.record.velocity.yaw_rate,
            ],
            res::VELOCITY,
        );
        t.jaw_command = qa(f.record.jaws, res::POSITION);
        // Quarter-microsecond steps: finer than the wall clock's jitter.
        t.compute_us = quantize(f.record.compute_s * 1e6, 2);
        self.fill_targets(f);
        self.controller_ch.log_with_time(&self.controller, ns);
        self.messages += 1;
    }

    /// The targets and errors of [`Controller`].
    fn fill_targets(&mut self, f: &LogFrame) {
        let t = &mut self.controller;
        t.torso_active = false;
        t.torso_target = [0.0; 3];
        t.torso_error = [0.0; 3];
        t.gripper_active = [false; 2];
        t.right_gripper_target = [0.0; 3];
        t.left_gripper_target = [0.0; 3];
        t.right_gripper_error = [0.0; 3];
        t.left_gripper_error = [0.0; 3];
        t.gripper_error_mm = [0.0; 2];
        t.gripper_rotation_error = [0.0; 2];
        let have = f.record.has_estimate
            && f.record.estimate_q.len() == self.model.nq
            && forward_kinematics(&self.model, &mut self.data, &f.record.estimate_q).is_ok();
        if have {
            update_frame_placements(&self.model, &mut self.data);
        }
        if let Some((p, _)) = f.targets.torso {
            t.torso_active = true;
            t.torso_target = f3(&p);
            if have && self.floating {
                let q = &f.record.estimate_q;
                t.torso_error = f3(&(p - Vec3::new(q[0], q[1], q[2])));
            }
        }
        t.feet_in_contact = f.targets.feet_in_contact.unwrap_or([true; 4]);
        for side in 0..2 {
            let Some(target) = f.targets.gripper_positions[side] else {
                continue;
            };
            t.gripper_active[side] = true;
            let (dst_target, dst_error) = if side == 0 {
                (&mut t.right_gripper_target, &mut t.right_gripper_error)
            } else {
                (&mut t.left_gripper_target, &mut t.left_gripper_error)
            };
            *dst_target = f3(&target);
            if let (true, Some(frame)) = (have, self.gripper_frames[side]) {
                let placement = &self.data.o_m_f[frame];
                let e = target - placement.translation;
                *dst_error = f3(&e);
                t.gripper_error_mm[side] = quantize(e.norm() * 1e3, res::POSITION - 10);
                if let Some(r) = f.targets.gripper_rotations[side] {
                    t.gripper_rotation_error[side] = quantize(
                        log_so3(&(r.transpose() * placement.rotation)).norm(),
                        res::POSITION,
                    );
                }
            }
        }
    }

    fn publish_joints(&mut self, f: &LogFrame, ns: u64) {
        let j = &mut self.joints;
        let r = &f.record.readings;
        for k in 0..j.name.len() {
            let c = f.record.command.joints.get(k).copied().unwrap_or_default();
            let at = |v: &[f64]| v.get(k).copied().unwrap_or(f64::NAN);
            j.position[k] = quantize(at(&r.q), res::POSITION);
            j.velocity[k] = quantize(at(&r.dq), res::VELOCITY);
            j.effort[k] = quantize(at(&r.tau), res::EFFORT);
            j.position_command[k] = quantize(c.q_des, res::POSITION);
            j.velocity_command[k] = quantize(c.dq_des, res::VELOCITY);
            j.effort_command[k] = quantize(c.tau_ff, res::EFFORT);
            j.kp[k] = quantize(c.kp, res::GAIN);
            j.kd[k] = quantize(c.kd, res::GAIN);
        }
        j.true_position.clear();
        if let Some(t) = &f.truth {
            j.true_position.extend(
                self.joint_q
                    .iter()
                    .map(|&i| quantize(t.q.get(i).copied().unwrap_or(f64::NAN), res::POSITION)),
            );
        }
        self.joints_ch.log_with_time(&self.joints, ns);
        self.messages += 1;
    }

    fn publish_sensors(&mut self, f: &LogFrame, ns: u64) {
        let r = &f.record.readings;
        let s = &mut self.sensors;
        s.orientation = qa(r.imu.orientation_xyzw, res::QUATERNION);
        s.angular_velocity_b = qa(r.imu.gyro_b, res::VELOCITY);
        s.linear_acceleration_b = qa(r.imu.accelerometer_b, res::ACCELERATION);
        s.foot_force = qa(r.foot_forces, res::EFFORT);
        s.jaw = qa(r.gripper_jaws, res::POSITION);
        match &f.truth {
            Some(t) => {
                s.has_truth = true;
                s.true_foot_force = qa(t.foot_forces, res::EFFORT);
                s.body_contact = t.body_contact;
                s.torso_contact = t.torso_contact;
                s.leg_floor_contact = t.leg_floor_contact;
                s.other_body_contact = t.other_body_contact;
            }
            None => {
                s.has_truth = false;
                s.true_foot_force = [0.0; 4];
                s.body_contact = false;
                s.torso_contact = false;
                s.leg_floor_contact = false;
                s.other_body_contact = false;
            }
        }
        self.sensors_ch.log_with_time(&self.sensors, ns);
        self.messages += 1;
    }

    fn publish_base(&mut self, f: &LogFrame, ns: u64) {
        if f.record.has_estimate {
            base_of(
                &mut self.base.estimate,
                self.floating,
                &f.record.estimate_q,
                &f.record.estimate_v,
            );
        } else {
            self.base.estimate = Base::default();
        }
        match &f.truth {
            Some(t) => base_of(&mut self.base.truth, self.floating, &t.q, &t.v),
            None => self.base.truth = Base::default(),
        }
        self.base_ch.log_with_time(&self.base, ns);
        self.messages += 1;
    }

    fn publish_transforms(&mut self, f: &LogFrame, ns: u64) {
        let q = match (&f.truth, f.record.has_estimate) {
            (Some(t), _) if t.q.len() == self.model.nq => &t.q,
            (_, true) if f.record.estimate_q.len() == self.model.nq => &f.record.estimate_q,
            _ => return,
        };
        if forward_kinematics(&self.model, &mut self.data, q).is_err() {
            return;
        }
        let tf = &mut self.tf;
        tf.transforms
            .resize_with(self.body_names.len(), Default::default);
        // The tree: each body in its parent's frame (the base in the world's), as a robot state
        // publisher would: a joint's transform is its fixed placement and its one rotation.
        for (j, out) in tf.transforms.iter_mut().enumerate().skip(1) {
            let m = &self.data.li_m_i[j];
            out.timestamp = stamp(ns);
            if out.child_frame_id.is_empty() {
                out.parent_frame_id = self.body_names[self.model.joint(j).parent].clone();
                out.child_frame_id = self.body_names[j].clone();
            }
            out.translation = Some(vector3(
                &m.translation.map(|x| quantize(x, res::POSITION) as f64),
            ));
            let [x, y, z, w] =
                matrix_to_quat_xyzw(&m.rotation).map(|c| quantize(c, res::QUATERNION) as f64);
            out.rotation = Some(Quaternion { x, y, z, w });
        }
        // Slot 0 (the universe's) carries the estimated base.
        let est = &mut tf.transforms[0];
        est.timestamp = stamp(ns);
        est.parent_frame_id = WORLD_FRAME.to_string();
        est.child_frame_id = ESTIMATE_FRAME.to_string();
        let e = &f.record.estimate_q;
        if self.floating && f.record.has_estimate && e.len() >= 7 {
            est.translation = Some(Vector3 {
                x: e[0],
                y: e[1],
                z: e[2],
            });
            est.rotation = Some(Quaternion {
                x: e[3],
                y: e[4],
                z: e[5],
                w: e[6],
            });
        } else {
            est.translation = Some(Vector3::default());
            est.rotation = Some(Quaternion {
                w: 1.0,
                ..Quaternion::default()
            });
        }
        self.tf_ch.log_with_time(&self.tf, ns);
        self.messages += 1;
    }

    fn publish_objects(&mut self, f: &LogFrame, ns: u64) {
        if self.objects.entities.is_empty() || f.scene_poses.len() != self.objects.entities.len() {
            return;
        }
        for (e, (p, r)) in self.objects.entities.iter_mut().zip(&f.scene_poses) {
            e.timestamp = stamp(ns);
            // Each entity's one primitive sits at the object's pose in the world.
            let pose = Some(Pose {
                position: Some(vector3(p)),
                orientation: Some(quat(r)),
            });
            for c in &mut e.cubes {
                c.pose = pose;
            }
            for c in &mut e.cylinders {
                c.pose = pose;
            }
            for c in &mut e.spheres {
                c.pose = pose;
            }
        }
        self.scene_ch.log_with_time(&self.objects, ns);
        self.messages += 1;
    }

    fn publish_events(&mut self, f: &LogFrame, ns: u64) {
        use std::fmt::Write as _;
        let say = |ch: &Channel<Log>, level: Level, message: String| {
            ch.log_with_time(
                &Log {
                    timestamp: stamp(ns),
                    level: level as i32,
                    message,
                    name: "locoman".into(),
                    ..Log::default()
                },
                ns,
            );
        };
        if !self.controller.request.is_empty() {
            let (level, text) = if self.controller.request_refusal.is_empty() {
                (Level::Info, format!("request: {}", self.controller.request))
            } else {
                (
                    Level::Warning,
                    format!(
                        "request: {} refused: {}",
                        self.controller.request, self.controller.request_refusal
                    ),
                )
            };
            say(&self.log_ch, level, text);
            self.messages += 1;
        }
        if self.controller.mode != self.last_mode {
            say(
                &self.log_ch,
                Level::Info,
                format!("mode: {}", self.controller.mode),
            );
            self.messages += 1;
            self.last_mode.clear();
            let _ = write!(self.last_mode, "{}", self.controller.mode);
        }
        if self.last_source != Some(f.record.source) {
            let level = match f.record.source {
                CommandSource::Damping | CommandSource::SitDown => Level::Warning,
                _ => Level::Info,
            };
            say(
                &self.log_ch,
                level,
                format!("command source: {}", source_name(f.record.source)),
            );
            self.messages += 1;
            self.last_source = Some(f.record.source);
        }
        match (&f.record.refusal, self.refusing) {
            (Some(r), false) => {
                say(
                    &self.log_ch,
                    Level::Warning,
                    format!("controller refused: {r}"),
                );
                self.messages += 1;
                self.refusing = true;
            }
            (None, true) => {
                say(
                    &self.log_ch,
                    Level::Info,
                    "controller accepted again".into(),
                );
                self.messages += 1;
                self.refusing = false;
            }
            _ => {}
        }
    }
}

/// The next time a channel of `period` (s) is due after it was written at `now`, due at `due`:
/// on the period's grid, or a period from now after a gap.
fn next_time(due: f64, now: f64, period: f64) -> f64 {
    let next = due + period;
    if next > now {
        next
    } else {
        now + period
    }
}

/// The name of a command source in the log.
pub fn source_name(s: CommandSource) -> &'static str {
    match s {
        CommandSource::Stand => "stand",
        CommandSource::Controller => "controller",
        CommandSource::LastSafe => "last_safe",
        CommandSource::Damping => "damping",
        CommandSource::SitDown => "sit_down",
        CommandSource::Stale => "stale",
    }
}

fn vector3(v: &Vec3) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// Fills `out` with the floating base of `q`, `v` (all zero and `valid = false` for a fixed
/// base or a short state).
fn base_of(out: &mut Base, floating: bool, q: &[f64], v: &[f64]) {
    if !floating || q.len() < 7 || v.len() < 6 {
        *out = Base::default();
        return;
    }
    out.valid = true;
    out.position = qa([q[0], q[1], q[2]], res::POSITION);
    out.orientation = qa([q[3], q[4], q[5], q[6]], res::QUATERNION);
    out.linear_velocity_b = qa([v[0], v[1], v[2]], res::VELOCITY);
    out.angular_velocity_b = qa([v[3], v[4], v[5]], res::VELOCITY);
    out.rpy = f3(&matrix_to_rpy(&quat_xyzw_to_matrix(q[3], q[4], q[5], q[6])));
}

/// The robot's collision shapes as one scene entity per body, each in its body's frame.
fn robot_scene(model: &Model, body_names: &[String]) -> SceneUpdate {
    let color = |part: &str| {
        if part.contains("gripper") || part.contains("eef") || part.contains("manipulator") {
            Color {
                r: 0.85,
                g: 0.45,
                b: 0.1,
                a: 0.9,
            }
        } else {
            Color {
                r: 0.15,
                g: 0.3,
                b: 0.75,
                a: 0.85,
            }
        }
    };
    let mut entities: Vec<SceneEntity> = Vec::new();
    for c in model.collisions.iter().filter(|c| c.parent_joint > 0) {
        let frame = &body_names[c.parent_joint];
        let idx = match entities.iter().position(|e| &e.frame_id == frame) {
            Some(i) => i,
            None => {
                entities.push(SceneEntity {
                    frame_id: frame.clone(),
                    id: format!("robot/{frame}"),
                    frame_locked: true,
                    ..SceneEntity::default()
                });
                entities.len() - 1
            }
        };
        add_shape(&mut entities[idx], &c.shape, &c.placement, color(&c.link));
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// Adds `shape` at `placement` in the entity's frame (a capsule as a cylinder and two balls; a
/// mesh is not drawn).
fn add_shape(e: &mut SceneEntity, shape: &Shape, placement: &Se3, color: Color) {
    let p = placement;
    let pose = |offset: Vec3| Pose {
        position: Some(vector3(&(p.translation + p.rotation * offset))),
        orientation: Some(quat(&p.rotation)),
    };
    let size = |x: f64, y: f64, z: f64| Some(Vector3 { x, y, z });
    let col = Some(color);
    let cylinder = |radius: f64, length: f64| CylinderPrimitive {
        pose: Some(pose(Vec3::zeros())),
        size: size(2.0 * radius, 2.0 * radius, length),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: col,
    };
    let ball = |radius: f64, offset: Vec3| SpherePrimitive {
        pose: Some(pose(offset)),
        size: size(2.0 * radius, 2.0 * radius, 2.0 * radius),
        color: col,
    };
    match shape {
        Shape::Box { size: s } => e.cubes.push(CubePrimitive {
            pose: Some(pose(Vec3::zeros())),
            size: size(s[0], s[1], s[2]),
            color: col,
        }),
        Shape::Cylinder { radius, length } => e.cylinders.push(cylinder(*radius, *length)),
        Shape::Capsule { radius, length } => {
            e.cylinders.push(cylinder(*radius, *length));
            for end in [-0.5, 0.5] {
                e.spheres
                    .push(ball(*radius, Vec3::new(0.0, 0.0, end * length)));
            }
        }
        Shape::Sphere { radius } => e.spheres.push(ball(*radius, Vec3::zeros())),
        Shape::Mesh { .. } => {}
    }
}
