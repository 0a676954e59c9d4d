//! `locoman robustness`: the robustness sweep of issue #15 (every mode × the faults of its
//! goals × push directions × noise seeds) in MuJoCo through the runtime, in parallel, with a
//! progress bar. Writes `robustness.md` (the summary table), `robustness.json` (every case and
//! the summary) and `robustness.png` (a heat map of survival) into the output folder, and prints
//! the table.

use anyhow::{Context, Result};
use locoman_experiments::robustness::{
    cases, markdown, run_all, standard_faults, summarise, CaseResult, Mode,
};
use locoman_viz::plot::survival_png;
use std::path::PathBuf;

/// Arguments of `locoman robustness`.
#[derive(clap::Args)]
pub struct Args {
    /// Noise seeds per case (1, 2, …).
    #[arg(long, default_value_t = 2)]
    seeds: u64,
    /// Only these modes (stance, trot, single-gripper, single-foot, loco-manipulation, bimanual).
    #[arg(long, value_delimiter = ',')]
    modes: Vec<String>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Output folder.
    #[arg(long, default_value = "runs/robustness")]
    out: PathBuf,
}

fn mode_of(name: &str) -> Result<Mode> {
    Ok(match name {
        "stance" => Mode::Stance,
        "trot" => Mode::Trot,
        "single-gripper" => Mode::SingleGripper,
        "single-foot" => Mode::SingleFoot,
        "loco-manipulation" => Mode::LocoManipulation,
        "bimanual" => Mode::Bimanual,
        _ => anyhow::bail!(
            "no mode `{name}` (stance, trot, single-gripper, single-foot, loco-manipulation, bimanual)"
        ),
    })
}

/// Runs the sweep.
pub fn run(args: Args) -> Result<()> {
    anyhow::ensure!((1..=100).contains(&args.seeds), "--seeds must be 1 to 100");
    let modes = if args.modes.is_empty() {
        Mode::ALL.to_vec()
    } else {
        args.modes
            .iter()
            .map(|m| mode_of(m))
            .collect::<Result<Vec<_>>>()?
    };
    let faults = standard_faults();
    let all = cases(&modes, &faults, args.seeds);
    let threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let bar = indicatif::ProgressBar::new(all.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} cases ({eta})")
            .expect("static template"),
    );
    let start = std::time::Instant::now();
    let done = |n: usize| bar.set_position(n as u64);
    let outcomes = run_all(&all, threads, &done);
    bar.finish_and_clear();
    let mut results: Vec<CaseResult> = Vec::new();
    for (case, r) in all.iter().zip(outcomes) {
        results.push(r.with_context(|| format!("case {case:?}"))?);
    }
    let rows = summarise(&results);
    let table = markdown(&rows);
    let elapsed = start.elapsed().as_secs_f64();
    std::fs::write(args.out.join("robustness.md"), &table)?;
    std::fs::write(
        args.out.join("robustness.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "seeds": args.seeds,
            "seconds": elapsed,
            "summary": rows,
            "cases": results,
        }))?,
    )?;
    let mut columns: Vec<String> = Vec::new();
    for r in &rows {
        if !columns.contains(&r.fault) {
            columns.push(r.fault.clone());
        }
    }
    let rate: Vec<Vec<Option<f64>>> = modes
        .iter()
        .map(|m| {
            columns
                .iter()
                .map(|c| {
                    rows.iter()
                        .find(|r| r.mode == *m && &r.fault == c)
                        .map(|r| r.survived as f64 / r.cases.max(1) as f64)
                })
                .collect()
        })
        .collect();
    let png = args.out.join("robustness.png");
    survival_png(
        &png,
        &format!(
            "Survival under faults ({} cases, {} seeds, pushes from 4 directions)",
            results.len(),
            args.seeds
        ),
        &modes
            .iter()
            .map(|m| m.name().to_string())
            .collect::<Vec<_>>(),
        &columns,
        &rate,
    )?;
    print!("{table}");
    let missed = rows.iter().filter(|r| r.goal == Some(false)).count();
    println!(
        "\n{} cases in {elapsed:.0} s on {threads} threads; {missed} of issue #15's goals missed; robustness.md, robustness.json, robustness.png (table, cases, heat map) in {}",
        results.len(),
        args.out.display()
    );
    Ok(())
}
