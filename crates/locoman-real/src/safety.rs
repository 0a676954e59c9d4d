//! The safety layer: a [`Robot`] wrapped so that nothing unsafe reaches the hardware.
//!
//! On every command ([`SafetyLayer::write`]):
//! * position targets are clamped inside the URDF limits (less a margin), feed-forward torques
//!   to the URDF efforts;
//! * the command is refused (and the robot keeps its last safe command) if it is malformed.
//!
//! On every tick ([`SafetyLayer::step`]), the layer **latches damping** — every joint to pure
//! damping, no target, until [`SafetyLayer::reset`] — when:
//! * the e-stop flag is raised (from any input: keyboard, gamepad, network), on that tick;
//! * a joint moves faster than its velocity limit;
//! * the mechanical power `Σ |τ q̇|` exceeds [`SafetyConfig::max_power_w`] (power protection);
//! * the base tilts more than [`SafetyConfig::max_tilt_rad`] from upright (a fall);
//! * the controller missed its deadline: no command was written for
//!   [`SafetyConfig::deadline_ticks`] ticks;
//! * a reading is NaN or infinite (a joint's position, velocity or torque, the IMU), which every
//!   limit check would be blind to;
//! * the backend fails, e.g. on stale readings (its error is passed on after damping).
//!
//! [`SafetyLayer::preflight`] refuses to start on implausible sensors, and
//! [`SafetyLayer::stand_up`] rises slowly from lying to standing.

use locoman_model::spatial::quat_xyzw_to_matrix;
use locoman_model::Model;
use locoman_robot::{JointCommand, Robot, RobotCommand, RobotError, SensorReadings};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Limits and thresholds of the layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Position targets stay this far inside the joint limits, rad.
    pub position_margin: f64,
    /// Fraction of the URDF velocity limit that trips damping.
    pub velocity_fraction: f64,
    /// Mechanical power that trips damping, W.
    pub max_power_w: f64,
    /// Tilt from upright that counts as a fall, rad.
    pub max_tilt_rad: f64,
    /// Damping gain in the safe state, N·m·s/rad (legs; arms get a tenth).
    pub damping_kd: f64,
    /// Ticks without a written command before the deadline trips.
    pub deadline_ticks: u32,
    /// Largest joint error from the standing pose at the end of [`SafetyLayer::stand_up`] for
    /// it to count as done, rad.
    pub stand_tolerance_rad: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            position_margin: 0.02,
            velocity_fraction: 0.9,
            max_power_w: 500.0,
            max_tilt_rad: 0.8,
            damping_kd: 2.0,
            deadline_ticks: 3,
            stand_tolerance_rad: 0.1,
        }
    }
}

/// Why the layer went to damping.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Trip {
    /// The e-stop was pressed.
    #[error("e-stop")]
    Estop,
    /// A joint moved too fast.
    #[error("joint `{joint}` at {speed:.1} rad/s exceeds {limit:.1} rad/s")]
    Velocity {
        /// Joint.
        joint: String,
        /// Its speed.
        speed: f64,
        /// The limit.
        limit: f64,
    },
    /// Power protection.
    #[error("mechanical power {power:.0} W exceeds {limit:.0} W")]
    Power {
        /// Σ|τ q̇|, W.
        power: f64,
        /// Limit, W.
        limit: f64,
    },
    /// The base tilted past the fall threshold.
    #[error("tilt {tilt:.2} rad: fall detected")]
    Fall {
        /// Tilt, rad.
        tilt: f64,
    },
    /// A reading is NaN or infinite (a sensor or link fault): every check that compares it
    /// with a limit would be blind to it.
    #[error("{what} reads {value} (not finite)")]
    NotFinite {
        /// Which reading (`joint `FR_calf_joint` velocity`, `IMU orientation`…).
        what: String,
        /// The value.
        value: f64,
    },
    /// The controller missed its deadline.
    #[error("no command for {ticks} ticks: controller deadline missed")]
    Deadline {
        /// Ticks without a command.
        ticks: u32,
    },
    /// The backend failed (link lost, stale readings).
    #[error("backend: {0}")]
    Backend(String),
    /// The stand-up ended with a joint far from its standing angle: the robot did not follow
    /// the commands (gains not taken, a motor not in servo mode, or, on a Go1, a firmware that
    /// expects the other command CRC).
    #[error("stand-up did not reach the pose: joint `{joint}` is {error:.3} rad off (tolerance {tolerance:.3} rad); if states arrive but no joint follows, check the command CRC setting")]
    StandUpMissed {
        /// The joint furthest from its standing angle.
        joint: String,
        /// Its error, rad.
        error: f64,
        /// The tolerance, rad.
        tolerance: f64,
    },
}

