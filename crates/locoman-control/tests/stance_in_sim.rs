//! Closed loop in MuJoCo (ground-truth state): the WBIC holds four-foot stance while the torso
//! tracks a 6D trajectory, and refuses bad commands while the robot keeps standing.

use locoman_control::wbic::{
    OrientationTarget, PointTarget, SafetyLimits, TaskGains, WbcCommand, WbcConfig, WbcError,
    WholeBodyController,
};
use locoman_model::assets;
use locoman_model::spatial::{exp_so3, log_so3, quat_xyzw_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, JointCommand, Robot, RobotCommand};
use locoman_sim::stand::stand_command;
use locoman_sim::{Scene, SimConfig, SimRobot};

/// Joint PD gains of the manipulation modes (spec §3.2, `*_stance_mani`).
fn gains(name: &str) -> (f64, f64) {
    if name.ends_with("joint_1") {
        (50.0, 0.1)
    } else if name.ends_with("joint_2") {
        (5.0, 0.01)
    } else if name.ends_with("joint_3") {
        (0.05, 0.0001)
    } else {
        (60.0, 2.0)
    }
}

const FOLDED: [[f64; 3]; 2] = [
    [-std::f64::consts::PI, -0.05, 0.0],
    [-std::f64::consts::PI, 0.05, 0.0],
];

#[test]
fn four_foot_stance_tracks_a_torso_trajectory() {
    let model = assets::locoman();
    let config = SimConfig::default();
    let mut robot = SimRobot::new(&model, config.clone(), &Scene::default()).unwrap();
    let stand = assets::standing_configuration(&model, config.initial_height);
    let hold = stand_command(&model, &stand);
    for _ in 0..200 {
        robot.write(&hold).unwrap();
        robot.step().unwrap();
    }
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let q0 = robot.ground_truth().q.clone();
    let p0 = Vec3::new(q0[0], q0[1], q0[2]);
    let r0 = quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6]);
    let names: Vec<String> = model.actuated_joints().map(|j| j.name.clone()).collect();
    let w = std::f64::consts::TAU / 4.0;
    let (amp_p, amp_r) = (Vec3::new(0.02, 0.02, 0.03), Vec3::new(0.08, 0.08, 0.1));
    let dt = robot.control_dt();
    let steps = (8.0 / dt).round() as usize;
    let (mut sum_p, mut sum_r) = (0.0, 0.0);
    let mut max_force_error = 0.0f64;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (s, c) = (w * t).sin_cos();
        let position = PointTarget {
            position: p0 + amp_p * s,
            velocity: amp_p * (w * c),
            acceleration: amp_p * (-w * w * s),
        };
        let phi = amp_r * s;
        let orientation = OrientationTarget {
            rotation: exp_so3(&phi) * r0,
            angular_velocity: amp_r * (w * c),
            angular_acceleration: amp_r * (-w * w * s),
        };
        let truth = robot.ground_truth().clone();
        let grippers = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&truth.q, 0, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(&truth.q, 1, FOLDED[1])
                    .unwrap(),
            ),
        ];
        let cmd = WbcCommand {
            torso_position: position,
            torso_orientation: orientation,
            contacts: [true; 4],
            swing_feet: [None; 4],
            gripper_positions: [None, None],
            gripper_orientations: grippers,
            gains: TaskGains::manipulation(),
            limits: SafetyLimits::manipulation(),
            torso_tasks: true,
        };
        let out = wbc
            .compute(&truth.q, &truth.v, &cmd)
            .unwrap_or_else(|e| panic!("t = {t}: {e}"))
            .clone();
        let joints = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let (kp, kd) = gains(n);
                JointCommand {
                    q_des: out.q_des[i],
                    dq_des: out.dq_des[i],
                    tau_ff: out.tau_ff[i],
                    kp,
                    kd,
                }
            })
            .collect();
        robot
            .write(&RobotCommand {
                joints,
                gripper_jaws: [0.02, 0.02],
            })
            .unwrap();
        robot.step().unwrap();
        let q = &robot.ground_truth().q;
        let p = Vec3::new(q[0], q[1], q[2]);
        let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
        // Targets at the time the state is measured.
        let t1 = t + dt;
        let s1 = (w * t1).sin();
        sum_p += (p - (p0 + amp_p * s1)).norm();
        sum_r += log_so3(&(exp_so3(&(amp_r * s1)) * r0 * r.transpose())).norm();
        let total: f64 = out.contact_forces.iter().map(|f| f.z).sum();
        max_force_error = max_force_error.max((total - model.total_mass() * 9.81).abs());
        assert!(
            !robot.ground_truth().body_contact,
            "only the feet touch, t = {t}"
        );
    }
    let (mae_p, mae_r) = (sum_p / steps as f64, sum_r / steps as f64);
    println!("torso tracking over 8 s: MAE {:.2} mm, {:.4} rad; worst support-force error {max_force_error:.1} N", mae_p * 1e3, mae_r);
    assert!(mae_p <= 0.001, "position MAE {mae_p} m");
    assert!(mae_r <= 0.01, "orientation MAE {mae_r} rad");
}

#[test]
fn bad_commands_are_refused_and_the_last_safe_one_stands() {
    let model = assets::locoman();
    let robot = SimRobot::new(&model, SimConfig::default(), &Scene::default()).unwrap();
    let truth = robot.ground_truth().clone();
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let q = &truth.q;
    let p = Vec3::new(q[0], q[1], q[2]);
    let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
    let grippers = [
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(q, 0, FOLDED[0])
                .unwrap(),
        ),
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(q, 1, FOLDED[1])
                .unwrap(),
        ),
    ];
    let good = WbcCommand {
        torso_position: PointTarget::hold(p),
        torso_orientation: OrientationTarget::hold(r),
        contacts: [true; 4],
        swing_feet: [None; 4],
        gripper_positions: [None, None],
        gripper_orientations: grippers,
        gains: TaskGains::manipulation(),
        limits: SafetyLimits::manipulation(),
        torso_tasks: true,
    };
    let first = wbc.compute(q, &truth.v, &good).unwrap().clone();
    // NaN target.
    let mut nan = good.clone();
    nan.torso_position.position.x = f64::NAN;
    assert!(matches!(
        wbc.compute(q, &truth.v, &nan),
        Err(WbcError::BadInput { .. })
    ));
    // A torso 40 cm away asks for Δq beyond the manipulation limit.
    let mut far = good.clone();
    far.torso_position.position.z += 0.4;
    assert!(matches!(
        wbc.compute(q, &truth.v, &far),
        Err(WbcError::Unsafe { .. })
    ));
    // A swing foot without a target.
    let mut lifted = good.clone();
    lifted.contacts[0] = false;
    assert!(matches!(
        wbc.compute(q, &truth.v, &lifted),
        Err(WbcError::BadInput { .. })
    ));
    assert_eq!(
        wbc.last_safe(),
        Some(&first),
        "the last safe command stands"
    );
    // Holding still, the support forces carry the robot's weight.
    let weight = model.total_mass() * 9.81;
    let total: f64 = first.contact_forces.iter().map(|f| f.z).sum();
    assert!(
        (total - weight).abs() < 0.02 * weight,
        "forces {total} N vs weight {weight} N"
    );
    for f in &first.contact_forces {
        assert!(
            f.z >= 0.0 && f.x.abs() <= 0.6 * f.z + 1e-9 && f.y.abs() <= 0.6 * f.z + 1e-9,
            "friction pyramid"
        );
    }
}
