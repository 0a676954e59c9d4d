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
    let child = Command::new(env!("CARGO_BIN_EXE_locoman"))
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
    // Stand-up takes 3.5 s; the hold would last 20 s: stop it from the network at about 5 s.
    std::thread::sleep(std::time::Duration::from_secs(5));
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    client
        .set_read_timeout(Some(std::time::Duration::from_secs(1)))
        .unwrap();
    client
        .send_to(br#"{"v":1,"seq":9,"cmd":{"type":"estop"}}"#, &addr)
        .unwrap();
    let mut buf = [0u8; 512];
    let n = client.recv(&mut buf).expect("a reply to the e-stop");
    assert!(String::from_utf8_lossy(&buf[..n]).contains(r#""ok":true"#));
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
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
