//! Workspace analysis (paper §V-B, Fig. 4): how far LocoMan's grippers reach compared with the
//! feet of a plain Go1.
//!
//! # Method
//! The paper samples each joint of a limb uniformly within its limits, drops self-colliding
//! configurations and records the end effector: the gripper centre for LocoMan, the foot for Go1.
//! Here, for one front limb at a time:
//! 1. **Grid.** Every joint of the limb that moves the end effector is sampled on an even grid over
//!    its URDF limits, both ends included, with `n = ⌊samples^(1/k)⌋` values per joint for `k`
//!    joints (`k = 3` for a Go1 leg; `k = 5` for LocoMan: hip, thigh, calf, `joint_1`, `joint_2`;
//!    `joint_3` turns the gripper about its own axis, so it does not move the gripper centre and
//!    stays at 0). The other limbs hold their nominal pose.
//! 2. **Collisions.** A sample is kept only if no geom of the sampled limb touches the robot or
//!    the floor, by MuJoCo's collision pipeline on the simulator's geoms ([`CollisionQuery`]).
//! 3. **End effector.** Gripper centre = the point between the simulated jaws, 16 mm beyond the
//!    `*_eef` frame along its z axis (`JAW_CENTRE_Z`); Go1 end effector = the `*_foot` frame. Both
//!    on the URDF kinematics of `locoman-dynamics`.
//! 4. **Torso.** The grid is repeated from every base pose of [`TorsoFreedom`] (the samples
//!    split evenly between them, see [`poses`]): the torso moved within the commander's stance
//!    limits with the stance feet planted, the seat leaning over its pitch range.
//!
//! Two postures, as in the paper's two manipulation modes:
//! * **single-arm**: the standing robot (legs `(0, 0.9, −1.8)`, base at 0.2835 m, the height at
//!   which the feet carry the weight), one front limb (the right; the left is its mirror);
//! * **bimanual**: upright on the rear legs: the trunk nose-up (vertical for a fixed trunk), the
//!   rear legs at the reference's bimanual hold `(0, 2.35, −2.17)` with the feet on the floor;
//!   both front limbs, each sampled on its own.
//!
//! # Volumes
//! The paper does not say how it turned points into m³. We report two measures:
//! * **hull** (headline): the region covered by the convex hull of each limb's collision-free end
//!   effector positions, unions taken over limbs and postures. A union is measured column by column:
//!   on an `x–y` grid of `grid` metres, each hull cuts every vertical line in one exact z interval,
//!   and the intervals of all hulls are merged. The hull fills in holes between samples but also
//!   the concave parts of a workspace, so it is an upper estimate.
//! * **voxel**: the number of `voxel`-metre cubes that hold at least one sample, times the cube's
//!   volume. It depends on the sampling density and misses what falls between samples: a lower
//!   estimate.
//!
//! Rows: *single-arm* = one front limb standing; *bimanual* = both front limbs upright;
//! *combined* = everything in both postures (both limbs standing, both upright), in the world
//! frame with the rear feet as the common ground.

use locoman_dynamics::algorithm::kinematics::{forward_kinematics, update_frame_placements};
use locoman_dynamics::Data;
use locoman_model::assets::standing_configuration;
use locoman_model::layout::{ArmJoint, LegJoint, RobotLayout, Side};
use locoman_model::spatial::Vec3;
use locoman_model::Model;
use locoman_sim::mjcf::JAW_CENTRE_Z;
use locoman_sim::{CollisionQuery, SimError};
use std::collections::HashSet;
use std::sync::atomic::{AtomicUsize, Ordering};

pub mod poses;
pub use poses::{standing_poses, upright_configuration, upright_poses, TorsoFreedom};

/// Base height of the standing posture, m (the simulator's default start, feet carrying the
/// weight).
pub const STANCE_BASE_HEIGHT: f64 = 0.2835;
/// Rear-leg joint angles `(hip, thigh, calf)` of the upright (bimanual) posture, rad: the
/// reference's bimanual hold (docs/reference-notes.md §9).
pub const UPRIGHT_REAR_LEG_Q: [f64; 3] = [0.0, 2.35, -2.17];

/// The paper's volumes (§V-B), m³: `(Go1, LocoMan)` for single-arm, bimanual, combined.
pub const PAPER_VOLUMES_M3: [(f64, f64); 3] = [(0.34, 0.68), (0.38, 0.83), (0.63, 1.14)];

