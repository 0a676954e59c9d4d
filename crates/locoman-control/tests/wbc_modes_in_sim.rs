//! Closed loop in MuJoCo (ground-truth state): three-foot stance with the lifted front foot
//! tracking a 3D path, and a 50 N lateral push in four-foot stance.

use crate::common;

use common::{blend, Rig};
use locoman_model::spatial::{log_so3, Vec3};
use locoman_robot::GroundTruthSource;

#[test]
fn lifted_front_foot_tracks_a_3d_path_on_three_feet() {
    let mut rig = Rig::standing();
    let (p0, r0) = rig.torso();
    let dt = rig.dt();
    // 1. Shift the torso over the FL–RR–RL support triangle (2 s, four feet).
    let shifted = p0 + Vec3::new(-0.04, 0.05, 0.0);
    let n = |s: f64| (s / dt).round() as usize;
    for k in 0..n(2.5) {
        let mut cmd = rig.stance_command(p0, r0);
        cmd.torso_position = blend(p0, shifted, k as f64 * dt, 2.0);
        rig.tick(&cmd).unwrap();
    }
    // 2. Lift the FR foot 6 cm (1 s), then trace a 3 cm circle in its sagittal plane (4 s).
    let foot0 = rig.foot_position(locoman_model::Leg::FrontRight);
    let up = foot0 + Vec3::new(0.0, 0.0, 0.06);
    let (radius, w) = (0.03, std::f64::consts::TAU / 4.0);
    let (mut sum, mut count) = (0.0, 0usize);
    let path = |t: f64| {
        let (s, c) = (w * t).sin_cos();
        let position = up + Vec3::new(radius * s, 0.0, radius * (1.0 - c));
        let velocity = Vec3::new(radius * w * c, 0.0, radius * w * s);
        let acceleration = Vec3::new(-radius * w * w * s, 0.0, radius * w * w * c);
        locoman_control::wbic::PointTarget {
            position,
            velocity,
            acceleration,
        }
    };
    for k in 0..n(5.5) {
        let t = k as f64 * dt;
        let target = if t < 1.5 {
            blend(foot0, up, t, 1.0)
        } else {
            path(t - 1.5)
        };
        let mut cmd = rig.stance_command(shifted, r0);
        cmd.contacts[0] = false;
        cmd.swing_feet[0] = Some(target);
        rig.tick(&cmd).unwrap();
        if t >= 1.5 {
            let reached = path(t - 1.5 + dt).position;
            sum += (rig.foot_position(locoman_model::Leg::FrontRight) - reached).norm();
            count += 1;
        }
    }
    let mae = sum / count as f64;
    let (p, r) = rig.torso();
    println!(
        "lifted foot MAE over the 4 s circle: {:.3} mm; torso off by {:.2} mm",
        mae * 1e3,
        (p - shifted).norm() * 1e3
    );
    assert!(mae <= 0.001, "foot MAE {mae} m");
    assert!(
        (p - shifted).norm() < 0.005 && log_so3(&(r0 * r.transpose())).norm() < 0.02,
        "the torso held its pose"
    );
}

#[test]
fn a_50_newton_push_does_not_topple_four_foot_stance() {
    let mut rig = Rig::standing();
    let (p0, r0) = rig.torso();
    let dt = rig.dt();
    let n = |s: f64| (s / dt).round() as usize;
    let (mut worst_tilt, mut worst_drop) = (0.0f64, 0.0f64);
    let mut fewest = 4;
    for k in 0..n(3.0) {
        let t = k as f64 * dt;
        let push = if (0.5..0.6).contains(&t) { 50.0 } else { 0.0 };
        rig.robot
            .mujoco_mut()
            .set_external_wrench("base", Vec3::new(0.0, push, 0.0), Vec3::zeros())
            .unwrap();
        let cmd = rig.stance_command(p0, r0);
        rig.tick(&cmd).unwrap();
        let (p, r) = rig.torso();
        worst_tilt = worst_tilt.max(log_so3(&(r0 * r.transpose())).norm());
        worst_drop = worst_drop.max(p0.z - p.z);
        let loaded = rig
            .robot
            .ground_truth()
            .foot_forces
            .iter()
            .filter(|f| **f > 1.0)
            .count();
        fewest = fewest.min(loaded);
    }
    let forces = rig.robot.ground_truth().foot_forces;
    assert!(
        forces.iter().all(|f| *f > 5.0),
        "back on four feet: {forces:?}"
    );
    let (p, _) = rig.torso();
    println!(
        "50 N × 0.1 s push: worst tilt {worst_tilt:.3} rad, worst drop {:.1} mm, final offset {:.1} mm, fewest loaded feet {fewest}",
        worst_drop * 1e3,
        (p - p0).norm() * 1e3
    );
    assert!(worst_tilt < 0.2 && worst_drop < 0.03, "did not topple");
    assert!((p - p0).norm() < 0.02, "recovered its pose");
}

