//! Rig calibration from images of a printed AprilTag board (AprilGrid-style: a grid of tags on
//! one sheet, [`Board`]): each camera's intrinsics and distortion, the cameras' poses relative
//! to each other, and the world frame from one frame in which the board lies flat (on the
//! floor, or at a known height).
//!
//! 1. **Per camera, Zhang's method**: each view's homography from the board's plane to the image
//!    (normalised DLT over all its corners); the closed-form intrinsics from the homographies
//!    (zero skew); each view's board pose from its homography and those intrinsics; then
//!    Levenberg–Marquardt over the intrinsics, the five distortion coefficients and every view's
//!    pose, minimising the corners' re-projection error.
//! 2. **The rig**: the world is the board's frame in the world frame's image (raised by its
//!    height); a camera that sees the board there is placed from its view; the others through
//!    frames in which the board is seen by them and by a placed camera. Then one
//!    Levenberg–Marquardt over every camera's pose and every frame's board pose, intrinsics
//!    held, the world frame's board fixed.
//!
//! Written by hand: the problem is our camera model's, and the solvers are a few dense normal
//! equations (offline, a few hundred unknowns at most), so a general bundle adjuster would
//! bring a second camera model for no gain. Jacobians are numerical (central differences).

use crate::camera::{Camera, Intrinsics, Pixel};
use crate::shell::{BodyPart, Shell};
use crate::tags::{TagDetection, TagFamily};
use crate::VisionError;
use locoman_model::spatial::{exp_so3, Mat3, Se3, Vec3};
use nalgebra::{DMatrix, DVector, Vector2};
use serde::{Deserialize, Serialize};

/// A calibration board: a grid of tags on one flat sheet (TOML).
///
/// ```toml
/// family = "tag36h11"    # optional
/// grid = [6, 4]          # columns, rows
/// size = 0.04            # each tag's black square, m
/// pitch = 0.05           # centre to centre, m
/// first_id = 100         # the top-left tag's id; row by row
/// ```
///
/// Board frame: origin at the grid's centre, x along the columns (the tags' right), y up the
/// rows, z out of the printed face.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Board {
    /// The tags' family.
    #[serde(default)]
    pub family: TagFamily,
    /// Columns and rows.
    pub grid: [usize; 2],
    /// Each tag's size, m.
    pub size: f64,
    /// Centre-to-centre distance, m.
    pub pitch: f64,
    /// The top-left tag's id.
    pub first_id: u32,
}

fn bad(reason: impl Into<String>) -> VisionError {
    crate::config_error("calibration", reason)
}

impl Board {
    /// The board shipped in `assets/vision/board.toml` (6 × 4 tags of 8 cm, 10 cm apart).
    pub fn builtin() -> Self {
        Self::from_toml(include_str!("../../../assets/vision/board.toml"))
            .expect("the shipped board is valid (tested)")
    }

    /// Parses a board file's text.
    pub fn from_toml(text: &str) -> Result<Self, VisionError> {
        let b: Board = toml::from_str(text).map_err(|e| VisionError::Config {
            what: "board".into(),
            reason: e.to_string(),
        })?;
        b.shell()?;
        Ok(b)
    }

    /// The board as a one-face shell (for the renderer and the corner lookup).
    pub fn shell(&self) -> Result<Shell, VisionError> {
        Shell::from_toml(&format!(
            "name = \"board\"\npart = \"torso\"\nfamily = {family}\n[[face]]\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nup = [0.0, 1.0, 0.0]\nsize = {}\ngrid = [{}, {}]\npitch = {}\nfirst_id = {}\n",
            self.size,
            self.grid[0],
            self.grid[1],
            self.pitch,
            self.first_id,
            family = toml::Value::try_from(self.family)
                .map(|v| v.to_string())
                .unwrap_or_else(|_| "\"tag36h11\"".into()),
        ))
        .map(|mut s| {
            s.part = BodyPart::Torso;
            s
        })
    }
}

/// One camera's view of the board: board-plane points (m, z = 0) and their pixels.
pub type View = Vec<(Vector2<f64>, Pixel)>;

/// The board-plane corners of `detections` that are the board's.
pub fn board_view(board: &Shell, detections: &[TagDetection]) -> View {
    let mut out = Vec::new();
    for d in detections {
        if let Some(tag) = board.tags.iter().find(|t| t.id == d.id) {
            for k in 0..4 {
                let c = tag.corners[k];
                out.push((Vector2::new(c.x, c.y), d.corners[k]));
            }
        }
    }
    out
}

/// The homography from board-plane points to pixels (at least 8 corners: two tags).
fn homography(view: &View) -> Option<Mat3> {
    if view.len() < 8 {
        return None;
    }
    crate::homography::homography(view)
}

