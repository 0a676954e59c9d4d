//! The simulation test kit (feature `testkit`): LocoMan placed in a MuJoCo scene and settled on
//! the PD stand, for the closed-loop tests of this crate and of the controller, estimator and
//! commander crates. One copy instead of one per test folder.

use locoman_control::joint_pd::stand_command_at;
use locoman_model::{assets, Model};
use locoman_robot::{Robot, RobotError};
use locoman_sim::{Scene, SimRobot};

/// Holds the PD stand at the standing configuration for a base at `base_height` (m) during
/// `ticks` control ticks, outside the runtime: for the simulator's own tests, which test the
/// backend below the pipeline.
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

/// LocoMan in a scene, settled on the runtime's PD stand, the controllers then running on a
/// state source of the test's choice: the closed-loop rig of the controller, commander and
/// estimator tests. Drive it through [`Rig::commander`] (requests, commands) or hand it a
/// directive of the test's own in [`Rig::script`].
pub struct Rig {
    /// The model.
    pub model: Model,
    /// The simulated robot.
    pub robot: SimRobot,
    /// The runtime.
    pub runtime: crate::Runtime,
    /// The operator: a directive, support or gain set for the next tick.
    pub script: crate::Scripted,
}

impl Rig {
    /// The rig in `scene` with `config`, on `state`, after the settle (panics on a bad scene:
    /// test set-up).
    pub fn new(
        scene: &Scene,
        config: crate::RuntimeConfig,
        state: Box<dyn crate::StateSource>,
    ) -> Self {
        let model = assets::locoman();
        let robot = SimRobot::new(&model, scene.sim.clone(), scene).expect("the scene loads");
        let settle = (config.settle_s / robot.control_dt()).round() as usize;
        let runtime =
            crate::Runtime::with_state_source(&model, config, state).expect("the runtime");
        let mut rig = Self {
            model,
            robot,
            runtime,
            script: crate::Scripted::default(),
        };
        // The PD stand: the next tick is the commander's first.
        for _ in 0..settle {
            rig.tick();
        }
        rig
    }

    /// The rig in `scene` on the simulator's ground truth.
    pub fn on_ground_truth(scene: &Scene) -> Self {
        let model = assets::locoman();
        Self::new(
            scene,
            config_for(scene),
            Box::new(crate::GroundTruthState::new(&model)),
        )
    }

    /// The rig in `scene` on the Kalman filter throughout (no estimator switching).
    pub fn on_kalman_filter(scene: &Scene) -> Self {
        let model = assets::locoman();
        let config = crate::RuntimeConfig {
            switch_estimators: false,
            ..config_for(scene)
        };
        let policy = locoman_estimation::EstimatorPolicy::new(&model, config.kalman)
            .expect("the estimators");
        Self::new(scene, config, Box::new(policy))
    }

    /// The commander, to command it.
    pub fn commander(&mut self) -> &mut locoman_commander::Commander {
        self.runtime.commander_mut()
    }

    /// The control period, s.
    pub fn dt(&self) -> f64 {
        self.robot.control_dt()
    }

    /// One tick; the tick's record, or why the controller refused it.
    pub fn try_tick(&mut self) -> Result<&crate::TickRecord, String> {
        let t = self.runtime.time();
        self.runtime
            .tick(&mut self.robot, &mut self.script)
            .unwrap_or_else(|e| panic!("t = {t:.4} s: {e}"));
        let record = self.runtime.record();
        match &record.refusal {
            Some(e) => Err(format!("t = {t:.4} s: {e}")),
            None => Ok(record),
        }
    }

    /// One tick, which the controller must take (panics otherwise).
    pub fn tick(&mut self) -> &crate::TickRecord {
        if let Err(e) = self.try_tick() {
            panic!("the controller refused: {e}");
        }
        self.runtime.record()
    }
}

/// Orientation targets that hold both arms folded (the reset angles) at configuration `q`.
pub fn folded_arms(
    wbc: &mut locoman_control::wbic::WholeBodyController,
    q: &[f64],
) -> [locoman_control::wbic::OrientationTarget; 2] {
    locoman_model::Side::BOTH.map(|side| {
        locoman_control::wbic::OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(q, side, assets::ARM_RESET_Q[side.index()])
                .expect("LocoMan has both arms"),
        )
    })
}

/// The sensor imperfections of the built-in flat scene's `[sim.noise]` (Go1-like, the arms at
/// the XC330 servos' resolution) with random seed `seed`.
pub fn go1_noise(seed: u64) -> locoman_sim::SensorNoise {
    let flat = locoman_sim::Scene::builtin("flat").expect("the built-in flat scene exists");
    locoman_sim::SensorNoise {
        seed,
        ..flat.sim.noise
    }
}
