//! A mission of your own through the runtime, on LocoMan in MuJoCo: stand, trot forward,
//! turn, stop, lift the right gripper. The runtime settles the robot on the PD stand, then the
//! commander and the whole-body controller run the mission on the Kalman-filter estimate.
//!
//! `cargo run --release -p locoman-runtime --example mission`

use locoman_commander::Mission;
use locoman_robot::GroundTruthSource;
use locoman_runtime::{MissionOperator, Runtime, RuntimeConfig};
use locoman_sim::{Scene, SimRobot};

/// Times are seconds of mission time (after the settle); see `assets/missions/tour.toml`.
const MISSION: &str = r#"
[[step]]
at = 0.5
request = "locomotion"
[[step]]
at = 1.0
velocity = { vx = 0.15 }
[[step]]
at = 4.0
velocity = { vx = 0.1, yaw_rate = 0.3 }
[[step]]
at = 6.0
velocity = {}
[[step]]
at = 7.0
request = "stance"
[[step]]
at = 8.5
request = "single_gripper_right"
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = locoman_model::assets::locoman();
    let scene = Scene::builtin("flat")?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let mut runtime = Runtime::new(&model, RuntimeConfig::standing_at(scene.sim.initial_height))?;
    let mut operator = MissionOperator::new(Mission::from_toml(MISSION)?);
    let ticks = (13.0 / locoman_robot::Robot::control_dt(&robot)).round() as usize;
    let mut last_mode = String::new();
    runtime.run(&mut robot, &mut operator, Some(ticks), |robot, record| {
        let mode = record.state.to_string();
        if mode != last_mode {
            let base = &robot.ground_truth().q;
            println!(
                "{:6.2} s  {mode:32} base at ({:.2}, {:.2}, {:.3}) m",
                record.time, base[0], base[1], base[2]
            );
            last_mode = mode;
        }
        Ok::<(), locoman_runtime::RuntimeError>(())
    })?;
    let q = &robot.ground_truth().q;
    println!(
        "done: {} ticks refused, base {:.3} m high",
        runtime.refused(),
        q[2]
    );
    if runtime.refused() > 0 || q[2] < 0.2 {
        return Err("the mission did not run cleanly".into());
    }
    Ok(())
}
