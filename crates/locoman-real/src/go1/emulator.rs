//! A Go1 emulator on UDP: it plays the robot's side of the low-level protocol so that the
//! backend, the safety layer and `locoman real --dry-run` run without a robot.
//!
//! It decodes each command (a bad length or header is counted and ignored; a command with the
//! other CRC is counted and answered with the motors passive), advances twelve motor
//! models one command period (2 ms) — a rotor of inertia 0.02 kg·m² with viscous friction 0.2
//! N·m·s/rad, driven by the drive's PD law `τ = Kp (q* − q) + Kd (q̇* − q̇) + τ_ff` clipped to
//! the motor's torque — and answers with a state packet. It injects packet loss (each reply
//! dropped with a probability) and latency (replies held back). It models no body dynamics:
//! the IMU reads level and at rest, the feet carry a quarter of the weight each. It tests the
//! protocol and the loop, not the physics.

use super::codec::{CrcMode, LowCmd, LowState, MotorState, PacketError, MODE_SERVO};
use super::layout::MOTOR_SLOTS;
use rand::{RngExt, SeedableRng};
use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Emulator settings.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// Where the emulated robot listens (the real one: 192.168.123.10:8007).
    pub bind: SocketAddr,
    /// Probability that a reply is dropped.
    pub loss: f64,
    /// Reply latency, s.
    pub latency_s: f64,
    /// Random seed of the loss.
    pub seed: u64,
    /// Initial motor positions (12), rad: lying down by default.
    pub initial_q: [f64; 12],
    /// The CRC the emulated firmware accepts on commands (others are refused, as a robot
    /// that ignores them would).
    pub crc: CrcMode,
}

/// Motor angles of a Go1 lying on its belly (hip, thigh, calf per leg), rad:
/// [`LYING_LEG_Q`](locoman_model::assets::LYING_LEG_Q) on every leg.
pub const LYING_Q: [f64; 12] = {
    let l = locoman_model::assets::LYING_LEG_Q;
    [
        l[0], l[1], l[2], l[0], l[1], l[2], l[0], l[1], l[2], l[0], l[1], l[2],
    ]
};

impl Default for EmulatorConfig {
    fn default() -> Self {
        Self {
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            loss: 0.0,
            latency_s: 0.0,
            seed: 1,
            initial_q: LYING_Q,
            crc: CrcMode::Plain,
        }
    }
}

/// Counters of the emulator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EmulatorStats {
    /// Valid commands received.
    pub commands: u64,
    /// Packets refused (length, header, CRC, NaN).
    pub refused: u64,
    /// States sent.
    pub sent: u64,
    /// States dropped on purpose.
    pub dropped: u64,
}

/// The running emulator; stops when dropped.
pub struct Go1Emulator {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    stats: Arc<Mutex<EmulatorStats>>,
    motors: Arc<Mutex<[f64; 12]>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// Torque limits of the Go1 motors (hip, thigh, calf), N·m.
const EFFORT: [f64; 3] = [23.7, 23.7, 35.55];
const DT: f64 = 0.002;
const INERTIA: f64 = 0.02;
const FRICTION: f64 = 0.2;

impl Go1Emulator {
    /// Starts the emulator.
    pub fn start(config: EmulatorConfig) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(config.bind)?;
        socket.set_read_timeout(Some(Duration::from_millis(1)))?;
        let addr = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(Mutex::new(EmulatorStats::default()));
        let motors = Arc::new(Mutex::new(config.initial_q));
        let (flag, counters, shared) = (stop.clone(), stats.clone(), motors.clone());
        let thread = std::thread::spawn(move || {
            let mut rng = rand::rngs::StdRng::seed_from_u64(config.seed);
            let mut q = config.initial_q;
            let mut dq = [0.0f64; 12];
            let mut tau = [0.0f64; 12];
            let mut queue: VecDeque<(Instant, SocketAddr, Vec<u8>)> = VecDeque::new();
            let mut buf = [0u8; 2048];
            let start = Instant::now();
            while !flag.load(Ordering::Relaxed) {
                let now = Instant::now();
                while queue.front().is_some_and(|(due, _, _)| *due <= now) {
                    let (_, to, bytes) = queue.pop_front().expect("checked");
                    let _ = socket.send_to(&bytes, to);
                    counters.lock().map(|mut s| s.sent += 1).ok();
                }
                let (n, from) = match socket.recv_from(&mut buf) {
                    Ok(x) => x,
                    Err(_) => continue,
                };
                let cmd = match LowCmd::decode_with(&buf[..n], config.crc) {
                    Ok(cmd) => {
                        counters.lock().map(|mut s| s.commands += 1).ok();
                        cmd
                    }
                    // A well-formed command with the other CRC: the firmware ignores it but
                    // keeps answering, with its motors passive (what a robot whose firmware
                    // expects the other CRC does: states arrive, joints do not follow).
                    Err(PacketError::Crc { .. }) => {
                        counters.lock().map(|mut s| s.refused += 1).ok();
                        LowCmd::default()
                    }
                    Err(_) => {
                        counters.lock().map(|mut s| s.refused += 1).ok();
                        continue;
                    }
                };
                // Advance the motors one command period (4 substeps).
                for _ in 0..4 {
                    for i in 0..12 {
                        let m = &cmd.motors[i];
                        let t = if m.mode == MODE_SERVO {
                            (m.kp as f64) * (m.q as f64 - q[i])
                                + (m.kd as f64) * (m.dq as f64 - dq[i])
                                + m.tau as f64
                        } else {
                            0.0
                        };
                        let limit = EFFORT[i % 3];
                        tau[i] = t.clamp(-limit, limit);
                        let h = DT / 4.0;
                        dq[i] += h * (tau[i] - FRICTION * dq[i]) / INERTIA;
                        q[i] += h * dq[i];
                    }
                }
                if let Ok(mut m) = shared.lock() {
                    *m = q;
                }
                let mut motors = [MotorState::default(); MOTOR_SLOTS];
                for i in 0..12 {
                    motors[i] = MotorState {
                        mode: cmd.motors[i].mode,
                        q: q[i] as f32,
                        dq: dq[i] as f32,
                        tau_est: tau[i] as f32,
                        q_raw: q[i] as f32,
                        dq_raw: dq[i] as f32,
                        temperature: 30,
                        ..MotorState::default()
                    };
                }
                let state = LowState {
                    quaternion_wxyz: [1.0, 0.0, 0.0, 0.0],
                    gyro: [0.0; 3],
                    accel: [0.0, 0.0, 9.81],
                    rpy: [0.0; 3],
                    motors,
                    foot_force: [120; 4],
                    foot_force_est: [120; 4],
                    tick: start.elapsed().as_micros() as u32,
                    ..LowState::default()
                };
                if rng.random::<f64>() < config.loss {
                    counters.lock().map(|mut s| s.dropped += 1).ok();
                    continue;
                }
                let due = Instant::now() + Duration::from_secs_f64(config.latency_s);
                queue.push_back((due, from, state.encode().to_vec()));
            }
        });
        Ok(Self {
            addr,
            stop,
            stats,
            motors,
            thread: Some(thread),
        })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The counters so far.
    pub fn stats(&self) -> EmulatorStats {
        self.stats.lock().map(|s| *s).unwrap_or_default()
    }

    /// The emulated motor positions now (FR, FL, RR, RL × hip, thigh, calf), rad.
    pub fn motor_positions(&self) -> [f64; 12] {
        self.motors.lock().map(|m| *m).unwrap_or([f64::NAN; 12])
    }
}

impl Drop for Go1Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
