//! The MuJoCo backend of the robot interface: joint-level PD (the paper's Eq. 9) evaluated
//! inside the physics loop at the physics rate, commands taken at the control rate, optional
//! actuation delay, sensor noise and bias, and ground truth on the side.

use crate::actuators::{ActuatorConfig, ActuatorModel, ServoState};
use crate::faults::Fault;
use crate::mjcf::{
    foot_sensor_name, jaw_joint_names, Integrator, JointDynamics, MjcfOptions, FINGER_PER_JAW_RAD,
    JAW_MAX_ANGLE,
};
use crate::mujoco::{JointAddress, MujocoModel, SimError};
use crate::scene::Scene;
use locoman_model::layout::LegJoint;
use locoman_model::{FrameIndex, JointKind, JointRole, Leg, Model, RobotLayout, Side};
use locoman_robot::servo_gains::{servo_goal, FEEDFORWARD_LIMIT_RAD};
use locoman_robot::{
    Contact, GroundTruth, GroundTruthSource, Imu, JointCommand, Robot, RobotCommand, RobotError,
    SensorReadings, ServoGains, ARM_SERVO_GAINS,
};
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Sensor imperfections, all zero by default. Standard deviations are per reading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorNoise {
    /// Gyro white noise, rad/s.
    pub gyro_std: f64,
    /// Gyro constant bias, rad/s (base frame).
    pub gyro_bias: [f64; 3],
    /// Accelerometer white noise, m/s².
    pub accel_std: f64,
    /// Accelerometer constant bias, m/s² (base frame).
    pub accel_bias: [f64; 3],
    /// Encoder resolution, rad (0: exact); positions are rounded to it.
    pub encoder_resolution: f64,
    /// Joint velocity white noise, rad/s.
    pub joint_velocity_std: f64,
    /// Position resolution of the arm servos' encoders, rad (0: as `encoder_resolution`); the
    /// manipulator joints' positions are rounded to it instead.
    pub servo_encoder_resolution: f64,
    /// Velocity resolution of the arm servos, rad/s (0: as the legs, with
    /// `joint_velocity_std`); the manipulator joints' velocities are rounded to it instead.
    pub servo_velocity_resolution: f64,
    /// Foot force white noise, N.
    pub foot_force_std: f64,
    /// IMU attitude white noise, rad per axis (a small random rotation in the base frame).
    pub orientation_std: f64,
    /// IMU heading drift, rad/s: the reported attitude turns about the world z axis by this
    /// rate times the time (an attitude filter's yaw is not observable from gravity).
    pub yaw_drift: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self {
            gyro_std: 0.0,
            gyro_bias: [0.0; 3],
            accel_std: 0.0,
            accel_bias: [0.0; 3],
            encoder_resolution: 0.0,
            joint_velocity_std: 0.0,
            servo_encoder_resolution: 0.0,
            servo_velocity_resolution: 0.0,
            foot_force_std: 0.0,
            orientation_std: 0.0,
            yaw_drift: 0.0,
            seed: 0,
        }
    }
}

/// Simulation settings (TOML table `[sim]` of a scene file). Defaults follow the issue: physics
/// at 2 kHz, control at 400 Hz.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics (and joint PD) step, s.
    pub physics_dt: f64,
    /// Control period, s (a whole multiple of `physics_dt`).
    pub control_dt: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Delay between a command and its effect on the actuators, s (rounded to physics steps).
    pub actuation_delay: f64,
    /// Age of the readings a controller gets, s (rounded to control periods): the readings
    /// of `sensor_delay / control_dt` ticks ago.
    pub sensor_delay: f64,
    /// The actuator model (TOML `[sim.actuators]`, see [`crate::actuators`]).
    pub actuators: ActuatorConfig,
    /// Rotor armature on every actuated joint, kg·m².
    pub armature: f64,
    /// Initial base height, m (default: the standing pose with the feet just carrying the
    /// weight, 0.2848 m minus about 1.5 mm of contact penetration).
    pub initial_height: f64,
    /// Sensor imperfections.
    pub noise: SensorNoise,
    /// Skip contact tests between the robot's body pairs that cannot touch within the joint
    /// ranges ([`crate::self_collision`]; the built-in LocoMan's list). On by default; off
    /// tests every pair as MuJoCo does by default (the same runs, slower).
    pub exclude_unreachable_self_contacts: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_dt: 0.0005,
            control_dt: 0.0025,
            integrator: Integrator::ImplicitFast,
            actuation_delay: 0.0,
            sensor_delay: 0.0,
            actuators: ActuatorConfig::default(),
            armature: 0.0,
            initial_height: 0.2835,
            noise: SensorNoise::default(),
            exclude_unreachable_self_contacts: true,
        }
    }
}

