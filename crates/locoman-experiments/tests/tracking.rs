//! Table IV in MuJoCo: the five tracking tasks on the Kalman-filter estimate with Go1-like sensor
//! noise. Every MAE, against ground truth and against the kinematics-based estimator, must be
//! at or below the paper's real-robot figure; the paths must really move the robot, and the
//! robot must end back in stance.

use locoman_experiments::tracking::{
    parse_tasks, run_task, table_iv_tasks, TrackConfig, TrackError, PAPER_TABLE_IV,
};

#[test]
fn table_iv_tasks_track_within_the_papers_errors() {
    let config = TrackConfig::default();
    for (task, paper) in table_iv_tasks().iter().zip(PAPER_TABLE_IV) {
        let r = run_task(task, &config, &mut |_| {}).unwrap();
        println!("{}: {:?}", task.name, r);
        assert_eq!(r.ticks, 3200, "8 s at 400 Hz");
        assert!(r.back_in_stance, "{}", task.name);
        assert!(
            r.worst_tilt_rad < 0.15,
            "{}: tilt {}",
            task.name,
            r.worst_tilt_rad
        );
        let [ee_t, ee_r, torso_t, torso_r] = paper;
        for m in [r.end_effector_truth, r.end_effector_estimate]
            .into_iter()
            .flatten()
        {
            assert!(m.translation_m * 1e3 <= ee_t, "{}: {m:?}", task.name);
            if ee_r.is_finite() {
                assert!(m.rotation_rad <= ee_r, "{}: {m:?}", task.name);
            }
        }
        for m in [r.torso_truth, r.torso_estimate] {
            assert!(m.translation_m * 1e3 <= torso_t, "{}: {m:?}", task.name);
            assert!(m.rotation_rad <= torso_r, "{}: {m:?}", task.name);
        }
        // The paths move things by centimetres: the small errors are not a robot standing still.
        let reach = |rows: Vec<f64>| rows.iter().cloned().fold(0.0, f64::max);
        let start = &r.samples[0];
        if let Some(e0) = start.end_effector {
            let moved = reach(
                r.samples
                    .iter()
                    .map(|s| (s.end_effector.unwrap()[1].0 - e0[1].0).norm())
                    .collect(),
            );
            assert!(moved > 0.04, "{}: end effector moved {moved} m", task.name);
        }
        if !task.torso.is_empty() {
            let moved = reach(
                r.samples
                    .iter()
                    .map(|s| (s.torso[1].0 - start.torso[1].0).norm())
                    .collect(),
            );
            assert!(moved > 0.015, "{}: torso moved {moved} m", task.name);
        }
    }
}

#[test]
fn task_files_parse_and_bad_ones_are_refused_with_a_reason() {
    let good = r#"
[[task]]
name = "nod"
mode = "stance"
duration = 4.0
torso = [ { offset = [0.0, 0.0, 0.01], rpy = [0.0, 0.1, 0.0] } ]

[[task]]
name = "reach"
mode = "single_gripper_left"
end_effector = [ { offset = [0.02, 0.0, 0.02] } ]
"#;
    let tasks = parse_tasks(good).unwrap();
    assert_eq!(tasks.len(), 2);
    assert_eq!(tasks[1].duration, 8.0);
    let refused = |text: &str, needle: &str| {
        let e = parse_tasks(text).unwrap_err();
        assert!(e.to_string().contains(needle), "{e}");
    };
    refused("", "task");
    refused(
        "[[task]]\nname = \"x\"\nmode = \"stance\"\nspeed = 1\ntorso = [{offset=[0,0,0.01]}]",
        "speed",
    );
    refused(
        "[[task]]\nname = \"x\"\nmode = \"locomotion\"\ntorso = [{offset=[0,0,0.01]}]",
        "not a standing manipulation mode",
    );
    refused(
        "[[task]]\nname = \"x\"\nmode = \"stance\"\nend_effector = [{offset=[0,0,0.01]}]",
        "no end effector",
    );
    refused(
        "[[task]]\nname = \"x\"\nmode = \"stance\"\ntorso = [{offset=[0,0,0.2]}]",
        "beyond",
    );
    refused(
        "[[task]]\nname = \"x\"\nmode = \"stance\"\nduration = 0.1\ntorso = [{offset=[0,0,0.01]}]",
        "duration",
    );
    refused("[[task]]\nname = \"x\"\nmode = \"stance\"", "nothing moves");
    // A bad task is refused before anything runs.
    let mut t = table_iv_tasks()[0].clone();
    t.end_effector[0].offset[0] = f64::NAN;
    assert!(matches!(
        run_task(&t, &TrackConfig::default(), &mut |_| {}),
        Err(TrackError::Task { .. })
    ));
}