/// Why the robot may not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PreflightError {
    /// A reading is NaN or infinite.
    #[error("{0} is not finite")]
    NotFinite(&'static str),
    /// A joint reads far outside its limits (a sensor or mapping fault).
    #[error(
        "joint `{joint}` reads {q:.2} rad, outside [{lower:.2}, {upper:.2}] by more than 0.3 rad"
    )]
    JointOutOfRange {
        /// Joint.
        joint: String,
        /// Reading.
        q: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// The IMU quaternion is not a rotation.
    #[error("IMU quaternion norm {0:.3}")]
    Quaternion(f64),
    /// The accelerometer does not read gravity at rest.
    #[error("accelerometer reads {0:.2} m/s² at rest (expected about 9.81)")]
    Accelerometer(f64),
    /// The readings do not change over time (a frozen link).
    #[error("sensor time did not advance over {0} ticks: stale readings")]
    Stale(u32),
    /// The backend failed.
    #[error("backend: {0}")]
    Backend(String),
    /// An e-stop is latched.
    #[error("the robot is in damping ({0}); reset first")]
    Tripped(String),
}

struct JointLimit {
    name: String,
    lower: f64,
    upper: f64,
    effort: f64,
    velocity: f64,
    leg: bool,
}

/// The layer (see the module docs).
pub struct SafetyLayer<R: Robot> {
    inner: R,
    config: SafetyConfig,
    limits: Vec<JointLimit>,
    estop: Arc<AtomicBool>,
    tripped: Option<Trip>,
    last_safe: Option<RobotCommand>,
    written: bool,
    ticks_without_command: u32,
    damping: RobotCommand,
}

impl<R: Robot> SafetyLayer<R> {
    /// Wraps `inner` with the limits of `model` (actuated joints in model order).
    ///
    /// ```
    /// use locoman_real::{SafetyConfig, SafetyLayer, Trip};
    /// use locoman_robot::{JointCommand, Robot, RobotCommand, RobotError, SensorReadings};
    /// use std::sync::atomic::Ordering;
    ///
    /// /// A robot that keeps the last command it was sent.
    /// struct Sink(SensorReadings, Option<RobotCommand>);
    /// impl Robot for Sink {
    ///     fn joint_count(&self) -> usize { 18 }
    ///     fn control_dt(&self) -> f64 { 0.002 }
    ///     fn read(&self) -> &SensorReadings { &self.0 }
    ///     fn write(&mut self, c: &RobotCommand) -> Result<(), RobotError> {
    ///         self.1 = Some(c.clone());
    ///         Ok(())
    ///     }
    ///     fn step(&mut self) -> Result<(), RobotError> { Ok(()) }
    /// }
    ///
    /// let model = locoman_model::assets::locoman();
    /// let mut readings = SensorReadings { q: vec![0.0; 18], dq: vec![0.0; 18], tau: vec![0.0; 18], ..Default::default() };
    /// readings.imu.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
    /// let mut robot = SafetyLayer::new(Sink(readings, None), &model, SafetyConfig::default());
    /// let far = JointCommand { q_des: 10.0, kp: 20.0, ..Default::default() };
    /// robot.write(&RobotCommand { joints: vec![far; 18], gripper_jaws: [0.02; 2] })?;
    /// robot.step()?;
    /// let sent = robot.inner().1.clone().unwrap();
    /// assert!(sent.joints[0].q_des < 1.0, "clamped inside the hip's limit");
    /// robot.estop_flag().store(true, Ordering::SeqCst);
    /// robot.step()?;
    /// assert_eq!(robot.tripped(), Some(&Trip::Estop));
    /// assert!(robot.inner().1.as_ref().unwrap().joints.iter().all(|j| j.kp == 0.0), "damping");
    /// # Ok::<(), RobotError>(())
    /// ```
    pub fn new(inner: R, model: &Model, config: SafetyConfig) -> Self {
        let roles = locoman_model::layout::actuated_roles(model);
        let limits: Vec<JointLimit> = model
            .actuated_joints()
            .zip(&roles)
            .map(|(j, role)| JointLimit {
                name: j.name.clone(),
                lower: j.limits.lower,
                upper: j.limits.upper,
                effort: j.limits.effort,
                velocity: j.limits.velocity,
                leg: matches!(role, Some(locoman_model::JointRole::Leg(..))),
            })
            .collect();
        let damping = RobotCommand {
            joints: limits
                .iter()
                .map(|l| {
                    JointCommand::damping(if l.leg {
                        config.damping_kd
                    } else {
                        0.1 * config.damping_kd
                    })
                })
                .collect(),
            gripper_jaws: [0.02; 2],
        };
        Self {
            inner,
            config,
            limits,
            estop: Arc::new(AtomicBool::new(false)),
            tripped: None,
            last_safe: None,
            written: false,
            ticks_without_command: 0,
            damping,
        }
    }

