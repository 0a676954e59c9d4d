//! `locoman vision`: the vision teleoperation platform's tools.
//!
//! * `vision render --out DIR`: a synthetic teleoperation run (the operator's motion drawn by
//!   the synthetic rig) written as a replay folder, with the true poses;
//! * `vision poses --replay DIR [--json]`: each frame's shell poses, estimated from the
//!   images, and their errors against the truth where the replay has it.

use anyhow::{Context, Result};
use locoman_model::spatial::log_so3;
use locoman_teleop::human::TrackedPose;
use locoman_vision::input::VisionSource;
use locoman_vision::render::{Occluder, RenderSettings};
use locoman_vision::replay::Replay;
use locoman_vision::stream::StreamSet;
use locoman_vision::synthetic::{part_name, tracked, write_replay, OperatorMotion};
use locoman_vision::{Rig, Shell, ShellSet, Tracker, TrackerSettings};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `locoman vision`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Write a synthetic teleoperation run (images per camera and the true poses) as a replay folder.
    Render(RenderArgs),
    /// Estimate the shells' poses in every frame of a replay folder.
    Poses(PosesArgs),
    /// Write a synthetic calibration session: the tag board seen by the calibration rig, for `locoman calibrate`.
    RenderBoard(RenderBoardArgs),
}

#[derive(clap::Args, Debug)]
struct RenderBoardArgs {
    /// The folder to write (`DIR/<camera>/000000.pgm`, …).
    #[arg(long, default_value = "runs/vision/board")]
    out: PathBuf,
    /// Frames with the board held up (after the one with it on the table).
    #[arg(long, default_value_t = 24)]
    frames: usize,
    /// The table's height in the first frame, m.
    #[arg(long, default_value_t = 0.8)]
    table: f64,
}

/// Where the rig and the shells come from.
#[derive(clap::Args, Debug)]
pub struct Setup {
    /// The camera rig (TOML; default: the shipped synthetic rig, assets/vision/rig.toml).
    #[arg(long, value_name = "FILE")]
    rig: Option<PathBuf>,
    /// Shell files (TOML, one per body part; default: the paper's five, assets/vision/shells).
    #[arg(long = "shell", value_name = "FILE")]
    shells: Vec<PathBuf>,
}

/// One `camera=path` stream argument.
pub fn stream_spec(arg: &str) -> Result<(String, PathBuf), String> {
    let (name, path) = arg
        .split_once('=')
        .ok_or_else(|| format!("`{arg}`: a stream is CAMERA=PATH (e.g. front=/tmp/front)"))?;
    if name.is_empty() || path.is_empty() {
        return Err(format!("`{arg}`: a stream is CAMERA=PATH"));
    }
    Ok((name.to_string(), PathBuf::from(path)))
}

impl Setup {
    /// The rig and the shells.
    pub fn load(&self) -> Result<(Rig, ShellSet)> {
        let rig = match &self.rig {
            Some(p) => Rig::from_file(p)?,
            None => Rig::builtin(),
        };
        let shells = if self.shells.is_empty() {
            ShellSet::builtin()
        } else {
            let list = self
                .shells
                .iter()
                .map(|p| Shell::from_file(p).with_context(|| format!("shell {}", p.display())))
                .collect::<Result<Vec<_>>>()?;
            ShellSet::new(list)?
        };
        Ok((rig, shells))
    }
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    #[command(flatten)]
    setup: Setup,
    /// The replay folder to write.
    #[arg(long, default_value = "runs/vision/synthetic")]
    out: PathBuf,
    /// Length of the run, s (default: the clutch time and one 8 s loop of the palm's path).
    #[arg(long)]
    duration: Option<f64>,
    /// Frames a second.
    #[arg(long, default_value_t = 15.0)]
    fps: f64,
    /// The mode the operator asks for at the first frame (`none`: no request).
    #[arg(long, default_value = "single_gripper_right")]
    request: String,
    /// The operator engages the clutch (and starts moving) at this time, s.
    #[arg(long, default_value_t = 4.5)]
    clutch_from: f64,
    /// Sensor noise, grey levels.
    #[arg(long, default_value_t = 2.0)]
    noise: f64,
    /// Blur, px.
    #[arg(long, default_value_t = 0.5)]
    blur: f64,
    /// Cover this camera (its name) for the whole run.
    #[arg(long, value_name = "CAMERA")]
    cover: Option<String>,
}

