//! The kinematic estimator against MuJoCo's ground truth while the WBIC moves the torso on four
//! feet, then with the controller closing its loop on the estimate (and noisy encoders), through
//! the runtime's test rig.

use locoman_commander::Directive;
use locoman_control::wbic::{
    OrientationTarget, PointTarget, PoseTarget, WbcCommand, WbcConfig, WholeBodyController,
};
use locoman_estimation::KinematicEstimator;
use locoman_model::spatial::{exp_so3, log_so3, quat_xyzw_to_matrix, Mat3, Se3, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_runtime::testkit::Rig;
use locoman_sim::{Scene, SensorNoise, SimRobot};

const FOLDED: [[f64; 3]; 2] = locoman_model::assets::ARM_RESET_Q;

/// The ground normal in the base frame from the accelerometer at rest.
fn up(robot: &SimRobot) -> Vec3 {
    let a = robot.read().imu.accelerometer_b;
    Vec3::new(a[0], a[1], a[2])
}

fn pose_of(q: &[f64]) -> Se3 {
    Se3::new(
        quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
        Vec3::new(q[0], q[1], q[2]),
    )
}

/// LocoMan settled in the default scene with `noise`, the runtime's rig on ground truth (the
/// tests hand it their own state when the controller runs on the estimate).
fn standing(noise: SensorNoise) -> Rig {
    let mut scene = Scene::default();
    scene.sim.noise = noise;
    Rig::on_ground_truth(&scene)
}

/// One tick of the controller on `cmd`, on the state `(q, v)` (`None`: ground truth).
fn drive(rig: &mut Rig, cmd: WbcCommand, state: Option<(&[f64], &[f64])>) {
    rig.script.state = state.map(|(q, v)| (q.to_vec(), v.to_vec()));
    rig.script.next = Some(Directive::WholeBody(cmd));
    rig.tick();
}

/// Torso target at time t: sinusoids about (p0, r0), in whichever world p0, r0 are given.
fn torso_target(p0: Vec3, r0: Mat3, t: f64) -> PoseTarget {
    let w = std::f64::consts::TAU / 4.0;
    let (s, c) = (w * t).sin_cos();
    let (ap, ar) = (Vec3::new(0.02, 0.015, 0.025), Vec3::new(0.06, 0.08, 0.08));
    PoseTarget {
        position: PointTarget {
            position: p0 + ap * s,
            velocity: ap * (w * c),
            acceleration: ap * (-w * w * s),
        },
        orientation: OrientationTarget {
            rotation: exp_so3(&(ar * s)) * r0,
            angular_velocity: ar * (w * c),
            angular_acceleration: ar * (-w * w * s),
        },
    }
}

#[test]
fn estimate_matches_ground_truth_while_the_torso_moves() {
    let mut rig = standing(SensorNoise::default());
    let (model, robot) = (rig.model.clone(), &rig.robot);
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut est = KinematicEstimator::new(&model).unwrap();
    est.reset(&robot.read().q, [true; 4], Some(up(robot)))
        .unwrap();
    let world_m_base0 = pose_of(&robot.ground_truth().q);
    let (p0, r0) = (world_m_base0.translation, world_m_base0.rotation);
    let dt = robot.control_dt();
    let (mut worst_p, mut worst_r, mut sq_v) = (0.0f64, 0.0f64, 0.0f64);
    let steps = (6.0 / dt) as usize;
    for k in 0..steps {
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
        let cmd = WbcCommand::stance(&torso_target(p0, r0, k as f64 * dt), arms);
        drive(&mut rig, cmd, None);
        let robot = &rig.robot;
        let r = robot.read().clone();
        est.update(&r.q, &r.dq).unwrap();
        // Ground truth expressed in the estimator's world (the base frame at reset).
        let t = robot.ground_truth();
        let rel = world_m_base0.inverse() * pose_of(&t.q);
        let e = pose_of(&est.q);
        worst_p = worst_p.max((e.translation - rel.translation).norm());
        worst_r = worst_r.max(log_so3(&(e.rotation * rel.rotation.transpose())).norm());
        sq_v += (0..6).map(|a| (est.v[a] - t.v[a]).powi(2)).sum::<f64>() / 6.0;
    }
    let rmse_v = (sq_v / steps as f64).sqrt();
    println!("kinematic estimate vs ground truth: worst {:.3} mm, {:.5} rad; base twist RMSE {rmse_v:.4}", worst_p * 1e3, worst_r);
    assert!(worst_p <= 0.001, "position error {worst_p} m");
    assert!(worst_r <= 0.005, "orientation error {worst_r} rad");
    assert!(rmse_v <= 0.01, "twist RMSE {rmse_v}");
}

#[test]
fn controller_closes_the_loop_on_the_estimate_with_noisy_encoders() {
    let noise = SensorNoise {
        encoder_resolution: 2e-4,
        joint_velocity_std: 0.02,
        seed: 9,
        ..SensorNoise::default()
    };
    let mut rig = standing(noise);
    let (model, robot) = (rig.model.clone(), &rig.robot);
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut est = KinematicEstimator::new(&model).unwrap();
    est.reset(&robot.read().q, [true; 4], Some(up(robot)))
        .unwrap();
    let world_m_base0 = pose_of(&robot.ground_truth().q);
    // In the estimator's world the torso starts at the identity.
    let (p0, r0) = (Vec3::zeros(), Mat3::identity());
    let dt = robot.control_dt();
    let steps = (8.0 / dt) as usize;
    let (mut sum_p, mut sum_r) = (0.0, 0.0);
    for k in 0..steps {
        let r = rig.robot.read().clone();
        est.update(&r.q, &r.dq).unwrap();
        let arms = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&est.q, locoman_model::Side::Right, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&est.q, locoman_model::Side::Left, FOLDED[1])
                    .unwrap(),
            ),
        ];
        let t = k as f64 * dt;
        let cmd = WbcCommand::stance(&torso_target(p0, r0, t), arms);
        drive(&mut rig, cmd, Some((&est.q, &est.v)));
        let robot = &rig.robot;
        let rel = world_m_base0.inverse() * pose_of(&robot.ground_truth().q);
        let want = torso_target(p0, r0, t + dt);
        sum_p += (rel.translation - want.position.position).norm();
        sum_r += log_so3(&(want.orientation.rotation * rel.rotation.transpose())).norm();
        assert!(!robot.ground_truth().body_contact);
    }
    let (mae_p, mae_r) = (sum_p / steps as f64, sum_r / steps as f64);
    println!(
        "WBIC on the kinematic estimate (noisy encoders): true torso MAE {:.3} mm, {:.4} rad",
        mae_p * 1e3,
        mae_r
    );
    assert!(
        mae_p <= 0.001 && mae_r <= 0.01,
        "MAE {mae_p} m, {mae_r} rad"
    );
}