impl SimConfig {
    /// These settings with the real robot's actuators ([`ActuatorModel::Realistic`]) and
    /// latencies: readings one control period old (a 500 Hz state message in transit), and
    /// commands acting 1 ms after they are written.
    pub fn realistic(mut self) -> Self {
        self.actuators.model = ActuatorModel::Realistic;
        self.sensor_delay = self.control_dt;
        self.actuation_delay = 0.001;
        self
    }

    /// Checks the values and returns the number of physics steps per control step.
    pub fn validate(&self) -> Result<usize, SimError> {
        let bad = |reason: String| Err(SimError::Config { reason });
        if !(self.physics_dt > 0.0 && self.physics_dt <= 0.01) {
            return bad(format!(
                "sim.physics_dt = {} s must be in (0, 0.01]",
                self.physics_dt
            ));
        }
        let ratio = self.control_dt / self.physics_dt;
        if !(self.control_dt.is_finite() && self.control_dt <= 1.0)
            || self.control_dt < self.physics_dt
            || (ratio - ratio.round()).abs() > 1e-6
        {
            return bad(format!(
                "sim.control_dt = {} s must be a whole multiple of sim.physics_dt = {} s, at most 1 s",
                self.control_dt, self.physics_dt
            ));
        }
        if !(self.actuation_delay >= 0.0 && self.actuation_delay <= 1.0) {
            return bad(format!(
                "sim.actuation_delay = {} s must be in [0, 1]",
                self.actuation_delay
            ));
        }
        if !(self.sensor_delay >= 0.0 && self.sensor_delay <= 1.0) {
            return bad(format!(
                "sim.sensor_delay = {} s must be in [0, 1]",
                self.sensor_delay
            ));
        }
        if let Err(reason) = self.actuators.validate() {
            return bad(reason);
        }
        if !(self.armature.is_finite() && self.armature >= 0.0) {
            return bad(format!("sim.armature = {} must be ≥ 0", self.armature));
        }
        if !(self.initial_height > 0.0 && self.initial_height < 10.0) {
            return bad(format!(
                "sim.initial_height = {} m must be in (0, 10)",
                self.initial_height
            ));
        }
        let n = &self.noise;
        for (key, x) in [
            ("sim.noise.gyro_std", n.gyro_std),
            ("sim.noise.accel_std", n.accel_std),
            ("sim.noise.encoder_resolution", n.encoder_resolution),
            ("sim.noise.joint_velocity_std", n.joint_velocity_std),
            (
                "sim.noise.servo_encoder_resolution",
                n.servo_encoder_resolution,
            ),
            (
                "sim.noise.servo_velocity_resolution",
                n.servo_velocity_resolution,
            ),
            ("sim.noise.foot_force_std", n.foot_force_std),
            ("sim.noise.orientation_std", n.orientation_std),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return bad(format!("{key} = {x} must be ≥ 0"));
            }
        }
        for (key, b) in [
            ("sim.noise.gyro_bias", n.gyro_bias),
            ("sim.noise.accel_bias", n.accel_bias),
        ] {
            if let Some(x) = b.iter().find(|x| !(x.is_finite() && x.abs() <= 10.0)) {
                return bad(format!("{key} has {x}: each axis must be within ±10"));
            }
        }
        if !n.yaw_drift.is_finite() {
            return bad(format!(
                "sim.noise.yaw_drift = {} must be finite",
                n.yaw_drift
            ));
        }
        Ok(ratio.round() as usize)
    }
}

/// Per actuated joint: where it is in MuJoCo and its actuator.
#[derive(Debug, Clone, Copy)]
struct Actuated {
    address: JointAddress,
    actuator: usize,
    effort: f64,
}

/// How an actuated joint turns its command into torque.
#[derive(Debug, Clone, Copy)]
enum Drive {
    /// The PD law exactly, within the effort limit.
    Ideal,
    /// A Go1 motor: the PD law within its torque–speed range.
    Go1(LegJoint),
    /// An XC330 servo's position loop on `q_des` with these gains.
    Servo(ServoGains),
}

