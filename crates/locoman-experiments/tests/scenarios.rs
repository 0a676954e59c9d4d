//! The paper's real-world tasks in MuJoCo (§V-E), each judged by its physical criterion: the
//! drawer opens ≥ 10 cm, the door ≥ 30°, the item comes out from under the 0.09 m cabinet gap in
//! the jaws (also after crawling under a 0.25 m bed to the cabinet), the cube stays in the jaws
//! while trotting ≥ 0.5 m, seated upright both grippers lift
//! a bar off its hooks about 1 m up. No torso contact, no refused controller tick, upright
//! throughout (seated: on the rear legs, the trunk clear). All on the real robot's actuators
//! (the cloth socks too, since the jaw servo closes onto a goal past its stop). The crawl
//! crouches to the bed it measures, so a bed 1.5 cm lower passes; with the old fixed crouch
//! the robot gets stuck and the run stops with the reason; a bed too low to pass stops it at
//! once. The door script opens a door five times heavier.
//! Seated, both grippers pull two cloth socks off their pegs and hoist a basket with a rope,
//! hand over hand (also a heavier one); a cup of balls is poured into a
//! glass, also when the glass has moved. The
//! charger goes into a socket with 0.8 mm of clearance a side, also with the socket moved 3 cm,
//! and the drawer opens with its handle 3 cm higher or lower (their scripts react to what they
//! measure).

use locoman_experiments::scenarios::{
    run_scenario, run_scenario_with, scenario, Scenario, ScenarioResult, SCENARIOS,
};
use locoman_sim::ActuatorModel;

fn check(name: &str, final_mode: &str) -> f64 {
    let s = scenario(name).unwrap();
    let r = run_scenario(&s, &mut |_, _| {}).unwrap();
    println!("{name}: {r:?}");
    assert!(r.passed, "{name}: {} not met: {r:?}", s.criterion);
    let upright = if s.seated { 2.0 } else { 0.1 };
    assert!(!r.body_contact && r.worst_tilt_rad < upright, "{r:?}");
    assert_eq!(r.refused_ticks, 0, "{r:?}");
    assert_eq!(r.final_mode, final_mode);
    r.measure
}

/// Scenario `name` with its scene text edited (each `(from, to)` replaced, `from` present).
fn edited(name: &str, edits: &[(&str, &str)]) -> Scenario {
    let mut s = scenario(name).unwrap();
    let mut scene = s.scene.to_string();
    for (from, to) in edits {
        assert!(scene.contains(from), "{name}: no `{from}` in the scene");
        scene = scene.replace(from, to);
    }
    s.scene = Box::leak(scene.into_boxed_str());
    s
}

/// Runs scenario `name` with its scene text edited ([`edited`]), and checks that it passed
/// without a refused tick.
fn passes_with(name: &str, edits: &[(&str, &str)]) -> ScenarioResult {
    let r = run_scenario(&edited(name, edits), &mut |_, _| {}).unwrap();
    println!("{edits:?}: {r:?}");
    assert!(r.passed, "{name} with {edits:?}: {r:?}");
    assert_eq!(r.refused_ticks, 0, "{r:?}");
    r
}

#[test]
fn the_right_gripper_opens_the_sliding_drawer_by_10_cm() {
    let open = check("drawer", "stance");
    assert!(open >= 0.10, "{open}");
}

/// The drawer's handle 3 cm higher or lower than the script was written for (the whole chest
/// moved): its reactive steps find the handle where they measure it.
#[test]
fn the_drawer_script_finds_a_handle_3_cm_higher_or_lower() {
    let original = "pos = [0.52, -0.16, 0.15]";
    for moved in ["pos = [0.52, -0.16, 0.18]", "pos = [0.52, -0.16, 0.12]"] {
        let open = passes_with("drawer", &[(original, moved)]).measure;
        assert!(open >= 0.10, "{moved}: {open}");
    }
}

#[test]
fn the_right_gripper_swings_the_door_open_by_30_degrees() {
    let open = check("door", "stance");
    assert!(open >= 30f64.to_radians(), "{open}");
}

