//! The simulation test kit (feature `testkit`): LocoMan placed in a MuJoCo scene and settled on
//! the PD stand, for the closed-loop tests of this crate and of the controller, estimator and
//! commander crates. One copy instead of one per test folder.

pub use crate::stand::hold_stand;
use locoman_model::{assets, Model};
use locoman_robot::RobotError;
use locoman_sim::{Scene, SimError, SimRobot};

/// Control ticks on the PD stand that let a freshly placed robot settle (0.5 s at 400 Hz).
pub const SETTLE_TICKS: usize = 200;

/// Why a test rig could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The simulator refused the scene.
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    /// The robot refused the stand.
    #[error("robot: {0}")]
    Robot(#[from] RobotError),
}

/// LocoMan in `scene`, after [`SETTLE_TICKS`] of the PD stand at the scene's initial height.
pub fn standing_robot(scene: &Scene) -> Result<(Model, SimRobot), RigError> {
    let model = assets::locoman();
    let mut robot = SimRobot::new(&model, scene.sim.clone(), scene)?;
    hold_stand(&mut robot, &model, scene.sim.initial_height, SETTLE_TICKS)?;
    Ok((model, robot))
}

/// The runtime settings for a robot placed in `scene`: the PD stand at the scene's initial
/// height while settling.
pub fn config_for(scene: &Scene) -> crate::RuntimeConfig {
    crate::RuntimeConfig {
        stand_height: scene.sim.initial_height,
        ..crate::RuntimeConfig::default()
    }
}
