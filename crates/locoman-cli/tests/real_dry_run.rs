//! `locoman real`: the dry run goes through pre-flight, stand-up, stance hold and e-stop against
//! the Go1 emulator (with loss and latency); without `--dry-run` or `--confirm` nothing is sent.

use std::process::Command;

#[test]
fn the_dry_run_stands_up_holds_and_estops_on_the_emulator() {
    let out = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args([
            "real",
            "--dry-run",
            "--hold",
            "1",
            "--loss",
            "0.1",
            "--latency",
            "0.003",
        ])
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "pre-flight: sensors plausible",
        "stood up in 3 s",
        "held stance",
        "e-stop: damping",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
}

#[test]
fn without_confirmation_nothing_is_sent() {
    let out = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args(["real"])
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("pre-flight checklist"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not confirmed"));
}
