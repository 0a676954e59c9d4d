//! `locoman bench dynamics`: times each dynamics algorithm per call on random states and prints
//! median and p99, optionally beside a baseline run (a file saved with `--save`, or the output
//! of `tools/oracle/bench_pinocchio.sh`, which writes the same JSON for Pinocchio in C++).
//!
//! Method: 64 random states are cycled; every call is timed alone with the monotonic clock and
//! the clock's own median overhead is subtracted; the suite runs `--rounds` times and each
//! algorithm reports its least disturbed round (lowest median, with that round's p99). Timing belongs here and in the criterion
//! benches, never in unit tests.

use crate::robot::RobotArgs;
use anyhow::{Context, Result};
use locoman_dynamics::algorithm::{aba, cholesky, com, crba, frames, kinematics, rnea};
use locoman_dynamics::sampling::{random_state, random_vector};
use locoman_dynamics::{Data, ReferenceFrame};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

/// What to benchmark.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Target {
    /// The rigid-body dynamics algorithms.
    Dynamics,
    /// Simulator steps: raw `mj_step` on LocoMan standing on four feet, and the full backend
    /// step with the joint PD (per physics step).
    Sim,
    /// One whole-body controller tick per operation mode.
    Wbc,
    /// The vision platform: detection and shell poses for three 720p cameras, per frame.
    Vision,
}

/// Arguments of `locoman bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to benchmark.
    #[arg(value_enum)]
    pub(crate) target: Target,
    #[command(flatten)]
    pub(crate) robot: RobotArgs,
    /// Timed calls per algorithm.
    #[arg(long, default_value_t = 20_000)]
    pub(crate) samples: usize,
    /// Frame used by the frame benchmarks (default: the right gripper, else the last frame).
    #[arg(long)]
    pub(crate) frame: Option<String>,
    /// Repeat the whole suite this many times and keep, per algorithm, the round with the
    /// lowest median (shared machines are noisy; this is also what the Pinocchio harness does).
    #[arg(long, default_value_t = 5)]
    pub(crate) rounds: usize,
    /// Only these algorithms (comma-separated names, as printed); with `bench wbc`, these
    /// modes.
    #[arg(long, value_delimiter = ',')]
    pub(crate) only: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Also write the results as JSON to this file (to serve as a later baseline).
    #[arg(long, value_name = "FILE")]
    pub(crate) save: Option<PathBuf>,
    /// Previous runs' JSON to compare with, side by side (several files, comma-separated, are
    /// merged: per algorithm the lowest median).
    #[arg(long, value_name = "FILE", value_delimiter = ',')]
    pub(crate) baseline: Vec<PathBuf>,
    /// With `bench sim`: also write `scene.mjcf` and `initial.json` (state, controls, steps) to
    /// this folder, for `tools/bench/sim_python.py` to time the same loop in Python.
    #[arg(long, value_name = "DIR")]
    pub(crate) export: Option<PathBuf>,
    /// Do not measure: report these saved runs of ours instead (merged like --baseline). With
    /// runs saved alternately with the baseline's, both sides see the same machine conditions.
    #[arg(long, value_name = "FILE", value_delimiter = ',')]
    pub(crate) from: Vec<PathBuf>,
    /// With `bench wbc`: also time each stage of the tick (median and p99 per stage and mode).
    #[arg(long)]
    pub(crate) stages: bool,
    /// With `bench wbc`: a JSON printed by the reference harness
    /// (`../shared/tools/refwbc/run.sh`) to print the speed-up against, per mode.
    #[arg(long, value_name = "FILE")]
    pub(crate) reference: Option<PathBuf>,
    /// With `bench sim`: time the closed loop of `locoman sim` instead (whole loop, physics
    /// alone, controller alone; `--samples` control ticks).
    #[arg(long)]
    pub(crate) closed_loop: bool,
    /// With `bench wbc`: also time the ticks with clarabel in place of the dense QP.
    #[arg(long)]
    pub(crate) clarabel: bool,
}

