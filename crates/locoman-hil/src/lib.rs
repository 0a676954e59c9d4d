//! # locoman-hil
//!
//! The hardware-in-the-loop bench: the real backend's code — the Go1 codec and UDP link at
//! 500 Hz, the Dynamixel driver and its servo thread at 125 Hz, the safety layer — runs on
//! loopback against device emulators whose bodies are the MuJoCo robot.
//!
//! * The **Go1 emulator** ([`HilBench`]) decodes each UDP command as the robot would (the wire
//!   format of `locoman_real::go1::layout`), applies every leg motor's PD law
//!   `τ = Kp (q* − q) + Kd (q̇* − q̇) + τ_ff` at the physics rate (MuJoCo at 2 kHz), advances the
//!   simulation one command period (2 ms) and answers with a state packet built from the
//!   simulated sensors: IMU, encoders, joint torques and foot forces. A command with the other
//!   CRC is answered with the motors passive; packet loss and reply latency can be injected.
//! * The **servo-bus emulator** (`locoman_real::dynamixel::emulator`, on a pseudo-terminal)
//!   keeps its protocol, control tables and watchdog, but its servos are the simulated arm
//!   joints and jaws: each goal position becomes a position servo on the MuJoCo joint, and the
//!   present positions are read back from the simulation.
//!
//! The simulation advances in lockstep with the commands: one command, one 2 ms period. A slow
//! host slows the emulated world with it instead of dropping physics. The emulator keeps the
//! simulator's ground truth for metrics ([`HilBench::ground_truth`]); the controller never
//! sees it.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bench;

pub use bench::{HilBench, HilConfig, HilError, HilStats};
