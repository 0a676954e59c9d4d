//! `locoman real`: the whole stack on the real robot, behind the safety layer.
//!
//! After the pre-flight checks and the slow stand-up from lying, the runtime
//! (`locoman-runtime`) drives the robot: the commander, the estimators and the whole-body
//! controller at the Go1's 500 Hz, with a mission (`--mission`) or holding stance (`--hold`),
//! then an e-stop to damping. `--dry-run` runs all of it on loopback against the
//! hardware-in-the-loop bench (`locoman-hil`: the Go1 and servo-bus emulators whose body is the
//! MuJoCo robot) and writes a run folder like `locoman sim`'s; `--no-physics` uses the
//! rotor-only emulators instead (protocol and loop only). Without `--dry-run` the command
//! prints the pre-flight checklist and sends nothing unless `--confirm` is given as well.

use crate::run_log::{RunLog, Summary};
use anyhow::{bail, Context, Result};
use locoman_commander::{FsmState, Mode};
use locoman_hil::{HilBench, HilConfig};
use locoman_real::go1::emulator::{EmulatorConfig, Go1Emulator};
use locoman_real::{Go1Config, Go1Robot, SafetyConfig, SafetyLayer, Trip};
use locoman_robot::Robot;
use locoman_runtime::{Idle, MissionOperator, Operator, Runtime, RuntimeConfig};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

/// Arguments of `locoman real`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run against the emulated robot on loopback instead of the robot: the
    /// hardware-in-the-loop bench (MuJoCo behind the Go1 and servo-bus protocols).
    #[arg(long)]
    dry_run: bool,
    /// With `--dry-run`: the rotor-only emulators (no body dynamics) instead of the bench.
    #[arg(long)]
    no_physics: bool,
    /// Really drive the robot (after reading the checklist).
    #[arg(long)]
    confirm: bool,
    /// The robot's low-level UDP address.
    #[arg(long, default_value = "192.168.123.10:8007")]
    robot: SocketAddr,
    /// Our UDP address.
    #[arg(long, default_value = "0.0.0.0:8090")]
    local: SocketAddr,
    /// After the stand-up: a mission run by the commander and the whole-body controller, a
    /// built-in one (`tour`, `under_bed`) or a mission TOML file (as `locoman sim --mission`).
    #[arg(long, value_name = "NAME|FILE")]
    mission: Option<String>,
    /// After the stand-up: teleoperation through the one checked command path (rate limits,
    /// watchdog, e-stop), from the keyboard, a gamepad, the network stream (which also takes
    /// human-motion frames) or the vision platform, as `locoman teleop`. An e-stop from it latches the safety layer's
    /// damping; its `reset_estop` stands the robot up slowly again before the runtime restarts.
    #[arg(long, value_enum, conflicts_with = "mission")]
    input: Option<crate::teleop::Input>,
    /// With `--input vision`: the rig, the shells and the replay or the cameras' streams, as
    /// `locoman teleop`.
    #[command(flatten)]
    vision: crate::teleop::VisionArgs,
    /// The network stream's UDP address (with `--input net`).
    #[arg(long, default_value_t = SocketAddr::from(([127, 0, 0, 1], locoman_teleop::net::DEFAULT_PORT)))]
    listen: SocketAddr,
    /// The command path's watchdog and rate settings (TOML, as `locoman teleop --config`).
    #[arg(long, value_name = "FILE")]
    teleop_config: Option<PathBuf>,
    /// With `--input`: stop after this long, s (default: until the input quits).
    #[arg(long)]
    duration: Option<f64>,
    /// Seconds of stance hold after standing up (without a mission or an input).
    #[arg(long, default_value_t = 2.0)]
    hold: f64,
    /// The bench's scene in a dry run (flat, bed, cabinet, objects or a scene file).
    #[arg(long, default_value = "flat")]
    scene: String,
    /// Run folder (default: `runs/real-<unix time>`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also write `report.html` (3D replay and plots, as `locoman sim --report`); needs the
    /// bench's ground truth, so a dry run on the hardware-in-the-loop bench.
    #[arg(long)]
    report: bool,
    /// Also write `log.csv`, one text row per tick (the run's log is `run.mcap`).
    #[arg(long)]
    csv: bool,
    /// Serve the run live over the Foxglove WebSocket protocol on this address (e.g.
    /// 127.0.0.1:8765).
    #[arg(long, value_name = "ADDR")]
    foxglove: Option<SocketAddr>,
    /// The arm servos' serial port (U2D2 adapter); in a dry run the emulated bus's.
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
    /// Share of state replies the bench corrupts (one byte flipped; dry run with physics), 0–1.
    #[arg(long, default_value_t = 0.0)]
    corrupt: f64,
    /// Share of state replies the bench holds back behind the next one (dry run with physics),
    /// 0–1.
    #[arg(long, default_value_t = 0.0)]
    reorder: f64,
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