    /// The e-stop flag: set it from any thread (keyboard, gamepad, network) and the next tick
    /// is damping.
    pub fn estop_flag(&self) -> Arc<AtomicBool> {
        self.estop.clone()
    }

    /// Why the layer is in damping, if it is.
    pub fn tripped(&self) -> Option<&Trip> {
        self.tripped.as_ref()
    }

    /// Leaves damping (clears the e-stop flag too). The next command is taken again.
    pub fn reset(&mut self) {
        self.estop.store(false, Ordering::SeqCst);
        self.tripped = None;
        self.last_safe = None;
        self.ticks_without_command = 0;
    }

    /// Sets the tilt from upright that counts as a fall, rad: the fall check must follow the
    /// mode (the bimanual seat leans about 1.77 rad on purpose). Not finite or not positive:
    /// ignored.
    pub fn set_max_tilt(&mut self, rad: f64) {
        if rad.is_finite() && rad > 0.0 {
            self.config.max_tilt_rad = rad;
        }
    }

    /// Sets the mechanical power `Σ |τ q̇|` that trips damping, W (the bimanual stand-up's hop
    /// needs more than stance). Not finite or not positive: ignored.
    pub fn set_max_power(&mut self, watts: f64) {
        if watts.is_finite() && watts > 0.0 {
            self.config.max_power_w = watts;
        }
    }

    /// The tilt from upright that counts as a fall now, rad.
    pub fn max_tilt(&self) -> f64 {
        self.config.max_tilt_rad
    }

    /// The wrapped backend.
    pub fn inner(&self) -> &R {
        &self.inner
    }

    fn trip(&mut self, why: Trip) {
        if self.tripped.is_none() {
            tracing::error!("safety layer: damping — {why}");
            self.tripped = Some(why);
        }
    }

    /// `command` made safe: targets clamped inside the limits, torques to the efforts.
    fn clamp(&self, command: &RobotCommand) -> RobotCommand {
        let mut c = command.clone();
        for (j, l) in c.joints.iter_mut().zip(&self.limits) {
            let m = self.config.position_margin;
            if l.lower.is_finite() && l.upper.is_finite() && l.upper - l.lower > 2.0 * m {
                j.q_des = j.q_des.clamp(l.lower + m, l.upper - m);
            }
            if l.effort.is_finite() {
                j.tau_ff = j.tau_ff.clamp(-l.effort, l.effort);
            }
        }
        c
    }

