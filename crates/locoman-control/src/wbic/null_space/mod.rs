//! Stage 4, first step: the contact level of the hierarchy as a basis of its null space.
//!
//! The stance feet must not move (`J_c Δq = 0`, `J_c q̇ = 0`, `J_c q̈ = −J̇_c q̇`), so every
//! task level below works inside `null(J_c)`. This module gives that space two orthonormal
//! bases and the contact level's own acceleration:
//! * `Z_k` (`n × m_k`, `Z_kᵀ Z_k = I`) for the kinematic levels: `J N_c = J Z_k Z_kᵀ`;
//! * `Z_d` (`n × m_d`, `Z_dᵀ M Z_d = I`) for the dynamic levels: below the contacts the
//!   dynamically consistent `J_pre M⁻¹ J_preᵀ` is `(J Z_d)(J Z_d)ᵀ`, so those levels are a
//!   Euclidean hierarchy on `J Z_d`, and `q̈ = q̈_c + Z_d y`;
//! * `q̈_c`, the least-`M`-norm acceleration that keeps the feet still,
//!   `M⁻¹ J_cᵀ (J_c M⁻¹ J_cᵀ)⁺ (−J̇_c q̇)`.
//!
//! A task row then costs one sparse row times `Z` instead of a projection against the 3–12
//! contact rows, in both hierarchies, and the dynamic rows need no half-solve with the factor
//! of `M`. Any orthonormal basis of the same space gives the same Gram matrices below, so the
//! results are the projector form's to round-off (`tests/recorded_states.rs`).
//!
//! Two ways to the bases:
//! * **structured** (`structured.rs`), when every stance foot hangs from the floating base by
//!   three DoFs of its own (a quadruped's legs) and each stance leg is well conditioned: the
//!   sparse basis `(e, −J_l⁻¹ J_b e)` (the base moving, the stance legs following) plus every
//!   other DoF alone, and the tree structure of `M` for `Z_d`;
//! * **general** (`general.rs`), for any other contact Jacobian or a leg near its singularity:
//!   the contact rows' orthonormal basis with the kinematic thresholds, its complement, and
//!   `q̈_c` from the contact level in `M`-orthonormal coordinates.

mod general;
mod structured;

use locoman_dynamics::Data;
use locoman_model::{FrameIndex, Model};

use super::contact_set::ContactSet;
use super::levels::Levels;
use super::pinv::Whitener;
use super::short_vectors::{axpy, axpy_lead, below, dot, dot_lead, Support, ALL};

/// Where a row of `Z` may be nonzero: columns `0..lead` and `span.0..span.1`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct RowSupport {
    pub lead: usize,
    pub span: (usize, usize),
}

/// A basis of the contact null space, row-major `n × m` (row `r` at `r * m`), with the
/// support of each row: entries outside it are zero and may hold anything in `values`.
#[derive(Debug, Clone)]
pub(super) struct Basis {
    /// Columns.
    pub m: usize,
    /// The first `block` columns are the base's coordinates: the rows of the base's own DoFs
    /// are zero past them (0: no such block).
    pub block: usize,
    pub values: Vec<f64>,
    pub support: Vec<RowSupport>,
}

impl Basis {
    fn new(n: usize) -> Self {
        Self {
            m: 0,
            block: 0,
            values: vec![0.0; n * n],
            support: vec![RowSupport::default(); n],
        }
    }

    /// `out = Σ v Z[j, ..]` over the nonzeros `(j, v)` of a row (`m` entries); returns where
    /// `out` may be nonzero.
    pub fn row_times(&self, nonzeros: &[(usize, f64)], out: &mut [f64]) -> Support {
        let m = self.m;
        out[..m].fill(0.0);
        let mut support = 0;
        for &(j, v) in nonzeros {
            let row = &self.values[j * m..(j + 1) * m];
            let RowSupport { lead, span } = self.support[j];
            axpy_lead(v, row, out, lead);
            axpy(v, &row[span.0..span.1], &mut out[span.0..span.1]);
            support |= below(lead) | (below(span.1) & !below(span.0));
        }
        if m > 64 {
            ALL
        } else {
            support
        }
    }

