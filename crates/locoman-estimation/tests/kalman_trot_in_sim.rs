//! The Kalman filter during a 10 s trot (issue #6's numbers), first watching a controller on
//! ground truth, then with the controller running on the filter's own estimate, through the
//! runtime's test rig.

use locoman_commander::planners::{GaitParams, RaibertParams};
use locoman_commander::{Directive, LocomotionCommander, VelocityCommand};
use locoman_control::joint_pd::GainSet;
use locoman_control::wbic::{OrientationTarget, WbcConfig, WholeBodyController};
use locoman_estimation::{ImuLegReadings, KalmanConfig, KalmanEstimator};
use locoman_model::spatial::{log_so3, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::testkit::{go1_noise, Rig};
use locoman_sim::Scene;

const FOLDED: [[f64; 3]; 2] = locoman_model::assets::ARM_RESET_Q;

/// 10 s of trotting at 0.15 / 0.05 m/s; the controller uses the filter's estimate when
/// `on_estimate`. Returns (velocity RMSE, worst height error, worst orientation error, mean
/// true velocity).
fn run(on_estimate: bool) -> (f64, f64, f64, Vec3) {
    let mut scene = Scene::default();
    scene.sim.noise = go1_noise(12);
    let mut rig = Rig::on_ground_truth(&scene);
    // The locomotion commander on its own, with the locomotion gains.
    rig.script.gains = Some(GainSet::Locomotion);
    let (model, robot) = (rig.model.clone(), &rig.robot);
    let mut kf = KalmanEstimator::new(&model, KalmanConfig::default()).unwrap();
    kf.reset(&ImuLegReadings::from(robot.read())).unwrap();
    let q0 = robot.ground_truth().q.clone();
    let yaw0 = rpy_to_matrix(
        0.0,
        0.0,
        matrix_to_rpy(&quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6])).z,
    );
    let origin = Vec3::new(q0[0], q0[1], 0.0);
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut commander =
        LocomotionCommander::new(&model, GaitParams::default(), RaibertParams::default()).unwrap();
    let dt = robot.control_dt();
    let (mut sq_v, mut worst_h, mut worst_r, mut n) = (0.0, 0.0f64, 0.0f64, 0usize);
    let p_start = Vec3::new(q0[0], q0[1], 0.0);
    for k in 0..(10.0 / dt) as usize {
        let t = k as f64 * dt;
        let ramp = (t / 1.0).clamp(0.0, 1.0);
        let truth = rig.robot.ground_truth().clone();
        let (q, v) = if on_estimate {
            (kf.q.clone(), kf.v.clone())
        } else {
            (truth.q.clone(), truth.v.clone())
        };
        let arms = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Right, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Left, FOLDED[1])
                    .unwrap(),
            ),
        ];
        let cmd = commander.command(
            &q,
            &v,
            dt,
            VelocityCommand {
                vx: 0.15 * ramp,
                vy: 0.05 * ramp,
                yaw_rate: 0.0,
            },
            arms,
        );
        rig.script.state = on_estimate.then(|| (q.clone(), v.clone()));
        rig.script.next = Some(Directive::WholeBody(cmd));
        rig.tick();
        let robot = &rig.robot;
        kf.update(&ImuLegReadings::from(robot.read()), dt).unwrap();
        let g = robot.ground_truth();
        assert!(g.q[2] > 0.2 && !g.body_contact, "fell at t = {t}");
        if t < 0.5 {
            continue;
        }
        let p = yaw0.transpose() * (Vec3::new(g.q[0], g.q[1], g.q[2]) - origin);
        let r = yaw0.transpose() * quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        let re = quat_xyzw_to_matrix(kf.q[3], kf.q[4], kf.q[5], kf.q[6]);
        worst_h = worst_h.max((kf.q[2] - p.z).abs());
        worst_r = worst_r.max(log_so3(&(re * r.transpose())).norm());
        sq_v += (0..3).map(|a| (kf.v[a] - g.v[a]).powi(2)).sum::<f64>() / 3.0;
        n += 1;
    }
    let g = rig.robot.ground_truth();
    let mean_v = (Vec3::new(g.q[0], g.q[1], 0.0) - p_start) / 10.0;
    ((sq_v / n as f64).sqrt(), worst_h, worst_r, mean_v)
}

#[test]
fn kalman_filter_during_a_ten_second_trot() {
    let (rmse_v, worst_h, worst_r, _) = run(false);
    println!("KF during a 10 s trot: velocity RMSE {rmse_v:.4} m/s, height ≤ {:.1} mm, orientation ≤ {worst_r:.4} rad", worst_h * 1e3);
    assert!(rmse_v <= 0.05 && worst_h <= 0.01 && worst_r <= 0.02);
}

#[test]
fn trotting_on_the_kalman_estimate() {
    let (rmse_v, worst_h, worst_r, mean_v) = run(true);
    println!(
        "trot on the KF estimate: velocity RMSE {rmse_v:.4} m/s, height ≤ {:.1} mm, orientation ≤ {worst_r:.4} rad, true mean velocity ({:.3}, {:.3}) m/s",
        worst_h * 1e3,
        mean_v.x,
        mean_v.y
    );
    assert!(rmse_v <= 0.05 && worst_h <= 0.01 && worst_r <= 0.02);
    let err = ((mean_v.x - 0.15).powi(2) + (mean_v.y - 0.05).powi(2)).sqrt()
        / (0.15f64.powi(2) + 0.05f64.powi(2)).sqrt();
    assert!(err <= 0.3, "velocity error {err} (includes the 1 s ramp)");
}
