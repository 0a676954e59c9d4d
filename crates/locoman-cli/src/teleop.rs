//! `locoman teleop`: drive LocoMan in the simulator, in real time, from the keyboard, a gamepad
//! or a network stream, with a live 3D view in the browser.
//!
//! Every input goes through one `CommandPath` (checks, rate limit, e-stop, watchdog). The
//! keyboard and the gamepad send a heartbeat each cycle while they are attached, so the
//! watchdog stops the robot when the gamepad is unplugged. A network client must send a command
//! or a heartbeat at least every 100 ms to keep the robot moving. The first network client to
//! send anything holds the operator's lease (or the configured `operator`); others may read the
//! state stream and e-stop, nothing else. The e-stop also has a socket and thread of its own
//! (`--estop-listen`). An e-stop sends every joint to damping at once, the estimator still
//! running; after the operator's `reset_estop` the robot stands up slowly from where it is
//! (3 s, `JointRamp::stand_up`), and the controller takes over again in stance.

use anyhow::{Context, Result};
use locoman_commander::Commander;
use locoman_robot::Robot;
use locoman_runtime::{Clock, Control, Operator, Runtime, RuntimeConfig, TickRecord};
use locoman_sim::SimRobot;
use locoman_teleop::estop::EstopListener;
use locoman_teleop::gamepad::{Calibration, GilrsPad, PadMapper, PadState};
use locoman_teleop::human::{CurrentTargets, HumanMapper, HumanMapping};
use locoman_teleop::keyboard::{key_action, KeyAction, KeySteps, TerminalKeys, HELP};
use locoman_teleop::net::{BasePose, Incoming, NetServer, StateMessage, DEFAULT_PORT};
use locoman_teleop::{Client, CommandPath, OperatorCommand, Target, TeleopConfig};
use locoman_viz::live::LiveView;
use locoman_viz::report::ReportRecorder;
use std::io::Write;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// The vision platform: tag-covered shells seen by a camera rig (`--rig`, `--shell`),
    /// from a recorded run (`--replay`).
    Vision,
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
    /// Command-path settings (TOML: hold_after_s, settle_after_s, max_rate_hz, burst, lease_s,
    /// operator).
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// Stop after this much simulated time, s (default: until quit).
    #[arg(long)]
    duration: Option<f64>,
    /// UDP address of the e-stop's own socket (`{"v":1,"cmd":{"type":"estop"}}`, on a thread
    /// of its own; also a gamepad's Start); port 0 picks a free one.
    #[arg(long, default_value = "127.0.0.1:7448")]
    estop_listen: SocketAddr,
    /// Serve the run over the Foxglove WebSocket protocol too, on this address (e.g.
    /// 127.0.0.1:8766; the built-in live view has 8765).
    #[arg(long, value_name = "ADDR")]
    foxglove: Option<SocketAddr>,
    /// Record the session: `DIR/run.mcap` (open it in Foxglove).
    #[arg(long, value_name = "DIR")]
    out: Option<std::path::PathBuf>,
    /// The vision input's setup and feed.
    #[command(flatten)]
    vision: VisionArgs,
}

/// The vision input's arguments (`locoman teleop` and `locoman real`).
#[derive(clap::Args, Debug)]
pub(crate) struct VisionArgs {
    /// The vision input's rig and shells.
    #[command(flatten)]
    pub(crate) setup: crate::vision::Setup,
    /// The vision input's recorded run (a replay folder, e.g. from `locoman vision render`).
    #[arg(long, value_name = "DIR", conflicts_with = "streams")]
    replay: Option<std::path::PathBuf>,
    /// The vision input's live cameras: raw grey frame streams, one per camera of the rig
    /// (`front=/tmp/front,left=…`: FIFOs fed by `ffmpeg -f v4l2 … -f rawvideo -pix_fmt gray`);
    /// each camera's newest frame is used, the clutch is held engaged.
    #[arg(long, value_delimiter = ',', value_parser = crate::vision::stream_spec)]
    streams: Vec<(String, std::path::PathBuf)>,
    /// With `--streams`: the mode to ask for with the first frame (e.g. single_gripper_right).
    #[arg(long, value_name = "MODE")]
    request: Option<String>,
}