/// Reads and merges saved reports: per algorithm, the entry with the lowest median.
pub(crate) fn merged(paths: &[PathBuf]) -> Result<Option<Report>> {
    let mut out: Option<Report> = None;
    for path in paths {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let report: Report = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a bench report", path.display()))?;
        match &mut out {
            None => out = Some(report),
            Some(acc) => {
                acc.rounds += report.rounds;
                for row in report.results {
                    match acc.results.iter_mut().find(|r| r.name == row.name) {
                        Some(best) if best.median_ns <= row.median_ns => {}
                        Some(best) => *best = row,
                        None => acc.results.push(row),
                    }
                }
            }
        }
    }
    Ok(out)
}

/// One algorithm's timing.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct Row {
    /// Algorithm name (shared with the Pinocchio harness).
    pub name: String,
    /// Median time per call, ns.
    pub median_ns: f64,
    /// 99th percentile per call, ns.
    pub p99_ns: f64,
}

/// A whole run.
#[derive(Serialize, Deserialize, Debug)]
pub struct Report {
    /// Who produced it (`locoman-rs` or `pinocchio`).
    pub implementation: String,
    /// Robot name.
    pub robot: String,
    /// Degrees of freedom.
    pub nv: usize,
    /// Timed calls per algorithm.
    pub samples: usize,
    /// Rounds run (each algorithm reports its lowest-median round).
    #[serde(default = "one")]
    pub rounds: usize,
    /// Subtracted clock overhead, ns.
    pub timer_overhead_ns: f64,
    /// Per-algorithm results.
    pub results: Vec<Row>,
}

fn one() -> usize {
    1
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let idx = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[idx]
}

pub(crate) fn timer_overhead() -> f64 {
    let mut s: Vec<f64> = (0..20_000)
        .map(|_| {
            let t = Instant::now();
            black_box(());
            t.elapsed().as_nanos() as f64
        })
        .collect();
    s.sort_by(f64::total_cmp);
    percentile(&s, 0.5)
}

/// The row of timings `samples` (ns, any order): median and p99.
pub(crate) fn row_of(name: &str, mut samples: Vec<f64>) -> Row {
    samples.sort_by(f64::total_cmp);
    Row {
        name: name.to_string(),
        median_ns: percentile(&samples, 0.5),
        p99_ns: percentile(&samples, 0.99),
    }
}

/// Times `f(k)` for `samples` calls with `k` cycling over the states.
pub(crate) fn time<F: FnMut(usize)>(
    name: &str,
    samples: usize,
    overhead: f64,
    n_states: usize,
    mut f: F,
) -> Row {
    for k in 0..samples.min(2000) {
        f(k % n_states);
    }
    let mut s = Vec::with_capacity(samples);
    for k in 0..samples {
        let t = Instant::now();
        f(k % n_states);
        s.push((t.elapsed().as_nanos() as f64 - overhead).max(0.0));
    }
    row_of(name, s)
}

