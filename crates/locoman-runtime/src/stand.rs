//! Holding the PD stand outside the pipeline: a freshly placed robot settling onto its feet
//! before a controller is started (experiments and tests that drive the controller themselves).

use locoman_control::joint_pd::stand_command_at;
use locoman_model::Model;
use locoman_robot::{Robot, RobotError};

/// Holds the PD stand at the standing configuration for a base at `base_height` (m) during
/// `ticks` control ticks.
pub fn hold_stand(
    robot: &mut impl Robot,
    model: &Model,
    base_height: f64,
    ticks: usize,
) -> Result<(), RobotError> {
    let hold = stand_command_at(model, base_height);
    for _ in 0..ticks {
        robot.write(&hold)?;
        robot.step()?;
    }
    Ok(())
}
