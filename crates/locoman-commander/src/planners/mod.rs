//! Planners, one per file.

pub mod gait;
pub mod swing;

pub use gait::{GaitParams, LegPhase, TrotGait};
pub use swing::{RaibertParams, SwingPlanner};
