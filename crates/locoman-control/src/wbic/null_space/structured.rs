//! The structured path to the contact null space: every stance foot hangs from the floating
//! base by three DoFs of its own, so its rows of `J_c` are `[J_b | J_l]` (base | leg) and, with
//! `J_l` invertible, `null(J_c)` has the sparse basis `N`:
//! * six columns for the base's directions `e`, each stance leg following, `(e, −J_l⁻¹ J_b e)`;
//! * one unit column for every other DoF (swing legs, arms), in DoF order.
//!
//! Coordinates `0..6` are the base's, `6..m` the free DoFs'.
//! * `Z_k = N Tᵀ` with `Tᵀ T = (Nᵀ N)⁻¹`: the free columns are already orthonormal and
//!   orthogonal to the base's, so only the 6 × 6 block `I + Σ Cᵀ C` (`C = J_l⁻¹ J_b`) is
//!   whitened.
//! * `Z_d = N U⁻ᵀ D^{-1/2}` from `Nᵀ M N = U D Uᵀ` (unit upper `U`, eliminated from the last
//!   coordinate up). Distinct limbs do not couple in `M`, so the free coordinates keep `M`'s
//!   tree (a free DoF couples to its free ancestors and to the base block only) and the factor
//!   has no fill outside it: the same leaves-first elimination as the dynamics crate's
//!   tree-sparse factor, with the six base coordinates as the root block.
//! * `q̈_c = p − Z_d Z_dᵀ M p` from the particular solution `p` (base still, each stance leg
//!   `J_l p_l = −J̇_c q̇`): the `M`-orthogonal projection removes its null-space part.

use locoman_dynamics::algorithm::cholesky::dot4 as dot;
use locoman_dynamics::Data;
use locoman_model::Model;

use super::{ContactNullSpace, RowSupport};
use crate::wbic::contact_set::ContactSet;

/// The structured path's bound on a stance leg's Jacobian: `‖J_l⁻¹‖_F ≥ 1 / σ_min(J_l)`,
/// 1/m. Past it (a leg within about a centimetre of straight) the general path runs, whose
/// thresholds decide the rank.
const MAX_LEG_INVERSE_NORM: f64 = 100.0;

/// No coordinate.
const NONE: usize = usize::MAX;

/// The inverse of a 3 × 3 matrix (rows), if its determinant is not zero.
fn invert3(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]
    };
    let det = a[0][0] * c(0, 0) + a[0][1] * c(0, 1) + a[0][2] * c(0, 2);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    // inverse[i][j] = cofactor(j, i) / det.
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| c(j, i) / det)
    }))
}

/// The structured path's buffers.
#[derive(Debug, Clone)]
pub(super) struct Buffers {
    /// Stance contacts this tick, and each one's leg DoFs.
    count: usize,
    legs: [[usize; 3]; 4],
    /// `C = J_l⁻¹ J_b` of each stance foot, row-major 3 × 6.
    coupling: [[f64; 18]; 4],
    /// The particular solution `p`.
    particular: Vec<f64>,
    /// Per DoF: 1 + the stance contact whose leg it is, or 0.
    owner: Vec<usize>,
    /// Per DoF: its free coordinate, or [`NONE`].
    coord: Vec<usize>,
    /// Per free coordinate: its DoF, one past its free subtree, and 1 + the stance contact
    /// whose leg it hangs from (an arm on a stance leg), or 0.
    dof: Vec<usize>,
    subtree_end: Vec<usize>,
    hangs_from: Vec<usize>,
    /// `Nᵀ M N` (the entries the factor reads) and `U`, row-major `m × m`; `D^{-1/2}`.
    gram: Vec<f64>,
    upper: Vec<f64>,
    pivots: Vec<f64>,
    inv_sqrt_d: Vec<f64>,
    /// Scratch: `m` or `n` long.
    tmp: Vec<f64>,
    w: Vec<f64>,
    mp: Vec<f64>,
}

impl Buffers {
    pub fn new(n: usize) -> Self {
        Self {
            count: 0,
            legs: [[0; 3]; 4],
            coupling: [[0.0; 18]; 4],
            particular: vec![0.0; n],
            owner: vec![0; n],
            coord: vec![NONE; n],
            dof: vec![0; n],
            subtree_end: vec![0; n],
            hangs_from: vec![0; n],
            gram: vec![0.0; n * n],
            upper: vec![0.0; n * n],
            pivots: vec![0.0; n],
            inv_sqrt_d: vec![0.0; n],
            tmp: vec![0.0; n],
            w: vec![0.0; n],
            mp: vec![0.0; n],
        }
    }

