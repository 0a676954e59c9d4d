//! Actuator models: ideal torque sources, or the real robot's actuators (TOML `[sim.actuators]`).
//!
//! With `model = "ideal"` (the default of a scene file) every joint applies its PD law
//! `τ = Kp (q_des − q) + Kd (q̇_des − q̇) + τ_ff` exactly, clipped to its effort limit.
//!
//! `model = "realistic"` (the default of the experiment commands) models the hardware:
//!
//! * **Go1 motors** (legs). The rotor's inertia `1.11842e-4 kg·m²` (the rotor links of the Go1
//!   URDF, about their axis) is reflected through the gearbox as armature `I N²`. `N` is 6.33 at
//!   the hip and thigh and 6.33 × 1.5 at the knee, whose linkage adds 1.5 (Unitree's public
//!   figures, as used by Isaac Lab's and mjlab's Go1 models): 4.48e-3 and 1.01e-2 kg·m².
//!   Coulomb friction is 0.2 N·m per joint (MuJoCo Menagerie's Go1 `frictionloss`). The
//!   torque–speed limit has the form of Unitree's own motor model (`UnitreeActuator` in
//!   Unitree's `unitree_rl_lab`, from their test bench): with the joint turning at `ω` and the
//!   torque in the direction of motion, the full motoring torque `Y1` is available up to the
//!   curve's knee `X1`, then falls linearly to nothing at the no-load speed `X2`; against the
//!   motion (braking, and at rest) the peak is `Y2`. Unitree publishes the curve for the Go2's
//!   motor, whose nameplate is the Go1's (23.7 N·m, 30.1 rad/s at the hip and thigh; the Go1
//!   URDF's knee, 35.55 N·m and 20.06 rad/s, is the same motor through the 1.5 linkage):
//!   `X1 = 13.5 rad/s, X2 = 30 rad/s, Y1 = 20.2 N·m, Y2 = 23.4 N·m`. We take it for the Go1's
//!   hip and thigh with `X2` the URDF's 30.1 rad/s, and through the linkage for the knee
//!   (torques × 1.5, speeds ÷ 1.5). Braking stays at `Y2` at any speed: the back-EMF then helps
//!   the current rather than limiting it. Unitree's model also cuts braking above `X1`; that
//!   side is rarely reached in our motions.
//! * **XC330-T288-T servos** (arm joints 1–3). The real servo is position-controlled: it takes a
//!   goal position, `q_des + τ_ff / K` (`locoman_robot::servo_goal`, as the real backend sends
//!   it, `K` the servo's stiffness), and ignores the PD gains the controller sends. Its own loop,
//!   run every `loop_period`, sets a current in mA from the position error in encoder pulses
//!   (4096 per turn):
//!   `I = KPP e + KPI Σe + KPD Δe`, with the gains of [`locoman_robot::ARM_SERVO_GAINS`]
//!   (`Δe` the change over one loop period).
//!   - **Deadband:** the loop sees whole pulses only, so errors under half a pulse (0.77 mrad)
//!     are not corrected.
//!   - **Current limit:** the current is capped at the goal current (900 mA, the reference's
//!     set-up).
//!   - **Torque:** `τ = k_t I` with `k_t` = stall torque / stall current (1.0 N·m / 0.88 A at
//!     12 V, ROBOTIS e-manual). It is bounded by the motor's line, stall torque × `(±1 − ω/ω₀)`
//!     with `ω₀` the no-load speed (71 rev/min).
//!   - **Backlash:** 0.25° (the X series' figure; the XC330's sheet gives none). The motor side
//!     moves freely across the gap at its no-load speed, scaled by the drive, and transmits
//!     torque only once it is in contact on the side it pushes.
//!
//!   - **Rotor inertia:** 5e-4 kg·m² reflected at the joint, our estimate for a coreless motor of
//!     this size through 288.35:1 (ROBOTIS gives none); without it the light wrist's loop is
//!     unstable at the physics step.
//!
//!   The loop's period (1 ms) and the current units of the loop's output are our assumptions:
//!   ROBOTIS does not publish them. Stiffness comes to 5.9 N·m/rad at joint 1 and 4.4 at
//!   joints 2–3.
//! * **Jaw servos**: the fingers' position actuators take the jaw XC330's stiffness, damping and
//!   stall torque mapped onto the finger travel ([`ActuatorConfig::jaw_actuator`]), and their
//!   target moves at most at the servo's no-load speed.
//!
//! Sensor latency is [`crate::SimConfig::sensor_delay`], and actuation latency is
//! `actuation_delay`; the realistic preset ([`crate::SimConfig::realistic`]) sets them.
//!
//! Written by hand: MuJoCo's own actuators have no position loop on quantised readings, and no
//! backlash.

