//! Kinematics-based estimator for the manipulation modes (spec §8.2; paper appendix C).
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

use locoman_dynamics::algorithm::{frames, kinematics};
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::spatial::{log_so3, matrix_to_quat_xyzw, quat_xyzw_to_matrix, skew, Mat3, Vec3};
use locoman_model::{FrameIndex, JointKind, Model};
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

const FEET: [&str; 4] = ["1_FR_foot", "2_FL_foot", "3_RR_foot", "4_RL_foot"];

/// The kinematics-based estimator (see the module doc).
pub struct KinematicEstimator {
    model: Model,
    data: Data,
    feet: [FrameIndex; 4],
    /// Recorded world positions of the feet at reset (world = base frame then).
    world_feet: [Vec3; 4],
    /// Foot orientations in the world at reset.
    world_feet_rot: [Mat3; 4],
    /// Ground normal in the estimator's world.
    normal: Vec3,
    /// Foot sphere radius, m.
    radius: f64,
    stance: [bool; 4],
    ready: bool,
    q_local: Vec<f64>,
    v_local: Vec<f64>,
    /// Estimated configuration (model convention, in the estimator's world).
    pub q: Vec<f64>,
    /// Estimated velocity (model convention: base twist in the base frame).
    pub v: Vec<f64>,
}

impl KinematicEstimator {
    /// An estimator for a floating-base quadruped model with `*_foot` frames.
    pub fn new(model: &Model) -> Result<Self, EstimatorError> {
        if model.free_flyers.first() != Some(&1) {
            return Err(EstimatorError::Model {
                reason: "needs a floating base".into(),
            });
        }
        let mut feet = [0; 4];
        for (k, name) in FEET.iter().enumerate() {
            feet[k] = model.frame_id(name).ok_or_else(|| EstimatorError::Model {
                reason: format!("no frame {name}"),
            })?;
        }
        Ok(Self {
            model: model.clone(),
            data: Data::new(model),
            feet,
            world_feet: [Vec3::zeros(); 4],
            world_feet_rot: [Mat3::identity(); 4],
            normal: Vec3::z(),
            radius: model
                .collisions
                .iter()
                .find_map(|c| match (&c.shape, c.link.ends_with("_foot")) {
                    (locoman_model::Shape::Sphere { radius }, true) => Some(*radius),
                    _ => None,
                })
                .unwrap_or(0.02),
            stance: [false; 4],
            ready: false,
            q_local: model.neutral_configuration(),
            v_local: vec![0.0; model.nv],
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
        })
    }

    /// Foot positions (base frame) and velocities (base frame, from joint rates alone).
    #[allow(clippy::type_complexity)]
    fn feet_in_base(
        &mut self,
        joints_q: &[f64],
        joints_dq: &[f64],
    ) -> Result<([Vec3; 4], [Vec3; 4], [Mat3; 4], [Vec3; 4]), EstimatorError> {
        let n = self.model.actuated_joints().count();
        if joints_q.len() != n || joints_dq.len() != n {
            return Err(EstimatorError::BadMeasurement {
                reason: format!(
                    "{} / {} joint values for {n} joints",
                    joints_q.len(),
                    joints_dq.len()
                ),
            });
        }
        if joints_q.iter().chain(joints_dq).any(|x| !x.is_finite()) {
            return Err(EstimatorError::BadMeasurement {
                reason: "a joint reading is not finite".into(),
            });
        }
        for (k, j) in self
            .model
            .joints
            .iter()
            .filter(|j| j.kind != JointKind::FreeFlyer)
            .enumerate()
        {
            self.q_local[j.idx_q] = joints_q[k];
            self.v_local[j.idx_v] = joints_dq[k];
        }
        // Base at the identity, at rest: frame quantities are relative to the base.
        self.q_local[..7].copy_from_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        self.v_local[..6].fill(0.0);
        kinematics::forward_kinematics_velocity(
            &self.model,
            &mut self.data,
            &self.q_local,
            &self.v_local,
        )
        .map_err(|e| EstimatorError::BadMeasurement {
            reason: e.to_string(),
        })?;
        let mut pos = [Vec3::zeros(); 4];
        let mut vel = [Vec3::zeros(); 4];
        let mut rot = [Mat3::identity(); 4];
        let mut omega = [Vec3::zeros(); 4];
        for (k, &f) in self.feet.iter().enumerate() {
            let fr = &self.model.frames[f];
            let m = self.data.o_m_i[fr.parent_joint] * fr.placement;
            pos[k] = m.translation;
            rot[k] = m.rotation;
            let tw = frames::frame_velocity(
                &self.model,
                &self.data,
                f,
                ReferenceFrame::LocalWorldAligned,
            )
            .map_err(|e| EstimatorError::BadMeasurement {
                reason: e.to_string(),
            })?;
            vel[k] = tw.linear;
            omega[k] = tw.angular;
        }
        Ok((pos, vel, rot, omega))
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
        let (pos, _, rot, _) = self.feet_in_base(joints_q, &vec![0.0; joints_q.len()])?;
        self.world_feet = pos;
        self.world_feet_rot = rot;
        self.normal = normal;
        self.stance = stance;
        self.ready = true;
        self.q.copy_from_slice(&self.q_local);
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
        let (b, _, rot_b, _) = self.feet_in_base(joints_q, &vec![0.0; joints_q.len()])?;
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

    /// Estimates the base pose and twist from joint positions and rates; the result is in
    /// [`Self::q`] and [`Self::v`] (joints copied from the measurement).
    pub fn update(&mut self, joints_q: &[f64], joints_dq: &[f64]) -> Result<(), EstimatorError> {
        if !self.ready {
            return Err(EstimatorError::NotReset);
        }
        let (b, bdot, rot_b, omega_b) = self.feet_in_base(joints_q, joints_dq)?;
        let idx: Vec<usize> = (0..4).filter(|&k| self.stance[k]).collect();
        let n = idx.len() as f64;
        let (rad, normal) = (self.radius, self.normal);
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
        self.q.copy_from_slice(&self.q_local);
        self.q[..3].copy_from_slice(p.as_slice());
        self.q[3..7].copy_from_slice(&quat);
        self.v.copy_from_slice(&self.v_local);
        self.v[..6].copy_from_slice(twist.as_slice());
        Ok(())
    }
}
