//! A bounded piece of the robustness sweep (the whole one is `locoman robustness`, about a
//! minute on two cores): the trot at 0.3 m/s survives a 5 N·s push from its left, which tipped
//! it over before the torso target was leashed to the torso, and the stance one from behind;
//! the summary folds them into goal rows.

use locoman_experiments::robustness::{markdown, run_all, summarise, Case, Mode, SweepFault};

#[test]
fn the_trot_and_the_stance_survive_5_n_s_pushes_and_the_summary_says_so() {
    let push = |heading: f64| SweepFault::Push {
        impulse: 5.0,
        heading,
    };
    let cases = [
        Case {
            mode: Mode::Trot,
            fault: push(std::f64::consts::FRAC_PI_2),
            seed: 1,
        },
        Case {
            mode: Mode::Stance,
            fault: push(std::f64::consts::PI),
            seed: 1,
        },
    ];
    let results: Vec<_> = run_all(&cases, 2, &|_| {})
        .into_iter()
        .map(|r| r.unwrap())
        .collect();
    for r in &results {
        println!("{r:?}");
        assert!(r.survived, "{:?}: {:?}", r.case, r.failure);
        assert!(
            r.worst_tilt_rad < 0.2,
            "{:?}: tilt {}",
            r.case,
            r.worst_tilt_rad
        );
        assert!(
            r.recovery_s.is_some_and(|s| s < 3.0),
            "{:?} recovered",
            r.case
        );
    }
    let rows = summarise(&results);
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r.goal == Some(true) && r.survived == 1));
    let table = markdown(&rows);
    assert!(
        table.contains("| trot 0.3 m/s | push 5 N·s | 1/1 |"),
        "{table}"
    );
}