#[test]
fn the_gripper_brings_an_item_out_from_under_a_0_09_m_gap() {
    let held = check("cabinet_grasp", "single_gripper_right");
    assert!(held <= 0.025, "{held}");
}

#[test]
fn after_crawling_under_a_0_25_m_bed_the_gripper_takes_an_item_from_under_a_0_09_m_gap() {
    let held = check("crawl_and_grasp", "single_gripper_right");
    assert!(held <= 0.025, "{held}");
}

#[test]
fn loco_manipulation_carries_a_cube_while_trotting() {
    let farthest = check("carry", "loco_manipulation");
    assert!(farthest <= 0.025, "{farthest}");
}

#[test]
fn seated_upright_both_grippers_lift_a_bar_about_1_m_up() {
    let lifted = check("bimanual_grasp", "bimanual");
    assert!(lifted >= 0.03, "{lifted}");
}

#[test]
fn the_right_gripper_plugs_a_charger_into_a_socket_with_0_8_mm_of_clearance() {
    let depth = check("charger", "stance");
    assert!(depth >= 0.01, "{depth}");
}

/// The socket 3 cm to the left and 3 cm lower, or 3 cm to the right and higher, than the
/// script was written for: its reactive steps line the charger up by what they measure.
#[test]
fn the_charger_script_finds_a_socket_moved_by_3_cm() {
    let original = "pos = [0.46, -0.16, 0.14]";
    for moved in ["pos = [0.46, -0.13, 0.11]", "pos = [0.46, -0.19, 0.17]"] {
        let depth = passes_with("charger", &[(original, moved)]).measure;
        assert!(depth >= 0.01, "{moved}: {depth}");
    }
}

/// The door five times heavier, and its hinge five times stiffer to turn.
#[test]
fn the_door_script_opens_a_heavier_door() {
    let heavier = [("damping = 0.2", "damping = 1.0\nmass = 1.5")];
    let open = passes_with("door", &heavier).measure;
    assert!(open >= 30f64.to_radians(), "{open}");
}

#[test]
fn seated_upright_both_grippers_pull_two_socks_off_their_pegs_about_1_m_up() {
    let held = check("socks", "bimanual");
    assert_eq!(held, 2.0);
}

/// Seated upright on the real robot's actuators, the grippers hoist a basket hand over hand
/// (Fig. 10a): each hauls the rope alone in turn, one always holding it, so that it never
/// slips back by 2 cm; also a basket 20 % heavier. What cannot be hoisted fails the run: on the
/// real actuators a 1.5 kg basket is beyond the arm servos (14.7 N of weight, where 1 N·m at
/// joint 1 pulls a few newtons at the gripper); on the ideal ones, whose jaws squeeze with
/// 1.3 N a finger, a 0.45 kg basket slips through them (3.9 N of friction at μ = 1.5 on the
/// 25 mm rope, less the pulley's 0.2 N, for 4.4 N of weight).
#[test]
fn seated_upright_the_grippers_hoist_a_basket_hand_over_hand() {
    let up = check("hoisting", "bimanual");
    assert!(up >= 0.10, "{up}");
    let heavier = [("mass = 0.25 }", "mass = 0.3 }")];
    let up = passes_with("hoisting", &heavier).measure;
    assert!(up >= 0.10, "{up}");
    let with_basket =
        |kg: &str| edited("hoisting", &[("mass = 0.25 }", &format!("mass = {kg} }}"))]);
    let r = run_scenario(&with_basket("1.5"), &mut |_, _| {}).unwrap();
    assert!(!r.passed && r.measure < 0.05, "{r:?}");
    let r = run_scenario_with(&with_basket("0.45"), ActuatorModel::Ideal, &mut |_, _| {}).unwrap();
    assert!(!r.passed && r.measure < 0.05, "{r:?}");
}

#[test]
fn the_right_gripper_pours_the_balls_of_a_cup_into_a_glass() {
    let share = check("pouring", "single_gripper_right");
    assert!(share >= 0.8, "{share}");
}

