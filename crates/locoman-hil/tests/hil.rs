//! The real backend's code on the hardware-in-the-loop bench: the Go1 UDP link, the servo bus
//! and the safety layer against emulators whose bodies are the MuJoCo robot. The robot stands
//! up from lying behind the safety layer, then the runtime drives it through a mission with the
//! commander, the estimators and the whole-body controller, as `locoman real` does. And with a
//! tenth of the state replies corrupted and a fifth reordered, the backend refuses and drops them
//! and the robot trots on.

use locoman_commander::{FsmState, Mission, Mode};
use locoman_hil::{HilBench, HilConfig};
use locoman_model::assets;
use locoman_model::spatial::{quat_xyzw_to_matrix, tilt};
use locoman_real::{Go1Config, Go1Robot, SafetyConfig, SafetyLayer};
use locoman_robot::Robot;
use locoman_runtime::{MissionOperator, Runtime, RuntimeConfig};

fn standing() -> Vec<f64> {
    assets::standing_joint_angles(&assets::locoman())
}

/// The real backend (Go1 link and arm servos) behind the safety layer, on `bench`.
fn real_robot(bench: &HilBench) -> SafetyLayer<Go1Robot> {
    let model = assets::locoman();
    let mut robot = Go1Robot::connect(
        &model,
        Go1Config {
            // Lenient for a loaded test machine.
            stale_after_s: 0.3,
            ..bench.go1_config()
        },
    )
    .unwrap();
    robot.attach_arms(bench.arm_servos().unwrap(), 4);
    SafetyLayer::new(robot, &model, SafetyConfig::default())
}

#[test]
fn stands_up_from_lying_and_runs_a_mission_through_the_runtime_on_physics() {
    let bench = HilBench::start(HilConfig::default()).unwrap();
    let lying = bench.ground_truth();
    assert!(
        lying.q[2] < 0.15,
        "starts lying: base at {:.3} m",
        lying.q[2]
    );
    let mut robot = real_robot(&bench);
    robot.preflight(25).unwrap();
    robot.stand_up(&standing(), 3.0).unwrap();
    let stood = bench.ground_truth();
    assert!(
        (0.24..0.32).contains(&stood.q[2]),
        "stood up: base at {:.3} m",
        stood.q[2]
    );
    let model = assets::locoman();
    let mission = Mission::from_toml(
        r#"
[[step]]
at = 0.5
torso = { z = -0.03, pitch = 0.1 }
[[step]]
at = 2.0
torso = { }
[[step]]
at = 3.0
request = "locomotion"
[[step]]
at = 3.5
velocity = { vx = 0.15 }
[[step]]
at = 6.0
velocity = { vx = 0.0 }
[[step]]
at = 7.0
request = "stance"
"#,
    )
    .unwrap();
    let mut runtime = Runtime::new(&model, RuntimeConfig::default()).unwrap();
    assert_eq!(robot.control_dt(), 0.002, "the Go1's 500 Hz");
    let mut operator = MissionOperator::new(mission);
    let (mut min_z, mut worst_tilt, mut touched) = (f64::INFINITY, 0.0f64, false);
    let ticks = (10.0 / robot.control_dt()) as usize;
    runtime
        .run(&mut robot, &mut operator, Some(ticks), |robot, _record| {
            let g = bench.ground_truth();
            min_z = min_z.min(g.q[2]);
            worst_tilt = worst_tilt.max(tilt(&quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6])));
            touched |= g.body_contact;
            assert!(robot.tripped().is_none(), "{:?}", robot.tripped());
            Ok::<(), locoman_runtime::RuntimeError>(())
        })
        .unwrap();
    let end = bench.ground_truth();
    let link = robot.inner().stats();
    println!(
        "HIL: min base {min_z:.3} m, worst tilt {worst_tilt:.3} rad, moved {:.3} m, refused ticks {}, link {link:?}, bench {:?}",
        end.q[0] - stood.q[0],
        runtime.refused(),
        bench.stats()
    );
    assert_eq!(runtime.commander().state(), FsmState::In(Mode::Stance));
    assert!(min_z > 0.2 && worst_tilt < 0.3 && !touched);
    // None on an idle machine; a loaded one may delay a few states (see real_tour.rs).
    assert!(
        runtime.refused() <= 5,
        "{} refused ticks",
        runtime.refused()
    );
    assert!(end.q[0] - stood.q[0] > 0.2, "it trotted forward");
}

#[test]
fn corrupted_and_reordered_states_are_refused_and_dropped_and_the_robot_trots_on() {
    // A tenth of the state replies with a byte flipped, a fifth held back behind the next one.
    let bench = HilBench::start(HilConfig {
        corrupt: 0.1,
        reorder: 0.2,
        ..HilConfig::default()
    })
    .unwrap();
    let mut robot = real_robot(&bench);
    robot.preflight(25).unwrap();
    robot.stand_up(&standing(), 3.0).unwrap();
    let model = assets::locoman();
    let mission = Mission::from_toml(
        "[[step]]\nat = 0.5\nrequest = \"locomotion\"\n\n[[step]]\nat = 1.0\nvelocity = { vx = 0.15 }\n\n[[step]]\nat = 3.5\nvelocity = { vx = 0.0 }\n\n[[step]]\nat = 4.0\nrequest = \"stance\"\n",
    )
    .unwrap();
    let mut runtime = Runtime::new(&model, RuntimeConfig::default()).unwrap();
    let mut operator = MissionOperator::new(mission);
    let (mut min_z, mut worst_tilt) = (f64::INFINITY, 0.0f64);
    let ticks = (6.0 / robot.control_dt()) as usize;
    runtime
        .run(&mut robot, &mut operator, Some(ticks), |robot, _record| {
            let g = bench.ground_truth();
            min_z = min_z.min(g.q[2]);
            worst_tilt = worst_tilt.max(tilt(&quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6])));
            assert!(robot.tripped().is_none(), "{:?}", robot.tripped());
            Ok::<(), locoman_runtime::RuntimeError>(())
        })
        .unwrap();
    let (link, sent) = (robot.inner().stats(), bench.stats());
    println!(
        "link {link:?}, bench {sent:?}, min base {min_z:.3} m, worst tilt {worst_tilt:.3} rad"
    );
    assert!(sent.corrupted > 100 && sent.reordered > 100, "{sent:?}");
    // Every corrupted state fails its CRC; every held-back one arrives after a newer one.
    assert!(
        link.refused >= sent.corrupted / 2,
        "{link:?} against {sent:?}"
    );
    assert!(
        link.out_of_order >= sent.reordered / 2,
        "{link:?} against {sent:?}"
    );
    assert!(min_z > 0.2 && worst_tilt < 0.3, "stayed up");
    assert_eq!(runtime.commander().state(), FsmState::In(Mode::Stance));
}
