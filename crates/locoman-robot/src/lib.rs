//! # locoman-robot
//!
//! The interface every robot backend implements — the MuJoCo simulator now, the real Go1 with
//! its Dynamixel loco-manipulators later — so that estimators and controllers never know which
//! one they drive.
//!
//! Each control tick a caller [`Robot::read`]s [`SensorReadings`], computes a [`RobotCommand`]
//! (per joint `q_des, q̇_des, τ_ff, Kp, Kd`, the joint-level PD of the paper's Eq. 9, plus two
//! gripper-jaw targets), [`Robot::write`]s it and [`Robot::step`]s. Joint vectors are in the
//! model's actuated-joint order (for LocoMan: FR leg, right arm, FL leg, left arm, RR leg, RL
//! leg). Units: rad, rad/s, N·m; jaw openings in rad of the jaw servo (larger = more open).
//!
//! Ground truth (what only a simulator knows) is a separate trait, [`GroundTruthSource`], for
//! tests and metrics; controllers must not use it.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

use serde::{Deserialize, Serialize};

pub mod servo_gains;
pub use servo_gains::{servo_goal, ServoGains, ARM_SERVO_GAINS};

/// Index of each leg in foot arrays: FR, FL, RR, RL.
pub const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];

/// One joint's command: the torque applied is
/// `τ = Kp (q_des − q) + Kd (q̇_des − q̇) + τ_ff`, clipped to the joint's effort limit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JointCommand {
    /// Desired position, rad.
    pub q_des: f64,
    /// Desired velocity, rad/s.
    pub dq_des: f64,
    /// Feed-forward torque, N·m.
    pub tau_ff: f64,
    /// Position gain, N·m/rad (≥ 0).
    pub kp: f64,
    /// Velocity gain, N·m·s/rad (≥ 0).
    pub kd: f64,
}

impl JointCommand {
    /// Pure damping (`Kd` only, no target): what an e-stop falls back to.
    pub fn damping(kd: f64) -> Self {
        Self {
            kd,
            ..Self::default()
        }
    }
}

/// A whole-robot command for one control tick.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotCommand {
    /// Per actuated joint, in model order.
    pub joints: Vec<JointCommand>,
    /// Jaw opening targets of the right and left gripper, rad (larger = more open).
    pub gripper_jaws: [f64; 2],
}

impl Clone for RobotCommand {
    fn clone(&self) -> Self {
        Self {
            joints: self.joints.clone(),
            gripper_jaws: self.gripper_jaws,
        }
    }

    /// [`RobotCommand::copy_from`]: reuses this command's joint buffer (the derived one would
    /// allocate every call).
    fn clone_from(&mut self, source: &Self) {
        self.copy_from(source);
    }
}

impl RobotCommand {
    /// No joints, jaws at 0 (a placeholder that allocates nothing).
    pub const EMPTY: Self = Self {
        joints: Vec::new(),
        gripper_jaws: [0.0; 2],
    };

    /// Makes this a copy of `other`, reusing this command's joint buffer (no allocation when
    /// it already holds as many joints).
    pub fn copy_from(&mut self, other: &RobotCommand) {
        self.joints.clear();
        self.joints.extend_from_slice(&other.joints);
        self.gripper_jaws = other.gripper_jaws;
    }