/// The glass and its stand 3 cm further forward and 2 cm to the left: the pour follows it.
#[test]
fn the_pouring_script_follows_a_glass_moved_by_3_cm() {
    let (stand, glass) = ("pos = [0.40, -0.113, 0.02]", "pos = [0.40, -0.113, 0.04]");
    let moved = [
        (stand, "pos = [0.43, -0.093, 0.02]"),
        (glass, "pos = [0.43, -0.093, 0.04]"),
    ];
    let share = passes_with("pouring", &moved).measure;
    assert!(share >= 0.8, "{share}");
}

#[test]
fn every_scenario_has_a_valid_scene_and_mission_and_unknown_names_are_refused() {
    for s in SCENARIOS {
        locoman_sim::Scene::from_toml(s.scene).unwrap();
        locoman_commander::Mission::from_toml(s.mission).unwrap();
    }
    assert!(scenario("moonwalk")
        .unwrap_err()
        .to_string()
        .contains("drawer"));
}

/// The crawl's bed with its underside at `underside` m (0.25 in the scene).
fn crawl_under(underside: f64) -> Scenario {
    let mut s = scenario("crawl_and_grasp").unwrap();
    let original = "pos = [0.9, 0.0, 0.27]";
    assert!(s.scene.contains(original));
    let lower = s
        .scene
        .replace(original, &format!("pos = [0.9, 0.0, {}]", underside + 0.02));
    s.scene = Box::leak(lower.into_boxed_str());
    s
}

/// A bed 1.5 cm lower than the crawl was first scripted for: the script measures the bed's
/// underside and crouches 1.5 cm lower, and the crawl and the grasp go through.
#[test]
fn the_crawl_crouches_under_a_bed_1_5_cm_lower() {
    let s = crawl_under(0.235);
    let r = run_scenario(&s, &mut |_, _| {}).unwrap();
    println!("{r:?}");
    assert!(r.passed && !r.body_contact, "{r:?}");
    assert_eq!(r.refused_ticks, 0, "{r:?}");
}

/// The same lower bed with the old fixed crouch (0.18 m): the trunk hits it, and the run stops
/// there with the reason (the shapes that touched) instead of running on.
#[test]
fn a_robot_stuck_under_a_lower_bed_aborts_with_the_reason() {
    let mut s = crawl_under(0.235);
    s.crouch = None;
    let fixed = s.mission.replacen(
        "request = \"locomotion\"",
        "request = \"locomotion\"\nheight = 0.18",
        1,
    );
    s.mission = Box::leak(fixed.into_boxed_str());
    let r = run_scenario(&s, &mut |_, _| {}).unwrap();
    println!("{r:?}");
    assert!(!r.passed);
    let reason = r.aborted.expect("the run stops");
    assert!(reason.contains("bed_top"), "{reason}");
}

/// A bed lower than the robot can crouch under: the run stops before the robot moves, saying so.
#[test]
fn a_bed_too_low_to_crawl_under_stops_the_run_at_once() {
    let r = run_scenario(&crawl_under(0.21), &mut |_, _| {}).unwrap();
    println!("{r:?}");
    assert!(!r.passed && !r.body_contact);
    let reason = r.aborted.expect("the run stops");
    assert!(reason.contains("does not fit"), "{reason}");
}

/// Scenarios run on several threads give exactly what they give one after the other: each run
/// builds its own simulator and controller (issue #17's sweeps on every core).
#[test]
fn scenario_results_do_not_depend_on_the_thread_count() {
    use locoman_experiments::parallel::map_in_order;
    let list = [
        scenario("bimanual_grasp").unwrap(),
        scenario("carry").unwrap(),
    ];
    let run = |threads| {
        map_in_order(&list, threads, &|_| {}, |_, s| {
            format!("{:?}", run_scenario(s, &mut |_, _| {}).unwrap())
        })
    };
    assert_eq!(run(2), run(1));
}