/// The row of the round with the lowest median among `rounds` (at least one) runs of `one`.
pub(crate) fn best_round(rounds: usize, mut one: impl FnMut() -> Row) -> Row {
    let mut best = one();
    for _ in 1..rounds.max(1) {
        let row = one();
        if row.median_ns < best.median_ns {
            best = row;
        }
    }
    best
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    if let Some(report) = merged(&args.from)? {
        let baseline = merged(&args.baseline)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print_table(&report, baseline.as_ref());
            if let Target::Sim = args.target {
                print_rates(&report);
            }
        }
        return Ok(());
    }
    if let Target::Sim = args.target {
        return run_sim(&args);
    }
    if let Target::Wbc = args.target {
        return crate::bench_wbc::run(&args);
    }
    if let Target::Vision = args.target {
        return crate::bench_vision::run(args.json);
    }
    let model = args.robot.load()?;
    let frame = match &args.frame {
        Some(name) => model
            .frame_id(name)
            .with_context(|| format!("no frame `{name}`"))?,
        None => locoman_model::RobotLayout::from_model(&model)
            .ok()
            .and_then(|l| l.grippers().ok())
            .map_or(model.frames.len() - 1, |g| g[0]),
    };
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(1);
    let states: Vec<_> = (0..64).map(|_| random_state(&model, &mut rng)).collect();
    let taus: Vec<Vec<f64>> = (0..64)
        .map(|_| random_vector(model.nv, 1.0, &mut rng))
        .collect();
    let zero = vec![0.0; model.nv];
    let mut data = Data::new(&model);
    let mut jac = DMatrix::zeros(6, model.nv);
    let mut rhs = DVector::zeros(model.nv);
    let n = states.len();
    let m = &model;
    let samples = args.samples.max(100);
    let overhead = timer_overhead();

    let names = [
        "forward_kinematics",
        "forward_kinematics_acc",
        "frame_placements",
        "frame_jacobian",
        "jdot_qdot",
        "crba",
        "rnea",
        "nonlinear_effects",
        "gravity",
        "aba",
        "cholesky_decompose",
        "cholesky_solve",
        "center_of_mass",
    ];
    for name in &args.only {
        anyhow::ensure!(
            names.contains(&name.as_str()),
            "unknown algorithm `{name}`; known: {}",
            names.join(", ")
        );
    }
    let names: Vec<&str> = names
        .into_iter()
        .filter(|n| args.only.is_empty() || args.only.iter().any(|o| o == n))
        .collect();
    let rounds = args.rounds.max(1);
    let bar = indicatif::ProgressBar::new((names.len() * rounds) as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
            .expect("static template"),
    );
    let mut results: Vec<Row> = Vec::new();
    for round in 0..rounds {
        for &name in &names {
            bar.set_message(format!("round {}/{rounds}: {name}", round + 1));
            let d = &mut data;
            let row = match name {
                "forward_kinematics" => time(name, samples, overhead, n, |k| {
                    kinematics::forward_kinematics(m, d, black_box(&states[k].0)).unwrap();
                }),
                "forward_kinematics_acc" => time(name, samples, overhead, n, |k| {
                    let (q, v, a) = &states[k];
                    kinematics::forward_kinematics_acceleration(m, d, black_box(q), v, a).unwrap();
                }),
                "frame_placements" => time(name, samples, overhead, n, |k| {
                    kinematics::forward_kinematics(m, d, black_box(&states[k].0)).unwrap();
                    kinematics::update_frame_placements(m, d);
                }),
                "frame_jacobian" => time(name, samples, overhead, n, |k| {
                    let q = black_box(&states[k].0);
                    frames::compute_frame_jacobian(
                        m,
                        d,
                        q,
                        frame,
                        ReferenceFrame::LocalWorldAligned,
                        &mut jac,
                    )
                    .unwrap();
                    black_box(&jac);
                }),
                "jdot_qdot" => time(name, samples, overhead, n, |k| {
                    let (q, v, _) = &states[k];
                    kinematics::forward_kinematics_acceleration(m, d, black_box(q), v, &zero)
                        .unwrap();
                    black_box(
                        frames::frame_classical_acceleration(
                            m,
                            d,
                            frame,
                            ReferenceFrame::LocalWorldAligned,
                        )
                        .unwrap(),
                    );
                }),
                "crba" => time(name, samples, overhead, n, |k| {
                    black_box(crba::crba(m, d, black_box(&states[k].0)).unwrap());
                }),
                "rnea" => time(name, samples, overhead, n, |k| {
                    let (q, v, a) = &states[k];
                    black_box(rnea::rnea(m, d, black_box(q), v, a).unwrap());
                }),
                "nonlinear_effects" => time(name, samples, overhead, n, |k| {
                    let (q, v, _) = &states[k];
                    black_box(rnea::nonlinear_effects(m, d, black_box(q), v).unwrap());
                }),
                "gravity" => time(name, samples, overhead, n, |k| {
                    black_box(rnea::gravity(m, d, black_box(&states[k].0)).unwrap());
                }),
                "aba" => time(name, samples, overhead, n, |k| {
                    let (q, v, _) = &states[k];
                    black_box(aba::aba(m, d, black_box(q), v, &taus[k]).unwrap());
                }),
                "cholesky_decompose" => {
                    crba::crba(m, d, &states[0].0)?;
                    time(name, samples, overhead, n, |_| {
                        cholesky::decompose(m, d).unwrap();
                    })
                }
                "cholesky_solve" => {
                    crba::crba(m, d, &states[0].0)?;
                    cholesky::decompose(m, d)?;
                    time(name, samples, overhead, n, |k| {
                        rhs.copy_from_slice(&taus[k]);
                        cholesky::solve_vector(m, d, &mut rhs).unwrap();
                        black_box(&rhs);
                    })
                }
                "center_of_mass" => time(name, samples, overhead, n, |k| {
                    black_box(com::center_of_mass(m, d, black_box(&states[k].0)).unwrap());
                }),
                _ => unreachable!("every name has a case"),
            };
            // Keep, per algorithm, the round with the lowest median (the least disturbed one).
            match results.iter_mut().find(|r| r.name == row.name) {
                Some(best) if best.median_ns <= row.median_ns => {}
                Some(best) => *best = row,
                None => results.push(row),
            }
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let report = Report {
        implementation: "locoman-rs".into(),
        robot: model.name.clone(),
        nv: model.nv,
        samples,
        rounds,
        timer_overhead_ns: overhead,
        results,
    };
    if let Some(path) = &args.save {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let baseline = merged(&args.baseline)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    print_table(&report, baseline.as_ref());
    Ok(())
}

pub(crate) fn print_table(report: &Report, baseline: Option<&Report>) {
    println!(
        "{} on `{}` (nv = {}), {} calls per algorithm, best of {} rounds, times per call in µs",
        report.implementation, report.robot, report.nv, report.samples, report.rounds
    );
    match baseline {
        None => {
            println!("{:<36} {:>10} {:>10}", "algorithm", "median", "p99");
            for r in &report.results {
                println!(
                    "{:<36} {:>10.3} {:>10.3}",
                    r.name,
                    r.median_ns / 1e3,
                    r.p99_ns / 1e3
                );
            }
        }
        Some(b) => {
            println!(
                "baseline: {} on `{}` (nv = {})",
                b.implementation, b.robot, b.nv
            );
            println!(
                "{:<36} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8}",
                "algorithm", "median", "p99", "base med", "base p99", "ratio", "p99 ratio"
            );
            for r in &report.results {
                match b.results.iter().find(|x| x.name == r.name) {
                    Some(x) => println!(
                        "{:<36} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>8.2} {:>8.2}",
                        r.name,
                        r.median_ns / 1e3,
                        r.p99_ns / 1e3,
                        x.median_ns / 1e3,
                        x.p99_ns / 1e3,
                        r.median_ns / x.median_ns,
                        r.p99_ns / x.p99_ns
                    ),
                    None => println!(
                        "{:<36} {:>10.3} {:>10.3} {:>10} {:>10}",
                        r.name,
                        r.median_ns / 1e3,
                        r.p99_ns / 1e3,
                        "-",
                        "-"
                    ),
                }
            }
            println!("ratio = ours / baseline (below 1 is faster)");
        }
    }
}

/// What `tools/bench/sim_python.py` needs to run the same loop.
#[derive(Serialize)]
struct SimExport {
    qpos: Vec<f64>,
    ctrl: Vec<f64>,
    steps: usize,
    reset_every: usize,
}

/// `locoman bench sim`.
fn run_sim(args: &Args) -> Result<()> {
    if args.closed_loop {
        return crate::bench_closed_loop::run(args);
    }
    use locoman_robot::Robot;
    let model = args.robot.load()?;
    let scene = locoman_sim::Scene::default();
    let config = locoman_sim::SimConfig::default();
    let target = locoman_model::assets::standing_configuration(&model, config.initial_height);
    let cmd = locoman_control::joint_pd::stand_command(&model, &target);
    let samples = args.samples.max(100);
    let reset_every = 2000;
    let overhead = timer_overhead();

    // Raw physics: the compiled scene, standing, constant controls (the stand's feed-forward).
    let mut robot = locoman_sim::SimRobot::new(&model, config.clone(), &scene)?;
    let initial_qpos = robot.mujoco().data.qpos().to_vec();
    let mut ctrl = vec![0.0; robot.mujoco().data.ctrl().len()];
    for (j, c) in model.actuated_joints().zip(&cmd.joints) {
        if let Some(id) = robot
            .mujoco()
            .mj
            .name_to_id(locoman_sim::mujoco::MjtObj::mjOBJ_ACTUATOR, &j.name)
        {
            ctrl[id] = c.tau_ff;
        }
    }
    if let Some(dir) = &args.export {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("scene.mjcf"), &robot.mujoco().mjcf)?;
        let export = SimExport {
            qpos: initial_qpos.clone(),
            ctrl: ctrl.clone(),
            steps: samples,
            reset_every,
        };
        std::fs::write(
            dir.join("initial.json"),
            serde_json::to_string(&export)? + "\n",
        )?;
    }
    let mut rounds_raw: Vec<Row> = Vec::new();
    let mut rounds_pd: Vec<Row> = Vec::new();
    let mut rounds_loop: Vec<Row> = Vec::new();
    for _ in 0..args.rounds.max(1) {
        let sim = robot.mujoco_mut();
        let mut t = Vec::with_capacity(samples);
        for k in 0..samples {
            if k % reset_every == 0 {
                sim.data.reset();
                sim.data.qpos_mut().copy_from_slice(&initial_qpos);
                sim.data.ctrl_mut().copy_from_slice(&ctrl);
            }
            let start = Instant::now();
            sim.data.step();
            t.push((start.elapsed().as_nanos() as f64 - overhead).max(0.0));
        }
        rounds_raw.push(row_of("mj_step", t));
        // The backend: PD evaluated every physics step, sensors and ground truth every tick.
        robot.reset(&target)?;
        let substeps = robot.substeps() as f64;
        let ticks = (samples / robot.substeps()).max(10);
        let mut t = Vec::with_capacity(ticks);
        for k in 0..ticks {
            if k % (reset_every / robot.substeps()) == 0 {
                robot.reset(&target)?;
            }
            robot.write(&cmd)?;
            let start = Instant::now();
            robot.step()?;
            t.push((start.elapsed().as_nanos() as f64 - overhead).max(0.0) / substeps);
        }
        rounds_pd.push(row_of("sim_robot_physics_step", t));
        // The closed loop: one runtime tick (estimator policy, commander, WBIC, joint PD) and
        // its physics, in stance after the settle; per control tick.
        let mut closed = locoman_sim::SimRobot::new(&model, config.clone(), &scene)?;
        let mut runtime = locoman_runtime::Runtime::new(
            &model,
            locoman_runtime::RuntimeConfig::standing_at(config.initial_height),
        )?;
        let mut idle = locoman_runtime::Idle;
        let settle = (locoman_runtime::SETTLE_S / closed.control_dt()).round() as usize;
        for _ in 0..settle + 1 {
            runtime.tick(&mut closed, &mut idle)?;
        }
        let mut t = Vec::with_capacity(ticks);
        for _ in 0..ticks {
            let start = Instant::now();
            runtime.tick(&mut closed, &mut idle)?;
            t.push((start.elapsed().as_nanos() as f64 - overhead).max(0.0));
        }
        rounds_loop.push(row_of("runtime_tick_closed_loop", t));
    }
    let best = |rows: Vec<Row>| {
        rows.into_iter()
            .min_by(|a, b| a.median_ns.total_cmp(&b.median_ns))
            .expect("one round")
    };
    let report = Report {
        implementation: "locoman-rs (mujoco-rs 7.0.0, MuJoCo 3.17.0)".into(),
        robot: model.name.clone(),
        nv: model.nv,
        samples,
        rounds: args.rounds.max(1),
        timer_overhead_ns: overhead,
        results: vec![best(rounds_raw), best(rounds_pd), best(rounds_loop)],
    };
    if let Some(path) = &args.save {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")?;
    }
    let baseline = merged(&args.baseline)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    print_table(&report, baseline.as_ref());
    print_rates(&report);
    Ok(())
}

/// Steps (or, for the closed loop, control ticks) per second from per-step medians.
fn print_rates(report: &Report) {
    for r in &report.results {
        let unit = if r.name.starts_with("runtime") {
            "ticks/s"
        } else {
            "steps/s"
        };
        println!("{:<24} {:>10.0} {unit}", r.name, 1e9 / r.median_ns);
    }
}
