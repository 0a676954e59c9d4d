//! The Go1 backend against the emulator on loopback: joints follow the commanded PD targets,
//! the link survives packet loss and latency, a dead link is an error, and the safety layer
//! trips to damping on e-stop, fall, deadline and refuses implausible sensors.

use locoman_model::assets;
use locoman_real::go1::codec::CrcMode;
use locoman_real::go1::emulator::{EmulatorConfig, Go1Emulator, LYING_Q};
use locoman_real::{Go1Config, Go1Robot, PreflightError, SafetyConfig, SafetyLayer, Trip};
use locoman_robot::{JointCommand, Robot, RobotCommand};
use std::net::SocketAddr;
use std::sync::atomic::Ordering;

fn link(emulator: EmulatorConfig) -> (Go1Emulator, Go1Robot) {
    link_with(emulator, CrcMode::Plain)
}

fn link_with(emulator: EmulatorConfig, crc: CrcMode) -> (Go1Emulator, Go1Robot) {
    let emu = Go1Emulator::start(emulator).unwrap();
    let model = assets::locoman();
    let robot = Go1Robot::connect(
        &model,
        Go1Config {
            robot: emu.addr(),
            local: SocketAddr::from(([127, 0, 0, 1], 0)),
            // Lenient for a loaded test machine; the dead-link test waits it out.
            stale_after_s: 0.3,
            crc,
            ..Go1Config::default()
        },
    )
    .unwrap();
    (emu, robot)
}

fn standing() -> Vec<f64> {
    assets::standing_joint_angles(&assets::locoman())
}

fn hold(q: &[f64], kp: f64) -> RobotCommand {
    RobotCommand {
        joints: q
            .iter()
            .map(|&q_des| JointCommand {
                q_des,
                dq_des: 0.0,
                tau_ff: 0.0,
                kp,
                kd: 2.0,
            })
            .collect(),
        gripper_jaws: [0.02; 2],
    }
}

#[test]
fn the_legs_follow_pd_targets_over_the_link() {
    let (emu, mut robot) = link(EmulatorConfig::default());
    let target = standing();
    let cmd = hold(&target, 60.0);
    for _ in 0..500 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let model = assets::locoman();
    let calf = model
        .actuated_joints()
        .position(|j| j.name == "2_FL_calf_joint")
        .unwrap();
    assert!(
        (robot.read().q[calf] - target[calf]).abs() < 0.01,
        "{}",
        robot.read().q[calf]
    );
    // The emulator's motor 5 is FL calf: the same joint on the wire.
    assert!((emu.motor_positions()[5] - target[calf]).abs() < 0.01);
    let s = robot.stats();
    // Every tick either got its state or counted a miss (a loaded machine misses some).
    assert!(
        s.received + s.missed == s.sent && s.received >= 400 && s.refused == 0,
        "{s:?}"
    );
    assert_eq!(emu.stats().refused, 0);
    // 500 ticks at 500 Hz take about a second.
    assert!(
        (0.9..3.0).contains(&robot.read().time),
        "{}",
        robot.read().time
    );
}

#[test]
fn the_link_survives_20_percent_loss_and_4_ms_latency() {
    let (emu, mut robot) = link(EmulatorConfig {
        loss: 0.2,
        latency_s: 0.004,
        ..EmulatorConfig::default()
    });
    let cmd = hold(&standing(), 60.0);
    for _ in 0..500 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let s = robot.stats();
    let dropped = emu.stats().dropped as f64 / emu.stats().commands as f64;
    assert!((0.15..0.25).contains(&dropped), "{dropped}");
    assert!(s.missed > 50, "{s:?}");
    assert!(robot.state_age().unwrap() < 0.2);
}

#[test]
fn a_dead_link_is_an_error_not_silence() {
    let (emu, mut robot) = link(EmulatorConfig::default());
    let cmd = hold(&standing(), 60.0);
    for _ in 0..20 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    drop(emu);
    let err = (0..1000)
        .find_map(|_| robot.step().err())
        .expect("the backend notices the silence");
    assert!(err.to_string().contains("no state from the robot"), "{err}");
}