    /// Checks the readings of the last tick; trips on a non-finite reading, velocity, power or
    /// tilt.
    fn check_readings(&mut self) {
        let r = self.inner.read();
        let mut why = non_finite_reading(r, &self.limits);
        let mut power = 0.0;
        for (i, l) in self.limits.iter().enumerate() {
            let (dq, tau) = (
                r.dq.get(i).copied().unwrap_or(0.0),
                r.tau.get(i).copied().unwrap_or(0.0),
            );
            let limit = self.config.velocity_fraction * l.velocity;
            if why.is_none() && l.leg && l.velocity.is_finite() && dq.abs() > limit {
                why = Some(Trip::Velocity {
                    joint: l.name.clone(),
                    speed: dq.abs(),
                    limit,
                });
            }
            power += (tau * dq).abs();
        }
        if why.is_none() && power > self.config.max_power_w {
            why = Some(Trip::Power {
                power,
                limit: self.config.max_power_w,
            });
        }
        let tilt = tilt(&r.imu.orientation_xyzw);
        if why.is_none() && tilt > self.config.max_tilt_rad {
            why = Some(Trip::Fall { tilt });
        }
        if let Some(w) = why {
            self.trip(w);
        }
    }

    /// Refuses to start on implausible sensors: runs `ticks` (≥ 2) ticks of pure damping and
    /// checks that the readings are finite, advancing, joints near their limits, the IMU a
    /// rotation and the accelerometer about 1 g.
    pub fn preflight(&mut self, ticks: u32) -> Result<(), PreflightError> {
        if let Some(t) = &self.tripped {
            return Err(PreflightError::Tripped(t.to_string()));
        }
        let mut times = Vec::new();
        for _ in 0..ticks.max(2) {
            self.inner
                .write(&self.damping)
                .map_err(|e| PreflightError::Backend(e.to_string()))?;
            self.inner
                .step()
                .map_err(|e| PreflightError::Backend(e.to_string()))?;
            times.push(self.inner.read().time);
        }
        if times.windows(2).all(|w| w[1] <= w[0]) {
            return Err(PreflightError::Stale(ticks));
        }
        check_plausible(self.inner.read(), &self.limits)
    }

    /// Rises from the current joint angles to `standing` (model order) in `duration_s` by a
    /// linear blend with stiff position gains (legs 200 / 2, the reference's reset gains),
    /// then holds for half a second. Stops (with damping) on any trip, and trips
    /// [`Trip::StandUpMissed`] (damping) unless every joint then reads within
    /// [`SafetyConfig::stand_tolerance_rad`] of `standing`.
    pub fn stand_up(&mut self, standing: &[f64], duration_s: f64) -> Result<(), Trip> {
        let start = self.inner.read().q.clone();
        let dt = self.inner.control_dt();
        let steps = ((duration_s + 0.5) / dt).round() as usize;
        for k in 0..steps {
            let s = ((k as f64 * dt) / duration_s).min(1.0);
            let joints = self
                .limits
                .iter()
                .enumerate()
                .map(|(i, l)| JointCommand {
                    q_des: start[i] + s * (standing[i] - start[i]),
                    dq_des: 0.0,
                    tau_ff: 0.0,
                    kp: if l.leg { 200.0 } else { 50.0 },
                    kd: if l.leg { 2.0 } else { 0.1 },
                })
                .collect();
            let cmd = RobotCommand {
                joints,
                gripper_jaws: [0.02; 2],
            };
            if let Err(e) = self.write(&cmd) {
                return Err(Trip::Backend(e.to_string()));
            }
            if let Err(e) = self.step() {
                return Err(Trip::Backend(e.to_string()));
            }
            if let Some(t) = &self.tripped {
                return Err(t.clone());
            }
        }
        let q = &self.inner.read().q;
        let worst = self
            .limits
            .iter()
            .zip(q.iter().zip(standing))
            .map(|(l, (q, s))| (l, (q - s).abs()))
            .fold(None::<(&JointLimit, f64)>, |w, (l, e)| match w {
                Some((_, we)) if we >= e => w,
                _ => Some((l, e)),
            });
        if let Some((l, error)) = worst {
            if error.is_nan() || error > self.config.stand_tolerance_rad {
                let trip = Trip::StandUpMissed {
                    joint: l.name.clone(),
                    error,
                    tolerance: self.config.stand_tolerance_rad,
                };
                self.trip(trip.clone());
                // Damping from now on, as for every trip.
                let _ = self.step();
                return Err(trip);
            }
        }
        Ok(())
    }
}

