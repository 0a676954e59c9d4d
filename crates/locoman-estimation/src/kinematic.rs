//! Kinematics-based estimator for the manipulation modes (docs/reference-notes.md §15; paper appendix C).
//!
//! At [`KinematicEstimator::reset`] the estimator's world frame is the base frame of that
//! instant, and the stance feet's positions in it are recorded (they stay put while the robot
//! manipulates). Each [`KinematicEstimator::update`]:
//! * foot positions `b_i` in the base frame come from forward kinematics of the measured joints;
//! * the base pose `(R, p)` minimises `Σ |R b_i + p − w_i|²` over proper rotations (Kabsch: SVD
//!   of the cross-covariance, with the determinant correction so reflections never appear);
//! * the feet are spheres that roll: a foot turned by `φ_i` (world rotation vector since reset)
//!   has its centre moved by `r φ_i × n` (`n` the ground normal, `r` the sphere radius), so the
//!   targets `w_i` are corrected and the fit repeated (two passes settle it);
//! * the base twist `(v_b, ω_b)` (base frame, as the model's free flyer) is the least-squares
//!   solution of the rolling constraint `v_b + ω_b × (b_i − r n_b) = −ḃ_i + r ω_i × n_b` for every
//!   stance foot, with `ḃ_i`, `ω_i` the foot's velocity and angular velocity relative to the base
//!   from the joint rates.
//!
//! Degenerate cases are errors, never a silent bad pose: fewer than three stance feet, or feet
//! on a line (the rotation about that line is not observable).

use crate::legs::Legs;
use locoman_model::spatial::{log_so3, matrix_to_quat_xyzw, quat_xyzw_to_matrix, skew, Mat3, Vec3};
use locoman_model::Model;
use nalgebra::{Matrix3, SMatrix, SVector};

/// Why no estimate was produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    /// Fewer than three feet in stance.
    #[error("{count} stance feet: the kinematic estimator needs at least three")]
    TooFewFeet {
        /// Stance feet given.
        count: usize,
    },
    /// The stance feet are (nearly) collinear.
    #[error("the stance feet are collinear (spread {spread:e} m²): rotation about their line is unobservable")]
    Degenerate {
        /// Second singular value of the foot spread, m².
        spread: f64,
    },
    /// Measurements of the wrong size or not finite.
    #[error("bad measurement: {reason}")]
    BadMeasurement {
        /// What is wrong.
        reason: String,
    },
    /// `update` before `reset`.
    #[error("the estimator has not been reset")]
    NotReset,
    /// The model lacks what the estimator needs.
    #[error("model: {reason}")]
    Model {
        /// What is missing.
        reason: String,
    },
}

/// The kinematics-based estimator (see the module doc).
pub struct KinematicEstimator {
    legs: Legs,
    /// Recorded world positions of the feet at reset (world = base frame then).
    world_feet: [Vec3; 4],
    /// Foot orientations in the world at reset.
    world_feet_rot: [Mat3; 4],
    /// Ground normal in the estimator's world.
    normal: Vec3,
    stance: [bool; 4],
    ready: bool,
    /// Estimated configuration (model convention, in the estimator's world).
    pub q: Vec<f64>,
    /// Estimated velocity (model convention: base twist in the base frame).
    pub v: Vec<f64>,
}

impl KinematicEstimator {
    /// An estimator for a floating-base quadruped model with `*_foot` frames.
    ///
    /// ```
    /// use locoman_estimation::KinematicEstimator;
    /// use locoman_model::assets;
    ///
    /// let model = assets::locoman();
    /// let mut est = KinematicEstimator::new(&model)?;
    /// let joints = assets::standing_joint_angles(&model);
    /// let rates = vec![0.0; joints.len()];
    /// est.reset(&joints, [true; 4], None)?; // world frame = the base now
    /// est.update(&joints, &rates)?;
    /// assert!(est.q[..3].iter().all(|p| p.abs() < 1e-9), "nothing moved");
    /// # Ok::<(), locoman_estimation::EstimatorError>(())
    /// ```
    pub fn new(model: &Model) -> Result<Self, EstimatorError> {
        Ok(Self {
            legs: Legs::new(model)?,
            world_feet: [Vec3::zeros(); 4],
            world_feet_rot: [Mat3::identity(); 4],
            normal: Vec3::z(),
            stance: [false; 4],
            ready: false,
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
        })
    }

    /// Starts a manipulation episode: the world frame becomes the current base frame and the
    /// feet in `stance` are recorded where they are. `up_b` is the ground normal in the base
    /// frame (e.g. the normalised accelerometer reading of the robot at rest); `None` assumes
    /// the base is level.
    pub fn reset(
        &mut self,
        joints_q: &[f64],
        stance: [bool; 4],
        up_b: Option<Vec3>,
    ) -> Result<(), EstimatorError> {
        let count = stance.iter().filter(|s| **s).count();
        if count < 3 {
            return Err(EstimatorError::TooFewFeet { count });
        }
        let normal = match up_b {
            Some(n) if n.iter().all(|x| x.is_finite()) && n.norm() > 1e-6 => n.normalize(),
            Some(_) => {
                return Err(EstimatorError::BadMeasurement {
                    reason: "the ground normal is not a finite non-zero vector".into(),
                })
            }
            None => Vec3::z(),
        };
        let feet = self.legs.measure(joints_q, &vec![0.0; joints_q.len()])?;
        self.world_feet = feet.pos;
        self.world_feet_rot = feet.rot;
        self.normal = normal;
        self.stance = stance;
        self.ready = true;
        self.q.copy_from_slice(&self.legs.q);
        self.v.fill(0.0);
        Ok(())
    }

