//! `locoman workspace`: the paper's workspace analysis (§V-B, Fig. 4). Samples the front limbs of
//! plain Go1 and of LocoMan, prints the volume table beside the paper's and writes
//! `workspace.png` (the point clouds) and `workspace.json` into the output folder.

use anyhow::{Context, Result};
use locoman_experiments::workspace::{
    volume_table, RobotWorkspace, TorsoFreedom, VolumeRow, WorkspaceConfig,
};
use locoman_viz::plot::workspace_png;
use std::path::PathBuf;

/// Arguments of `locoman workspace`.
#[derive(clap::Args)]
pub struct Args {
    /// Grid samples per limb and posture, split between its base poses (each joint gets
    /// ⌊(samples / poses)^(1/joints)⌋ values per pose).
    #[arg(long, default_value_t = WorkspaceConfig::default().samples)]
    samples: usize,
    /// Column spacing of the union-of-hulls volume, m.
    #[arg(long, default_value_t = WorkspaceConfig::default().grid_m)]
    grid: f64,
    /// Cube size of the voxel volume, m.
    #[arg(long, default_value_t = WorkspaceConfig::default().voxel_m)]
    voxel: f64,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Output folder for workspace.png and workspace.json.
    #[arg(long, default_value = "runs/workspace")]
    out: PathBuf,
    /// Print the table as JSON on stdout instead of text.
    #[arg(long)]
    json: bool,
    /// Hold the trunk still (standing at its nominal pose, upright exactly vertical) instead of
    /// moving it within the commander's torso limits and the seat's pitch range.
    #[arg(long, conflicts_with = "torso")]
    fixed_torso: bool,
    /// The standing torso's range instead of the commander's: largest translation (m) and
    /// rotation (rad) per axis, e.g. `0.03,0.2` (scaled down further where a stance leg would
    /// leave its joint limits).
    #[arg(long, value_parser = parse_torso)]
    torso: Option<(f64, f64)>,
}

fn parse_torso(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected TRANSLATION_M,ROTATION_RAD"))?;
    let num = |x: &str| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}"));
    Ok((num(a)?, num(b)?))
}

/// Runs the analysis.
pub fn run(args: Args) -> Result<()> {
    let config = WorkspaceConfig {
        samples: args.samples,
        grid_m: args.grid,
        voxel_m: args.voxel,
        threads: args.threads,
        torso: match (args.fixed_torso, args.torso) {
            (true, _) => TorsoFreedom::fixed(),
            (false, Some((translation_m, rotation_rad))) => TorsoFreedom {
                translation_m,
                rotation_rad,
                ..TorsoFreedom::commander()
            },
            (false, None) => TorsoFreedom::commander(),
        },
    };
    let go1 = locoman_model::assets::go1();
    let locoman = locoman_model::assets::locoman();
    let total = RobotWorkspace::planned_samples(&go1, &config)
        + RobotWorkspace::planned_samples(&locoman, &config);
    let bar = indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} samples ({eta})")
            .expect("static template"),
    );
    let start = std::time::Instant::now();
    let progress = |n: usize| bar.inc(n as u64);
    let go1_ws = RobotWorkspace::sample(&go1, &config, &progress)?;
    let locoman_ws = RobotWorkspace::sample(&locoman, &config, &progress)?;
    bar.finish_and_clear();
    let table = volume_table(&go1_ws, &locoman_ws, &config);
    let elapsed = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let png = args.out.join("workspace.png");
    workspace_png(&png, &go1_ws, &locoman_ws)?;
    let report = serde_json::json!({
        "config": config,
        "volumes": table,
        "limbs": { "go1": go1_ws.limbs, "locoman": locoman_ws.limbs },
        "seconds": elapsed,
    });
    std::fs::write(
        args.out.join("workspace.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_table(&table);
        println!(
            "\n{} samples in {elapsed:.1} s; picture {}",
            total,
            png.display()
        );
    }
    Ok(())
}

fn print_table(rows: &[VolumeRow]) {
    println!(
        "workspace volume, m³        Go1 hull  voxel | LocoMan hull  voxel |  paper Go1 → LocoMan"
    );
    for r in rows {
        println!(
            "{:<27} {:>8.3} {:>6.3} | {:>12.3} {:>6.3} |  {:.2} → {:.2}",
            r.mode,
            r.go1.hull_m3,
            r.go1.voxel_m3,
            r.locoman.hull_m3,
            r.locoman.voxel_m3,
            r.paper_go1_m3,
            r.paper_locoman_m3
        );
    }
}
