//! `locoman teleop`: drive LocoMan in the simulator, in real time, from the keyboard, a gamepad
//! or a network stream, with a live 3D view in the browser.
//!
//! Every input goes through one `CommandPath` (checks, rate limit, e-stop, watchdog). The
//! keyboard and the gamepad send a heartbeat each cycle while they are attached, so the
//! watchdog stops the robot when the gamepad is unplugged. A network client must send a command
//! or a heartbeat at least every 100 ms to keep the robot moving. An e-stop sends every joint to
//! damping at once; after `reset_estop` the robot stands up on the PD stand and the controller
//! takes over again.

use anyhow::{Context, Result};
use locoman_commander::Mission;
use locoman_experiments::live::LiveView;
use locoman_experiments::mission_run::{mode_label, MissionRunner};
use locoman_experiments::report::ReportRecorder;
use locoman_robot::{GroundTruthSource, JointCommand, Robot, RobotCommand};
use locoman_sim::stand::scene_stand_command;
use locoman_sim::SimRobot;
use locoman_teleop::gamepad::{Calibration, GilrsPad, PadMapper, PadState};
use locoman_teleop::human::{CurrentTargets, HumanMapper, HumanMapping};
use locoman_teleop::keyboard::{key_action, KeyAction, KeySteps, TerminalKeys, HELP};
use locoman_teleop::net::{BasePose, Incoming, NetServer, StateMessage, DEFAULT_PORT};
use locoman_teleop::{CommandPath, OperatorCommand, Target, TeleopConfig};
use std::io::Write;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Where commands come from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// Keys in this terminal.
    Keyboard,
    /// The first connected gamepad.
    Gamepad,
    /// JSON over UDP (protocol v1, see `locoman_teleop::net`), also human-motion frames.
    Net,
}

/// Arguments of `locoman teleop`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The input.
    #[arg(long, value_enum, default_value = "keyboard")]
    input: Input,
    /// A built-in scene (flat, bed, cabinet, objects) or a scene TOML file.
    #[arg(long, default_value = "flat")]
    scene: String,
    /// UDP address of the network stream (loopback by default).
    #[arg(long, default_value_t = SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT)))]
    listen: SocketAddr,
    /// Address of the live view (open it in a browser); `--no-view` turns it off.
    #[arg(long, default_value = "127.0.0.1:8765")]
    view: SocketAddr,
    /// No live view.
    #[arg(long)]
    no_view: bool,
    /// Watchdog and rate settings (TOML: hold_after_s, settle_after_s, max_rate_hz, burst).
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// Stop after this much simulated time, s (default: until quit).
    #[arg(long)]
    duration: Option<f64>,
}

/// An input source, polled once per control tick.
// One per run, built once and never moved in the loop: the size difference costs nothing.
#[allow(clippy::large_enum_variant)]
enum Source {
    Keyboard {
        keys: TerminalKeys,
        target: Target,
        steps: KeySteps,
    },
    Gamepad {
        pad: GilrsPad,
        mapper: PadMapper,
        calibration: Option<Calibration>,
        rest: Vec<PadState>,
        last: f64,
    },
    Net {
        server: NetServer,
        human: HumanMapper,
    },
}

/// What an input asks of the loop besides commands.
#[derive(Default)]
struct Poll {
    commands: Vec<(Option<(SocketAddr, u64)>, OperatorCommand)>,
    quit: bool,
    notes: Vec<String>,
}