/// LocoMan (or any model) in MuJoCo behind the [`Robot`] interface.
pub struct SimRobot {
    sim: MujocoModel,
    /// The legged layout (`None` for a model that is not a legged robot, e.g. a fixed arm).
    layout: Option<RobotLayout>,
    config: SimConfig,
    substeps: usize,
    actuated: Vec<Actuated>,
    jaws: Vec<[(usize, usize); 2]>,
    /// Each gripper's finger target now, m (follows the command at the jaw servo's speed).
    jaw_openings: [f64; 2],
    /// How fast a finger target may move, m/s ([`ActuatorConfig::jaw_finger_speed`]).
    jaw_finger_speed: f64,
    /// The jaw fingers' actuator (its command-to-opening map).
    jaw_actuator: crate::mjcf::JawActuator,
    command: RobotCommand,
    /// Written commands with the physics step from which each acts.
    pending: VecDeque<(u64, RobotCommand)>,
    delay_steps: usize,
    imu: Option<(usize, usize, usize)>,
    feet: Vec<Option<usize>>,
    /// Per actuated joint: a manipulator joint (an arm servo, not a Go1 motor).
    arm_servo: Vec<bool>,
    /// The torques applied at the last physics step (a buffer reused every step).
    applied: Vec<f64>,
    /// Each actuated joint's `(idx_q, idx_v)` in the model's state vectors.
    actuated_state: Vec<(usize, usize)>,
    /// Commands that went out of force, reused for the next written ones.
    spare_commands: Vec<RobotCommand>,
    /// Per actuated joint: its drive, and a servo's internal state.
    drives: Vec<Drive>,
    servo_states: Vec<ServoState>,
    /// With a sensor delay: the last readings not yet delivered (oldest first), the delivered
    /// ones and the delay in control ticks.
    sensor_queue: VecDeque<SensorReadings>,
    delivered: SensorReadings,
    sensor_delay_ticks: usize,
    /// What each MuJoCo geom is to the body-contact flags.
    body_geom: Vec<BodyGeom>,
    /// MuJoCo's id of the floor geom, if the scene has one.
    floor_geom: Option<usize>,
    readings: SensorReadings,
    truth: GroundTruth,
    rng: rand::rngs::Xoshiro256PlusPlus,
    steps: u64,
    /// The scene's faults, the MuJoCo body of each push, and each encoder bias's joint.
    faults: Vec<Fault>,
    push_bodies: Vec<Option<usize>>,
    encoder_bias: Vec<f64>,
    /// Bodies a push acted on at the last physics step (their applied wrench is cleared).
    pushed: Vec<usize>,
}

