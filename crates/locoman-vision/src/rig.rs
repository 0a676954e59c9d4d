//! A camera rig from TOML: each camera's resolution, intrinsics, distortion and pose in the
//! world (the operator's space: z up, metres). Unknown keys and impossible values are errors
//! that name them.
//!
//! ```toml
//! [[camera]]
//! name = "front"
//! resolution = [1280, 720]          # px
//! focal = [914.0, 914.0]            # fx, fy, px
//! principal = [639.5, 359.5]        # cx, cy, px
//! distortion = [0.0, 0.0, 0.0, 0.0, 0.0]  # optional: k1 k2 p1 p2 k3 (OpenCV's)
//! position = [1.5, 0.0, 1.3]        # the camera centre, m (world)
//! look_at = [0.0, 0.0, 1.1]         # a point on its optical axis, image up towards +z;
//! # or quaternion = [x, y, z, w]    # its rotation, camera (OpenCV axes) to world
//! ```

use crate::camera::{Camera, Intrinsics};
use crate::{config_error as bad, VisionError};
use locoman_model::spatial::{quat_xyzw_to_matrix, Se3, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One camera as a rig file writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Name (unique in the rig).
    pub name: String,
    /// Width and height, px.
    pub resolution: [u32; 2],
    /// `fx, fy`, px.
    pub focal: [f64; 2],
    /// `cx, cy`, px.
    pub principal: [f64; 2],
    /// `k1 k2 p1 p2 k3`.
    #[serde(default)]
    pub distortion: [f64; 5],
    /// The camera centre, m (world).
    pub position: [f64; 3],
    /// A point on the optical axis, m (world); the image's up is towards +z.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at: Option<[f64; 3]>,
    /// The rotation camera → world as a quaternion `x y z w`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion: Option<[f64; 4]>,
}

/// A rig file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    #[serde(rename = "camera")]
    cameras: Vec<CameraSpec>,
}

/// The cameras of a rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// The cameras, in the file's order.
    pub cameras: Vec<Camera>,
}

impl CameraSpec {
    /// The camera, checked.
    pub fn camera(&self) -> Result<Camera, VisionError> {
        let what = format!("camera `{}`", self.name);
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad(
                what,
                "the name must be letters, digits, `_` or `-` (it names a replay folder)",
            ));
        }
        if self.resolution.iter().any(|&n| !(16..=16384).contains(&n)) {
            return Err(bad(
                what,
                format!(
                    "resolution {:?} must be 16–16384 px a side",
                    self.resolution
                ),
            ));
        }
        if self.focal.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(bad(
                what,
                format!("focal {:?} must be positive", self.focal),
            ));
        }
        let all_finite = self
            .principal
            .iter()
            .chain(&self.distortion)
            .chain(&self.position)
            .all(|x| x.is_finite());
        if !all_finite {
            return Err(bad(
                what,
                "principal, distortion and position must be finite numbers",
            ));
        }
        let world_from_camera = match (self.look_at, self.quaternion) {
            (Some(t), None) => Camera::look_at(Vec3::from(self.position), Vec3::from(t))
                .ok_or_else(|| {
                    bad(
                        &what,
                        "look_at must differ from position and not lie straight above or below it",
                    )
                })?,
            (None, Some(q)) => {
                let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(n.is_finite() && (n - 1.0).abs() < 1e-3) {
                    return Err(bad(
                        what,
                        format!("quaternion {q:?} must have norm 1 (has {n})"),
                    ));
                }
                let [x, y, z, w] = q.map(|c| c / n);
                Se3::new(quat_xyzw_to_matrix(x, y, z, w), Vec3::from(self.position))
            }
            _ => return Err(bad(what, "give exactly one of look_at and quaternion")),
        };
        Ok(Camera {
            name: self.name.clone(),
            resolution: self.resolution,
            intrinsics: Intrinsics {
                focal: self.focal,
                principal: self.principal,
                distortion: self.distortion,
            },
            world_from_camera,
        })
    }
}

impl Rig {
    /// Parses a rig file's text.
    pub fn from_toml(text: &str) -> Result<Self, VisionError> {
        let file: RigFile = toml::from_str(text).map_err(|e| bad("rig", e.to_string()))?;
        if file.cameras.is_empty() {
            return Err(bad("rig", "it has no [[camera]]"));
        }
        let cameras = file
            .cameras
            .iter()
            .map(CameraSpec::camera)
            .collect::<Result<Vec<_>, _>>()?;
        for (k, c) in cameras.iter().enumerate() {
            if cameras[..k].iter().any(|o| o.name == c.name) {
                return Err(bad(
                    "rig",
                    format!("camera name `{}` is used twice", c.name),
                ));
            }
        }
        Ok(Self { cameras })
    }

    /// Reads a rig file.
    pub fn from_file(path: &Path) -> Result<Self, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| VisionError::Io {
            path: path.into(),
            reason: e.to_string(),
        })?;
        Self::from_toml(&text).map_err(|e| match e {
            VisionError::Config { what, reason } => VisionError::Config {
                what: format!("{}: {what}", path.display()),
                reason,
            },
            other => other,
        })
    }

    /// The rig shipped in `assets/vision/rig.toml`: three 1280 × 720 cameras 1.5 m from the
    /// operator, in front and 45° to either side.
    pub fn builtin() -> Self {
        Self::from_toml(include_str!("../../../assets/vision/rig.toml"))
            .expect("the shipped rig is valid (tested)")
    }

    /// The calibration rig shipped in `assets/vision/calibration_rig.toml`: three distorted
    /// cameras 2 m up, for synthetic calibration sessions.
    pub fn calibration() -> Self {
        Self::from_toml(include_str!("../../../assets/vision/calibration_rig.toml"))
            .expect("the shipped calibration rig is valid (tested)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_rig_loads_and_bad_rigs_name_the_problem() {
        let rig = Rig::builtin();
        assert_eq!(rig.cameras.len(), 3);
        assert_eq!(Rig::calibration().cameras.len(), 3);
        let one = |extra: &str| {
            format!("[[camera]]\nname = \"a\"\nresolution = [640, 480]\nfocal = [500.0, 500.0]\nprincipal = [320.0, 240.0]\nposition = [1.0, 0.0, 1.0]\n{extra}")
        };
        assert!(Rig::from_toml(&one("look_at = [0.0, 0.0, 1.0]\n")).is_ok());
        let e = Rig::from_toml(&one("")).unwrap_err().to_string();
        assert!(e.contains("camera `a`") && e.contains("exactly one"), "{e}");
        let e = Rig::from_toml(&one("quaternion = [0.0, 0.0, 0.0, 2.0]\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("norm 1"), "{e}");
        let e = Rig::from_toml(&one("look_at = [1.0, 0.0, 1.0]\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("look_at"), "{e}");
        let e = Rig::from_toml(&one("look_at = [0.0, 0.0, 1.0]\nfocus = 3\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("focus"), "{e}");
        let twice = format!(
            "{}{}",
            one("look_at = [0.0, 0.0, 1.0]\n"),
            one("look_at = [0.0, 0.0, 1.0]\n")
        );
        let e = Rig::from_toml(&twice).unwrap_err().to_string();
        assert!(e.contains("twice"), "{e}");
    }
}
