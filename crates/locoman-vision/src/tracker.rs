//! One frame of every camera to the operator's shell poses: detection in each image, each
//! shell's multi-view pose ([`crate::pose`]), a first-order filter over time, and a shell that
//! is lost held at its last pose for [`TrackerSettings::hold_s`], then dropped (the teleop
//! watchdog then sees no pose for that part, as for a silent network client).
//!
//! **Regions of interest.** Detection is most of the cost (on this project's 2-core VM about
//! 80 ms for a 1280 × 720 image at full resolution, 24 ms decimated by 2, against under a
//! millisecond for all five shells' poses). So while every shell is tracked, each camera's
//! image is searched only around where the tracked shells project (their tags' outlines, grown
//! by [`TrackerSettings::roi_margin_px`]), at full resolution; the whole image is searched,
//! decimated, on the first frame, every [`TrackerSettings::full_search_every`] frames, and
//! whenever a shell is not tracked.

use crate::image::GrayImage;
use crate::pose::{estimate_shell_pose, PoseSettings, ShellPose};
use crate::rig::Rig;
use crate::shell::{BodyPart, ShellSet};
use crate::tags::{DetectorSettings, TagDetection, TagDetector};
use crate::VisionError;
use locoman_model::spatial::{exp_so3, log_so3, matrix_to_quat_xyzw, Se3};
use locoman_teleop::human::{HumanFrame, TrackedPose};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The tracker's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerSettings {
    /// The detector's.
    pub detector: DetectorSettings,
    /// The pose estimator's.
    pub pose: PoseSettings,
    /// Time constant of the pose filter, s (0: none).
    pub smoothing_s: f64,
    /// How long a lost shell holds its last pose, s.
    pub hold_s: f64,
    /// Regions of interest grow by this around the tracked shells, px (0: always search the
    /// whole image).
    pub roi_margin_px: f64,
    /// The whole image is searched every this many frames even while every shell is tracked.
    pub full_search_every: usize,
}

impl TrackerSettings {
    /// The defaults: 20 ms of smoothing, a lost shell held for 0.25 s, the whole image searched
    /// decimated by 2, regions of interest 48 px around the tracked shells, and a whole-image
    /// search every 15 frames; one detector thread a camera (the cameras run in parallel).
    pub fn standard() -> Self {
        Self {
            detector: DetectorSettings {
                decimate: 2.0,
                threads: 1,
                ..DetectorSettings::default()
            },
            smoothing_s: 0.02,
            hold_s: 0.25,
            roi_margin_px: 48.0,
            full_search_every: 15,
            ..Self::default()
        }
    }
}

/// What the tracker knows of one shell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellTrack {
    /// The filtered pose.
    pub world_from_shell: Se3,
    /// This frame's estimate (`None`: not seen this frame, held).
    pub measured: Option<ShellPose>,
    /// When it was last seen, s.
    pub seen_at: f64,
}

/// Time spent on one frame, s.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameTiming {
    /// Detection, per camera.
    pub detect_s: Vec<f64>,
    /// All shells' poses.
    pub pose_s: f64,
}

/// One camera's detection: its detectors and buffers, run on a thread of its own each frame.
#[derive(Debug)]
struct CameraWorker {
    /// The whole-image detector.
    whole: TagDetector,
    /// The regions' detector, at full resolution.
    fine: TagDetector,
    /// A region's pixels, reused.
    crop: GrayImage,
    /// This frame's regions (`[u0, v0, u1, v1)`, px), or `None`: search the whole image.
    regions: Option<Vec<[usize; 4]>>,
    /// This frame's detections.
    found: Vec<TagDetection>,
}

impl CameraWorker {
    /// Detects in `image` (as `regions` says); the time it took, s.
    fn detect(&mut self, image: &GrayImage) -> Result<f64, VisionError> {
        let t0 = Instant::now();
        self.found.clear();
        match &self.regions {
            None => self.found = self.whole.detect(image)?,
            Some(regions) => {
                for &region in regions {
                    crop(image, region, &mut self.crop);
                    for mut d in self.fine.detect(&self.crop)? {
                        if self.found.iter().any(|o| o.id == d.id) {
                            continue;
                        }
                        for p in &mut d.corners {
                            p.x += region[0] as f64;
                            p.y += region[1] as f64;
                        }
                        self.found.push(d);
                    }
                }
            }
        }
        Ok(t0.elapsed().as_secs_f64())
    }
}

