//! A shell's 6D pose from every corner of its tags that every camera sees (paper §IV-D: "the 6D
//! pose of each shell is estimated by minimising the re-projection error of the tag corners
//! over all views").
//!
//! 1. **Initial guesses**: for each of the (up to three) largest tags seen, in whichever camera,
//!    the homography from the tag's plane to the camera's undistorted normalised coordinates
//!    (four-point DLT), decomposed into the tag's pose in the camera and so the shell's in the
//!    world; and the last frame's pose when the tracker has one.
//! 2. **Robust Levenberg–Marquardt** from each guess over all corners of all cameras: the
//!    residual of a corner is its projection minus its detected pixel; Huber weights
//!    (iteratively re-weighted) keep a mis-detected corner from pulling the pose; the guess that
//!    ends with the lowest robust cost wins (one tag's homography can be the mirrored solution
//!    of a planar target, which the other tags and views then reject) — except that the
//!    solution from the last frame's pose is kept while its cost is within [`PRIOR_TIE`] of the
//!    lowest: a single small tag seen by one camera has two such poses of about the same cost.
//! 3. **Quality**: the re-projection RMS, and the covariance of the pose from the Gauss–Newton
//!    normal matrix scaled by the residual variance, given as the standard deviations of the
//!    shell's position (m) and rotation (rad).
//!
//! Written by hand rather than with a solver crate: the problem has six unknowns, its Jacobian
//! is the camera model's own ([`Camera::project_with_jacobian`]), and the 6 × 6 normal
//! equations are solved on the stack; a general solver would add allocation and a second model
//! of the same camera.

use crate::camera::{Camera, Pixel};
use crate::rig::Rig;
use crate::shell::{Shell, ShellTag};
use crate::tags::{TagDetection, TAG_CORNERS};
use locoman_model::spatial::{exp_so3, skew, Mat3, Se3, Vec3};
use nalgebra::{Matrix3x6, SMatrix, SVector, Vector2};
use serde::{Deserialize, Serialize};

type Mat6 = SMatrix<f64, 6, 6>;

/// The solution from the last frame's pose is kept while its robust cost is within this factor
/// of the lowest.
pub const PRIOR_TIE: f64 = 1.5;
type Vec6 = SVector<f64, 6>;

/// One corner seen: by which camera, where it is on the shell, where it was detected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// The camera's index in the rig.
    pub camera: usize,
    /// The corner in the shell frame, m.
    pub point_s: Vec3,
    /// The detected pixel.
    pub pixel: Pixel,
}

/// The estimator's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseSettings {
    /// Residuals beyond this (px) are down-weighted (Huber).
    pub huber_px: f64,
    /// Levenberg–Marquardt iterations at most, per guess.
    pub max_iterations: usize,
    /// A pose whose re-projection RMS is above this (px) is rejected.
    pub max_rms_px: f64,
}

impl Default for PoseSettings {
    fn default() -> Self {
        Self {
            huber_px: 1.0,
            max_iterations: 40,
            max_rms_px: 2.0,
        }
    }
}

/// A shell's estimated pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellPose {
    /// The shell frame in the world.
    pub world_from_shell: Se3,
    /// Re-projection RMS over the corners used, px.
    pub rms_px: f64,
    /// Corners used.
    pub corners: usize,
    /// Cameras that saw the shell.
    pub cameras: usize,
    /// Standard deviation of the shell origin's position, m (root of the covariance's trace).
    pub std_position_m: f64,
    /// Standard deviation of its rotation, rad (root of the covariance's trace).
    pub std_rotation_rad: f64,
}

/// The corners of `shell`'s tags among `detections` (camera index, detection).
pub fn shell_corners<'a>(
    shell: &Shell,
    detections: impl IntoIterator<Item = (usize, &'a TagDetection)>,
    out: &mut Vec<Corner>,
) {
    for (camera, d) in detections {
        if let Some(tag) = shell.tags.iter().find(|t| t.id == d.id) {
            for k in 0..4 {
                out.push(Corner {
                    camera,
                    point_s: tag.corners[k],
                    pixel: d.corners[k],
                });
            }
        }
    }
}