use crate::mjcf::{JawActuator, FINGER_PER_JAW_RAD, IDEAL_JAW_ACTUATOR};
use locoman_model::layout::{self, JointRole, LegJoint};
use locoman_model::Model;
use locoman_robot::ServoGains;
use serde::{Deserialize, Serialize};

/// Which actuator model a scene uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorModel {
    /// Exact PD torques within the effort limits.
    #[default]
    Ideal,
    /// The Go1 motors' armature, friction and torque–speed line; the XC330 servos' position
    /// loop.
    Realistic,
}

/// How far past the fingers' stop the realistic jaw servo's goal lies when the jaws are
/// commanded closed, m a finger ([`JawActuator::closing_overdrive`]): a servo gripper is
/// closed onto a goal beyond what it holds, so that its position loop squeezes (here 7 N a
/// finger at the servo's stiffness, a third of its stall force). With the goal at the stop the
/// socks' cloth, which stops the fingers 0.4 mm short of it, was squeezed with 1.2 N and slid
/// out; measured on the scenarios: 2 mm still lets the socks go, 4 mm and more jolt the arm
/// when a rigid handle is let go (the drawer opened 11 instead of 12.5 cm), and at 6 mm, where
/// the fingers would meet ([`crate::mjcf::JAW_STOP_GAP`]), one tick each of the drawer and the
/// door was refused for a 61 rad/s² arm acceleration.
pub const JAW_CLOSING_OVERDRIVE: f64 = 0.003;

/// The actuator settings (TOML `[sim.actuators]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// The model.
    pub model: ActuatorModel,
    /// The Go1 motors' parameters (used when realistic).
    pub go1: Go1Motor,
    /// The arm servos' parameters (used when realistic).
    pub servo: Xc330,
}

/// The Go1 joint motor (see the module docs for the sources).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Go1Motor {
    /// Rotor inertia about its axis, kg·m².
    pub rotor_inertia: f64,
    /// Gear ratio: hip, thigh, knee.
    pub gear_ratio: [f64; 3],
    /// Coulomb friction at the joint, N·m.
    pub friction: f64,
    /// No-load speed (`X2`), where the torque available in the direction of motion reaches
    /// zero: hip, thigh, knee, rad/s.
    pub max_speed: [f64; 3],
    /// The torque–speed curve's knee (`X1`): the highest speed with the full motoring torque
    /// still available, hip, thigh, knee, rad/s.
    pub full_torque_speed: [f64; 3],
    /// Peak torque in the direction of motion (`Y1`): hip, thigh, knee, N·m.
    pub motoring_torque: [f64; 3],
    /// Peak torque against the motion and at rest (`Y2`): hip, thigh, knee, N·m.
    pub braking_torque: [f64; 3],
}

/// The knee's linkage ratio on top of the motor's gearbox (Go1).
const KNEE_LINKAGE: f64 = 1.5;

impl Default for Go1Motor {
    fn default() -> Self {
        let l = KNEE_LINKAGE;
        Self {
            rotor_inertia: 1.11842e-4,
            gear_ratio: [6.33, 6.33, 6.33 * l],
            friction: 0.2,
            max_speed: [30.1, 30.1, 20.06],
            full_torque_speed: [13.5, 13.5, 13.5 / l],
            motoring_torque: [20.2, 20.2, 20.2 * l],
            braking_torque: [23.4, 23.4, 23.4 * l],
        }
    }
}

