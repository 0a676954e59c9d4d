//! Faults injected into a simulation, from a scene's `[[fault]]` tables: what goes wrong, when,
//! for how long. The controller and the estimators know nothing of them; they see only what the
//! robot's sensors report.
//!
//! ```toml
//! [[fault]]
//! kind = "push"             # a force on a body, world frame
//! body = "base"             # a MuJoCo body: "base", or a link's joint body ("1_FR_calf_joint"…)
//! at = 2.0                  # s of simulated time
//! duration = 0.1            # s
//! force = [0.0, 50.0, 0.0]  # N (here 5 N·s sideways)
//!
//! [[fault]]
//! kind = "imu_dropout"      # the IMU's readings freeze at their last values
//! at = 3.0
//! duration = 0.1
//!
//! [[fault]]
//! kind = "foot_sensor"      # a foot's force sensor reads 0
//! foot = 1                  # FR, FL, RR, RL = 0..3
//! at = 0.0
//! duration = 1e9
//!
//! [[fault]]
//! kind = "torque_derate"    # the leg motors give at most `factor` of their torque
//! factor = 0.7
//! at = 0.0
//! duration = 1e9
//!
//! [[fault]]
//! kind = "mass"             # the simulated robot's links heavier or lighter than the model
//! scale = 1.2               # every link's mass and rotational inertia
//! base_com_offset = [0.02, 0.0, 0.0]   # m, the trunk's centre of mass moved (base frame)
//!
//! [[fault]]
//! kind = "encoder_bias"     # a joint reads off by a constant
//! joint = "1_FR_calf_joint"
//! bias = 0.02               # rad
//! ```
//!
//! A mission file may carry `[[fault]]` tables too, timed in mission time
//! ([`mission_faults`]; `locoman sim --mission` adds them to the scene's).
//!
//! Sensor noise, the actuation delay (`[sim] actuation_delay`) and the floor's friction are
//! faults of their own kind, set where they are. Packet loss, latency, corruption and reordering
//! on the real link are the hardware-in-the-loop bench's (`locoman real --dry-run --loss
//! --latency --corrupt --reorder`).

use crate::mujoco::SimError;
use locoman_model::spatial::Vec3;
use locoman_model::Model;
use serde::{Deserialize, Serialize};

/// A scene with one fault of every kind (the module docs' tables): for tests and tools.
pub const EXAMPLE: &str = r#"
[[fault]]
kind = "push"
body = "base"
at = 2.0
duration = 0.1
force = [0.0, 50.0, 0.0]

[[fault]]
kind = "imu_dropout"
at = 3.0
duration = 0.1

[[fault]]
kind = "foot_sensor"
foot = 1
at = 0.0
duration = 1e9

[[fault]]
kind = "torque_derate"
factor = 0.7
at = 0.0
duration = 1e9

[[fault]]
kind = "mass"
scale = 1.2
base_com_offset = [0.02, 0.0, 0.0]

[[fault]]
kind = "encoder_bias"
joint = "1_FR_calf_joint"
bias = 0.02
"#;

/// One fault (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fault {
    /// A force on `body` (world frame, N) from `at` for `duration` (s).
    Push {
        /// A MuJoCo body name.
        body: String,
        /// Start, s.
        at: f64,
        /// Length, s.
        duration: f64,
        /// Force, N, world frame.
        force: [f64; 3],
    },
    /// The IMU's readings (attitude, gyro, accelerometer) hold their last values.
    ImuDropout {
        /// Start, s.
        at: f64,
        /// Length, s.
        duration: f64,
    },
    /// Foot `foot`'s force sensor reads 0.
    FootSensor {
        /// 0..3: FR, FL, RR, RL.
        foot: usize,
        /// Start, s.
        at: f64,
        /// Length, s.
        duration: f64,
    },
    /// The leg motors' torque limits scaled by `factor` (0 < factor ≤ 1).
    TorqueDerate {
        /// Share of the torque limit left.
        factor: f64,
        /// Start, s.
        at: f64,
        /// Length, s.
        duration: f64,
    },
    /// The simulated links' masses and rotational inertias scaled by `scale`, and the trunk's
    /// centre of mass moved by `base_com_offset` (m, base frame); the controller keeps the
    /// nominal model.
    Mass {
        /// Mass factor (0.5–2).
        scale: f64,
        /// Trunk centre-of-mass shift, m.
        #[serde(default)]
        base_com_offset: [f64; 3],
    },
    /// Joint `joint`'s encoder reads `bias` (rad) off.
    EncoderBias {
        /// The joint's name.
        joint: String,
        /// Bias, rad.
        bias: f64,
    },
}

