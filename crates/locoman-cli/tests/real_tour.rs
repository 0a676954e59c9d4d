//! The demo tour through the real backend on the hardware-in-the-loop bench, in a test binary
//! of its own: the bench runs in real time at 500 Hz, and sharing two cores with other tests'
//! benches would starve its servo bus (on the robot, the servos are their own hardware).

mod common;

/// The demo tour — every mode, the bimanual stand-up and sit-down included — through the real
/// backend's code (Go1 codec and UDP link at 500 Hz, servo bus, safety layer) on the
/// hardware-in-the-loop bench.
#[test]
fn the_tour_runs_through_the_real_backend_on_the_hil_bench() {
    let dir = std::env::temp_dir().join(format!("locoman-real-tour-{}", std::process::id()));
    let out = common::locoman_ok(
        &[
            "real",
            "--dry-run",
            "--mission",
            "tour",
            "--report",
            "--estop-listen",
            "127.0.0.1:0",
        ],
        &dir,
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("final mode stance"), "{text}");
    assert!(!text.contains("tripped during"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // On an idle machine no tick is refused (docs/real.md). A loaded one delays state packets:
    // the ticks without a fresh state are counted, and a handful of ticks may then be refused
    // (the last safe command stands); a run of refusals would end in damping and fail below.
    let refused = summary["refused_ticks"].as_u64().unwrap();
    assert!(refused <= 10, "{summary}");
    println!("tour on the HIL bench: {summary}");
    assert_eq!(summary["torso_contact"], false, "{summary}");
    assert!(
        summary["min_base_height_m"].as_f64().unwrap() > 0.15,
        "{summary}"
    );
    assert!(summary["simulated_s"].as_f64().unwrap() > 55.0, "{summary}");
    // The run's log (read back in locoman-log's tests and by `cargo xtask test`'s interop check).
    assert!(std::fs::metadata(dir.join("run.mcap")).unwrap().len() > 1_000_000);
    assert!(!dir.join("log.csv").exists(), "log.csv only with --csv");
    // The report, from the bench's ground truth and the runtime's records.
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(page.contains("bimanual") && page.contains("real backend"));
}