impl Source {
    fn poll(&mut self, now: f64, runner: &MissionRunner) -> Result<Poll> {
        let mut out = Poll::default();
        let state = runner.commander().state();
        match self {
            Source::Keyboard {
                keys,
                target,
                steps,
            } => {
                out.commands.push((None, OperatorCommand::Heartbeat));
                for (key, ctrl) in keys.poll()? {
                    match key_action(key, ctrl, state, *target, steps) {
                        KeyAction::Command(c) => out.commands.push((None, c)),
                        KeyAction::ToggleTarget => {
                            *target = match target {
                                Target::Torso => Target::EndEffector,
                                Target::EndEffector => Target::Torso,
                            };
                            out.notes.push(format!("pose keys move: {target:?}"));
                        }
                        KeyAction::Help => out.notes.push(HELP.to_string()),
                        KeyAction::Note(n) => out.notes.push(n.to_string()),
                        KeyAction::Quit => out.quit = true,
                        KeyAction::None => {}
                    }
                }
            }
            Source::Gamepad {
                pad,
                mapper,
                calibration,
                rest,
                last,
            } => {
                // 50 Hz is plenty for a pad.
                if now - *last < 0.02 {
                    return Ok(out);
                }
                let dt = now - *last;
                *last = now;
                let Some(reading) = pad.read() else {
                    return Ok(out);
                };
                match calibration {
                    None => {
                        rest.push(reading);
                        if rest.len() >= 25 {
                            *calibration = Calibration::from_rest(rest);
                            rest.clear();
                            out.notes.push(match calibration {
                                Some(_) => "gamepad calibrated".into(),
                                None => {
                                    "gamepad: a stick or trigger is held; release it to calibrate"
                                        .into()
                                }
                            });
                        }
                    }
                    Some(c) => {
                        out.commands.push((None, OperatorCommand::Heartbeat));
                        for cmd in mapper.commands(&c.apply(&reading), dt, state) {
                            out.commands.push((None, cmd));
                        }
                    }
                }
            }
            Source::Net { server, human } => {
                for (from, seq, incoming) in server.poll(now) {
                    match incoming {
                        Incoming::Command(c) => out.commands.push((Some((from, seq)), c)),
                        Incoming::Human(frame) => {
                            let current = CurrentTargets::of(runner.commander());
                            match human.commands(&frame, state, &current) {
                                Ok(cmds) if cmds.is_empty() => out
                                    .commands
                                    .push((Some((from, seq)), OperatorCommand::Heartbeat)),
                                Ok(cmds) => {
                                    let n = cmds.len();
                                    for (k, c) in cmds.into_iter().enumerate() {
                                        // Reply once, for the last command of the frame.
                                        let reply = (k + 1 == n).then_some((from, seq));
                                        out.commands.push((reply, c));
                                    }
                                }
                                Err(e) => server.reply(from, seq, Err(e)),
                            }
                        }
                        Incoming::Subscribed => {}
                    }
                }
            }
        }
        Ok(out)
    }
}