    /// Row `r` of `N` on the base coordinates, for a base or stance-leg DoF.
    fn base_part(&self, base: usize, r: usize) -> [f64; 6] {
        if (base..base + 6).contains(&r) {
            std::array::from_fn(|j| if j == r - base { 1.0 } else { 0.0 })
        } else {
            let i = self.owner[r] - 1;
            let a = self.legs[i]
                .iter()
                .position(|&d| d == r)
                .expect("a leg DoF");
            std::array::from_fn(|j| -self.coupling[i][6 * a + j])
        }
    }
}

impl ContactNullSpace {
    /// The structured path (see the module doc); false, with nothing usable written, where it
    /// does not apply.
    pub(super) fn structured_path(
        &mut self,
        model: &Model,
        data: &Data,
        contacts: &ContactSet,
    ) -> bool {
        let Some(limbs) = self.limbs else {
            return false;
        };
        let (n, b) = (self.n, self.base);
        let s = &mut self.structured;
        // Each stance leg: C = J_l⁻¹ J_b and p_l = −J_l⁻¹ J̇_c q̇.
        s.count = contacts.count;
        s.owner.fill(0);
        s.particular.fill(0.0);
        for i in 0..contacts.count {
            let dofs = limbs[contacts.legs[i]];
            s.legs[i] = dofs;
            let jl: [[f64; 3]; 3] =
                std::array::from_fn(|a| std::array::from_fn(|c| contacts.jc[(3 * i + a, dofs[c])]));
            let Some(inv) = invert3(&jl) else {
                return false;
            };
            let norm2: f64 = inv.iter().flatten().map(|x| x * x).sum();
            if norm2.is_nan() || norm2 > MAX_LEG_INVERSE_NORM * MAX_LEG_INVERSE_NORM {
                return false;
            }
            for a in 0..3 {
                for j in 0..6 {
                    s.coupling[i][6 * a + j] = (0..3)
                        .map(|c| inv[a][c] * contacts.jc[(3 * i + c, b + j)])
                        .sum();
                }
                s.particular[dofs[a]] = -(0..3)
                    .map(|c| inv[a][c] * contacts.drift[3 * i + c])
                    .sum::<f64>();
                s.owner[dofs[a]] = i + 1;
            }
        }
        // The free coordinates, in DoF order (a free DoF's descendants are free: a stance
        // leg's DoFs are all of its foot's ancestors).
        s.coord.fill(NONE);
        let mut m = 6;
        for f in 0..n {
            if (b..b + 6).contains(&f) || s.owner[f] != 0 {
                continue;
            }
            s.coord[f] = m;
            s.dof[m] = f;
            s.subtree_end[m] = m + (model.dof_subtree_end[f] - f);
            s.hangs_from[m] = model.dof_ancestors[f]
                .iter()
                .map(|&a| s.owner[a])
                .find(|&o| o != 0)
                .unwrap_or(0);
            m += 1;
        }
        if !self.structured_factor(model, data, m) {
            return false;
        }
        self.structured_dynamic_basis(model, m);
        self.structured_particular(data, m);
        self.structured_kinematic_basis(m)
    }