/// The first reading of `r` that is NaN or infinite, as a trip: joint positions, velocities
/// and torques (by joint), the IMU.
fn non_finite_reading(r: &SensorReadings, limits: &[JointLimit]) -> Option<Trip> {
    for (i, l) in limits.iter().enumerate() {
        for (what, v) in [("position", &r.q), ("velocity", &r.dq), ("torque", &r.tau)] {
            if let Some(x) = v.get(i).filter(|x| !x.is_finite()) {
                return Some(Trip::NotFinite {
                    what: format!("joint `{}` {what}", l.name),
                    value: *x,
                });
            }
        }
    }
    let imu = [
        ("IMU orientation", &r.imu.orientation_xyzw[..]),
        ("IMU gyro", &r.imu.gyro_b[..]),
        ("IMU accelerometer", &r.imu.accelerometer_b[..]),
    ];
    imu.into_iter().find_map(|(what, v)| {
        v.iter().find(|x| !x.is_finite()).map(|x| Trip::NotFinite {
            what: what.into(),
            value: *x,
        })
    })
}

/// Tilt from upright of an orientation quaternion `x y z w`, rad.
pub fn tilt(q: &[f64; 4]) -> f64 {
    let [x, y, z, w] = *q;
    locoman_model::spatial::tilt(&quat_xyzw_to_matrix(x, y, z, w))
}

fn check_plausible(r: &SensorReadings, limits: &[JointLimit]) -> Result<(), PreflightError> {
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&r.q) || !finite(&r.dq) {
        return Err(PreflightError::NotFinite("a joint reading"));
    }
    if !finite(&r.imu.orientation_xyzw) || !finite(&r.imu.accelerometer_b) || !finite(&r.imu.gyro_b)
    {
        return Err(PreflightError::NotFinite("the IMU"));
    }
    for (q, l) in r.q.iter().zip(limits) {
        if *q < l.lower - 0.3 || *q > l.upper + 0.3 {
            return Err(PreflightError::JointOutOfRange {
                joint: l.name.clone(),
                q: *q,
                lower: l.lower,
                upper: l.upper,
            });
        }
    }
    let n = r
        .imu
        .orientation_xyzw
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt();
    if (n - 1.0).abs() > 0.05 {
        return Err(PreflightError::Quaternion(n));
    }
    let a = r
        .imu
        .accelerometer_b
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt();
    if !(7.0..=12.5).contains(&a) {
        return Err(PreflightError::Accelerometer(a));
    }
    Ok(())
}

impl<R: Robot> Robot for SafetyLayer<R> {
    fn joint_count(&self) -> usize {
        self.inner.joint_count()
    }

    fn control_dt(&self) -> f64 {
        self.inner.control_dt()
    }

    fn read(&self) -> &SensorReadings {
        self.inner.read()
    }

    fn truth(&self) -> Option<&locoman_robot::GroundTruth> {
        self.inner.truth()
    }

    /// Takes a command (clamped) unless the layer is in damping; a malformed command is refused
    /// and the last safe one stands.
    fn write(&mut self, command: &RobotCommand) -> Result<(), RobotError> {
        command.validate(self.limits.len(), (0.0, 0.7))?;
        if self.tripped.is_none() {
            self.last_safe = Some(self.clamp(command));
        }
        self.written = true;
        Ok(())
    }

    fn step(&mut self) -> Result<(), RobotError> {
        if self.estop.load(Ordering::SeqCst) {
            self.trip(Trip::Estop);
        }
        if self.written {
            self.ticks_without_command = 0;
        } else {
            self.ticks_without_command += 1;
            if self.ticks_without_command >= self.config.deadline_ticks {
                self.trip(Trip::Deadline {
                    ticks: self.ticks_without_command,
                });
            }
        }
        self.written = false;
        let cmd = match (&self.tripped, &self.last_safe) {
            (None, Some(c)) => c.clone(),
            _ => self.damping.clone(),
        };
        self.inner.write(&cmd)?;
        if let Err(e) = self.inner.step() {
            self.trip(Trip::Backend(e.to_string()));
            // Try to leave the robot damped even so.
            let _ = self.inner.write(&self.damping);
            return Err(e);
        }
        self.check_readings();
        Ok(())
    }
}
