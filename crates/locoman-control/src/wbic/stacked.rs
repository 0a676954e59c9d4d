//! Stage 4's shortcut: a task stack whose every level keeps full rank, solved at once.
//!
//! When every level's projected rows `J_pre` keep full row rank (no singular value is cut),
//! the prioritised solution is the minimum-norm solution of the whole stack `A x = t`: each
//! level is then met exactly, and each level's step lies in the row space of the rows so far,
//! so `x = Aᵀ (A Aᵀ)⁻¹ t` whatever the order. One Cholesky factor `A Aᵀ = L Lᵀ`, its rows in
//! priority order, also certifies the ranks: its diagonal block `L_ii` is the Cholesky factor
//! of level `i`'s projected Gram matrix `J_pre J_preᵀ` (the Schur complement of the levels
//! above), the very matrix [`Whitener::factor`](super::pinv::Whitener::factor) judges. Each
//! level passes here by the whitener's own fast-path test, `1 / ‖L_ii⁻¹‖_F²` (a lower bound of
//! its smallest eigenvalue) over the cut for `trace(J_pre J_preᵀ) = ‖L_ii‖_F²`; if one does
//! not, the level-by-level hierarchy ([`super::levels::Levels`]) runs instead, with its
//! thresholds. So the results are the hierarchy's to round-off (`tests/recorded_states.rs`),
//! in one factorisation of a `p × p` matrix (`p` the stack's rows) in place of one
//! projection, Gram matrix, whitener and basis update per level.

use super::pinv::keeps_every_eigenvalue;
use super::short_vectors::{axpy_on, below, dot, dot_on, Support};

/// Most levels of one stack (the joint-limit task and five regular tasks).
const MAX_LEVELS: usize = 8;
/// Most solutions of one [`Stacked::solve`] (the kinematic levels' `Δq` and `q̇`).
pub(super) const MAX_SOLUTIONS: usize = 2;

/// A stack of task rows in `m` coordinates, the Cholesky factor of their Gram matrix, and
/// the solutions it gives.
///
/// The factor keeps the stack's sparsity. Rows fall into groups that share no coordinate
/// (after the leading block, below), whose Gram matrix is block diagonal, so each group is
/// factored alone. And when the leading levels are square on a leading block of coordinates
/// (the torso's six rows on the base's six coordinates of the contact null space), they fix
/// those coordinates: the later levels' projected rows are their rows without them, and their
/// targets lose what the leading solution already does (`t − A x_lead`). The two limbs of a
/// trot, or the two arms of bimanual manipulation, are then separate small stacks.
#[derive(Debug, Clone)]
pub(super) struct Stacked {
    /// Coordinates of the current stack (at most `m_max`), and room for rows.
    m: usize,
    m_max: usize,
    p_max: usize,
    /// The rows `A`, row `r` at `r * m_max`, and where each may be nonzero.
    rows: Vec<f64>,
    support: Vec<Support>,
    /// Per row: its level, and where its projected row may be nonzero.
    level: Vec<usize>,
    projected: Vec<Support>,
    /// The rows in factor order: by group, each group in priority order; group `g` holds
    /// `order[group_start[g]..group_start[g + 1]]`, and the first group is the leading
    /// block's when `lead > 0`.
    order: Vec<usize>,
    group_start: Vec<usize>,
    groups: usize,
    /// Rows of the leading levels that fix the leading block of coordinates (0: none).
    lead: usize,
    /// Per group, the coordinates its rows touch (scratch while grouping).
    group_support: Vec<Support>,
    /// `L`, row-major by factor order (row `q` at `q * p_max`, entries of its own group's
    /// columns only), and `1 / L[q, q]`.
    factor: Vec<f64>,
    inv_diag: Vec<f64>,
    /// The rows factored.
    p: usize,
    /// Per level, `‖L_ii‖_F²` and `‖L_ii⁻¹‖_F²` summed over the groups.
    trace: [f64; MAX_LEVELS],
    inverse_norm2: [f64; MAX_LEVELS],
    /// One column of a diagonal block's inverse; `(A Aᵀ)⁻¹ t` of each solution, in factor
    /// order (`p_max` each).
    column: Vec<f64>,
    w: Vec<f64>,
}

