//! Operator commands: what any input (keyboard, gamepad, network, human motion) asks of the
//! robot, before the command path checks it.
//!
//! Units: m, rad, m/s, rad/s; jaw targets in rad of the jaw servo (0 closed … 0.7 open).
//! Absolute commands set a target; `Nudge` adds an increment to the current one (a key press or
//! a stick deflection over one input period).

use locoman_commander::{Mode, Side, TorsoOffset, VelocityCommand};
use serde::{Deserialize, Serialize};

/// What a 6D increment moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// The torso (stance and the single-arm modes), or the locomotion velocity and height.
    #[default]
    Torso,
    /// The manipulated foot or gripper (single-arm modes), or the carried gripper's orientation
    /// (loco-manipulation).
    EndEffector,
}

/// A 6D increment `[x, y, z, roll, pitch, yaw]`, m and rad (world axes; in locomotion `x, y`
/// are velocity increments in m/s, `yaw` in rad/s and `z` a height increment in m).
pub type Delta6 = [f64; 6];

/// A jaw increment `d` (rad) as `[right, left]`: the manipulated gripper's in a single-gripper
/// mode, the carried (right) one in loco-manipulation, both otherwise.
pub fn jaw_delta(mode: Option<Mode>, d: f64) -> [f64; 2] {
    match mode {
        Some(Mode::SingleGripper(Side::Right) | Mode::LocoManipulation) => [d, 0.0],
        Some(Mode::SingleGripper(Side::Left)) => [0.0, d],
        _ => [d, d],
    }
}

/// One operator command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum OperatorCommand {
    /// Change mode (the FSM's rules apply: every change passes through stance).
    Request {
        /// The mode.
        mode: Mode,
    },
    /// Locomotion velocity in the heading frame (absolute).
    Velocity {
        /// Forward, m/s.
        vx: f64,
        /// Left, m/s.
        vy: f64,
        /// Yaw rate, rad/s.
        yaw_rate: f64,
    },
    /// Torso offset from the stance pose (absolute).
    Torso {
        /// The offset.
        offset: TorsoOffset,
    },
    /// Foot / gripper offset from its pose at mode entry (absolute).
    Manipulation {
        /// The offset.
        offset: TorsoOffset,
    },
    /// Bimanual: both grippers' offsets from their poses on reaching the seat (absolute).
    Bimanual {
        /// Right gripper.
        right: TorsoOffset,
        /// Left gripper.
        left: TorsoOffset,
    },
    /// Torso height in locomotion, m.
    Height {
        /// Height above the ground, m.
        height: f64,
    },
    /// Jaw servo targets `[right, left]`, rad (absolute).
    Jaws {
        /// Right and left.
        jaws: [f64; 2],
    },
    /// An increment of the torso or end-effector target.
    Nudge {
        /// What moves.
        target: Target,
        /// The increment.
        delta: Delta6,
    },
    /// An increment of the jaw targets `[right, left]`, rad.
    NudgeJaws {
        /// Right and left increments.
        delta: [f64; 2],
    },
    /// Emergency stop: every joint to damping at once, latched until `reset_estop`.
    Estop,
    /// Clears a latched e-stop (the robot then stands up again from where it lies).
    ResetEstop,
    /// Nothing to change; keeps the watchdog fed.
    Heartbeat,
}

impl OperatorCommand {
    /// Every number in the command, for the finiteness check.
    pub fn numbers(&self) -> Vec<f64> {
        let six = |o: &TorsoOffset| vec![o.x, o.y, o.z, o.roll, o.pitch, o.yaw];
        match self {
            Self::Velocity { vx, vy, yaw_rate } => vec![*vx, *vy, *yaw_rate],
            Self::Torso { offset } | Self::Manipulation { offset } => six(offset),
            Self::Bimanual { right, left } => [six(right), six(left)].concat(),
            Self::Height { height } => vec![*height],
            Self::Jaws { jaws } => jaws.to_vec(),
            Self::Nudge { delta, .. } => delta.to_vec(),
            Self::NudgeJaws { delta } => delta.to_vec(),
            _ => Vec::new(),
        }
    }

    /// The velocity command of a `Velocity`.
    pub fn velocity(&self) -> Option<VelocityCommand> {
        match self {
            Self::Velocity { vx, vy, yaw_rate } => Some(VelocityCommand {
                vx: *vx,
                vy: *vy,
                yaw_rate: *yaw_rate,
            }),
            _ => None,
        }
    }
}