/// Zhang's closed-form intrinsics (zero skew) from three or more homographies.
fn zhang_intrinsics(hs: &[Mat3]) -> Option<[f64; 4]> {
    let v = |h: &Mat3, i: usize, j: usize| {
        let (hi, hj) = (h.column(i), h.column(j));
        [
            hi[0] * hj[0],
            hi[0] * hj[1] + hi[1] * hj[0],
            hi[1] * hj[1],
            hi[2] * hj[0] + hi[0] * hj[2],
            hi[2] * hj[1] + hi[1] * hj[2],
            hi[2] * hj[2],
        ]
    };
    let mut normal = nalgebra::SMatrix::<f64, 6, 6>::zeros();
    for h in hs {
        let h = h / h.norm();
        let v12 = nalgebra::SVector::<f64, 6>::from(v(&h, 0, 1));
        let (v11, v22) = (v(&h, 0, 0), v(&h, 1, 1));
        let d = nalgebra::SVector::<f64, 6>::from(std::array::from_fn(|j| v11[j] - v22[j]));
        normal += v12 * v12.transpose() + d * d.transpose();
    }
    // Zero skew: b12 = 0.
    normal[(1, 1)] += 1.0;
    let mut b =
        crate::homography::least_eigenvector(DMatrix::from_column_slice(6, 6, normal.as_slice()))?;
    if b[0] < 0.0 {
        b = -b;
    }
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let d = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / d;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / d).sqrt();
    let u0 = -b13 * alpha * alpha / lambda;
    [alpha, beta, u0, v0]
        .iter()
        .all(|x| x.is_finite())
        .then_some([alpha, beta, u0, v0])
}

/// The board's pose in the camera from a homography and the pinhole intrinsics.
fn pose_from_homography(h: &Mat3, k: [f64; 4]) -> Option<Se3> {
    let kinv = Mat3::new(k[0], 0.0, k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0).try_inverse()?;
    let m = kinv * h;
    let mut s = 1.0 / m.column(0).norm();
    if m[(2, 2)] * s < 0.0 {
        s = -s;
    }
    let (r1, r2) = (m.column(0) * s, m.column(1) * s);
    let r = Mat3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = r.svd(true, true);
    let mut rot = svd.u? * svd.v_t?;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    Some(Se3::new(rot, m.column(2) * s))
}

