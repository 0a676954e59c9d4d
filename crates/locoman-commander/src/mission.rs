//! Missions: a timed list of FSM requests and mode commands in TOML, for `locoman sim --mission`.
//!
//! ```toml
//! [[step]]
//! at = 1.0                 # s since the start
//! request = "locomotion"   # stance | locomotion | loco_manipulation | single_foot_right | single_foot_left
//!                          # | single_gripper_right | single_gripper_left | bimanual
//!
//! [[step]]
//! at = 1.5
//! velocity = { vx = 0.15, vy = 0.0, yaw_rate = 0.0 }   # m/s, m/s, rad/s (locomotion)
//! height = 0.25                                        # m above the ground (locomotion)
//!
//! [[step]]
//! at = 6.0
//! velocity = { vx = 0.0, vy = 0.0, yaw_rate = 0.0 }
//!
//! [[step]]
//! at = 7.0
//! request = "stance"
//!
//! [[step]]
//! at = 9.0
//! torso = { z = -0.03, pitch = 0.1 }   # stance: offsets from the stance pose, m and rad
//!
//! [[step]]
//! at = 11.0
//! request = "single_gripper_right"
//!
//! [[step]]
//! at = 15.0
//! manipulation = { x = 0.03, z = 0.02, yaw = 0.2 }   # from the gripper's pose at entry
//!
//! [[step]]
//! at = 20.0
//! request = "stance"
//!
//! [[step]]
//! at = 26.0
//! request = "bimanual"     # stand up onto the rear legs
//!
//! [[step]]
//! at = 34.0
//! bimanual = { right = { z = 0.05 }, left = { z = 0.05, roll = 0.2 } }   # from the seat
//! ```
//!
//! Steps must come in time order. Unknown keys, unknown modes and out-of-range values are errors
//! naming the step (TOML errors also give the line).

use crate::commander::{MAX_BIMANUAL_OFFSET, MAX_MANIPULATION_OFFSET};
use crate::fsm::Mode;
use crate::VelocityCommand;
use serde::Deserialize;

/// Limits of mission commands (the commander clamps nothing silently: larger values are refused).
pub const MAX_SPEED: (f64, f64, f64) = (0.5, 0.3, 1.0);
/// Range of the jaw servo targets, rad: closed to fully open (the reference's gripper range).
pub const JAW_RANGE: (f64, f64) = (0.0, 0.7);
/// Jaw target at rest: the reference's reset angle, rad.
pub const JAW_RESET: f64 = 0.02;

/// Limits of the stance torso offsets: position (m) and angle (rad).
pub const MAX_TORSO_OFFSET: (f64, f64) = (0.05, 0.3);

/// Stance torso offsets from the stance pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TorsoOffset {
    /// Forward, m.
    pub x: f64,
    /// Left, m.
    pub y: f64,
    /// Up, m.
    pub z: f64,
    /// Roll, rad.
    pub roll: f64,
    /// Pitch, rad.
    pub pitch: f64,
    /// Yaw, rad.
    pub yaw: f64,
}

impl TorsoOffset {
    /// An offset from a translation (m) and roll, pitch, yaw (rad).
    pub fn new(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self {
            x: xyz[0],
            y: xyz[1],
            z: xyz[2],
            roll: rpy[0],
            pitch: rpy[1],
            yaw: rpy[2],
        }
    }

    /// Its six fields as `(name, value, angular)`, in the order x y z roll pitch yaw.
    pub fn fields(&self) -> [(&'static str, f64, bool); 6] {
        [
            ("x", self.x, false),
            ("y", self.y, false),
            ("z", self.z, false),
            ("roll", self.roll, true),
            ("pitch", self.pitch, true),
            ("yaw", self.yaw, true),
        ]
    }

    /// Each translation clamped to ±`lin` (m) and each angle to ±`ang` (rad).
    pub fn clamped(&self, (lin, ang): (f64, f64)) -> Self {
        let c = |v: f64, max: f64| v.clamp(-max, max);
        Self {
            x: c(self.x, lin),
            y: c(self.y, lin),
            z: c(self.z, lin),
            roll: c(self.roll, ang),
            pitch: c(self.pitch, ang),
            yaw: c(self.yaw, ang),
        }
    }
}

impl std::ops::Add for TorsoOffset {
    type Output = Self;

    /// Field by field.
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
            roll: self.roll + o.roll,
            pitch: self.pitch + o.pitch,
            yaw: self.yaw + o.yaw,
        }
    }
}

/// A velocity in a mission file.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionVelocity {
    /// Forward, m/s.
    pub vx: f64,
    /// Left, m/s.
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

/// One step.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Time, s since the start.
    pub at: f64,
    /// A mode request.
    #[serde(default)]
    pub request: Option<Mode>,
    /// A locomotion velocity.
    #[serde(default)]
    pub velocity: Option<MissionVelocity>,
    /// A stance torso offset.
    #[serde(default)]
    pub torso: Option<TorsoOffset>,
    /// Torso height in locomotion, m above the ground (within
    /// [`crate::locomotion::HEIGHT_RANGE`]).
    #[serde(default)]
    pub height: Option<f64>,
    /// A manipulation offset from the foot's / gripper's pose at mode entry (single-foot:
    /// x, y, z; single-gripper: x, y, z, roll, pitch, yaw; world frame, m and rad).
    #[serde(default)]
    pub manipulation: Option<TorsoOffset>,
    /// Jaw servo targets `[right, left]`, rad, within [`JAW_RANGE`] (larger = more open).
    #[serde(default)]
    pub jaws: Option<[f64; 2]>,
    /// Bimanual: both grippers' 6D offsets from their poses on reaching the seat (world
    /// frame, m and rad).
    #[serde(default)]
    pub bimanual: Option<BimanualOffsets>,
}

