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
    crate::RuntimeConfig::standing_at(scene.sim.initial_height)
}

/// A mission run from the start: LocoMan placed in the built-in `scene`, the runtime (which
/// settles it on the PD stand first) and the operator of `mission` (TOML).
pub struct MissionRig {
    /// The model.
    pub model: Model,
    /// The simulated robot.
    pub robot: SimRobot,
    /// The runtime.
    pub runtime: crate::Runtime,
    /// The mission's operator.
    pub operator: crate::MissionOperator,
}

impl MissionRig {
    /// The rig (panics on a bad scene or mission: test set-up).
    pub fn new(scene: &str, mission: &str) -> Self {
        let model = assets::locoman();
        let scene = Scene::builtin(scene).expect("a built-in scene");
        let robot = SimRobot::new(&model, scene.sim.clone(), &scene).expect("the scene loads");
        let runtime = crate::Runtime::new(&model, config_for(&scene)).expect("the runtime");
        let mission = locoman_commander::Mission::from_toml(mission).expect("a valid mission");
        Self {
            model,
            robot,
            runtime,
            operator: crate::MissionOperator::new(mission),
        }
    }

    /// One tick of the runtime on the robot; the tick's record.
    pub fn tick(&mut self) -> &crate::TickRecord {
        self.runtime
            .tick(&mut self.robot, &mut self.operator)
            .expect("the runtime takes the tick");
        self.runtime.record()
    }
}
