//! Fault injection: each `[[fault]]` kind does what it says to the simulated robot and only
//! that, at the times it says; bad fault tables are refused with a reason.

use locoman_control::joint_pd::stand_command;
use locoman_model::assets;
use locoman_robot::{GroundTruthSource, Robot};
use locoman_sim::{Fault, Scene, SimRobot};

/// The standing robot in `scene`, held by the PD stand, after `settle` ticks.
fn stand_in(scene: &Scene, settle: usize) -> (SimRobot, locoman_robot::RobotCommand) {
    let model = assets::locoman();
    let mut robot = SimRobot::new(&model, scene.sim.clone(), scene).unwrap();
    let q = assets::standing_configuration(&model, scene.sim.initial_height);
    let cmd = stand_command(&model, &q);
    for _ in 0..settle {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    (robot, cmd)
}

fn with(faults: Vec<Fault>) -> Scene {
    Scene {
        faults,
        ..Scene::default()
    }
}

#[test]
fn the_documented_fault_tables_parse_and_bad_ones_are_refused() {
    let text = locoman_sim::faults::EXAMPLE;
    let scene = Scene::from_toml(text).unwrap();
    assert_eq!(scene.faults.len(), 6);
    SimRobot::new(&assets::locoman(), scene.sim.clone(), &scene).unwrap();
    let refused = |faults: &str, needle: &str| {
        let model = assets::locoman();
        let e = match Scene::from_toml(faults) {
            Err(e) => e.to_string(),
            Ok(scene) => SimRobot::new(&model, scene.sim.clone(), &scene)
                .err()
                .expect("refused")
                .to_string(),
        };
        assert!(e.contains(needle), "{faults}: {e}");
    };
    refused("[[fault]]\nkind = \"quake\"\n", "quake");
    refused(
        "[[fault]]\nkind = \"push\"\nbody = \"base\"\nat = -1.0\nduration = 0.1\nforce = [0.0, 0.0, 0.0]\n",
        "at = -1",
    );
    refused(
        "[[fault]]\nkind = \"push\"\nbody = \"moon\"\nat = 1.0\nduration = 0.1\nforce = [0.0, 0.0, 0.0]\n",
        "moon",
    );
    refused("[[fault]]\nkind = \"mass\"\nscale = 9.0\n", "scale 9");
    refused(
        "[[fault]]\nkind = \"foot_sensor\"\nfoot = 7\nat = 0.0\nduration = 1.0\n",
        "foot 7",
    );
    refused(
        "[[fault]]\nkind = \"torque_derate\"\nfactor = 0.0\nat = 0.0\nduration = 1.0\n",
        "factor 0",
    );
    refused(
        "[[fault]]\nkind = \"encoder_bias\"\njoint = \"knee\"\nbias = 0.1\n",
        "no joint `knee`",
    );
}

#[test]
fn a_push_moves_the_trunk_only_while_it_acts() {
    // 100 N sideways for 0.1 s (10 N·s) at t = 0.5 s on a robot held by the PD stand.
    let push = Fault::Push {
        body: "base".into(),
        at: 0.5,
        duration: 0.1,
        force: [0.0, 100.0, 0.0],
    };
    let (mut robot, cmd) = stand_in(&with(vec![push]), 0);
    let mut vy = Vec::new();
    for _ in 0..400 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
        let g = robot.ground_truth();
        vy.push((g.time, g.v[1]));
    }
    let before = vy.iter().filter(|(t, _)| *t < 0.5).map(|(_, v)| v.abs());
    assert!(before.fold(0.0, f64::max) < 0.01, "still before the push");
    let peak = vy.iter().map(|(_, v)| *v).fold(0.0, f64::max);
    // At most impulse / mass = 10 / 13.3 = 0.75 m/s; the stance legs take part of it.
    assert!((0.1..0.8).contains(&peak), "peak sideways velocity {peak}");
    let at_peak = vy.iter().find(|(_, v)| *v == peak).unwrap().0;
    assert!((0.5..0.75).contains(&at_peak), "peak at {at_peak} s");
}