impl VisionArgs {
    /// The feed (`None`: neither `--replay` nor `--streams`).
    pub(crate) fn feed(&self) -> Result<Option<VisionFeed<'_>>> {
        if let Some(dir) = &self.replay {
            return Ok(Some(VisionFeed::Replay(dir)));
        }
        if self.streams.is_empty() {
            return Ok(None);
        }
        let request = match &self.request {
            None => None,
            Some(name) => Some(name.parse::<locoman_commander::Mode>().with_context(|| {
                format!("--request {name}: not a mode (e.g. single_gripper_right)")
            })?),
        };
        Ok(Some(VisionFeed::Streams(&self.streams, request)))
    }

    /// Checks the rig, the shells and the feed before anything moves.
    pub(crate) fn check(&self) -> Result<()> {
        let (rig, _) = self.setup.load()?;
        match self.feed()? {
            None => anyhow::bail!(
                "--input vision needs --replay DIR (a recorded run) or --streams CAMERA=PATH,… (live cameras)"
            ),
            Some(VisionFeed::Replay(dir)) => {
                locoman_vision::replay::Replay::open(dir, &rig)?;
            }
            Some(VisionFeed::Streams(specs, _)) => {
                for (name, path) in specs {
                    anyhow::ensure!(
                        rig.cameras.iter().any(|c| &c.name == name),
                        "--streams: camera `{name}` is not in the rig"
                    );
                    anyhow::ensure!(path.exists(), "--streams: {} does not exist", path.display());
                }
            }
        }
        Ok(())
    }
}

/// Where the vision input's frames come from.
pub(crate) enum VisionFeed<'a> {
    /// A replay folder.
    Replay(&'a std::path::Path),
    /// Live raw streams, camera by camera, and a mode to ask for at the start.
    Streams(
        &'a [(String, std::path::PathBuf)],
        Option<locoman_commander::Mode>,
    ),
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
    Vision {
        frames: std::sync::mpsc::Receiver<
            Result<locoman_vision::input::VisionFrame, locoman_vision::VisionError>,
        >,
        human: HumanMapper,
        ended: bool,
        /// Each shell's box (centre in its frame, half sizes), drawn in the live view.
        outlines: Vec<(locoman_model::spatial::Vec3, [f64; 3])>,
        /// The live view's recorder, when the shells are shown in it.
        view: Option<Arc<Mutex<ReportRecorder>>>,
    },
}

/// Where the vision input's operator is drawn in the live view: their tracked space moved 1.2 m
/// to the robot's left and 0.3 m back, so that they stand beside it.
const OPERATOR_IN_VIEW: locoman_model::spatial::Vec3 =
    locoman_model::spatial::Vec3::new(-0.3, 1.2, 0.0);

/// Where to answer a network message: its sender and sequence number.
type ReplyTo = Option<(SocketAddr, u64)>;

/// What an input asks of the loop besides commands.
#[derive(Default)]
struct Poll {
    /// Each command with its sender and, for a network message, where to reply.
    commands: Vec<(Client, ReplyTo, OperatorCommand)>,
    quit: bool,
    notes: Vec<String>,
}