impl SimRobot {
    /// Builds the simulation of `model` in `scene`, standing at the reference pose.
    ///
    /// ```
    /// use locoman_control::joint_pd::stand_command_at;
    /// use locoman_robot::{GroundTruthSource, Robot};
    /// use locoman_sim::{Scene, SimRobot};
    ///
    /// let model = locoman_model::assets::locoman();
    /// let scene = Scene::builtin("flat")?;
    /// let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    /// let stand = stand_command_at(&model, scene.sim.initial_height);
    /// for _ in 0..200 {
    ///     robot.write(&stand)?; // one control tick: PD at the physics rate
    ///     robot.step()?;
    /// }
    /// assert_eq!(robot.read().q.len(), 18);
    /// assert!(robot.ground_truth().q[2] > 0.2, "standing on the PD stand");
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(model: &Model, config: SimConfig, scene: &Scene) -> Result<Self, SimError> {
        let substeps = config.validate()?;
        for f in &scene.faults {
            f.validate(model)?;
        }
        let nominal = model;
        let simulated = crate::faults::simulated_model(model, &scene.faults);
        let model = &simulated;
        let realistic = config.actuators.model == ActuatorModel::Realistic;
        let roles = locoman_model::layout::actuated_roles(model);
        // Indexed by joint index (0 the universe, then `model.joints`).
        let mut joint_dynamics = vec![JointDynamics::default(); model.joints.len() + 1];
        let armature = config.actuators.armature(model);
        let mut drives = Vec::with_capacity(roles.len());
        let actuated_ids =
            (0..model.joints.len()).filter(|&i| model.joints[i].kind != JointKind::FreeFlyer);
        for ((id, role), armature) in actuated_ids.zip(&roles).zip(armature) {
            let (drive, friction) = match (realistic, role) {
                (true, Some(JointRole::Leg(_, joint))) => {
                    (Drive::Go1(*joint), config.actuators.go1.friction)
                }
                (true, Some(JointRole::Arm(_, joint))) => {
                    (Drive::Servo(ARM_SERVO_GAINS[joint.index()]), 0.0)
                }
                _ => (Drive::Ideal, 0.0),
            };
            joint_dynamics[id + 1] = JointDynamics { armature, friction };
            drives.push(drive);
        }
        let options = MjcfOptions {
            timestep: config.physics_dt,
            integrator: config.integrator,
            floor_friction: Some(scene.floor.friction),
            armature: config.armature,
            joint_dynamics,
            jaw_actuator: config.actuators.jaw_actuator(),
            world_extra: scene.to_mjcf()?,
            sections_extra: scene.tendons_mjcf(),
            excluded_body_pairs: if config.exclude_unreachable_self_contacts {
                crate::self_collision::builtin_exclusions(model)
            } else {
                Vec::new()
            },
            ..MjcfOptions::default()
        };
        let sim = MujocoModel::new(model, &options)?;
        let mj = sim.mj.clone();
        let id = |kind: MjtObjBase, name: &str| mj.name_to_id(kind, name);
        let mut actuated = Vec::new();
        for (j, a) in model.joints.iter().zip(sim.addresses()) {
            if j.kind == JointKind::FreeFlyer {
                continue;
            }
            let actuator =
                id(MjtObjBase::mjOBJ_ACTUATOR, &j.name).ok_or_else(|| SimError::MissingJoint {
                    joint: j.name.clone(),
                })?;
            let effort = if j.limits.effort.is_finite() && j.limits.effort > 0.0 {
                j.limits.effort
            } else {
                1e3
            };
            actuated.push(Actuated {
                address: *a,
                actuator,
                effort,
            });
        }
        let layout = RobotLayout::from_model(model).ok();
        let grippers = layout.as_ref().and_then(|l| l.grippers().ok());
        let mut jaws = Vec::new();
        for &gripper in grippers.iter().flatten() {
            let [ja, jb] = jaw_joint_names(&model.frames[gripper].name);
            let mut pair = [(0, 0); 2];
            for (slot, name) in pair.iter_mut().zip([ja, jb]) {
                let act = id(MjtObjBase::mjOBJ_ACTUATOR, &name).ok_or_else(|| {
                    SimError::MissingJoint {
                        joint: name.clone(),
                    }
                })?;
                let jid =
                    id(MjtObjBase::mjOBJ_JOINT, &name).ok_or_else(|| SimError::MissingJoint {
                        joint: name.clone(),
                    })?;
                *slot = (act, mj.jnt_qposadr()[jid] as usize);
            }
            jaws.push(pair);
        }
        let sensor =
            |name: &str| id(MjtObjBase::mjOBJ_SENSOR, name).map(|s| mj.sensor_adr()[s] as usize);
        let imu = match (sensor("imu_quat"), sensor("imu_gyro"), sensor("imu_acc")) {
            (Some(a), Some(b), Some(c)) => Some((a, b, c)),
            _ => None,
        };
        let feet = layout
            .as_ref()
            .map_or([None; 4], |l| l.feet().map(Some))
            .iter()
            .map(|f| f.and_then(|f| sensor(&foot_sensor_name(&model.frames[f].name))))
            .collect();
        // The robot's own geoms (named `{link}_collision_{k}` by the MJCF writer) other than
        // feet and arm links (which may touch what they grasp): a contact on one is a body
        // contact; on a thigh or calf link against the floor, a leg resting on the floor.
        let body_geom = (0..mj.ffi().ngeom as usize)
            .map(|g| {
                let name = mj.id_to_name(MjtObjBase::mjOBJ_GEOM, g).unwrap_or("");
                let link = name.split_once("_collision_").map(|(link, _)| link);
                match (link.and_then(|l| model.frame_id(l)), &layout) {
                    (Some(f), Some(layout)) => {
                        if layout.foot_of(f).is_some() || layout.arm_of(f).is_some() {
                            BodyGeom::NotBody
                        } else if matches!(
                            layout.frame_role(model, f),
                            Some(JointRole::Leg(_, LegJoint::Thigh | LegJoint::Calf))
                        ) {
                            BodyGeom::LegLink
                        } else {
                            BodyGeom::Body
                        }
                    }
                    (Some(_), None) => BodyGeom::Body,
                    (None, _) => BodyGeom::NotBody,
                }
            })
            .collect();
        let floor_geom = id(MjtObjBase::mjOBJ_GEOM, "floor");
        let n = actuated.len();
        let stand = locoman_model::assets::standing_configuration(model, config.initial_height);
        let joints: Vec<JointCommand> = model
            .actuated_joints()
            .map(|j| JointCommand {
                q_des: stand[j.idx_q],
                kp: 0.0,
                kd: 0.0,
                ..JointCommand::default()
            })
            .collect();
        let delay_steps = (config.actuation_delay / config.physics_dt).round() as usize;
        let sensor_delay_ticks = (config.sensor_delay / config.control_dt).round() as usize;
        let jaw_finger_speed = config.actuators.jaw_finger_speed();
        let jaw_actuator = config.actuators.jaw_actuator();
        let command = RobotCommand {
            joints,
            gripper_jaws: [0.02, 0.02],
        };
        let rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(config.noise.seed);
        let mut push_bodies = Vec::new();
        let mut encoder_bias = vec![0.0; n];
        for f in &scene.faults {
            match f {
                Fault::Push { body, .. } => {
                    let b = id(MjtObjBase::mjOBJ_BODY, body).ok_or_else(|| SimError::Config {
                        reason: format!("fault `push`: no body `{body}` in the simulation"),
                    })?;
                    push_bodies.push(Some(b));
                }
                Fault::EncoderBias { joint, bias } => {
                    if let Some(k) = nominal.actuated_joints().position(|j| &j.name == joint) {
                        encoder_bias[k] += bias;
                    }
                    push_bodies.push(None);
                }
                _ => push_bodies.push(None),
            }
        }
        let mut robot = Self {
            sim,
            config,
            substeps,
            actuated,
            jaws,
            jaw_openings: [0.02 * FINGER_PER_JAW_RAD; 2],
            jaw_finger_speed,
            jaw_actuator,
            command: command.clone(),
            pending: VecDeque::new(),
            delay_steps,
            imu,
            feet,
            arm_servo: (0..n)
                .map(|k| layout.as_ref().is_some_and(|l| l.is_arm_actuator(k)))
                .collect(),
            applied: vec![0.0; n],
            actuated_state: model
                .actuated_joints()
                .map(|j| (j.idx_q, j.idx_v))
                .collect(),
            spare_commands: Vec::with_capacity(4),
            servo_states: vec![ServoState::default(); drives.len()],
            drives,
            sensor_queue: VecDeque::with_capacity(sensor_delay_ticks),
            delivered: SensorReadings::default(),
            sensor_delay_ticks,
            layout,
            body_geom,
            floor_geom,
            readings: SensorReadings {
                q: vec![0.0; n],
                dq: vec![0.0; n],
                tau: vec![0.0; n],
                ..SensorReadings::default()
            },
            truth: GroundTruth::default(),
            rng,
            steps: 0,
            faults: scene.faults.clone(),
            push_bodies,
            encoder_bias,
            pushed: Vec::new(),
        };
        robot.reset(&stand)?;
        Ok(robot)
    }

