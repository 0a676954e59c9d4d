//! # locoman-commander
//!
//! The commander stage of the data flow (model → dynamics → controller → **commander** →
//! robot backends): the FSM over the operation modes, a commander per mode turning user
//! commands into targets, the switchers between modes and the planners they use (gait, swing,
//! switch tables, B-splines, leg keyframes). Its output each tick is a [`Directive`]: a
//! whole-body controller command, joint targets (the bimanual stand-up and sit-down), or the
//! seated bimanual stance's gripper targets.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bimanual;
pub mod commander;
pub mod directive;
pub mod fsm;
pub mod locomotion;
pub mod mission;
mod modes;
pub mod planners;
pub mod switchers;

pub use bimanual::{BimanualCommander, BimanualTransitions, Progress, TransitionsError};
pub use commander::{CommandError, Commander};
pub use directive::{Directive, JointTargets, SeatedTargets};
pub use fsm::{Fsm, FsmState, Mode, ModeRequest, Refusal, Side};
pub use locomotion::{LocomotionCommander, VelocityCommand, MAX_ACCELERATION, MAX_JERK};
pub use mission::{Mission, MissionError, TorsoOffset};