/// Why the analysis failed.
#[derive(Debug, thiserror::Error)]
pub enum WorkspaceError {
    /// The collision model did not build or refused a configuration.
    #[error("collision model: {0}")]
    Sim(#[from] SimError),
    /// The model lacks the limbs sampled.
    #[error("{0}")]
    Layout(#[from] locoman_model::LayoutError),
    /// The model lacks a joint or frame the analysis needs.
    #[error("the model has no {what} `{name}`")]
    Missing {
        /// "joint" or "frame".
        what: &'static str,
        /// The name looked for.
        name: String,
    },
    /// A setting is out of range.
    #[error("invalid setting {name} = {value}: {reason}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
    /// Too few collision-free samples to span a volume.
    #[error("{limb}: the convex hull of {points} points failed: {reason}")]
    Hull {
        /// Which limb and posture.
        limb: String,
        /// How many points.
        points: usize,
        /// Why.
        reason: String,
    },
}

/// Settings of the analysis.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct WorkspaceConfig {
    /// Grid samples per limb (before collision rejection); each joint gets `⌊samples^(1/k)⌋`
    /// values.
    pub samples: usize,
    /// Column spacing of the union-of-hulls volume, m.
    pub grid_m: f64,
    /// Cube size of the voxel volume, m.
    pub voxel_m: f64,
    /// Worker threads (0: one per available core).
    pub threads: usize,
    /// How far the torso moves while a limb is sampled ([`TorsoFreedom::commander`]: the
    /// commander's ranges; [`TorsoFreedom::fixed`]: a fixed trunk).
    pub torso: TorsoFreedom,
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        Self {
            samples: 2_000_000,
            grid_m: 0.005,
            voxel_m: 0.03,
            threads: 0,
            torso: TorsoFreedom::commander(),
        }
    }
}

impl WorkspaceConfig {
    fn validate(&self) -> Result<(), WorkspaceError> {
        let check = |name, value: f64, ok: bool, reason| {
            if ok {
                Ok(())
            } else {
                Err(WorkspaceError::Setting {
                    name,
                    value,
                    reason,
                })
            }
        };
        self.torso.validate()?;
        check(
            "samples",
            self.samples as f64,
            (64..=50_000_000).contains(&self.samples),
            "between 64 and 50 000 000",
        )?;
        check(
            "grid_m",
            self.grid_m,
            self.grid_m.is_finite() && (0.0005..=0.1).contains(&self.grid_m),
            "between 0.0005 and 0.1 m",
        )?;
        check(
            "voxel_m",
            self.voxel_m,
            self.voxel_m.is_finite() && (0.001..=0.2).contains(&self.voxel_m),
            "between 0.001 and 0.2 m",
        )
    }
}

/// Which posture the robot holds while a limb is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Posture {
    /// Standing on four legs (single-arm manipulation).
    Stance,
    /// Upright on the rear legs (bimanual manipulation).
    Upright,
}

/// One front limb's sampled workspace in one posture.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LimbWorkspace {
    /// Which front limb.
    #[serde(serialize_with = "side_name")]
    pub side: Side,
    /// The posture.
    pub posture: Posture,
    /// Base poses sampled from (1 for a fixed trunk).
    pub base_poses: usize,
    /// Values per sampled joint, per base pose.
    pub per_joint: usize,
    /// Samples tried.
    pub sampled: usize,
    /// Samples dropped for a collision.
    pub rejected: usize,
    /// End-effector positions of the collision-free samples, world frame, m.
    #[serde(skip)]
    pub points_w: Vec<Vec3>,
    /// The convex hull of `points_w`.
    #[serde(skip)]
    pub hull: ConvexHull,
    /// Volume of the hull, m³.
    pub hull_m3: f64,
}

/// A convex polytope as outward face planes `n·p ≤ d`, with its volume and bounding box.
#[derive(Debug, Clone, Default)]
pub struct ConvexHull {
    planes: Vec<(Vec3, f64)>,
    /// Hull vertices, m.
    pub vertices: Vec<Vec3>,
    /// Volume, m³ (divergence theorem over the hull's triangles).
    pub volume_m3: f64,
    /// Lower corner of the bounding box, m.
    pub min: Vec3,
    /// Upper corner of the bounding box, m.
    pub max: Vec3,
}

