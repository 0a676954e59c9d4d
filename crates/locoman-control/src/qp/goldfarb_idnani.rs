//! Goldfarb–Idnani dual active-set method for dense, strictly convex quadratic programs
//! (D. Goldfarb, A. Idnani, "A numerically stable dual method for solving strictly convex
//! quadratic programs", Mathematical Programming 27, 1983).
//!
//! ```text
//! minimise   ½ xᵀ G x + gᵀ x          G symmetric positive definite (n × n)
//! subject to A_eq x  = b_eq            (rows are constraints)
//!            A_in x ≥ b_in
//! ```
//!
//! Why written here: the WBIC solves one such QP (12–18 variables, 20–30 constraints) every
//! tick, and the only dense active-set crate is GPL; an interior-point solver (clarabel) is
//! about 20× slower at this size. The dual method starts from the unconstrained minimum
//! `x = −G⁻¹g` and adds violated constraints one at a time, keeping the factors
//! `J = L⁻ᵀ Q` and `R` (from `L⁻¹ N = Q [R; 0]`, `N` the active normals) up to date with Givens
//! rotations, so each step costs O(n²) and nothing is refactorised.
//!
//! All buffers are allocated once for the largest problem ([`GoldfarbIdnani::new`]); solving
//! does not allocate.

use nalgebra::{DMatrix, DVector};

/// A QP in the form above. Borrowed: the solver copies what it needs.
#[derive(Debug, Clone, Copy)]
pub struct QpProblem<'a> {
    /// `G`, symmetric positive definite, n × n.
    pub hessian: &'a DMatrix<f64>,
    /// `g`, length n.
    pub gradient: &'a DVector<f64>,
    /// Equality rows, meq × n.
    pub eq_matrix: &'a DMatrix<f64>,
    /// Equality right-hand side, length meq.
    pub eq_rhs: &'a DVector<f64>,
    /// Inequality rows (`A_in x ≥ b_in`), mi × n.
    pub ineq_matrix: &'a DMatrix<f64>,
    /// Inequality right-hand side, length mi.
    pub ineq_rhs: &'a DVector<f64>,
}

/// Why no solution was returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// Sizes disagree, or exceed what the solver was built for.
    #[error("QP dimensions: {reason}")]
    Dimensions {
        /// What is wrong.
        reason: String,
    },
    /// An entry is NaN or infinite.
    #[error("QP data is not finite ({what})")]
    NotFinite {
        /// Which array.
        what: &'static str,
    },
    /// `G` is not positive definite (Cholesky failed).
    #[error("QP Hessian is not positive definite")]
    NotPositiveDefinite,
    /// The constraints cannot all hold; `constraint` is the one that could not be added
    /// (equalities first, then inequalities, numbered together).
    #[error("QP is infeasible (constraint {constraint} cannot be satisfied with the active ones)")]
    Infeasible {
        /// Index of the offending constraint.
        constraint: usize,
    },
    /// The iteration limit was reached.
    #[error("QP did not converge in {iterations} iterations")]
    MaxIterations {
        /// Iterations done.
        iterations: usize,
    },
}

/// Dense Goldfarb–Idnani solver with preallocated workspace.
#[derive(Debug, Clone)]
pub struct GoldfarbIdnani {
    n_max: usize,
    m_max: usize,
    /// `J`, n × n, row-major.
    j: Vec<f64>,
    /// `R`, upper triangular, row-major n × n.
    r: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    rv: Vec<f64>,
    np: Vec<f64>,
    /// Multipliers of the active constraints (in active order), plus one slot.
    u: Vec<f64>,
    active: Vec<usize>,
    /// −1 where an equality was added with its normal flipped.
    active_sign: Vec<f64>,
    is_active: Vec<bool>,
    last_n: usize,
    last_m: usize,
    x: DVector<f64>,
    multipliers: DVector<f64>,
    chol: Vec<f64>,
    /// The inequalities' slacks `A x − b`.
    slack: Vec<f64>,
    /// Iterations of the last solve.
    pub iterations: usize,
    /// Whether the last solve ended at its guessed active set ([`Self::solve_from`]).
    pub warm_started: bool,
    /// Objective value of the last solution.
    pub objective: f64,
}