#[test]
fn single_gripper_tracks_a_6d_pose_while_the_torso_moves() {
    use locoman_control::wbic::{OrientationTarget, PointTarget};
    use locoman_model::spatial::exp_so3;
    let mut rig = Rig::standing();
    let (p0, r0) = rig.torso();
    let dt = rig.dt();
    let n = |s: f64| (s / dt).round() as usize;
    let shifted = p0 + Vec3::new(-0.04, 0.05, 0.0);
    for k in 0..n(2.5) {
        let mut cmd = rig.stance_command(p0, r0);
        cmd.torso_position = blend(p0, shifted, k as f64 * dt, 2.0);
        rig.tick(&cmd).unwrap();
    }
    // Lift the FR foot, then unfold its arm forward (joint_1 from −π to −1.6 rad over 2 s).
    let foot0 = rig.foot_position(locoman_model::Leg::FrontRight);
    let up = foot0 + Vec3::new(0.0, 0.0, 0.06);
    for k in 0..n(3.5) {
        let t = k as f64 * dt;
        let mut cmd = rig.stance_command(shifted, r0);
        cmd.contacts[0] = false;
        cmd.swing_feet[0] = Some(blend(foot0, up, t, 1.0));
        let (s, _, _) = common::smooth(t - 1.2, 2.0);
        let q1 = -std::f64::consts::PI + s * (std::f64::consts::PI - 1.6);
        let q = rig.q();
        cmd.gripper_orientations[0] = OrientationTarget::hold(
            rig.wbc
                .gripper_rotation_for_arm_angles(&q, locoman_model::Side::Right, [q1, -0.05, 0.0])
                .unwrap(),
        );
        rig.tick(&cmd).unwrap();
    }
    // Manipulate: the gripper follows a 2 cm circle with a 0.1 rad wobble while the torso bobs 1 cm.
    let start = rig.robot.gripper_pose(locoman_model::Side::Right).unwrap();
    let w = std::f64::consts::TAU / 4.0;
    let target = |t: f64| {
        let (s, c) = (w * t).sin_cos();
        let r = 0.02;
        let position = PointTarget {
            position: start.translation + Vec3::new(0.0, r * s, r * (1.0 - c)),
            velocity: Vec3::new(0.0, r * w * c, r * w * s),
            acceleration: Vec3::new(0.0, -r * w * w * s, r * w * w * c),
        };
        let axis = Vec3::new(0.0, 0.1, 0.1);
        let orientation = OrientationTarget {
            rotation: exp_so3(&(axis * s)) * start.rotation,
            angular_velocity: axis * (w * c),
            angular_acceleration: axis * (-w * w * s),
        };
        (position, orientation)
    };
    let (mut sum_p, mut sum_r, mut count) = (0.0, 0.0, 0usize);
    for k in 0..n(6.0) {
        let t = k as f64 * dt;
        let track = (t - 1.0).max(0.0);
        let mut cmd = rig.stance_command(shifted, r0);
        let (s, ds, dds) = (
            (w * t).sin() * 0.01,
            (w * t).cos() * 0.01 * w,
            -(w * t).sin() * 0.01 * w * w,
        );
        cmd.torso_position = PointTarget {
            position: shifted + Vec3::new(0.0, 0.0, s),
            velocity: Vec3::new(0.0, 0.0, ds),
            acceleration: Vec3::new(0.0, 0.0, dds),
        };
        cmd.contacts[0] = false;
        let (gp, go) = if t < 1.0 {
            (
                PointTarget::hold(start.translation),
                OrientationTarget::hold(start.rotation),
            )
        } else {
            target(track)
        };
        cmd.gripper_positions[0] = Some(gp);
        cmd.gripper_orientations[0] = go;
        rig.tick(&cmd).unwrap();
        if t >= 1.0 + 0.5 {
            let (want_p, want_r) = target(track + dt);
            let eef = rig.robot.gripper_pose(locoman_model::Side::Right).unwrap();
            sum_p += (eef.translation - want_p.position).norm();
            sum_r += log_so3(&(want_r.rotation * eef.rotation.transpose())).norm();
            count += 1;
        }
    }
    let (mae_p, mae_r) = (sum_p / count as f64, sum_r / count as f64);
    println!(
        "gripper 6D tracking while the torso moves: MAE {:.3} mm, {:.4} rad",
        mae_p * 1e3,
        mae_r
    );
    assert!(mae_p <= 0.001, "gripper position MAE {mae_p} m");
    assert!(mae_r <= 0.02, "gripper orientation MAE {mae_r} rad");
    assert!(
        rig.robot.ground_truth().foot_forces[0] < 1.0,
        "the manipulating leg stays up"
    );
}