/// Runs the teleoperation loop.
pub fn run(args: Args) -> Result<()> {
    let config = match &args.config {
        Some(f) => {
            let text =
                std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
            toml::from_str::<TeleopConfig>(&text).with_context(|| format!("in {}", f.display()))?
        }
        None => TeleopConfig::default(),
    };
    let mut path = CommandPath::new(config).map_err(anyhow::Error::msg)?;
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be a positive number of seconds"
        );
    }
    let model = locoman_model::assets::locoman();
    let scene = crate::sim::load_scene(&args.scene)?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let stand = scene_stand_command(&model, &scene);
    let idle = || Mission { steps: Vec::new() };
    let mut runner = MissionRunner::new(&model, idle())?;
    let mut runner_t0 = 0.0;
    let mut source = match args.input {
        Input::Keyboard => Source::Keyboard {
            keys: TerminalKeys::new().context("the keyboard input needs a terminal")?,
            target: Target::Torso,
            steps: KeySteps::default(),
        },
        Input::Gamepad => Source::Gamepad {
            pad: GilrsPad::new().map_err(anyhow::Error::msg)?,
            mapper: PadMapper::default(),
            calibration: None,
            rest: Vec::new(),
            last: 0.0,
        },
        Input::Net => Source::Net {
            server: NetServer::bind(args.listen)
                .with_context(|| format!("binding the network stream to {}", args.listen))?,
            human: HumanMapper::new(HumanMapping::default()),
        },
    };
    let recorder = Arc::new(Mutex::new(ReportRecorder::new(&model)));
    let _view = if args.no_view {
        None
    } else {
        let view = LiveView::serve(
            args.view,
            recorder.clone(),
            format!("LocoMan teleoperation ({:?} input)", args.input),
        )
        .with_context(|| format!("starting the live view on {}", args.view))?;
        Some(view)
    };
    let nl = if args.input == Input::Keyboard {
        "\r\n"
    } else {
        "\n"
    };
    let say = |text: &str| {
        let mut err = std::io::stderr();
        let _ = write!(err, "\r\x1b[2K{}{nl}", text.replace('\n', nl));
    };
    if let Some(v) = &_view {
        say(&format!("live view: http://{}/", v.addr()));
    }
    match args.input {
        Input::Keyboard => say(HELP),
        Input::Gamepad => say("gamepad: leave the sticks and triggers at rest for calibration"),
        Input::Net => say(&format!(
            "network stream: JSON over UDP on {} (protocol v1; send a heartbeat every 100 ms)",
            args.listen
        )),
    }
    let dt = robot.control_dt();
    let start = Instant::now();
    let mut was_estopped = false;
    let mut last_refusal = String::new();
    let mut k: u64 = 0;
    loop {
        let now = k as f64 * dt;
        if args.duration.is_some_and(|d| now >= d) {
            break;
        }
        // Real time: wait for the wall clock.
        let ahead = Duration::from_secs_f64(now).saturating_sub(start.elapsed());
        if !ahead.is_zero() {
            std::thread::sleep(ahead);
        }
        let polled = source.poll(now, &runner)?;
        for note in &polled.notes {
            say(note);
        }
        for (reply_to, cmd) in &polled.commands {
            let result = path.submit(cmd, now, runner.commander_mut());
            if let Err(e) = &result {
                last_refusal = e.to_string();
            }
            if let (Some((to, seq)), Source::Net { server, .. }) = (reply_to, &source) {
                server.reply(*to, *seq, result.map_err(|e| e.to_string()));
            }
        }
        if polled.quit {
            break;
        }
        path.tick(now, runner.commander_mut());
        let command = if path.estopped() {
            was_estopped = true;
            RobotCommand {
                joints: vec![JointCommand::damping(2.0); robot.read().q.len()],
                gripper_jaws: stand.gripper_jaws,
            }
        } else {
            if was_estopped {
                // Back from an e-stop: a fresh controller, starting on the PD stand.
                was_estopped = false;
                runner = MissionRunner::new(&model, idle())?;
                runner_t0 = now;
                say("e-stop reset: standing up on the PD stand");
            }
            runner.command(&model, &robot, &stand, now - runner_t0)?
        };
        robot.write(&command)?;
        robot.step()?;
        if let Ok(mut rec) = recorder.lock() {
            rec.record_tick(&robot, Some(&runner))?;
        }
        if let Source::Net { server, .. } = &mut source {
            let q = runner.estimate().unwrap_or(&robot.ground_truth().q);
            let v = runner.commander().velocity();
            server.publish(
                now,
                &StateMessage {
                    v: locoman_teleop::net::PROTOCOL_VERSION,
                    kind: "state".into(),
                    t: now,
                    mode: mode_label(runner.commander().state()),
                    estop: path.estopped(),
                    watchdog: format!("{:?}", path.watchdog()).to_lowercase(),
                    base: BasePose {
                        p: [q[0], q[1], q[2]],
                        q: [q[3], q[4], q[5], q[6]],
                    },
                    velocity: [v.vx, v.vy, v.yaw_rate],
                    jaws: runner.commander().jaws(),
                },
            );
        }
        if k % 100 == 0 && args.input != Input::Net {
            let v = runner.commander().velocity();
            let mut err = std::io::stderr();
            let _ = write!(
                err,
                "\r\x1b[2Kt {now:6.1} s · {} · v ({:.2}, {:.2}, {:.2}) · {}{}{}",
                mode_label(runner.commander().state()),
                v.vx,
                v.vy,
                v.yaw_rate,
                format!("{:?}", path.watchdog()).to_lowercase(),
                if path.estopped() { " · E-STOP" } else { "" },
                if last_refusal.is_empty() {
                    String::new()
                } else {
                    format!(" · refused: {last_refusal}")
                }
            );
            let _ = err.flush();
        }
        k += 1;
    }
    say(&format!(
        "teleoperation ended after {:.1} s: {} commands accepted, {} refused",
        k as f64 * dt,
        path.counts.0,
        path.counts.1
    ));
    Ok(())
}