const EPS: f64 = 1e-14;

/// How far below zero an inequality's slack may be before it counts as violated, for the
/// right-hand side `b`.
fn violation_tolerance(b: f64) -> f64 {
    1e-10 * (1.0 + b.abs())
}

/// Every inequality's slack `A x − b` into `slack`, column by column (`A` is column-major).
fn inequality_slacks(p: &QpProblem<'_>, x: &[f64], slack: &mut [f64]) {
    for (v, b) in slack.iter_mut().zip(p.ineq_rhs.iter()) {
        *v = -b;
    }
    let rows = slack.len().max(1);
    for (col, xk) in p.ineq_matrix.as_slice().chunks_exact(rows).zip(x) {
        for (v, a) in slack.iter_mut().zip(col) {
            *v += a * xk;
        }
    }
}

/// `S = L Lᵀ` for the `k × k` matrix whose lower triangle is `entry(i, j)`: `L` lower
/// triangular, row-major with row stride `stride`. False where a pivot is not finite or not
/// above `floor`.
fn cholesky(
    k: usize,
    stride: usize,
    entry: impl Fn(usize, usize) -> f64,
    l: &mut [f64],
    floor: f64,
) -> bool {
    for i in 0..k {
        for j in 0..=i {
            let mut s = entry(i, j);
            for t in 0..j {
                s -= l[i * stride + t] * l[j * stride + t];
            }
            if i == j {
                if s.is_nan() || s <= floor || s.is_infinite() {
                    return false;
                }
                l[i * stride + i] = s.sqrt();
            } else {
                l[i * stride + j] = s / l[j * stride + j];
            }
        }
    }
    true
}

/// `L out = rhs` over the first `k` rows of a [`cholesky`] factor `L` (row stride `stride`).
fn forward(l: &[f64], stride: usize, k: usize, rhs: impl Fn(usize) -> f64, out: &mut [f64]) {
    for i in 0..k {
        let s = rhs(i) - (0..i).map(|t| l[i * stride + t] * out[t]).sum::<f64>();
        out[i] = s / l[i * stride + i];
    }
}

/// `Lᵀ out = rhs` over the first `k` rows of a [`cholesky`] factor `L` (row stride `stride`).
fn backward(l: &[f64], stride: usize, k: usize, rhs: impl Fn(usize) -> f64, out: &mut [f64]) {
    for i in (0..k).rev() {
        let s = rhs(i) - (i + 1..k).map(|t| l[t * stride + i] * out[t]).sum::<f64>();
        out[i] = s / l[i * stride + i];
    }
}

impl GoldfarbIdnani {
    /// A solver for up to `n_max` variables and `m_max` constraints in all.
    pub fn new(n_max: usize, m_max: usize) -> Self {
        Self {
            n_max,
            m_max,
            j: vec![0.0; n_max * n_max],
            r: vec![0.0; n_max * n_max],
            d: vec![0.0; n_max],
            z: vec![0.0; n_max],
            rv: vec![0.0; n_max],
            np: vec![0.0; n_max],
            u: vec![0.0; n_max + 1],
            active: Vec::with_capacity(n_max + 1),
            active_sign: Vec::with_capacity(n_max + 1),
            is_active: vec![false; m_max],
            last_n: 0,
            last_m: 0,
            x: DVector::zeros(n_max),
            multipliers: DVector::zeros(m_max),
            chol: vec![0.0; n_max * n_max],
            slack: vec![0.0; m_max],
            iterations: 0,
            warm_started: false,
            objective: 0.0,
        }
    }

    /// The solution of the last successful solve (length n).
    pub fn solution(&self) -> &[f64] {
        &self.x.as_slice()[..self.last_n]
    }

