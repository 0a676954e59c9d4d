//! The Kalman-filter estimator against MuJoCo's ground truth: four-foot stance with the torso
//! moving, then a front foot lifted and moved (contact weighting), with IMU noise and bias; the
//! controller on ground truth through the runtime's test rig.

use locoman_commander::Directive;
use locoman_control::wbic::{
    OrientationTarget, PointTarget, PoseTarget, WbcCommand, WbcConfig, WholeBodyController,
};
use locoman_estimation::{ImuLegReadings, KalmanConfig, KalmanEstimator};
use locoman_model::spatial::{
    exp_so3, log_so3, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Vec3,
};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::testkit::{go1_noise, Rig};
use locoman_sim::Scene;

const FOLDED: [[f64; 3]; 2] = locoman_model::assets::ARM_RESET_Q;

fn smooth(t: f64, d: f64) -> (f64, f64, f64) {
    let x = (t / d).clamp(0.0, 1.0);
    let inside = (0.0..=d).contains(&t);
    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    let ds = if inside {
        30.0 * x * x * (1.0 - x) * (1.0 - x) / d
    } else {
        0.0
    };
    let dds = if inside {
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (d * d)
    } else {
        0.0
    };
    (s, ds, dds)
}

#[test]
fn kalman_filter_tracks_ground_truth_in_stance_and_with_a_lifted_foot() {
    let mut scene = Scene::default();
    scene.sim.noise = go1_noise(4);
    let mut rig = Rig::on_ground_truth(&scene);
    let (model, robot) = (rig.model.clone(), &rig.robot);
    let mut kf = KalmanEstimator::new(&model, KalmanConfig::default()).unwrap();
    let s = robot.read().clone();
    kf.reset(&ImuLegReadings::from(&s)).unwrap();
    // Ground truth in the filter's zero-yaw world.
    let q0 = robot.ground_truth().q.clone();
    let yaw0 = rpy_to_matrix(
        0.0,
        0.0,
        matrix_to_rpy(&quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6])).z,
    );
    let origin = Vec3::new(q0[0], q0[1], 0.0);
    let to_kf = |q: &[f64]| {
        (
            yaw0.transpose() * (Vec3::new(q[0], q[1], q[2]) - origin),
            yaw0.transpose() * quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
        )
    };

    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let dt = robot.control_dt();
    let (p0, r0) = (
        Vec3::new(q0[0], q0[1], q0[2]),
        quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6]),
    );
    let shifted = p0 + Vec3::new(-0.04, 0.05, 0.0);
    let (mut worst_p, mut worst_h, mut worst_r, mut sq_v, mut n) =
        (0.0f64, 0.0f64, 0.0f64, 0.0, 0usize);
    let foot0 = robot
        .foot_pose(locoman_model::Leg::FrontRight)
        .unwrap()
        .translation;
    let total = (10.0 / dt) as usize;
    for k in 0..total {
        let t = k as f64 * dt;
        let truth = rig.robot.ground_truth().clone();
        let arms = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(
                    &truth.q,
                    locoman_model::Side::Right,
                    FOLDED[0],
                )
                .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&truth.q, locoman_model::Side::Left, FOLDED[1])
                    .unwrap(),
            ),
        ];
        // 0–4 s: torso sways on four feet; 4–6.5 s: shift over three feet; 6.5–10 s: FR foot up
        // 6 cm and along a 3 cm circle.
        let cmd = if t < 4.0 {
            let w = std::f64::consts::TAU / 2.0;
            let (sn, cs) = (w * t).sin_cos();
            let ap = Vec3::new(0.03, 0.02, 0.02);
            let ar = Vec3::new(0.05, 0.08, 0.1);
            WbcCommand::stance(
                &PoseTarget {
                    position: PointTarget {
                        position: p0 + ap * sn,
                        velocity: ap * (w * cs),
                        acceleration: ap * (-w * w * sn),
                    },
                    orientation: OrientationTarget {
                        rotation: exp_so3(&(ar * sn)) * r0,
                        angular_velocity: ar * (w * cs),
                        angular_acceleration: ar * (-w * w * sn),
                    },
                },
                arms,
            )
        } else if t < 6.5 {
            let (s, ds, dds) = smooth(t - 4.0, 2.0);
            let d = shifted - p0;
            WbcCommand::stance(
                &PoseTarget {
                    position: PointTarget {
                        position: p0 + d * s,
                        velocity: d * ds,
                        acceleration: d * dds,
                    },
                    orientation: OrientationTarget::hold(r0),
                },
                arms,
            )
        } else {
            let tl = t - 6.5;
            let (s, ds, dds) = smooth(tl, 1.0);
            let lift = Vec3::new(0.0, 0.0, 0.06);
            let w = std::f64::consts::TAU / 2.5;
            let (sn, cs) = (w * tl).sin_cos();
            let circle = Vec3::new(0.03 * sn, 0.0, 0.03 * (1.0 - cs));
            let foot = PointTarget {
                position: foot0 + lift * s + circle,
                velocity: lift * ds + Vec3::new(0.03 * w * cs, 0.0, 0.03 * w * sn),
                acceleration: lift * dds + Vec3::new(-0.03 * w * w * sn, 0.0, 0.03 * w * w * cs),
            };
            WbcCommand::single_foot(
                &PoseTarget {
                    position: PointTarget::hold(shifted),
                    orientation: OrientationTarget::hold(r0),
                },
                locoman_model::Side::Right,
                foot,
                arms,
            )
        };
        rig.script.next = Some(Directive::WholeBody(cmd));
        rig.tick();
        let robot = &rig.robot;
        let s = robot.read().clone();
        kf.update(&ImuLegReadings::from(&s), dt).unwrap();
        if t < 0.5 {
            continue; // let the filter settle
        }
        let gt = robot.ground_truth();
        let (p, r) = to_kf(&gt.q);
        let pe = Vec3::new(kf.q[0], kf.q[1], kf.q[2]);
        let re = quat_xyzw_to_matrix(kf.q[3], kf.q[4], kf.q[5], kf.q[6]);
        worst_p = worst_p.max((pe - p).norm());
        worst_h = worst_h.max((pe.z - p.z).abs());
        worst_r = worst_r.max(log_so3(&(re * r.transpose())).norm());
        sq_v += (0..3).map(|a| (kf.v[a] - gt.v[a]).powi(2)).sum::<f64>() / 3.0;
        n += 1;
    }
    let rmse_v = (sq_v / n as f64).sqrt();
    println!(
        "Kalman filter vs ground truth (noisy IMU and encoders): position ≤ {:.1} mm, height ≤ {:.1} mm, orientation ≤ {:.4} rad, velocity RMSE {:.4} m/s",
        worst_p * 1e3,
        worst_h * 1e3,
        worst_r,
        rmse_v
    );
    assert!(rmse_v <= 0.05, "velocity RMSE {rmse_v}");
    assert!(worst_h <= 0.01, "height error {worst_h}");
    assert!(worst_r <= 0.02, "orientation error {worst_r}");
    assert!(worst_p <= 0.02, "position error {worst_p}");
}
