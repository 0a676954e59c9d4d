//! The committed bimanual stand-up (assets/bimanual/transitions.toml) reaches the seat, and its
//! sit-down ends level on four feet, in every robustness case the planner scores; the planner
//! itself runs and never returns worse than where it started.

use locoman_commander::BimanualTransitions;
use locoman_experiments::standup::{self, cem::CemSettings, SEAT_PITCH};
use locoman_model::assets;
use locoman_sim::Scene;

#[test]
fn the_committed_stand_up_reaches_the_seat_in_every_robustness_case() {
    let model = assets::locoman();
    let plan = BimanualTransitions::embedded(&model).unwrap();
    let scene = Scene::default();
    for (case, o) in standup::verify(&model, &plan, &scene).unwrap() {
        println!(
            "{case}: seated {}, final pitch {:.3} rad (max {:.3}), {:.3} s without contact, cost {:.3}, back on four feet {:?}",
            o.seated, o.final_pitch, o.max_pitch, o.flight_s, o.cost, o.back_on_feet
        );
        assert!(o.seated, "{case}: not seated");
        assert!(!o.trunk_contact, "{case}: the trunk touched the ground");
        assert!((o.final_pitch - SEAT_PITCH).abs() < 0.12, "{case}: {o:?}");
        assert!(o.max_pitch < SEAT_PITCH + 0.4, "{case}: overshoot {o:?}");
        assert!(o.flight_s < 0.35, "{case}: {} s in the air", o.flight_s);
        assert_eq!(
            o.back_on_feet,
            Some(true),
            "{case}: the sit-down did not end on four feet"
        );
    }
}

#[test]
fn one_generation_of_planning_keeps_the_committed_plan_or_better() {
    let model = assets::locoman();
    let start = BimanualTransitions::embedded(&model).unwrap();
    let scene = Scene::default();
    let settings = CemSettings {
        population: 2,
        elites: 1,
        generations: 1,
        ..CemSettings::default()
    };
    let mut heard = 0;
    let (plan, best) =
        standup::plan(&model, &start, &scene, &settings, 2, |_, _| heard += 1).unwrap();
    assert_eq!(heard, 1);
    plan.validate(&model).unwrap();
    let committed: Vec<f64> = standup::verify(&model, &start, &scene)
        .unwrap()
        .iter()
        .map(|(_, o)| o.cost)
        .collect();
    let worst = committed.iter().copied().fold(f64::MIN, f64::max);
    let mean = committed.iter().sum::<f64>() / committed.len() as f64;
    assert!(
        best.cost <= 0.5 * (worst + mean) + 1e-9,
        "{} vs the committed {}",
        best.cost,
        0.5 * (worst + mean)
    );
}