    /// Lagrange multipliers of the last solve, one per constraint (equalities first): ≥ 0 for
    /// inequalities, zero for inactive ones.
    pub fn multipliers(&self) -> &[f64] {
        &self.multipliers.as_slice()[..self.last_m]
    }

    /// Indices of the constraints active at the last solution (equalities first).
    pub fn active_set(&self) -> &[usize] {
        &self.active
    }
}

impl GoldfarbIdnani {
    /// Solves `problem`; on success the solution is [`Self::solution`].
    pub fn solve(&mut self, p: &QpProblem<'_>) -> Result<&[f64], QpError> {
        self.solve_from(p, &[])
    }

    /// [`Self::solve`], trying first the inequalities `guess` (indices among the inequality
    /// rows, e.g. the last solve's [`Self::active_set`] of a problem like this one) as the
    /// active set: where the QP has no equality, the minimum with those inequalities held as
    /// equalities is the solution if it meets every other inequality and its multipliers are
    /// not negative (the KKT conditions; the minimiser of a strictly convex QP is unique). If
    /// not, the dual iterations run from the unconstrained minimum as in [`Self::solve`].
    /// [`Self::warm_started`] says which happened.
    pub fn solve_from(&mut self, p: &QpProblem<'_>, guess: &[usize]) -> Result<&[f64], QpError> {
        let n = p.hessian.nrows();
        let meq = p.eq_matrix.nrows();
        let mi = p.ineq_matrix.nrows();
        let m = meq + mi;
        check_dims(p, n, meq, mi, self.n_max, self.m_max)?;
        for (what, values) in [
            ("hessian", p.hessian.as_slice()),
            ("gradient", p.gradient.as_slice()),
            ("eq_matrix", p.eq_matrix.as_slice()),
            ("eq_rhs", p.eq_rhs.as_slice()),
            ("ineq_matrix", p.ineq_matrix.as_slice()),
            ("ineq_rhs", p.ineq_rhs.as_slice()),
        ] {
            // A sum is finite only if every entry is (an infinity or a NaN stays so).
            if !values.iter().map(|v| v * 0.0).sum::<f64>().is_finite() {
                return Err(QpError::NotFinite { what });
            }
        }
        self.last_n = n;
        self.last_m = m;

        // Cholesky G = L Lᵀ (lower, row-major in `chol`).
        if !cholesky(n, n, |i, k| p.hessian[(i, k)], &mut self.chol, 0.0) {
            return Err(QpError::NotPositiveDefinite);
        }
        // x = −G⁻¹ g, the unconstrained minimum, by two triangular solves.
        let l = &self.chol;
        forward(l, n, n, |i| -p.gradient[i], &mut self.d);
        backward(l, n, n, |i| self.d[i], self.x.as_mut_slice());
        self.objective = 0.5 * (0..n).map(|i| p.gradient[i] * self.x[i]).sum::<f64>();
        self.active.clear();
        self.active_sign.clear();
        self.is_active[..m].fill(false);
        self.multipliers.fill(0.0);
        self.iterations = 0;
        self.warm_started = false;
        // With no equality it may already satisfy every inequality (step 1 below would add
        // none): then it is the solution, and the dual iterations (and J) are not needed.
        if meq == 0 {
            inequality_slacks(p, &self.x.as_slice()[..n], &mut self.slack[..mi]);
            let violated = self.slack[..mi]
                .iter()
                .zip(p.ineq_rhs.iter())
                .any(|(s, b)| *s < -violation_tolerance(*b));
            if !violated {
                return Ok(&self.x.as_slice()[..n]);
            }
            if !guess.is_empty() && self.try_active_set(p, n, mi, guess) {
                return Ok(&self.x.as_slice()[..n]);
            }
        }
        // J = L⁻ᵀ: solve Lᵀ J = I column by column (J upper triangular).
        let l = &self.chol;
        let j = &mut self.j;
        j[..n * n].fill(0.0);
        for c in 0..n {
            for i in (0..=c).rev() {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for t in i + 1..=c {
                    s -= l[t * n + i] * j[t * n + c];
                }
                j[i * n + c] = s / l[i * n + i];
            }
        }
        let mut iq = 0usize;
        let max_iter = 10 * (n + m) + 20;

        let row = |c: usize, out: &mut [f64]| {
            if c < meq {
                for (k, o) in out.iter_mut().enumerate().take(n) {
                    *o = p.eq_matrix[(c, k)];
                }
                p.eq_rhs[c]
            } else {
                for (k, o) in out.iter_mut().enumerate().take(n) {
                    *o = p.ineq_matrix[(c - meq, k)];
                }
                p.ineq_rhs[c - meq]
            }
        };

        loop {
            // Step 1: the next constraint to add: equalities first, then the most violated.
            let mut chosen: Option<(usize, f64)> = None;
            for c in 0..meq {
                if !self.is_active[c] {
                    chosen = Some((c, 0.0));
                    break;
                }
            }
            if chosen.is_none() {
                inequality_slacks(p, &self.x.as_slice()[..n], &mut self.slack[..mi]);
                let mut worst = 0.0;
                for c in meq..m {
                    if self.is_active[c] {
                        continue;
                    }
                    let (s, b) = (self.slack[c - meq], p.ineq_rhs[c - meq]);
                    if s < -violation_tolerance(b) && s < worst {
                        worst = s;
                        chosen = Some((c, s));
                    }
                }
            }
            let Some((pc, _)) = chosen else {
                break;
            };
            let mut b = row(pc, &mut self.np);
            // Equalities are added from the side that is violated.
            let mut s = (0..n).map(|k| self.np[k] * self.x[k]).sum::<f64>() - b;
            let mut sign = 1.0;
            if pc < meq && s > 0.0 {
                for v in self.np[..n].iter_mut() {
                    *v = -*v;
                }
                b = -b;
                s = -s;
                sign = -1.0;
            }
            let _ = b;
            self.u[iq] = 0.0;
            // Step 2: move until the constraint holds, dropping blocking ones.
            loop {
                self.iterations += 1;
                if self.iterations > max_iter {
                    return Err(QpError::MaxIterations {
                        iterations: self.iterations,
                    });
                }
                let j = &self.j;
                // d = Jᵀ n⁺
                for i in 0..n {
                    let mut t = 0.0;
                    for k in 0..n {
                        t += j[k * n + i] * self.np[k];
                    }
                    self.d[i] = t;
                }
                // z = J₂ d₂ (primal direction)
                let mut z_norm2 = 0.0;
                for i in 0..n {
                    let mut t = 0.0;
                    for k in iq..n {
                        t += j[i * n + k] * self.d[k];
                    }
                    self.z[i] = t;
                    z_norm2 += t * t;
                }
                // r = R⁻¹ d₁ (dual direction)
                for i in (0..iq).rev() {
                    let mut t = self.d[i];
                    for k in i + 1..iq {
                        t -= self.r[i * n + k] * self.rv[k];
                    }
                    self.rv[i] = t / self.r[i * n + i];
                }
                // Partial step: the first active inequality whose multiplier reaches zero.
                let mut t1 = f64::INFINITY;
                let mut drop_at = None;
                for k in 0..iq {
                    if self.active[k] >= meq && self.rv[k] > EPS {
                        let t = self.u[k] / self.rv[k];
                        if t < t1 {
                            t1 = t;
                            drop_at = Some(k);
                        }
                    }
                }
                // Full step: the constraint becomes active.
                let zn = (0..n).map(|k| self.z[k] * self.np[k]).sum::<f64>();
                let t2 = if z_norm2 > EPS * EPS && zn.abs() > EPS {
                    -s / zn
                } else {
                    f64::INFINITY
                };
                let t = t1.min(t2);
                if !t.is_finite() {
                    return Err(QpError::Infeasible { constraint: pc });
                }
                if t2.is_finite() {
                    for k in 0..n {
                        self.x[k] += t * self.z[k];
                    }
                    self.objective += t * zn * (0.5 * t + self.u[iq]);
                    s += t * zn;
                }
                for k in 0..iq {
                    self.u[k] -= t * self.rv[k];
                }
                self.u[iq] += t;
                if t2 <= t1 {
                    // Add the constraint: rotate d so that d[iq+1..] = 0, then R gains a column.
                    self.add_constraint(n, iq);
                    self.active.push(pc);
                    self.active_sign.push(sign);
                    self.is_active[pc] = true;
                    iq += 1;
                    break;
                }
                // Drop the blocking constraint and try again with the same one.
                let k = drop_at.expect("t1 finite implies a blocking constraint");
                self.drop_constraint(n, iq, k);
                let removed = self.active.remove(k);
                self.active_sign.remove(k);
                self.is_active[removed] = false;
                let pending = self.u[iq];
                for t in k..iq - 1 {
                    self.u[t] = self.u[t + 1];
                }
                iq -= 1;
                self.u[iq] = pending;
            }
        }
        // λ with G x + g = Σ λ_c a_c (an equality added flipped gets its sign back).
        for (k, &c) in self.active.iter().enumerate() {
            self.multipliers[c] = self.active_sign[k] * self.u[k];
        }
        Ok(&self.x.as_slice()[..n])
    }