impl ConvexHull {
    /// The hull of `points` (parry's quickhull; it needs four points not in one plane).
    pub fn of(points: &[Vec3]) -> Result<Self, String> {
        let input: Vec<parry3d_f64::math::Vector3> = points
            .iter()
            .map(|p| parry3d_f64::math::Vector3::new(p.x, p.y, p.z))
            .collect();
        let (vertices, triangles) =
            parry3d_f64::transformation::try_convex_hull(&input).map_err(|e| format!("{e:?}"))?;
        let vertices: Vec<Vec3> = vertices.iter().map(|v| Vec3::new(v.x, v.y, v.z)).collect();
        if triangles.len() < 4 {
            return Err(format!("degenerate hull ({} faces)", triangles.len()));
        }
        let centroid = vertices.iter().sum::<Vec3>() / vertices.len() as f64;
        let mut volume = 0.0;
        let mut planes = Vec::with_capacity(triangles.len());
        for t in &triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let normal = (b - a).cross(&(c - a));
            let norm = normal.norm();
            if norm < 1e-15 {
                continue;
            }
            let mut n = normal / norm;
            if n.dot(&(centroid - a)) > 0.0 {
                n = -n;
            }
            planes.push((n, n.dot(&a)));
            // Signed tetrahedron from the centroid, oriented by the outward normal.
            volume += n.dot(&(a - centroid)) * norm / 6.0;
        }
        let mut min = Vec3::repeat(f64::INFINITY);
        let mut max = Vec3::repeat(f64::NEG_INFINITY);
        for v in &vertices {
            min = min.inf(v);
            max = max.sup(v);
        }
        Ok(Self {
            planes,
            vertices,
            volume_m3: volume,
            min,
            max,
        })
    }

    /// True when `p` is inside the hull (or within `1e-12` m of it).
    pub fn contains(&self, p: &Vec3) -> bool {
        self.planes.iter().all(|(n, d)| n.dot(p) <= d + 1e-12)
    }

    /// The z interval where the vertical line through `(x, y)` crosses the hull.
    fn z_interval(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        if x < self.min.x || x > self.max.x || y < self.min.y || y > self.max.y {
            return None;
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (n, d) in &self.planes {
            let rest = d - n.x * x - n.y * y;
            if n.z.abs() < 1e-12 {
                if rest < 0.0 {
                    return None;
                }
            } else if n.z > 0.0 {
                hi = hi.min(rest / n.z);
            } else {
                lo = lo.max(rest / n.z);
            }
            if lo >= hi {
                return None;
            }
        }
        Some((lo, hi))
    }
}

/// Volume of the union of `hulls`, m³, measured on vertical columns `grid` metres apart (exact
/// along z).
pub fn union_volume(hulls: &[&ConvexHull], grid: f64) -> f64 {
    if hulls.is_empty() {
        return 0.0;
    }
    let min = hulls
        .iter()
        .fold(Vec3::repeat(f64::INFINITY), |m, h| m.inf(&h.min));
    let max = hulls
        .iter()
        .fold(Vec3::repeat(f64::NEG_INFINITY), |m, h| m.sup(&h.max));
    let nx = ((max.x - min.x) / grid).ceil() as usize;
    let ny = ((max.y - min.y) / grid).ceil() as usize;
    let mut intervals: Vec<(f64, f64)> = Vec::with_capacity(hulls.len());
    let mut length = 0.0;
    for i in 0..nx {
        let x = min.x + (i as f64 + 0.5) * grid;
        for j in 0..ny {
            let y = min.y + (j as f64 + 0.5) * grid;
            intervals.clear();
            intervals.extend(hulls.iter().filter_map(|h| h.z_interval(x, y)));
            intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut current: Option<(f64, f64)> = None;
            for &(lo, hi) in &intervals {
                current = match current {
                    Some((a, b)) if lo <= b => Some((a, b.max(hi))),
                    Some((a, b)) => {
                        length += b - a;
                        Some((lo, hi))
                    }
                    None => Some((lo, hi)),
                };
            }
            if let Some((a, b)) = current {
                length += b - a;
            }
        }
    }
    length * grid * grid
}

/// Volume of the cubes of side `voxel` that hold at least one of the points, m³.
pub fn voxel_volume<'a>(clouds: impl IntoIterator<Item = &'a [Vec3]>, voxel: f64) -> f64 {
    let mut cells: HashSet<[i32; 3]> = HashSet::new();
    for cloud in clouds {
        for p in cloud {
            cells.insert([
                (p.x / voxel).floor() as i32,
                (p.y / voxel).floor() as i32,
                (p.z / voxel).floor() as i32,
            ]);
        }
    }
    cells.len() as f64 * voxel.powi(3)
}