    /// Puts the robot at configuration `q` (model convention) at rest, time zero.
    pub fn reset(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.sim.data.reset();
        let v = vec![0.0; self.sim.model().nv];
        self.sim.set_state(q, &v)?;
        self.pending.clear();
        self.steps = 0;
        self.servo_states.fill(ServoState::default());
        let qpos = self.sim.data.qpos();
        for (now, pair) in self.jaw_openings.iter_mut().zip(&self.jaws) {
            *now = qpos[pair[0].1];
        }
        self.sensor_queue.clear();
        self.refresh(&vec![0.0; self.actuated.len()]);
        self.delay_readings();
        Ok(())
    }

    /// The MuJoCo model and data (for tests and tools).
    pub fn mujoco(&self) -> &MujocoModel {
        &self.sim
    }

    /// Mutable access to MuJoCo (to place scene objects in tests and tools).
    pub fn mujoco_mut(&mut self) -> &mut MujocoModel {
        &mut self.sim
    }

    /// The robot's layout (legs, feet, arms, grippers); `None` for a model that is not a
    /// legged robot.
    pub fn layout(&self) -> Option<&RobotLayout> {
        self.layout.as_ref()
    }

    /// True world pose of gripper `side` ([`Self::frame_pose`]); `None` without grippers.
    pub fn gripper_pose(&self, side: Side) -> Option<locoman_model::spatial::Se3> {
        self.frame_pose(self.layout.as_ref()?.arm(side).ok()?.gripper)
    }

    /// True world pose of the foot of `leg` ([`Self::frame_pose`]); `None` without legs.
    pub fn foot_pose(&self, leg: Leg) -> Option<locoman_model::spatial::Se3> {
        self.frame_pose(self.layout.as_ref()?.leg(leg).foot)
    }

