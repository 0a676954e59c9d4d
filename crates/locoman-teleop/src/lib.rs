//! # locoman-teleop
//!
//! The operator's side of LocoMan (paper §V-D; docs/reference-notes.md §17): every input — keyboard, gamepad, a
//! network stream, human motion — becomes [`OperatorCommand`]s that go down **one**
//! [`CommandPath`] (e-stop latch, rate limit, finiteness, ranges, legality in the current mode,
//! and a watchdog) before they reach the [`locoman_commander::Commander`].
//!
//! * [`command`]: the commands, with units;
//! * [`path`]: the command path and its watchdog (100 ms → hold, 500 ms → stance);
//! * [`keyboard`]: key → command mapping (pure) and a crossterm terminal reader;
//! * [`gamepad`]: the reference's pad layout, dead zones, calibration, a gilrs reader;
//! * [`net`]: the versioned JSON-over-UDP protocol, with replies and a state stream;
//! * [`human`]: tracked torso / palm / thumb poses → torso, gripper and jaw targets, with a clutch.
//!
//! This crate holds no simulator or robot: `locoman teleop` joins it to the control loop.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod command;
pub mod estop;
pub mod gamepad;
pub mod human;
pub mod keyboard;
pub mod net;
pub mod path;

pub use command::{OperatorCommand, Target};
pub use path::{Client, CommandPath, Refused, TeleopConfig, Watchdog};
