//! # locoman-commander
//!
//! The commander stage of the data flow (model → dynamics → controller → **commander** →
//! robot backends): it turns user commands into the whole-body controller's targets.
//! This first part holds the locomotion planners (spec §7: the trot gait scheduler and the
//! Raibert swing-leg planner) and the locomotion mode commander built on them.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod commander;
pub mod fsm;
pub mod locomotion;
pub mod mission;
pub mod planners;
pub mod switchers;

pub use commander::{CommandError, Commander};
pub use fsm::{Fsm, FsmState, Mode, Refusal, Side};
pub use locomotion::{LocomotionCommander, VelocityCommand};
pub use mission::{Mission, MissionError, MissionMode, TorsoOffset};
