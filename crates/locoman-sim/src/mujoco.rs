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
//! MuJoCo may hold more DoFs than the model (gripper jaws, scene objects); robot joints are
//! found by name.

use crate::mjcf::{model_to_mjcf, MjcfOptions};
use locoman_model::spatial::{quat_xyzw_to_matrix, Mat3, Vec3};
use locoman_model::{JointKind, Model};
/// MuJoCo object kinds (for `name_to_id` on the compiled model).
pub use mujoco_rs::wrappers::mj_model::MjtObjBase as MjtObj;
use mujoco_rs::wrappers::mj_model::{
    MjtDisableBit, MjtEnableBit, MjtIntegrator, MjtObjBase, MjtStage,
};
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
    /// A model joint is missing from MuJoCo's model (a bug in the MJCF writer).
    #[error("joint `{joint}` is not in the MuJoCo model")]
    MissingJoint {
        /// The joint.
        joint: String,
    },
    /// A state vector of the wrong length or with NaN/inf.
    #[error("{what} is invalid: {reason}")]
    BadState {
        /// Which vector.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A configuration or scene value is impossible.
    #[error("invalid configuration: {reason}")]
    Config {
        /// What is wrong, naming the key.
        reason: String,
    },
}

/// The shape of a scene geom (not the robot's), MuJoCo conventions: half sizes, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SceneShape {
    /// Box with half side lengths.
    Box([f64; 3]),
    /// Sphere of this radius.
    Sphere(f64),
    /// Cylinder (or capsule) along its z axis: radius and half length.
    Cylinder(f64, f64),
}

/// A geom of the scene (obstacle, object, cabinet part), for drawing a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneGeom {
    /// MuJoCo's geom id (for [`MujocoModel::geom_pose`]).
    pub id: usize,
    /// Its shape.
    pub shape: SceneShape,
}

/// Where a model joint lives in MuJoCo's `qpos` and `qvel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointAddress {
    /// First index in `qpos`.
    pub qpos: usize,
    /// First index in `qvel`.
    pub dof: usize,
}

/// Bodies with at least this many geoms keep MuJoCo's midphase (see [`MujocoModel::from_mjcf`]).
const MIDPHASE_FROM_GEOMS: i32 = 4;

/// A locoman model compiled into MuJoCo, with one `MjData`.
pub struct MujocoModel {
    model: Model,
    /// The MJCF that was compiled (for inspection and logs).
    pub mjcf: String,
    /// MuJoCo's data (state, contacts, sensors).
    pub data: MjData<Arc<MjModel>>,
    /// MuJoCo's model.
    pub mj: Arc<MjModel>,
    addresses: Vec<JointAddress>,
}

impl MujocoModel {
    /// Compiles `model` with `options`.
    pub fn new(model: &Model, options: &MjcfOptions) -> Result<Self, SimError> {
        let mjcf = model_to_mjcf(model, options);
        Self::from_mjcf(model, mjcf)
    }

