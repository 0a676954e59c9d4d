//! A small client of LocoMan's network command stream (protocol v1, JSON over UDP).
//!
//! Start the robot side first, e.g. `locoman teleop --input net`, then
//! `cargo run --release -p locoman-teleop --example net_client [ROBOT_ADDR]`.
//! It subscribes to the state stream, asks for locomotion, trots forward at 0.1 m/s for 3 s
//! (sending the velocity at 20 Hz, which also feeds the watchdog), stops, returns to stance and
//! prints what the robot reports.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn main() -> std::io::Result<()> {
    let robot = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "127.0.0.1:7447".into());
    let socket = UdpSocket::bind("127.0.0.1:0")?;
    socket.set_read_timeout(Some(Duration::from_millis(10)))?;
    let mut seq = 0u64;
    let mut send = |cmd: &str| -> std::io::Result<()> {
        seq += 1;
        let msg = format!(r#"{{"v":1,"seq":{seq},{cmd}}}"#);
        socket.send_to(msg.as_bytes(), &robot).map(|_| ())
    };
    send(r#""subscribe":{"rate_hz":5}"#)?;
    let start = Instant::now();
    let mut buf = [0u8; 4096];
    while start.elapsed() < Duration::from_secs(8) {
        let t = start.elapsed().as_secs_f64();
        let cmd = match t {
            t if t < 0.5 => r#""cmd":{"type":"request","mode":"locomotion"}"#,
            t if t < 4.0 => r#""cmd":{"type":"velocity","vx":0.1,"vy":0.0,"yaw_rate":0.0}"#,
            t if t < 5.0 => r#""cmd":{"type":"velocity","vx":0.0,"vy":0.0,"yaw_rate":0.0}"#,
            t if t < 5.2 => r#""cmd":{"type":"request","mode":"stance"}"#,
            _ => r#""cmd":{"type":"heartbeat"}"#,
        };
        send(cmd)?;
        let until = Instant::now() + Duration::from_millis(50);
        while Instant::now() < until {
            if let Ok((n, _)) = socket.recv_from(&mut buf) {
                let text = String::from_utf8_lossy(&buf[..n]);
                // Print states and refusals; accepted replies are quiet.
                if text.contains(r#""type":"state""#) || text.contains(r#""ok":false"#) {
                    println!("{text}");
                }
            }
        }
    }
    Ok(())
}
