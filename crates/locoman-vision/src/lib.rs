//! The paper's vision teleoperation platform (§IV-D, Fig. 6): the operator wears rigid shells
//! on both palms, both thumbs and the torso, densely covered with AprilTags; calibrated
//! cameras see them from several sides, and each shell's 6D pose is the one that best
//! re-projects its tags' corners into every view. The poses feed the human-motion mapping of
//! `locoman-teleop` ([`locoman_teleop::human::HumanFrame`]).
//!
//! The data flow, one module a stage:
//! * [`rig`]: the cameras (intrinsics, distortion, resolution, pose in the world) from a TOML
//!   rig file; [`camera`] is the projection model; [`calibrate`] makes a rig file from images of
//!   a tag board;
//! * [`shell`]: the shells, each a set of tags (family, id, size, pose on the shell) from a TOML
//!   shell file; the paper's five ship in `assets/vision/shells/`;
//! * [`tags`]: AprilTag detection in each image;
//! * [`pose`]: each shell's pose from every corner of its tags seen by every camera: an initial
//!   guess from one tag's homography, then robust Levenberg–Marquardt, with a covariance;
//! * [`tracker`]: one frame of all cameras to the shells' poses, filtered over time, lost
//!   shells held and then dropped, into a `HumanFrame`;
//! * [`render`]: a synthetic rig, our own renderer of the tag-covered shells into each camera
//!   at known poses (blur, noise, lighting, occlusion), so tests have ground truth;
//! * [`input`]: the platform as a teleoperation input, on a thread of its own;
//! * [`stream`]: live cameras and video files as raw grey frame streams (from `ffmpeg`, say);
//! * [`replay`]: recorded runs, a folder of images per camera; [`synthetic`] writes them from
//!   an operator's motion with the true poses beside;
//! * [`image`]: grey images and their PGM files (the replay format).

pub mod calibrate;
pub mod camera;
pub mod homography;
pub mod image;
pub mod input;
pub mod pose;
pub mod render;
pub mod replay;
pub mod rig;
pub mod shell;
pub mod stream;
pub mod synthetic;
pub mod tags;
pub mod tracker;

pub use camera::{Camera, Intrinsics, Pixel};
pub use image::GrayImage;
pub use pose::{estimate_shell_pose, Corner, PoseSettings, ShellPose};
pub use rig::Rig;
pub use shell::{BodyPart, Shell, ShellSet};
pub use tags::{DetectorSettings, TagDetection, TagDetector, TagFamily};
pub use tracker::{Tracker, TrackerSettings};

use std::path::PathBuf;

/// What went wrong in the vision pipeline.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        reason: String,
    },
    /// A rig or shell file is invalid.
    #[error("{what}: {reason}")]
    Config {
        /// The file or table.
        what: String,
        /// What is wrong, naming the key.
        reason: String,
    },
    /// An image file is not one we read.
    #[error("{path}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A tag id the family does not have.
    #[error("tag {id} of {family:?}: {reason}")]
    Tag {
        /// The family.
        family: TagFamily,
        /// The id.
        id: u32,
        /// What is wrong.
        reason: String,
    },
    /// The detector library refused.
    #[error("AprilTag detector: {0}")]
    Detector(String),
    /// An image does not match its camera.
    #[error("camera `{camera}`: image of {got:?} px, the rig says {expected:?}")]
    ImageSize {
        /// The camera.
        camera: String,
        /// Its image's width and height.
        got: [usize; 2],
        /// The rig's.
        expected: [u32; 2],
    },
}

/// A [`VisionError::Config`] about `what`.
pub(crate) fn config_error(what: impl Into<String>, reason: impl Into<String>) -> VisionError {
    VisionError::Config {
        what: what.into(),
        reason: reason.into(),
    }
}