    /// Compiles given MJCF text that contains `model`'s bodies and joints by name. Where they
    /// cannot change the result, MuJoCo's constraint islands (one kinematic tree) and midphase
    /// (no body with many geoms, no flex) are switched off; `tests/physics_shortcuts.rs` checks
    /// that runs stay the same, bit for bit.
    pub fn from_mjcf(model: &Model, mjcf: String) -> Result<Self, SimError> {
        let mut mj = MjModel::from_xml_string(&mjcf).map_err(|e| SimError::Compile {
            message: e.to_string(),
        })?;
        // MuJoCo's constraint islands split the solve per kinematic tree that constraints
        // couple. With one tree under the world (the robot alone, in a scene of static geoms)
        // there is at most one island, so discovering it each step is pure cost (about 6 % of
        // a step here) and the solve is the same, bit for bit (`tests/physics_shortcuts.rs`).
        if mj.ntree() <= 1 {
            mj.opt_mut().disableflags |= MjtDisableBit::mjDSBL_ISLAND as i32;
        }
        // MuJoCo's midphase tests a pair of bodies through bounding-volume trees of their
        // geoms. The robot's bodies carry one to three geoms (a calf: its box, the foot, the arm
        // mount), where testing every geom pair through bounding spheres is cheaper (12 % of a
        // step here) and finds the same contacts in the same order. Kept where a body holds
        // more geoms (a scene's furniture) or a flex (cloth) is simulated.
        let few_geoms = mj.body_geomnum().iter().all(|&n| n < MIDPHASE_FROM_GEOMS);
        if few_geoms && mj.nflex() == 0 {
            mj.opt_mut().disableflags |= MjtDisableBit::mjDSBL_MIDPHASE as i32;
        }
        let mj = Arc::new(mj);
        let mut addresses = Vec::with_capacity(model.joints.len());
        for j in &model.joints {
            let id = mj
                .name_to_id(MjtObjBase::mjOBJ_JOINT, &j.name)
                .ok_or_else(|| SimError::MissingJoint {
                    joint: j.name.clone(),
                })?;
            addresses.push(JointAddress {
                qpos: mj.jnt_qposadr()[id] as usize,
                dof: mj.jnt_dofadr()[id] as usize,
            });
        }
        let data = MjData::new(mj.clone());
        Ok(Self {
            model: model.clone(),
            mjcf,
            data,
            mj,
            addresses,
        })
    }

    /// The locoman model it was built from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// One `mj_step` that leaves `sensordata` as it was: the same checks, forward dynamics and
    /// integrator as `mj_step`, with the sensor stages skipped (for the accelerometer and touch
    /// sensors that is a second pass of the recursive Newton–Euler and a walk over the
    /// contacts, about 8 % of a step). Sensors feed nothing back into the physics, so the
    /// state is the same, bit for bit, as after `mj_step`; use it for the physics steps whose
    /// readings nobody reads. RK4 and the other integrators take a plain `mj_step`.
    pub fn step_without_sensors(&mut self) {
        let opt = self.mj.opt();
        let fwdinv = opt.enableflags & MjtEnableBit::mjENBL_FWDINV as i32 != 0;
        let integrator = opt.integrator;
        let euler = integrator == MjtIntegrator::mjINT_EULER as i32;
        let implicit = integrator == MjtIntegrator::mjINT_IMPLICIT as i32
            || integrator == MjtIntegrator::mjINT_IMPLICITFAST as i32;
        if fwdinv || !(euler || implicit) {
            self.data.step();
            return;
        }
        self.data.check_pos();
        self.data.check_vel();
        self.data.forward_skip(MjtStage::mjSTAGE_NONE, true);
        self.data.check_acc();
        if euler {
            self.data.euler();
        } else {
            self.data.implicit();
        }
    }

    /// Where each model joint (in model order) lives in MuJoCo's vectors.
    pub fn addresses(&self) -> &[JointAddress] {
        &self.addresses
    }