    /// The warm start of [`Self::solve_from`], from the unconstrained minimum `x₀` in `x` and
    /// the Cholesky factor `L` of `G` in `chol`: with `V = L⁻¹ Aᵀ` over the guessed rows `A`,
    /// `(V Vᵀ) λ = b − A x₀` and `x = x₀ + L⁻ᵀ V λ`. True, with the solution, multipliers and
    /// active set written, when that point meets the KKT conditions; false (nothing written
    /// but scratch) otherwise.
    fn try_active_set(&mut self, p: &QpProblem<'_>, n: usize, mi: usize, guess: &[usize]) -> bool {
        let k = guess.len();
        if k > n || guess.iter().any(|&c| c >= mi) {
            return false;
        }
        let l = &self.chol;
        // V's rows (L v = a_c) in `j`, row c at c * n.
        for (row, &c) in guess.iter().enumerate() {
            forward(l, n, n, |i| p.ineq_matrix[(c, i)], &mut self.j[row * n..]);
        }
        // S = V Vᵀ, its Cholesky factor in `r` (lower, row-major), and λ in `u`, with
        // b − A x₀ minus the slack at x₀.
        let v = &self.j;
        let s_entry = |a: usize, b: usize| (0..n).map(|t| v[a * n + t] * v[b * n + t]).sum();
        if !cholesky(k, n, s_entry, &mut self.r, EPS) {
            return false;
        }
        forward(&self.r, n, k, |a| -self.slack[guess[a]], &mut self.z);
        backward(&self.r, n, k, |a| self.z[a], &mut self.u);
        if self.u[..k]
            .iter()
            .any(|&lambda| lambda.is_nan() || lambda < 0.0)
        {
            return false;
        }
        // x = x₀ + L⁻ᵀ (Vᵀ λ), into `rv` first: x₀ stays until the point is accepted.
        for i in 0..n {
            self.d[i] = (0..k).map(|a| self.j[a * n + i] * self.u[a]).sum();
        }
        backward(l, n, n, |i| self.d[i], &mut self.rv);
        for i in 0..n {
            self.rv[i] += self.x[i];
        }
        inequality_slacks(p, &self.rv[..n], &mut self.slack[..mi]);
        let feasible = self.slack[..mi]
            .iter()
            .zip(p.ineq_rhs.iter())
            .all(|(s, b)| *s >= -violation_tolerance(*b));
        if !feasible {
            return false;
        }
        self.x.as_mut_slice()[..n].copy_from_slice(&self.rv[..n]);
        self.objective = (0..n)
            .map(|i| {
                let gx: f64 = (0..n).map(|t| p.hessian[(i, t)] * self.x[t]).sum();
                self.x[i] * (0.5 * gx + p.gradient[i])
            })
            .sum();
        for (a, &c) in guess.iter().enumerate() {
            self.multipliers[c] = self.u[a];
            self.active.push(c);
            self.active_sign.push(1.0);
            self.is_active[c] = true;
        }
        self.warm_started = true;
        true
    }

