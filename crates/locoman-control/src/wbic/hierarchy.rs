//! Stage 4 of the tick: the prioritised hierarchy (Eq. 1, 5, 6) inside the contact null space.
//!
//! `Δq` and `q̇_cmd` come from the kinematic levels, `Δq += J_pre⁺ (e − J Δq)` and
//! `q̇ += J_pre⁺ (ẋ − J q̇)` with `J_pre = J N` and `N_i = N_{i−1} − J_pre⁺ J_pre`; `q̈_cmd` from
//! the dynamic levels, `q̈ += J̄_pre (ẍ − J̇q̇ − J q̈)` with the dynamically consistent
//! inverses `J̄ = M⁻¹ J_preᵀ (J_pre M⁻¹ J_preᵀ)⁺` (Kim et al.; the same equations as the
//! paper's appendix B, with the projector recursion of docs/controller.md).
//!
//! How, without forming a projector or `M⁻¹`:
//! * The contact level, once per tick (`null_space/`), gives an orthonormal basis `Z_k` of
//!   the contacts' null space, an `M`-orthonormal one `Z_d` and the contact level's `q̈_c`.
//!   The task levels then run in those coordinates: a task's rows are `J Z_k` and `J Z_d`
//!   (a sparse row times `Z`), with `m = nv − 3 n_c` columns.
//! * In those coordinates each hierarchy is Euclidean ([`Levels`]): every projector is
//!   `I − B Bᵀ` over an orthonormal basis `B` of the rows above, grown by each level's row
//!   space. As `Z_dᵀ M Z_d = I`, `(J Z_d)(J Z_d)ᵀ` below the contacts is the dynamically
//!   consistent `J_pre M⁻¹ J_preᵀ`, so the dynamic levels are the kinematic algorithm on
//!   `J Z_d`, with the thresholds of the dynamically consistent inverse.
//! * A stack whose every level keeps full rank is solved at once ([`Stacked`]: one Cholesky
//!   factor of its Gram matrix, which also certifies each level's rank by the whitener's
//!   test); the level-by-level hierarchy runs where a level would lose rank.
//! * At the end `Δq = Z_k x`, `q̇ = Z_k x'` and `q̈ = q̈_c + Z_d y`.
//!
//! Every pass of the joint-limit task starts from the same contact null space. Results equal
//! the projector form's to round-off (`tests/recorded_states.rs`, 1e-9).

use locoman_dynamics::Data;
use locoman_model::{FrameIndex, Model};
use nalgebra::DVector;

use super::contact_set::ContactSet;
use super::levels::Levels;
use super::null_space::ContactNullSpace;
use super::stacked::Stacked;
use super::tasks::{TaskStack, LIMIT_ROW, MAX_TASKS, MAX_TASK_ROWS};

/// The hierarchy's buffers and its results.
#[derive(Debug, Clone)]
pub(super) struct Hierarchy {
    kinematic: Levels,
    dynamic: Levels,
    null_space: ContactNullSpace,
    /// The nonzeros of one task row.
    nonzeros: Vec<(usize, f64)>,
    /// The stack's rows in `Z_k`'s and in `Z_d`'s coordinates, solved at once where every
    /// level keeps full rank.
    stacked_kinematic: Stacked,
    stacked_dynamic: Stacked,
    /// `(first row, rows)` of each level of the current pass, in priority order.
    levels: [(usize, usize); MAX_TASKS + 1],
    /// `Δq` and `q̇` in `Z_k`'s coordinates, `q̈ − q̈_c` in `Z_d`'s.
    x_delta_q: Vec<f64>,
    x_qdot: Vec<f64>,
    y: Vec<f64>,
    /// The stack's targets, in priority order: position errors, velocities and the dynamic
    /// targets `ẍ − J̇q̇ − J q̈_c`.
    err_target: Vec<f64>,
    vel_target: Vec<f64>,
    acc_target: Vec<f64>,
    /// The joint position step `Δq`, rad (velocity indexing).
    pub delta_q: DVector<f64>,
    /// The commanded velocity `q̇_cmd`.
    pub qdot: DVector<f64>,
    /// The commanded acceleration `q̈_cmd` (base in the base frame).
    pub ddq: DVector<f64>,
}