    /// Writes our `q` (quaternion `xyzw`) and `v` (base velocities in the base frame) into
    /// MuJoCo's `qpos`/`qvel`, leaving other DoFs (jaws, objects) alone. Does not run MuJoCo.
    pub fn write_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), SimError> {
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
        for (j, a) in m.joints.iter().zip(&self.addresses) {
            let (iq, iv) = (j.idx_q, j.idx_v);
            if j.kind == JointKind::FreeFlyer {
                let (x, y, z, w) = (q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]);
                let r = quat_xyzw_to_matrix(x, y, z, w);
                let vw = r * Vec3::new(v[iv], v[iv + 1], v[iv + 2]);
                let qpos = self.data.qpos_mut();
                qpos[a.qpos..a.qpos + 3].copy_from_slice(&q[iq..iq + 3]);
                qpos[a.qpos + 3..a.qpos + 7].copy_from_slice(&[w, x, y, z]);
                let qvel = self.data.qvel_mut();
                qvel[a.dof..a.dof + 3].copy_from_slice(vw.as_slice());
                qvel[a.dof + 3..a.dof + 6].copy_from_slice(&v[iv + 3..iv + 6]);
            } else {
                self.data.qpos_mut()[a.qpos] = q[iq];
                self.data.qvel_mut()[a.dof] = v[iv];
            }
        }
        Ok(())
    }

    /// Sets the state (see [`Self::write_state`]) and runs `mj_forward`.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        self.write_state(q, v)?;
        self.data.forward();
        Ok(())
    }

    /// Reads MuJoCo's state back in our conventions into `q` and `v`.
    pub fn read_state(&self, q: &mut [f64], v: &mut [f64]) {
        let (qpos, qvel) = (self.data.qpos(), self.data.qvel());
        for (j, a) in self.model.joints.iter().zip(&self.addresses) {
            let (iq, iv) = (j.idx_q, j.idx_v);
            if j.kind == JointKind::FreeFlyer {
                let (w, x, y, z) = (
                    qpos[a.qpos + 3],
                    qpos[a.qpos + 4],
                    qpos[a.qpos + 5],
                    qpos[a.qpos + 6],
                );
                q[iq..iq + 3].copy_from_slice(&qpos[a.qpos..a.qpos + 3]);
                q[iq + 3..iq + 7].copy_from_slice(&[x, y, z, w]);
                let r = quat_xyzw_to_matrix(x, y, z, w);
                let vb = r.transpose() * Vec3::new(qvel[a.dof], qvel[a.dof + 1], qvel[a.dof + 2]);
                v[iv..iv + 3].copy_from_slice(vb.as_slice());
                v[iv + 3..iv + 6].copy_from_slice(&qvel[a.dof + 3..a.dof + 6]);
            } else {
                q[iq] = qpos[a.qpos];
                v[iv] = qvel[a.dof];
            }
        }
    }

    /// Rotation world←base of each free flyer (model joint order), from MuJoCo's state.
    fn free_flyer_rotations(&self) -> Vec<(usize, Mat3)> {
        let qpos = self.data.qpos();
        self.model
            .joints
            .iter()
            .zip(&self.addresses)
            .filter(|(j, _)| j.kind == JointKind::FreeFlyer)
            .map(|(j, a)| {
                let p = a.qpos;
                (
                    j.idx_v,
                    quat_xyzw_to_matrix(qpos[p + 4], qpos[p + 5], qpos[p + 6], qpos[p + 3]),
                )
            })
            .collect()
    }

    /// MuJoCo DoF index of each of our velocity indices.
    fn dof_map(&self) -> Vec<usize> {
        let mut map = vec![0; self.model.nv];
        for (j, a) in self.model.joints.iter().zip(&self.addresses) {
            for k in 0..j.kind.nv() {
                map[j.idx_v + k] = a.dof + k;
            }
        }
        map
    }

    /// MuJoCo's joint-space mass matrix restricted to the robot's DoFs, converted to our
    /// velocity convention (`M = T⁻ᵀ M_mj T⁻¹`), row-major `nv × nv`. Needs `mj_forward` (or
    /// [`Self::set_state`]) first.
    pub fn mass_matrix(&self) -> Vec<f64> {
        let n = self.model.nv;
        let nmj = self.mj.ffi().nv as usize;
        let mut full = vec![0.0; nmj * nmj];
        self.data.full_m(&mut full).expect("buffer sized nv²");
        let map = self.dof_map();
        let mut m: Vec<f64> = (0..n * n)
            .map(|k| full[map[k / n] * nmj + map[k % n]])
            .collect();
        // T⁻¹ = diag(R, I): rows and columns of each free flyer's linear block get R.
        for (iv, r) in self.free_flyer_rotations() {
            for c in 0..n {
                let col = Vec3::new(m[iv * n + c], m[(iv + 1) * n + c], m[(iv + 2) * n + c]);
                let rc = r.transpose() * col;
                for a in 0..3 {
                    m[(iv + a) * n + c] = rc[a];
                }
            }
            for row in 0..n {
                let rw = Vec3::new(m[row * n + iv], m[row * n + iv + 1], m[row * n + iv + 2]);
                let rr = r.transpose() * rw;
                for a in 0..3 {
                    m[row * n + iv + a] = rr[a];
                }
            }
        }
        m
    }

    /// MuJoCo's bias forces (`qfrc_bias`: Coriolis, centrifugal, gravity) on the robot's DoFs,
    /// converted to ours: `h = T⁻ᵀ h_mj − M Ṫ v_mj`.
    pub fn bias_forces(&self) -> Vec<f64> {
        let n = self.model.nv;
        let map = self.dof_map();
        let bias = self.data.qfrc_bias();
        let mut h: Vec<f64> = map.iter().map(|&d| bias[d]).collect();
        let mut tdot_v = vec![0.0; n];
        let qvel = self.data.qvel();
        for (iv, r) in self.free_flyer_rotations() {
            let hl = r.transpose() * Vec3::new(h[iv], h[iv + 1], h[iv + 2]);
            h[iv..iv + 3].copy_from_slice(hl.as_slice());
            let d = map[iv];
            let vb = r.transpose() * Vec3::new(qvel[d], qvel[d + 1], qvel[d + 2]);
            let wb = Vec3::new(qvel[d + 3], qvel[d + 4], qvel[d + 5]);
            tdot_v[iv..iv + 3].copy_from_slice((-wb.cross(&vb)).as_slice());
        }
        let m = self.mass_matrix();
        for (r, hr) in h.iter_mut().enumerate() {
            *hr -= (0..n).map(|c| m[r * n + c] * tdot_v[c]).sum::<f64>();
        }
        h
    }

    /// World pose of a MuJoCo body by name: position (m) and rotation matrix, from the last
    /// `mj_forward`/`mj_step`.
    pub fn body_pose(&self, body: &str) -> Option<(Vec3, Mat3)> {
        let id = self.mj.name_to_id(MjtObjBase::mjOBJ_BODY, body)?;
        let p = self.data.xpos()[id];
        let m = self.data.xmat()[id];
        Some((
            Vec3::new(p[0], p[1], p[2]),
            Mat3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]),
        ))
    }

    /// The world positions of the vertices of the flex (a scene cloth) `name`, m; `None` when
    /// there is no such flex.
    pub fn flex_vertices(&self, name: &str) -> Option<&[[f64; 3]]> {
        let id = self.mj.name_to_id(MjtObjBase::mjOBJ_FLEX, name)?;
        let start = usize::try_from(self.mj.flex_vertadr()[id]).ok()?;
        let count = usize::try_from(self.mj.flex_vertnum()[id]).ok()?;
        self.data.flexvert_xpos().get(start..start + count)
    }

    /// The scene's geoms: every box, sphere, cylinder or capsule not on the robot's tree (the
    /// floor plane is left out).
    pub fn scene_geoms(&self) -> Vec<SceneGeom> {
        use mujoco_rs::wrappers::mj_model::MjtGeomBase as G;
        let robot_root = self
            .addresses
            .first()
            .and_then(|_| {
                let joint = self
                    .mj
                    .name_to_id(MjtObjBase::mjOBJ_JOINT, &self.model.joints[0].name)?;
                let body = self.mj.jnt_bodyid()[joint] as usize;
                Some(self.mj.body_rootid()[body])
            })
            .unwrap_or(-1);
        let (types, sizes, bodies, roots) = (
            self.mj.geom_type(),
            self.mj.geom_size(),
            self.mj.geom_bodyid(),
            self.mj.body_rootid(),
        );
        (0..types.len())
            .filter(|&g| roots[bodies[g] as usize] != robot_root)
            .filter_map(|g| {
                let z = sizes[g];
                let shape = match types[g] {
                    G::mjGEOM_BOX => SceneShape::Box(z),
                    G::mjGEOM_SPHERE => SceneShape::Sphere(z[0]),
                    G::mjGEOM_CYLINDER | G::mjGEOM_CAPSULE => SceneShape::Cylinder(z[0], z[1]),
                    _ => return None,
                };
                Some(SceneGeom { id: g, shape })
            })
            .collect()
    }

    /// World pose of geom `id` after `mj_forward`/`mj_step`: position (m) and rotation.
    pub fn geom_pose(&self, id: usize) -> (Vec3, Mat3) {
        let p = self.data.geom_xpos()[id];
        let m = self.data.geom_xmat()[id];
        (
            Vec3::new(p[0], p[1], p[2]),
            Mat3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]),
        )
    }

    /// The poses of geoms `ids` (world, m), into `out` (cleared first; no allocation once it
    /// holds them all).
    pub fn geom_poses_into(
        &self,
        ids: impl IntoIterator<Item = usize>,
        out: &mut Vec<(Vec3, Mat3)>,
    ) {
        out.clear();
        out.extend(ids.into_iter().map(|id| self.geom_pose(id)));
    }

    /// Where a MuJoCo joint (robot, jaw or scene object) lives in `qpos` and `qvel`.
    pub fn joint_address(&self, joint: &str) -> Result<JointAddress, SimError> {
        let id = self
            .mj
            .name_to_id(MjtObjBase::mjOBJ_JOINT, joint)
            .ok_or_else(|| SimError::MissingJoint {
                joint: joint.to_string(),
            })?;
        Ok(JointAddress {
            qpos: self.mj.jnt_qposadr()[id] as usize,
            dof: self.mj.jnt_dofadr()[id] as usize,
        })
    }

    /// Places a free body (scene object) by the name of its free joint: position (m) and
    /// quaternion `(x, y, z, w)`, at rest. Does not run MuJoCo.
    pub fn set_free_body_pose(
        &mut self,
        joint: &str,
        pos: [f64; 3],
        quat_xyzw: [f64; 4],
    ) -> Result<(), SimError> {
        let JointAddress { qpos: qa, dof: da } = self.joint_address(joint)?;
        let [x, y, z, w] = quat_xyzw;
        let qpos = self.data.qpos_mut();
        qpos[qa..qa + 3].copy_from_slice(&pos);
        qpos[qa + 3..qa + 7].copy_from_slice(&[w, x, y, z]);
        self.data.qvel_mut()[da..da + 6].fill(0.0);
        Ok(())
    }

    /// Sets the position of a 1-DoF MuJoCo joint by name (e.g. a jaw), at rest.
    pub fn set_joint_position(&mut self, joint: &str, value: f64) -> Result<(), SimError> {
        let JointAddress { qpos: qa, dof: da } = self.joint_address(joint)?;
        self.data.qpos_mut()[qa] = value;
        self.data.qvel_mut()[da] = 0.0;
        Ok(())
    }

    /// Applies a constant external force (N) and torque (N·m), world frame, at the centre of
    /// mass of a MuJoCo body until changed (zeros to stop). For disturbance tests.
    pub fn set_external_wrench(
        &mut self,
        body: &str,
        force_w: Vec3,
        torque_w: Vec3,
    ) -> Result<(), SimError> {
        let id = self
            .mj
            .name_to_id(MjtObjBase::mjOBJ_BODY, body)
            .ok_or_else(|| SimError::MissingJoint {
                joint: format!("body {body}"),
            })?;
        self.data.xfrc_applied_mut()[id] = [
            force_w.x, force_w.y, force_w.z, torque_w.x, torque_w.y, torque_w.z,
        ];
        Ok(())
    }
}
