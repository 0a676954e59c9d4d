//! One Euclidean priority hierarchy, level by level: the kernel of stage 4 (`hierarchy.rs`).
//!
//! [`Levels`] keeps an orthonormal basis `B` of the rows solved so far. A level's rows `J`
//! are projected as `J_pre = J − (J B) Bᵀ` (no projector is formed), its pseudo-inverse is
//! applied through the small Gram matrix `J_pre J_preᵀ` ([`super::pinv::Whitener`]), each
//! solution moves by `J_pre⁺ (t − J x)`, and the level's row space `W` (`W Wᵀ = J_pre⁺ J_pre`)
//! joins the basis. The dimension is set per use ([`Levels::reset`]): the task levels run in
//! the coordinates of the contact null space (`null_space.rs`), the contact level of the
//! general path in the full velocity space.

use locoman_dynamics::algorithm::cholesky::dot4 as dot;

use super::pinv::Whitener;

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
pub(super) struct Levels {
    /// The dimension of the current solve (at most `n_max`).
    n: usize,
    n_max: usize,
    /// Columns of room in the basis: `n_max + k_max` (at most `n` are independent; the rest
    /// keeps a level past round-off inside the buffer).
    cap: usize,
    /// `B`: columns `0..rank` orthonormal.
    basis: Vec<f64>,
    /// How many columns of `basis` are set.
    pub rank: usize,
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
    /// Buffers for dimensions up to `n_max` and levels of up to `k_max` rows; `squared_singular`:
    /// the kinematic thresholds (else the dynamically consistent ones, [`Whitener::factor`]).
    pub fn new(n_max: usize, k_max: usize, squared_singular: bool) -> Self {
        let (n, cap) = (n_max, n_max + k_max);
        Self {
            n,
            n_max,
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

    /// Starts an empty hierarchy in dimension `n` (no basis).
    pub fn reset(&mut self, n: usize) {
        assert!(n <= self.n_max, "dimension {n} over {}", self.n_max);
        self.n = n;
        self.rank = 0;
    }

    /// Column `c` of the basis (`n` entries).
    pub fn basis_column(&self, c: usize) -> &[f64] {
        &self.basis[c * self.n..(c + 1) * self.n]
    }

    /// Row `a` of the level (transposed), to fill.
    pub fn row_mut(&mut self, a: usize) -> &mut [f64] {
        &mut self.rows_t[a * self.n..(a + 1) * self.n]
    }

    /// Row `a` of the level from a row of a Jacobian matrix.
    pub fn set_row<'a>(&mut self, a: usize, row: impl Iterator<Item = &'a f64>) {
        for (x, v) in self.row_mut(a).iter_mut().zip(row) {
            *x = *v;
        }
    }

    /// Solves the level whose `k` rows are in `rows_t`: each `solutions[i]` moves by
    /// `J_pre⁺ (targets[i] − J solutions[i])`, and the level's row space joins the basis.
    pub fn solve<const R: usize>(
        &mut self,
        k: usize,
        targets: [&[f64]; R],
        solutions: [&mut [f64]; R],
    ) {
        let (n, cap) = (self.n, self.cap);
        let max_runs = self.n_max / 2 + 1;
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
