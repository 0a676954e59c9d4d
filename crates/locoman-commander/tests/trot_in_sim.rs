//! Trotting in MuJoCo with the gait scheduler, the Raibert swing planner and the WBIC in
//! locomotion mode (ground-truth state).

use locoman_commander::planners::{GaitParams, RaibertParams, SwingPlanner, TrotGait};
use locoman_control::wbic::{
    OrientationTarget, PointTarget, PoseTarget, WbcCommand, WbcConfig, WholeBodyController,
};
use locoman_model::assets;
use locoman_model::spatial::{log_so3, matrix_to_rpy, quat_xyzw_to_matrix, rpy_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, JointCommand, Robot, RobotCommand};
use locoman_sim::stand::{joint_gains, stand_command, GainSet};
use locoman_sim::{Scene, SimConfig, SimRobot};

const FOLDED: [[f64; 3]; 2] = [
    [-std::f64::consts::PI, -0.05, 0.0],
    [-std::f64::consts::PI, 0.05, 0.0],
];
const FEET: [&str; 4] = ["1_FR_foot", "2_FL_foot", "3_RR_foot", "4_RL_foot"];

/// Trots for `duration` s with body-frame velocity command `(vx, vy)` and yaw rate; returns the
/// mean body-frame velocity and yaw rate over the last `duration − 2` s.
fn trot(vx: f64, vy: f64, yaw_rate: f64, duration: f64) -> (Vec3, f64) {
    let model = assets::locoman();
    let config = SimConfig::default();
    let mut robot = SimRobot::new(&model, config.clone(), &Scene::default()).unwrap();
    let hold = stand_command(
        &model,
        &assets::standing_configuration(&model, config.initial_height),
    );
    for _ in 0..200 {
        robot.write(&hold).unwrap();
        robot.step().unwrap();
    }
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut gait = TrotGait::new(GaitParams::default());
    let mut swing = SwingPlanner::new(RaibertParams::default());
    let q0 = robot.ground_truth().q.clone();
    let mut p_des = Vec3::new(q0[0], q0[1], q0[2]);
    let mut yaw_des = matrix_to_rpy(&quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6])).z;
    let dt = robot.control_dt();
    let steps = (duration / dt) as usize;
    let mut marks = None;
    for k in 0..steps {
        let t = k as f64 * dt;
        let ramp = (t / 1.0).clamp(0.0, 1.0);
        let r_des = rpy_to_matrix(0.0, 0.0, yaw_des);
        let v_des = r_des * Vec3::new(vx * ramp, vy * ramp, 0.0);
        let w_des = Vec3::new(0.0, 0.0, yaw_rate * ramp);
        gait.advance(dt);
        let legs = gait.legs();
        let truth = robot.ground_truth().clone();
        let q = &truth.q;
        let (tp, tr) = (
            Vec3::new(q[0], q[1], q[2]),
            quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]),
        );
        let tv_w = tr * Vec3::new(truth.v[0], truth.v[1], truth.v[2]);
        let tw_b = Vec3::new(truth.v[3], truth.v[4], truth.v[5]);
        let mut contacts = [true; 4];
        let mut feet = [None; 4];
        for leg in 0..4 {
            match legs[leg] {
                locoman_commander::planners::LegPhase::Stance(_) => swing.land(leg),
                locoman_commander::planners::LegPhase::Swing(s) => {
                    contacts[leg] = false;
                    let now = robot.frame_pose(FEET[leg]).unwrap().translation;
                    feet[leg] = Some(swing.target(
                        leg,
                        s,
                        gait.swing_duration(),
                        gait.stance_duration(),
                        tp,
                        &tr,
                        tv_w,
                        tw_b,
                        now,
                    ));
                }
            }
        }
        let arms = [
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(q, 0, FOLDED[0])
                    .unwrap(),
            ),
            OrientationTarget::hold(
                wbc.gripper_rotation_for_arm_angles(q, 1, FOLDED[1])
                    .unwrap(),
            ),
        ];
        let torso = PoseTarget {
            position: PointTarget {
                position: p_des,
                velocity: v_des,
                acceleration: Vec3::zeros(),
            },
            orientation: OrientationTarget {
                rotation: r_des,
                angular_velocity: w_des,
                angular_acceleration: Vec3::zeros(),
            },
        };
        let cmd = WbcCommand::locomotion(&torso, contacts, feet, arms);
        let out = wbc
            .compute(q, &truth.v, &cmd)
            .unwrap_or_else(|e| panic!("t = {t}: {e}"))
            .clone();
        let joints = model
            .actuated_joints()
            .enumerate()
            .map(|(i, j)| {
                let (kp, kd) = joint_gains(GainSet::Locomotion, &j.name);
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
        p_des += v_des * dt;
        yaw_des += yaw_rate * ramp * dt;
        let g = robot.ground_truth();
        let (h, rot) = (g.q[2], quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]));
        let tilt =
            log_so3(&(rpy_to_matrix(0.0, 0.0, matrix_to_rpy(&rot).z) * rot.transpose())).norm();
        assert!(
            h > 0.2 && tilt < 0.3,
            "fell at t = {t}: height {h}, tilt {tilt}"
        );
        assert!(!g.body_contact, "body touched at t = {t}");
        if marks.is_none() && t >= 2.0 {
            marks = Some((Vec3::new(g.q[0], g.q[1], 0.0), matrix_to_rpy(&rot).z, t));
        }
    }
    let g = robot.ground_truth();
    let (p2, yaw2, t2) = marks.unwrap();
    let rot = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
    let yaw_end = matrix_to_rpy(&rot).z;
    let elapsed = duration - t2;
    let mean_w = (yaw_end - yaw2 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    // Mean velocity in the mean heading's frame.
    let heading = rpy_to_matrix(0.0, 0.0, 0.5 * (yaw2 + yaw_end));
    let mean_v = heading.transpose() * (Vec3::new(g.q[0], g.q[1], 0.0) - p2) / elapsed;
    (mean_v, mean_w / elapsed)
}

#[test]
fn trots_forward_and_sideways_at_the_commanded_speed() {
    let (v, _) = trot(0.15, 0.05, 0.0, 10.0);
    let err = ((v.x - 0.15).powi(2) + (v.y - 0.05).powi(2)).sqrt()
        / (0.15f64.powi(2) + 0.05f64.powi(2)).sqrt();
    println!(
        "trot 0.15 / 0.05 m/s: mean velocity ({:.3}, {:.3}) m/s, error {:.1} %",
        v.x,
        v.y,
        err * 100.0
    );
    assert!(err <= 0.2, "mean velocity error {err}");
}

#[test]
fn turns_in_place() {
    let (v, w) = trot(0.0, 0.0, 0.5, 8.0);
    println!(
        "turning in place at 0.5 rad/s: mean yaw rate {w:.3} rad/s, drift ({:.3}, {:.3}) m/s",
        v.x, v.y
    );
    assert!((w - 0.5).abs() <= 0.1, "yaw rate {w}");
    assert!(v.x.hypot(v.y) < 0.05, "stays in place");
}
