//! Stage 4 of the tick: the prioritised hierarchy (Eq. 1, 5, 6) inside the contact null space.
//!
//! `Δq` and `q̇_cmd` come from the kinematic levels, `Δq += J_pre⁺ (e − J Δq)` and
//! `q̇ += J_pre⁺ (ẋ − J q̇)` with `J_pre = J N` and `N_i = N_{i−1} − J_pre⁺ J_pre`; `q̈_cmd` from
//! the dynamic levels, `q̈ += J̄_pre (ẍ − J̇q̇ − J q̈)` with the dynamically consistent
//! inverses `J̄ = M⁻¹ J_preᵀ (J_pre M⁻¹ J_preᵀ)⁺` (Kim et al.; the same equations as the
//! paper's appendix B, with the projector recursion of docs/controller.md).
//!
//! How, without forming a projector or `M⁻¹`:
//! * Every projector is `N = I − B Bᵀ`, with `B` an orthonormal basis of the rows of the levels
//!   above, grown by each level's `W` (`W Wᵀ = J_pre⁺ J_pre`, from the level's small Gram
//!   matrix, [`super::pinv`]). So `J N = J − (J B) Bᵀ` costs `O(k n r)` on the task's nonzero
//!   columns, and a level appends `W` instead of updating an `n × n` matrix.
//! * The dynamic levels run in `M`-orthonormal coordinates `y`, `q̈ = Z y` with
//!   `Z = U⁻ᵀ D^{-1/2}` from the tree-sparse factor `M = U D Uᵀ`, so `Z Zᵀ = M⁻¹`. There a
//!   task's Jacobian is `Ĵ = J Z` (one half-solve with `U` per row, keeping `J`'s sparsity),
//!   `J_pre M⁻¹ J_preᵀ = Ĵ_pre Ĵ_preᵀ` and `J̄_pre = Z Ĵ_pre⁺`: the dynamic hierarchy is the
//!   kinematic one on `Ĵ`, with the thresholds of the dynamically consistent inverse, and `q̈`
//!   costs one more half-solve at the end.
//!
//! The contact level is solved once per tick; every pass of the joint-limit task starts from it.
//! Results equal the projector form's to round-off (`tests/recorded_states.rs`, 1e-9).

use locoman_dynamics::algorithm::cholesky::{self, dot4 as dot};
use locoman_dynamics::Data;
use locoman_model::Model;
use nalgebra::DVector;

use super::contact_set::ContactSet;
use super::pinv::Whitener;
use super::tasks::{TaskStack, LIMIT_ROW, MAX_TASK_ROWS};

