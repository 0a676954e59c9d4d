//! `locoman teleop --input net` end to end, in real time: a client on loopback drives the
//! simulated robot into locomotion and forward, gets replies (refusals with reasons for bad
//! messages), reads the state stream, then goes silent and the watchdog brings the robot back
//! to stance. The live view serves its page and frames meanwhile.

mod common;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn http_get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let mut body = String::new();
    s.read_to_string(&mut body).unwrap();
    body
}

#[test]
fn a_network_client_drives_the_robot_and_the_watchdog_stops_it() {
    let port = 20000 + (std::process::id() % 20000) as u16;
    let robot_addr = format!("127.0.0.1:{port}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args([
            "teleop",
            "--input",
            "net",
            "--listen",
            &robot_addr,
            "--view",
            "127.0.0.1:0",
        ])
        .args(["--duration", "9"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // The live view's address is printed first.
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let view = loop {
        line.clear();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "teleop ended early"
        );
        if let Some(rest) = line.split("http://").nth(1) {
            break rest.trim().trim_end_matches('/').to_string();
        }
    };
    std::thread::spawn(move || for _ in stderr.lines() {});
    // Wait for the robot to listen (replies to a heartbeat).
    let client = common::answered_client(&robot_addr, Duration::from_secs(20));
    let send = |text: &str| client.send_to(text.as_bytes(), &robot_addr).unwrap();
    send(r#"{"v":1,"seq":1,"subscribe":{"rate_hz":20}}"#);
    send(r#"{"v":1,"seq":2,"cmd":{"type":"velocity","vx":9,"vy":0,"yaw_rate":0}}"#);
    send("{oops");
    // Drive: after the 0.5 s settle, locomotion, then 0.15 m/s forward, fed at 20 Hz for 3.5 s.
    let mut replies = Vec::new();
    let mut states = Vec::new();
    let start = Instant::now();
    let mut seq = 10;
    while start.elapsed() < Duration::from_millis(4500) {
        let t = start.elapsed().as_secs_f64();
        seq += 1;
        let cmd = if t < 0.6 {
            r#"{"type":"heartbeat"}"#.to_string()
        } else if t < 0.8 {
            r#"{"type":"request","mode":"locomotion"}"#.to_string()
        } else {
            r#"{"type":"velocity","vx":0.15,"vy":0,"yaw_rate":0}"#.to_string()
        };
        send(&format!(r#"{{"v":1,"seq":{seq},"cmd":{cmd}}}"#));
        common::receive_for(
            &client,
            Duration::from_millis(50),
            &mut states,
            &mut replies,
        );
    }
    // Silence: the watchdog holds, then settles to stance.
    // (Replies in the silence are not looked at.)
    common::receive_for(
        &client,
        Duration::from_millis(3000),
        &mut states,
        &mut Vec::new(),
    );
    let page = http_get(&view, "/");
    let frames = http_get(&view, "/frames?from=0");
    child.wait().unwrap();

    let reply = |seq: u64| replies.iter().find(|r| r["seq"] == seq).cloned();
    let too_fast = reply(2).expect("a reply to the out-of-range velocity");
    assert_eq!(too_fast["ok"], false);
    assert!(
        too_fast["error"].as_str().unwrap().contains("vx"),
        "{too_fast}"
    );
    assert!(
        replies
            .iter()
            .any(|r| r["ok"] == false && r["error"].as_str().unwrap_or("").contains("malformed")),
        "{replies:?}"
    );
    let trotting: Vec<&serde_json::Value> = states
        .iter()
        .filter(|s| s["mode"] == "locomotion")
        .collect();
    assert!(trotting.len() > 20, "{} locomotion states", trotting.len());
    let x = |s: &serde_json::Value| s["base"]["p"][0].as_f64().unwrap();
    let moved = x(trotting.last().unwrap()) - x(states.first().unwrap());
    assert!(moved > 0.2, "moved {moved} m");
    let last = states.last().unwrap();
    assert_eq!(last["watchdog"], "settling", "{last}");
    assert!(last["mode"].as_str().unwrap().contains("stance"), "{last}");
    assert_eq!(last["velocity"][0], 0.0);
    assert!(
        page.contains("200 OK") && page.contains("<canvas"),
        "{}",
        &page[..200.min(page.len())]
    );
    assert!(
        frames.contains("\"frames\":[["),
        "{}",
        &frames[..200.min(frames.len())]
    );
}
