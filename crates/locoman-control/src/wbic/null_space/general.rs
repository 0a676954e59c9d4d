//! The general path to the contact null space, for any contact Jacobian: the contact rows'
//! orthonormal row basis `B` from [`Levels`] with the kinematic thresholds (so a rank the
//! pseudo-inverse drops is dropped here too), its orthonormal complement `Z_k` by pivoted
//! Gram–Schmidt, `Z_d = Z_k Tᵀ` with `Tᵀ T = (Z_kᵀ M Z_k)⁺`, and `q̈_c` from the contact level
//! in `M`-orthonormal coordinates (`q̈ = U⁻ᵀ D^{-1/2} y` with the tree-sparse factor
//! `M = U D Uᵀ`, one half-solve per row). Its dynamic null space is the kinematic one,
//! `M`-orthonormalised: the two differ only where the kinematic and the dynamically
//! consistent thresholds keep different ranks.

use locoman_dynamics::algorithm::cholesky::{self, dot4 as dot};
use locoman_dynamics::Data;
use locoman_model::Model;

use super::ContactNullSpace;
use crate::wbic::contact_set::ContactSet;
use crate::wbic::levels::Levels;
use crate::wbic::short_vectors::axpy;

/// The general path's buffers.
#[derive(Debug, Clone)]
pub(super) struct Buffers {
    /// Complement columns, column-major `n × m`; then `M Z_k`.
    columns: Vec<f64>,
    /// Each DoF's squared distance to the span so far.
    residual: Vec<f64>,
    /// `D^{-1/2}`.
    inv_sqrt_d: Vec<f64>,
    /// The contact level's targets.
    targets: Vec<f64>,
}

impl Buffers {
    pub fn new(n: usize) -> Self {
        Self {
            columns: vec![0.0; n * n],
            residual: vec![0.0; n],
            inv_sqrt_d: vec![0.0; n],
            targets: vec![0.0; 12],
        }
    }
}

impl ContactNullSpace {
    /// The general path (see the module doc).
    pub(super) fn general_path(
        &mut self,
        model: &Model,
        data: &Data,
        contacts: &ContactSet,
        kinematic: &mut Levels,
        dynamic: &mut Levels,
    ) {
        let (n, k) = (self.n, 3 * contacts.count);
        let buffers = &mut self.general;
        // The contact rows' orthonormal basis B.
        kinematic.reset(n, 0);
        for a in 0..k {
            kinematic.set_row(a, contacts.jc.row(a).iter());
        }
        kinematic.solve(k, [], []);
        let r = kinematic.rank;
        // Its complement by Gram–Schmidt, each time on the unit vector that keeps the most of
        // its length (at least (n − r − s) / n of it at step s), orthogonalised twice.
        let residual = &mut buffers.residual;
        for (j, res) in residual.iter_mut().enumerate() {
            *res = 1.0
                - (0..r)
                    .map(|c| kinematic.basis_column(c)[j].powi(2))
                    .sum::<f64>();
        }
        let columns = &mut buffers.columns;
        let mut m = 0;
        while r + m < n {
            let (j, best) =
                residual
                    .iter()
                    .enumerate()
                    .fold(
                        (0, f64::NEG_INFINITY),
                        |acc, (j, &x)| {
                            if x > acc.1 {
                                (j, x)
                            } else {
                                acc
                            }
                        },
                    );
            if best <= 1e-9 {
                break;
            }
            let (done, rest) = columns.split_at_mut(m * n);
            let v = &mut rest[..n];
            v.fill(0.0);
            v[j] = 1.0;
            for _ in 0..2 {
                for c in 0..r {
                    let q = kinematic.basis_column(c);
                    axpy(-dot(q, v), q, v);
                }
                for q in done.chunks_exact(n) {
                    axpy(-dot(q, v), q, v);
                }
            }
            let norm = dot(v, v).sqrt();
            v.iter_mut().for_each(|x| *x /= norm);
            for (res, x) in residual.iter_mut().zip(v.iter()) {
                *res -= x * x;
            }
            residual[j] = f64::NEG_INFINITY;
            m += 1;
        }
        let zk = &mut self.kinematic;
        zk.dense(n, m);
        for c in 0..m {
            for row in 0..n {
                zk.values[row * m + c] = columns[c * n + row];
            }
        }
        // Z_d = Z_k Tᵀ with Tᵀ T = (Z_kᵀ M Z_k)⁺: M Z_k into the columns, then the Gram matrix.
        let mass = &data.mass_matrix;
        for c in 0..m {
            let col = &mut columns[c * n..(c + 1) * n];
            for (i, x) in col.iter_mut().enumerate() {
                *x = (0..n).map(|j| mass[(i, j)] * zk.values[j * m + c]).sum();
            }
        }
        let gram = &mut self.whitener.gram;
        for c1 in 0..m {
            for c2 in c1..m {
                let g: f64 = (0..n)
                    .map(|row| zk.values[row * m + c1] * columns[c2 * n + row])
                    .sum();
                gram[(c1, c2)] = g;
                gram[(c2, c1)] = g;
            }
        }
        let md = self.whitener.factor(m, true);
        let t = &self.whitener.t;
        let zd = &mut self.dynamic;
        zd.dense(n, md);
        for row in 0..n {
            for c in 0..md {
                zd.values[row * md + c] = (0..m).map(|j| zk.values[row * m + j] * t[(c, j)]).sum();
            }
        }
        // q̈_c from the contact level in M-orthonormal coordinates y.
        for (s, d) in buffers.inv_sqrt_d.iter_mut().zip(data.chol_d.iter()) {
            *s = 1.0 / d.sqrt();
        }
        dynamic.reset(n, 0);
        for a in 0..k {
            let row = dynamic.row_mut(a);
            for (x, v) in row.iter_mut().zip(contacts.jc.row(a).iter()) {
                *x = *v;
            }
            cholesky::solve_unit_upper_sparse_in_place(model, data, row).expect("sizes agree");
            for (x, s) in row.iter_mut().zip(&buffers.inv_sqrt_d) {
                *x *= s;
            }
            buffers.targets[a] = -contacts.drift[a];
        }
        let y = &mut self.ddq_c;
        y.fill(0.0);
        dynamic.solve(k, [&buffers.targets[..k]], [y.as_mut_slice()]);
        for (a, s) in y.iter_mut().zip(&buffers.inv_sqrt_d) {
            *a *= s;
        }
        cholesky::solve_unit_upper_transposed_in_place(model, data, y).expect("sizes agree");
    }
}
