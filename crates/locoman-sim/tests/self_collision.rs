//! The stored self-collision exclusions of the built-in LocoMan hold: 100 000 fresh
//! configurations over the joint ranges (another seed than the list's) never make an excluded
//! pair penetrate, the pairs that do touch (an arm or a finger on its own thigh, the two grippers) stay
//! tested, and the simulator's model carries the list.

use locoman_sim::mujoco::MjtObj;
use locoman_sim::self_collision::{builtin_exclusions, touching_pairs};
use locoman_sim::CollisionQuery;

#[test]
fn no_excluded_pair_touches_within_the_joint_ranges() {
    let model = locoman_model::assets::locoman();
    let excluded = builtin_exclusions(&model);
    assert!(excluded.len() > 50, "{} pairs", excluded.len());
    let mut query = CollisionQuery::new(&model, false).unwrap();
    let touched = touching_pairs(&mut query, &model, 100_000, 2).unwrap();
    let mj = &query.mujoco().mj;
    let name = |b: usize| mj.id_to_name(MjtObj::mjOBJ_BODY, b).unwrap().to_string();
    let touched: Vec<(String, String)> = touched.iter().map(|&(a, b)| (name(a), name(b))).collect();
    for pair in &excluded {
        assert!(!touched.contains(pair), "excluded pair {pair:?} touched");
    }
    // What can touch is still tested.
    for pair in [
        ("1_FR_thigh", "1_FR_eef"),
        ("1_FR_eef", "2_FL_eef"),
        ("1_FR_thigh", "1_FR_eef_jaw_a"),
    ] {
        let pair = (pair.0.to_string(), pair.1.to_string());
        assert!(
            touched.contains(&pair),
            "{pair:?} never touched in the samples"
        );
        assert!(!excluded.contains(&pair));
    }
    // A gripper's two fingers never meet (their slides only open the gap), so they are not
    // tested against each other.
    let fingers = ("1_FR_eef_jaw_a".to_string(), "1_FR_eef_jaw_b".to_string());
    assert!(excluded.contains(&fingers));
}

#[test]
fn the_simulated_robot_excludes_the_stored_pairs() {
    let model = locoman_model::assets::locoman();
    let scene = locoman_sim::Scene::builtin("flat").unwrap();
    let robot = locoman_sim::SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    let mjcf = &robot.mujoco().mjcf;
    assert_eq!(
        mjcf.matches("<exclude ").count(),
        builtin_exclusions(&model).len()
    );
    assert!(mjcf.contains(r#"<exclude body1="base" body2="1_FR_thigh"/>"#));
    // A plain Go1 has no stored list.
    assert!(builtin_exclusions(&locoman_model::assets::go1()).is_empty());
}

/// The exclusions change no run: the tour's trot and single-gripper 6D motion (20 s, the WBIC
/// on the Kalman-filter estimate) end in the same state with and without them.
#[test]
fn excluding_the_pairs_changes_no_run() {
    let mission = include_str!("../../../assets/missions/tour.toml");
    let run = |exclude: bool| {
        let mut rig = locoman_runtime::testkit::MissionRig::new("flat", mission);
        let scene = locoman_sim::Scene::builtin("flat").unwrap();
        let config = locoman_sim::SimConfig {
            exclude_unreachable_self_contacts: exclude,
            ..scene.sim.clone()
        };
        rig.robot = locoman_sim::SimRobot::new(&rig.model, config, &scene).unwrap();
        let dt = locoman_robot::Robot::control_dt(&rig.robot);
        for _ in 0..(20.0 / dt) as usize {
            rig.tick();
        }
        locoman_robot::GroundTruthSource::ground_truth(&rig.robot)
            .q
            .clone()
    };
    let (with, without) = (run(true), run(false));
    let worst = with
        .iter()
        .zip(&without)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(worst < 1e-9, "the runs differ by {worst}");
}
