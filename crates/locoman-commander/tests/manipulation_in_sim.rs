//! The single-foot and single-gripper modes in MuJoCo through the commander (ground-truth
//! state): enter from stance with the switch tables, move the foot / gripper by an offset, go
//! back to stance — no fall, no torso contact, the targets reached, four feet down at the end.

use locoman_commander::planners::PoseSpline;
use locoman_commander::Side;
use locoman_commander::{FsmState, Mode, TorsoOffset};
use locoman_model::spatial::{log_so3, quat_xyzw_to_matrix, rpy_to_matrix, Mat3, Vec3};
use locoman_robot::GroundTruthSource;
use locoman_runtime::testkit::Rig;
use locoman_sim::{Scene, SimRobot};

/// What a run saw.
struct Run {
    /// When the mode was entered and left (s).
    entered: Option<f64>,
    left: Option<f64>,
    /// Largest tilt (rad) and lowest base height (m) over the run.
    worst_tilt: f64,
    lowest: f64,
    /// Mean position / orientation error of the manipulated frame over the last second before
    /// the stance request (m, rad).
    error: (f64, f64),
    final_forces: [f64; 4],
    final_height: f64,
}

/// True world pose of the gripper or foot that `mode` manipulates.
fn manipulated_pose(robot: &SimRobot, mode: Mode) -> locoman_model::spatial::Se3 {
    match mode {
        Mode::SingleGripper(side) => robot.gripper_pose(side),
        Mode::SingleFoot(side) => robot.foot_pose(side.front_leg()),
        other => panic!("{other} manipulates nothing"),
    }
    .expect("the robot has the limb")
}

/// What the manipulated frame is asked to do once the mode is entered.
#[derive(Clone, Copy)]
enum Target {
    /// Go to the entry pose plus this offset and hold it for 3 s.
    Offset(TorsoOffset),
    /// Follow an 8 s cubic B-spline through four intermediate poses and back (paper Table IV).
    Path,
}

/// The intermediate poses of the B-spline task: offsets (m) and rpy turns (rad) from the entry pose.
const PATH_POSES: [([f64; 3], [f64; 3]); 4] = [
    ([0.02, 0.0, 0.02], [0.1, 0.0, 0.0]),
    ([0.0, -0.02, 0.03], [0.0, 0.15, 0.0]),
    ([-0.02, 0.0, 0.01], [0.0, 0.0, -0.15]),
    ([0.01, 0.02, 0.0], [-0.1, 0.0, 0.1]),
];

/// Stance for 0.5 s, request `mode`, once in it follow `target`, then request stance and run
/// until `duration`. The manipulated frame is the mode's gripper or foot. Tracking errors are averaged over the
/// last second of the hold (offset) or the whole path.
fn run(mode: Mode, target: Target, duration: f64) -> Run {
    run_on(mode, target, duration, false)
}

/// As [`run`]; with `estimated`, the commander and the controller run on the Kalman-filter
/// estimate from the `flat` scene's noisy sensors (Go1-like), and errors are still measured
/// against ground truth.
fn run_on(mode: Mode, target: Target, duration: f64, estimated: bool) -> Run {
    let scene = if estimated {
        Scene::builtin("flat").unwrap()
    } else {
        Scene::default()
    };
    let mut rig = if estimated {
        Rig::on_kalman_filter(&scene)
    } else {
        Rig::on_ground_truth(&scene)
    };
    let h0 = rig.robot.ground_truth().q[2];
    let dt = rig.dt();
    let mut r = Run {
        entered: None,
        left: None,
        worst_tilt: 0.0,
        lowest: f64::INFINITY,
        error: (0.0, 0.0),
        final_forces: [0.0; 4],
        final_height: 0.0,
    };
    let mut home: Option<(Vec3, Mat3)> = None;
    let mut path: Option<PoseSpline> = None;
    let (hold_s, measure_from) = match target {
        Target::Offset(_) => (3.0, 2.0),
        Target::Path => (8.5, 0.0),
    };
    let offset = match target {
        Target::Offset(o) => o,
        Target::Path => TorsoOffset::default(),
    };
    let (mut sum, mut count) = ((0.0, 0.0), 0usize);
    let mut stance_requested = false;
    for k in 0..(duration / dt) as usize {
        let t = k as f64 * dt;
        let (commander, robot) = (rig.runtime.commander_mut(), &rig.robot);
        if k == (0.5 / dt) as usize {
            commander.request(mode).unwrap();
            assert!(commander.request(Mode::Locomotion).is_err());
        }
        if r.entered.is_none()
            && !matches!(
                commander.state(),
                FsmState::In(Mode::Stance) | FsmState::Switching { .. }
            )
        {
            r.entered = Some(t);
            let p = manipulated_pose(robot, mode);
            home = Some((p.translation, p.rotation));
            match target {
                Target::Offset(o) => {
                    commander.set_manipulation_offset(o).unwrap();
                }
                Target::Path => {
                    let mut poses = vec![(p.translation, p.rotation)];
                    for (dp, rpy) in PATH_POSES {
                        poses.push((
                            p.translation + Vec3::from(dp),
                            rpy_to_matrix(rpy[0], rpy[1], rpy[2]) * p.rotation,
                        ));
                    }
                    poses.push((p.translation, p.rotation));
                    let times = [0.0, 1.6, 3.2, 4.8, 6.4, 8.0];
                    let spline = PoseSpline::new(&times, &poses).unwrap();
                    path = Some(spline.clone());
                    commander.set_manipulation_path(Some(spline));
                }
            }
        }
        if let (Some(te), Some((p0, r0))) = (r.entered, home) {
            if !stance_requested && t >= te + measure_from && t < te + hold_s {
                let p = manipulated_pose(robot, mode);
                let (want_p, want_r) = match &path {
                    // The commander sampled the path at the start of this tick, one tick ahead
                    // of the pose measured after the step.
                    Some(s) => {
                        let x = s.sample(t - te + dt);
                        (x.position.position, x.orientation.rotation)
                    }
                    None => (
                        p0 + Vec3::new(offset.x, offset.y, offset.z),
                        rpy_to_matrix(offset.roll, offset.pitch, offset.yaw) * r0,
                    ),
                };
                sum.0 += (p.translation - want_p).norm();
                sum.1 += log_so3(&(want_r * p.rotation.transpose())).norm();
                count += 1;
            }
            if !stance_requested && t >= te + hold_s {
                commander.request(Mode::Stance).unwrap();
                stance_requested = true;
            }
        }
        if stance_requested && r.left.is_none() && commander.state() == FsmState::In(Mode::Stance) {
            r.left = Some(t);
        }
        rig.tick();
        let g = rig.robot.ground_truth();
        let rot = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        r.worst_tilt = r.worst_tilt.max(locoman_model::spatial::tilt(&rot));
        r.lowest = r.lowest.min(g.q[2]);
        assert!(!g.body_contact, "torso contact at t = {t}");
    }
    let g = rig.robot.ground_truth();
    r.error = (sum.0 / count.max(1) as f64, sum.1 / count.max(1) as f64);
    r.final_forces = g.foot_forces;
    r.final_height = g.q[2] - h0;
    r
}