/// The two gripper offsets of a bimanual step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BimanualOffsets {
    /// Right gripper.
    pub right: TorsoOffset,
    /// Left gripper.
    pub left: TorsoOffset,
}

/// A parsed, checked mission.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    /// The steps, in time order.
    #[serde(rename = "step", default)]
    pub steps: Vec<Step>,
    /// Faults to inject (`[[fault]]` tables, as a scene's, with times in s of mission time),
    /// for a simulating backend to read (`locoman_sim::faults::mission_faults`); the commander
    /// does not.
    #[serde(rename = "fault", default)]
    pub faults: Vec<toml::Table>,
}

/// Why a mission file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// Not valid TOML for a mission (the message names the line and key).
    #[error("mission file: {0}")]
    Parse(String),
    /// A step's values are invalid.
    #[error("mission step {step} (at = {at} s): {reason}")]
    Step {
        /// Step number, from 1.
        step: usize,
        /// Its time.
        at: f64,
        /// What is wrong.
        reason: String,
    },
}

impl Mission {
    /// Parses and checks a mission.
    ///
    /// ```
    /// use locoman_commander::{Mission, MissionError, Mode};
    ///
    /// let mission = Mission::from_toml(
    ///     "[[step]]\nat = 1.0\nrequest = \"locomotion\"\n\n[[step]]\nat = 1.5\nvelocity = { vx = 0.15 }\n",
    /// )?;
    /// assert_eq!(mission.steps.len(), 2);
    /// assert_eq!(mission.steps[0].request, Some(Mode::Locomotion));
    /// // Too fast is refused, not clamped.
    /// assert!(Mission::from_toml("[[step]]\nat = 1.0\nvelocity = { vx = 9.0 }\n").is_err());
    /// # Ok::<(), MissionError>(())
    /// ```
    pub fn from_toml(text: &str) -> Result<Self, MissionError> {
        let mission: Mission =
            toml::from_str(text).map_err(|e| MissionError::Parse(e.to_string()))?;
        let mut last = 0.0;
        for (k, s) in mission.steps.iter().enumerate() {
            let bad = |reason: String| {
                Err(MissionError::Step {
                    step: k + 1,
                    at: s.at,
                    reason,
                })
            };
            if !(s.at.is_finite() && s.at >= 0.0) {
                return bad("`at` must be a non-negative number of seconds".into());
            }
            if s.at < last {
                return bad(format!(
                    "steps must be in time order (the previous one is at {last} s)"
                ));
            }
            last = s.at;
            if s.request.is_none()
                && s.velocity.is_none()
                && s.torso.is_none()
                && s.manipulation.is_none()
                && s.height.is_none()
                && s.jaws.is_none()
                && s.bimanual.is_none()
            {
                return bad(
                    "a step needs `request`, `velocity`, `torso`, `height`, `manipulation`, `jaws` or `bimanual`"
                        .into(),
                );
            }
            if let Some(b) = s.bimanual {
                for (key, o) in [("bimanual.right", b.right), ("bimanual.left", b.left)] {
                    if let Some(reason) = out_of_range(key, &o, MAX_BIMANUAL_OFFSET) {
                        return bad(reason);
                    }
                }
            }
            if let Some(j) = s.jaws {
                let (lo, hi) = JAW_RANGE;
                if let Some(x) = j
                    .iter()
                    .find(|x| !(x.is_finite() && (lo..=hi).contains(*x)))
                {
                    return bad(format!("jaws = {x} is outside [{lo}, {hi}] rad"));
                }
            }
            if let Some(h) = s.height {
                let (lo, hi) = crate::locomotion::HEIGHT_RANGE;
                if !(h.is_finite() && (lo..=hi).contains(&h)) {
                    return bad(format!("height = {h} is outside [{lo}, {hi}] m"));
                }
            }
            if let Some(reason) = s
                .manipulation
                .and_then(|o| out_of_range("manipulation", &o, MAX_MANIPULATION_OFFSET))
            {
                return bad(reason);
            }
            if let Some(v) = s.velocity {
                for (name, x, max) in [
                    ("vx", v.vx, MAX_SPEED.0),
                    ("vy", v.vy, MAX_SPEED.1),
                    ("yaw_rate", v.yaw_rate, MAX_SPEED.2),
                ] {
                    if !(x.is_finite() && x.abs() <= max) {
                        return bad(format!("velocity.{name} = {x} is outside ±{max}"));
                    }
                }
            }
            if let Some(reason) = s
                .torso
                .and_then(|o| out_of_range("torso", &o, MAX_TORSO_OFFSET))
            {
                return bad(reason);
            }
        }
        Ok(mission)
    }
}

/// Why a 6D offset under `key` is out of its `(linear m, angular rad)` limits, if it is.
fn out_of_range(key: &str, o: &TorsoOffset, (lin, ang): (f64, f64)) -> Option<String> {
    o.fields()
        .into_iter()
        .map(|(name, x, angular)| (name, x, if angular { ang } else { lin }))
        .find(|(_, x, max)| !(x.is_finite() && x.abs() <= *max))
        .map(|(name, x, max)| format!("{key}.{name} = {x} is outside ±{max}"))
}

impl From<MissionVelocity> for VelocityCommand {
    fn from(v: MissionVelocity) -> Self {
        VelocityCommand {
            vx: v.vx,
            vy: v.vy,
            yaw_rate: v.yaw_rate,
        }
    }
}
