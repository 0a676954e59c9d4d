//! The per-mode command constructors (paper Table III) build the stacks they promise, and the
//! controller accepts each of them at the standing pose.

use locoman_control::wbic::{
    OrientationTarget, PointTarget, PoseTarget, WbcCommand, WbcConfig, WholeBodyController,
};
use locoman_model::assets;
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};

#[test]
fn every_mode_builds_and_runs() {
    let model = assets::locoman();
    let mut wbc = WholeBodyController::new(&model, WbcConfig::default()).unwrap();
    let q = assets::standing_configuration(&model, 0.28);
    let v = vec![0.0; model.nv];
    let torso = PoseTarget {
        position: PointTarget::hold(Vec3::new(q[0], q[1], q[2])),
        orientation: OrientationTarget::hold(quat_xyzw_to_matrix(q[3], q[4], q[5], q[6])),
    };
    let fold = [
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Right, [-3.1, -0.05, 0.0])
                .unwrap(),
        ),
        OrientationTarget::hold(
            wbc.gripper_rotation_for_arm_angles(&q, locoman_model::Side::Left, [-3.1, 0.05, 0.0])
                .unwrap(),
        ),
    ];
    // Grippers 1 cm from where they are (a far target is refused by the safety limits).
    let mut data = locoman_dynamics::Data::new(&model);
    locoman_dynamics::algorithm::kinematics::forward_kinematics(&model, &mut data, &q).unwrap();
    let eef = |name: &str| {
        let f = &model.frames[model.frame_id(name).unwrap()];
        (data.o_m_i[f.parent_joint] * f.placement).translation
    };
    let at = [eef("1_FR_eef"), eef("2_FL_eef")];
    let gripper = |_x: f64, _y: f64, k: usize| PoseTarget {
        position: PointTarget::hold(at[k] + Vec3::new(0.01, 0.0, 0.01)),
        orientation: fold[k],
    };
    let foot = PointTarget::hold(Vec3::new(0.19, -0.13, 0.05));
    let cases = [
        ("stance", WbcCommand::stance(&torso, fold), 4),
        (
            "single foot",
            WbcCommand::single_foot(&torso, locoman_model::Side::Right, foot, fold),
            3,
        ),
        (
            "single gripper",
            WbcCommand::single_gripper(
                &torso,
                locoman_model::Side::Left,
                &gripper(0.3, 0.15, 1),
                fold[0],
            ),
            3,
        ),
        (
            "bimanual",
            WbcCommand::bimanual(&torso, [gripper(0.3, -0.15, 0), gripper(0.3, 0.15, 1)]),
            2,
        ),
        (
            "locomotion",
            WbcCommand::locomotion(
                &torso,
                [false, true, true, false],
                [
                    Some(foot),
                    None,
                    None,
                    Some(PointTarget::hold(Vec3::new(-0.19, 0.13, 0.05))),
                ],
                fold,
            ),
            2,
        ),
        (
            "loco-manipulation",
            WbcCommand::loco_manipulation(&torso, [true; 4], [None; 4], fold),
            4,
        ),
    ];
    for (name, cmd, stance_feet) in cases {
        let out = wbc
            .compute(&q, &v, &cmd)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(out.contact_forces.len(), stance_feet, "{name}");
        assert_eq!(out.q_des.len(), 18, "{name}");
        assert!(out.tau_ff.iter().all(|t| t.is_finite()), "{name}");
    }
    let bimanual = WbcCommand::bimanual(&torso, [gripper(0.3, -0.15, 0), gripper(0.3, 0.15, 1)]);
    assert!(!bimanual.torso_tasks && bimanual.contacts == [false, false, true, true]);
    let loco = WbcCommand::locomotion(&torso, [true; 4], [None; 4], fold);
    assert_eq!(
        loco.gains.torso_position.kd, 10.0,
        "locomotion gains (Table V)"
    );
}