/// The vision tracker: a rig, the shells, a detector per camera (the cameras' images are
/// searched in parallel, one thread each).
#[derive(Debug)]
pub struct Tracker {
    rig: Rig,
    shells: ShellSet,
    settings: TrackerSettings,
    workers: Vec<CameraWorker>,
    frames: usize,
    tracks: Vec<Option<ShellTrack>>,
    detections: Vec<(usize, TagDetection)>,
    per_shell: Vec<(usize, TagDetection)>,
}

impl Tracker {
    /// A tracker of `shells` seen by `rig`.
    pub fn new(rig: Rig, shells: ShellSet, settings: TrackerSettings) -> Result<Self, VisionError> {
        let workers = rig
            .cameras
            .iter()
            .map(|_| {
                Ok(CameraWorker {
                    whole: TagDetector::new(shells.family, settings.detector)?,
                    fine: TagDetector::new(
                        shells.family,
                        DetectorSettings {
                            decimate: 1.0,
                            ..settings.detector
                        },
                    )?,
                    crop: GrayImage::filled(1, 1, 0),
                    regions: None,
                    found: Vec::new(),
                })
            })
            .collect::<Result<Vec<_>, VisionError>>()?;
        let n = shells.shells.len();
        Ok(Self {
            rig,
            shells,
            settings,
            workers,
            frames: 0,
            tracks: vec![None; n],
            detections: Vec::new(),
            per_shell: Vec::new(),
        })
    }

    /// The rig.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The shells.
    pub fn shells(&self) -> &ShellSet {
        &self.shells
    }

    /// Each shell's track (in [`ShellSet::shells`]' order); `None`: never seen, or lost longer
    /// than the hold.
    pub fn tracks(&self) -> &[Option<ShellTrack>] {
        &self.tracks
    }

    /// The tags detected in the last frame: camera index and detection.
    pub fn detections(&self) -> &[(usize, TagDetection)] {
        &self.detections
    }

