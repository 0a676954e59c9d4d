//! `locoman bench vision`: the vision platform's cost per frame for three 1280 × 720 cameras,
//! per stage (detection in each camera, all shells' poses, the whole frame), median and p99,
//! and as a rate. The frames are a synthetic run rendered beforehand (not timed). Three
//! configurations are timed in the same run, so that their ratios hold on any machine: the
//! tracker's standard one (regions of interest at full resolution, the whole image decimated
//! by 2 every 15 frames), every image whole at full resolution, and every image whole
//! decimated by 2.

use crate::bench::{print_table, row_of, Report, Row};
use anyhow::Result;
use locoman_vision::render::{Patterns, RenderSettings};
use locoman_vision::synthetic::OperatorMotion;
use locoman_vision::{GrayImage, Rig, ShellSet, Tracker, TrackerSettings};
use std::time::Instant;

/// Frames timed per configuration (3 s of motion at 30 frames a second).
const FRAMES: usize = 90;

/// The rows of one configuration over `frames`, named after `label`.
fn time_tracker(
    label: &str,
    rig: &Rig,
    shells: &ShellSet,
    settings: TrackerSettings,
    frames: &[Vec<GrayImage>],
) -> Result<Vec<Row>> {
    let mut tracker = Tracker::new(rig.clone(), shells.clone(), settings)?;
    let n = rig.cameras.len();
    let (mut detect, mut pose, mut whole) = (vec![Vec::new(); n], Vec::new(), Vec::new());
    for (k, images) in frames.iter().enumerate() {
        let t0 = Instant::now();
        let timing = tracker.process(k as f64 / 30.0, images)?;
        whole.push(t0.elapsed().as_nanos() as f64);
        for (c, s) in timing.detect_s.iter().enumerate() {
            detect[c].push(s * 1e9);
        }
        pose.push(timing.pose_s * 1e9);
    }
    let mut rows: Vec<Row> = detect
        .into_iter()
        .zip(&rig.cameras)
        .map(|(s, c)| row_of(&format!("{label}: detect {}", c.name), s))
        .collect();
    rows.push(row_of(&format!("{label}: poses (5 shells)"), pose));
    rows.push(row_of(&format!("{label}: frame ({n} cameras)"), whole));
    Ok(rows)
}

/// Runs `locoman bench vision`.
pub fn run(json: bool) -> Result<()> {
    let rig = Rig::builtin();
    let shells = ShellSet::builtin();
    let patterns = Patterns::of(&shells)?;
    let motion = OperatorMotion {
        clutch_from_s: 0.0,
        ..OperatorMotion::default()
    };
    eprintln!(
        "rendering {FRAMES} frames of {} cameras (not timed)…",
        rig.cameras.len()
    );
    let frames: Vec<Vec<GrayImage>> = (0..FRAMES)
        .map(|k| {
            let t = k as f64 / 30.0;
            let poses: Vec<_> = shells
                .shells
                .iter()
                .map(|s| Some(motion.pose(s.part, t)))
                .collect();
            rig.cameras
                .iter()
                .map(|c| {
                    locoman_vision::render::render(
                        c,
                        &shells,
                        &poses,
                        &patterns,
                        &RenderSettings::default(),
                        &[],
                        k as u64,
                    )
                })
                .collect()
        })
        .collect();
    let standard = TrackerSettings::standard();
    let mut whole_full = standard;
    whole_full.roi_margin_px = 0.0;
    whole_full.detector.decimate = 1.0;
    let mut whole_half = standard;
    whole_half.roi_margin_px = 0.0;
    let mut results = time_tracker("regions", &rig, &shells, standard, &frames)?;
    results.extend(time_tracker(
        "whole, full size",
        &rig,
        &shells,
        whole_full,
        &frames,
    )?);
    results.extend(time_tracker(
        "whole, decimated 2",
        &rig,
        &shells,
        whole_half,
        &frames,
    )?);
    let report = Report {
        implementation: "locoman-rs vision".into(),
        robot: "synthetic rig: 3 cameras 1280 × 720".into(),
        nv: 0,
        samples: FRAMES,
        rounds: 1,
        timer_overhead_ns: 0.0,
        results,
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    print_table(&report, None);
    let frame = |label: &str| {
        report
            .results
            .iter()
            .find(|r| r.name.starts_with(label) && r.name.contains("frame"))
            .map_or(f64::NAN, |r| r.median_ns)
    };
    let (roi, full, half) = (frame("regions"), frame("whole, full"), frame("whole, dec"));
    println!(
        "frames a second (median): regions {:.1} Hz, whole at full size {:.1} Hz ({:.2}× the regions' time), whole decimated {:.1} Hz ({:.2}×)",
        1e9 / roi,
        1e9 / full,
        full / roi,
        1e9 / half,
        half / roi
    );
    Ok(())
}