fn check(name: &str, r: &Run, hold_s: f64, enter_s: f64, leave_s: f64, max_error: (f64, f64)) {
    let entered = r.entered.expect("entered the mode");
    let left = r.left.expect("back in stance");
    let back_after = left - (entered + hold_s);
    println!(
        "{name}: entered {:.2} s after the request, back in stance {back_after:.2} s after it; \
         tracking {:.2} mm{}; worst tilt {:.3} rad, lowest base {:.3} m, \
         final height change {:+.1} mm, foot forces {:?}",
        entered - 0.5,
        r.error.0 * 1e3,
        if max_error.1.is_finite() {
            format!(" / {:.4} rad", r.error.1)
        } else {
            String::new()
        },
        r.worst_tilt,
        r.lowest,
        r.final_height * 1e3,
        r.final_forces.map(|f| f.round())
    );
    assert!(
        (entered - 0.5 - enter_s).abs() < 0.05,
        "entry took the table's time"
    );
    assert!(
        (back_after - leave_s).abs() < 0.05,
        "exit took the table's time"
    );
    assert!(
        r.error.0 <= max_error.0 && r.error.1 <= max_error.1,
        "tracked the offset"
    );
    assert!(r.worst_tilt < 0.15 && r.lowest > 0.2, "did not fall");
    assert!(r.final_forces.iter().all(|f| *f > 5.0), "four feet down");
    assert!(r.final_height.abs() < 0.01, "back at the stance height");
}

#[test]
fn single_gripper_enters_moves_the_gripper_in_6d_and_returns_to_stance_on_both_sides() {
    for (mode, y, name) in [
        (
            Mode::SingleGripper(Side::Right),
            -0.02,
            "single gripper (right)",
        ),
        (
            Mode::SingleGripper(Side::Left),
            0.02,
            "single gripper (left)",
        ),
    ] {
        let offset = TorsoOffset {
            x: 0.03,
            y,
            z: 0.03,
            roll: 0.0,
            pitch: 0.0,
            yaw: 0.2 * y.signum(),
        };
        let r = run(mode, Target::Offset(offset), 13.0);
        check(name, &r, 3.0, 3.2, 4.8, (0.002, 0.01));
    }
}

#[test]
fn single_foot_enters_moves_the_foot_and_returns_to_stance_on_both_sides() {
    for (mode, y, name) in [
        (Mode::SingleFoot(Side::Right), -0.02, "single foot (right)"),
        (Mode::SingleFoot(Side::Left), 0.02, "single foot (left)"),
    ] {
        let offset = TorsoOffset {
            x: 0.04,
            y,
            z: 0.03,
            ..TorsoOffset::default()
        };
        let r = run(mode, Target::Offset(offset), 10.0);
        check(name, &r, 3.0, 2.2, 2.9, (0.001, f64::INFINITY));
    }
}

#[test]
fn single_gripper_follows_an_8_s_cubic_b_spline_through_four_poses() {
    let r = run(Mode::SingleGripper(Side::Right), Target::Path, 18.5);
    // Paper Table IV (real robot, with torso movement): 1.89 mm and 0.047 rad.
    check(
        "B-spline path (right gripper)",
        &r,
        8.5,
        3.2,
        4.8,
        (0.002, 0.02),
    );
}

#[test]
fn single_gripper_on_the_kalman_filter_estimate_with_noisy_sensors() {
    let offset = TorsoOffset {
        x: 0.03,
        y: -0.02,
        z: 0.03,
        roll: 0.0,
        pitch: 0.0,
        yaw: 0.2,
    };
    let r = run_on(
        Mode::SingleGripper(Side::Right),
        Target::Offset(offset),
        13.0,
        true,
    );
    check(
        "single gripper (right) on the KF estimate",
        &r,
        3.0,
        3.2,
        4.8,
        (0.005, 0.02),
    );
}