impl Stacked {
    /// Buffers for stacks of up to `p_max` rows in up to `m_max` coordinates.
    pub fn new(p_max: usize, m_max: usize) -> Self {
        Self {
            m: m_max,
            m_max,
            p_max,
            rows: vec![0.0; p_max * m_max],
            support: vec![0; p_max],
            level: vec![0; p_max],
            projected: vec![0; p_max],
            order: vec![0; p_max],
            group_start: vec![0; p_max + 2],
            groups: 0,
            lead: 0,
            group_support: vec![0; p_max + 1],
            factor: vec![0.0; p_max * p_max],
            inv_diag: vec![0.0; p_max],
            p: 0,
            trace: [0.0; MAX_LEVELS],
            inverse_norm2: [0.0; MAX_LEVELS],
            column: vec![0.0; p_max],
            w: vec![0.0; MAX_SOLUTIONS * p_max],
        }
    }

    /// Starts a stack in `m` coordinates.
    pub fn reset(&mut self, m: usize) {
        assert!(m <= self.m_max, "dimension {m} over {}", self.m_max);
        self.m = m;
        self.p = 0;
    }

    /// Row `r` of the stack (`m` entries), to fill, and its support to set.
    pub fn row_mut(&mut self, r: usize) -> (&mut [f64], &mut Support) {
        let at = r * self.m_max;
        (&mut self.rows[at..at + self.m], &mut self.support[r])
    }

    /// Row `r` of the stack (`m` entries).
    pub fn row(&self, r: usize) -> &[f64] {
        let at = r * self.m_max;
        &self.rows[at..at + self.m]
    }

    /// Factors the Gram matrix of the stack's first rows, whose levels have the sizes `levels`
    /// in priority order, where the first `block` coordinates may be a leading block (see
    /// the type's doc; 0: none); `squared_singular`: the kinematic thresholds, else the
    /// dynamically consistent ones (see [`super::pinv::eigenvalue_cut`]). True when every level keeps full
    /// rank by the certificate of the module doc; false otherwise (nothing is solved then).
    pub fn factor(
        &mut self,
        levels: impl Iterator<Item = usize>,
        squared_singular: bool,
        block: usize,
    ) -> bool {
        // Levels of each row; the leading levels that are square on the block.
        let mut p = 0;
        let mut count = 0;
        self.lead = 0;
        let inside = below(block);
        let mut lead_open = block > 0 && self.m <= 64;
        for k in levels {
            if count == MAX_LEVELS || p + k > self.m || p + k > self.p_max {
                return false;
            }
            self.level[p..p + k].fill(count);
            if lead_open {
                if self.support[p..p + k].iter().all(|s| s & !inside == 0) {
                    if p + k == block {
                        self.lead = block;
                        lead_open = false;
                    }
                } else {
                    lead_open = false;
                }
            }
            p += k;
            count += 1;
        }
        self.trace[..count].fill(0.0);
        self.inverse_norm2[..count].fill(0.0);
        // Groups: the leading block's rows, then the others by shared coordinates.
        let lead = self.lead;
        self.groups = 0;
        if lead > 0 {
            self.group_support[0] = inside;
            self.groups = 1;
        }
        let first_free = self.groups;
        let outside = if lead > 0 { !inside } else { Support::MAX };
        for (r, (projected, &support)) in self.projected[..p]
            .iter_mut()
            .zip(&self.support[..p])
            .enumerate()
        {
            *projected = if r < lead { support } else { support & outside };
        }
        // The other rows' groups: the coordinates of each set of rows that share some, grown
        // row by row (a row that meets several groups joins them into one). A row without
        // coordinates has lost its rank.
        let mut groups = 0;
        for &projected in &self.projected[lead..p] {
            let mut joined = projected;
            if joined == 0 {
                return false;
            }
            let mut g = first_free;
            while g < first_free + groups {
                if self.group_support[g] & joined != 0 {
                    joined |= self.group_support[g];
                    groups -= 1;
                    self.group_support[g] = self.group_support[first_free + groups];
                } else {
                    g += 1;
                }
            }
            self.group_support[first_free + groups] = joined;
            groups += 1;
        }
        self.groups = first_free + groups;
        // Factor order: the lead rows, then each group's rows in priority order.
        for (q, slot) in self.order[..lead].iter_mut().enumerate() {
            *slot = q;
        }
        self.group_start[0] = 0;
        let mut q = lead;
        for g in first_free..self.groups {
            self.group_start[g] = q;
            for (r, &projected) in self.projected[..p].iter().enumerate().skip(lead) {
                if projected & self.group_support[g] != 0 {
                    self.order[q] = r;
                    q += 1;
                }
            }
        }
        self.group_start[self.groups] = q;
        for g in 0..self.groups {
            if !self.factor_group(self.group_start[g], self.group_start[g + 1]) {
                return false;
            }
        }
        let certified = (0..count).all(|l| {
            keeps_every_eigenvalue(self.trace[l], self.inverse_norm2[l], squared_singular)
        });
        self.p = p;
        certified
    }

