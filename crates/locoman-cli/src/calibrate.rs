//! `locoman calibrate`: a camera rig from images of a tag board (`locoman_vision::calibrate`):
//! each camera's intrinsics and distortion, their poses, and the world frame from one frame in
//! which the board lies flat. Writes a rig file for `locoman teleop --input vision --rig`.

use anyhow::{bail, Context, Result};
use locoman_vision::calibrate::{calibrate_rig, rig_toml, Board};
use locoman_vision::replay::image_path;
use locoman_vision::{DetectorSettings, GrayImage, TagDetector};
use std::path::PathBuf;

/// Arguments of `locoman calibrate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Images of the board: `DIR/<camera>/000000.pgm`, … (one folder a camera; the same number
    /// is the same instant in every camera; a camera may miss frames).
    #[arg(long, value_name = "DIR")]
    images: PathBuf,
    /// The board (TOML; default: assets/vision/board.toml, 6 × 4 tags of 8 cm).
    #[arg(long, value_name = "FILE")]
    board: Option<PathBuf>,
    /// The frame in which the board lies flat, face up: the world is its frame.
    #[arg(long, default_value_t = 0)]
    world_frame: usize,
    /// How high the board lies in that frame, m (0: on the floor).
    #[arg(long, default_value_t = 0.0)]
    height: f64,
    /// The rig file to write.
    #[arg(long, default_value = "runs/vision/rig.toml")]
    out: PathBuf,
}

/// Runs `locoman calibrate`.
pub fn run(a: Args) -> Result<()> {
    let board = match &a.board {
        Some(p) => Board::from_toml(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )?,
        None => Board::from_toml(include_str!("../../../assets/vision/board.toml"))?,
    };
    if !a.height.is_finite() {
        bail!("--height must be a number of metres");
    }
    let mut names: Vec<String> = std::fs::read_dir(&a.images)
        .with_context(|| format!("reading {}", a.images.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().to_str().map(String::from))
        .collect();
    names.sort();
    if names.is_empty() {
        bail!("{}: no camera folders", a.images.display());
    }
    let mut detector = TagDetector::new(board.family, DetectorSettings::default())?;
    let (mut views, mut resolutions) = (Vec::new(), Vec::new());
    for name in &names {
        let mut frames = Vec::new();
        let mut size = None;
        for k in 0.. {
            let path = image_path(&a.images, name, k);
            if !path.exists() {
                // A camera may miss a frame; stop after 100 missing in a row.
                if (k..k + 100).all(|j| !image_path(&a.images, name, j).exists()) {
                    break;
                }
                frames.push(Vec::new());
                continue;
            }
            let image = GrayImage::read(&path)?;
            match size {
                None => size = Some([image.width as u32, image.height as u32]),
                Some(s) if s != [image.width as u32, image.height as u32] => {
                    bail!(
                        "{}: its size differs from the camera's first image",
                        path.display()
                    )
                }
                _ => {}
            }
            frames.push(detector.detect(&image)?);
        }
        let seen = frames.iter().filter(|f| !f.is_empty()).count();
        println!("{name}: {} frames, the board seen in {seen}", frames.len());
        resolutions.push(size.with_context(|| format!("camera `{name}` has no images"))?);
        views.push(frames);
    }
    let cal = calibrate_rig(
        &board,
        &names,
        &resolutions,
        &views,
        a.world_frame,
        a.height,
    )?;
    for (c, rms) in cal.cameras.iter().zip(&cal.intrinsics_rms_px) {
        let k = &c.intrinsics;
        println!(
            "{}: focal {:.1} / {:.1} px, principal {:.1} / {:.1} px, distortion {:.4?}, re-projection RMS {rms:.3} px",
            c.name, k.focal[0], k.focal[1], k.principal[0], k.principal[1], k.distortion
        );
    }
    println!("the whole rig: re-projection RMS {:.3} px", cal.rig_rms_px);
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let text = format!(
        "# Calibrated by `locoman calibrate` from {} (re-projection RMS {:.3} px).\n{}",
        a.images.display(),
        cal.rig_rms_px,
        rig_toml(&cal.cameras)
    );
    std::fs::write(&a.out, text).with_context(|| format!("writing {}", a.out.display()))?;
    println!("rig → {}", a.out.display());
    Ok(())
}