impl Source {
    fn poll(&mut self, now: f64, commander: &Commander) -> Result<Poll> {
        let mut out = Poll::default();
        let state = commander.state();
        match self {
            Source::Keyboard {
                keys,
                target,
                steps,
            } => {
                out.commands
                    .push((Client::Local, None, OperatorCommand::Heartbeat));
                for (key, ctrl) in keys.poll()? {
                    match key_action(key, ctrl, state, *target, steps) {
                        KeyAction::Command(c) => out.commands.push((Client::Local, None, c)),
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
                        out.commands
                            .push((Client::Local, None, OperatorCommand::Heartbeat));
                        for cmd in mapper.commands(&c.apply(&reading), dt, state) {
                            out.commands.push((Client::Local, None, cmd));
                        }
                    }
                }
            }
            Source::Net { server, human } => {
                for (from, seq, incoming) in server.poll(now) {
                    match incoming {
                        Incoming::Command(c) => {
                            out.commands.push((Client::Net(from), Some((from, seq)), c))
                        }
                        Incoming::Human(frame) => {
                            let current = CurrentTargets::of(commander);
                            match human.commands(&frame, state, &current) {
                                Ok(cmds) if cmds.is_empty() => out.commands.push((
                                    Client::Net(from),
                                    Some((from, seq)),
                                    OperatorCommand::Heartbeat,
                                )),
                                Ok(cmds) => {
                                    let n = cmds.len();
                                    for (k, c) in cmds.into_iter().enumerate() {
                                        // Reply once, for the last command of the frame.
                                        let reply = (k + 1 == n).then_some((from, seq));
                                        out.commands.push((Client::Net(from), reply, c));
                                    }
                                }
                                Err(e) => server.reply(from, seq, Err(e)),
                            }
                        }
                        Incoming::Subscribed => {}
                    }
                }
            }
            Source::Vision {
                frames,
                human,
                ended,
                outlines,
                view,
            } => loop {
                let frame = match frames.try_recv() {
                    Ok(f) => f?,
                    Err(std::sync::mpsc::TryRecvError::Empty) => break,
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                        if !*ended {
                            *ended = true;
                            out.notes.push(
                                "vision: the replay has ended; the watchdog holds the robot".into(),
                            );
                        }
                        break;
                    }
                };
                if let Some(mode) = frame.request {
                    out.commands
                        .push((Client::Local, None, OperatorCommand::Request { mode }));
                }
                if let Some(rec) = view {
                    let poses: Vec<_> = frame
                        .shells
                        .iter()
                        .zip(outlines.iter())
                        .map(|(p, (centre, _))| {
                            p.map(|p| (p.act_point(centre) + OPERATOR_IN_VIEW, p.rotation))
                        })
                        .collect();
                    if let Ok(mut r) = rec.lock() {
                        r.set_extra_poses(&poses);
                    }
                }
                // No shell tracked: nothing is sent, and the watchdog takes over.
                if frame.tracked == 0 {
                    continue;
                }
                let current = CurrentTargets::of(commander);
                let cmds = human
                    .commands(&frame.human, state, &current)
                    .map_err(anyhow::Error::msg)?;
                if cmds.is_empty() {
                    out.commands
                        .push((Client::Local, None, OperatorCommand::Heartbeat));
                }
                out.commands
                    .extend(cmds.into_iter().map(|c| (Client::Local, None, c)));
            },
        }
        Ok(out)
    }
}

/// Writes a line to stderr over the status line (`nl`: the line end of the terminal's mode).
fn say(nl: &str, text: &str) {
    let mut err = std::io::stderr();
    let _ = write!(err, "\r\x1b[2K{}{nl}", text.replace('\n', nl));
}

/// The teleoperation operator of the runtime: each tick it waits for the wall clock, polls the
/// input, submits its commands through the command path, and turns an e-stop into damping (and
/// its reset into a fresh start with a slow stand-up); after each tick it streams the state.
pub(crate) struct Teleop {
    source: Source,
    /// The checked command path every input goes through.
    pub(crate) path: CommandPath,
    input: Input,
    start: Instant,
    nl: &'static str,
    was_estopped: bool,
    last_refusal: String,
    /// An error from the input, ending the run.
    pub(crate) failed: Option<anyhow::Error>,
    /// Raised by the e-stop's own thread ([`EstopListener`]); taken into the path each tick.
    pub(crate) estop_flag: Arc<AtomicBool>,
}

impl Teleop {
    /// The operator for `input` (the network stream on `listen`) with the command path's
    /// settings from `config` (a TOML file) or the defaults; prints how to use the input.
    pub(crate) fn new(
        input: Input,
        listen: SocketAddr,
        config: Option<&std::path::Path>,
        vision: Option<(&crate::vision::Setup, VisionFeed<'_>)>,
    ) -> Result<Self> {
        let config = match config {
            Some(f) => {
                let text = std::fs::read_to_string(f)
                    .with_context(|| format!("reading {}", f.display()))?;
                toml::from_str::<TeleopConfig>(&text)
                    .with_context(|| format!("in {}", f.display()))?
            }
            None => TeleopConfig::default(),
        };
        let path = CommandPath::new(config).map_err(anyhow::Error::msg)?;
        let source = match input {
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
                server: NetServer::bind(listen)
                    .with_context(|| format!("binding the network stream to {listen}"))?,
                human: HumanMapper::new(HumanMapping::default()),
            },
            Input::Vision => {
                let Some((setup, feed)) = vision else {
                    anyhow::bail!(
                        "--input vision needs --replay DIR (a recorded run; `locoman vision render` \
                         writes a synthetic one) or --streams CAMERA=PATH,... (live cameras)"
                    );
                };
                let (rig, shells) = setup.load()?;
                let outlines = shells.shells.iter().map(|s| s.outline()).collect();
                let tracker = locoman_vision::Tracker::new(
                    rig.clone(),
                    shells,
                    locoman_vision::TrackerSettings::standard(),
                )?;
                let source = match feed {
                    VisionFeed::Replay(dir) => locoman_vision::input::VisionSource::new(
                        tracker,
                        locoman_vision::replay::Replay::open(dir, &rig)?,
                    ),
                    VisionFeed::Streams(specs, request) => {
                        locoman_vision::input::VisionSource::from_streams(
                            tracker,
                            locoman_vision::stream::StreamSet::open_named(&rig, specs, true)?,
                            // After the settle, when the command path takes requests.
                            request.map(|m| (m, locoman_runtime::SETTLE_S + 0.1)),
                        )
                    }
                };
                // A replay's time 0 is when the commander takes over (after the settle).
                let start = Instant::now() + Duration::from_secs_f64(locoman_runtime::SETTLE_S);
                let (frames, _thread) = source.spawn_paced(start);
                Source::Vision {
                    frames,
                    human: HumanMapper::new(HumanMapping::default()),
                    ended: false,
                    outlines,
                    view: None,
                }
            }
        };
        let nl = if input == Input::Keyboard {
            "\r\n"
        } else {
            "\n"
        };
        match input {
            Input::Keyboard => say(nl, HELP),
            Input::Gamepad => say(
                nl,
                "gamepad: leave the sticks and triggers at rest for calibration",
            ),
            Input::Net => say(
                nl,
                &format!(
                    "network stream: JSON over UDP on {listen} (protocol v1; send a heartbeat every 100 ms)"
                ),
            ),
            Input::Vision => say(
                nl,
                "vision: the recorded run's shells drive the robot (its clutch and mode requests too)",
            ),
        }
        Ok(Self {
            source,
            path,
            input,
            start: Instant::now(),
            nl,
            was_estopped: false,
            last_refusal: String::new(),
            failed: None,
            estop_flag: Arc::new(AtomicBool::new(false)),
        })
    }

