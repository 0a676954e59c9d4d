//! `locoman real`: the dry run goes through pre-flight, stand-up, stance hold and e-stop against
//! the hardware-in-the-loop bench (with loss and latency); without `--dry-run` or `--confirm`
//! nothing is sent.

mod common;

use std::process::Command;

#[test]
fn the_dry_run_stands_up_holds_and_estops_on_the_emulator() {
    let _bench = common::one_bench_at_a_time();
    let dir = std::env::temp_dir().join(format!("locoman-real-dry-{}", std::process::id()));
    let args = [
        "real",
        "--dry-run",
        "--hold",
        "1",
        "--loss",
        "0.1",
        "--latency",
        "0.003",
    ];
    let out = common::locoman_ok(
        &[&args[..], &["--estop-listen", "127.0.0.1:0"]].concat(),
        &dir,
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "arm servos on",
        "servo bus:",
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

#[test]
fn an_estop_from_the_network_damps_the_robot_during_the_hold() {
    let _bench = common::one_bench_at_a_time();
    use std::net::UdpSocket;
    let port = 30000 + (std::process::id() % 20000) as u16;
    let addr = format!("127.0.0.1:{port}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_locoman"))
        .args([
            "real",
            "--dry-run",
            "--hold",
            "20",
            "--estop-listen",
            &addr,
            "--out",
        ])
        .arg(std::env::temp_dir().join(format!("locoman-real-estop-{}", std::process::id())))
        .env("RUST_BACKTRACE", "0")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The hold would last 20 s: stop it from the network once the stand-up is reported (read
    // from the output, not timed: a loaded machine may take longer to get there).
    use std::io::BufRead;
    let stdout = child.stdout.take().unwrap();
    let (lines_tx, lines_rx) = std::sync::mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            let _ = lines_tx.send(line);
        }
    });
    let mut text = String::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !text.contains("stood up in") {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match lines_rx.recv_timeout(left) {
            Ok(line) => {
                text.push_str(&line);
                text.push('\n');
            }
            Err(_) => panic!("the stand-up was never reported: {text}"),
        }
    }
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    client
        .set_read_timeout(Some(std::time::Duration::from_secs(1)))
        .unwrap();
    let mut buf = [0u8; 512];
    // The e-stop is idempotent: resent until it is answered.
    let n = (0..10)
        .find_map(|_| {
            client
                .send_to(br#"{"v":1,"seq":9,"cmd":{"type":"estop"}}"#, &addr)
                .unwrap();
            client.recv(&mut buf).ok()
        })
        .expect("a reply to the e-stop");
    assert!(String::from_utf8_lossy(&buf[..n]).contains(r#""ok":true"#));
    let status = child.wait().unwrap();
    reader.join().unwrap();
    text.extend(lines_rx.try_iter().map(|l| l + "\n"));
    assert!(status.success(), "{text}");
    assert!(
        text.contains("tripped during the hold: e-stop (from an operator input)"),
        "{text}"
    );
}

#[test]
fn the_rotor_only_emulators_still_run_the_protocol_but_refuse_a_mission() {
    let _bench = common::one_bench_at_a_time();
    let dir = std::env::temp_dir().join(format!("locoman-real-rotor-{}", std::process::id()));
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_locoman"))
            .args(["real", "--dry-run", "--no-physics", "--hold", "0.5"])
            .args(["--estop-listen", "127.0.0.1:0", "--out"])
            .arg(&dir)
            .args(extra)
            .env("RUST_BACKTRACE", "0")
            .output()
            .unwrap()
    };
    let out = run(&[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("rotor-only emulators") && text.contains("e-stop: damping"));
    let out = run(&["--mission", "tour"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs a body to balance"));
}
