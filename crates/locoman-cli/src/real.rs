//! `locoman real`: the stack on the real robot, behind the safety layer.
//!
//! `--dry-run` runs everything against the Go1 emulator on loopback: the link at 500 Hz,
//! pre-flight checks, the slow stand-up from lying, a stance hold, and an e-stop to damping,
//! reporting what happened. Without `--dry-run` the command prints the pre-flight checklist and
//! does nothing more unless `--confirm` is given as well.

use anyhow::{bail, Context, Result};
use locoman_real::go1::emulator::{EmulatorConfig, Go1Emulator};
use locoman_real::{Go1Config, Go1Robot, SafetyConfig, SafetyLayer, Trip};
use locoman_robot::{JointCommand, Robot, RobotCommand};
use std::net::SocketAddr;
use std::sync::atomic::Ordering;

/// Arguments of `locoman real`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run against the emulated Go1 on loopback instead of the robot.
    #[arg(long)]
    dry_run: bool,
    /// Really drive the robot (after reading the checklist).
    #[arg(long)]
    confirm: bool,
    /// The robot's low-level UDP address.
    #[arg(long, default_value = "192.168.123.10:8007")]
    robot: SocketAddr,
    /// Our UDP address.
    #[arg(long, default_value = "0.0.0.0:8090")]
    local: SocketAddr,
    /// Seconds of stance hold after standing up.
    #[arg(long, default_value_t = 2.0)]
    hold: f64,
    /// The arm servos' serial port (U2D2 adapter); in a dry run the servo-bus emulator's.
    #[arg(long)]
    servos: Option<std::path::PathBuf>,
    /// Where an e-stop is taken from the network (the teleop protocol's `estop`, JSON over UDP).
    #[arg(long, default_value = "127.0.0.1:7448")]
    estop_listen: SocketAddr,
    /// Packet loss injected by the emulator (dry run), 0–1.
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// Reply latency of the emulator (dry run), s.
    #[arg(long, default_value_t = 0.0)]
    latency: f64,
    /// The CRC our commands carry: `plain` (CRC-32/MPEG-2 of the packet's words) or the
    /// manufacturer's `encrypted` variant. Which one a Go1 firmware accepts is not settled on
    /// public record: if states arrive but the joints do not follow (the stand-up stops with a
    /// joint far off), try the other one.
    #[arg(long, value_enum, default_value = "plain")]
    crc: Crc,
}

/// `--crc`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Crc {
    Plain,
    Encrypted,
}

impl From<Crc> for locoman_real::go1::codec::CrcMode {
    fn from(c: Crc) -> Self {
        match c {
            Crc::Plain => Self::Plain,
            Crc::Encrypted => Self::Encrypted,
        }
    }
}

/// What the operator must check before the robot moves.
pub const CHECKLIST: &str = "\
pre-flight checklist (real Go1):
  [ ] the robot lies on flat ground, legs folded, nothing within 1 m of it
  [ ] the PC is on the robot's network (192.168.123.x) and 192.168.123.10 answers ping
  [ ] the Go1 is in low-level mode (L2+A, L2+B, L1+L2+Start on the stock remote)
  [ ] someone holds the remote, ready for its damping combo: Ctrl-C only stops this program,
      after which the robot gets no more commands
  [ ] the loco-manipulators are folded and their U2D2 adapter is plugged in (--servos PORT);
      without --servos the arm joints are not driven
