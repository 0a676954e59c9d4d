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

/// The simulator's model leaves exactly the stored pairs untested, through contact bitmasks
/// (no `<exclude>` entries, which MuJoCo scans linearly for every candidate pair): for every
/// two robot bodies with geoms that are not parent and child, MuJoCo's bitmask filter
/// (`contype₁ & conaffinity₂ || contype₂ & conaffinity₁`) passes every geom pair of a kept
/// pair and none of an excluded one, and the floor still meets every robot geom.
#[test]
fn the_simulated_robot_excludes_the_stored_pairs() {
    let model = locoman_model::assets::locoman();
    let excluded = builtin_exclusions(&model);
    let scene = locoman_sim::Scene::builtin("flat").unwrap();
    let robot = locoman_sim::SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    let mj = &robot.mujoco().mj;
    assert!(!robot.mujoco().mjcf.contains("<exclude "));
    assert_eq!(mj.nexclude(), 0);
    let (body, ct, ca) = (mj.geom_bodyid(), mj.geom_contype(), mj.geom_conaffinity());
    let (parent, weld) = (mj.body_parentid(), mj.body_weldid());
    let name = |b: i32| {
        mj.id_to_name(MjtObj::mjOBJ_BODY, b as usize)
            .unwrap()
            .to_string()
    };
    let floor = mj.name_to_id(MjtObj::mjOBJ_GEOM, "floor").unwrap();
    let meets = |g1: usize, g2: usize| ct[g1] & ca[g2] != 0 || ct[g2] & ca[g1] != 0;
    let (mut kept, mut dropped) = (0, 0);
    for g1 in 0..mj.ngeom() as usize {
        if g1 != floor {
            assert!(meets(g1, floor), "{} misses the floor", name(body[g1]));
        }
        for g2 in g1 + 1..mj.ngeom() as usize {
            let (b1, b2) = (body[g1], body[g2]);
            let welded_parent = |b: i32| weld[parent[weld[b as usize] as usize] as usize];
            let related = weld[b1 as usize] == weld[b2 as usize]
                || welded_parent(b1) == weld[b2 as usize]
                || welded_parent(b2) == weld[b1 as usize];
            if b1 == 0 || b2 == 0 || related {
                continue;
            }
            let (n1, n2) = (name(b1), name(b2));
            let is_excluded = excluded.contains(&(n1.clone(), n2.clone()))
                || excluded.contains(&(n2.clone(), n1.clone()));
            assert_eq!(meets(g1, g2), !is_excluded, "{n1} – {n2}");
            if is_excluded {
                dropped += 1
            } else {
                kept += 1
            }
        }
    }
    assert!(
        dropped >= excluded.len() && kept > 100,
        "{kept} kept, {dropped} dropped"
    );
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
