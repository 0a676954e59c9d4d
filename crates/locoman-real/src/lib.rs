//! # locoman-real
//!
//! The real-robot side of LocoMan, the second backend of [`locoman_robot::Robot`]:
//!
//! * [`go1`]: the Unitree Go1 over its low-level UDP protocol (unitree_legged_sdk v3.8 wire
//!   format: 614-byte commands, 807-byte states, CRC-32), at 500 Hz, with a robot-side emulator
//!   (loss and latency injection) so that everything runs without hardware;
//! * [`safety`]: the layer between any controller and the hardware — limits, power protection,
//!   fall detection, e-stop and deadline watchdog to damping, pre-flight checks, a slow stand-up.
//!
//! * [`dynamixel`]: the loco-manipulators' eight Dynamixel servos (Protocol 2.0 through the
//!   `dynamixel2` crate), with a servo-bus emulator on a pseudo-terminal.
//!
//! [`Go1Robot::attach_arms`] joins the two into one [`locoman_robot::Robot`] of LocoMan.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod dynamixel;
pub mod go1;
pub mod safety;

pub use go1::backend::{Go1Config, Go1Robot, LinkStats};
pub use go1::emulator::{EmulatorConfig, Go1Emulator};
pub use safety::{PreflightError, SafetyConfig, SafetyLayer, Trip};