    /// True world pose of a model frame: forward kinematics of the true configuration (our
    /// kinematics agree with MuJoCo's to 1e-9). `None` for an index past the model's frames.
    pub fn frame_pose(&self, f: FrameIndex) -> Option<locoman_model::spatial::Se3> {
        let model = self.sim.model();
        model.frames.get(f)?;
        let mut data = locoman_dynamics::Data::new(model);
        locoman_dynamics::algorithm::kinematics::forward_kinematics(
            model,
            &mut data,
            &self.truth.q,
        )
        .ok()?;
        let fr = &model.frames[f];
        Some(data.o_m_i[fr.parent_joint] * fr.placement)
    }

    /// The settings this robot was built with.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Physics steps per control step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// One physics step with the joint PD and the faults acting now; returns the applied
    /// torques.
    fn physics_step(&mut self, cmd: &RobotCommand, tau: &mut [f64], with_sensors: bool) {
        let time = self.steps as f64 * self.config.physics_dt;
        let mut derate = 1.0;
        for f in self.faults.iter().filter(|f| f.active(time)) {
            if let Fault::TorqueDerate { factor, .. } = f {
                derate *= factor;
            }
        }
        {
            let qpos = self.sim.data.qpos();
            let qvel = self.sim.data.qvel();
            for (k, (a, c)) in self.actuated.iter().zip(&cmd.joints).enumerate() {
                let q = qpos[a.address.qpos];
                let dq = qvel[a.address.dof];
                let limit = if self.arm_servo[k] {
                    a.effort
                } else {
                    a.effort * derate
                };
                let pd = || c.kp * (c.q_des - q) + c.kd * (c.dq_des - dq) + c.tau_ff;
                tau[k] = match self.drives[k] {
                    Drive::Ideal => pd().clamp(-limit, limit),
                    Drive::Go1(joint) => {
                        let (lo, hi) = self.config.actuators.go1.torque_range(joint, derate, dq);
                        pd().clamp(lo, hi)
                    }
                    Drive::Servo(gains) => self.config.actuators.servo.torque(
                        gains,
                        &mut self.servo_states[k],
                        servo_goal(c, gains, FEEDFORWARD_LIMIT_RAD),
                        q,
                        dq,
                        self.config.physics_dt,
                    ),
                };
            }
        }
        // Pushes: the wrench of every push acting now, summed per body; cleared when over.
        {
            let applied = self.sim.data.xfrc_applied_mut();
            for b in self.pushed.drain(..) {
                applied[b] = [0.0; 6];
            }
            for (f, b) in self.faults.iter().zip(&self.push_bodies) {
                if let (Fault::Push { force, .. }, Some(b)) = (f, b) {
                    if f.active(time) {
                        for a in 0..3 {
                            applied[*b][a] += force[a];
                        }
                        self.pushed.push(*b);
                    }
                }
            }
        }
        let ctrl = self.sim.data.ctrl_mut();
        for (a, t) in self.actuated.iter().zip(tau.iter()) {
            ctrl[a.actuator] = *t;
        }
        // A realistic jaw servo turns at most at its no-load speed: the fingers' target follows
        // the command at that rate.
        let step = self.jaw_finger_speed * self.config.physics_dt;
        for ((pair, target), now) in self
            .jaws
            .iter()
            .zip(cmd.gripper_jaws)
            .zip(self.jaw_openings.iter_mut())
        {
            let opening = self.jaw_actuator.target_opening(target);
            *now += (opening - *now).clamp(-step, step);
            for (act, _) in pair {
                ctrl[*act] = *now;
            }
        }
        if with_sensors {
            self.sim.data.step();
        } else {
            self.sim.step_without_sensors();
        }
    }

    /// With a sensor delay, queues the fresh readings and delivers those of
    /// `sensor_delay_ticks` ticks ago (the oldest while the queue fills); buffers are reused.
    fn delay_readings(&mut self) {
        let ticks = self.sensor_delay_ticks;
        if ticks == 0 {
            return;
        }
        if self.sensor_queue.len() >= ticks {
            if let Some(mut oldest) = self.sensor_queue.pop_front() {
                std::mem::swap(&mut oldest, &mut self.delivered);
                oldest.clone_from(&self.readings);
                self.sensor_queue.push_back(oldest);
            }
        } else {
            self.sensor_queue.push_back(self.readings.clone());
            if let Some(front) = self.sensor_queue.front() {
                self.delivered.clone_from(front);
            }
        }
    }

    /// Sets the position-loop gains of the arm servo on actuated joint `k` (the registers a
    /// driver wrote, on the hardware-in-the-loop bench); `false` when `k` is not a modelled
    /// servo.
    pub fn set_servo_gains(&mut self, k: usize, gains: ServoGains) -> bool {
        match self.drives.get_mut(k) {
            Some(Drive::Servo(g)) => {
                *g = gains;
                true
            }
            _ => false,
        }
    }

