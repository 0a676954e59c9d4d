//! Recorded runs: a folder per run, so that a teleoperation session can be recorded and
//! replayed through the same pipeline.
//!
//! ```text
//! DIR/frames.jsonl        one JSON object a frame: {"t": s, "clutch": bool,
//!                         "request": mode (optional), "truth": {...} (optional)}
//! DIR/<camera>/000000.pgm one image a camera a frame, numbered from 0, the camera named as
//!                         in the rig
//! ```
//!
//! `truth` (optional) holds the shells' true poses by body part, where they are known (a
//! synthetic run, [`crate::synthetic`]), in the pose format of the human-motion stream.

use crate::image::GrayImage;
use crate::rig::Rig;
use crate::VisionError;
use locoman_teleop::human::TrackedPose;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One frame's line of `frames.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameInfo {
    /// Time since the start, s.
    pub t: f64,
    /// The operator's clutch.
    #[serde(default)]
    pub clutch: bool,
    /// A mode the operator asked for at this frame (from the keyboard, beside the cameras).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<locoman_commander::Mode>,
    /// True poses by body part (`torso`, `right_palm`, …), where known.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub truth: BTreeMap<String, TrackedPose>,
}

/// A recorded run, read frame by frame.
#[derive(Debug, Clone)]
pub struct Replay {
    dir: PathBuf,
    cameras: Vec<String>,
    /// Every frame's line.
    pub frames: Vec<FrameInfo>,
}

/// The image file of frame `k` of `camera` in `dir`.
pub fn image_path(dir: &Path, camera: &str, k: usize) -> PathBuf {
    dir.join(camera).join(format!("{k:06}.pgm"))
}

impl Replay {
    /// Opens the run in `dir` for the cameras of `rig` (each must have its folder).
    pub fn open(dir: &Path, rig: &Rig) -> Result<Self, VisionError> {
        let index = dir.join("frames.jsonl");
        let text = std::fs::read_to_string(&index).map_err(|e| VisionError::Io {
            path: index.clone(),
            reason: e.to_string(),
        })?;
        let frames = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(k, l)| {
                serde_json::from_str::<FrameInfo>(l).map_err(|e| VisionError::Config {
                    what: format!("{} line {}", index.display(), k + 1),
                    reason: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        for c in &rig.cameras {
            let folder = dir.join(&c.name);
            if !folder.is_dir() {
                return Err(VisionError::Io {
                    path: folder,
                    reason: format!("no folder for camera `{}` of the rig", c.name),
                });
            }
        }
        if frames.windows(2).any(|w| w[1].t <= w[0].t) || frames.iter().any(|f| !f.t.is_finite()) {
            return Err(VisionError::Config {
                what: index.display().to_string(),
                reason: "frame times must be finite and increasing".into(),
            });
        }
        Ok(Self {
            dir: dir.into(),
            cameras: rig.cameras.iter().map(|c| c.name.clone()).collect(),
            frames,
        })
    }

    /// The images of frame `k`, one per camera in the rig's order.
    pub fn images(&self, k: usize) -> Result<Vec<GrayImage>, VisionError> {
        self.cameras
            .iter()
            .map(|c| GrayImage::read(&image_path(&self.dir, c, k)))
            .collect()
    }
}