/// The safety envelope in bimanual mode (rising into, sitting in or leaving the seat): the
/// seat leans about 1.77 rad on purpose and the stand-up passes 1.84, so a fall is a tilt past
/// 2.3 rad; the stand-up is a hop whose joints peak at 1.4 kW of mechanical power in
/// simulation (the sit-down at 0.5 kW), so power protection trips at 2 kW there.
pub const SEATED_ENVELOPE: (f64, f64) = (2.3, 2000.0);

/// The safety layer's fall limit (rad) and power limit (W) for the commander's state: the
/// layer's defaults, or [`SEATED_ENVELOPE`] while bimanual.
fn envelope(state: FsmState) -> (f64, f64) {
    let seated = match state {
        FsmState::In(m) => m == Mode::Bimanual,
        FsmState::Switching { from, to } => from == Mode::Bimanual || to == Mode::Bimanual,
    };
    if seated {
        SEATED_ENVELOPE
    } else {
        let d = SafetyConfig::default();
        (d.max_tilt_rad, d.max_power_w)
    }
}

/// The largest |q − target| over the joints, rad.
fn largest_error(q: &[f64], target: &[f64]) -> f64 {
    q.iter()
        .zip(target)
        .map(|(q, t)| (q - t).abs())
        .fold(0.0, f64::max)
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        (0.0..1.0).contains(&args.loss)
            && (0.0..1.0).contains(&args.corrupt)
            && (0.0..1.0).contains(&args.reorder)
            && args.latency.is_finite()
            && args.latency >= 0.0,
        "--loss, --corrupt and --reorder must be in [0, 1) and --latency non-negative"
    );
    anyhow::ensure!(
        args.hold.is_finite() && (0.0..=3600.0).contains(&args.hold),
        "--hold must be in [0, 3600] s"
    );
    if !args.dry_run && !args.confirm {
        println!("{CHECKLIST}");
        bail!("not confirmed: nothing was sent to the robot");
    }
    anyhow::ensure!(
        !args.report || (args.dry_run && !args.no_physics),
        "--report needs the ground truth of the hardware-in-the-loop bench (a dry run without --no-physics)"
    );
    anyhow::ensure!(
        !(args.no_physics && args.mission.is_some()),
        "--mission needs a body to balance: the HIL bench (a dry run without --no-physics) or the robot"
    );
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be a positive number of seconds"
        );
    }
    // Every input is checked before anything moves.
    if args.input == Some(crate::teleop::Input::Vision) {
        args.vision.check()?;
    }
    let mission = args
        .mission
        .as_deref()
        .map(crate::sim::load_mission)
        .transpose()?;
    let scene = crate::sim::load_scene(&args.scene)?;
    let model = locoman_model::assets::locoman();
    let bench = if args.dry_run && !args.no_physics {
        Some(
            HilBench::start(HilConfig {
                scene,
                crc: args.crc.into(),
                loss: args.loss,
                latency_s: args.latency,
                corrupt: args.corrupt,
                reorder: args.reorder,
                ..HilConfig::default()
            })
            .context("starting the hardware-in-the-loop bench")?,
        )
    } else {
        None
    };
    let emulator = if args.dry_run && args.no_physics {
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
    let robot_addr = match (&bench, &emulator) {
        (Some(b), _) => b.addr(),
        (None, Some(e)) => e.addr(),
        _ => args.robot,
    };
    let config = match &bench {
        Some(b) => b.go1_config(),
        None => Go1Config {
            robot: robot_addr,
            local: if args.dry_run {
                SocketAddr::from(([127, 0, 0, 1], 0))
            } else {
                args.local
            },
            crc: args.crc.into(),
            ..Go1Config::default()
        },
    };
    let mut robot = Go1Robot::connect(&model, config)?;
    // The arm servos: the emulated bus in a dry run, the given port otherwise.
    let servo_emulator = if args.dry_run && args.no_physics && args.servos.is_none() {
        Some(
            locoman_real::dynamixel::emulator::ServoBusEmulator::start(folded_servo_ticks())
                .context("starting the servo-bus emulator")?,
        )
    } else {
        None
    };
    let port = args.servos.clone().or_else(|| {
        servo_emulator
            .as_ref()
            .map(|e| e.path().to_path_buf())
            .or_else(|| bench.as_ref().map(|b| b.servo_port().to_path_buf()))
    });
    if let Some(port) = &port {
        let mut arms = locoman_real::dynamixel::ArmServos::open(port)?;
        arms.setup(100).context("setting up the arm servos")?;
        robot.attach_arms(arms, 4);
        println!("arm servos on {} (bus watchdog 100 ms)", port.display());
    }
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    // E-stop from the network, the keyboard (Space, when this is a terminal) and a gamepad
    // (Start), on their own thread so that they work in every phase.
    // With the keyboard as the teleop input, its Space is the e-stop (through the command
    // path); the listener then leaves the terminal to it.
    let keyboard = std::io::IsTerminal::is_terminal(&std::io::stdin())
        && args.input != Some(crate::teleop::Input::Keyboard);
    let listener =
        locoman_teleop::estop::EstopListener::start(args.estop_listen, safe.estop_flag(), keyboard)
            .with_context(|| format!("listening for e-stops on {}", args.estop_listen))?;
    println!(
        "e-stop: {}gamepad Start, or {{\"v\":1,\"cmd\":{{\"type\":\"estop\"}}}} to udp://{}",
        if keyboard { "Space, " } else { "" },
        listener.local_addr()
    );
    println!(
        "{}: Go1 low-level link to {robot_addr}",
        match (&bench, args.dry_run) {
            (Some(_), _) => "dry run on the hardware-in-the-loop bench (MuJoCo)",
            (None, true) => "dry run on the rotor-only emulators",
            (None, false) => "REAL ROBOT",
        }
    );
    safe.preflight(25).context("pre-flight check")?;
    println!("pre-flight: sensors plausible, link alive");
    let standing = locoman_model::assets::standing_joint_angles(&model);
    safe.stand_up(&standing, 3.0)
        .map_err(|t| anyhow::anyhow!("stand-up stopped: {t}"))?;
    let off = largest_error(&safe.read().q, &standing);
    println!("stood up in 3 s: every joint within {off:.3} rad of the standing pose");

    // The stack: the runtime drives the robot through the safety layer.
    let mut runtime = Runtime::new(&model, RuntimeConfig::standing_at(0.28))?;
    let dt = safe.control_dt();
    // A mission runs until its last step is given and the commander has then been settled in
    // a mode for a second (at most 30 s more); teleoperation until the input quits (or
    // `--duration`); a hold for `--hold` seconds.
    let mut teleop = match args.input {
        Some(input) => Some(crate::teleop::Teleop::new(
            input,
            args.listen,
            args.teleop_config.as_deref(),
            args.vision.feed()?.map(|f| (&args.vision.setup, f)),
        )?),
        None => None,
    };
    let (mut operator, last_step, seconds, phase): (Box<dyn Operator>, Option<f64>, f64, &str) =
        match mission {
            Some(m) => {
                let end = locoman_runtime::SETTLE_S + m.steps.last().map_or(0.0, |s| s.at);
                (
                    Box::new(MissionOperator::new(m)),
                    Some(end),
                    end + 30.0,
                    "the mission",
                )
            }
            None if teleop.is_some() => (
                Box::new(Idle),
                None,
                args.duration.unwrap_or(f64::INFINITY),
                "teleoperation",
            ),
            None => (Box::new(Idle), None, args.hold, "the hold"),
        };
    let mut settled_for = 0.0;
    let out = crate::run_log::run_folder(args.out.clone(), "real")?;
    let start_truth = bench.as_ref().map(|b| b.ground_truth());
    let mut log = RunLog::create(
        &out,
        &model,
        &start_truth.clone().unwrap_or_default(),
        args.csv,
    )?;
    // The control loop never waits on the log here: a full queue drops ticks from it (counted).
    let objects = bench
        .as_ref()
        .map(|b| b.scene_shapes().to_vec())
        .unwrap_or_default();
    // The scene's poses each tick (the bench's; none on the robot), into one buffer.
    let mut poses = Vec::with_capacity(objects.len());
    let mut mcap = crate::run_log::start_recorder(
        &model,
        Some(&out),
        args.foxglove,
        false,
        &objects,
        |line| println!("{line}"),
    )?;
    let mut recorder = match (&bench, args.report) {
        (Some(b), true) => {
            let mut r = locoman_viz::report::ReportRecorder::new(&model);
            r.set_scene(b.scene_shapes().to_vec());
            Some(r)
        }
        _ => None,
    };
    let ticks = if seconds.is_finite() {
        (seconds / dt).round() as usize
    } else {
        usize::MAX
    };
    // Whether the damping latched in the safety layer came from the teleop path's e-stop (which
    // its `reset_estop` may then lift).
    let mut teleop_estop = false;
    let began = std::time::Instant::now();
    let mut ran = 0usize;
    let mut tripped = None;
    for _ in 0..ticks {
        let op: &mut dyn Operator = match teleop.as_mut() {
            Some(t) => t,
            None => operator.as_mut(),
        };
        let result = runtime.tick(&mut safe, op);
        ran += 1;
        let truth = bench.as_ref().map(|b| b.ground_truth());
        log.record(truth.as_ref(), safe.read(), runtime.record().estimate())?;
        if let Some(b) = &bench {
            b.scene_poses_into(&mut poses);
        }
        mcap.record_with_scene(runtime.record(), truth.as_ref(), &poses)?;
        if let (Some(rec), Some(t)) = (recorder.as_mut(), truth.as_ref()) {
            rec.record_state(t, &poses, Some(runtime.record()))?;
        }
        if let Err(e) = result {
            log.flush()?;
            mcap.finish()?;
            return Err(e).context(format!(
                "the run stopped after {:.2} s (the safety layer damped the robot); the log is in {}",
                ran as f64 * dt,
                out.display()
            ));
        }
        let state = runtime.record().state;
        let (tilt, power) = envelope(state);
        safe.set_max_tilt(tilt);
        safe.set_max_power(power);
        settled_for = if state.settled().is_some() {
            settled_for + dt
        } else {
            0.0
        };
        // Past the tick that gave the last step, and settled since for a second.
        if last_step.is_some_and(|end| runtime.record().time > end + 0.5 * dt && settled_for >= 1.0)
        {
            break;
        }
        if let Some(t) = teleop.as_mut() {
            if t.failed.is_some() {
                break;
            }
            if t.path.estopped() && safe.tripped().is_none() {
                // The command path's e-stop latches the safety layer's damping too.
                safe.estop_flag().store(true, Ordering::SeqCst);
                teleop_estop = true;
            } else if teleop_estop && !t.path.estopped() {
                // Reset by the operator: a slow stand-up from wherever the robot is, then the
                // runtime starts afresh on the PD stand.
                teleop_estop = false;
                safe.reset();
                t.say("e-stop reset: standing up slowly");
                safe.preflight(5).context("pre-flight after the e-stop")?;
                safe.stand_up(&standing, 3.0)
                    .map_err(|t| anyhow::anyhow!("stand-up after the e-stop stopped: {t}"))?;
                // The safety layer's stand-up checked the pose: no second, slow one.
                runtime.restart_standing();
            }
        }
        if let Some(t) = safe.tripped() {
            // Only an e-stop of the teleop path, which its operator may reset, is waited out.
            if !(teleop_estop && *t == Trip::Estop) {
                println!("tripped during {phase}: {t} (from {})", listener.source());
                tripped = Some(t.clone());
                break;
            }
        }
    }
    log.flush()?;
    let wall = began.elapsed().as_secs_f64();
    let worst = largest_error(&safe.read().q, &standing);
    let done = ran as f64 * dt;
    match &args.mission {
        Some(m) => println!(
            "mission {m}: {done:.1} s through the runtime, final mode {}, refused ticks {}, ticks without a fresh state {}",
            runtime.commander().state(),
            runtime.refused(),
            runtime.stale_ticks()
        ),
        None if teleop.is_some() => println!(
            "teleoperation: {done:.1} s through the runtime, final mode {}, refused ticks {}",
            runtime.commander().state(),
            runtime.refused()
        ),
        None => println!(
            "held stance {done:.1} s through the runtime: worst joint error {worst:.4} rad, refused ticks {}",
            runtime.refused()
        ),
    }
    if let Some(t) = teleop.as_mut() {
        if let Some(e) = t.failed.take() {
            return Err(e).context("the teleop input failed");
        }
        println!(
            "teleop: {} commands accepted, {} refused",
            t.path.counts.0, t.path.counts.1
        );
    }
    let summary = Summary {
        robot: model.name.clone(),
        scene: if bench.is_some() {
            args.scene.clone()
        } else {
            "real".into()
        },
        simulated_s: done,
        control_steps: ran,
        physics_steps: bench.as_ref().map_or(0, |b| b.stats().periods as usize * 4),
        wall_s: wall,
        real_time_factor: done / wall,
        min_base_height_m: log.min_base_height(),
        max_base_drift_m: log.max_base_drift(),
        body_contact: log.body_contact,
        other_body_contact: log.other_body_contact,
        torso_contact: log.torso_contact,
        controller: match (&args.mission, args.input) {
            (Some(m), _) => format!("mission {m} (real backend)"),
            (None, Some(i)) => format!("teleop {i:?} (real backend)").to_lowercase(),
            (None, None) => "stance hold (real backend)".into(),
        },
        refused_ticks: runtime.refused(),
        sat_down_ticks: runtime.sat_down(),
        stale_ticks: runtime.stale_ticks(),
    };
    summary.write(&out)?;
    if let Some(rec) = &recorder {
        let title = format!(
            "{} through the real backend on the HIL bench — {}",
            model.name, summary.controller
        );
        let page = rec.write_report(
            &out,
            &title,
            &serde_json::to_value(&summary)?,
            &crate::run_log::folder_files(args.csv, &["summary.json"]),
        )?;
        println!("report: {} ({} frames)", page.display(), rec.frames());
    }
    // The e-stop path, as any input would trigger it (already tripped if one came in).
    safe.estop_flag().store(true, Ordering::SeqCst);
    for _ in 0..51 {
        runtime.tick(&mut safe, &mut locoman_runtime::Damped)?;
        let truth = bench.as_ref().map(|b| b.ground_truth());
        mcap.record(runtime.record(), truth.as_ref())?;
    }
    let logged = mcap.finish()?;
    anyhow::ensure!(
        safe.tripped() == Some(&Trip::Estop) || tripped.is_some(),
        "the e-stop did not trip"
    );
    let s = safe.inner().stats();
    println!(
        "e-stop: damping from the next tick; link: {} sent, {} received, {} missed, {} refused, {} out of order dropped, {} from other senders ignored",
        s.sent, s.received, s.missed, s.refused, s.out_of_order, s.foreign
    );
    if let Some(e) = &servo_emulator {
        let b = e.stats();
        println!(
            "servo bus: {} packets, {} corrupt, {} watchdog trips",
            b.packets, b.corrupt, b.watchdog_trips
        );
    }
    if let Some(b) = &bench {
        let bs = b.servos().stats();
        println!(
            "servo bus: {} packets, {} corrupt, {} watchdog trips",
            bs.packets, bs.corrupt, bs.watchdog_trips
        );
        let hs = b.stats();
        println!(
            "bench: {} commands, {} refused, {} states sent, {} dropped, {} corrupted, {} reordered; {}, body contact after the stand-up: {}",
            hs.commands, hs.refused, hs.sent, hs.dropped, hs.corrupted, hs.reordered, summary.base_text(), summary.body_contact
        );
    }
    if let Some(e) = &emulator {
        let es = e.stats();
        println!(
            "emulator: {} commands, {} refused, {} states sent, {} dropped",
            es.commands, es.refused, es.sent, es.dropped
        );
    }
    println!(
        "run folder: {} ({}; {} ticks in run.mcap, {} dropped)",
        out.display(),
        crate::run_log::folder_files(args.csv, &["summary.json"]).join(", "),
        logged.ticks,
        logged.dropped
    );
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
