//! Planners, one per file.

pub mod gait;
pub mod keyframes;
pub mod shaping;
pub mod spline;
pub mod swing;
pub mod switch;

pub use gait::{GaitParams, LegPhase, TrotGait};
pub use keyframes::{KeyframeError, LegKeyframe, LegKeyframes};
pub use shaping::JerkLimited;
pub use spline::{CubicSpline, PoseSpline, SplineError};
pub use swing::{RaibertParams, SwingPlanner};
pub use switch::{SwitchAction, SwitchPlanner, SwitchSample, SwitchStart};

/// The cubic Bézier profile `s(φ) = 3φ² − 2φ³` (φ clamped to [0, 1]) with its first and second
/// derivatives in φ: a move from rest to rest, shared by the switch tables, the leg keyframes
/// and the commander's joint blends.
pub(crate) fn bezier_profile(phi: f64) -> (f64, f64, f64) {
    let p = phi.clamp(0.0, 1.0);
    (
        3.0 * p * p - 2.0 * p * p * p,
        6.0 * p - 6.0 * p * p,
        6.0 - 12.0 * p,
    )
}
