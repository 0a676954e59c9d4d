//! `locoman sim`: runs the robot in the MuJoCo simulator — a mission through the commander and
//! the WBIC, the WBIC swaying the torso, or the PD stand — and writes a run folder: `log.csv`
//! (ground truth, sensors and the estimate per control tick), `scene.mjcf` (the compiled
//! model), `summary.json` and, with `--report`, `report.html`.

use crate::robot::RobotArgs;
use crate::run_log::{RunLog, Summary};
use anyhow::{Context, Result};
use locoman_robot::{GroundTruthSource, Robot};
use locoman_sim::{Scene, SimRobot};
use std::path::PathBuf;

/// Arguments of `locoman sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// A built-in scene (flat, bed, cabinet, objects) or a scene TOML file.
    #[arg(long, default_value = "flat")]
    pub scene: String,
    /// Simulated time, s.
    #[arg(long, default_value_t = 5.0)]
    pub duration: f64,
    /// Run folder (default: `runs/sim-<unix time>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Who drives the joints: `wbc` (the commander and the whole-body controller on the
    /// estimate, swaying the torso in stance after 0.5 s of PD stand) or `stand` (PD stand
    /// only).
    #[arg(long, value_enum, default_value = "wbc")]
    pub controller: Controller,
    /// Run a mission instead: a built-in one (`tour`) or a mission TOML file (timed FSM requests,
    /// velocities and torso offsets; see `locoman_commander::mission`). The commander and the
    /// WBIC run on the Kalman-filter estimate; the mission clock starts after 0.5 s of PD stand.
    #[arg(long, value_name = "NAME|FILE")]
    pub mission: Option<String>,
    /// Also write `report.html`: a 3D replay of the run and its plots, self-contained, for a
    /// browser.
    #[arg(long)]
    pub report: bool,
    /// Also write `run.rrd`, a Rerun recording of the run (open it with `rerun run.rrd`). Needs
    /// a build with `--features rerun` (off by default: it takes minutes to build).
    #[arg(long)]
    pub rrd: bool,
    /// Also write `log.csv`, one text row per tick, for spreadsheets (the run's log is
    /// `run.mcap`, for Foxglove and other MCAP readers).
    #[arg(long)]
    pub csv: bool,
    /// Serve the run live over the Foxglove WebSocket protocol on this address (e.g.
    /// 127.0.0.1:8765; open it in Foxglove with "Open connection").
    #[arg(long, value_name = "ADDR")]
    pub foxglove: Option<std::net::SocketAddr>,
}

use locoman_commander::{Commander, TorsoOffset};
use locoman_runtime::{Clock, Control, MissionOperator, Operator, Runtime, TickRecord};

/// Built-in missions (`assets/missions/`).
const BUILTIN_MISSIONS: [(&str, &str); 2] = [
    ("tour", include_str!("../../../assets/missions/tour.toml")),
    (
        "under_bed",
        include_str!("../../../assets/missions/under_bed.toml"),
    ),
];

/// Loads a mission by built-in name or path.
pub fn load_mission(arg: &str) -> Result<locoman_commander::Mission> {
    let text = match BUILTIN_MISSIONS.iter().find(|(n, _)| *n == arg) {
        Some((_, t)) => t.to_string(),
        None => std::fs::read_to_string(arg).with_context(|| format!("reading mission {arg}"))?,
    };
    locoman_commander::Mission::from_toml(&text).with_context(|| format!("mission {arg}"))
}

/// Who drives the joints in `locoman sim`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Controller {
    /// The commander and the whole-body controller on the estimate, swaying the torso.
    #[default]
    Wbc,
    /// PD stand with weight feed-forward.
    Stand,
}

/// The default `locoman sim` operator: sways the torso in stance about its start pose, faded
/// in over 1 s (a 6 s period, within the commander's torso approach rates of 0.05 m/s and
/// 0.2 rad/s, so the commander follows it without lag).
pub(crate) struct Sway;