#[derive(clap::Args, Debug)]
struct PosesArgs {
    #[command(flatten)]
    setup: Setup,
    /// The replay folder.
    #[arg(long, required_unless_present = "streams", conflicts_with = "streams")]
    replay: Option<PathBuf>,
    /// Raw grey frame streams instead, one per camera (`front=FILE,left=FILE,…`: files, FIFOs,
    /// `ffmpeg … -f rawvideo -pix_fmt gray` output), read frame by frame.
    #[arg(long, value_delimiter = ',', value_parser = stream_spec)]
    streams: Vec<(String, PathBuf)>,
    /// One JSON object a frame on stdout instead of a summary.
    #[arg(long)]
    json: bool,
    /// Find quads on the image decimated by this factor (faster; corners are refined at full size).
    #[arg(long, default_value_t = 2.0)]
    decimate: f32,
    /// Threads of the detector for one image.
    #[arg(long, default_value_t = 2)]
    threads: u8,
}

/// Runs `locoman vision`.
pub fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Render(a) => render(a),
        Command::Poses(a) => poses(a),
        Command::RenderBoard(a) => {
            let rig = Rig::calibration();
            let board = locoman_vision::calibrate::Board::builtin();
            let poses = locoman_vision::synthetic::board_session(a.table, a.frames);
            locoman_vision::synthetic::write_board_images(
                &a.out,
                &rig,
                &board,
                &poses,
                &RenderSettings::default(),
            )?;
            println!(
                "{} frames of {} cameras (assets/vision/calibration_rig.toml) → {}; then: locoman calibrate --images {} --height {}",
                poses.len(),
                rig.cameras.len(),
                a.out.display(),
                a.out.display(),
                a.table
            );
            Ok(())
        }
    }
}

fn render(a: RenderArgs) -> Result<()> {
    let (rig, shells) = a.setup.load()?;
    let request = match a.request.as_str() {
        "none" => None,
        name => Some(name.parse::<locoman_commander::Mode>().with_context(|| {
            format!(
                "--request {name}: not a mode (e.g. single_gripper_right, bimanual, stance, none)"
            )
        })?),
    };
    let motion = OperatorMotion {
        request,
        clutch_from_s: a.clutch_from,
        ..OperatorMotion::default()
    };
    let duration = a.duration.unwrap_or(motion.clutch_from_s + motion.period_s);
    if !(duration > 0.0 && a.fps > 0.0 && duration * a.fps <= 100_000.0 && a.clutch_from >= 0.0) {
        anyhow::bail!("--duration and --fps must be positive (and at most 100000 frames), --clutch-from not negative");
    }
    let mut occluders = vec![Vec::new(); rig.cameras.len()];
    if let Some(name) = &a.cover {
        let k = rig
            .cameras
            .iter()
            .position(|c| &c.name == name)
            .with_context(|| format!("--cover {name}: no such camera in the rig"))?;
        let [w, h] = rig.cameras[k].resolution.map(f64::from);
        occluders[k].push(Occluder {
            rect: [0.0, 0.0, w, h],
            level: 60.0,
        });
    }
    let settings = RenderSettings {
        noise: a.noise,
        blur_px: a.blur,
        ..RenderSettings::default()
    };
    let frames = (duration * a.fps).round() as usize;
    let bar = indicatif::ProgressBar::new(frames as u64);
    write_replay(
        &a.out,
        &rig,
        &shells,
        &motion,
        frames,
        a.fps,
        &settings,
        &occluders,
        &mut |_| bar.inc(1),
    )?;
    bar.finish_and_clear();
    println!(
        "{frames} frames of {} cameras → {}",
        rig.cameras.len(),
        a.out.display()
    );
    Ok(())
}

/// A shell's estimate in the JSON output.
#[derive(serde::Serialize)]
struct ShellOut {
    pose: TrackedPose,
    /// Not seen this frame: the pose is held.
    held: bool,
    rms_px: Option<f64>,
    corners: Option<usize>,
    cameras: Option<usize>,
    std_position_m: Option<f64>,
    std_rotation_rad: Option<f64>,
    /// Against the replay's truth, where it has one.
    error_m: Option<f64>,
    error_rad: Option<f64>,
}