    /// Checks the command before anything moves: lengths, finiteness, non-negative gains,
    /// jaw targets within `jaw_range`.
    ///
    /// ```
    /// use locoman_robot::{JointCommand, RobotCommand, RobotError};
    ///
    /// let hold = JointCommand { q_des: 0.9, kp: 60.0, kd: 2.0, ..Default::default() };
    /// let mut cmd = RobotCommand { joints: vec![hold; 18], gripper_jaws: [0.02; 2] };
    /// assert!(cmd.validate(18, (0.0, 0.7)).is_ok());
    /// cmd.joints[4].kp = f64::NAN;
    /// assert!(matches!(cmd.validate(18, (0.0, 0.7)), Err(RobotError::BadCommand { .. })));
    /// assert!(cmd.validate(12, (0.0, 0.7)).is_err(), "wrong joint count");
    /// ```
    pub fn validate(&self, joints: usize, jaw_range: (f64, f64)) -> Result<(), RobotError> {
        if self.joints.len() != joints {
            return Err(RobotError::BadCommand {
                reason: format!("{} joint commands for {joints} joints", self.joints.len()),
            });
        }
        for (k, j) in self.joints.iter().enumerate() {
            for (name, x) in [
                ("q_des", j.q_des),
                ("dq_des", j.dq_des),
                ("tau_ff", j.tau_ff),
                ("kp", j.kp),
                ("kd", j.kd),
            ] {
                if !x.is_finite() {
                    return Err(RobotError::BadCommand {
                        reason: format!("joint {k}: {name} is {x}"),
                    });
                }
            }
            if j.kp < 0.0 || j.kd < 0.0 {
                return Err(RobotError::BadCommand {
                    reason: format!("joint {k}: negative gain (kp {}, kd {})", j.kp, j.kd),
                });
            }
        }
        for (side, x) in ["right", "left"].iter().zip(self.gripper_jaws) {
            if !x.is_finite() || x < jaw_range.0 || x > jaw_range.1 {
                return Err(RobotError::BadCommand {
                    reason: format!(
                        "{side} jaw target {x} outside [{}, {}] rad",
                        jaw_range.0, jaw_range.1
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Inertial measurement unit readings, in the IMU (base) frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Imu {
    /// Orientation world←base as a quaternion `(x, y, z, w)`.
    pub orientation_xyzw: [f64; 4],
    /// Angular velocity, base frame, rad/s.
    pub gyro_b: [f64; 3],
    /// Specific force (acceleration minus gravity), base frame, m/s².
    pub accelerometer_b: [f64; 3],
}

/// What the robot's own sensors report at one tick.
#[derive(Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorReadings {
    /// Time since start, s.
    pub time: f64,
    /// Joint positions, rad (actuated joints, model order).
    pub q: Vec<f64>,
    /// Joint velocities, rad/s.
    pub dq: Vec<f64>,
    /// Joint torques applied by the actuators, N·m.
    pub tau: Vec<f64>,
    /// IMU.
    pub imu: Imu,
    /// Normal contact force on each foot (FR, FL, RR, RL), N.
    pub foot_forces: [f64; 4],
    /// Measured jaw openings of the right and left gripper, rad.
    pub gripper_jaws: [f64; 2],
}

impl Clone for SensorReadings {
    fn clone(&self) -> Self {
        Self {
            time: self.time,
            q: self.q.clone(),
            dq: self.dq.clone(),
            tau: self.tau.clone(),
            imu: self.imu,
            foot_forces: self.foot_forces,
            gripper_jaws: self.gripper_jaws,
        }
    }

    /// Field by field, reusing this one's buffers (the derived one would allocate every call).
    fn clone_from(&mut self, source: &Self) {
        self.time = source.time;
        self.q.clone_from(&source.q);
        self.dq.clone_from(&source.dq);
        self.tau.clone_from(&source.tau);
        self.imu = source.imu;
        self.foot_forces = source.foot_forces;
        self.gripper_jaws = source.gripper_jaws;
    }
}

/// One contact the simulator found.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Contact {
    /// The two touching shapes (simulator geom names).
    pub shapes: [String; 2],
    /// Contact point, world frame, m.
    pub position_w: [f64; 3],
    /// Normal force, N (≥ 0).
    pub normal_force: f64,
}

impl Contact {
    /// Whether one of the two shapes' names starts with `prefix` (`"trunk"`, `"bed"`…).
    pub fn involves(&self, prefix: &str) -> bool {
        self.shapes.iter().any(|s| s.starts_with(prefix))
    }
}

/// What only a simulator knows, for tests and metrics.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Time since start, s.
    pub time: f64,
    /// Full configuration in the model's convention (base position, quaternion `xyzw`, joints).
    pub q: Vec<f64>,
    /// Full velocity in the model's convention (base twist in the base frame, joint rates).
    pub v: Vec<f64>,
    /// True normal contact force on each foot (FR, FL, RR, RL), N.
    pub foot_forces: [f64; 4],
    /// Whether any part of the robot other than feet, arms and grippers touches something:
    /// [`Self::leg_floor_contact`] or [`Self::other_body_contact`].
    pub body_contact: bool,
    /// Whether a thigh or calf (not a foot) rests on the floor: the bimanual seat's support on
    /// the rear thighs, and the front calves' push in its stand-up; a fall in any other posture.
    #[serde(default)]
    pub leg_floor_contact: bool,
    /// Whether any other part of the robot's body touches something — the trunk, a hip, a leg
    /// link on anything but the floor: a collision in every posture.
    #[serde(default)]
    pub other_body_contact: bool,
    /// Every contact of the step (robot and scene).
    pub contacts: Vec<Contact>,
}

impl GroundTruth {
    /// Whether the robot's body collided with something: any body contact, or with
    /// `leg_support` (seated on the rear legs, or rising to it) any but legs resting on the
    /// floor.
    ///
    /// ```
    /// use locoman_robot::GroundTruth;
    ///
    /// let seated = GroundTruth { body_contact: true, leg_floor_contact: true, ..Default::default() };
    /// assert!(!seated.collision(true), "the seat's thighs on the floor are intended");
    /// assert!(seated.collision(false), "in stance a thigh on the floor is a fall");
    /// ```
    pub fn collision(&self, leg_support: bool) -> bool {
        self.other_body_contact || (self.leg_floor_contact && !leg_support)
    }

    /// Whether any contact of the step involves a shape whose name starts with `prefix`.
    pub fn touching(&self, prefix: &str) -> bool {
        self.contacts.iter().any(|c| c.involves(prefix))
    }
}

/// Why a backend refused or failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// A command was malformed; nothing was applied.
    #[error("command refused: {reason}")]
    BadCommand {
        /// What is wrong.
        reason: String,
    },
    /// The backend failed (simulation diverged, link lost, ...).
    #[error("robot backend failure: {reason}")]
    Backend {
        /// What happened.
        reason: String,
    },
}

/// A robot that can be commanded at the joint level.
pub trait Robot {
    /// Number of actuated joints.
    fn joint_count(&self) -> usize;
    /// Control period, s.
    fn control_dt(&self) -> f64;
    /// The latest sensor readings.
    fn read(&self) -> &SensorReadings;
    /// Sets the command used from the next step on. A refused command changes nothing.
    fn write(&mut self, command: &RobotCommand) -> Result<(), RobotError>;
    /// Advances one control period (a simulator integrates, a real robot waits for its tick).
    fn step(&mut self) -> Result<(), RobotError>;
    /// The true state, where the backend knows it (a simulator; `None` on hardware). For tests
    /// and metrics: controllers must not use it.
    fn truth(&self) -> Option<&GroundTruth> {
        None
    }
}

/// A backend that knows the true state (simulators).
pub trait GroundTruthSource {
    /// The true state at the latest step.
    fn ground_truth(&self) -> &GroundTruth;
}