then run again with --confirm";

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        (0.0..1.0).contains(&args.loss) && args.latency.is_finite() && args.latency >= 0.0,
        "--loss must be in [0, 1) and --latency non-negative"
    );
    anyhow::ensure!(
        args.hold.is_finite() && args.hold >= 0.0,
        "--hold must be non-negative"
    );
    if !args.dry_run && !args.confirm {
        println!("{CHECKLIST}");
        bail!("not confirmed: nothing was sent to the robot");
    }
    let model = locoman_model::assets::locoman();
    let emulator = if args.dry_run {
        Some(
            Go1Emulator::start(EmulatorConfig {
                loss: args.loss,
                latency_s: args.latency,
                crc: args.crc.into(),
                ..EmulatorConfig::default()
            })
            .context("starting the Go1 emulator")?,
        )
    } else {
        None
    };
    let config = Go1Config {
        robot: emulator.as_ref().map_or(args.robot, |e| e.addr()),
        local: if args.dry_run {
            SocketAddr::from(([127, 0, 0, 1], 0))
        } else {
            args.local
        },
        crc: args.crc.into(),
        ..Go1Config::default()
    };
    let mut robot = Go1Robot::connect(&model, config)?;
    // The arm servos: the emulated bus in a dry run, the given port otherwise.
    let servo_emulator = if args.dry_run && args.servos.is_none() {
        Some(
            locoman_real::dynamixel::emulator::ServoBusEmulator::start(folded_servo_ticks())
                .context("starting the servo-bus emulator")?,
        )
    } else {
        None
    };
    let port = args
        .servos
        .clone()
        .or_else(|| servo_emulator.as_ref().map(|e| e.path().to_path_buf()));
    if let Some(port) = &port {
        let mut arms = locoman_real::dynamixel::ArmServos::open(port)?;
        arms.setup(100).context("setting up the arm servos")?;
        robot.attach_arms(arms, 4);
        println!("arm servos on {} (bus watchdog 100 ms)", port.display());
    }
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    // E-stop from the network, the keyboard (Space, when this is a terminal) and a gamepad
    // (Start), on their own thread so that they work in every phase.
    let keyboard = std::io::IsTerminal::is_terminal(&std::io::stdin());
    let listener = EstopListener::start(args.estop_listen, safe.estop_flag(), keyboard)
        .with_context(|| format!("listening for e-stops on {}", args.estop_listen))?;
    println!(
        "e-stop: {}gamepad Start, or {{\"v\":1,\"cmd\":{{\"type\":\"estop\"}}}} to udp://{}",
        if keyboard { "Space, " } else { "" },
        args.estop_listen
    );
    println!(
        "{}: Go1 low-level link to {}",
        if args.dry_run {
            "dry run"
        } else {
            "REAL ROBOT"
        },
        emulator.as_ref().map_or(args.robot, |e| e.addr())
    );
    safe.preflight(25).context("pre-flight check")?;
    println!("pre-flight: sensors plausible, link alive");
    let standing: Vec<f64> = {
        let q = locoman_model::assets::standing_configuration(&model, 0.28);
        model.actuated_joints().map(|j| q[j.idx_q]).collect()
    };
    safe.stand_up(&standing, 3.0)
        .map_err(|t| anyhow::anyhow!("stand-up stopped: {t}"))?;
    let off = safe
        .read()
        .q
        .iter()
        .zip(&standing)
        .map(|(q, s)| (q - s).abs())
        .fold(0.0, f64::max);
    println!("stood up in 3 s: every joint within {off:.3} rad of the standing pose");
    let hold = RobotCommand {
        joints: standing
            .iter()
            .map(|&q_des| JointCommand {
                q_des,
                dq_des: 0.0,
                tau_ff: 0.0,
                kp: 60.0,
                kd: 2.0,
            })
            .collect(),
        gripper_jaws: [0.02; 2],
    };
    let ticks = (args.hold / safe.control_dt()).round() as usize;
    let mut held = 0;
    for _ in 0..ticks {
        safe.write(&hold)?;
        safe.step()?;
        held += 1;
        if let Some(t) = safe.tripped() {
            println!("tripped during the hold: {t} (from {})", listener.source());
            break;
        }
    }
    let worst = safe
        .read()
        .q
        .iter()
        .zip(&standing)
        .map(|(q, s)| (q - s).abs())
        .fold(0.0, f64::max);
    println!(
        "held stance {:.1} s: worst joint error {worst:.4} rad",
        held as f64 * safe.control_dt()
    );
    // The e-stop path, as any input would trigger it (already tripped if one came in).
    safe.estop_flag().store(true, Ordering::SeqCst);
    safe.write(&hold)?;
    safe.step()?;
    anyhow::ensure!(
        safe.tripped() == Some(&Trip::Estop),
        "the e-stop did not trip"
    );
    for _ in 0..50 {
        safe.step()?;
    }
    let s = safe.inner().stats();
    println!(
        "e-stop: damping from the next tick; link: {} sent, {} received, {} missed, {} refused, {} from other senders ignored",
        s.sent, s.received, s.missed, s.refused, s.foreign
    );
    if let Some(e) = &servo_emulator {
        let b = e.stats();
        println!(
            "servo bus: {} packets, {} corrupt, {} watchdog trips",
            b.packets, b.corrupt, b.watchdog_trips
        );
    }
    if let Some(e) = &emulator {
        let es = e.stats();
        println!(
            "emulator: {} commands, {} refused, {} states sent, {} dropped",
            es.commands, es.refused, es.sent, es.dropped
        );
    }
    Ok(())
}

