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
    /// Packet loss injected by the emulator (dry run), 0–1.
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// Reply latency of the emulator (dry run), s.
    #[arg(long, default_value_t = 0.0)]
    latency: f64,
}

/// What the operator must check before the robot moves.
pub const CHECKLIST: &str = "\
pre-flight checklist (real Go1):
  [ ] the robot lies on flat ground, legs folded, nothing within 1 m of it
  [ ] the PC is on the robot's network (192.168.123.x) and 192.168.123.10 answers ping
  [ ] the Go1 is in low-level mode (L2+A, L2+B, L1+L2+Start on the stock remote)
  [ ] someone holds the remote, ready for its damping combo: Ctrl-C only stops this program,
      after which the robot gets no more commands
  [ ] the loco-manipulators are folded (their Dynamixel driver is not attached yet: the arm
      joints are not driven by this command)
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
        ..Go1Config::default()
    };
    let robot = Go1Robot::connect(&model, config)?;
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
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
    println!("stood up in 3 s");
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
    for _ in 0..ticks {
        safe.write(&hold)?;
        safe.step()?;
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
        args.hold
    );
    // The e-stop path, as any input would trigger it.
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
        "e-stop: damping from the next tick; link: {} sent, {} received, {} missed, {} refused",
        s.sent, s.received, s.missed, s.refused
    );
    if let Some(e) = &emulator {
        let es = e.stats();
        println!(
            "emulator: {} commands, {} refused, {} states sent, {} dropped",
            es.commands, es.refused, es.sent, es.dropped
        );
    }
    Ok(())
}
