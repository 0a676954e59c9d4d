//! Kinematics of LocoMan against the analytic figures of the reference spec (§2.8–2.9).

use locoman_dynamics::algorithm::kinematics;
use locoman_dynamics::Data;
use locoman_model::assets;
use locoman_model::spatial::Vec3;

fn pose(q_legs: [f64; 3], right_arm: [f64; 3], left_arm: [f64; 3]) -> Vec<f64> {
    let mut q = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    q.extend(q_legs);
    q.extend(right_arm);
    q.extend(q_legs);
    q.extend(left_arm);
    q.extend(q_legs);
    q.extend(q_legs);
    q
}

#[test]
fn standing_pose_puts_feet_under_the_thighs() {
    let model = assets::locoman();
    let mut data = Data::new(&model);
    let q = pose([0.0, 0.9, -1.8], [0.0; 3], [0.0; 3]);
    kinematics::forward_kinematics(&model, &mut data, &q).unwrap();
    kinematics::update_frame_placements(&model, &mut data);
    for (foot, x, y) in [
        ("1_FR_foot", 0.1881, -0.12675),
        ("2_FL_foot", 0.1881, 0.12675),
        ("3_RR_foot", -0.1881, -0.12675),
        ("4_RL_foot", -0.1881, 0.12675),
    ] {
        let p = data.o_m_f[model.frame_id(foot).unwrap()].translation;
        assert!((p - Vec3::new(x, y, -0.26481)).amax() < 1e-5, "{foot}: {p}");
    }
}

#[test]
fn folded_and_hanging_arms() {
    let model = assets::locoman();
    let mut data = Data::new(&model);
    for (arm, right, left, expected_r, expected_l) in [
        (
            "folded",
            [-std::f64::consts::PI, -0.05, 0.0],
            [-std::f64::consts::PI, 0.05, 0.0],
            Vec3::new(0.0177, -0.0373, 0.170),
            Vec3::new(0.0177, 0.0373, 0.170),
        ),
        (
            "hanging",
            [0.0; 3],
            [0.0; 3],
            Vec3::new(0.0177, -0.033, -0.108),
            Vec3::new(0.0177, 0.033, -0.108),
        ),
    ] {
        let q = pose([0.0, 0.9, -1.8], right, left);
        kinematics::forward_kinematics(&model, &mut data, &q).unwrap();
        kinematics::update_frame_placements(&model, &mut data);
        for (foot, eef, expected) in [
            ("1_FR_foot", "1_FR_eef", expected_r),
            ("2_FL_foot", "2_FL_eef", expected_l),
        ] {
            let f = data.o_m_f[model.frame_id(foot).unwrap()];
            let e = data.o_m_f[model.frame_id(eef).unwrap()];
            let in_foot = f.act_inv_point(&e.translation);
            assert!((in_foot - expected).amax() < 6e-4, "{arm} {eef}: {in_foot}");
        }
    }
}