    /// Givens rotations that zero `d[iq+1..n]` (applied to the columns of `J`), then `R`'s
    /// column `iq` becomes `d[..=iq]`.
    fn add_constraint(&mut self, n: usize, iq: usize) {
        for k in (iq + 1..n).rev() {
            let (a, b) = (self.d[k - 1], self.d[k]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            for i in 0..n {
                let (x, y) = (self.j[i * n + k - 1], self.j[i * n + k]);
                self.j[i * n + k - 1] = c * x + s * y;
                self.j[i * n + k] = -s * x + c * y;
            }
        }
        for i in 0..=iq {
            self.r[i * n + iq] = self.d[i];
        }
        for i in iq + 1..n {
            self.r[i * n + iq] = 0.0;
        }
    }

    /// Removes active constraint `k` of `iq`: shifts `R`'s columns left and restores its upper
    /// triangle with Givens rotations on rows, applied to the columns of `J` as well.
    fn drop_constraint(&mut self, n: usize, iq: usize, k: usize) {
        for c in k..iq - 1 {
            for i in 0..n {
                self.r[i * n + c] = self.r[i * n + c + 1];
            }
        }
        for i in 0..n {
            self.r[i * n + iq - 1] = 0.0;
        }
        for l in k..iq - 1 {
            let (a, b) = (self.r[l * n + l], self.r[(l + 1) * n + l]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            for col in l..iq - 1 {
                let (x, y) = (self.r[l * n + col], self.r[(l + 1) * n + col]);
                self.r[l * n + col] = c * x + s * y;
                self.r[(l + 1) * n + col] = -s * x + c * y;
            }
            self.r[(l + 1) * n + l] = 0.0;
            for i in 0..n {
                let (x, y) = (self.j[i * n + l], self.j[i * n + l + 1]);
                self.j[i * n + l] = c * x + s * y;
                self.j[i * n + l + 1] = -s * x + c * y;
            }
        }
    }
}

fn check_dims(
    p: &QpProblem<'_>,
    n: usize,
    meq: usize,
    mi: usize,
    n_max: usize,
    m_max: usize,
) -> Result<(), QpError> {
    let bad = |reason: String| Err(QpError::Dimensions { reason });
    if p.hessian.ncols() != n {
        return bad(format!("hessian is {}×{}", n, p.hessian.ncols()));
    }
    if p.gradient.len() != n {
        return bad(format!(
            "gradient has {} entries for {n} variables",
            p.gradient.len()
        ));
    }
    if p.eq_matrix.ncols() != n && meq > 0 {
        return bad(format!(
            "eq_matrix has {} columns for {n} variables",
            p.eq_matrix.ncols()
        ));
    }
    if p.ineq_matrix.ncols() != n && mi > 0 {
        return bad(format!(
            "ineq_matrix has {} columns for {n} variables",
            p.ineq_matrix.ncols()
        ));
    }
    if p.eq_rhs.len() != meq || p.ineq_rhs.len() != mi {
        return bad("right-hand sides do not match the constraint rows".into());
    }
    if n > n_max || meq + mi > m_max {
        return bad(format!(
            "{n} variables and {} constraints exceed the solver's {n_max} and {m_max}",
            meq + mi
        ));
    }
    if meq > n {
        return bad(format!("{meq} equalities for {n} variables"));
    }
    Ok(())
}