impl Hierarchy {
    /// Buffers for `model`, whose feet are the frames `feet` (FR, FL, RR, RL).
    pub fn new(model: &Model, feet: &[FrameIndex; 4]) -> Self {
        let nv = model.nv;
        // The largest level: a task level, the contacts (12) or the joint-limit task (nv − 6).
        let k = MAX_TASK_ROWS.max(12).max(nv);
        // The most rows of one pass: the joint-limit task's and the regular tasks'.
        let rows = LIMIT_ROW + nv;
        Self {
            kinematic: Levels::new(nv, k, true),
            dynamic: Levels::new(nv, k, false),
            null_space: ContactNullSpace::new(model, feet),
            nonzeros: Vec::with_capacity(nv),
            stacked_kinematic: Stacked::new(rows, nv),
            stacked_dynamic: Stacked::new(rows, nv),
            levels: [(0, 0); MAX_TASKS + 1],
            x_delta_q: vec![0.0; nv],
            x_qdot: vec![0.0; nv],
            y: vec![0.0; nv],
            err_target: vec![0.0; rows],
            vel_target: vec![0.0; rows],
            acc_target: vec![0.0; rows],
            delta_q: DVector::zeros(nv),
            qdot: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
        }
    }

    /// The contact level, once per tick: the contact null space's bases and `q̈_c` (each pass
    /// of [`Self::solve`] starts from them).
    pub fn solve_contacts(&mut self, model: &Model, data: &Data, contacts: &ContactSet) {
        self.null_space.compute(
            model,
            data,
            contacts,
            &mut self.kinematic,
            &mut self.dynamic,
        );
    }

