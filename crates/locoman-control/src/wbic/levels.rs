//! One Euclidean priority hierarchy, level by level: the kernel of stage 4 (`hierarchy.rs`).
//!
//! [`Levels`] keeps an orthonormal basis `B` of the rows solved so far. A level's rows `J`
//! are projected as `J_pre = J − (J B) Bᵀ` (no projector is formed), its pseudo-inverse is
//! applied through the small Gram matrix `J_pre J_preᵀ` ([`super::pinv::Whitener`]), each
//! solution moves by `J_pre⁺ (t − J x)`, and the level's row space `W` (`W Wᵀ = J_pre⁺ J_pre`)
//! joins the basis. The dimension is set per use ([`Levels::reset`]): the task levels run in
//! the coordinates of the contact null space (`null_space/`), the contact level of the
//! general path in the full velocity space.
//!
//! Sparsity is kept, not rediscovered: every row and basis column carries the set of
//! coordinates where it may be nonzero (a bit mask), products run over the range that holds
//! the overlap of two sets, and `J − (J B) Bᵀ` only grows a row's set by the columns it meets. A frame's row
//! is the base and one limb, so after the torso's levels have spanned the base's coordinates
//! (which then drop out, see [`Levels::reset`]) the limbs' levels barely touch each other.

use super::pinv::Whitener;
use super::short_vectors::{axpy_on, below, dot_on, support_of, Support};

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
    /// `B`: columns `0..rank` orthonormal, and where each may be nonzero.
    basis: Vec<f64>,
    basis_support: Vec<Support>,
    /// How many columns of `basis` are set.
    pub rank: usize,
    /// The leading coordinates to watch (see [`Levels::reset`]), and how many of them the
    /// basis has consumed: `start` is 0 or `lead`, and then basis columns `0..start_col`
    /// span coordinates `0..start` exactly.
    lead: usize,
    start: usize,
    start_col: usize,
    /// The level's rows, transposed (`n × k`), then `J_preᵀ`, and where each may be nonzero.
    rows_t: Vec<f64>,
    row_support: Vec<Support>,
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
            basis_support: vec![0; cap],
            rank: 0,
            lead: 0,
            start: 0,
            start_col: 0,
            rows_t: vec![0.0; n * k_max],
            row_support: vec![0; k_max],
            jb: vec![0.0; k_max * cap],
            residual: vec![0.0; 2 * k_max],
            whitened: vec![0.0; k_max],
            whitener: Whitener::new(k_max),
            squared_singular,
        }
    }

    /// Starts an empty hierarchy in dimension `n` (no basis). Once levels whose rows lie in
    /// the first `lead` coordinates have spanned them all (the torso tasks on the base's six
    /// coordinates), later levels work on the other coordinates alone: the projector of a
    /// basis that spans a block of coordinates zeroes them, and every later basis column is
    /// zero there. `lead` 0: no such block.
    pub fn reset(&mut self, n: usize, lead: usize) {
        assert!(n <= self.n_max, "dimension {n} over {}", self.n_max);
        self.n = n;
        self.rank = 0;
        self.lead = lead.min(n);
        self.start = 0;
        self.start_col = 0;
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
        let (n, cap, s) = (self.n, self.cap, self.start);
        // Supports and residuals on the original rows; then the rows lose the consumed
        // coordinates (the projector of a basis that spans them zeroes them).
        for a in 0..k {
            let row = &mut self.rows_t[a * n..(a + 1) * n];
            let mut support = support_of(row);
            for (t, (target, x)) in targets.iter().zip(&solutions).enumerate() {
                self.residual[t * k + a] = target[a] - dot_on(row, x, support, n);
            }
            if s > 0 {
                row[..s].fill(0.0);
                support &= !below(s);
            }
            self.row_support[a] = support;
        }
        // J_pre = J − (J B) Bᵀ over the basis columns outside the consumed block, each only
        // where it meets the row.
        let c0 = self.start_col;
        for a in 0..k {
            let (row, support) = (&self.rows_t[a * n..(a + 1) * n], self.row_support[a]);
            for c in c0..self.rank {
                let overlap = support & self.basis_support[c];
                self.jb[a * cap + c] = if overlap == 0 {
                    0.0
                } else {
                    dot_on(row, &self.basis[c * n..(c + 1) * n], overlap, n)
                };
            }
        }
        for a in 0..k {
            let row = &mut self.rows_t[a * n..(a + 1) * n];
            for c in c0..self.rank {
                let jb = self.jb[a * cap + c];
                if jb != 0.0 {
                    let col_support = self.basis_support[c];
                    axpy_on(-jb, &self.basis[c * n..(c + 1) * n], row, col_support, n);
                    self.row_support[a] |= col_support;
                }
            }
        }
        // The Gram matrix of J_pre, and T with Tᵀ T = G⁺.
        for a in 0..k {
            for b in a..k {
                let overlap = self.row_support[a] & self.row_support[b];
                let g = if overlap == 0 {
                    0.0
                } else {
                    dot_on(
                        &self.rows_t[a * n..(a + 1) * n],
                        &self.rows_t[b * n..(b + 1) * n],
                        overlap,
                        n,
                    )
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
            let mut col_support = 0;
            for a in 0..k {
                let tca = t[(c, a)];
                if tca == 0.0 {
                    continue;
                }
                let support = self.row_support[a];
                axpy_on(tca, &self.rows_t[a * n..(a + 1) * n], col, support, n);
                col_support |= support;
            }
            self.basis_support[self.rank + c] = col_support;
        }
        // x += W (T residual).
        for (i, x) in solutions.into_iter().enumerate() {
            for c in 0..r {
                self.whitened[c] = (0..k).map(|a| t[(c, a)] * self.residual[i * k + a]).sum();
            }
            for c in 0..r {
                let col = self.rank + c;
                let column = &self.basis[col * n..(col + 1) * n];
                axpy_on(self.whitened[c], column, x, self.basis_support[col], n);
            }
        }
        self.rank += r;
        // The leading block consumed: a basis of `lead` columns, all inside it.
        if s == 0 && self.lead > 0 && self.rank == self.lead && n <= 64 {
            let outside = !below(self.lead);
            if (0..self.rank).all(|c| self.basis_support[c] & outside == 0) {
                self.start = self.lead;
                self.start_col = self.rank;
            }
        }
    }
}