#[test]
fn the_safety_layer_stands_up_and_trips_to_damping() {
    let model = assets::locoman();
    let (emu, robot) = link(EmulatorConfig::default());
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    safe.preflight(5).unwrap();
    // Lying → standing in 1 s.
    let target = standing();
    safe.stand_up(&target, 1.0).unwrap();
    let q = emu.motor_positions();
    assert!(
        (q[2] - (-1.8)).abs() < 0.02 && (q[1] - 0.9).abs() < 0.02,
        "{q:?}"
    );
    assert!((LYING_Q[2] - q[2]).abs() > 0.5, "it did move from lying");
    // A target beyond the joint limit is clamped inside it.
    let mut wild = hold(&target, 60.0);
    let calf = model
        .actuated_joints()
        .position(|j| j.name == "1_FR_calf_joint")
        .unwrap();
    wild.joints[calf].q_des = 5.0;
    for _ in 0..300 {
        safe.write(&wild).unwrap();
        safe.step().unwrap();
    }
    assert!(
        emu.motor_positions()[2] < -0.88 + 1e-3,
        "{:?}",
        emu.motor_positions()
    );
    // E-stop from another thread: damping on the next tick.
    let flag = safe.estop_flag();
    std::thread::spawn(move || flag.store(true, Ordering::SeqCst))
        .join()
        .unwrap();
    safe.write(&hold(&target, 60.0)).unwrap();
    safe.step().unwrap();
    assert_eq!(safe.tripped(), Some(&Trip::Estop));
    // In damping, commands are not passed on: the legs sag under no target.
    let before = emu.motor_positions();
    for _ in 0..50 {
        safe.write(&hold(&target, 60.0)).unwrap();
        safe.step().unwrap();
    }
    let after = emu.motor_positions();
    assert!(
        before.iter().zip(&after).all(|(a, b)| (a - b).abs() < 0.05),
        "no drive: {after:?}"
    );
    assert!(matches!(safe.preflight(3), Err(PreflightError::Tripped(_))));
    // Damped arm joints hold where they are instead of going to the damping command's zero.
    let j1 = model
        .actuated_joints()
        .position(|j| j.name == "1_FR_joint_1")
        .unwrap();
    assert!(
        (safe.read().q[j1] - target[j1]).abs() < 1e-9,
        "{}",
        safe.read().q[j1]
    );
    safe.reset();
    // A controller that stops writing trips the deadline.
    for _ in 0..4 {
        safe.step().unwrap();
    }
    assert!(
        matches!(safe.tripped(), Some(Trip::Deadline { .. })),
        "{:?}",
        safe.tripped()
    );
}

#[test]
fn preflight_refuses_implausible_sensors() {
    let model = assets::locoman();
    // Joints far outside their limits: a mapping or encoder fault.
    let mut wrong = LYING_Q;
    wrong[2] = 2.0;
    let (_emu, robot) = link(EmulatorConfig {
        initial_q: wrong,
        ..EmulatorConfig::default()
    });
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    let err = safe.preflight(5).unwrap_err();
    assert!(
        matches!(err, PreflightError::JointOutOfRange { .. }),
        "{err}"
    );
    // No robot at all: refused.
    let robot = Go1Robot::connect(
        &model,
        Go1Config {
            robot: SocketAddr::from(([127, 0, 0, 1], 9)),
            local: SocketAddr::from(([127, 0, 0, 1], 0)),
            ..Go1Config::default()
        },
    )
    .unwrap();
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    assert!(matches!(
        safe.preflight(40),
        Err(PreflightError::Backend(_))
    ));
}

#[test]
fn a_stand_up_the_robot_does_not_follow_stops_to_damping_naming_the_worst_joint() {
    // The firmware expects the encrypted CRC, we send the plain one: states arrive (pre-flight
    // passes), joints do not follow.
    let model = assets::locoman();
    let (emu, robot) = link_with(
        EmulatorConfig {
            crc: CrcMode::Encrypted,
            ..EmulatorConfig::default()
        },
        CrcMode::Plain,
    );
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    safe.preflight(5).unwrap();
    let err = safe.stand_up(&standing(), 0.5).unwrap_err();
    match &err {
        Trip::StandUpMissed { joint, error, .. } => {
            assert!(joint.ends_with("calf_joint") && *error > 0.5, "{err}")
        }
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("CRC"), "{err}");
    assert_eq!(safe.tripped(), Some(&err));
    assert!(emu.stats().refused > 100 && emu.stats().commands == 0);
    // With the CRC the firmware expects, the same stand-up succeeds.
    let (emu, robot) = link_with(
        EmulatorConfig {
            crc: CrcMode::Encrypted,
            ..EmulatorConfig::default()
        },
        CrcMode::Encrypted,
    );
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    safe.preflight(5).unwrap();
    safe.stand_up(&standing(), 0.5).unwrap();
    assert_eq!(emu.stats().refused, 0);
}

#[test]
fn state_packets_from_another_sender_are_ignored() {
    use locoman_real::go1::codec::LowState;
    let (emu, mut robot) = link(EmulatorConfig::default());
    let target = standing();
    let cmd = hold(&target, 60.0);
    robot.write(&cmd).unwrap();
    robot.step().unwrap();
    let ours = robot.local_addr().unwrap();
    let intruder = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut fake = LowState {
        quaternion_wxyz: [0.0, 1.0, 0.0, 0.0], // upside down
        ..LowState::default()
    };
    fake.motors[2].q = 1.0;
    for _ in 0..200 {
        intruder.send_to(&fake.encode(), ours).unwrap();
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let s = robot.stats();
    assert!(s.foreign >= 100, "{s:?}");
    // The readings are the emulator's, never the intruder's.
    let w = robot.read().imu.orientation_xyzw[3];
    assert!((w - 1.0).abs() < 1e-6, "{:?}", robot.read().imu);
    assert!(emu.stats().commands >= 200);
}