impl Sway {
    /// Amplitudes: x, y, z (m) and roll, pitch, yaw (rad).
    const POSITION: [f64; 3] = [0.02, 0.02, 0.025];
    const ROTATION: [f64; 3] = [0.08, 0.1, 0.12];
    const PERIOD_S: f64 = 6.0;
}

impl Operator for Sway {
    fn command(&mut self, clock: &Clock, commander: &mut Commander) -> Control {
        let Some(t) = clock.mission_time else {
            return Control::Run;
        };
        let s = (t / 1.0).clamp(0.0, 1.0) * (std::f64::consts::TAU * t / Self::PERIOD_S).sin();
        let [x, y, z] = Self::POSITION.map(|a| a * s);
        let [roll, pitch, yaw] = Self::ROTATION.map(|a| a * s);
        if let Err(e) = commander.set_torso_offset(TorsoOffset {
            x,
            y,
            z,
            roll,
            pitch,
            yaw,
        }) {
            tracing::warn!("sway: {e}");
        }
        Control::Run
    }
}

/// Loads a scene by built-in name or path.
pub fn load_scene(arg: &str) -> Result<Scene> {
    if locoman_sim::scene::BUILTIN_SCENES
        .iter()
        .any(|(n, _)| *n == arg)
    {
        return Ok(Scene::builtin(arg)?);
    }
    Ok(Scene::from_file(arg)?)
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!(
        args.duration.is_finite() && args.duration > 0.0 && args.duration <= 3600.0,
        "--duration must be in (0, 3600] s"
    );
    if args.rrd && !cfg!(feature = "rerun") {
        anyhow::bail!(
            "--rrd needs a build with the rerun feature: cargo build --release -p locoman-cli --features rerun"
        );
    }
    let model = args.robot.load()?;
    let mut scene = load_scene(&args.scene)?;
    // Validate every input before anything is written: a bad mission leaves no run folder.
    let mission = args.mission.as_deref().map(load_mission).transpose()?;
    if let Some(m) = &mission {
        // The mission's faults, in mission time, join the scene's.
        let faults = locoman_sim::faults::mission_faults(&m.faults, locoman_runtime::SETTLE_S)
            .with_context(|| format!("mission {}", args.mission.as_deref().unwrap_or("")))?;
        scene.faults.extend(faults);
    }
    let mut operator: Box<dyn Operator> = match (mission, args.controller) {
        (Some(m), _) => Box::new(MissionOperator::new(m)),
        (None, Controller::Wbc) => Box::new(Sway),
        (None, Controller::Stand) => Box::new(locoman_runtime::Idle),
    };
    let config = locoman_experiments::runtime_config(&model, &scene);
    // The PD stand throughout when it is the controller: any model (a fixed base, a robot other
    // than LocoMan); the commander and the WBIC need a floating-base LocoMan or Go1.
    let stand_only = args.mission.is_none() && args.controller == Controller::Stand;
    let mut runtime = if stand_only {
        Runtime::stand_only(&model, config)?
    } else {
        Runtime::new(&model, config).with_context(|| {
            format!(
                "the {} controller needs a floating-base LocoMan or Go1 (`{}`, {:?} base); --controller stand holds any model",
                if args.mission.is_some() { "mission" } else { "wbc" },
                model.name,
                model.base
            )
        })?
    };
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let out = crate::run_log::run_folder(args.out, "sim")?;
    std::fs::write(out.join("scene.mjcf"), &robot.mujoco().mjcf)?;
    let steps = (args.duration / robot.control_dt()).round() as usize;

    let mut log = RunLog::create(&out, &model, robot.ground_truth(), args.csv)?;
    let geoms = robot.mujoco().scene_geoms();
    let shapes: Vec<_> = geoms.iter().map(|g| g.shape).collect();
    let mut mcap =
        crate::run_log::start_recorder(&model, Some(&out), args.foxglove, true, &shapes, |line| {
            println!("{line}")
        })?;
    let mut poses = Vec::with_capacity(geoms.len());

    let bar = indicatif::ProgressBar::new(steps as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} ticks ({eta})")
            .expect("static template"),
    );
    let start = std::time::Instant::now();
    let mut recorder =
        (args.report || args.rrd).then(|| locoman_viz::report::ReportRecorder::new(&model));
    #[cfg(feature = "rerun")]
    if let (true, Some(rec)) = (args.rrd, recorder.as_mut()) {
        rec.record_rrd(&out.join("run.rrd"))?;
    }
    let mut k = 0usize;
    let mut each = |robot: &SimRobot, record: &TickRecord| -> Result<()> {
        log.record(Some(robot.ground_truth()), robot.read(), record.estimate())?;
        robot
            .mujoco()
            .geom_poses_into(geoms.iter().map(|g| g.id), &mut poses);
        mcap.record_with_scene(record, Some(robot.ground_truth()), &poses)?;
        if let Some(rec) = recorder.as_mut() {
            rec.record_tick(robot, Some(record))?;
        }
        if k % 400 == 0 {
            log.flush()?;
            bar.set_position(k as u64);
        }
        k += 1;
        Ok(())
    };
    let ran = runtime.run(&mut robot, operator.as_mut(), Some(steps), &mut each);
    log.flush()?;
    let logged = mcap.finish();
    if let Err(e) = ran {
        return Err(e).context(format!(
            "simulation stopped at tick {k}; the log so far is in {}",
            out.display()
        ));
    }
    let logged = logged.context("writing run.mcap")?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let simulated = steps as f64 * robot.control_dt();
    let summary = Summary {
        robot: model.name.clone(),
        scene: args.scene.clone(),
        simulated_s: simulated,
        control_steps: steps,
        physics_steps: steps * robot.substeps(),
        wall_s: wall,
        real_time_factor: simulated / wall,
        min_base_height_m: log.min_base_height(),
        max_base_drift_m: log.max_base_drift(),
        body_contact: log.body_contact,
        other_body_contact: log.other_body_contact,
        torso_contact: log.torso_contact,
        controller: match &args.mission {
            Some(m) => format!("mission {m}"),
            None => format!("{:?}", args.controller).to_lowercase(),
        },
        refused_ticks: runtime.refused(),
        sat_down_ticks: runtime.sat_down(),
        stale_ticks: runtime.stale_ticks(),
    };
    summary.write(&out)?;
    #[cfg(feature = "rerun")]
    if let (true, Some(rec)) = (args.rrd, &recorder) {
        rec.finish_rrd()?;
        println!("rerun recording: {}", out.join("run.rrd").display());
    }
    if let (true, Some(rec)) = (args.report, &recorder) {
        let title = format!(
            "{} in `{}` — {}",
            model.name, args.scene, summary.controller
        );
        let page = rec.write_report(
            &out,
            &title,
            &serde_json::to_value(&summary)?,
            &crate::run_log::folder_files(args.csv, &["summary.json", "scene.mjcf"]),
        )?;
        println!("report: {} ({} frames)", page.display(), rec.frames());
    }
    println!(
        "simulated {:.2} s of `{}` in scene `{}` with the {} controller ({:.1}× real time): {}, body contact: {}, refused ticks: {}",
        simulated, model.name, args.scene, summary.controller, summary.real_time_factor, summary.base_text(), summary.body_contact, summary.refused_ticks
    );
    println!(
        "run folder: {} ({}; {} ticks, {} messages in run.mcap)",
        out.display(),
        crate::run_log::folder_files(args.csv, &["scene.mjcf", "summary.json"]).join(", "),
        logged.ticks,
        logged.messages
    );
    anyhow::ensure!(
        summary.sat_down_ticks == 0,
        "the controller kept refusing and the robot sat down ({} ticks down): the run failed (see summary.json and run.mcap in {})",
        summary.sat_down_ticks,
        out.display()
    );
    Ok(())
}
