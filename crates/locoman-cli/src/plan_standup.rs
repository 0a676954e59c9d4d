//! `locoman plan-standup`: searches the bimanual stand-up's leg keyframes on the model by
//! simulating the whole robot (see `locoman_experiments::standup`), starting from the embedded
//! plan or `--from FILE`, prints how the result does in each robustness case and writes the
//! transitions file the commander embeds (`assets/bimanual/transitions.toml`).

use anyhow::{bail, Context, Result};
use locoman_commander::BimanualTransitions;
use locoman_experiments::standup::{self, cem::CemSettings};
use std::path::PathBuf;

/// Arguments of `locoman plan-standup`.
#[derive(clap::Args)]
pub struct Args {
    /// Generations of the cross-entropy search.
    #[arg(long, default_value_t = CemSettings::default().generations)]
    generations: usize,
    /// Candidates per generation (each is simulated in every robustness case).
    #[arg(long, default_value_t = CemSettings::default().population)]
    population: usize,
    /// Seed of the search.
    #[arg(long, default_value_t = CemSettings::default().seed)]
    seed: u64,
    /// Initial spread, as a fraction of each parameter's range.
    #[arg(long, default_value_t = CemSettings::default().initial_spread)]
    spread: f64,
    /// Simulator threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Start from this transitions file instead of the embedded one.
    #[arg(long, conflicts_with = "scratch")]
    from: Option<PathBuf>,
    /// Start from nothing: the middle of every parameter's range, spread 0.3. Not reliable:
    /// the throw is a narrow target, and a search from here may stall short of the seat.
    #[arg(long)]
    scratch: bool,
    /// Where to write the planned transitions (TOML).
    #[arg(long, default_value = "runs/standup/transitions.toml")]
    out: PathBuf,
}

/// Runs the search.
pub fn run(args: Args) -> Result<()> {
    if args.population < 2 || args.generations == 0 {
        bail!("--population must be ≥ 2 and --generations ≥ 1");
    }
    if !(args.spread.is_finite() && args.spread > 0.0) {
        bail!("--spread must be a positive fraction");
    }
    let model = locoman_model::assets::locoman();
    let mut start = match &args.from {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            BimanualTransitions::from_toml(&text, &model)?
        }
        None => BimanualTransitions::embedded(&model)?,
    };
    let spread = if args.scratch {
        start.stand_up = standup::keyframes_of(&standup::middle(), start.seat.rear);
        0.3
    } else {
        args.spread
    };
    let scene = locoman_sim::Scene::default();
    let threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    let settings = CemSettings {
        population: args.population,
        elites: (args.population / 4).max(1),
        generations: args.generations,
        initial_spread: spread,
        seed: args.seed,
        ..CemSettings::default()
    };
    let bar = indicatif::ProgressBar::new(args.generations as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} generation {pos}/{len}, best cost {msg} ({eta})",
        )
        .expect("static template"),
    );
    let (plan, best) = standup::plan(&model, &start, &scene, &settings, threads, |_, b| {
        bar.set_message(format!("{:.3}", b.cost));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    println!("best cost {:.3}", best.cost);
    let mut all_seated = true;
    for (case, o) in standup::verify(&model, &plan, &scene)? {
        all_seated &= o.seated && o.back_on_feet == Some(true);
        println!(
            "  {case:>15}: {}, final pitch {:.3} rad (max {:.3}), {:.2} s without contact, cost {:.3}; sit-down {}",
            if o.seated { "seated" } else { "NOT seated" },
            o.final_pitch,
            o.max_pitch,
            o.flight_s,
            o.cost,
            if o.back_on_feet == Some(true) { "back on four feet" } else { "FAILED" }
        );
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let how = format!(
        "planned by `locoman plan-standup --generations {} --population {} --seed {}{}` (robust cost {:.3}), from {}",
        args.generations,
        args.population,
        args.seed,
        if args.scratch { " --scratch" } else { "" },
        best.cost,
        match (&args.from, args.scratch) {
            (_, true) => "the middle of the parameter ranges".to_string(),
            (Some(p), _) => p.display().to_string(),
            (None, _) => "the previously embedded plan".to_string(),
        }
    );
    std::fs::write(&args.out, standup::to_toml(&plan, &how))
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    if !all_seated {
        bail!(
            "the planned stand-up misses the seat in some case; the file is written for inspection"
        );
    }
    Ok(())
}