fn side_name<S: serde::Serializer>(side: &Side, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(side)
}

/// The robot's configuration in `posture`, with every limb at its nominal pose (upright: the
/// trunk vertical).
pub fn posture_configuration(model: &Model, posture: Posture) -> Result<Vec<f64>, WorkspaceError> {
    match posture {
        Posture::Stance => Ok(standing_configuration(model, STANCE_BASE_HEIGHT)),
        Posture::Upright => upright_configuration(model, std::f64::consts::FRAC_PI_2),
    }
}

/// The base poses the limb on `side` is sampled from in `posture` under `torso`.
fn base_poses(
    model: &Model,
    side: Side,
    posture: Posture,
    torso: &TorsoFreedom,
) -> Result<Vec<Vec<f64>>, WorkspaceError> {
    match posture {
        Posture::Stance => standing_poses(model, side, torso),
        Posture::Upright => upright_poses(model, torso),
    }
}

/// Values per joint of a `k`-joint grid of at most `samples` points (at least 2).
fn grid_values(samples: usize, k: usize) -> usize {
    (((samples as f64).powf(1.0 / k as f64) + 1e-9).floor() as usize).max(2)
}

/// True when the model carries loco-manipulators.
pub fn has_grippers(model: &Model) -> bool {
    RobotLayout::from_model(model).is_ok_and(|l| l.has_grippers())
}

/// Samples the front limb on `side` of `model` in `posture` from every base pose of
/// `config.torso` (the joint grid split evenly between them); `progress` is called with the
/// number of samples done since its last call (from worker threads).
///
/// ```
/// use locoman_experiments::workspace::{sample_limb, Posture, TorsoFreedom, WorkspaceConfig};
/// use locoman_model::{assets, Side};
///
/// // A fixed trunk, 4⁵ samples: the hip, thigh, calf and the arm's first two joints, four
/// // values each.
/// let config = WorkspaceConfig {
///     samples: 1024,
///     threads: 1,
///     torso: TorsoFreedom::fixed(),
///     ..WorkspaceConfig::default()
/// };
/// let ws = sample_limb(&assets::locoman(), Side::Right, Posture::Stance, &config, &|_| {})?;
/// assert_eq!((ws.per_joint, ws.sampled), (4, 1024));
/// assert!(ws.rejected > 0, "some poses hit the robot or the floor");
/// assert!(ws.hull_m3 > 0.05, "{} m³", ws.hull_m3);
/// # Ok::<(), locoman_experiments::workspace::WorkspaceError>(())
/// ```
pub fn sample_limb(
    model: &Model,
    side: Side,
    posture: Posture,
    config: &WorkspaceConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<LimbWorkspace, WorkspaceError> {
    config.validate()?;
    let layout = RobotLayout::from_model(model)?;
    let leg = layout.leg(side.front_leg());
    let mut joints = leg.joints.to_vec();
    let (end_frame, offset) = match layout.arm(side) {
        Ok(arm) => {
            // joint_3 turns the jaws about their own axis: it does not move their centre.
            joints.extend([arm.joint(ArmJoint::First), arm.joint(ArmJoint::Second)]);
            (arm.gripper, Vec3::new(0.0, 0.0, JAW_CENTRE_Z))
        }
        Err(_) => (leg.foot, Vec3::zeros()),
    };
    let hip = leg.joint(LegJoint::Hip);
    let limb = format!("{} limb", side);
    let bases = base_poses(model, side, posture, &config.torso)?;
    let k = joints.len();
    let per_joint = grid_values(config.samples / bases.len(), k);
    let grid = per_joint.pow(k as u32);
    let total = grid * bases.len();
    let grids: Vec<(usize, Vec<f64>)> = joints
        .iter()
        .map(|&j| {
            let jt = &model.joint(j);
            let (lo, hi) = (jt.limits.lower, jt.limits.upper);
            let values = (0..per_joint)
                .map(|i| lo + (hi - lo) * i as f64 / (per_joint - 1) as f64)
                .collect();
            (jt.idx_q, values)
        })
        .collect();
    let threads = if config.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        config.threads
    };
    let next = AtomicUsize::new(0);
    const CHUNK: usize = 2048;
    let results: Vec<Result<(Vec<Vec3>, usize), WorkspaceError>> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| -> Result<(Vec<Vec3>, usize), WorkspaceError> {
                    let mut query = CollisionQuery::new(model, true)?;
                    let mask = query.subtree_mask(query.joint_body(hip)?);
                    let mut data = Data::new(model);
                    let mut q = bases[0].clone();
                    let (mut points, mut rejected) = (Vec::new(), 0);
                    loop {
                        let start = next.fetch_add(CHUNK, Ordering::Relaxed);
                        if start >= total {
                            break;
                        }
                        let end = (start + CHUNK).min(total);
                        for index in start..end {
                            q.copy_from_slice(&bases[index / grid]);
                            let mut rest = index % grid;
                            for (iq, values) in &grids {
                                q[*iq] = values[rest % per_joint];
                                rest /= per_joint;
                            }
                            query.set_configuration(&q)?;
                            if query.touches(&mask) {
                                rejected += 1;
                                continue;
                            }
                            forward_kinematics(model, &mut data, &q).map_err(|_| {
                                WorkspaceError::Missing {
                                    what: "valid configuration",
                                    name: limb.clone(),
                                }
                            })?;
                            update_frame_placements(model, &mut data);
                            let m = &data.o_m_f[end_frame];
                            points.push(m.translation + m.rotation * offset);
                        }
                        progress(end - start);
                    }
                    Ok((points, rejected))
                })
            })
            .collect();
        workers
            .into_iter()
            .map(|w| w.join().expect("workspace worker panicked"))
            .collect()
    });
    let (mut points_w, mut rejected) = (Vec::with_capacity(total), 0);
    for r in results {
        let (p, n) = r?;
        points_w.extend(p);
        rejected += n;
    }
    let hull = ConvexHull::of(&points_w).map_err(|reason| WorkspaceError::Hull {
        limb: format!("{limb} ({posture:?})"),
        points: points_w.len(),
        reason,
    })?;
    Ok(LimbWorkspace {
        side,
        posture,
        base_poses: bases.len(),
        per_joint,
        sampled: total,
        rejected,
        hull_m3: hull.volume_m3,
        points_w,
        hull,
    })
}