impl Fault {
    /// Whether a timed fault acts at time `t` (s); untimed faults always do.
    pub fn active(&self, t: f64) -> bool {
        match self {
            Fault::Push { at, duration, .. }
            | Fault::ImuDropout { at, duration }
            | Fault::FootSensor { at, duration, .. }
            | Fault::TorqueDerate { at, duration, .. } => t >= *at && t < at + duration,
            Fault::Mass { .. } | Fault::EncoderBias { .. } => true,
        }
    }

    /// Checks the values against `model` (joint names, foot index, ranges).
    pub fn validate(&self, model: &Model) -> Result<(), SimError> {
        let bad = |reason: String| Err(SimError::Config { reason });
        let time = |name: &str, at: f64, duration: f64| {
            if !(at.is_finite() && at >= 0.0 && duration > 0.0 && !duration.is_nan()) {
                return bad(format!(
                    "fault `{name}`: at = {at} s must be ≥ 0 and duration = {duration} s > 0"
                ));
            }
            Ok(())
        };
        match self {
            Fault::Push {
                body,
                at,
                duration,
                force,
            } => {
                time("push", *at, *duration)?;
                if force.iter().any(|f| !(f.is_finite() && f.abs() <= 1e4)) {
                    return bad(format!(
                        "fault `push`: force {force:?} N must be within ±10 kN"
                    ));
                }
                if body.is_empty() {
                    return bad("fault `push`: no body".into());
                }
                Ok(())
            }
            Fault::ImuDropout { at, duration } => time("imu_dropout", *at, *duration),
            Fault::FootSensor { foot, at, duration } => {
                time("foot_sensor", *at, *duration)?;
                if *foot > 3 {
                    return bad(format!("fault `foot_sensor`: foot {foot} must be 0..3"));
                }
                Ok(())
            }
            Fault::TorqueDerate {
                factor,
                at,
                duration,
            } => {
                time("torque_derate", *at, *duration)?;
                if !(*factor > 0.0 && *factor <= 1.0) {
                    return bad(format!(
                        "fault `torque_derate`: factor {factor} must be in (0, 1]"
                    ));
                }
                Ok(())
            }
            Fault::Mass {
                scale,
                base_com_offset,
            } => {
                if !(0.5..=2.0).contains(scale) {
                    return bad(format!("fault `mass`: scale {scale} must be in [0.5, 2]"));
                }
                if base_com_offset
                    .iter()
                    .any(|x| !(x.is_finite() && x.abs() <= 0.1))
                {
                    return bad(format!(
                        "fault `mass`: base_com_offset {base_com_offset:?} m must be within ±0.1"
                    ));
                }
                Ok(())
            }
            Fault::EncoderBias { joint, bias } => {
                if !model.actuated_joints().any(|j| &j.name == joint) {
                    return bad(format!("fault `encoder_bias`: no joint `{joint}`"));
                }
                if !(bias.is_finite() && bias.abs() <= 0.5) {
                    return bad(format!(
                        "fault `encoder_bias`: bias {bias} rad must be within ±0.5"
                    ));
                }
                Ok(())
            }
        }
    }
}

/// The model the simulation runs: `model` with the [`Fault::Mass`] faults applied.
pub fn simulated_model(model: &Model, faults: &[Fault]) -> Model {
    let mut m = model.clone();
    for f in faults {
        if let Fault::Mass {
            scale,
            base_com_offset,
        } = f
        {
            for (k, j) in m.joints.iter_mut().enumerate() {
                j.inertia.mass *= scale;
                j.inertia.inertia_com *= *scale;
                if k == 0 && model.free_flyers.first() == Some(&1) {
                    j.inertia.com += Vec3::from(*base_com_offset);
                }
            }
        }
    }
    m
}

/// A mission's `[[fault]]` tables (times in s of mission time) as faults of the simulation,
/// whose clock runs `settle_s` ahead of the mission's (the runtime's settle); a table that is
/// not a fault is refused with its number and the reason.
pub fn mission_faults(tables: &[toml::Table], settle_s: f64) -> Result<Vec<Fault>, SimError> {
    tables
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let mut f: Fault =
                toml::Value::Table(t.clone())
                    .try_into()
                    .map_err(|e| SimError::Config {
                        reason: format!("mission fault {}: {e}", k + 1),
                    })?;
            match &mut f {
                Fault::Push { at, .. }
                | Fault::ImuDropout { at, .. }
                | Fault::FootSensor { at, .. }
                | Fault::TorqueDerate { at, .. } => *at += settle_s,
                Fault::Mass { .. } | Fault::EncoderBias { .. } => {}
            }
            Ok(f)
        })
        .collect()
}
