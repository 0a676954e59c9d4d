//! Joint limits are handled inside the controller: a target past a joint's position limit
//! holds that joint at the limit (the joint-limit task) and the other tasks go on in what it
//! leaves free, instead of the tick being refused. Before, a folded arm asked a few mrad past
//! `joint_1`'s −3.19 rad stop refused every tick until the runtime fell back to damping.

use locoman_control::wbic::{
    OrientationTarget, PointTarget, PoseTarget, WbcCommand, WbcConfig, WholeBodyController,
};
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};
use locoman_model::{assets, Model};
use proptest::prelude::*;

/// Velocity index of each arm's `joint_1`, `joint_2`, `joint_3` (right, left).
fn arm_joints(model: &Model) -> [[usize; 3]; 2] {
    let v = |name: &str| model.joint(model.joint_id(name).unwrap()).idx_v;
    [
        [v("1_FR_joint_1"), v("1_FR_joint_2"), v("1_FR_joint_3")],
        [v("2_FL_joint_1"), v("2_FL_joint_2"), v("2_FL_joint_3")],
    ]
}

/// Stance at `q` holding the torso where it is, the arms at the gripper rotations of
/// `arms` (joint angles).
fn stance_for_arm_angles(
    wbc: &mut WholeBodyController,
    q: &[f64],
    arms: [[f64; 3]; 2],
) -> WbcCommand {
    let torso = PoseTarget {
        position: PointTarget::hold(Vec3::new(q[0], q[1], q[2])),
        orientation: OrientationTarget::hold(quat_xyzw_to_matrix(q[3], q[4], q[5], q[6])),
    };
    let hold = |wbc: &mut WholeBodyController, side: locoman_model::Side| {
        let r = wbc.gripper_rotation_for_arm_angles(q, side, arms[side.index()]);
        OrientationTarget::hold(r.unwrap())
    };
    let grippers = locoman_model::Side::BOTH.map(|side| hold(wbc, side));
    WbcCommand::stance(&torso, grippers)
}

/// Position target of velocity index `k` (actuated joints follow the base's six).
fn q_des(out: &[f64], k: usize) -> f64 {
    out[k - 6]
}

#[test]
fn an_arm_asked_past_its_stop_is_held_at_the_stop_not_refused() {
    let model = assets::locoman();
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let q = assets::standing_configuration(&model, 0.28);
    let v = vec![0.0; model.nv];
    let [right, left] = arm_joints(&model);
    let lower = model
        .joint(model.joint_id("1_FR_joint_1").unwrap())
        .limits
        .lower;
    // The right arm 0.06 rad past joint_1's stop (−3.19 rad), the left at the folded angles.
    let cmd = stance_for_arm_angles(&mut wbc, &q, [[-3.25, -0.05, 0.0], [-3.1, 0.05, 0.0]]);
    let out = wbc
        .compute(&q, &v, &cmd)
        .expect("a target past a limit is handled, not refused")
        .clone();
    assert!(
        (q_des(&out.q_des, right[0]) - lower).abs() < 1e-9,
        "joint_1 held at its stop: {}",
        q_des(&out.q_des, right[0])
    );
    // The error lies (nearly) along joint_1's axis: the arm's other joints stay within 0.01 rad
    // of where they are (the least-squares rest of the orientation task), and the left arm
    // still gets its target.
    for &k in &right[1..] {
        assert!(
            (q_des(&out.q_des, k) - q[k + 1]).abs() < 1e-2,
            "joint {k}: {} from {}",
            q_des(&out.q_des, k),
            q[k + 1]
        );
    }
    assert!((q_des(&out.q_des, left[0]) - -3.1).abs() < 1e-3);
    // The torso and legs do not notice: their targets are those of a command inside the range.
    let inside = stance_for_arm_angles(&mut wbc, &q, [[-3.15, -0.05, 0.0], [-3.1, 0.05, 0.0]]);
    let reference = wbc.compute(&q, &v, &inside).unwrap().clone();
    for (j, (a, b)) in out.q_des.iter().zip(&reference.q_des).enumerate() {
        let k = j + 6;
        if right.contains(&k) {
            continue;
        }
        assert!((a - b).abs() < 1e-6, "joint {k}: {a} against {b}");
    }
}

#[test]
fn a_joint_pushed_past_its_stop_is_pulled_back_to_it() {
    // The arm reads 0.03 rad past its stop (pushed there by a contact, or a soft stop); the
    // target that folds it back at −π is accepted and lies inside the range.
    let model = assets::locoman();
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let mut q = assets::standing_configuration(&model, 0.28);
    let v = vec![0.0; model.nv];
    let [right, _] = arm_joints(&model);
    q[right[0] + 1] = -3.22;
    let cmd = stance_for_arm_angles(
        &mut wbc,
        &q,
        [[-std::f64::consts::PI, -0.05, 0.0], [-3.1, 0.05, 0.0]],
    );
    let out = wbc.compute(&q, &v, &cmd).unwrap();
    let target = q_des(&out.q_des, right[0]);
    assert!(
        (-3.19..=-3.1).contains(&target),
        "pulled back inside: {target}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the arm targets (up to 0.4 rad beyond either end of each range) and however the
    /// legs are bent, every position target the controller sends lies inside its joint's range,
    /// and no tick is refused for it.
    #[test]
    fn every_position_target_lies_inside_its_range(
        arm in proptest::array::uniform6(-0.4f64..0.4),
        legs in proptest::array::uniform12(-0.05f64..0.05),
        beyond in proptest::array::uniform6(proptest::bool::ANY),
    ) {
        let model = assets::locoman();
        let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
        let mut q = assets::standing_configuration(&model, 0.28);
        let v = vec![0.0; model.nv];
        let joints = arm_joints(&model);
        let layout = locoman_model::RobotLayout::from_model(&model).unwrap();
        let leg_joints: Vec<_> = layout.legs().iter().flat_map(|l| l.q).collect();
        for (iq, d) in leg_joints.iter().zip(legs) {
            q[*iq] += d;
        }
        // Each arm joint's target starts at a limit (or at its current angle) and goes up to
        // 0.4 rad either way from there.
        let mut targets = [[0.0; 3]; 2];
        for side in 0..2 {
            for a in 0..3 {
                let k = joints[side][a];
                let lim = &model.joints.iter().find(|j| j.idx_v == k).unwrap().limits;
                let base = if beyond[3 * side + a] {
                    if arm[3 * side + a] < 0.0 { lim.lower } else { lim.upper }
                } else {
                    q[k + 1]
                };
                targets[side][a] = base + arm[3 * side + a];
            }
        }
        let cmd = stance_for_arm_angles(&mut wbc, &q, targets);
        match wbc.compute(&q, &v, &cmd) {
            Ok(out) => {
                for (j, t) in model.actuated_joints().zip(&out.q_des) {
                    prop_assert!(
                        *t >= j.limits.lower - 1e-12 && *t <= j.limits.upper + 1e-12,
                        "{}: {} outside [{}, {}]", j.name, t, j.limits.lower, j.limits.upper
                    );
                }
            }
            Err(e) => {
                // Other limits (|Δq| ≤ 0.5 rad, q̈) may still refuse a wild target; a position
                // limit never does.
                prop_assert!(!format!("{e}").contains("q_des"), "{e}");
            }
        }
    }
}
