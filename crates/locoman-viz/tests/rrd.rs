//! With the `rerun` feature: a run's Rerun recording is written beside the report, a valid
//! `.rrd` file (Rerun's `RRF2` header) that grows with the frames recorded.
#![cfg(feature = "rerun")]

use locoman_control::joint_pd::stand_command_at;
use locoman_model::assets;
use locoman_robot::Robot;
use locoman_sim::{Scene, SimRobot};
use locoman_viz::report::ReportRecorder;

fn record(seconds: f64, path: &std::path::Path) -> u64 {
    let model = assets::locoman();
    let scene = Scene::builtin("objects").unwrap();
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    let stand = stand_command_at(&model, scene.sim.initial_height);
    let mut recorder = ReportRecorder::new(&model);
    recorder.record_rrd(path).unwrap();
    for _ in 0..(seconds / robot.control_dt()) as usize {
        robot.write(&stand).unwrap();
        robot.step().unwrap();
        recorder.record_tick(&robot, None).unwrap();
    }
    recorder.finish_rrd().unwrap();
    drop(recorder);
    std::fs::metadata(path).unwrap().len()
}

#[test]
fn a_run_is_written_as_a_rerun_recording() {
    let dir = std::env::temp_dir().join(format!("locoman-rrd-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let short = record(0.5, &dir.join("short.rrd"));
    let long = record(2.0, &dir.join("long.rrd"));
    let head = std::fs::read(dir.join("long.rrd")).unwrap();
    assert_eq!(&head[..4], b"RRF2", "not a Rerun recording");
    assert!(long > short && short > 1000, "{short} then {long} bytes");
    let _ = std::fs::remove_dir_all(&dir);
}
