//! Shared by the command's end-to-end tests.
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs `locoman` with `args`, its run folder `--out dir`, without backtraces; asserts it
/// succeeded and returns its output.
pub fn locoman_ok(args: &[&str], dir: &std::path::Path) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args(args)
        .arg("--out")
        .arg(dir)
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Held by each test that runs a hardware-in-the-loop bench: the bench runs in real time, and
/// two at once on a two-core machine starve each other's servo bus.
pub static BENCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Takes [`BENCH`] (a test that panicked while holding it does not block the others).
pub fn one_bench_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    BENCH.lock().unwrap_or_else(|e| e.into_inner())
}
