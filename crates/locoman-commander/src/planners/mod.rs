//! Planners, one per file.

pub mod gait;
pub mod swing;
pub mod switch;

pub use gait::{GaitParams, LegPhase, TrotGait};
pub use swing::{RaibertParams, SwingPlanner};
pub use switch::{SwitchAction, SwitchPlanner, SwitchSample, SwitchStart};