    /// The Cholesky factor of one group's Gram matrix (factor positions `gs..ge`, over the
    /// rows' projected supports), and each of its levels' share of the certificate; false if
    /// a pivot is not positive.
    fn factor_group(&mut self, gs: usize, ge: usize) -> bool {
        let (m, mm, pm) = (self.m, self.m_max, self.p_max);
        for q in gs..ge {
            let r = self.order[q];
            let (row_r, support_r) = (&self.rows[r * mm..r * mm + m], self.projected[r]);
            for q2 in gs..=q {
                let r2 = self.order[q2];
                let overlap = support_r & self.projected[r2];
                let gram = if overlap == 0 {
                    0.0
                } else {
                    dot_on(row_r, &self.rows[r2 * mm..r2 * mm + m], overlap, m)
                };
                let s = gram
                    - dot(
                        &self.factor[q * pm + gs..q * pm + q2],
                        &self.factor[q2 * pm + gs..q2 * pm + q2],
                    );
                if q == q2 {
                    if s.is_nan() || s <= 0.0 {
                        return false;
                    }
                    let d = s.sqrt();
                    self.factor[q * pm + q] = d;
                    self.inv_diag[q] = 1.0 / d;
                } else {
                    self.factor[q * pm + q2] = s * self.inv_diag[q2];
                }
            }
        }
        // Each level's diagonal block (a run of the group's order).
        let mut start = gs;
        while start < ge {
            let level = self.level[self.order[start]];
            let mut end = start + 1;
            while end < ge && self.level[self.order[end]] == level {
                end += 1;
            }
            let (trace, frob2) = self.block_norms(start, end);
            self.trace[level] += trace;
            self.inverse_norm2[level] += frob2;
            start = end;
        }
        true
    }

    /// `‖L_bb‖_F²` and `‖L_bb⁻¹‖_F²` of the diagonal block `start..end` of `L`.
    fn block_norms(&mut self, start: usize, end: usize) -> (f64, f64) {
        let pm = self.p_max;
        let trace: f64 = (start..end)
            .map(|i| {
                dot(
                    &self.factor[i * pm + start..=i * pm + i],
                    &self.factor[i * pm + start..=i * pm + i],
                )
            })
            .sum();
        // L_bb⁻¹ column by column: L_bb x = e_c.
        let mut frob2 = 0.0;
        for c in start..end {
            let col = &mut self.column;
            col[c] = self.inv_diag[c];
            frob2 += col[c] * col[c];
            for i in c + 1..end {
                let s = dot(&self.factor[i * pm + c..i * pm + i], &col[c..i]);
                col[i] = -s * self.inv_diag[i];
                frob2 += col[i] * col[i];
            }
        }
        (trace, frob2)
    }