    /// Updates readings and ground truth from MuJoCo's current state.
    fn refresh(&mut self, tau: &[f64]) {
        // Everything reuses last tick's buffers (the state vectors, the contact list and its
        // names): nothing is allocated once the contact count has been seen before.
        let time = self.steps as f64 * self.config.physics_dt;
        let (nq, nv) = (self.sim.model().nq, self.sim.model().nv);
        let mut q = std::mem::take(&mut self.truth.q);
        let mut v = std::mem::take(&mut self.truth.v);
        q.resize(nq, 0.0);
        v.resize(nv, 0.0);
        self.sim.read_state(&mut q, &mut v);
        let noise = &self.config.noise;
        let gauss = |rng: &mut rand::rngs::Xoshiro256PlusPlus, std: f64| -> f64 {
            if std == 0.0 {
                return 0.0;
            }
            let u1: f64 = rng.random_range(f64::EPSILON..1.0);
            let u2: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            std * (-2.0 * u1.ln()).sqrt() * u2.cos()
        };
        let sensordata = self.sim.data.sensordata();
        let mut feet = [0.0; 4];
        for (k, adr) in self.feet.iter().enumerate() {
            if let Some(a) = adr {
                feet[k] = sensordata[*a];
            }
        }
        let r = &mut self.readings;
        r.time = time;
        let round = |x: f64, step: f64| {
            if step > 0.0 {
                (x / step).round() * step
            } else {
                x
            }
        };
        for (k, &(iq, iv)) in self.actuated_state.iter().enumerate() {
            let servo = self.arm_servo[k];
            let reads = q[iq] + self.encoder_bias[k];
            r.q[k] = if servo && noise.servo_encoder_resolution > 0.0 {
                round(reads, noise.servo_encoder_resolution)
            } else {
                round(reads, noise.encoder_resolution)
            };
            r.dq[k] = if servo && noise.servo_velocity_resolution > 0.0 {
                round(v[iv], noise.servo_velocity_resolution)
            } else {
                v[iv] + gauss(&mut self.rng, noise.joint_velocity_std)
            };
            r.tau[k] = tau[k];
        }
        let imu_frozen = self
            .faults
            .iter()
            .any(|f| matches!(f, Fault::ImuDropout { .. }) && f.active(time));
        if let (Some((iq, ig, ia)), false) = (self.imu, imu_frozen) {
            let s = sensordata;
            let mut imu = Imu {
                orientation_xyzw: [s[iq + 1], s[iq + 2], s[iq + 3], s[iq]],
                gyro_b: [s[ig], s[ig + 1], s[ig + 2]],
                accelerometer_b: [s[ia], s[ia + 1], s[ia + 2]],
            };
            for a in 0..3 {
                imu.gyro_b[a] += noise.gyro_bias[a] + gauss(&mut self.rng, noise.gyro_std);
                imu.accelerometer_b[a] +=
                    noise.accel_bias[a] + gauss(&mut self.rng, noise.accel_std);
            }
            if noise.orientation_std > 0.0 || noise.yaw_drift != 0.0 {
                use locoman_model::spatial::{
                    exp_so3, matrix_to_quat_xyzw, quat_xyzw_to_matrix, Vec3,
                };
                let [x, y, z, w] = imu.orientation_xyzw;
                let jitter = Vec3::new(
                    gauss(&mut self.rng, noise.orientation_std),
                    gauss(&mut self.rng, noise.orientation_std),
                    gauss(&mut self.rng, noise.orientation_std),
                );
                let drift = exp_so3(&Vec3::new(0.0, 0.0, noise.yaw_drift * time));
                let r = drift * quat_xyzw_to_matrix(x, y, z, w) * exp_so3(&jitter);
                imu.orientation_xyzw = matrix_to_quat_xyzw(&r);
            }
            r.imu = imu;
        }
        for (k, f) in feet.iter().enumerate() {
            r.foot_forces[k] = (f + gauss(&mut self.rng, noise.foot_force_std)).max(0.0);
        }
        for f in self.faults.iter().filter(|f| f.active(time)) {
            if let Fault::FootSensor { foot, .. } = f {
                r.foot_forces[*foot] = 0.0;
            }
        }
        let qpos = self.sim.data.qpos();
        for (k, pair) in self.jaws.iter().enumerate() {
            let opening = 0.5 * (qpos[pair[0].1] + qpos[pair[1].1]);
            r.gripper_jaws[k] = self.jaw_actuator.angle_of_opening(opening);
        }
        let class = |g: i32| {
            usize::try_from(g)
                .ok()
                .and_then(|g| self.body_geom.get(g).copied())
                .unwrap_or(BodyGeom::NotBody)
        };
        let on_floor = |g: i32| usize::try_from(g).ok() == self.floor_geom;
        let (mut leg_floor_contact, mut other_body_contact) = (false, false);
        let found = self.sim.data.contact();
        let mut contacts = std::mem::take(&mut self.truth.contacts);
        contacts.resize_with(found.len(), Contact::default);
        for (k, (c, out)) in found.iter().zip(contacts.iter_mut()).enumerate() {
            for (g, other) in [(c.geom[0], c.geom[1]), (c.geom[1], c.geom[0])] {
                match class(g) {
                    BodyGeom::LegLink if on_floor(other) => leg_floor_contact = true,
                    BodyGeom::LegLink | BodyGeom::Body => other_body_contact = true,
                    BodyGeom::NotBody => {}
                }
            }
            // Each side is a geom, or (geom −1) a flex: a cloth, named as in the scene.
            for ((name, g), f) in out.shapes.iter_mut().zip(c.geom).zip(c.flex) {
                name.clear();
                let named = match (usize::try_from(g), usize::try_from(f)) {
                    (Ok(g), _) => self.sim.mj.id_to_name(MjtObjBase::mjOBJ_GEOM, g),
                    (Err(_), Ok(f)) => self.sim.mj.id_to_name(MjtObjBase::mjOBJ_FLEX, f),
                    _ => None,
                };
                if let Some(n) = named {
                    name.push_str(n);
                }
            }
            out.position_w = c.pos;
            out.normal_force = self.sim.data.contact_force(k)[0].abs();
        }
        self.truth = GroundTruth {
            time,
            q,
            v,
            foot_forces: feet,
            body_contact: leg_floor_contact || other_body_contact,
            leg_floor_contact,
            other_body_contact,
            contacts,
        };
    }
}

