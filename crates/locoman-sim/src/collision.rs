//! Static collision queries: does a part of the robot touch anything (the rest of the robot, the
//! floor) in a given configuration? Used to reject self-colliding samples in workspace analysis.
//!
//! The query runs MuJoCo's own collision pipeline (`mj_kinematics` + `mj_collision`) on the same
//! geoms the simulation uses, so "collision-free" means the same thing in the workspace table as
//! in a simulated run: non-adjacent bodies collide (MuJoCo's default parent–child exclusion, plus
//! the hip–thigh exclusions of [`crate::mjcf`]), contacts count when the geoms' distance is below
//! zero (no margin).

use crate::mjcf::MjcfOptions;
use crate::mujoco::{MjtObj, MujocoModel, SimError};
use locoman_model::spatial::Vec3;
use locoman_model::Model;

/// A compiled robot (with or without a floor) for collision-only queries on configurations.
pub struct CollisionQuery {
    sim: MujocoModel,
    zero_v: Vec<f64>,
}

impl CollisionQuery {
    /// Compiles `model` with its collision shapes, jaws and (if `floor`) the ground plane at
    /// z = 0; no actuators or sensors.
    pub fn new(model: &Model, floor: bool) -> Result<Self, SimError> {
        let options = MjcfOptions {
            floor_friction: floor.then_some(0.8),
            actuators: false,
            sensors: false,
            ..MjcfOptions::default()
        };
        Ok(Self {
            sim: MujocoModel::new(model, &options)?,
            zero_v: vec![0.0; model.nv],
        })
    }

    /// MuJoCo's id of the body named `name` (a URDF link that carries a joint, or a kept frame).
    pub fn body(&self, name: &str) -> Result<usize, SimError> {
        self.sim
            .mj
            .name_to_id(MjtObj::mjOBJ_BODY, name)
            .ok_or_else(|| SimError::Config {
                reason: format!("no body `{name}` in the collision model"),
            })
    }

    /// MuJoCo's id of the body that joint `joint` of the model moves (a limb's root, say).
    pub fn joint_body(&self, joint: locoman_model::JointIndex) -> Result<usize, SimError> {
        self.body(&crate::mjcf::body_name(self.sim.model(), joint))
    }

    /// A mask over MuJoCo's bodies: true for `root` and every body below it (a limb, say).
    pub fn subtree_mask(&self, root: usize) -> Vec<bool> {
        let parents = self.sim.mj.body_parentid();
        let mut mask = vec![false; parents.len()];
        // MuJoCo orders bodies so that parents come before children.
        for b in 0..parents.len() {
            mask[b] = b == root || (b > 0 && mask[parents[b] as usize]);
        }
        mask
    }

    /// Poses the robot at `q` (our convention, see [`MujocoModel::write_state`]) and runs
    /// kinematics and collision detection, nothing else.
    pub fn set_configuration(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.set_configuration_with(q, &[])
    }

    /// As [`Self::set_configuration`], and sets MuJoCo's own joints that the model does not
    /// have (the jaw fingers' slides): `(qpos address, value)` pairs.
    pub fn set_configuration_with(
        &mut self,
        q: &[f64],
        sim_only: &[(usize, f64)],
    ) -> Result<(), SimError> {
        self.sim.write_state(q, &self.zero_v)?;
        let qpos = self.sim.data.qpos_mut();
        for &(adr, value) in sim_only {
            qpos[adr] = value;
        }
        self.sim.data.kinematics();
        self.sim.data.collision();
        Ok(())
    }

    /// True when any contact found by the last [`Self::set_configuration`] involves a geom of a
    /// body in `mask`: against another body of the robot, the floor, or another body in `mask`.
    pub fn touches(&self, mask: &[bool]) -> bool {
        let geom_body = self.sim.mj.geom_bodyid();
        self.sim.data.contact().iter().any(|c| {
            c.geom.iter().any(|&g| {
                usize::try_from(g)
                    .ok()
                    .and_then(|g| geom_body.get(g))
                    .is_some_and(|&b| mask.get(b as usize).copied().unwrap_or(false))
            })
        })
    }

    /// The body pairs (MuJoCo ids, smaller first) of the contacts of the last
    /// [`Self::set_configuration`] that penetrate (distance below zero).
    pub fn penetrating_body_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let geom_body = self.sim.mj.geom_bodyid();
        self.sim
            .data
            .contact()
            .iter()
            .filter(|c| c.dist < 0.0)
            .filter_map(move |c| {
                let body = |g: i32| {
                    usize::try_from(g)
                        .ok()
                        .and_then(|g| geom_body.get(g))
                        .map(|&b| b as usize)
                };
                let (a, b) = (body(c.geom[0])?, body(c.geom[1])?);
                Some((a.min(b), a.max(b)))
            })
    }

    /// The compiled model (names, parents).
    pub fn mujoco(&self) -> &MujocoModel {
        &self.sim
    }

    /// Number of contacts found by the last [`Self::set_configuration`].
    pub fn contact_count(&self) -> usize {
        self.sim.data.contact().len()
    }

    /// World position, m, of a point fixed in body `body` at `offset_b` (body frame), after the
    /// last [`Self::set_configuration`].
    pub fn point_w(&self, body: usize, offset_b: Vec3) -> Vec3 {
        let p = self.sim.data.xpos()[body];
        let m = self.sim.data.xmat()[body];
        Vec3::new(
            p[0] + m[0] * offset_b.x + m[1] * offset_b.y + m[2] * offset_b.z,
            p[1] + m[3] * offset_b.x + m[4] * offset_b.y + m[5] * offset_b.z,
            p[2] + m[6] * offset_b.x + m[7] * offset_b.y + m[8] * offset_b.z,
        )
    }
}