    /// Writes a line over the status line.
    pub(crate) fn say(&self, text: &str) {
        say(self.nl, text);
    }

    /// With the vision input, draws the operator's tracked shells in the live view of
    /// `recorder`, beside the robot (their tracked poses moved by [`OPERATOR_IN_VIEW`]).
    pub(crate) fn show_shells_in(&mut self, recorder: &Arc<Mutex<ReportRecorder>>) {
        if let Source::Vision { outlines, view, .. } = &mut self.source {
            let boxes = outlines
                .iter()
                .map(|(_, half)| locoman_sim::SceneShape::Box(*half))
                .collect();
            if let Ok(mut r) = recorder.lock() {
                r.set_extras(boxes);
            }
            *view = Some(recorder.clone());
        }
    }
}

impl Operator for Teleop {
    fn command(&mut self, clock: &Clock, commander: &mut Commander) -> Control {
        let now = clock.time;
        // Real time: wait for the wall clock.
        let ahead = Duration::from_secs_f64(now).saturating_sub(self.start.elapsed());
        if !ahead.is_zero() {
            std::thread::sleep(ahead);
        }
        // The command path's clock is monotonic wall time: a loop that falls behind and
        // catches up must not age the operator's commands (simulated time would jump).
        let wall = self.start.elapsed().as_secs_f64();
        self.path.set_ready(clock.mission_time.is_some());
        if self.estop_flag.swap(false, Ordering::SeqCst) {
            self.path.estop();
        }
        let polled = match self.source.poll(wall, commander) {
            Ok(p) => p,
            Err(e) => {
                self.failed = Some(e);
                return Control::Stop;
            }
        };
        for note in &polled.notes {
            say(self.nl, note);
        }
        for (from, reply_to, cmd) in &polled.commands {
            let result = self.path.submit_from(cmd, *from, wall, commander);
            if let Err(e) = &result {
                self.last_refusal = e.to_string();
            }
            if let (Some((to, seq)), Source::Net { server, .. }) = (reply_to, &self.source) {
                server.reply(*to, *seq, result.map_err(|e| e.to_string()));
            }
        }
        self.path.tick(wall, commander);
        if polled.quit {
            return Control::Stop;
        }
        if self.path.estopped() {
            self.was_estopped = true;
            Control::Damp
        } else if self.was_estopped {
            // Back from an e-stop: a fresh controller, after a slow stand-up from where the
            // robot is.
            self.was_estopped = false;
            say(self.nl, "e-stop reset: standing up slowly");
            Control::Restart
        } else {
            Control::Run
        }
    }

