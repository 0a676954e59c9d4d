//! A small client of LocoMan's network command stream (protocol v1, JSON over UDP), written
//! with the crate's own message types: `ClientMessage` and `OperatorCommand` out, `Reply` and
//! `StateMessage` in.
//!
//! Start the robot side first, e.g. `locoman teleop --input net`, then
//! `cargo run --release -p locoman-teleop --example net_client [ROBOT_ADDR] [SECONDS]`.
//! It subscribes to the state stream, asks for locomotion, trots forward at 0.1 m/s (sending the
//! velocity at 20 Hz, which also feeds the watchdog), stops, returns to stance and prints what
//! the robot reports. It exits non-zero if the robot never answered.

use locoman_commander::Mode;
use locoman_teleop::net::{ClientMessage, Reply, StateMessage, Subscribe, PROTOCOL_VERSION};
use locoman_teleop::OperatorCommand;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let robot = args.next().unwrap_or_else(|| "127.0.0.1:7447".into());
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(8.0);
    let socket = UdpSocket::bind("127.0.0.1:0")?;
    socket.set_read_timeout(Some(Duration::from_millis(10)))?;
    let mut seq = 0u64;
    let mut send = |cmd: Option<OperatorCommand>, subscribe: Option<Subscribe>| {
        seq += 1;
        let message = ClientMessage {
            v: PROTOCOL_VERSION,
            seq,
            cmd,
            human: None,
            subscribe,
        };
        let bytes = serde_json::to_vec(&message).expect("a message serialises");
        socket.send_to(&bytes, &robot).map(|_| ())
    };
    send(None, Some(Subscribe { rate_hz: 5.0 }))?;
    let velocity = |vx: f64| OperatorCommand::Velocity {
        vx,
        vy: 0.0,
        yaw_rate: 0.0,
    };
    let (start, mut buf, mut heard) = (Instant::now(), [0u8; 4096], 0usize);
    while start.elapsed().as_secs_f64() < seconds {
        // The script, scaled to the run's length: trot from 1/16 to 1/2, stop, then stance.
        let f = start.elapsed().as_secs_f64() / seconds;
        let cmd = match f {
            f if f < 0.0625 => OperatorCommand::Request {
                mode: Mode::Locomotion,
            },
            f if f < 0.5 => velocity(0.1),
            f if f < 0.625 => velocity(0.0),
            f if f < 0.65 => OperatorCommand::Request { mode: Mode::Stance },
            _ => OperatorCommand::Heartbeat,
        };
        send(Some(cmd), None)?;
        let until = Instant::now() + Duration::from_millis(50);
        while Instant::now() < until {
            let Ok((n, _)) = socket.recv_from(&mut buf) else {
                continue;
            };
            heard += 1;
            // States and refusals are printed; accepted replies are quiet.
            if let Ok(state) = serde_json::from_slice::<StateMessage>(&buf[..n]) {
                println!(
                    "t {:6.2} s  {:24} base ({:.3}, {:.3}, {:.3})  watchdog {}",
                    state.t,
                    state.mode,
                    state.base.p[0],
                    state.base.p[1],
                    state.base.p[2],
                    state.watchdog
                );
            } else if let Ok(reply) = serde_json::from_slice::<Reply>(&buf[..n]) {
                if !reply.ok {
                    println!(
                        "refused #{}: {}",
                        reply.seq,
                        reply.error.unwrap_or_default()
                    );
                }
            }
        }
    }
    if heard == 0 {
        return Err(
            format!("no answer from {robot}: is `locoman teleop --input net` running?").into(),
        );
    }
    Ok(())
}