#[test]
fn sensor_faults_change_the_readings_and_nothing_else() {
    let faults = vec![
        Fault::ImuDropout {
            at: 0.2,
            duration: 0.1,
        },
        Fault::FootSensor {
            foot: 2,
            at: 0.2,
            duration: 0.1,
        },
        Fault::EncoderBias {
            joint: "1_FR_calf_joint".into(),
            bias: 0.02,
        },
    ];
    let (mut robot, cmd) = stand_in(&with(faults), 0);
    let calf = assets::locoman()
        .actuated_joints()
        .position(|j| j.name == "1_FR_calf_joint")
        .unwrap();
    let mut frozen = None;
    for _ in 0..200 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
        let r = robot.read().clone();
        let g = robot.ground_truth();
        let t = r.time;
        let q_true = g.q[7 + calf];
        assert!((r.q[calf] - q_true - 0.02).abs() < 1e-12, "biased calf");
        if (0.2..0.2999).contains(&t) {
            assert_eq!(r.foot_forces[2], 0.0, "RR's sensor failed");
            assert!(
                g.foot_forces[2] > 10.0,
                "while the foot still carries weight"
            );
            let imu = frozen.get_or_insert(r.imu);
            assert_eq!(*imu, r.imu, "the IMU holds its last reading");
        } else if t >= 0.31 {
            assert!(r.foot_forces[2] > 10.0);
        }
    }
    // After the dropout the IMU reads afresh (gravity and vibration move the accelerometer).
    assert_ne!(frozen.unwrap(), robot.read().imu);
}

#[test]
fn torque_derating_caps_the_leg_torques_and_mass_errors_weigh() {
    let (mut robot, cmd) = stand_in(
        &with(vec![Fault::TorqueDerate {
            factor: 0.3,
            at: 0.0,
            duration: 1e9,
        }]),
        0,
    );
    let model = assets::locoman();
    let mut kicked = cmd.clone();
    for j in &mut kicked.joints {
        j.tau_ff += 50.0;
    }
    robot.write(&kicked).unwrap();
    robot.step().unwrap();
    let layout = locoman_model::RobotLayout::from_model(&model).unwrap();
    for (k, (j, tau)) in model.actuated_joints().zip(&robot.read().tau).enumerate() {
        if !layout.is_arm_actuator(k) {
            assert!(
                tau.abs() <= 0.3 * j.limits.effort + 1e-9,
                "{}: {tau}",
                j.name
            );
        }
    }
    // 20 % heavier: the feet carry 1.2 m g once settled.
    let (robot, _) = stand_in(
        &with(vec![Fault::Mass {
            scale: 1.2,
            base_com_offset: [0.0; 3],
        }]),
        800,
    );
    let carried: f64 = robot.ground_truth().foot_forces.iter().sum();
    let weight = 1.2 * model.total_mass() * 9.81;
    assert!(
        (carried - weight).abs() < 0.05 * weight,
        "{carried:.1} N against {weight:.1} N"
    );
}

#[test]
fn a_missions_fault_tables_run_on_the_simulations_clock() {
    let doc: toml::Table = toml::from_str(
        "[[fault]]\nkind = \"imu_dropout\"\nat = 1.0\nduration = 0.1\n\n[[fault]]\nkind = \"mass\"\nscale = 1.1\n",
    )
    .unwrap();
    let tables: Vec<toml::Table> = doc["fault"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_table().unwrap().clone())
        .collect();
    let faults = locoman_sim::faults::mission_faults(&tables, 0.5).unwrap();
    assert_eq!(
        faults,
        vec![
            Fault::ImuDropout {
                at: 1.5,
                duration: 0.1
            },
            Fault::Mass {
                scale: 1.1,
                base_com_offset: [0.0; 3]
            }
        ]
    );
    let bad: toml::Table = toml::from_str("kind = \"quake\"\n").unwrap();
    let e = locoman_sim::faults::mission_faults(&[bad], 0.5)
        .unwrap_err()
        .to_string();
    assert!(e.contains("mission fault 1") && e.contains("quake"), "{e}");
}
