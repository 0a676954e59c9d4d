//! `locoman track`: the paper's trajectory-tracking experiment (§V-C, Table IV, Fig. 5). Runs
//! the five Table IV tasks and Fig. 5's rectangle (or the tasks of a TOML file) in MuJoCo,
//! prints the MAEs beside the paper's and writes `tracking.json` and one `<task>.png` per task (commanded vs actual per
//! axis, and in 3D) into the output folder.

use anyhow::{Context, Result};
use locoman_experiments::tracking::{
    fig5_task, parse_tasks, run_task, table_iv_tasks, StateSource, TrackConfig, TrackResult,
    PAPER_FIG5, PAPER_TABLE_IV,
};
use locoman_viz::plot::tracking_png;
use std::path::PathBuf;

/// Arguments of `locoman track`.
#[derive(clap::Args)]
pub struct Args {
    /// A task file (TOML, format in the docs: docs/experiments.md); default: Table IV's tasks
    /// and Fig. 5's rectangle.
    #[arg(long)]
    file: Option<PathBuf>,
    /// Scene name or file (default `flat`, with Go1-like sensor noise).
    #[arg(long, default_value = "flat")]
    scene: String,
    /// The estimate the controller runs on while tracking: `kinematic` (the paper's) or `kalman`.
    #[arg(long, default_value = "kinematic", value_parser = ["kinematic", "kalman"])]
    estimator: String,
    /// Output folder.
    #[arg(long, default_value = "runs/track")]
    out: PathBuf,
    /// Ideal actuators (exact PD torques, no latency) instead of the real robot's Go1 motors,
    /// XC330 servos and latencies (docs/experiments.md compares the two).
    #[arg(long)]
    ideal_actuators: bool,
    /// Print the results as JSON on stdout instead of a table.
    #[arg(long)]
    json: bool,
    /// Through the real backend on the hardware-in-the-loop bench: each task stands the robot
    /// up from lying behind the safety layer and runs over the Go1 UDP link at 500 Hz and the
    /// servo bus, measured against the bench's simulator.
    #[arg(long)]
    hil: bool,
    /// Tasks run at once, one a thread (0: one per core; the bench runs one at a time); the
    /// results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// One task through the real backend on a fresh bench (see `--hil`).
fn run_task_on_bench(
    task: &locoman_experiments::tracking::TrackTask,
    config: &TrackConfig,
    progress: &mut dyn FnMut(f64),
) -> Result<TrackResult> {
    use locoman_hil::{HilBench, HilConfig};
    use locoman_real::{Go1Robot, SafetyConfig, SafetyLayer};
    let model = locoman_model::assets::locoman();
    let bench = HilBench::start(HilConfig {
        scene: config.scene.clone(),
        ..HilConfig::default()
    })?;
    let mut robot = Go1Robot::connect(&model, bench.go1_config())?;
    robot.attach_arms(bench.arm_servos()?, 4);
    let mut safe = SafetyLayer::new(robot, &model, SafetyConfig::default());
    safe.preflight(25)?;
    let standing = locoman_model::assets::standing_joint_angles(&model);
    safe.stand_up(&standing, 3.0)
        .map_err(|t| anyhow::anyhow!("stand-up stopped: {t}"))?;
    let result = locoman_experiments::tracking::run_task_on(
        task,
        config,
        &mut safe,
        &|_| bench.ground_truth(),
        progress,
    )?;
    if let Some(t) = safe.tripped() {
        anyhow::bail!("{}: the safety layer tripped: {t}", task.name);
    }
    Ok(result)
}

/// Runs the tasks.
pub fn run(args: Args) -> Result<()> {
    // The paper's figures per task, where it has them (`NaN` for a missing entry).
    let (tasks, paper): (_, Vec<[f64; 4]>) = match &args.file {
        Some(f) => {
            let text =
                std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
            (
                parse_tasks(&text).with_context(|| format!("in {}", f.display()))?,
                Vec::new(),
            )
        }
        None => {
            let mut tasks = table_iv_tasks();
            tasks.push(fig5_task());
            let mut paper = PAPER_TABLE_IV.to_vec();
            paper.push([PAPER_FIG5.0 * 1e3, f64::NAN, f64::NAN, PAPER_FIG5.1]);
            (tasks, paper)
        }
    };
    let mut scene = crate::sim::load_scene(&args.scene)?;
    if !args.ideal_actuators {
        scene.sim = scene.sim.realistic();
    }
    let config = TrackConfig {
        scene,
        control_on: if args.estimator == "kalman" {
            StateSource::Kalman
        } else {
            StateSource::Kinematic
        },
        ..TrackConfig::default()
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    // The tasks on every core (the bench's emulators take fixed ports: one at a time there).
    let threads = if args.hil {
        1
    } else {
        locoman_experiments::parallel::thread_count(args.threads)
    };
    let bar = indicatif::ProgressBar::new(tasks.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} tasks ({eta})")
            .expect("static template"),
    );
    let outcomes = locoman_experiments::parallel::map_in_order(
        &tasks,
        threads,
        &|n| bar.set_position(n as u64),
        |_, task| -> Result<TrackResult> {
            let result = if args.hil {
                run_task_on_bench(task, &config, &mut |_| {})?
            } else {
                run_task(task, &config, &mut |_| {})?
            };
            let png = args.out.join(format!("{}.png", file_name(&task.name)));
            tracking_png(&png, task, &result)?;
            Ok(result)
        },
    );
    let results = outcomes.into_iter().collect::<Result<Vec<TrackResult>>>()?;
    bar.finish_and_clear();
    let report = serde_json::json!({ "tasks": tasks, "results": results });
    std::fs::write(
        args.out.join("tracking.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    println!(
        "{:<28} {:>22} | {:>22} | {:>22}",
        "MAE (mm, rad)",
        "end effector t / R",
        "torso t / R",
        if paper.is_empty() {
            ""
        } else {
            "paper (Table IV, Fig. 5)"
        }
    );
    for (k, r) in results.iter().enumerate() {
        let pair = |m: Option<locoman_experiments::tracking::Mae>| match m {
            Some(m) if m.rotation_rad.is_finite() => {
                format!("{:.2} / {:.4}", m.translation_m * 1e3, m.rotation_rad)
            }
            Some(m) => format!("{:.2} / -", m.translation_m * 1e3),
            None => "- / -".into(),
        };
        let paper_cols = if let Some(p) = paper.get(k) {
            let f = |x: f64, d: usize| {
                if x.is_finite() {
                    format!("{x:.d$}")
                } else {
                    "-".into()
                }
            };
            format!(
                "{} / {}  {} / {}",
                f(p[0], 2),
                f(p[1], 3),
                f(p[2], 2),
                f(p[3], 4)
            )
        } else {
            String::new()
        };
        println!(
            "{:<28} truth    {:>13} | {:>22} | {paper_cols}",
            r.task,
            pair(r.end_effector_truth),
            pair(Some(r.torso_truth))
        );
        println!(
            "{:<28} estimate {:>13} | {:>22} |",
            "",
            pair(r.end_effector_estimate),
            pair(Some(r.torso_estimate))
        );
    }
    println!("\nplots and tracking.json in {}", args.out.display());
    Ok(())
}

fn file_name(task: &str) -> String {
    task.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}
