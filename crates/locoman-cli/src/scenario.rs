//! `locoman scenario`: the paper's real-world tasks in simulation (drawer, door, grasp under a
//! cabinet, carrying while trotting, bimanual grasp, charger insertion, pouring, socks), each with its physical criterion. Writes one run folder
//! per scenario with `report.html` (3D replay and plots) and `result.json`.

use anyhow::{Context, Result};
use locoman_experiments::parallel;
use locoman_experiments::scenarios::{
    run_scenario_with, scenario, Scenario, ScenarioResult, SCENARIOS,
};
use locoman_sim::ActuatorModel;
use locoman_viz::report::ReportRecorder;
use std::path::PathBuf;

/// Arguments of `locoman scenario`.
#[derive(clap::Args)]
pub struct Args {
    /// Which: drawer, door, cabinet_grasp, crawl_and_grasp, carry, bimanual_grasp, charger,
    /// pouring, hoisting, socks, or all.
    #[arg(default_value = "all")]
    name: String,
    /// Parent folder of the run folders.
    #[arg(long, default_value = "runs/scenarios")]
    out: PathBuf,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Ideal actuators (exact PD torques, no latency) instead of the real robot's Go1 motors,
    /// XC330 servos and latencies (the default of every scenario).
    #[arg(long)]
    ideal_actuators: bool,
    /// Scenarios run at once, one a thread (0: one per core); the results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// Beads drawn along each rope of a scene.
const ROPE_BEADS: usize = 24;
/// Their radius, m.
const ROPE_BEAD_M: f64 = 0.006;

/// [`ROPE_BEADS`] points spread along the polyline `path` by length, as poses.
fn rope_beads(
    path: &[nalgebra::Vector3<f64>; 3],
) -> impl Iterator<Item = Option<(nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>)>> + '_ {
    let (a, b) = ((path[1] - path[0]).norm(), (path[2] - path[1]).norm());
    (0..ROPE_BEADS).map(move |k| {
        let d = (a + b) * k as f64 / (ROPE_BEADS - 1) as f64;
        let p = if d <= a {
            path[0] + (path[1] - path[0]) * (d / a.max(1e-9))
        } else {
            path[1] + (path[2] - path[1]) * ((d - a) / b.max(1e-9))
        };
        Some((p, nalgebra::Matrix3::identity()))
    })
}

/// Runs scenario `s` into its run folder under `args.out`, with a progress bar in `bars`.
fn run_one(
    s: &Scenario,
    args: &Args,
    model: &locoman_model::Model,
    bars: &indicatif::MultiProgress,
) -> Result<ScenarioResult> {
    let dir = args.out.join(s.name);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut recorder = ReportRecorder::new(model);
    // The scene's ropes (MuJoCo tendons, which the scene's geoms do not include) drawn as beads
    // along their path.
    let ropes = locoman_sim::Scene::from_toml(s.scene)?.ropes;
    let baskets: Vec<String> = ropes.iter().map(|r| format!("{}_basket", r.name)).collect();
    recorder.set_extras(vec![
        locoman_sim::SceneShape::Sphere(ROPE_BEAD_M);
        ropes.len() * ROPE_BEADS
    ]);
    let mut beads = Vec::with_capacity(ropes.len() * ROPE_BEADS);
    let mut record_error = None;
    let bar = bars.add(
        indicatif::ProgressBar::new((s.duration_s * 400.0) as u64).with_style(
            indicatif::ProgressStyle::with_template("{msg:14} {bar:30} {pos}/{len} ticks")
                .expect("static template"),
        ),
    );
    bar.set_message(s.name);
    let actuators = if args.ideal_actuators {
        ActuatorModel::Ideal
    } else {
        s.actuators
    };
    let result = run_scenario_with(s, actuators, &mut |robot, runner| {
        bar.inc(1);
        beads.clear();
        for (rope, basket) in ropes.iter().zip(&baskets) {
            let sim = robot.mujoco();
            let (Some(run), Some(basket)) = (sim.body_pose(&rope.name), sim.body_pose(basket))
            else {
                continue;
            };
            beads.extend(rope_beads(&rope.path(run, basket)));
        }
        recorder.set_extra_poses(&beads);
        if let Err(e) = recorder.record_tick(robot, Some(runner)) {
            record_error.get_or_insert(e);
        }
    })?;
    bar.finish_and_clear();
    if let Some(e) = record_error {
        return Err(e.into());
    }
    let summary = serde_json::to_value(&result)?;
    std::fs::write(
        dir.join("result.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    recorder.write_report(
        &dir,
        &format!("scenario `{}`: {}", s.name, s.criterion),
        &summary,
        &["result.json"],
    )?;
    Ok(result)
}

/// Runs the scenarios (on `--threads` threads); fails when one misses its criterion.
pub fn run(args: Args) -> Result<()> {
    let list = if args.name == "all" {
        SCENARIOS.to_vec()
    } else {
        vec![scenario(&args.name)?]
    };
    let model = locoman_model::assets::locoman();
    let bars = indicatif::MultiProgress::new();
    let threads = parallel::thread_count(args.threads);
    let outcomes = parallel::map_in_order(&list, threads, &|_| {}, |_, s| {
        run_one(s, &args, &model, &bars)
    });
    let mut results: Vec<ScenarioResult> = Vec::new();
    for (s, outcome) in list.iter().zip(outcomes) {
        let result = outcome.with_context(|| format!("scenario `{}`", s.name))?;
        if !args.json {
            println!(
                "{:<14} {}  measure {:.4}  ({}){}  → {}",
                s.name,
                if result.passed { "PASS" } else { "FAIL" },
                result.measure,
                s.criterion,
                match (&result.aborted, result.body_contact) {
                    (Some(reason), _) => format!(", aborted: {reason}"),
                    (None, true) => ", torso contact".into(),
                    (None, false) => String::new(),
                },
                args.out.join(s.name).join("report.html").display()
            );
        }
        results.push(result);
    }
    if args.json {
        println!("{}", serde_json::to_string(&results)?);
    }
    let failed: Vec<&str> = results
        .iter()
        .filter(|r| !r.passed)
        .map(|r| r.name.as_str())
        .collect();
    anyhow::ensure!(
        failed.is_empty(),
        "scenarios that missed their criterion: {failed:?}"
    );
    Ok(())
}
