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
                .and_then(crate::mjcf::jaw_finger_gripper)
                .is_some()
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

/// The lowest collision bit given to the robot's classes: bits below it stay the scene's
/// (the floor and objects use bit 0, the cabinet's parts bits 1 and 2).
pub const FIRST_CLASS_BIT: u32 = 8;

/// Contact classes that tell MuJoCo which of the robot's body pairs to test, as bitmasks
/// instead of `<exclude>` entries.
///
/// Why: MuJoCo 3.17 checks every candidate body pair of its broadphase against the exclusion
/// list by a linear scan from the start, so 86 exclusions cost more than the contact tests
/// they save (a step was 5 % faster with none at all), while a bitmask is one `and` per pair.
///
/// `n` bodies; `related(a, b)`: pairs MuJoCo never tests anyway (a body and its parent);
/// `excluded(a, b)`: pairs that must not be tested. Returns each body's class bits `S_a`
/// (bits from [`FIRST_CLASS_BIT`] up) such that `S_a & S_b ≠ 0` exactly for the pairs that are
/// neither excluded nor related (those may go either way): an edge clique cover of the allowed
/// pairs, grown greedily from seeded random orders, the smallest of 64 tries kept. `None` when
/// it needs more bits than there are (the caller then writes `<exclude>` entries).
pub fn contact_classes(
    n: usize,
    related: impl Fn(usize, usize) -> bool,
    excluded: impl Fn(usize, usize) -> bool,
) -> Option<Vec<u32>> {
    // Bits FIRST_CLASS_BIT..=30: MuJoCo reads contype and conaffinity as signed ints.
    let bits = (31 - FIRST_CLASS_BIT) as usize;
    let allowed = |a: usize, b: usize| !related(a, b) && !excluded(a, b);
    let compatible = |a: usize, b: usize| a == b || !excluded(a, b);
    let edges: Vec<(usize, usize)> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .filter(|&(a, b)| allowed(a, b))
        .collect();
    let mut best: Option<Vec<Vec<usize>>> = None;
    for seed in 0..64u64 {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut uncovered: BTreeSet<(usize, usize)> = edges.iter().copied().collect();
        let mut cliques: Vec<Vec<usize>> = Vec::new();
        while let Some(&first) = uncovered
            .iter()
            .nth(rng.random_range(0..uncovered.len().max(1)))
        {
            let mut clique = vec![first.0, first.1];
            let mut order: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
            // Grow by the body that covers most uncovered pairs and clashes with none.
            loop {
                let gain = |v: usize| {
                    clique
                        .iter()
                        .filter(|&&u| uncovered.contains(&(u.min(v), u.max(v))))
                        .count()
                };
                let next = order
                    .iter()
                    .copied()
                    .filter(|v| !clique.contains(v))
                    .filter(|&v| clique.iter().all(|&u| compatible(u, v)))
                    .map(|v| (gain(v), v))
                    .filter(|&(g, _)| g > 0)
                    .max_by_key(|&(g, _)| g);
                match next {
                    Some((_, v)) => clique.push(v),
                    None => break,
                }
            }
            for (i, &a) in clique.iter().enumerate() {
                for &b in &clique[i + 1..] {
                    uncovered.remove(&(a.min(b), a.max(b)));
                }
            }
            cliques.push(clique);
            if best.as_ref().is_some_and(|b| cliques.len() >= b.len()) {
                break;
            }
        }
        if uncovered.is_empty() && best.as_ref().is_none_or(|b| cliques.len() < b.len()) {
            best = Some(cliques);
        }
    }
    let cliques = best?;
    if cliques.len() > bits {
        return None;
    }
    let mut classes = vec![0u32; n];
    for (k, clique) in cliques.iter().enumerate() {
        for &b in clique {
            classes[b] |= 1 << (FIRST_CLASS_BIT as usize + k);
        }
    }
    Some(classes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On random graphs (a random tree of parent–child pairs, a random third of the other pairs
    /// excluded) the classes meet exactly for the allowed pairs.
    #[test]
    fn contact_classes_meet_exactly_on_the_allowed_pairs() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
        for _ in 0..40 {
            let n = rng.random_range(2..16);
            let parent: Vec<usize> = (0..n).map(|b| rng.random_range(0..b.max(1))).collect();
            let related =
                |a: usize, b: usize| (a > 0 && parent[a] == b) || (b > 0 && parent[b] == a);
            let excluded: BTreeSet<(usize, usize)> = (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                .filter(|&(a, b)| !related(a, b) && rng.random_bool(0.3))
                .collect();
            let is_excluded = |a: usize, b: usize| excluded.contains(&(a.min(b), a.max(b)));
            let classes = contact_classes(n, related, is_excluded).unwrap();
            for a in 0..n {
                assert_eq!(classes[a] & ((1 << FIRST_CLASS_BIT) - 1), 0);
                for b in a + 1..n {
                    if !related(a, b) {
                        assert_eq!(classes[a] & classes[b] != 0, !is_excluded(a, b), "{a}–{b}");
                    }
                }
            }
        }
    }

    /// 24 pairs that meet only within themselves need 24 classes: more bits than there are.
    #[test]
    fn too_many_classes_is_none() {
        let n = 48;
        let excluded = |a: usize, b: usize| a / 2 != b / 2;
        assert!(contact_classes(n, |_, _| false, excluded).is_none());
        assert!(contact_classes(46, |_, _| false, excluded).is_some());
    }
}
