//! `locoman teleop --input net` end to end, in real time: a client on loopback drives the
//! simulated robot into locomotion and forward, gets replies (refusals with reasons for bad
//! messages), reads the state stream, then goes silent and the watchdog brings the robot back
//! to stance. The live view serves its page and frames meanwhile. And the operator's authority
//! over e-stops: another client e-stops on the e-stop's own port, the state stream shows the
//! robot going down, only the operator's reset is taken, and the robot stands up slowly.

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
    let dir = std::env::temp_dir().join(format!("locoman-teleop-log-{}", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args([
            "teleop",
            "--input",
            "net",
            "--listen",
            &robot_addr,
            "--view",
            "127.0.0.1:0",
            "--estop-listen",
            "127.0.0.1:0",
        ])
        .args(["--duration", "9", "--out"])
        .arg(&dir)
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
    send("{oops");
    // Drive: after the 0.5 s settle, locomotion, then 0.15 m/s forward, fed at 20 Hz for 3.5 s.
    let mut replies = Vec::new();
    let mut states = Vec::new();
    let start = Instant::now();
    let mut seq = 10;
    let mut sent_bad = false;
    while start.elapsed() < Duration::from_millis(4500) {
        let t = start.elapsed().as_secs_f64();
        seq += 1;
        if t >= 0.6 && !sent_bad {
            sent_bad = true;
            // Once the robot stands (settled): an out-of-range velocity.
            send(r#"{"v":1,"seq":2,"cmd":{"type":"velocity","vx":9,"vy":0,"yaw_rate":0}}"#);
        }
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
    // The session's log: 9 s of ticks (its contents are checked in locoman-log's tests).
    let log = std::fs::metadata(dir.join("run.mcap")).expect("the session's run.mcap");
    assert!(log.len() > 200_000, "{} bytes", log.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn anyone_may_estop_but_only_the_operator_resets_and_the_robot_stands_up_slowly() {
    let port = 20000 + ((std::process::id() + 7) % 20000) as u16;
    let (robot_addr, estop_addr) = (
        format!("127.0.0.1:{port}"),
        format!("127.0.0.1:{}", port.wrapping_add(1).max(1024)),
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args(["teleop", "--input", "net", "--listen", &robot_addr])
        .args(["--no-view", "--estop-listen", &estop_addr])
        .args(["--duration", "12"])
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // The operator: the first client to be answered holds the lease.
    let operator = common::answered_client(&robot_addr, Duration::from_secs(20));
    let other = common::answered_client(&robot_addr, Duration::from_secs(5));
    let send = |c: &std::net::UdpSocket, to: &str, text: &str| {
        c.send_to(text.as_bytes(), to).unwrap();
    };
    send(
        &other,
        &robot_addr,
        r#"{"v":1,"seq":1,"subscribe":{"rate_hz":50}}"#,
    );
    let (mut states, mut replies, mut other_replies) = (Vec::new(), Vec::new(), Vec::new());
    // Keep the operator's lease and watchdog fresh for 2 s of standing.
    let beat = |seq: u64| format!(r#"{{"v":1,"seq":{seq},"cmd":{{"type":"heartbeat"}}}}"#);
    let mut seq = 10;
    let mut phase = |ms: u64, states: &mut Vec<serde_json::Value>, replies: &mut Vec<_>| {
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(ms) {
            seq += 1;
            send(&operator, &robot_addr, &beat(seq));
            common::receive_for(
                &operator,
                Duration::from_millis(20),
                &mut Vec::new(),
                replies,
            );
            common::receive_for(&other, Duration::from_millis(20), states, &mut Vec::new());
        }
    };
    phase(2000, &mut states, &mut replies);
    let standing = states.len();
    // The other client: it may not command, but it may e-stop (on the e-stop's own port).
    send(
        &other,
        &robot_addr,
        r#"{"v":1,"seq":2,"cmd":{"type":"request","mode":"locomotion"}}"#,
    );
    send(
        &other,
        &estop_addr,
        r#"{"v":1,"seq":3,"cmd":{"type":"estop"}}"#,
    );
    common::receive_for(
        &other,
        Duration::from_millis(100),
        &mut states,
        &mut other_replies,
    );
    phase(2500, &mut states, &mut replies);
    let down = states.len();
    send(
        &other,
        &robot_addr,
        r#"{"v":1,"seq":4,"cmd":{"type":"reset_estop"}}"#,
    );
    common::receive_for(
        &other,
        Duration::from_millis(100),
        &mut states,
        &mut other_replies,
    );
    phase(500, &mut states, &mut replies);
    let still_down = states.len();
    send(
        &operator,
        &robot_addr,
        r#"{"v":1,"seq":5,"cmd":{"type":"reset_estop"}}"#,
    );
    phase(5000, &mut states, &mut replies);
    let _ = child.kill();
    child.wait().unwrap();

    let reply = |rs: &[serde_json::Value], seq: u64| {
        rs.iter()
            .find(|r| r["seq"] == seq)
            .cloned()
            .unwrap_or_else(|| panic!("no reply {seq} in {rs:?}"))
    };
    let refused = reply(&other_replies, 2);
    assert!(
        refused["ok"] == false && refused["error"].as_str().unwrap().contains("operator"),
        "{refused}"
    );
    assert_eq!(reply(&other_replies, 3)["ok"], true, "the e-stop is taken");
    let refused = reply(&other_replies, 4);
    assert!(
        refused["ok"] == false && refused["error"].as_str().unwrap().contains("operator"),
        "{refused}"
    );
    assert_eq!(
        reply(&replies, 5)["ok"],
        true,
        "the operator's reset is taken"
    );
    let z = |s: &serde_json::Value| s["base"]["p"][2].as_f64().unwrap();
    assert!(
        states[..standing].iter().all(|s| s["estop"] == false),
        "standing first"
    );
    // During the e-stop the stream shows where the robot is: going down, not the last pose.
    let estopped = &states[standing..still_down];
    assert!(estopped.iter().skip(5).all(|s| s["estop"] == true));
    let lowest = estopped.iter().map(z).fold(f64::INFINITY, f64::min);
    assert!(lowest < 0.2, "the streamed base went down to {lowest:.3} m");
    assert!(
        states[down..still_down].iter().all(|s| s["estop"] == true),
        "another client's reset changes nothing"
    );
    // After the operator's reset: a slow stand-up, no jump, stance again.
    let after = &states[still_down..];
    let highest = after.iter().map(z).fold(0.0, f64::max);
    assert!(highest < 0.32, "no jump: the base rose to {highest:.3} m");
    let last = after.last().unwrap();
    assert!(z(last) > 0.25, "standing again: {last}");
    assert_eq!(last["estop"], false);
    assert!(last["mode"].as_str().unwrap().contains("stance"), "{last}");
}