    fn observe(&mut self, record: &TickRecord) {
        let now = record.time;
        let wall = self.start.elapsed().as_secs_f64();
        let watchdog = self.path.watchdog();
        if let Source::Net { server, .. } = &mut self.source {
            // The estimate the controller runs on (before the first one: the model's neutral
            // configuration, as nothing is estimated while settling).
            let q = &record.estimate_q;
            let v = record.velocity;
            server.publish(
                wall,
                &StateMessage {
                    v: locoman_teleop::net::PROTOCOL_VERSION,
                    kind: "state".into(),
                    t: now,
                    mode: record.state.to_string(),
                    estop: self.path.estopped(),
                    watchdog,
                    base: BasePose {
                        p: [q[0], q[1], q[2]],
                        q: [q[3], q[4], q[5], q[6]],
                    },
                    velocity: [v.vx, v.vy, v.yaw_rate],
                    jaws: record.jaws,
                },
            );
        }
        if record.tick % 100 == 0 && self.input != Input::Net {
            let v = record.velocity;
            let mut err = std::io::stderr();
            let _ = write!(
                err,
                "\r\x1b[2Kt {now:6.1} s · {} · v ({:.2}, {:.2}, {:.2}) · {watchdog}{}{}",
                record.state,
                v.vx,
                v.vy,
                v.yaw_rate,
                if self.path.estopped() {
                    " · E-STOP"
                } else {
                    ""
                },
                if self.last_refusal.is_empty() {
                    String::new()
                } else {
                    format!(" · refused: {}", self.last_refusal)
                }
            );
            let _ = err.flush();
        }
    }
}

/// Runs the teleoperation loop.
pub fn run(args: Args) -> Result<()> {
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be a positive number of seconds"
        );
    }
    let model = locoman_model::assets::locoman();
    let scene = crate::sim::load_scene(&args.scene)?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let mut runtime = Runtime::new(&model, RuntimeConfig::standing_at(scene.sim.initial_height))?;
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
    let mut teleop = Teleop::new(
        args.input,
        args.listen,
        args.config.as_deref(),
        args.vision.feed()?.map(|f| (&args.vision.setup, f)),
    )?;
    teleop.show_shells_in(&recorder);
    // The keyboard input's Space goes through the command path; the listener leaves the
    // terminal to it.
    let estop = EstopListener::start(args.estop_listen, teleop.estop_flag.clone(), false)
        .with_context(|| format!("listening for e-stops on {}", args.estop_listen))?;
    teleop.say(&format!(
        "e-stop: {{\"v\":1,\"cmd\":{{\"type\":\"estop\"}}}} to udp://{} (its own socket and thread)",
        estop.local_addr()
    ));
    if let Some(v) = &_view {
        teleop.say(&format!("live view: http://{}/", v.addr()));
    }
    // The session's log and the Foxglove live view, when asked for: one recorder, off the
    // control thread; a full queue drops ticks from the log rather than delay the robot.
    let geoms = robot.mujoco().scene_geoms();
    let shapes: Vec<_> = geoms.iter().map(|g| g.shape).collect();
    let mut poses = Vec::with_capacity(geoms.len());
    let mut mcap = match (&args.out, args.foxglove) {
        (None, None) => None,
        (out, foxglove) => Some(crate::run_log::start_recorder(
            &model,
            out.as_deref(),
            foxglove,
            false,
            &shapes,
            |line| teleop.say(line),
        )?),
    };
    let dt = robot.control_dt();
    teleop.start = Instant::now();
    let ticks = args.duration.map(|d| (d / dt).ceil() as usize);
    let ran = runtime.run(&mut robot, &mut teleop, ticks, |robot, record| {
        if let Ok(mut rec) = recorder.lock() {
            rec.record_tick(robot, Some(record))?;
        }
        if let Some(m) = mcap.as_mut() {
            robot
                .mujoco()
                .geom_poses_into(geoms.iter().map(|g| g.id), &mut poses);
            let truth = locoman_robot::GroundTruthSource::ground_truth(robot);
            m.record_with_scene(record, Some(truth), &poses)?;
        }
        Ok::<(), anyhow::Error>(())
    });
    if let Some(m) = mcap.take() {
        let stats = m.finish().context("finishing the session's log")?;
        if let Some(dir) = &args.out {
            teleop.say(&format!(
                "session log: {} ({} ticks, {} dropped)",
                locoman_log::mcap_path(dir).display(),
                stats.ticks,
                stats.dropped
            ));
        }
    }
    let ran = ran?;
    if let Some(e) = teleop.failed {
        return Err(e);
    }
    teleop.say(&format!(
        "teleoperation ended after {:.1} s: {} commands accepted, {} refused",
        ran as f64 * dt,
        teleop.path.counts.0,
        teleop.path.counts.1
    ));
    Ok(())
}
