//! Teleoperation of the real backend on the hardware-in-the-loop bench, over the network
//! stream, through the one checked command path: the client trots the robot, e-stops it (the
//! safety layer latches damping) and resets the e-stop (a slow stand-up, then the runtime starts
//! afresh). A test binary of its own: the bench runs in real time.

mod common;
use std::io::{BufRead, BufReader};

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_network_client_trots_estops_and_resets_the_real_backend() {
    let port = 21000 + (std::process::id() % 20000) as u16;
    let robot_addr = format!("127.0.0.1:{port}");
    let dir = std::env::temp_dir().join(format!("locoman-real-teleop-{}", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args([
            "real",
            "--dry-run",
            "--input",
            "net",
            "--listen",
            &robot_addr,
        ])
        .args([
            "--duration",
            "16",
            "--estop-listen",
            "127.0.0.1:0",
            "--csv",
            "--out",
        ])
        .arg(&dir)
        .env("RUST_BACKTRACE", "0")
        .stderr(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let said = std::thread::spawn(move || stderr.lines().map_while(Result::ok).collect::<Vec<_>>());
    // The stream opens after the pre-flight and the stand-up.
    let client = common::answered_client(&robot_addr, Duration::from_secs(40));
    let send = |text: &str| client.send_to(text.as_bytes(), &robot_addr).unwrap();
    send(r#"{"v":1,"seq":1,"subscribe":{"rate_hz":20}}"#);
    let mut states: Vec<serde_json::Value> = Vec::new();
    let mut replies: Vec<serde_json::Value> = Vec::new();
    let start = Instant::now();
    let mut seq = 10u64;
    // 0–0.8 s heartbeats (the runtime settles), locomotion, 0.15 m/s to 3.5 s, stop, stance at
    // 4.5 s, heartbeats, e-stop at 6.5 s, reset at 7.5 s, heartbeats to the end.
    while start.elapsed() < Duration::from_millis(11_000) {
        let t = start.elapsed().as_secs_f64();
        seq += 1;
        let cmd = match t {
            t if t < 0.8 => r#"{"type":"heartbeat"}"#,
            t if t < 1.0 => r#"{"type":"request","mode":"locomotion"}"#,
            t if t < 3.5 => r#"{"type":"velocity","vx":0.15,"vy":0,"yaw_rate":0}"#,
            t if t < 4.5 => r#"{"type":"velocity","vx":0,"vy":0,"yaw_rate":0}"#,
            t if t < 4.7 => r#"{"type":"request","mode":"stance"}"#,
            t if (6.5..6.6).contains(&t) => r#"{"type":"estop"}"#,
            t if (7.5..7.6).contains(&t) => r#"{"type":"reset_estop"}"#,
            _ => r#"{"type":"heartbeat"}"#,
        };
        send(&format!(r#"{{"v":1,"seq":{seq},"cmd":{cmd}}}"#));
        common::receive_for(
            &client,
            Duration::from_millis(50),
            &mut states,
            &mut replies,
        );
    }
    let out = child.wait_with_output().unwrap();
    let said = said.join().unwrap().join("\n");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{said}");
    assert!(
        states.iter().any(|s| s["mode"] == "locomotion"),
        "it trotted"
    );
    assert!(states.iter().any(|s| s["estop"] == true), "e-stopped");
    assert!(said.contains("e-stop reset: standing up slowly"), "{said}");
    assert!(text.contains("teleoperation:"), "{text}");
    assert!(!text.contains("tripped during"), "{text}");
    let estop_ok = replies
        .iter()
        .any(|r| r["ok"] == true && r["seq"].as_u64().is_some());
    assert!(estop_ok, "{replies:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    println!("teleop on the HIL bench: {summary}");
    // Back up after the reset: the true base height at the end of the log.
    let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    let z = header.iter().position(|h| *h == "true_base_z").unwrap();
    let last: Vec<&str> = log.lines().last().unwrap().split(',').collect();
    let z_end: f64 = last[z].parse().unwrap();
    assert!(z_end > 0.24, "standing again at the end: base at {z_end} m");
}