/// What a geom is to the body-contact flags of [`GroundTruth`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BodyGeom {
    /// Not the robot's body: a foot, an arm link, a jaw, the scene.
    NotBody,
    /// A thigh or calf link (a leg on the floor is the bimanual seat's support).
    LegLink,
    /// The trunk, a hip, any other link.
    Body,
}

impl Robot for SimRobot {
    fn joint_count(&self) -> usize {
        self.actuated.len()
    }

    fn truth(&self) -> Option<&GroundTruth> {
        Some(&self.truth)
    }

    fn control_dt(&self) -> f64 {
        self.config.control_dt
    }

    fn read(&self) -> &SensorReadings {
        if self.sensor_delay_ticks > 0 {
            &self.delivered
        } else {
            &self.readings
        }
    }

    fn write(&mut self, command: &RobotCommand) -> Result<(), RobotError> {
        command.validate(self.actuated.len(), (0.0, JAW_MAX_ANGLE))?;
        // It acts `delay_steps` physics steps from now; its copy reuses a command that went
        // out of force (no allocation per tick).
        let mut copy = self.spare_commands.pop().unwrap_or(RobotCommand::EMPTY);
        copy.copy_from(command);
        self.pending
            .push_back((self.steps + self.delay_steps as u64, copy));
        Ok(())
    }

    fn step(&mut self) -> Result<(), RobotError> {
        // The torque buffer and the command in force are taken out for the physics steps and
        // put back: no allocation per step.
        let mut tau = std::mem::take(&mut self.applied);
        tau.resize(self.actuated.len(), 0.0);
        for substep in 0..self.substeps {
            while self
                .pending
                .front()
                .is_some_and(|(at, _)| *at <= self.steps)
            {
                if let Some((_, c)) = self.pending.pop_front() {
                    let old = std::mem::replace(&mut self.command, c);
                    self.spare_commands.push(old);
                }
            }
            let cmd = std::mem::replace(&mut self.command, RobotCommand::EMPTY);
            // Only the last physics step's sensors are read (by `refresh`, below).
            self.physics_step(&cmd, &mut tau, substep + 1 == self.substeps);
            self.command = cmd;
            self.steps += 1;
        }
        if self.sim.data.qpos().iter().any(|x| !x.is_finite()) {
            return Err(RobotError::Backend {
                reason: format!("simulation diverged at t = {:.4} s", self.truth.time),
            });
        }
        self.refresh(&tau);
        self.applied = tau;
        self.delay_readings();
        Ok(())
    }
}

impl GroundTruthSource for SimRobot {
    fn ground_truth(&self) -> &GroundTruth {
        &self.truth
    }
}