    /// Takes in one frame at `time_s`: one image per camera of the rig, in its order.
    pub fn process(
        &mut self,
        time_s: f64,
        images: &[GrayImage],
    ) -> Result<FrameTiming, VisionError> {
        if images.len() != self.rig.cameras.len() {
            return Err(VisionError::Config {
                what: "frame".into(),
                reason: format!(
                    "{} images for {} cameras",
                    images.len(),
                    self.rig.cameras.len()
                ),
            });
        }
        let mut timing = FrameTiming::default();
        self.detections.clear();
        // Each camera's whole image is searched on the first frame, whenever a shell is not
        // tracked, and every `full_search_every` frames, the cameras staggered so that no
        // frame searches them all.
        let every = self.settings.full_search_every.max(1);
        let lost = self.settings.roi_margin_px <= 0.0 || self.tracks.iter().any(|t| t.is_none());
        let n = self.rig.cameras.len();
        for (k, (image, cam)) in images.iter().zip(&self.rig.cameras).enumerate() {
            if [image.width, image.height] != cam.resolution.map(|n| n as usize) {
                return Err(VisionError::ImageSize {
                    camera: cam.name.clone(),
                    got: [image.width, image.height],
                    expected: cam.resolution,
                });
            }
            let whole = lost || (self.frames + k * every / n.max(1)) % every == 0;
            self.workers[k].regions = if whole { None } else { Some(self.regions(k)) };
        }
        self.frames += 1;
        let times: Vec<Result<f64, VisionError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = self
                .workers
                .iter_mut()
                .zip(images)
                .map(|(w, image)| scope.spawn(move || w.detect(image)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(VisionError::Detector("a detection thread panicked".into()))
                    })
                })
                .collect()
        });
        for (k, t) in times.into_iter().enumerate() {
            timing.detect_s.push(t?);
            self.detections
                .extend(self.workers[k].found.iter().map(|d| (k, *d)));
        }
        let t0 = Instant::now();
        for (s, shell) in self.shells.shells.iter().enumerate() {
            self.per_shell.clear();
            self.per_shell.extend(
                self.detections
                    .iter()
                    .filter(|(_, d)| self.shells.tag(d.id).is_some_and(|(i, _)| i == s))
                    .copied(),
            );
            let prior = self.tracks[s].map(|t| t.world_from_shell);
            let measured = if self.per_shell.is_empty() {
                None
            } else {
                estimate_shell_pose(
                    &self.rig,
                    shell,
                    &self.per_shell,
                    prior,
                    &self.settings.pose,
                )
            };
            self.tracks[s] = match (measured, self.tracks[s]) {
                (Some(m), Some(old)) => {
                    let dt = (time_s - old.seen_at).max(0.0);
                    let a = if self.settings.smoothing_s > 0.0 {
                        1.0 - (-dt / self.settings.smoothing_s).exp()
                    } else {
                        1.0
                    };
                    Some(ShellTrack {
                        world_from_shell: blend(&old.world_from_shell, &m.world_from_shell, a),
                        measured: Some(m),
                        seen_at: time_s,
                    })
                }
                (Some(m), None) => Some(ShellTrack {
                    world_from_shell: m.world_from_shell,
                    measured: Some(m),
                    seen_at: time_s,
                }),
                (None, Some(old)) if time_s - old.seen_at <= self.settings.hold_s => {
                    Some(ShellTrack {
                        measured: None,
                        ..old
                    })
                }
                (None, _) => None,
            };
        }
        timing.pose_s = t0.elapsed().as_secs_f64();
        Ok(timing)
    }

    /// The regions of camera `k`'s image to search, `[u0, v0, u1, v1)` px: around each tracked
    /// shell's tags, grown by the margin, clipped to the image, overlapping ones merged.
    fn regions(&self, k: usize) -> Vec<[usize; 4]> {
        let cam = &self.rig.cameras[k];
        let [w, h] = cam.resolution.map(|n| n as f64);
        let m = self.settings.roi_margin_px;
        let mut boxes: Vec<[f64; 4]> = Vec::new();
        for (shell, track) in self.shells.shells.iter().zip(&self.tracks) {
            let Some(t) = track else { continue };
            let mut b = [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            for tag in &shell.tags {
                for c in &tag.corners {
                    if let Some(px) = cam.project(&t.world_from_shell.act_point(c)) {
                        b = [
                            b[0].min(px.x),
                            b[1].min(px.y),
                            b[2].max(px.x),
                            b[3].max(px.y),
                        ];
                    }
                }
            }
            let b = [
                (b[0] - m).max(0.0),
                (b[1] - m).max(0.0),
                (b[2] + m).min(w),
                (b[3] + m).min(h),
            ];
            if b[2] - b[0] >= 16.0 && b[3] - b[1] >= 16.0 {
                boxes.push(b);
            }
        }
        // Merge overlapping boxes until none overlap.
        let mut merged = true;
        while merged {
            merged = false;
            'outer: for i in 0..boxes.len() {
                for j in i + 1..boxes.len() {
                    let (a, b) = (boxes[i], boxes[j]);
                    if a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3] {
                        boxes[i] = [
                            a[0].min(b[0]),
                            a[1].min(b[1]),
                            a[2].max(b[2]),
                            a[3].max(b[3]),
                        ];
                        boxes.swap_remove(j);
                        merged = true;
                        break 'outer;
                    }
                }
            }
        }
        boxes
            .iter()
            .map(|b| {
                [
                    b[0] as usize,
                    b[1] as usize,
                    b[2].ceil() as usize,
                    b[3].ceil() as usize,
                ]
            })
            .collect()
    }

    /// The tracked pose of the shell worn on `part`.
    pub fn pose_of(&self, part: BodyPart) -> Option<Se3> {
        let k = self.shells.index_of(part)?;
        self.tracks[k].map(|t| t.world_from_shell)
    }

    /// The frame for the human-motion mapping (`clutch` as the operator holds it).
    pub fn human_frame(&self, clutch: bool) -> HumanFrame {
        let pose = |part| {
            self.pose_of(part).map(|p: Se3| TrackedPose {
                p: p.translation.into(),
                q: matrix_to_quat_xyzw(&p.rotation),
            })
        };
        HumanFrame {
            clutch,
            torso: pose(BodyPart::Torso),
            right_palm: pose(BodyPart::RightPalm),
            right_thumb: pose(BodyPart::RightThumb),
            left_palm: pose(BodyPart::LeftPalm),
            left_thumb: pose(BodyPart::LeftThumb),
        }
    }
}

/// Copies `region` (`[u0, v0, u1, v1)`, px) of `image` into `out`.
fn crop(image: &GrayImage, region: [usize; 4], out: &mut GrayImage) {
    let [u0, v0, u1, v1] = region;
    let (u1, v1) = (u1.min(image.width), v1.min(image.height));
    out.width = u1 - u0;
    out.height = v1 - v0;
    out.data.clear();
    for v in v0..v1 {
        out.data
            .extend_from_slice(&image.data[v * image.width + u0..v * image.width + u1]);
    }
}

/// `a` moved a fraction `t` of the way to `b` (position linearly, rotation along the geodesic).
fn blend(a: &Se3, b: &Se3, t: f64) -> Se3 {
    let w = log_so3(&(a.rotation.transpose() * b.rotation));
    Se3::new(
        a.rotation * exp_so3(&(w * t)),
        a.translation + (b.translation - a.translation) * t,
    )
}