    /// `out = Z x` (`n` entries) for each pair, in one pass over `Z`.
    pub fn times<const R: usize>(&self, xs: [&[f64]; R], mut outs: [&mut [f64]; R]) {
        let m = self.m;
        let n = outs.iter().map(|o| o.len()).min().unwrap_or(0);
        for r in 0..n {
            let row = &self.values[r * m..(r + 1) * m];
            let RowSupport { lead, span } = self.support[r];
            let (lo, hi) = span;
            for (x, out) in xs.iter().zip(outs.iter_mut()) {
                out[r] = dot_lead(row, x, lead) + dot(&row[lo..hi], &x[lo..hi]);
            }
        }
    }

    /// The dense `n × m` matrix (zeros outside the supports).
    #[cfg(test)]
    pub fn to_matrix(&self, n: usize) -> nalgebra::DMatrix<f64> {
        let m = self.m;
        nalgebra::DMatrix::from_fn(n, m, |r, c| {
            let RowSupport { lead, span } = self.support[r];
            if c < lead || (span.0..span.1).contains(&c) {
                self.values[r * m + c]
            } else {
                0.0
            }
        })
    }

    /// Every entry may be nonzero.
    fn dense(&mut self, n: usize, m: usize) {
        self.m = m;
        self.block = 0;
        self.support[..n].fill(RowSupport {
            lead: m,
            span: (0, 0),
        });
    }
}

/// The contact null space of one tick (see the module doc); every buffer sized once.
#[derive(Debug, Clone)]
pub(super) struct ContactNullSpace {
    n: usize,
    /// First velocity index of the floating base's six DoFs.
    base: usize,
    /// Per foot (FR, FL, RR, RL), the three DoFs between it and the base, when every foot
    /// hangs by three DoFs of its own (the structured path).
    limbs: Option<[[usize; 3]; 4]>,
    /// `Z_k`.
    pub kinematic: Basis,
    /// `Z_d`.
    pub dynamic: Basis,
    /// `q̈_c` (base in the base frame, like `q̈`).
    pub ddq_c: Vec<f64>,
    /// The general path's basis `N` (row-major, `m` columns) and buffers.
    general: general::Buffers,
    /// The structured path's buffers.
    structured: structured::Buffers,
    whitener: Whitener,
}

impl ContactNullSpace {
    /// Buffers for `model`; the structured path is there when each of `feet`'s frames hangs
    /// from the floating base by three one-DoF joints of its own.
    pub fn new(model: &Model, feet: &[FrameIndex; 4]) -> Self {
        let n = model.nv;
        let base = model.joint(model.free_flyers[0]).idx_v;
        let limb = |frame: FrameIndex| -> Option<[usize; 3]> {
            let joint = model.joint(model.frames[frame].parent_joint);
            let last = joint.idx_v + joint.kind.nv() - 1;
            let mut dofs: Vec<usize> = model.dof_ancestors[last]
                .iter()
                .copied()
                .chain([last])
                .filter(|d| !(base..base + 6).contains(d))
                .collect();
            dofs.sort_unstable();
            dofs.try_into().ok()
        };
        let limbs: Option<Vec<[usize; 3]>> = feet.iter().map(|f| limb(*f)).collect();
        let limbs = limbs
            .and_then(|l| <[[usize; 3]; 4]>::try_from(l).ok())
            .filter(|l| {
                let mut all: Vec<usize> = l.iter().flatten().copied().collect();
                all.sort_unstable();
                all.windows(2).all(|w| w[0] != w[1])
            });
        Self {
            n,
            base,
            limbs,
            kinematic: Basis::new(n),
            dynamic: Basis::new(n),
            ddq_c: vec![0.0; n],
            general: general::Buffers::new(n),
            structured: structured::Buffers::new(n),
            whitener: Whitener::new(n),
        }
    }

    /// `Z_k`, `Z_d` and `q̈_c` of this tick's contacts. `kinematic` and `dynamic` are the
    /// hierarchy's level buffers, which the general path borrows for the contact level.
    pub fn compute(
        &mut self,
        model: &Model,
        data: &Data,
        contacts: &ContactSet,
        kinematic: &mut Levels,
        dynamic: &mut Levels,
    ) {
        if !self.structured_path(model, data, contacts) {
            self.general_path(model, data, contacts, kinematic, dynamic);
        }
    }
}

#[cfg(test)]
mod tests;