#[test]
fn four_foot_stance_tracks_a_spline_through_four_torso_poses() {
    use common::Spline3;
    use locoman_control::wbic::{OrientationTarget, PointTarget};
    use locoman_model::spatial::exp_so3;
    let mut rig = Rig::standing();
    let (p0, r0) = rig.torso();
    let dt = rig.dt();
    // Four poses (the first is where the torso is), 8 s, as the paper's tracking experiments.
    let knots = [0.0, 8.0 / 3.0, 16.0 / 3.0, 8.0];
    let positions = [
        p0,
        p0 + Vec3::new(0.03, -0.02, -0.03),
        p0 + Vec3::new(-0.02, 0.03, 0.02),
        p0 + Vec3::new(0.01, 0.0, -0.02),
    ];
    let angles = [
        Vec3::zeros(),
        Vec3::new(0.1, -0.08, 0.1),
        Vec3::new(-0.08, 0.1, -0.1),
        Vec3::new(0.05, 0.05, 0.0),
    ];
    let (pos, rot) = (
        Spline3::new(&knots, &positions),
        Spline3::new(&knots, &angles),
    );
    let target = |t: f64| {
        let (p, v, a) = pos.eval(t);
        let (phi, w, al) = rot.eval(t);
        (
            PointTarget {
                position: p,
                velocity: v,
                acceleration: a,
            },
            // World-frame rotation vector φ(t) applied to the start: ω ≈ φ̇ for these small angles.
            OrientationTarget {
                rotation: exp_so3(&phi) * r0,
                angular_velocity: w,
                angular_acceleration: al,
            },
        )
    };
    for (k, t) in knots.iter().enumerate() {
        assert!(
            (target(*t).0.position - positions[k]).norm() < 1e-12,
            "the spline passes through pose {k}"
        );
    }
    let steps = (8.0 / dt).round() as usize;
    let (mut sum_p, mut sum_r) = (0.0, 0.0);
    for k in 0..steps {
        let t = k as f64 * dt;
        let (tp, to) = target(t);
        let mut cmd = rig.stance_command(p0, r0);
        cmd.torso_position = tp;
        cmd.torso_orientation = to;
        rig.tick(&cmd).unwrap();
        let (wp, wo) = target(t + dt);
        let (p, r) = rig.torso();
        sum_p += (p - wp.position).norm();
        sum_r += log_so3(&(wo.rotation * r.transpose())).norm();
    }
    let (mae_p, mae_r) = (sum_p / steps as f64, sum_r / steps as f64);
    println!(
        "torso spline through four poses, 8 s: MAE {:.3} mm, {:.4} rad",
        mae_p * 1e3,
        mae_r
    );
    assert!(
        mae_p <= 0.001 && mae_r <= 0.01,
        "MAE {mae_p} m, {mae_r} rad"
    );
}