impl ActuatorConfig {
    /// Each simulated jaw finger's position actuator.
    ///
    /// Ideal: [`IDEAL_JAW_ACTUATOR`]. Realistic: the jaw servo's (an XC330 at the jaw gains of
    /// [`locoman_robot::ARM_SERVO_GAINS`]) angular stiffness, the damping of its derivative term
    /// (`KPD` mA per pulse of change per loop period) and its stall torque, mapped onto the
    /// finger's travel ([`FINGER_PER_JAW_RAD`]); closed, its goal lies
    /// [`JAW_CLOSING_OVERDRIVE`] past the fingers' stop.
    pub fn jaw_actuator(&self) -> JawActuator {
        match self.model {
            ActuatorModel::Ideal => IDEAL_JAW_ACTUATOR,
            ActuatorModel::Realistic => {
                let r = FINGER_PER_JAW_RAD;
                let gains = locoman_robot::ARM_SERVO_GAINS[3];
                let k_t = self.servo.stall_torque / self.servo.stall_current;
                let k = gains.stiffness_with(k_t);
                let d = gains.kpd() * PULSES_PER_RAD * self.servo.loop_period * 1e-3 * k_t;
                JawActuator {
                    stiffness: k / (r * r),
                    damping: d / (r * r),
                    force: self.servo.stall_torque / r,
                    closing_overdrive: JAW_CLOSING_OVERDRIVE,
                }
            }
        }
    }

    /// How fast a jaw finger's target may move, m/s: the jaw servo's no-load speed on the
    /// finger's travel when realistic, unlimited when ideal.
    pub fn jaw_finger_speed(&self) -> f64 {
        match self.model {
            ActuatorModel::Ideal => f64::INFINITY,
            ActuatorModel::Realistic => self.servo.no_load_speed * FINGER_PER_JAW_RAD,
        }
    }

    /// Checks the values (a message naming the key when one is out of range).
    pub fn validate(&self) -> Result<(), String> {
        self.go1.validate()?;
        self.servo.validate()
    }

    /// The reflected rotor inertia of each actuated joint of `model` (actuated order), kg·m²:
    /// the Go1 motors' on the legs and the servos' on the arms when realistic, zeros when ideal.
    /// The simulation puts it on the joints; a controller that models it adds it to its mass
    /// matrix.
    pub fn armature(&self, model: &Model) -> Vec<f64> {
        layout::actuated_roles(model)
            .iter()
            .map(|role| match (self.model, role) {
                (ActuatorModel::Realistic, Some(JointRole::Leg(_, joint))) => {
                    self.go1.armature(*joint)
                }
                (ActuatorModel::Realistic, Some(JointRole::Arm(..))) => self.servo.armature,
                _ => 0.0,
            })
            .collect()
    }
}

