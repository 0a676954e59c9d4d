//! Which of the robot's own body pairs can touch at all, so that the simulation only tests
//! those (MuJoCo's `<exclude>` for the rest).
//!
//! MuJoCo tests every pair of geoms whose bodies are neither the same nor parent and child,
//! each step, through bounding spheres and then the exact test. Many of LocoMan's pairs can
//! never touch: the trunk and its own thighs, a hip and the far legs, a gripper and the rear
//! hips. Which ones is a property of the geometry and the joint ranges, found here by sampling
//! every joint uniformly over its range (the base in the air, no floor) and keeping the body
//! pairs that penetrate in some sample: a superset of what any motion within the limits does.
//! Pairs with a jaw finger are always kept (the fingers' slide joints are the simulator's own and
//! are not sampled). The list for the built-in LocoMan is stored in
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

fn is_jaw(name: &str) -> bool {
    name.contains("_jaw")
}

/// Samples `samples` configurations (seeded), every actuated joint uniform in its range, and
/// returns the robot's body pairs that can be tested by MuJoCo (both carry geoms, neither is
/// the other's parent, no jaw finger) and never penetrated.
pub fn never_touching_pairs(
    model: &Model,
    samples: usize,
    seed: u64,
) -> Result<Vec<BodyPair>, SimError> {
    let mut query = CollisionQuery::new(model, false)?;
    let touched = touching_pairs(&mut query, model, samples, seed)?;
    let mj = query.mujoco();
    let parents = mj.mj.body_parentid();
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
            let related = parents[a] as usize == b || parents[b] as usize == a;
            let (na, nb) = (name(a), name(b));
            if related || is_jaw(&na) || is_jaw(&nb) || touched.contains(&(a, b)) {
                continue;
            }
            never.push((na, nb));
        }
    }
    Ok(never)
}

/// The body pairs (MuJoCo ids, smaller first) that penetrate in some of `samples` seeded
/// configurations.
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
    let mut touched = BTreeSet::new();
    for _ in 0..samples {
        for j in model.actuated_joints() {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            if lo.is_finite() && hi.is_finite() && lo < hi {
                q[j.idx_q] = rng.random_range(lo..hi);
            }
        }
        query.set_configuration(&q)?;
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
    let has = |name: &str| model.frames.iter().any(|f| f.name == name);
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