/// Volumes of one robot for the paper's three rows, m³.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Volumes {
    /// Union of convex hulls (see the module docs).
    pub hull_m3: f64,
    /// Occupied voxels.
    pub voxel_m3: f64,
}

/// One row of the table: a mode, both robots, and the paper's figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct VolumeRow {
    /// `single_arm`, `bimanual` or `combined`.
    pub mode: &'static str,
    /// Plain Go1 (feet).
    pub go1: Volumes,
    /// LocoMan (gripper centres).
    pub locoman: Volumes,
    /// The paper's Go1 volume, m³.
    pub paper_go1_m3: f64,
    /// The paper's LocoMan volume, m³.
    pub paper_locoman_m3: f64,
}

/// Everything one robot's sampling produced.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RobotWorkspace {
    /// Model name.
    pub robot: String,
    /// Stance right, stance left, upright right, upright left.
    pub limbs: Vec<LimbWorkspace>,
}

impl RobotWorkspace {
    /// Samples all four limb–posture pairs of `model`.
    pub fn sample(
        model: &Model,
        config: &WorkspaceConfig,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<Self, WorkspaceError> {
        let mut limbs = Vec::with_capacity(4);
        for posture in [Posture::Stance, Posture::Upright] {
            for side in Side::BOTH {
                limbs.push(sample_limb(model, side, posture, config, progress)?);
            }
        }
        Ok(Self {
            robot: model.name.clone(),
            limbs,
        })
    }

    /// Total samples [`Self::sample`] will try for `model` (for a progress bar).
    pub fn planned_samples(model: &Model, config: &WorkspaceConfig) -> usize {
        let k = if has_grippers(model) { 5 } else { 3 };
        let mut total = 0;
        for posture in [Posture::Stance, Posture::Upright] {
            for side in Side::BOTH {
                let bases = base_poses(model, side, posture, &config.torso).map_or(1, |b| b.len());
                total += bases * grid_values(config.samples / bases, k).pow(k as u32);
            }
        }
        total
    }

    fn select(&self, posture: Option<Posture>, side: Option<Side>) -> Vec<&LimbWorkspace> {
        self.limbs
            .iter()
            .filter(|l| posture.is_none_or(|p| l.posture == p))
            .filter(|l| side.is_none_or(|s| l.side == s))
            .collect()
    }

    /// The volumes of the three modes: single-arm (right limb standing), bimanual (both limbs
    /// upright), combined (all four).
    pub fn volumes(&self, config: &WorkspaceConfig) -> [Volumes; 3] {
        let measure = |limbs: Vec<&LimbWorkspace>| Volumes {
            hull_m3: union_volume(
                &limbs.iter().map(|l| &l.hull).collect::<Vec<_>>(),
                config.grid_m,
            ),
            voxel_m3: voxel_volume(limbs.iter().map(|l| l.points_w.as_slice()), config.voxel_m),
        };
        [
            measure(self.select(Some(Posture::Stance), Some(Side::Right))),
            measure(self.select(Some(Posture::Upright), None)),
            measure(self.select(None, None)),
        ]
    }
}

/// The table beside the paper's: rows single-arm, bimanual, combined.
pub fn volume_table(
    go1: &RobotWorkspace,
    locoman: &RobotWorkspace,
    config: &WorkspaceConfig,
) -> Vec<VolumeRow> {
    let (g, l) = (go1.volumes(config), locoman.volumes(config));
    ["single_arm", "bimanual", "combined"]
        .iter()
        .enumerate()
        .map(|(i, mode)| VolumeRow {
            mode,
            go1: g[i],
            locoman: l[i],
            paper_go1_m3: PAPER_VOLUMES_M3[i].0,
            paper_locoman_m3: PAPER_VOLUMES_M3[i].1,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(side: f64, n: usize) -> Vec<Vec3> {
        let mut p = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let f = |a: usize| side * a as f64 / (n - 1) as f64;
                    p.push(Vec3::new(f(i), f(j), f(k)));
                }
            }
        }
        p
    }