impl Go1Motor {
    /// Checks the values: inertia, gear ratios, speeds and torques > 0, friction ≥ 0, each
    /// joint's knee below its no-load speed and its motoring torque at most its braking torque.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let all = |v: &[f64; 3]| v.iter().all(|&x| positive(x));
        let curve_ok = (0..3).all(|j| {
            self.full_torque_speed[j] < self.max_speed[j]
                && self.motoring_torque[j] <= self.braking_torque[j]
        });
        if positive(self.rotor_inertia)
            && all(&self.gear_ratio)
            && all(&self.max_speed)
            && all(&self.full_torque_speed)
            && all(&self.motoring_torque)
            && all(&self.braking_torque)
            && curve_ok
            && self.friction.is_finite()
            && self.friction >= 0.0
        {
            Ok(())
        } else {
            Err(format!(
                "sim.actuators.go1 = {self:?}: inertia, gear ratios, speeds and torques must be > 0, friction ≥ 0, \
                 full_torque_speed < max_speed and motoring_torque ≤ braking_torque"
            ))
        }
    }

    /// The rotor's inertia reflected at `joint`, kg·m².
    pub fn armature(&self, joint: LegJoint) -> f64 {
        let n = self.gear_ratio[joint.index()];
        self.rotor_inertia * n * n
    }

    /// The torque range (N·m) at `joint` turning at `speed` rad/s, with the curve's torques
    /// scaled by `scale` (1 for a healthy motor, below for a derated one).
    pub fn torque_range(&self, joint: LegJoint, scale: f64, speed: f64) -> (f64, f64) {
        let j = joint.index();
        let braking = self.braking_torque[j] * scale;
        let (knee, top) = (self.full_torque_speed[j], self.max_speed[j]);
        let motoring = self.motoring_torque[j] * scale;
        let w = speed.abs();
        let available = if w <= knee {
            motoring
        } else {
            (motoring * (top - w) / (top - knee)).max(0.0)
        };
        match speed.partial_cmp(&0.0) {
            Some(std::cmp::Ordering::Greater) => (-braking, available),
            Some(std::cmp::Ordering::Less) => (-available, braking),
            _ => (-braking, braking),
        }
    }
}

/// The Dynamixel XC330-T288-T servo (see the module docs for the sources).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Xc330 {
    /// Stall torque at the supply voltage (12 V), N·m.
    pub stall_torque: f64,
    /// Stall current at that voltage, A.
    pub stall_current: f64,
    /// No-load speed at that voltage, rad/s.
    pub no_load_speed: f64,
    /// Goal current: the position loop's output limit, mA.
    pub goal_current: f64,
    /// Gear backlash at the output, rad.
    pub backlash: f64,
    /// Period of the servo's position loop, s.
    pub loop_period: f64,
    /// The motor's rotor inertia reflected through the 288.35:1 gearbox, kg·m².
    pub armature: f64,
}

impl Default for Xc330 {
    fn default() -> Self {
        Self {
            stall_torque: 1.0,
            stall_current: 0.88,
            no_load_speed: 71.0 * std::f64::consts::TAU / 60.0,
            goal_current: 900.0,
            backlash: 0.25f64.to_radians(),
            loop_period: 0.001,
            armature: 5e-4,
        }
    }
}

use locoman_robot::servo_gains::{PULSES_PER_RAD, RAD_PER_PULSE};

/// One servo's internal state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServoState {
    /// Motor side minus output, within ±backlash/2, rad.
    pub gap: f64,
    /// The position error at the last loop update, pulses.
    pub last_error: f64,
    /// The summed error, pulses.
    pub integral: f64,
    /// Time since the last loop update, s.
    pub since_update: f64,
    /// The current the loop set, mA.
    pub current: f64,
}