/// The pose of a tag of `tag` in `camera` from its four detected corners (planar homography).
fn tag_in_camera(camera: &Camera, tag: &ShellTag, pixels: &[Pixel; 4]) -> Option<Se3> {
    let mut pairs = [(Vector2::zeros(), Vector2::zeros()); 4];
    for (k, px) in pixels.iter().enumerate() {
        let [x, y] = TAG_CORNERS[k].map(|c| c * tag.size / 2.0);
        pairs[k] = (Vector2::new(x, y), camera.intrinsics.normalised(*px)?);
    }
    let hm = crate::homography::homography(&pairs)?;
    let (h1, h2, h3) = (
        hm.column(0).into_owned(),
        hm.column(1).into_owned(),
        hm.column(2).into_owned(),
    );
    let mut scale = 2.0 / (h1.norm() + h2.norm());
    if h3.z * scale < 0.0 {
        scale = -scale;
    }
    let (r1, r2) = (h1 * scale, h2 * scale);
    let r = Mat3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    Some(Se3::new(rot, h3 * scale))
}

/// Robust cost, normal matrix and gradient of the corners at `pose`.
fn linearise(
    rig: &Rig,
    corners: &[Corner],
    pose: &Se3,
    huber: f64,
) -> Option<(f64, Mat6, Vec6, f64)> {
    let (mut cost, mut a, mut b, mut sq) = (0.0, Mat6::zeros(), Vec6::zeros(), 0.0);
    for c in corners {
        let cam = rig.cameras.get(c.camera)?;
        let p = pose.act_point(&c.point_s);
        let (px, j) = cam.project_with_jacobian(&p)?;
        let r: Vector2<f64> = px - c.pixel;
        let e = r.norm();
        let w = if e <= huber { 1.0 } else { huber / e };
        cost += if e <= huber {
            0.5 * e * e
        } else {
            huber * (e - 0.5 * huber)
        };
        sq += e * e;
        let mut dp = Matrix3x6::zeros();
        dp.fixed_view_mut::<3, 3>(0, 0).copy_from(&Mat3::identity());
        dp.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&p)));
        let jr = j * dp;
        a += jr.transpose() * jr * w;
        b += jr.transpose() * r * w;
    }
    Some((cost, a, b, sq))
}

/// `pose` moved by `d = (v, ω)` on the left.
fn retract(pose: &Se3, d: &Vec6) -> Se3 {
    let r = exp_so3(&Vec3::new(d[3], d[4], d[5]));
    Se3::new(
        r * pose.rotation,
        r * pose.translation + Vec3::new(d[0], d[1], d[2]),
    )
}

/// Robust LM from `start`; the pose, its robust cost and its normal matrix.
fn refine(
    rig: &Rig,
    corners: &[Corner],
    start: Se3,
    s: &PoseSettings,
) -> Option<(Se3, f64, Mat6, f64)> {
    let mut pose = start;
    let (mut cost, mut a, mut b, mut sq) = linearise(rig, corners, &pose, s.huber_px)?;
    let mut lambda = 1e-3;
    for _ in 0..s.max_iterations {
        let mut damped = a;
        for k in 0..6 {
            damped[(k, k)] += lambda * a[(k, k)].max(1e-9);
        }
        let step = -damped.cholesky()?.solve(&b);
        let next = retract(&pose, &step);
        match linearise(rig, corners, &next, s.huber_px) {
            Some((c, na, nb, nsq)) if c < cost => {
                let converged = cost - c < 1e-12 * cost.max(1.0) || step.norm() < 1e-12;
                (pose, cost, a, b, sq) = (next, c, na, nb, nsq);
                lambda = (lambda / 3.0).max(1e-12);
                if converged {
                    break;
                }
            }
            _ => {
                lambda *= 4.0;
                if lambda > 1e8 {
                    break;
                }
            }
        }
    }
    Some((pose, cost, a, sq))
}