    /// `Nᵀ M N` and its factor `U D Uᵀ`; false if a pivot is not positive.
    fn structured_factor(&mut self, model: &Model, data: &Data, m: usize) -> bool {
        let (n, b) = (self.n, self.base);
        let s = &mut self.structured;
        let mass = data.mass_matrix.as_slice();
        let mm = |r: usize, c: usize| mass[c * n + r];
        let g = &mut s.gram;
        // Base block: M_bb − Σ (K C + Cᵀ Kᵀ) + Σ Cᵀ A C, with K = M_{b,l}, A = M_{l,l}.
        for j in 0..6 {
            for jj in j..6 {
                g[j * m + jj] = mm(b + j, b + jj);
            }
        }
        for i in 0..s.count {
            let (dofs, c) = (s.legs[i], &s.coupling[i]);
            let mut kc = [[0.0; 6]; 6];
            let mut ac = [[0.0; 6]; 3];
            for (a, &da) in dofs.iter().enumerate() {
                for (j, kc_j) in kc.iter_mut().enumerate() {
                    let ka = mm(b + j, da);
                    for (x, cj) in kc_j.iter_mut().zip(&c[6 * a..6 * a + 6]) {
                        *x += ka * cj;
                    }
                }
                for (aa, &daa) in dofs.iter().enumerate() {
                    let maa = mm(da, daa);
                    for jj in 0..6 {
                        ac[a][jj] += maa * c[6 * aa + jj];
                    }
                }
            }
            for j in 0..6 {
                for jj in j..6 {
                    let cac: f64 = (0..3).map(|a| c[6 * a + j] * ac[a][jj]).sum();
                    g[j * m + jj] += cac - kc[j][jj] - kc[jj][j];
                }
            }
        }
        // Base–free and free–free (free ancestors) entries.
        for col in 6..m {
            let f = s.dof[col];
            let leg = s.hangs_from[col];
            for j in 0..6 {
                let mut x = mm(b + j, f);
                if leg != 0 {
                    let (dofs, c) = (s.legs[leg - 1], &s.coupling[leg - 1]);
                    x -= (0..3).map(|a| c[6 * a + j] * mm(dofs[a], f)).sum::<f64>();
                }
                g[j * m + col] = x;
            }
            g[col * m + col] = mm(f, f);
            for &a in &model.dof_ancestors[f] {
                let ca = s.coord[a];
                if ca == NONE {
                    break;
                }
                g[ca * m + col] = mm(a, f);
            }
        }
        // U D Uᵀ from the last coordinate up; a free coordinate's descendants are its free
        // subtree, a base coordinate's every later one.
        let (u, d, tmp) = (&mut s.upper, &mut s.pivots, &mut s.tmp);
        for j in (0..m).rev() {
            let (lo, hi) = (j + 1, if j >= 6 { s.subtree_end[j] } else { m });
            let mut dj = g[j * m + j];
            for k in lo..hi {
                let t = u[j * m + k] * d[k];
                tmp[k] = t;
                dj -= u[j * m + k] * t;
            }
            if dj.is_nan() || dj <= 0.0 || dj.is_infinite() {
                return false;
            }
            d[j] = dj;
            s.inv_sqrt_d[j] = 1.0 / dj.sqrt();
            let inv = 1.0 / dj;
            let set = |i: usize, u: &mut [f64]| {
                let dotted = dot(&u[i * m + lo..i * m + hi], &tmp[lo..hi]);
                u[i * m + j] = (g[i * m + j] - dotted) * inv;
            };
            if j >= 6 {
                for &a in &model.dof_ancestors[s.dof[j]] {
                    let ca = s.coord[a];
                    if ca == NONE {
                        break;
                    }
                    set(ca, u);
                }
                // The six base rows at once: one pass over the subtree, six sums.
                let mut dotted = [0.0f64; 6];
                for (k, t) in tmp.iter().enumerate().take(hi).skip(lo) {
                    for (i, acc) in dotted.iter_mut().enumerate() {
                        *acc += u[i * m + k] * t;
                    }
                }
                for (i, acc) in dotted.iter().enumerate() {
                    u[i * m + j] = (g[i * m + j] - acc) * inv;
                }
            } else {
                for i in 0..j {
                    set(i, u);
                }
            }
        }
        true
    }

    /// `Z_d = N U⁻ᵀ D^{-1/2}`, row by row: `U w = N_rᵀ` from the row's last nonzero up (only
    /// each row's support is written).
    fn structured_dynamic_basis(&mut self, model: &Model, m: usize) {
        let (n, b) = (self.n, self.base);
        let s = &mut self.structured;
        let zd = &mut self.dynamic;
        zd.m = m;
        zd.block = 6;
        let u = &s.upper;
        // U's base block (unit upper) and D^{-1/2} there, as arrays: the base coordinates'
        // back-substitution is the same 6 × 6 one in every row.
        let u6: [[f64; 6]; 6] = std::array::from_fn(|i| std::array::from_fn(|k| u[i * m + k]));
        let sd6: [f64; 6] = std::array::from_fn(|i| s.inv_sqrt_d[i]);
        // w_i = x_i − Σ_{k > i} U_ik w_k over the base block, then scaled.
        let base_block = |x: [f64; 6], row: &mut [f64]| {
            let mut w = [0.0f64; 6];
            for i in (0..6).rev() {
                let mut v = x[i];
                for k in i + 1..6 {
                    v -= u6[i][k] * w[k];
                }
                w[i] = v;
            }
            for (z, (wi, sd)) in row[..6].iter_mut().zip(w.iter().zip(&sd6)) {
                *z = wi * sd;
            }
        };
        for r in 0..n {
            let row = &mut zd.values[r * m..(r + 1) * m];
            let c = s.coord[r];
            if c == NONE {
                // A base or stance-leg DoF: N_r lives on the base coordinates.
                base_block(s.base_part(b, r), row);
                zd.support[r] = RowSupport {
                    lead: 6,
                    span: (0, 0),
                };
                continue;
            }
            // A free DoF: w on its free ancestors (nearest first) and the base coordinates,
            // zero elsewhere. Only the row's support (`0..6`, `lo..=c`) is written and read:
            // its storage may hold another layout's values from an earlier tick (another `m`,
            // or the general path's dense rows).
            let lo = model.dof_ancestors[r]
                .iter()
                .map(|&a| s.coord[a])
                .take_while(|&ca| ca != NONE)
                .last()
                .unwrap_or(c);
            row[..6].fill(0.0);
            row[lo..c].fill(0.0);
            row[c] = 1.0;
            for &a in &model.dof_ancestors[r] {
                let ca = s.coord[a];
                if ca == NONE {
                    break;
                }
                row[ca] = -dot(&u[ca * m + ca + 1..ca * m + c + 1], &row[ca + 1..c + 1]);
            }
            // The base coordinates: the limb's part of the six sums in one pass, then the
            // base block's back-substitution.
            let mut limb = [0.0f64; 6];
            for (k, w) in row.iter().enumerate().take(c + 1).skip(lo) {
                for (i, acc) in limb.iter_mut().enumerate() {
                    *acc += u[i * m + k] * w;
                }
            }
            for (z, sd) in row[lo..c + 1].iter_mut().zip(&s.inv_sqrt_d[lo..c + 1]) {
                *z *= sd;
            }
            base_block(limb.map(|v| -v), row);
            zd.support[r] = RowSupport {
                lead: 6,
                span: (lo, c + 1),
            };
        }
    }

