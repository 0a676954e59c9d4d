//! The simulator holds LocoMan standing: with the joint PD at the standing targets and the
//! weight-holding feed-forward, the base stays within 2 mm and 0.01 rad, and every joint within
//! 0.01 rad of its target, for 10 s.

use locoman_control::joint_pd::stand_command;
use locoman_model::assets;
use locoman_model::spatial::{log_so3, quat_xyzw_to_matrix, Vec3};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_sim::{Scene, SimConfig, SimRobot};

#[test]
fn pd_stand_holds_for_ten_seconds() {
    let model = assets::locoman();
    let config = SimConfig::default();
    let mut robot = SimRobot::new(&model, config.clone(), &Scene::default()).unwrap();
    let target = assets::standing_configuration(&model, config.initial_height);
    let cmd = stand_command(&model, &target);
    let steps_per_s = (1.0 / robot.control_dt()).round() as usize;
    // Settle for one second (the robot drops 5 mm onto its feet).
    for _ in 0..steps_per_s {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let q0 = robot.ground_truth().q.clone();
    let p0 = Vec3::new(q0[0], q0[1], q0[2]);
    let r0 = quat_xyzw_to_matrix(q0[3], q0[4], q0[5], q0[6]);
    let (mut worst_p, mut worst_r, mut worst_j) = (0.0f64, 0.0f64, 0.0f64);
    let mut worst_name = String::new();
    for _ in 0..10 * steps_per_s {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
        let t = robot.ground_truth();
        assert!(
            !t.body_contact,
            "only feet touch the ground at t = {}",
            t.time
        );
        let q = &t.q;
        worst_p = worst_p.max((Vec3::new(q[0], q[1], q[2]) - p0).norm());
        let r = quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
        worst_r = worst_r.max(log_so3(&(r0.transpose() * r)).norm());
        for j in model.actuated_joints() {
            let e = (q[j.idx_q] - target[j.idx_q]).abs();
            if e > worst_j {
                worst_j = e;
                worst_name = j.name.clone();
            }
        }
    }
    println!("base drift {worst_p:.2e} m, {worst_r:.2e} rad; joint error {worst_j:.2e} rad ({worst_name})");
    assert!(worst_p < 0.002, "base moved {worst_p} m");
    assert!(worst_r < 0.01, "base turned {worst_r} rad");
    assert!(worst_j < 0.01, "joint error {worst_j} rad");
    let height = robot.ground_truth().q[2];
    assert!((0.26..0.30).contains(&height), "standing height {height} m");
    // Ground truth: four foot contacts with the floor, and frame poses from the true state.
    let truth = robot.ground_truth();
    let foot_contacts = truth
        .contacts
        .iter()
        .filter(|c| c.shapes.iter().any(|s| s.contains("_foot_collision")))
        .count();
    assert!(foot_contacts >= 4, "{:?}", truth.contacts);
    let foot = robot.foot_pose(locoman_model::Leg::FrontRight).unwrap();
    assert!(
        (foot.translation.z - 0.02).abs() < 0.003,
        "FR foot sphere centre one radius above ground: {}",
        foot.translation.z
    );
    let feet = robot.read().foot_forces;
    let weight = model.total_mass() * 9.81;
    assert!(
        (feet.iter().sum::<f64>() - weight).abs() < 0.05 * weight,
        "feet carry the weight: {feet:?}"
    );
}