/// Present positions (ticks) of the eight arm servos with the arms folded (the reset pose).
fn folded_servo_ticks() -> [i32; 8] {
    use locoman_real::dynamixel::{sim_to_real, RAD_PER_TICK};
    let [r, l] = locoman_model::assets::ARM_RESET_Q;
    let sim = [r[0], r[1], r[2], 0.02, l[0], l[1], l[2], 0.02];
    let mut t = [0; 8];
    for k in 0..8 {
        let real = sim_to_real(k, sim[k], 0.0).rem_euclid(std::f64::consts::TAU);
        t[k] = (real / RAD_PER_TICK).round() as i32;
    }
    t
}

/// A thread that takes e-stops from every input: the network (protocol v1 of
/// `locoman_teleop::net`: an `estop` raises the safety layer's flag, everything else is refused
/// with a reason), the keyboard's Space (when `keyboard`, in raw mode) and a gamepad's Start.
struct EstopListener {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    heard: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl EstopListener {
    fn start(
        addr: SocketAddr,
        flag: std::sync::Arc<std::sync::atomic::AtomicBool>,
        keyboard: bool,
    ) -> std::io::Result<Self> {
        use locoman_teleop::net::{Incoming, NetServer};
        use locoman_teleop::OperatorCommand;
        let mut server = NetServer::bind(addr)?;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let heard = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (quit, got) = (stop.clone(), heard.clone());
        let start = std::time::Instant::now();
        let thread = std::thread::spawn(move || {
            let mut keys = if keyboard {
                locoman_teleop::keyboard::TerminalKeys::new().ok()
            } else {
                None
            };
            let mut pad = locoman_teleop::gamepad::GilrsPad::new().ok();
            let mut tick: u64 = 0;
            let raise = |why: &str| {
                if !flag.swap(true, Ordering::SeqCst) {
                    eprint!("\r\ne-stop ({why})\r\n");
                }
                got.store(true, Ordering::SeqCst);
            };
            while !quit.load(Ordering::Relaxed) {
                tick += 1;
                if let Some(k) = keys.as_mut() {
                    if k.poll().unwrap_or_default().iter().any(|(c, _)| *c == ' ') {
                        raise("keyboard");
                    }
                }
                if tick % 20 == 0 {
                    if let Some(state) = pad.as_mut().and_then(|p| p.read()) {
                        if state.buttons.start {
                            raise("gamepad");
                        }
                    }
                }
                for (from, seq, incoming) in server.poll(start.elapsed().as_secs_f64()) {
                    let result = match incoming {
                        Incoming::Command(OperatorCommand::Estop) => {
                            raise("network");
                            Ok(())
                        }
                        Incoming::Command(OperatorCommand::Heartbeat) => Ok(()),
                        _ => Err("locoman real takes only estop and heartbeat here".to_string()),
                    };
                    server.reply(from, seq, result);
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        });
        Ok(Self {
            stop,
            heard,
            thread: Some(thread),
        })
    }

    fn source(&self) -> &'static str {
        if self.heard.load(Ordering::SeqCst) {
            "an operator input"
        } else {
            "a safety check"
        }
    }
}

impl Drop for EstopListener {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