impl Xc330 {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), String> {
        for (key, x) in [
            ("stall_torque", self.stall_torque),
            ("stall_current", self.stall_current),
            ("no_load_speed", self.no_load_speed),
            ("goal_current", self.goal_current),
            ("loop_period", self.loop_period),
            ("armature", self.armature),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("sim.actuators.servo.{key} = {x} must be > 0"));
            }
        }
        if !(self.backlash.is_finite() && (0.0..0.1).contains(&self.backlash)) {
            return Err(format!(
                "sim.actuators.servo.backlash = {} rad must be in [0, 0.1)",
                self.backlash
            ));
        }
        Ok(())
    }

    /// One physics step of `dt` s: the torque (N·m) the servo applies to its joint at `q` (rad)
    /// turning at `dq` (rad/s), driving to `goal` (rad) with `gains`.
    pub fn torque(
        &self,
        gains: ServoGains,
        state: &mut ServoState,
        goal: f64,
        q: f64,
        dq: f64,
        dt: f64,
    ) -> f64 {
        state.since_update += dt;
        if state.since_update + 1e-12 >= self.loop_period {
            state.since_update = 0.0;
            // The loop sees whole pulses.
            let error = (goal / RAD_PER_PULSE).round() - (q / RAD_PER_PULSE).round();
            state.integral += error;
            let change = error - state.last_error;
            state.last_error = error;
            let i = gains.kpp() * error + gains.kpi() * state.integral + gains.kpd() * change;
            state.current = i.clamp(-self.goal_current, self.goal_current);
        }
        let k_t = self.stall_torque / self.stall_current; // N·m/A
        let w = dq / self.no_load_speed;
        let motor = (k_t * state.current * 1e-3).clamp(
            self.stall_torque * (-1.0 - w),
            self.stall_torque * (1.0 - w),
        );
        // Backlash: the motor side crosses the gap at the speed its drive gives it unloaded,
        // and pushes only when in contact on that side.
        let half = self.backlash / 2.0;
        if half == 0.0 {
            return motor;
        }
        let drive = (motor / self.stall_torque).clamp(-1.0, 1.0);
        state.gap = (state.gap + drive * self.no_load_speed * dt).clamp(-half, half);
        let engaged = (motor > 0.0 && state.gap >= half - 1e-12)
            || (motor < 0.0 && state.gap <= -half + 1e-12);
        if engaged {
            motor
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use locoman_robot::ARM_SERVO_GAINS;

    #[test]
    fn go1_armature_and_torque_speed_curve() {
        let m = Go1Motor::default();
        assert!((m.armature(LegJoint::Thigh) - 4.4814e-3).abs() < 1e-6);
        assert!((m.armature(LegJoint::Calf) - 1.0083e-2).abs() < 1e-6);
        // At rest: the braking peak both ways; moving, the motoring peak up to the knee, then
        // a line to nothing at the no-load speed; against the motion always the braking peak.
        assert_eq!(m.torque_range(LegJoint::Hip, 1.0, 0.0), (-23.4, 23.4));
        assert_eq!(m.torque_range(LegJoint::Hip, 1.0, 13.5), (-23.4, 20.2));
        let (lo, hi) = m.torque_range(LegJoint::Hip, 1.0, 30.1);
        assert!(hi.abs() < 1e-12 && lo == -23.4);
        let (lo, hi) = m.torque_range(LegJoint::Hip, 1.0, 0.5 * (13.5 + 30.1));
        assert!((hi - 10.1).abs() < 1e-9 && lo == -23.4, "{lo} {hi}");
        // The knee: the same motor through the 1.5 linkage, and a derated motor scaled.
        let (lo, hi) = m.torque_range(LegJoint::Calf, 1.0, -20.0);
        let expected = 30.3 * (20.06 - 20.0) / (20.06 - 9.0);
        assert!(
            (lo + expected).abs() < 1e-9 && (hi - 35.1).abs() < 1e-9,
            "{lo} {hi}"
        );
        let (lo, hi) = m.torque_range(LegJoint::Calf, 0.5, -5.0);
        assert!(
            (lo + 15.15).abs() < 1e-9 && (hi - 17.55).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert!(m.validate().is_ok());
        let bad = Go1Motor {
            full_torque_speed: [31.0, 13.5, 9.0],
            ..Go1Motor::default()
        };
        assert!(bad.validate().is_err());
    }

    /// Held still against its goal, the servo is a spring of KPP pulses → mA → N·m: 5.9 N·m/rad
    /// for joint 1, with no torque inside the deadband and the current capped at the goal
    /// current.
    #[test]
    fn servo_stiffness_deadband_and_current_limit() {
        let servo = Xc330 {
            backlash: 0.0,
            ..Xc330::default()
        };
        let hold = |gains, error: f64| {
            let mut s = ServoState::default();
            let mut t = 0.0;
            // Settle the derivative term (the error does not change).
            for _ in 0..4 {
                t = servo.torque(gains, &mut s, error, 0.0, 0.0, 0.0005);
            }
            t
        };
        let e = 20.0 * RAD_PER_PULSE;
        let stiffness = hold(ARM_SERVO_GAINS[0], e) / e;
        assert!((stiffness - 5.93).abs() < 0.01, "{stiffness}");
        assert_eq!(hold(ARM_SERVO_GAINS[0], 0.4 * RAD_PER_PULSE), 0.0);
        // Far off, the stall torque caps it (900 mA is above the 0.88 A stall current); with a
        // lower goal current, the current limit does.
        assert_eq!(hold(ARM_SERVO_GAINS[0], 1.0), 1.0);
        let limited = Xc330 {
            goal_current: 450.0,
            ..servo.clone()
        };
        let mut s = ServoState::default();
        // The loop sets its current once a period (1 ms: the second physics step).
        assert_eq!(
            limited.torque(ARM_SERVO_GAINS[0], &mut s, 1.0, 0.0, 0.0, 0.0005),
            0.0
        );
        let t = limited.torque(ARM_SERVO_GAINS[0], &mut s, 1.0, 0.0, 0.0, 0.0005);
        assert!((t - 0.45 / 0.88).abs() < 1e-12, "{t}");
    }

    /// With backlash the first loop updates after a reversal move the motor across the gap and
    /// transmit nothing; then the torque is transmitted.
    /// Closed, the realistic jaw servo's goal lies past the fingers' stop; open, both models
    /// ask for the full travel, and the ideal jaws close onto their stop.
    #[test]
    fn the_realistic_jaws_close_onto_a_goal_past_the_stop() {
        use crate::mjcf::{JAW_MAX_ANGLE, JAW_TRAVEL};
        let realistic = ActuatorConfig {
            model: ActuatorModel::Realistic,
            ..ActuatorConfig::default()
        }
        .jaw_actuator();
        let ideal = ActuatorConfig::default().jaw_actuator();
        assert_eq!(realistic.target_opening(0.0), -JAW_CLOSING_OVERDRIVE);
        assert_eq!(realistic.target_opening(-1.0), -JAW_CLOSING_OVERDRIVE);
        assert!((realistic.target_opening(JAW_MAX_ANGLE) - JAW_TRAVEL).abs() < 1e-15);
        assert_eq!(ideal.target_opening(0.0), 0.0);
        // Free fingers read what they were commanded; the ideal jaws read their opening.
        for angle in [0.0, 0.3, JAW_MAX_ANGLE] {
            let back = realistic.angle_of_opening(realistic.target_opening(angle));
            assert!((back - angle).abs() < 1e-12, "{angle} reads {back}");
        }
        assert_eq!(ideal.angle_of_opening(JAW_TRAVEL), JAW_MAX_ANGLE);
        // Closed on nothing, the realistic fingers rest on their stop, 3 mm short of the goal.
        assert!(realistic.angle_of_opening(0.0) > 0.05);
        assert!((ideal.target_opening(JAW_MAX_ANGLE / 2.0) - JAW_TRAVEL / 2.0).abs() < 1e-15);
        // The goal past the stop squeezes with a third of the stall force.
        let squeeze = realistic.stiffness * JAW_CLOSING_OVERDRIVE;
        assert!(
            squeeze > 0.25 * realistic.force && squeeze < 0.4 * realistic.force,
            "{squeeze}"
        );
    }

    #[test]
    fn backlash_delays_a_reversal() {
        let servo = Xc330::default();
        let mut s = ServoState {
            gap: -servo.backlash / 2.0,
            ..ServoState::default()
        };
        let goal = 0.05;
        let first = servo.torque(ARM_SERVO_GAINS[1], &mut s, goal, 0.0, 0.0, 0.0005);
        assert_eq!(first, 0.0, "still crossing the gap");
        let mut t = 0.0;
        for _ in 0..10 {
            t = servo.torque(ARM_SERVO_GAINS[1], &mut s, goal, 0.0, 0.0, 0.0005);
        }
        assert!(t > 0.1, "{t}");
        assert!((s.gap - servo.backlash / 2.0).abs() < 1e-12);
    }
}