    /// `x = Aᵀ (A Aᵀ)⁻¹ t` for the rows factored, for each of up to [`MAX_SOLUTIONS`] pairs
    /// (`t`: one target per row; `x`: `m` entries).
    pub fn solve<const R: usize>(&mut self, targets: [&[f64]; R], mut solutions: [&mut [f64]; R]) {
        assert!(
            R <= MAX_SOLUTIONS,
            "{R} solutions at once, over {MAX_SOLUTIONS}"
        );
        let (m, mm, pm) = (self.m, self.m_max, self.p_max);
        for x in solutions.iter_mut() {
            x[..m].fill(0.0);
        }
        for g in 0..self.groups {
            let (gs, ge) = (self.group_start[g], self.group_start[g + 1]);
            // The targets, less what the leading block's solution does (zero in the first
            // group), then L z = t and Lᵀ w = z within the group.
            for q in gs..ge {
                let r = self.order[q];
                let row = &self.rows[r * mm..r * mm + m];
                let lower = &self.factor[q * pm + gs..q * pm + q];
                let fixed = self.support[r] & !self.projected[r];
                for (i, (t, x)) in targets.iter().zip(&solutions).enumerate() {
                    let w = &mut self.w[i * pm..(i + 1) * pm];
                    let done = if self.lead > 0 && g > 0 {
                        dot_on(row, x, fixed, m)
                    } else {
                        0.0
                    };
                    w[q] = (t[r] - done - dot(lower, &w[gs..q])) * self.inv_diag[q];
                }
            }
            for i in 0..R {
                let w = &mut self.w[i * pm..(i + 1) * pm];
                for q in (gs..ge).rev() {
                    w[q] *= self.inv_diag[q];
                    let wq = w[q];
                    for (wj, l) in w[gs..q]
                        .iter_mut()
                        .zip(&self.factor[q * pm + gs..q * pm + q])
                    {
                        *wj -= l * wq;
                    }
                }
            }
            for q in gs..ge {
                let r = self.order[q];
                let (row, support) = (&self.rows[r * mm..r * mm + m], self.projected[r]);
                for (i, x) in solutions.iter_mut().enumerate() {
                    axpy_on(self.w[i * pm + q], row, x, support, m);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wbic::levels::Levels;
    use crate::wbic::short_vectors::support_of;
    use proptest::prelude::*;

    proptest! {
        /// Against the level-by-level hierarchy on random full-rank and rank-deficient stacks:
        /// the same solutions where it certifies every level, and a refusal where a level
        /// loses rank.
        #[test]
        fn the_stack_solves_as_the_hierarchy(
            entries in proptest::collection::vec(-1.0f64..1.0, 18 * 18),
            targets in proptest::collection::vec(-1.0f64..1.0, 18),
            m in 12usize..=18,
            sparse in any::<bool>(),
            repeat in any::<bool>(),
            squared_singular in any::<bool>(),
        ) {
            let levels = [3usize, 3, 6, 3, 3];
            let mut p = 0;
            let sizes: Vec<usize> = levels
                .iter()
                .map_while(|&k| (p + k <= m).then(|| { p += k; k }))
                .collect();
            let mut row = |r: usize| -> Vec<f64> {
                let mut v: Vec<f64> = entries[r * 18..r * 18 + m].to_vec();
                if sparse {
                    // The first six rows on the first six coordinates (a leading block); later
                    // rows on those and a stretch of their own (limbs apart).
                    for (c, x) in v.iter_mut().enumerate() {
                        if c >= 6 && (r < 6 || (c - 6) / 6 != (r - 6) / 6) {
                            *x = 0.0;
                        }
                    }
                }
                v
            };
            let mut rows: Vec<Vec<f64>> = (0..p).map(&mut row).collect();
            if repeat {
                // The last row repeats the first: the last level loses rank.
                rows[p - 1] = rows[0].clone();
            }
            let mut stacked = Stacked::new(24, 24);
            stacked.reset(m);
            for (r, v) in rows.iter().enumerate() {
                let (out, support) = stacked.row_mut(r);
                out.copy_from_slice(v);
                *support = support_of(v);
            }
            let mut levels = Levels::new(24, 24, squared_singular);
            levels.reset(m, 0);
            let mut expected = vec![0.0; m];
            let mut start = 0;
            for &k in &sizes {
                for a in 0..k {
                    levels.row_mut(a).copy_from_slice(&rows[start + a]);
                }
                levels.solve(k, [&targets[start..start + k]], [&mut expected[..]]);
                start += k;
            }
            let certified = stacked.factor(sizes.iter().copied(), squared_singular, 6);
            if repeat {
                prop_assert!(!certified);
            } else if certified {
                let mut x = vec![0.0; m];
                stacked.solve([&targets[..p]], [&mut x[..]]);
                let scale = expected.iter().fold(1.0f64, |s, v| s.max(v.abs()));
                for (a, b) in x.iter().zip(&expected) {
                    prop_assert!((a - b).abs() < 1e-8 * scale, "{a} vs {b}");
                }
            }
        }
    }
}