#[test]
fn lifted_foot_tracks_its_path_with_the_controller_on_the_estimate() {
    let noise = SensorNoise {
        encoder_resolution: 2e-4,
        joint_velocity_std: 0.02,
        seed: 3,
        ..SensorNoise::default()
    };
    let mut rig = standing(noise);
    let (model, robot) = (rig.model.clone(), &rig.robot);
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut est = KinematicEstimator::new(&model).unwrap();
    est.reset(&robot.read().q, [true; 4], Some(up(robot)))
        .unwrap();
    let world_m_base0 = pose_of(&robot.ground_truth().q);
    let dt = robot.control_dt();
    let smooth = |t: f64, d: f64| {
        let x = (t / d).clamp(0.0, 1.0);
        let inside = (0.0..=d).contains(&t);
        (
            x * x * x * (10.0 - 15.0 * x + 6.0 * x * x),
            if inside {
                30.0 * x * x * (1.0 - x) * (1.0 - x) / d
            } else {
                0.0
            },
            if inside {
                60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (d * d)
            } else {
                0.0
            },
        )
    };
    let shift = Vec3::new(-0.04, 0.05, 0.0);
    let mut foot0 = None;
    let (mut sum, mut n) = (0.0, 0usize);
    let (radius, w) = (0.03, std::f64::consts::TAU / 4.0);
    for k in 0..(8.0 / dt) as usize {
        let t = k as f64 * dt;
        let r = rig.robot.read().clone();
        let lifted = t >= 2.5;
        est.set_stance(&r.q, [!lifted, true, true, true]).unwrap();
        est.update(&r.q, &r.dq).unwrap();
        let arms = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&est.q, locoman_model::Side::Right, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&est.q, locoman_model::Side::Left, FOLDED[1])
                    .unwrap(),
            ),
        ];
        let (s, ds, dds) = smooth(t, 2.0);
        let torso = PoseTarget {
            position: PointTarget {
                position: shift * s,
                velocity: shift * ds,
                acceleration: shift * dds,
            },
            orientation: OrientationTarget::hold(Mat3::identity()),
        };
        let cmd = if !lifted {
            WbcCommand::stance(&torso, arms)
        } else {
            // Foot path in the estimator's world: up 6 cm (1 s), then a 3 cm circle.
            let f0 = *foot0.get_or_insert_with(|| {
                let fr = &model.frames[model.frame_id("1_FR_foot").unwrap()];
                let mut data = locoman_dynamics::Data::new(&model);
                locoman_dynamics::algorithm::kinematics::forward_kinematics(
                    &model, &mut data, &est.q,
                )
                .unwrap();
                data.o_m_i[fr.parent_joint].act_point(&fr.placement.translation)
            });
            let tl = t - 2.5;
            let (s, ds, dds) = smooth(tl, 1.0);
            let up = Vec3::new(0.0, 0.0, 0.06);
            let tc = (tl - 1.5).max(0.0);
            let (sn, cs) = (w * tc).sin_cos();
            let on = if tl >= 1.5 { 1.0 } else { 0.0 };
            let foot = PointTarget {
                position: f0 + up * s + Vec3::new(radius * sn, 0.0, radius * (1.0 - cs)) * on,
                velocity: up * ds + Vec3::new(radius * w * cs, 0.0, radius * w * sn) * on,
                acceleration: up * dds
                    + Vec3::new(-radius * w * w * sn, 0.0, radius * w * w * cs) * on,
            };
            if tl >= 1.5 {
                // Score the true foot against its target (both in the estimator's world).
                let truth_foot = world_m_base0.inverse().act_point(
                    &rig.robot
                        .foot_pose(locoman_model::Leg::FrontRight)
                        .unwrap()
                        .translation,
                );
                sum += (truth_foot - foot.position).norm();
                n += 1;
            }
            WbcCommand::single_foot(&torso, locoman_model::Side::Right, foot, arms)
        };
        drive(&mut rig, cmd, Some((&est.q, &est.v)));
    }
    let mae = sum / n as f64;
    println!(
        "lifted foot on the kinematic estimate (noisy encoders): true foot MAE {:.3} mm",
        mae * 1e3
    );
    assert!(mae <= 0.002, "foot MAE {mae} m");
}