    /// `q̈_c = p − Z_d Z_dᵀ M p`, with `Z_dᵀ M p = D^{-1/2} U⁻¹ Nᵀ M p`.
    fn structured_particular(&mut self, data: &Data, m: usize) {
        let (n, b) = (self.n, self.base);
        let s = &mut self.structured;
        let mass = data.mass_matrix.as_slice();
        // M p (p lives on the stance legs).
        s.mp.fill(0.0);
        for dofs in &s.legs[..s.count] {
            for &d in dofs {
                let p = s.particular[d];
                for (y, x) in s.mp.iter_mut().zip(&mass[d * n..(d + 1) * n]) {
                    *y += p * x;
                }
            }
        }
        // x = Nᵀ M p, then w = U⁻¹ x.
        let w = &mut s.w;
        for j in 0..6 {
            let mut x = s.mp[b + j];
            for (dofs, c) in s.legs[..s.count].iter().zip(&s.coupling) {
                x -= (0..3).map(|a| c[6 * a + j] * s.mp[dofs[a]]).sum::<f64>();
            }
            w[j] = x;
        }
        for (x, &f) in w[6..m].iter_mut().zip(&s.dof[6..m]) {
            *x = s.mp[f];
        }
        let u = &s.upper;
        for i in (0..m).rev() {
            let hi = if i >= 6 { s.subtree_end[i] } else { m };
            w[i] -= dot(&u[i * m + i + 1..i * m + hi], &w[i + 1..hi]);
        }
        for (x, sd) in w[..m].iter_mut().zip(&s.inv_sqrt_d) {
            *x *= sd;
        }
        self.dynamic.times([&w[..m]], [&mut self.ddq_c]);
        for (a, p) in self.ddq_c.iter_mut().zip(&s.particular) {
            *a = p - *a;
        }
    }

    /// `Z_k`: the base columns whitened by `I + Σ Cᵀ C`, the free ones as they are; false if
    /// that block is not positive definite (it is at least `I`).
    fn structured_kinematic_basis(&mut self, m: usize) -> bool {
        let (n, b) = (self.n, self.base);
        let s = &self.structured;
        let gram = &mut self.whitener.gram;
        for j in 0..6 {
            for jj in j..6 {
                let mut g = if j == jj { 1.0 } else { 0.0 };
                for c in &s.coupling[..s.count] {
                    g += (0..3).map(|a| c[6 * a + j] * c[6 * a + jj]).sum::<f64>();
                }
                gram[(j, jj)] = g;
                gram[(jj, j)] = g;
            }
        }
        if self.whitener.factor(6, true) != 6 {
            return false;
        }
        let t = &self.whitener.t;
        let t6: [[f64; 6]; 6] = std::array::from_fn(|k| std::array::from_fn(|j| t[(k, j)]));
        let zk = &mut self.kinematic;
        zk.m = m;
        zk.block = 6;
        for r in 0..n {
            let row = &mut zk.values[r * m..(r + 1) * m];
            let c = s.coord[r];
            if c == NONE {
                let x = s.base_part(b, r);
                for (z, tk) in row[..6].iter_mut().zip(&t6) {
                    *z = x.iter().zip(tk).map(|(a, b)| a * b).sum();
                }
                zk.support[r] = RowSupport {
                    lead: 6,
                    span: (0, 0),
                };
            } else {
                row[c] = 1.0;
                zk.support[r] = RowSupport {
                    lead: 0,
                    span: (c, c + 1),
                };
            }
        }
        true
    }
}