    /// Changes the stance set mid-episode (a foot lifted or put down). Feet that land are
    /// recorded where the current estimate puts them; at least three must stay in stance.
    pub fn set_stance(
        &mut self,
        joints_q: &[f64],
        stance: [bool; 4],
    ) -> Result<(), EstimatorError> {
        if !self.ready {
            return Err(EstimatorError::NotReset);
        }
        let count = stance.iter().filter(|s| **s).count();
        if count < 3 {
            return Err(EstimatorError::TooFewFeet { count });
        }
        let feet = self.legs.measure(joints_q, &vec![0.0; joints_q.len()])?;
        let (b, rot_b) = (feet.pos, feet.rot);
        let r = quat_xyzw_to_matrix(self.q[3], self.q[4], self.q[5], self.q[6]);
        let p = Vec3::new(self.q[0], self.q[1], self.q[2]);
        for k in 0..4 {
            if stance[k] && !self.stance[k] {
                self.world_feet[k] = p + r * b[k];
                self.world_feet_rot[k] = r * rot_b[k];
            }
        }
        self.stance = stance;
        Ok(())
    }

    /// The estimated configuration expressed in another world: `world = (p, R)` places this
    /// estimator's world in that one (e.g. a Kalman filter's base pose at [`Self::reset`]).
    /// Writes the base pose `(p + R p_b, R R_b)` and the joints into `q_out`; the twist in
    /// [`Self::v`] is in the base frame and needs no change.
    pub fn q_in(&self, (p0, r0): (Vec3, Mat3), q_out: &mut [f64]) {
        let q = &self.q;
        let p = p0 + r0 * Vec3::new(q[0], q[1], q[2]);
        let r = r0 * quat_xyzw_to_matrix(q[3], q[4], q[5], q[6]);
        q_out[..3].copy_from_slice(p.as_slice());
        q_out[3..7].copy_from_slice(&matrix_to_quat_xyzw(&r));
        q_out[7..].copy_from_slice(&q[7..]);
    }

    /// Estimates the base pose and twist from joint positions and rates; the result is in
    /// [`Self::q`] and [`Self::v`] (joints copied from the measurement).
    pub fn update(&mut self, joints_q: &[f64], joints_dq: &[f64]) -> Result<(), EstimatorError> {
        if !self.ready {
            return Err(EstimatorError::NotReset);
        }
        let feet = self.legs.measure(joints_q, joints_dq)?;
        let (b, bdot, rot_b, omega_b) = (feet.pos, feet.vel, feet.rot, feet.omega);
        let idx: Vec<usize> = (0..4).filter(|&k| self.stance[k]).collect();
        let n = idx.len() as f64;
        let (rad, normal) = (self.legs.radius, self.normal);
        // Fit, correct the targets for rolling with the fitted rotation, fit again.
        let mut r = Mat3::identity();
        let mut p = Vec3::zeros();
        let mut targets = self.world_feet;
        let mut spread = 0.0;
        for pass in 0..3 {
            if pass > 0 {
                for &k in &idx {
                    let phi = log_so3(&(r * rot_b[k] * self.world_feet_rot[k].transpose()));
                    targets[k] = self.world_feet[k] + phi.cross(&normal) * rad;
                }
            }
            let cb = idx.iter().map(|&k| b[k]).sum::<Vec3>() / n;
            let cw = idx.iter().map(|&k| targets[k]).sum::<Vec3>() / n;
            let mut h = Matrix3::zeros();
            for &k in &idx {
                h += (b[k] - cb) * (targets[k] - cw).transpose();
            }
            let svd = h.svd(true, true);
            let s = svd.singular_values;
            let mut sorted = [s[0], s[1], s[2]];
            sorted.sort_by(|a, b| b.total_cmp(a));
            spread = sorted[1];
            if spread < 1e-6 {
                return Err(EstimatorError::Degenerate { spread });
            }
            let (u, vt) = (svd.u.expect("computed"), svd.v_t.expect("computed"));
            let vmat = vt.transpose();
            let d = (vmat * u.transpose()).determinant().signum();
            r = vmat * Matrix3::from_diagonal(&Vec3::new(1.0, 1.0, d)) * u.transpose();
            p = cw - r * cb;
        }
        // Twist from the rolling constraint, in the base frame:
        // v_b + ω_b × (b_i − r n_b) = −ḃ_i + r ω_i × n_b.
        let n_b = r.transpose() * normal;
        let mut ata = SMatrix::<f64, 6, 6>::zeros();
        let mut atb = SVector::<f64, 6>::zeros();
        for &k in &idx {
            let contact = b[k] - n_b * rad;
            let mut a = SMatrix::<f64, 3, 6>::zeros();
            a.fixed_view_mut::<3, 3>(0, 0).copy_from(&Mat3::identity());
            a.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&contact)));
            let rhs = -bdot[k] + omega_b[k].cross(&n_b) * rad;
            ata += a.transpose() * a;
            atb += a.transpose() * rhs;
        }
        let twist = ata
            .cholesky()
            .map(|c| c.solve(&atb))
            .ok_or(EstimatorError::Degenerate { spread })?;
        let quat = matrix_to_quat_xyzw(&r);
        self.q.copy_from_slice(&self.legs.q);
        self.q[..3].copy_from_slice(p.as_slice());
        self.q[3..7].copy_from_slice(&quat);
        self.v.copy_from_slice(&self.legs.v);
        self.v[..6].copy_from_slice(twist.as_slice());
        Ok(())
    }
}
