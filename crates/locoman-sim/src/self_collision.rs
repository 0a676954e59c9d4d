//! Which of the robot's own body pairs can touch at all, so that the simulation only tests
//! those (MuJoCo's `<exclude>` for the rest).
//!
//! MuJoCo tests every pair of geoms whose bodies are neither the same nor parent and child,
//! each step, through bounding spheres and then the exact test. Many of LocoMan's pairs can
//! never touch: the trunk and its own thighs, a hip and the far legs, a gripper and the rear
//! hips. Which ones is a property of the geometry and the joint ranges, found here by sampling
//! every joint uniformly over its range (the base in the air, no floor) and keeping the body
//! pairs that penetrate in some sample: a superset of what any motion within the limits does.
//! The jaw fingers' slide joints, which are the simulator's own, are sampled over their ranges
//! too, so a finger pair is excluded only when no opening makes it touch either. The list for
//! the built-in LocoMan is stored in
//! `assets/locoman/self_collision_exclusions.toml` (written by `cargo run --release -p
//! locoman-sim --example self_collision_exclusions`); `tests/self_collision.rs` samples again
//! with another seed and checks that no excluded pair touches.

use crate::collision::CollisionQuery;
use crate::mujoco::{MjtObj, SimError};
use locoman_model::{JointKind, Model};
use rand::{RngExt, SeedableRng};
use std::collections::BTreeSet;

/// A pair of MuJoCo body names, in MuJoCo's body order.
pub type BodyPair = (String, String);

/// Samples `samples` configurations (seeded), every actuated joint and jaw finger uniform in
/// its range, and returns the robot's body pairs that MuJoCo tests (both carry geoms, neither
/// is welded to the other's parent) and that never penetrated.
pub fn never_touching_pairs(
    model: &Model,
    samples: usize,
    seed: u64,
) -> Result<Vec<BodyPair>, SimError> {
    let mut query = CollisionQuery::new(model, false)?;
    let touched = touching_pairs(&mut query, model, samples, seed)?;
    let mj = query.mujoco();
    let (parents, weld) = (mj.mj.body_parentid(), mj.mj.body_weldid());
    // MuJoCo's own filter: bodies welded together, or welded to each other's parent.
    let welded_parent = |a: usize| weld[parents[weld[a] as usize] as usize];
    let geom_body = mj.mj.geom_bodyid();
    let with_geoms: BTreeSet<usize> = geom_body
        .iter()
        .map(|&b| b as usize)
        .filter(|&b| b != 0)
        .collect();
    let name = |b: usize| {
        mj.mj
            .id_to_name(MjtObj::mjOBJ_BODY, b)
            .unwrap_or("")
            .to_string()
    };
    let mut never = Vec::new();
    for &a in &with_geoms {
        for &b in with_geoms.range(a + 1..) {
            let related =
                weld[a] == weld[b] || welded_parent(a) == weld[b] || welded_parent(b) == weld[a];
            if related || touched.contains(&(a, b)) {
                continue;
            }
            never.push((name(a), name(b)));
        }
    }
    Ok(never)
}

/// The body pairs (MuJoCo ids, smaller first) that penetrate in some of `samples` seeded
/// configurations (the model's actuated joints and the simulator's jaw fingers, each uniform
/// over its range).
pub fn touching_pairs(
    query: &mut CollisionQuery,
    model: &Model,
    samples: usize,
    seed: u64,
) -> Result<BTreeSet<(usize, usize)>, SimError> {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut q = model.neutral_configuration();
    if model
        .joints
        .first()
        .is_some_and(|j| j.kind == JointKind::FreeFlyer)
    {
        q[2] = 2.0;
    }
    // The jaw fingers: MuJoCo's slide joints that the model does not have.
    let mj = &query.mujoco().mj;
    let fingers: Vec<(usize, f64, f64)> = (0..mj.njnt() as usize)
        .filter(|&j| {
            mj.id_to_name(MjtObj::mjOBJ_JOINT, j)
                .is_some_and(|n| n.contains("_jaw"))
        })
        .map(|j| {
            let [lo, hi] = mj.jnt_range()[j];
            (mj.jnt_qposadr()[j] as usize, lo, hi)
        })
        .collect();
    let mut openings: Vec<(usize, f64)> = fingers.iter().map(|f| (f.0, f.1)).collect();
    let mut touched = BTreeSet::new();
    for _ in 0..samples {
        for j in model.actuated_joints() {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            if lo.is_finite() && hi.is_finite() && lo < hi {
                q[j.idx_q] = rng.random_range(lo..hi);
            }
        }
        for (o, &(_, lo, hi)) in openings.iter_mut().zip(&fingers) {
            o.1 = rng.random_range(lo..=hi);
        }
        query.set_configuration_with(&q, &openings)?;
        touched.extend(query.penetrating_body_pairs());
    }
    Ok(touched)
}

/// The stored exclusions for `model`: LocoMan's list when the model is the built-in LocoMan (by
/// name, floating base, with every listed body present), none otherwise (a welded base has no
/// `base` body, and its ranges differ).
pub fn builtin_exclusions(model: &Model) -> Vec<BodyPair> {
    if model.name != "locoman" || model.base != locoman_model::BaseKind::Floating {
        return Vec::new();
    }
    let text = include_str!("../../../assets/locoman/self_collision_exclusions.toml");
    let Ok(file) = toml::from_str::<ExclusionFile>(text) else {
        return Vec::new();
    };
    // A jaw finger's body is the simulator's own, below its gripper's frame.
    let frame = |name: &str| model.frames.iter().any(|f| f.name == name);
    let has = |name: &str| frame(name) || crate::mjcf::jaw_finger_gripper(name).is_some_and(frame);
    if file.exclude.iter().all(|[a, b]| has(a) && has(b)) {
        file.exclude.into_iter().map(|[a, b]| (a, b)).collect()
    } else {
        Vec::new()
    }
}

/// `assets/locoman/self_collision_exclusions.toml`.
#[derive(Debug, serde::Deserialize, serde::Serialize)]
pub struct ExclusionFile {
    /// How the list was made.
    pub about: String,
    /// Body pairs that never touch.
    pub exclude: Vec<[String; 2]>,
}
