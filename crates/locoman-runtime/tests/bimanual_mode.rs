//! The bimanual mode end to end through the runtime, on the estimators with
//! Go1-like sensor noise: stance → stand-up onto the rear legs → 10 s seated with both
//! grippers tracking 6D offset targets and the jaws opening → sit-down → stance → a trot.
//! The trunk never touches anything, and the robot ends on four feet at the stance height.

use locoman_commander::{Directive, FsmState, Mode};
use locoman_estimation::ActiveEstimator;
use locoman_model::spatial::{log_so3, quat_xyzw_to_matrix, tilt, Mat3, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::testkit::MissionRig;

fn pose_of(q: &[f64]) -> (Vec3, Mat3) {
    (
        Vec3::new(q[0], q[1], q[2]),
        quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
    )
}

#[test]
fn stands_up_tracks_both_grippers_seated_for_10_s_and_sits_back_down() {
    let mut rig = MissionRig::new(
        "flat",
        r#"
[[step]]
at = 0.5
request = "bimanual"
[[step]]
at = 6.0
bimanual = { right = { y = -0.03, z = 0.06, roll = -0.2 }, left = { y = 0.03, z = 0.06, roll = 0.2 } }
[[step]]
at = 8.0
jaws = [0.6, 0.6]
[[step]]
at = 10.0
bimanual = { right = { x = 0.03, z = 0.02, pitch = 0.2 }, left = { x = 0.03, z = 0.02, yaw = -0.2 } }
[[step]]
at = 16.0
request = "stance"
[[step]]
at = 22.0
request = "locomotion"
[[step]]
at = 22.5
velocity = { vx = 0.15 }
[[step]]
at = 25.0
velocity = { vx = 0.0 }
[[step]]
at = 26.0
request = "stance"
"#,
    );
    let dt = rig.robot.control_dt();
    let eefs = locoman_model::Side::BOTH;
    let (mut sum_p, mut sum_r, mut n) = (0.0, 0.0, 0usize);
    let mut worst_p: f64 = 0.0;
    let mut seated_for = 0.0;
    let mut seat_tilt = (f64::INFINITY, 0.0f64);
    // Estimator world → ground-truth world, fixed on arrival in the seat.
    let mut est_to_truth: Option<(Vec3, Mat3)> = None;
    let mut seated_since: Option<f64> = None;
    // The grippers' true positions on arrival and their largest displacement since.
    let mut arrival: Option<[Vec3; 2]> = None;
    let mut moved = [0.0f64; 2];
    for k in 0..(30.0 / dt) as usize {
        let time = k as f64 * dt;
        let record = rig.tick().clone();
        let (robot, runtime) = (&rig.robot, &rig.runtime);
        let g = robot.ground_truth();
        assert!(
            !g.touching("trunk"),
            "the trunk touched something at {time:.2} s"
        );
        if runtime.commander().state() != FsmState::In(Mode::Bimanual) {
            continue;
        }
        assert!(
            matches!(record.estimator, Some(ActiveEstimator::Seated)) || seated_since.is_none()
        );
        let since = *seated_since.get_or_insert(time);
        seated_for += dt;
        let (pt, rt) = pose_of(&g.q);
        let t = tilt(&rt);
        seat_tilt = (seat_tilt.0.min(t), seat_tilt.1.max(t));
        let (pe, re) = pose_of(record.estimate().unwrap());
        let (dp, dr) = *est_to_truth
            .get_or_insert_with(|| (pt - rt * re.transpose() * pe, rt * re.transpose()));
        if time - since < 1.0 {
            continue;
        }
        let Some(Directive::Seated(s)) = record.directive.as_ref() else {
            panic!("seated without seated targets at {time:.2} s")
        };
        let now = eefs.map(|e| robot.gripper_pose(e).unwrap().translation);
        let home = *arrival.get_or_insert(now);
        for k in 0..2 {
            moved[k] = moved[k].max((now[k] - home[k]).norm());
        }
        for (target, eef) in s.grippers.iter().zip(eefs) {
            let p = robot.gripper_pose(eef).unwrap();
            let want_p = dp + dr * target.position.position;
            let want_r = dr * target.orientation.rotation;
            let e = (p.translation - want_p).norm();
            worst_p = worst_p.max(e);
            sum_p += e;
            sum_r += log_so3(&(want_r * p.rotation.transpose())).norm();
            n += 1;
        }
    }
    let (mae_p, mae_r) = (sum_p / n as f64, sum_r / n as f64);
    println!(
        "bimanual: seated {seated_for:.1} s, tilt {:.3}..{:.3} rad; grippers MAE {:.2} mm / {:.4} rad (worst {:.2} mm) against ground truth; refused ticks {}",
        seat_tilt.0,
        seat_tilt.1,
        mae_p * 1e3,
        mae_r,
        worst_p * 1e3,
        rig.runtime.refused()
    );
    assert!(seated_for >= 10.0, "seated {seated_for} s");
    // The offsets moved both grippers by 6.7 cm at most (from 1 s after arrival).
    assert!(
        moved.iter().all(|m| (0.055..0.075).contains(m)),
        "moved {moved:?}"
    );
    assert!(
        seat_tilt.0 > 1.55 && seat_tilt.1 < 1.95,
        "seat tilt {seat_tilt:?}"
    );
    assert!(mae_p < 0.003 && mae_r < 0.01, "{mae_p} m, {mae_r} rad");
    assert_eq!(rig.runtime.refused(), 0);
    // Back on four feet, level, at the stance height, after the trot.
    assert_eq!(rig.runtime.commander().state(), FsmState::In(Mode::Stance));
    let g = rig.robot.ground_truth();
    let (p, r) = pose_of(&g.q);
    assert!(tilt(&r) < 0.05, "tilt {}", tilt(&r));
    assert!((0.25..0.31).contains(&p.z), "height {}", p.z);
    assert!(
        g.foot_forces.iter().all(|f| *f > 10.0),
        "{:?}",
        g.foot_forces
    );
}