/// The pose of `shell` from `corners` seen by the cameras of `rig` (see the module docs);
/// `prior`, the last known pose, is tried as a guess too. `None`: fewer than four corners, or
/// no guess converged within [`PoseSettings::max_rms_px`].
pub fn estimate_shell_pose(
    rig: &Rig,
    shell: &Shell,
    detections: &[(usize, TagDetection)],
    prior: Option<Se3>,
    settings: &PoseSettings,
) -> Option<ShellPose> {
    let mut corners = Vec::with_capacity(detections.len() * 4);
    shell_corners(shell, detections.iter().map(|(c, d)| (*c, d)), &mut corners);
    if corners.len() < 4 {
        return None;
    }
    // Guesses: the largest tags' homographies, then the prior.
    let mut seen: Vec<(f64, usize, &ShellTag, &TagDetection)> = detections
        .iter()
        .filter_map(|(c, d)| {
            let tag = shell.tags.iter().find(|t| t.id == d.id)?;
            let p = &d.corners;
            let area =
                0.5 * ((p[2] - p[0]).x * (p[3] - p[1]).y - (p[2] - p[0]).y * (p[3] - p[1]).x).abs();
            Some((area, *c, tag, d))
        })
        .collect();
    seen.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut guesses: Vec<Se3> = seen
        .iter()
        .take(3)
        .filter_map(|(_, c, tag, d)| {
            let cam = &rig.cameras[*c];
            let camera_from_tag = tag_in_camera(cam, tag, &d.corners)?;
            Some(cam.world_from_camera * camera_from_tag * tag.shell_from_tag.inverse())
        })
        .collect();
    let from_homographies = guesses.len();
    guesses.extend(prior);
    let solved: Vec<(usize, (Se3, f64, Mat6, f64))> = guesses
        .into_iter()
        .enumerate()
        .filter_map(|(k, g)| Some((k, refine(rig, &corners, g, settings)?)))
        .collect();
    let lowest = solved
        .iter()
        .map(|(_, r)| r.1)
        .fold(f64::INFINITY, f64::min);
    // One small tag seen by one camera has two poses of about the same cost (a planar
    // target's mirror ambiguity): between such, the one continuing from the last frame wins.
    let best = solved
        .iter()
        .find(|(k, r)| *k >= from_homographies && r.1 <= PRIOR_TIE * lowest + 1e-9)
        .or_else(|| solved.iter().find(|(_, r)| r.1 == lowest))
        .map(|(_, r)| *r)?;
    let (pose, _, normal, sq) = best;
    let n = corners.len();
    let rms = (sq / n as f64).sqrt();
    if rms > settings.max_rms_px {
        return None;
    }
    let dof = (2 * n).saturating_sub(6).max(1) as f64;
    let sigma2 = sq / dof;
    let cov = normal.try_inverse()? * sigma2;
    // The origin moves by v + ω × t for the left perturbation (v, ω).
    let mut jp = Matrix3x6::zeros();
    jp.fixed_view_mut::<3, 3>(0, 0).copy_from(&Mat3::identity());
    jp.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-skew(&pose.translation)));
    let position_cov = jp * cov * jp.transpose();
    let rotation_cov = cov.fixed_view::<3, 3>(3, 3).into_owned();
    let mut cameras: Vec<usize> = corners.iter().map(|c| c.camera).collect();
    cameras.sort_unstable();
    cameras.dedup();
    Some(ShellPose {
        world_from_shell: pose,
        rms_px: rms,
        corners: n,
        cameras: cameras.len(),
        std_position_m: position_cov.trace().max(0.0).sqrt(),
        std_rotation_rad: rotation_cov.trace().max(0.0).sqrt(),
    })
}