/// Levenberg–Marquardt on `x` for `residuals(x, out)` (numerical Jacobian); the final RMS of the
/// residual vector's 2-vectors (px).
fn least_squares(
    x: &mut DVector<f64>,
    m: usize,
    steps: &[f64],
    residuals: &dyn Fn(&DVector<f64>, &mut DVector<f64>),
) -> f64 {
    let n = x.len();
    let mut r = DVector::zeros(m);
    residuals(x, &mut r);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    let (mut rp, mut rm) = (DVector::zeros(m), DVector::zeros(m));
    for _ in 0..100 {
        let mut j = DMatrix::<f64>::zeros(m, n);
        for c in 0..n {
            let h = steps[c];
            let mut xp = x.clone();
            xp[c] += h;
            residuals(&xp, &mut rp);
            xp[c] -= 2.0 * h;
            residuals(&xp, &mut rm);
            j.set_column(c, &((&rp - &rm) / (2.0 * h)));
        }
        let jtj = j.transpose() * &j;
        let jtr = j.transpose() * &r;
        let mut improved = false;
        while lambda < 1e10 {
            let mut a = jtj.clone();
            for d in 0..n {
                a[(d, d)] += lambda * jtj[(d, d)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let next = &*x + &step;
            let mut rn = DVector::zeros(m);
            residuals(&next, &mut rn);
            let c = rn.norm_squared();
            if c < cost {
                let done = cost - c < 1e-10 * cost;
                *x = next;
                r = rn;
                cost = c;
                lambda = (lambda / 3.0).max(1e-12);
                improved = !done;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    (cost / (m / 2).max(1) as f64).sqrt()
}

/// A pose as 6 numbers: rotation vector (rad) then translation (m), around `base`.
fn pose_at(x: &[f64], base: &Se3) -> Se3 {
    let r = exp_so3(&Vec3::new(x[0], x[1], x[2]));
    Se3::new(
        r * base.rotation,
        base.translation + Vec3::new(x[3], x[4], x[5]),
    )
}

/// Projects board point `b` (plane z = 0) seen from `camera_from_board` with `k`.
fn project(k: &Intrinsics, camera_from_board: &Se3, b: &Vector2<f64>) -> Option<Pixel> {
    let p = camera_from_board.act_point(&Vec3::new(b.x, b.y, 0.0));
    (p.z > 1e-6).then(|| k.pixel_of(Vector2::new(p.x / p.z, p.y / p.z)).0)
}

/// One camera's calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraCalibration {
    /// Its intrinsics.
    pub intrinsics: Intrinsics,
    /// Each view's board pose in the camera (`None`: the view had too few corners).
    pub camera_from_board: Vec<Option<Se3>>,
    /// Re-projection RMS over every corner of every view used, px.
    pub rms_px: f64,
    /// Views used.
    pub views: usize,
}

/// Calibrates one camera from its `views` of the board (views with fewer than 8 corners are
/// skipped; at least three must remain).
pub fn calibrate_camera(
    views: &[View],
    resolution: [u32; 2],
) -> Result<CameraCalibration, VisionError> {
    let hs: Vec<Option<Mat3>> = views.iter().map(homography).collect();
    let used: Vec<usize> = (0..views.len()).filter(|&k| hs[k].is_some()).collect();
    if used.len() < 3 {
        return Err(bad(format!(
            "{} usable views (≥ 8 board corners each); at least 3 are needed",
            used.len()
        )));
    }
    let good: Vec<Mat3> = used.iter().filter_map(|&k| hs[k]).collect();
    let [w, h] = resolution.map(f64::from);
    let k0 = zhang_intrinsics(&good)
        .filter(|k| k[0] > 0.0 && k[1] > 0.0)
        .unwrap_or([w, w, (w - 1.0) / 2.0, (h - 1.0) / 2.0]);
    let poses0: Vec<Se3> = used
        .iter()
        .map(|&k| pose_from_homography(hs[k].as_ref().expect("used"), k0))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("a view's homography does not decompose into a pose"))?;
    // x = [fx, fy, cx, cy, k1, k2, p1, p2, k3, then 6 per view around its initial pose].
    let nv = used.len();
    let mut x = DVector::zeros(9 + 6 * nv);
    x[0] = k0[0];
    x[1] = k0[1];
    x[2] = k0[2];
    x[3] = k0[3];
    let mut steps = vec![1e-3; 4];
    steps.extend([1e-6; 5]);
    steps.extend(std::iter::repeat_n(1e-7, 6 * nv));
    let m: usize = used.iter().map(|&k| 2 * views[k].len()).sum();
    let unpack = |x: &DVector<f64>| Intrinsics {
        focal: [x[0], x[1]],
        principal: [x[2], x[3]],
        distortion: [x[4], x[5], x[6], x[7], x[8]],
    };
    let residuals = |x: &DVector<f64>, out: &mut DVector<f64>| {
        let k = unpack(x);
        let mut row = 0;
        for (v, &idx) in used.iter().enumerate() {
            let pose = pose_at(&x.as_slice()[9 + 6 * v..15 + 6 * v], &poses0[v]);
            for (b, px) in &views[idx] {
                let e = project(&k, &pose, b).map_or(Vector2::repeat(1e3), |p| p - px);
                out[row] = e.x;
                out[row + 1] = e.y;
                row += 2;
            }
        }
    };
    let rms = least_squares(&mut x, m, &steps, &residuals);
    let intrinsics = unpack(&x);
    let mut camera_from_board = vec![None; views.len()];
    for (v, &idx) in used.iter().enumerate() {
        camera_from_board[idx] = Some(pose_at(&x.as_slice()[9 + 6 * v..15 + 6 * v], &poses0[v]));
    }
    Ok(CameraCalibration {
        intrinsics,
        camera_from_board,
        rms_px: rms,
        views: nv,
    })
}

/// The rig's calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct RigCalibration {
    /// The cameras, in the input's order.
    pub cameras: Vec<Camera>,
    /// Each camera's own re-projection RMS after its intrinsics, px.
    pub intrinsics_rms_px: Vec<f64>,
    /// The whole rig's re-projection RMS after the joint refinement, px.
    pub rig_rms_px: f64,
}

/// Calibrates a rig: `views[c][f]` is camera `c`'s detections in frame `f` (the same instant
/// for every camera); frame `world_frame` has the board lying flat, face up, at `height` m:
/// the world is its frame raised by `height`.
pub fn calibrate_rig(
    board: &Board,
    names: &[String],
    resolutions: &[[u32; 2]],
    views: &[Vec<Vec<TagDetection>>],
    world_frame: usize,
    height: f64,
) -> Result<RigCalibration, VisionError> {
    let shell = board.shell()?;
    let nc = views.len();
    let nf = views.iter().map(|v| v.len()).max().unwrap_or(0);
    if nc == 0 || names.len() != nc || resolutions.len() != nc || world_frame >= nf {
        return Err(bad(
            "one name, resolution and list of frames a camera, and the world frame among them",
        ));
    }
    let board_views: Vec<Vec<View>> = views
        .iter()
        .map(|frames| frames.iter().map(|d| board_view(&shell, d)).collect())
        .collect();
    let mut singles = Vec::new();
    for (c, v) in board_views.iter().enumerate() {
        singles.push(
            calibrate_camera(v, resolutions[c])
                .map_err(|e| bad(format!("camera `{}`: {e}", names[c])))?,
        );
    }
    // The world: the board at the world frame, raised by its height.
    let world_from_board0 = Se3::new(Mat3::identity(), Vec3::new(0.0, 0.0, height));
    let mut world_from_camera: Vec<Option<Se3>> = vec![None; nc];
    let mut world_from_board: Vec<Option<Se3>> = vec![None; nf];
    world_from_board[world_frame] = Some(world_from_board0);
    // Place cameras and boards alternately until nothing more can be placed.
    loop {
        let mut placed = false;
        for (c, single) in singles.iter().enumerate() {
            for (f, board_pose) in world_from_board.iter_mut().enumerate() {
                let seen = single.camera_from_board.get(f).copied().flatten();
                match (world_from_camera[c], *board_pose, seen) {
                    (None, Some(wb), Some(cb)) => {
                        world_from_camera[c] = Some(wb * cb.inverse());
                        placed = true;
                    }
                    (Some(wc), None, Some(cb)) => {
                        *board_pose = Some(wc * cb);
                        placed = true;
                    }
                    _ => {}
                }
            }
        }
        if !placed {
            break;
        }
    }
    if let Some(c) = world_from_camera.iter().position(|p| p.is_none()) {
        return Err(bad(format!(
            "camera `{}` never sees the board together with a camera placed in the world",
            names[c]
        )));
    }
    let cams0: Vec<Se3> = world_from_camera.into_iter().flatten().collect();
    let boards: Vec<usize> = (0..nf)
        .filter(|&f| f != world_frame && world_from_board[f].is_some())
        .collect();
    let boards0: Vec<Se3> = boards
        .iter()
        .map(|&f| world_from_board[f].expect("placed"))
        .collect();
    // Observations: (camera, frame, board point, pixel).
    let mut obs = Vec::new();
    for (c, frames) in board_views.iter().enumerate() {
        for (f, v) in frames.iter().enumerate() {
            if singles[c]
                .camera_from_board
                .get(f)
                .copied()
                .flatten()
                .is_some()
                && world_from_board[f].is_some()
            {
                obs.extend(v.iter().map(|(b, p)| (c, f, *b, *p)));
            }
        }
    }
    let board_index = |f: usize| boards.iter().position(|&b| b == f);
    let mut x = DVector::zeros(6 * nc + 6 * boards.len());
    let steps = vec![1e-7; x.len()];
    let intr: Vec<Intrinsics> = singles.iter().map(|s| s.intrinsics).collect();
    let residuals = |x: &DVector<f64>, out: &mut DVector<f64>| {
        for (row, (c, f, b, px)) in obs.iter().enumerate() {
            let wc = pose_at(&x.as_slice()[6 * c..6 * c + 6], &cams0[*c]);
            let wb = match board_index(*f) {
                Some(i) => pose_at(
                    &x.as_slice()[6 * nc + 6 * i..6 * nc + 6 * i + 6],
                    &boards0[i],
                ),
                None => world_from_board0,
            };
            let e = project(&intr[*c], &(wc.inverse() * wb), b)
                .map_or(Vector2::repeat(1e3), |p| p - px);
            out[2 * row] = e.x;
            out[2 * row + 1] = e.y;
        }
    };
    let rig_rms = least_squares(&mut x, 2 * obs.len(), &steps, &residuals);
    let cameras = (0..nc)
        .map(|c| Camera {
            name: names[c].clone(),
            resolution: resolutions[c],
            intrinsics: intr[c],
            world_from_camera: pose_at(&x.as_slice()[6 * c..6 * c + 6], &cams0[c]),
        })
        .collect();
    Ok(RigCalibration {
        cameras,
        intrinsics_rms_px: singles.iter().map(|s| s.rms_px).collect(),
        rig_rms_px: rig_rms,
    })
}

/// The rig file of calibrated `cameras` (the [`crate::rig`] format, poses as quaternions).
pub fn rig_toml(cameras: &[Camera]) -> String {
    let specs: Vec<crate::rig::CameraSpec> = cameras
        .iter()
        .map(|c| crate::rig::CameraSpec {
            name: c.name.clone(),
            resolution: c.resolution,
            focal: c.intrinsics.focal,
            principal: c.intrinsics.principal,
            distortion: c.intrinsics.distortion,
            position: c.world_from_camera.translation.into(),
            look_at: None,
            quaternion: Some(locoman_model::spatial::matrix_to_quat_xyzw(
                &c.world_from_camera.rotation,
            )),
        })
        .collect();
    #[derive(Serialize)]
    struct File<'a> {
        camera: &'a [crate::rig::CameraSpec],
    }
    toml::to_string(&File { camera: &specs }).unwrap_or_default()
}