    /// `Δq`, `q̇_cmd` and `q̈_cmd` from the regular tasks of `stack`, inside the contact null
    /// space of [`Self::solve_contacts`], led by the joint-limit task's first `limited` rows
    /// (at [`LIMIT_ROW`]) if any. The joint-limit task shapes `Δq` and `q̇_cmd` only, so a
    /// pass with it keeps the `q̈_cmd` of the pass without it (the dynamic levels would come
    /// out the same).
    pub fn solve(&mut self, stack: &TaskStack, limited: usize) {
        let ns = &self.null_space;
        let (zk, zd) = (&ns.kinematic, &ns.dynamic);
        let (mk, md) = (zk.m, zd.m);
        // The joint-limit task (rows from LIMIT_ROW) leads, when joints are held at limits.
        // It shapes the joint targets only: q̈ and the torques stay those of the tasks (a held
        // joint's PD does the holding), so a joint that touches its limit and leaves it again
        // does not jolt the torques. The dynamic levels run in the pass without it.
        let dynamic = limited == 0;
        let count = stack.count + usize::from(limited > 0);
        for (level, slot) in self.levels[..count].iter_mut().enumerate() {
            *slot = match (limited > 0, level) {
                (true, 0) => (LIMIT_ROW, limited),
                (true, l) => stack.rows[l - 1],
                (false, l) => stack.rows[l],
            };
        }
        // Every level's rows in both bases, in priority order, and their targets.
        self.stacked_kinematic.reset(mk);
        self.stacked_dynamic.reset(md);
        let mut p = 0;
        for &(start, k) in &self.levels[..count] {
            for r in start..start + k {
                // The row's nonzeros, in DoF order, over the DoFs its frame hangs from.
                self.nonzeros.clear();
                let mut dofs = stack.dofs[r];
                if dofs == u64::MAX {
                    dofs = 0;
                    for (j, &v) in stack.j.row(r).iter().enumerate() {
                        if v != 0.0 {
                            self.nonzeros.push((j, v));
                        }
                    }
                }
                // (A third of those entries are zero: the base's linear rows of a point task
                // are the identity, for one.)
                while dofs != 0 {
                    let j = dofs.trailing_zeros() as usize;
                    dofs &= dofs - 1;
                    let v = stack.j[(r, j)];
                    if v != 0.0 {
                        self.nonzeros.push((j, v));
                    }
                }
                let (row, support) = self.stacked_kinematic.row_mut(p);
                *support = zk.row_times(&self.nonzeros, row);
                self.err_target[p] = stack.err[r];
                self.vel_target[p] = stack.vel[r];
                if dynamic {
                    let (row, support) = self.stacked_dynamic.row_mut(p);
                    *support = zd.row_times(&self.nonzeros, row);
                    let j_ddq_c: f64 = self.nonzeros.iter().map(|&(j, v)| v * ns.ddq_c[j]).sum();
                    self.acc_target[p] = stack.acc[r] - stack.drift[r] - j_ddq_c;
                }
                p += 1;
            }
        }
        let levels = &self.levels[..count];
        let sizes = || levels.iter().map(|&(_, k)| k);
        // Kinematic levels.
        solve_levels(
            &mut self.stacked_kinematic,
            &mut self.kinematic,
            (mk, zk.block, true),
            sizes,
            [&self.err_target[..p], &self.vel_target[..p]],
            [&mut self.x_delta_q[..mk], &mut self.x_qdot[..mk]],
        );
        zk.times(
            [&self.x_delta_q, &self.x_qdot],
            [self.delta_q.as_mut_slice(), self.qdot.as_mut_slice()],
        );
        if dynamic {
            // Dynamic levels, in M-orthonormal coordinates.
            solve_levels(
                &mut self.stacked_dynamic,
                &mut self.dynamic,
                (md, zd.block, false),
                sizes,
                [&self.acc_target[..p]],
                [&mut self.y[..md]],
            );
            zd.times([&self.y], [self.ddq.as_mut_slice()]);
            for (a, c) in self.ddq.iter_mut().zip(&ns.ddq_c) {
                *a += c;
            }
        }
    }
}

/// One hierarchy on the rows of `stacked`, in dimension `m` with the leading block `block`
/// (`squared_singular`: the kinematic thresholds), for levels of the sizes `sizes()`: the whole
/// stack at once where every level keeps its rank, else level by level.
fn solve_levels<const R: usize, S: Iterator<Item = usize>>(
    stacked: &mut Stacked,
    levels: &mut Levels,
    (m, block, squared_singular): (usize, usize, bool),
    sizes: impl Fn() -> S,
    targets: [&[f64]; R],
    solutions: [&mut [f64]; R],
) {
    if stacked.factor(sizes(), squared_singular, block) {
        stacked.solve(targets, solutions);
    } else {
        by_levels(levels, stacked, (m, block), sizes(), targets, solutions);
    }
}

/// The hierarchy level by level ([`Levels`]) on the rows of `stacked`, in dimension `m` with
/// the leading block `block`, for levels of the sizes `sizes`: where some level loses rank
/// (or the stack has more rows than coordinates).
fn by_levels<const R: usize>(
    levels: &mut Levels,
    stacked: &Stacked,
    (m, block): (usize, usize),
    sizes: impl Iterator<Item = usize>,
    targets: [&[f64]; R],
    mut solutions: [&mut [f64]; R],
) {
    levels.reset(m, block);
    for x in solutions.iter_mut() {
        x.fill(0.0);
    }
    let mut p = 0;
    for k in sizes {
        for a in 0..k {
            levels.row_mut(a).copy_from_slice(stacked.row(p + a));
        }
        levels.solve(
            k,
            targets.map(|t| &t[p..p + k]),
            solutions.each_mut().map(|x| &mut **x),
        );
        p += k;
    }
}
