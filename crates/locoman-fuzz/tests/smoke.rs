//! The bounded version of `cargo xtask fuzz` that CI runs: 10,000 generated inputs per target
//! without a panic or a broken promise, and every committed regression input replayed.

use locoman_fuzz::{run, run_one, Target};

#[test]
fn ten_thousand_inputs_per_target_break_nothing() {
    // The targets' panics are caught and counted; the default hook would print each one.
    std::panic::set_hook(Box::new(|_| {}));
    for t in Target::ALL {
        let report = run(t, 10_000, 7, &|_| {});
        assert_eq!(
            report.failed,
            0,
            "{}: {:?}",
            t.name(),
            report
                .failures
                .iter()
                .map(|(why, input)| (why, String::from_utf8_lossy(&input[..input.len().min(200)])))
                .collect::<Vec<_>>()
        );
        // The mutations reach both sides: some inputs parse, some are refused.
        assert!(report.refused > 0, "{}: nothing refused", t.name());
        assert!(report.accepted > 0, "{}: nothing parsed", t.name());
    }
}

#[test]
fn the_committed_regression_inputs_break_nothing() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("regressions");
    let mut replayed = 0;
    for t in Target::ALL {
        let Ok(dir) = std::fs::read_dir(root.join(t.name())) else {
            continue;
        };
        for file in dir.flatten() {
            let input = std::fs::read(file.path()).unwrap();
            assert!(
                run_one(t, &input).is_ok(),
                "{}: {}",
                t.name(),
                file.path().display()
            );
            replayed += 1;
        }
    }
    assert!(
        replayed > 0,
        "no regression inputs under {}",
        root.display()
    );
}
