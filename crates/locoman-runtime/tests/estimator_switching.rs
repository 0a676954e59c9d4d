//! The mission loop's estimator switching: the kinematics-based estimator drives the controller
//! in the single-arm modes and the Kalman filter elsewhere, without jumps, and the gripper
//! tracks its target to a millimetre on the estimate with Go1-like sensor noise.

use locoman_commander::{Directive, FsmState, Mode, Side};
use locoman_estimation::ActiveEstimator;
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::testkit::MissionRig;

#[test]
fn single_arm_modes_run_on_the_kinematic_estimate_and_track_within_a_millimetre() {
    let mut rig = MissionRig::new(
        "flat",
        r#"
[[step]]
at = 0.5
request = "single_gripper_right"
[[step]]
at = 4.5
manipulation = { x = 0.03, z = 0.03, yaw = 0.2 }
[[step]]
at = 9.0
request = "stance"
"#,
    );
    let dt = rig.robot.control_dt();
    let (mut sum, mut n) = (0.0, 0usize);
    let (mut on_ke_in_mode, mut on_ke_outside) = (0usize, 0usize);
    let mut previous: Option<Vec<f64>> = None;
    let mut worst_jump: f64 = 0.0;
    for k in 0..(16.0 / dt) as usize {
        let time = k as f64 * dt;
        let record = rig.tick().clone();
        let (robot, runtime) = (&rig.robot, &rig.runtime);
        let in_mode = runtime.commander().state() == FsmState::In(Mode::SingleGripper(Side::Right));
        if matches!(record.estimator, Some(ActiveEstimator::Kinematic { .. })) {
            if in_mode {
                on_ke_in_mode += 1;
            } else {
                on_ke_outside += 1;
            }
        }
        // The estimate the controller runs on never jumps (switches included).
        if let Some(q) = record.estimate() {
            if let Some(p) = &previous {
                let d =
                    ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
                worst_jump = worst_jump.max(d);
            }
            previous = Some(q.to_vec());
        }
        // Gripper error over the last two seconds of the hold, the target carried from the
        // controller's world into the true one by the base offset.
        let t = time - 0.5;
        if in_mode && (7.0..9.0).contains(&t) {
            let target = record
                .directive
                .as_ref()
                .and_then(Directive::whole_body)
                .unwrap()
                .gripper_positions[0]
                .unwrap()
                .position;
            let e = record.estimate().unwrap();
            let g = robot.ground_truth();
            let (r_est, p_est) = (
                quat_xyzw_to_matrix(e[3], e[4], e[5], e[6]),
                Vec3::new(e[0], e[1], e[2]),
            );
            let (r_true, p_true) = (
                quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]),
                Vec3::new(g.q[0], g.q[1], g.q[2]),
            );
            let target_true = p_true + r_true * (r_est.transpose() * (target - p_est));
            let real = robot
                .gripper_pose(locoman_model::Side::Right)
                .unwrap()
                .translation;
            sum += (real - target_true).norm();
            n += 1;
        }
        assert!(
            !robot.ground_truth().body_contact,
            "torso contact at {time}"
        );
    }
    assert_eq!(rig.runtime.refused(), 0);
    assert!(
        on_ke_in_mode > 1000,
        "{on_ke_in_mode} ticks on the kinematic estimate"
    );
    assert_eq!(on_ke_outside, 0, "the kinematic estimate outlived the mode");
    assert_eq!(rig.runtime.commander().state(), FsmState::In(Mode::Stance));
    let mae = sum / n as f64;
    println!(
        "gripper MAE on the kinematic estimate {:.3} mm; largest estimate step {:.2} mm",
        mae * 1e3,
        worst_jump * 1e3
    );
    assert!(mae <= 0.001, "{mae}");
    assert!(worst_jump < 0.003, "{worst_jump}");
}
