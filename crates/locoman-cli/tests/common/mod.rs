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

/// A UDP client of the teleop network stream at `robot` (20 ms read timeout), once the robot
/// answers a heartbeat; panics if it has not within `within`.
pub fn answered_client(robot: &str, within: std::time::Duration) -> std::net::UdpSocket {
    let client = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    client
        .set_read_timeout(Some(std::time::Duration::from_millis(20)))
        .unwrap();
    let mut buf = [0u8; 4096];
    let t0 = std::time::Instant::now();
    loop {
        client
            .send_to(br#"{"v":1,"seq":0,"cmd":{"type":"heartbeat"}}"#, robot)
            .unwrap();
        if client.recv(&mut buf).is_ok() {
            return client;
        }
        assert!(t0.elapsed() < within, "the robot never answered");
    }
}

/// Receives on a teleop stream `client` for `period`, sorting what arrives: state messages
/// into `states`, everything else (replies to commands) into `replies`.
pub fn receive_for(
    client: &std::net::UdpSocket,
    period: std::time::Duration,
    states: &mut Vec<serde_json::Value>,
    replies: &mut Vec<serde_json::Value>,
) {
    let mut buf = [0u8; 4096];
    let until = std::time::Instant::now() + period;
    while std::time::Instant::now() < until {
        if let Ok(n) = client.recv(&mut buf) {
            let v: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
            if v["type"] == "state" {
                states.push(v);
            } else {
                replies.push(v);
            }
        }
    }
}