#[derive(serde::Serialize)]
struct FrameOut {
    t: f64,
    shells: BTreeMap<&'static str, ShellOut>,
    /// The tracker's time on the frame (reading it included), ms.
    cost_ms: f64,
}

fn poses(a: PosesArgs) -> Result<()> {
    let (rig, shells) = a.setup.load()?;
    let mut settings = TrackerSettings::standard();
    settings.detector.decimate = a.decimate;
    settings.detector.threads = a.threads;
    let tracker = Tracker::new(rig.clone(), shells, settings)?;
    let (mut source, truth, label) = match &a.replay {
        Some(dir) => {
            let replay = Replay::open(dir, &rig)?;
            let truth: Vec<_> = replay.frames.iter().map(|f| f.truth.clone()).collect();
            (
                VisionSource::new(tracker, replay),
                truth,
                dir.display().to_string(),
            )
        }
        None => {
            let set = StreamSet::open_named(&rig, &a.streams, false)?;
            (
                VisionSource::from_streams(tracker, set, None),
                Vec::new(),
                "the streams".into(),
            )
        }
    };
    let mut out = std::io::stdout().lock();
    let mut errors: BTreeMap<&'static str, (Vec<f64>, Vec<f64>, usize)> = BTreeMap::new();
    let mut times = Vec::new();
    let mut k = 0;
    while let Some(frame) = source.next_frame() {
        let frame = frame.with_context(|| format!("frame {k} of {label}"))?;
        times.push(frame.cost_s);
        let mut line = FrameOut {
            t: frame.t,
            shells: BTreeMap::new(),
            cost_ms: frame.cost_s * 1e3,
        };
        let tracker = source.tracker();
        for (shell, track) in tracker.shells().shells.iter().zip(tracker.tracks()) {
            let name = part_name(shell.part);
            let entry = errors.entry(name).or_default();
            let Some(t) = track else {
                entry.2 += 1;
                continue;
            };
            let e = truth.get(k).and_then(|m| m.get(name)).map(|p| {
                let [x, y, z, w] = p.q;
                let r = locoman_model::spatial::quat_xyzw_to_matrix(x, y, z, w);
                (
                    (t.world_from_shell.translation - locoman_model::spatial::Vec3::from(p.p))
                        .norm(),
                    log_so3(&(r.transpose() * t.world_from_shell.rotation)).norm(),
                )
            });
            if let Some((ep, er)) = e {
                entry.0.push(ep);
                entry.1.push(er);
            }
            let m = t.measured;
            line.shells.insert(
                name,
                ShellOut {
                    pose: tracked(&t.world_from_shell),
                    held: m.is_none(),
                    rms_px: m.map(|m| m.rms_px),
                    corners: m.map(|m| m.corners),
                    cameras: m.map(|m| m.cameras),
                    std_position_m: m.map(|m| m.std_position_m),
                    std_rotation_rad: m.map(|m| m.std_rotation_rad),
                    error_m: e.map(|e| e.0),
                    error_rad: e.map(|e| e.1),
                },
            );
        }
        if a.json {
            // Written as one io call, so that a closed pipe is an io error (the caller's
            // choice, not a failure).
            let mut text = serde_json::to_string(&line)?;
            text.push('\n');
            out.write_all(text.as_bytes())?;
        }
        k += 1;
    }
    if !a.json {
        summary(&label, k, &errors, &times);
    }
    Ok(())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn summary(
    label: &str,
    frames: usize,
    errors: &BTreeMap<&'static str, (Vec<f64>, Vec<f64>, usize)>,
    times: &[f64],
) {
    let mut t = times.to_vec();
    println!(
        "{frames} frames of {label}; reading, detection and poses {:.1} ms a frame (median, all cameras)",
        median(&mut t) * 1e3
    );
    for (name, (p, r, lost)) in errors {
        let (mut p, mut r) = (p.clone(), r.clone());
        if p.is_empty() {
            println!("  {name:>11}: lost in {lost} frames (no truth to compare)");
            continue;
        }
        let worst = p.iter().copied().fold(0.0, f64::max);
        println!(
            "  {name:>11}: error median {:.2} mm (worst {:.2} mm), {:.4} rad; lost in {lost} frames",
            median(&mut p) * 1e3,
            worst * 1e3,
            median(&mut r)
        );
    }
}