    #[test]
    fn hull_of_a_cube_has_its_volume_and_contains_its_centre() {
        let h = ConvexHull::of(&cube(0.5, 6)).unwrap();
        assert!((h.volume_m3 - 0.125).abs() < 1e-12, "{}", h.volume_m3);
        assert!(h.contains(&Vec3::repeat(0.25)));
        assert!(!h.contains(&Vec3::new(0.25, 0.25, 0.51)));
    }

    #[test]
    fn union_of_two_overlapping_cubes_counts_the_overlap_once() {
        let a = ConvexHull::of(&cube(1.0, 3)).unwrap();
        let shifted: Vec<Vec3> = cube(1.0, 3)
            .iter()
            .map(|p| p + Vec3::new(0.5, 0.0, 0.25))
            .collect();
        let b = ConvexHull::of(&shifted).unwrap();
        // |A ∪ B| = 1 + 1 − 0.5 · 1 · 0.75.
        let v = union_volume(&[&a, &b], 0.01);
        assert!((v - 1.625).abs() < 1e-9, "{v}");
    }

    #[test]
    fn union_volume_of_a_ball_hull_matches_its_divergence_volume() {
        let mut p = Vec::new();
        for i in 0..40 {
            for j in 0..80 {
                let (t, f) = (
                    std::f64::consts::PI * (i as f64 + 0.5) / 40.0,
                    std::f64::consts::TAU * j as f64 / 80.0,
                );
                p.push(0.4 * Vec3::new(t.sin() * f.cos(), t.sin() * f.sin(), t.cos()));
            }
        }
        let h = ConvexHull::of(&p).unwrap();
        let ball = 4.0 / 3.0 * std::f64::consts::PI * 0.4f64.powi(3);
        assert!((h.volume_m3 / ball - 1.0).abs() < 0.01, "{}", h.volume_m3);
        let v = union_volume(&[&h], 0.004);
        assert!(
            (v / h.volume_m3 - 1.0).abs() < 2e-3,
            "{v} vs {}",
            h.volume_m3
        );
    }

    #[test]
    fn voxels_count_occupied_cells_once() {
        let pts = [
            Vec3::new(0.01, 0.01, 0.01),
            Vec3::new(0.02, 0.02, 0.02),
            Vec3::new(0.2, 0.0, 0.0),
        ];
        let v = voxel_volume([pts.as_slice()], 0.05);
        assert!((v - 2.0 * 0.05f64.powi(3)).abs() < 1e-15);
    }

    #[test]
    fn bad_settings_are_refused() {
        let c = WorkspaceConfig {
            grid_m: f64::NAN,
            ..WorkspaceConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(WorkspaceError::Setting { name: "grid_m", .. })
        ));
    }
}
