//! A MuJoCo model and data built from a locoman model, with state conversion between the two
//! conventions.
//!
//! | | locoman (Pinocchio) | MuJoCo |
//! |---|---|---|
//! | free-flyer quaternion in `q` | `x y z w` | `w x y z` |
//! | free-flyer linear velocity | base frame | world frame |
//! | free-flyer angular velocity | base frame | base frame |
//!
//! With `v_ours = T v_mj`, `T = diag(Rᵀ, I, …)`, power invariance gives
//! `M_mj = Tᵀ M T` and `h_mj = Tᵀ (h + M Ṫ v_mj)`, where `Ṫ v_mj` has linear part `−ω_b × v_b`.

use crate::mjcf::{model_to_mjcf, MjcfOptions};
use locoman_model::spatial::{quat_xyzw_to_matrix, Vec3};
use locoman_model::{JointKind, Model};
use mujoco_rs::wrappers::{MjData, MjModel};
use std::sync::Arc;

/// Why the simulator refused.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// MuJoCo did not compile the generated MJCF.
    #[error("MuJoCo refused the model: {message}")]
    Compile {
        /// MuJoCo's message.
        message: String,
    },
    /// MuJoCo's DoFs do not line up with the model's (a bug in the MJCF writer).
    #[error("MuJoCo has nq = {mj_nq}, nv = {mj_nv}; the model has nq = {nq}, nv = {nv}")]
    Mismatch {
        /// MuJoCo nq.
        mj_nq: usize,
        /// MuJoCo nv.
        mj_nv: usize,
        /// Model nq.
        nq: usize,
        /// Model nv.
        nv: usize,
    },
    /// A state vector of the wrong length or with NaN/inf.
    #[error("{what} is invalid: {reason}")]
    BadState {
        /// Which vector.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// A locoman model compiled into MuJoCo, with one `MjData`.
pub struct MujocoModel {
    model: Model,
    /// The MJCF that was compiled (for inspection and logs).
    pub mjcf: String,
    data: MjData<Arc<MjModel>>,
}

impl MujocoModel {
    /// Compiles `model` with `options`.
    pub fn new(model: &Model, options: &MjcfOptions) -> Result<Self, SimError> {
        let mjcf = model_to_mjcf(model, options);
        let mj = MjModel::from_xml_string(&mjcf).map_err(|e| SimError::Compile {
            message: e.to_string(),
        })?;
        let (mj_nq, mj_nv) = (mj.ffi().nq as usize, mj.ffi().nv as usize);
        if mj_nq != model.nq || mj_nv != model.nv {
            return Err(SimError::Mismatch {
                mj_nq,
                mj_nv,
                nq: model.nq,
                nv: model.nv,
            });
        }
        let data = MjData::new(Arc::new(mj));
        Ok(Self {
            model: model.clone(),
            mjcf,
            data,
        })
    }

    /// The locoman model it was built from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Sets MuJoCo's state from ours: `q` (quaternion `xyzw`) and `v` (base velocities in the
    /// base frame), then runs `mj_forward`.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        let m = &self.model;
        for (what, x, n) in [("q", q, m.nq), ("v", v, m.nv)] {
            if x.len() != n {
                return Err(SimError::BadState {
                    what,
                    reason: format!("length {} instead of {n}", x.len()),
                });
            }
            if let Some(k) = x.iter().position(|e| !e.is_finite()) {
                return Err(SimError::BadState {
                    what,
                    reason: format!("entry {k} is {}", x[k]),
                });
            }
        }
        let qpos = self.data.qpos_mut();
        qpos.copy_from_slice(q);
        for j in &m.joints {
            if j.kind == JointKind::FreeFlyer {
                let iq = j.idx_q;
                let (x, y, z, w) = (q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]);
                qpos[iq + 3..iq + 7].copy_from_slice(&[w, x, y, z]);
            }
        }
        let mut qvel = v.to_vec();
        for j in &m.joints {
            if j.kind == JointKind::FreeFlyer {
                let (iq, iv) = (j.idx_q, j.idx_v);
                let r = quat_xyzw_to_matrix(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]);
                let vw = r * Vec3::new(v[iv], v[iv + 1], v[iv + 2]);
                qvel[iv..iv + 3].copy_from_slice(vw.as_slice());
            }
        }
        self.data.qvel_mut().copy_from_slice(&qvel);
        self.data.forward();
        Ok(())
    }

    /// MuJoCo's joint-space mass matrix at the current state, converted to our velocity
    /// convention (`M = T⁻ᵀ M_mj T⁻¹`), row-major `nv × nv`.
    pub fn mass_matrix(&self) -> Vec<f64> {
        let n = self.model.nv;
        let mut m_mj = vec![0.0; n * n];
        self.data.full_m(&mut m_mj).expect("buffer sized nv²");
        let t_inv = self.t_inverse();
        // M = T⁻ᵀ M_mj T⁻¹ with T⁻¹ = diag(R, I): only the free-flyer linear rows/columns change.
        let mut out = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                let mut s = 0.0;
                for a in 0..n {
                    let tar = t_inv[a * n + r];
                    if tar == 0.0 {
                        continue;
                    }
                    for b in 0..n {
                        let tbc = t_inv[b * n + c];
                        if tbc != 0.0 {
                            s += tar * m_mj[a * n + b] * tbc;
                        }
                    }
                }
                out[r * n + c] = s;
            }
        }
        out
    }

    /// MuJoCo's bias forces (`qfrc_bias`: Coriolis, centrifugal, gravity) converted to ours:
    /// `h = T⁻ᵀ h_mj − M Ṫ v_mj`.
    pub fn bias_forces(&self) -> Vec<f64> {
        let n = self.model.nv;
        let h_mj = self.data.qfrc_bias().to_vec();
        let t_inv = self.t_inverse();
        let mut h = vec![0.0; n];
        for (r, hr) in h.iter_mut().enumerate() {
            *hr = (0..n).map(|a| t_inv[a * n + r] * h_mj[a]).sum();
        }
        // Subtract M (Ṫ v_mj): linear part −ω_b × v_b for each free flyer.
        let m = self.mass_matrix();
        let q = self.data.qpos();
        let v = self.data.qvel();
        let mut tdot_v = vec![0.0; n];
        for j in &self.model.joints {
            if j.kind == JointKind::FreeFlyer {
                let (iq, iv) = (j.idx_q, j.idx_v);
                let r = quat_xyzw_to_matrix(q[iq + 4], q[iq + 5], q[iq + 6], q[iq + 3]);
                let vb = r.transpose() * Vec3::new(v[iv], v[iv + 1], v[iv + 2]);
                let wb = Vec3::new(v[iv + 3], v[iv + 4], v[iv + 5]);
                let c = -wb.cross(&vb);
                tdot_v[iv..iv + 3].copy_from_slice(c.as_slice());
            }
        }
        for (r, hr) in h.iter_mut().enumerate() {
            *hr -= (0..n).map(|c| m[r * n + c] * tdot_v[c]).sum::<f64>();
        }
        h
    }

    /// `T⁻¹` (row-major): `v_mj = T⁻¹ v_ours`, i.e. `R` on each free flyer's linear block.
    fn t_inverse(&self) -> Vec<f64> {
        let n = self.model.nv;
        let q = self.data.qpos();
        let mut t = vec![0.0; n * n];
        for k in 0..n {
            t[k * n + k] = 1.0;
        }
        for j in &self.model.joints {
            if j.kind == JointKind::FreeFlyer {
                let (iq, iv) = (j.idx_q, j.idx_v);
                let r = quat_xyzw_to_matrix(q[iq + 4], q[iq + 5], q[iq + 6], q[iq + 3]);
                for a in 0..3 {
                    for b in 0..3 {
                        t[(iv + a) * n + iv + b] = r[(a, b)];
                    }
                }
            }
        }
        t
    }
}
