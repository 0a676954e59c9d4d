//! Planners, one per file.

pub mod gait;
pub mod keyframes;
pub mod spline;
pub mod swing;
pub mod switch;

pub use gait::{GaitParams, LegPhase, TrotGait};
pub use keyframes::{KeyframeError, LegKeyframe, LegKeyframes};
pub use spline::{CubicSpline, PoseSpline, SplineError};
pub use swing::{RaibertParams, SwingPlanner};
pub use switch::{SwitchAction, SwitchPlanner, SwitchSample, SwitchStart};