/// `y += alpha x`.
#[inline]
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `a · b` over the overlap of their runs of nonzeros (each list sorted, `[start, end)`).
fn sparse_dot(a: &[f64], runs_a: &[(usize, usize)], b: &[f64], runs_b: &[(usize, usize)]) -> f64 {
    let (mut i, mut j, mut sum) = (0, 0, 0.0);
    while i < runs_a.len() && j < runs_b.len() {
        let (start, end) = (runs_a[i].0.max(runs_b[j].0), runs_a[i].1.min(runs_b[j].1));
        if start < end {
            sum += dot(&a[start..end], &b[start..end]);
        }
        if runs_a[i].1 < runs_b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    sum
}

/// One Euclidean hierarchy: the orthonormal basis of the rows solved so far, and a level's
/// buffers. The basis and the level's rows are stored as `n`-long columns.
#[derive(Debug, Clone)]
struct Levels {
    n: usize,
    /// Columns of room in the basis: `n + k_max` (at most `n` are independent; the rest keeps a
    /// level past round-off inside the buffer).
    cap: usize,
    /// `B`: columns `0..rank` orthonormal.
    basis: Vec<f64>,
    rank: usize,
    /// The level's rows, transposed (`n × k`), then `J_preᵀ`.
    rows_t: Vec<f64>,
    /// The runs of nonzero entries of each row, `[start, end)`, up to `n / 2 + 1` per row
    /// (a frame's row is the base and one limb: two or three runs).
    runs: Vec<(usize, usize)>,
    run_count: Vec<usize>,
    /// `J B`, `k × rank` (row `a` at `a * cap`).
    jb: Vec<f64>,
    /// Each solution's residual `b − J x`, `k` per solution.
    residual: Vec<f64>,
    /// `T t` for one solution.
    whitened: Vec<f64>,
    whitener: Whitener,
    /// Square singular values (kinematic thresholds) or eigenvalues (dynamic).
    squared_singular: bool,
}

impl Levels {
    fn new(n: usize, k_max: usize, squared_singular: bool) -> Self {
        let cap = n + k_max;
        Self {
            n,
            cap,
            basis: vec![0.0; n * cap],
            rank: 0,
            rows_t: vec![0.0; n * k_max],
            runs: vec![(0, 0); (n / 2 + 1) * k_max],
            run_count: vec![0; k_max],
            jb: vec![0.0; k_max * cap],
            residual: vec![0.0; 2 * k_max],
            whitened: vec![0.0; k_max],
            whitener: Whitener::new(k_max),
            squared_singular,
        }
    }

    /// Row `a` of the level (transposed), to fill.
    fn row_mut(&mut self, a: usize) -> &mut [f64] {
        &mut self.rows_t[a * self.n..(a + 1) * self.n]
    }

    /// Row `a` of the level from a row of a Jacobian matrix.
    fn set_row<'a>(&mut self, a: usize, row: impl Iterator<Item = &'a f64>) {
        for (x, v) in self.row_mut(a).iter_mut().zip(row) {
            *x = *v;
        }
    }

    /// Solves the level whose `k` rows are in `rows_t`: each `solutions[i]` moves by
    /// `J_pre⁺ (targets[i] − J solutions[i])`, and the level's row space joins the basis.
    fn solve<const R: usize>(
        &mut self,
        k: usize,
        targets: [&[f64]; R],
        solutions: [&mut [f64]; R],
    ) {
        let (n, cap) = (self.n, self.cap);
        let max_runs = n / 2 + 1;
        // Runs of nonzeros and residuals on the original rows.
        for a in 0..k {
            let row = &self.rows_t[a * n..(a + 1) * n];
            let runs = &mut self.runs[a * max_runs..(a + 1) * max_runs];
            let mut count = 0;
            let mut i = 0;
            while i < n {
                if row[i] == 0.0 {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < n && row[i] != 0.0 {
                    i += 1;
                }
                runs[count] = (start, i);
                count += 1;
            }
            self.run_count[a] = count;
            let runs = &self.runs[a * max_runs..a * max_runs + count];
            for (s, (target, x)) in targets.iter().zip(&solutions).enumerate() {
                let jx: f64 = runs.iter().map(|&(b, e)| dot(&row[b..e], &x[b..e])).sum();
                self.residual[s * k + a] = target[a] - jx;
            }
        }
        // J_pre = J − (J B) Bᵀ.
        if self.rank > 0 {
            for a in 0..k {
                let runs = &self.runs[a * max_runs..a * max_runs + self.run_count[a]];
                let row = &self.rows_t[a * n..(a + 1) * n];
                for c in 0..self.rank {
                    let col = &self.basis[c * n..(c + 1) * n];
                    self.jb[a * cap + c] =
                        runs.iter().map(|&(b, e)| dot(&row[b..e], &col[b..e])).sum();
                }
            }
            for a in 0..k {
                let (row, basis) = (&mut self.rows_t[a * n..(a + 1) * n], &self.basis);
                for c in 0..self.rank {
                    axpy(-self.jb[a * cap + c], &basis[c * n..(c + 1) * n], row);
                }
            }
        }
        // The Gram matrix of J_pre, and T with Tᵀ T = G⁺. On a first level (nothing above)
        // J_pre = J keeps its runs: two feet share only the base columns.
        let sparse = self.rank == 0;
        for a in 0..k {
            for b in a..k {
                let (row_a, row_b) = (
                    &self.rows_t[a * n..(a + 1) * n],
                    &self.rows_t[b * n..(b + 1) * n],
                );
                let g = if sparse {
                    let (ra, rb) = (
                        &self.runs[a * max_runs..a * max_runs + self.run_count[a]],
                        &self.runs[b * max_runs..b * max_runs + self.run_count[b]],
                    );
                    sparse_dot(row_a, ra, row_b, rb)
                } else {
                    dot(row_a, row_b)
                };
                self.whitener.gram[(a, b)] = g;
                self.whitener.gram[(b, a)] = g;
            }
        }
        let r = self
            .whitener
            .factor(k, self.squared_singular)
            .min(cap - self.rank);
        // W = J_preᵀ Tᵀ into the basis' next columns.
        let t = &self.whitener.t;
        for c in 0..r {
            let col = &mut self.basis[(self.rank + c) * n..(self.rank + c + 1) * n];
            col.fill(0.0);
            for a in 0..k {
                let tca = t[(c, a)];
                if tca == 0.0 {
                    continue;
                }
                let row = &self.rows_t[a * n..(a + 1) * n];
                if sparse {
                    for &(b, e) in &self.runs[a * max_runs..a * max_runs + self.run_count[a]] {
                        axpy(tca, &row[b..e], &mut col[b..e]);
                    }
                } else {
                    axpy(tca, row, col);
                }
            }
        }
        // x += W (T residual).
        for (s, x) in solutions.into_iter().enumerate() {
            for c in 0..r {
                self.whitened[c] = (0..k).map(|a| t[(c, a)] * self.residual[s * k + a]).sum();
            }
            for c in 0..r {
                let col = &self.basis[(self.rank + c) * n..(self.rank + c + 1) * n];
                axpy(self.whitened[c], col, x);
            }
        }
        self.rank += r;
    }
}

/// The hierarchy's buffers and its results.
#[derive(Debug, Clone)]
pub(super) struct Hierarchy {
    kinematic: Levels,
    dynamic: Levels,
    contact_rank: (usize, usize),
    /// `y` of the contact level.
    contact_y: Vec<f64>,
    /// `M`-orthonormal coordinates of `q̈`.
    y: Vec<f64>,
    /// The dynamic level's targets `ẍ − J̇q̇`.
    acc_target: Vec<f64>,
    /// `D^{-1/2}`.
    inv_sqrt_d: Vec<f64>,
    /// The joint position step `Δq`, rad (velocity indexing).
    pub delta_q: DVector<f64>,
    /// The commanded velocity `q̇_cmd`.
    pub qdot: DVector<f64>,
    /// The commanded acceleration `q̈_cmd` (base in the base frame).
    pub ddq: DVector<f64>,
}

impl Hierarchy {
    /// Buffers for a model with `nv` velocity DoFs.
    pub fn new(nv: usize) -> Self {
        // The largest level: a task level, the contacts (12) or the joint-limit task (nv − 6).
        let k = MAX_TASK_ROWS.max(12).max(nv);
        Self {
            kinematic: Levels::new(nv, k, true),
            dynamic: Levels::new(nv, k, false),
            contact_rank: (0, 0),
            contact_y: vec![0.0; nv],
            y: vec![0.0; nv],
            acc_target: vec![0.0; k],
            inv_sqrt_d: vec![0.0; nv],
            delta_q: DVector::zeros(nv),
            qdot: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
        }
    }

    /// Row `a` of the dynamic level: `Ĵᵀ = D^{-1/2} U⁻¹ jᵀ` of the kinematic level's row `a`,
    /// with the target `acc_target` (`ẍ − J̇q̇`).
    fn set_dynamic_row(&mut self, model: &Model, data: &Data, a: usize, acc_target: f64) {
        let n = self.kinematic.n;
        let row = &mut self.dynamic.rows_t[a * n..(a + 1) * n];
        row.copy_from_slice(&self.kinematic.rows_t[a * n..(a + 1) * n]);
        cholesky::solve_unit_upper_sparse_in_place(model, data, row).expect("sizes agree");
        for (x, s) in row.iter_mut().zip(&self.inv_sqrt_d) {
            *x *= s;
        }
        self.acc_target[a] = acc_target;
    }

    /// The contact level, once per tick: the bases of the stance feet's rows and the
    /// acceleration that keeps the feet still (each pass of [`Self::solve`] starts from them).
    pub fn solve_contacts(&mut self, model: &Model, data: &Data, contacts: &ContactSet) {
        for (s, d) in self.inv_sqrt_d.iter_mut().zip(data.chol_d.iter()) {
            *s = 1.0 / d.sqrt();
        }
        self.kinematic.rank = 0;
        self.dynamic.rank = 0;
        self.y.fill(0.0);
        let k = 3 * contacts.count;
        if k > 0 {
            for a in 0..k {
                self.kinematic.set_row(a, contacts.jc.row(a).iter());
                self.set_dynamic_row(model, data, a, -contacts.drift[a]);
            }
            // Δq and q̇ do not move on the contact level (its targets are zero).
            self.kinematic.solve(k, [], []);
            self.dynamic
                .solve(k, [&self.acc_target[..k]], [self.y.as_mut_slice()]);
        }
        self.contact_rank = (self.kinematic.rank, self.dynamic.rank);
        self.contact_y.copy_from_slice(&self.y);
    }

    /// `Δq`, `q̇_cmd` and `q̈_cmd` from the regular tasks of `stack`, inside the contact null
    /// space of [`Self::solve_contacts`], led by the joint-limit task's first `limited` rows
    /// (at [`LIMIT_ROW`]) if any.
    pub fn solve(&mut self, model: &Model, data: &Data, stack: &TaskStack, limited: usize) {
        (self.kinematic.rank, self.dynamic.rank) = self.contact_rank;
        self.y.copy_from_slice(&self.contact_y);
        self.delta_q.fill(0.0);
        self.qdot.fill(0.0);
        // The joint-limit task (rows from LIMIT_ROW) leads, when joints are held at limits.
        let levels = stack.count + usize::from(limited > 0);
        for level in 0..levels {
            let (start, k) = match (limited > 0, level) {
                (true, 0) => (LIMIT_ROW, limited),
                (true, l) => stack.rows[l - 1],
                (false, l) => stack.rows[l],
            };
            let limit_level = limited > 0 && level == 0;
            for a in 0..k {
                self.kinematic.set_row(a, stack.j.row(start + a).iter());
                if !limit_level {
                    let target = stack.acc[start + a] - stack.drift[start + a];
                    self.set_dynamic_row(model, data, a, target);
                }
            }
            // Kinematic level.
            self.kinematic.solve(
                k,
                [
                    &stack.err.as_slice()[start..start + k],
                    &stack.vel.as_slice()[start..start + k],
                ],
                [self.delta_q.as_mut_slice(), self.qdot.as_mut_slice()],
            );
            if limit_level {
                // The joint-limit task shapes the joint targets only: q̈ and the torques
                // stay those of the tasks (a held joint's PD does the holding), so a joint
                // that touches its limit and leaves it again does not jolt the torques.
                continue;
            }
            // Dynamic level, in M-orthonormal coordinates.
            self.dynamic
                .solve(k, [&self.acc_target[..k]], [self.y.as_mut_slice()]);
        }
        // q̈ = U⁻ᵀ D^{-1/2} y.
        for ((a, y), s) in self.ddq.iter_mut().zip(&self.y).zip(&self.inv_sqrt_d) {
            *a = y * s;
        }
        cholesky::solve_unit_upper_transposed_in_place(model, data, self.ddq.as_mut_slice())
            .expect("sizes agree");
    }
}
