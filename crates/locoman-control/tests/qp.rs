//! The Goldfarb–Idnani solver: analytic cases, KKT conditions on random problems, agreement with
//! clarabel (an independent interior-point solver) on 1000 random feasible QPs of the WBIC's
//! sizes, and typed failures.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use locoman_control::qp::{GoldfarbIdnani, QpError, QpProblem};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, RngExt, SeedableRng};

struct Qp {
    g: DMatrix<f64>,
    c: DVector<f64>,
    ae: DMatrix<f64>,
    be: DVector<f64>,
    ai: DMatrix<f64>,
    bi: DVector<f64>,
}

impl Qp {
    fn problem(&self) -> QpProblem<'_> {
        QpProblem {
            hessian: &self.g,
            gradient: &self.c,
            eq_matrix: &self.ae,
            eq_rhs: &self.be,
            ineq_matrix: &self.ai,
            ineq_rhs: &self.bi,
        }
    }
}

fn random_qp<R: Rng>(rng: &mut R) -> Qp {
    let n = rng.random_range(12..=18);
    let m = rng.random_range(20..=30);
    let meq = rng.random_range(0..=4usize);
    let u = |r: &mut R| r.random_range(-1.0..1.0);
    let b = DMatrix::from_fn(n, n, |_, _| u(rng));
    let g = b.transpose() * &b + DMatrix::identity(n, n) * 0.1;
    let c = DVector::from_fn(n, |_, _| 3.0 * u(rng));
    let x0 = DVector::from_fn(n, |_, _| u(rng));
    let ae = DMatrix::from_fn(meq, n, |_, _| u(rng));
    let be = &ae * &x0;
    let ai = DMatrix::from_fn(m - meq, n, |_, _| u(rng));
    let slack = DVector::from_fn(m - meq, |_, _| {
        if rng.random_range(0.0..1.0) < 0.3 {
            0.0
        } else {
            rng.random_range(0.0..1.0)
        }
    });
    let bi = &ai * &x0 - slack;
    Qp {
        g,
        c,
        ae,
        be,
        ai,
        bi,
    }
}

fn clarabel_solve(qp: &Qp) -> Vec<f64> {
    let n = qp.g.nrows();
    let (meq, mi) = (qp.ae.nrows(), qp.ai.nrows());
    // P: upper triangle, column-major CSC.
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for c in 0..n {
        for r in 0..=c {
            rowval.push(r);
            nzval.push(qp.g[(r, c)]);
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    // A x + s = b: equalities (s = 0), then −A_in x + s = −b_in (s ≥ 0).
    let m = meq + mi;
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for c in 0..n {
        for r in 0..meq {
            rowval.push(r);
            nzval.push(qp.ae[(r, c)]);
        }
        for r in 0..mi {
            rowval.push(meq + r);
            nzval.push(-qp.ai[(r, c)]);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let mut b: Vec<f64> = qp.be.iter().copied().collect();
    b.extend(qp.bi.iter().map(|v| -v));
    let mut cones = Vec::new();
    if meq > 0 {
        cones.push(SupportedConeT::ZeroConeT(meq));
    }
    cones.push(SupportedConeT::NonnegativeConeT(mi));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .tol_ktratio(1e-9)
        .max_iter(200)
        .build()
        .unwrap();
    let q: Vec<f64> = qp.c.iter().copied().collect();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    // At these tight tolerances clarabel sometimes stops on "insufficient progress" with an
    // accurate point; the comparison below still holds it to 1e-7.
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved | SolverStatus::InsufficientProgress
        ),
        "clarabel: {:?}",
        solver.solution.status
    );
    solver.solution.x.clone()
}

/// KKT: G x + g = Aeqᵀ λe + Ainᵀ λi, λi ≥ 0, A_in x ≥ b_in, λi (A_in x − b_in) = 0.
fn assert_kkt(qp: &Qp, x: &[f64], lambda: &[f64], tol: f64) {
    let x = DVector::from_column_slice(x);
    let meq = qp.ae.nrows();
    let le = DVector::from_column_slice(&lambda[..meq]);
    let li = DVector::from_column_slice(&lambda[meq..]);
    let stationarity = &qp.g * &x + &qp.c - qp.ae.transpose() * &le - qp.ai.transpose() * &li;
    assert!(
        stationarity.amax() < tol,
        "stationarity {}",
        stationarity.amax()
    );
    assert!((&qp.ae * &x - &qp.be).amax() < tol, "equalities");
    let slack = &qp.ai * &x - &qp.bi;
    for k in 0..slack.len() {
        assert!(slack[k] > -tol, "inequality {k} violated by {}", slack[k]);
        assert!(li[k] > -tol, "negative multiplier {}", li[k]);
        assert!((li[k] * slack[k]).abs() < tol, "complementarity {k}");
    }
}

#[test]
fn agrees_with_clarabel_on_1000_random_wbic_sized_qps() {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(2024);
    let mut solver = GoldfarbIdnani::new(18, 30);
    let mut worst = 0.0f64;
    let mut active_total = 0;
    for k in 0..1000 {
        let qp = random_qp(&mut rng);
        let x = solver
            .solve(&qp.problem())
            .unwrap_or_else(|e| panic!("problem {k}: {e}"))
            .to_vec();
        assert_kkt(&qp, &x, solver.multipliers(), 1e-8);
        active_total += solver.active_set().len();
        let reference = clarabel_solve(&qp);
        let scale = 1.0 + reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = x
            .iter()
            .zip(&reference)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        worst = worst.max(diff / scale);
        assert!(
            diff <= 1e-7 * scale,
            "problem {k}: max |x_GI − x_clarabel| = {diff:e}"
        );
    }
    println!(
        "worst relative difference to clarabel: {worst:e}; mean active set {:.1}",
        active_total as f64 / 1000.0
    );
    assert!(active_total > 1000, "the problems exercise the active set");
}

#[test]
fn analytic_cases() {
    let mut solver = GoldfarbIdnani::new(4, 4);
    // min ½(x−3)² s.t. x ≤ 1  →  x = 1, λ = 2.
    let qp = Qp {
        g: DMatrix::from_element(1, 1, 1.0),
        c: DVector::from_element(1, -3.0),
        ae: DMatrix::zeros(0, 1),
        be: DVector::zeros(0),
        ai: DMatrix::from_element(1, 1, -1.0),
        bi: DVector::from_element(1, -1.0),
    };
    let x = solver.solve(&qp.problem()).unwrap().to_vec();
    assert!((x[0] - 1.0).abs() < 1e-14 && (solver.multipliers()[0] - 2.0).abs() < 1e-14);
    // min ½|x|² s.t. x0 + x1 = 2 → (1, 1); the equality multiplier is 1.
    let qp = Qp {
        g: DMatrix::identity(2, 2),
        c: DVector::zeros(2),
        ae: DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        be: DVector::from_element(1, 2.0),
        ai: DMatrix::zeros(0, 2),
        bi: DVector::zeros(0),
    };
    let x = solver.solve(&qp.problem()).unwrap().to_vec();
    assert!((x[0] - 1.0).abs() < 1e-14 && (x[1] - 1.0).abs() < 1e-14);
    assert!((solver.multipliers()[0] - 1.0).abs() < 1e-14);
    // Same with the equality approached from the other side: x0 + x1 = −2, λ = −1.
    let qp = Qp {
        be: DVector::from_element(1, -2.0),
        ..qp
    };
    let x = solver.solve(&qp.problem()).unwrap().to_vec();
    assert!((x[0] + 1.0).abs() < 1e-14 && (solver.multipliers()[0] + 1.0).abs() < 1e-14);
}

#[test]
fn typed_failures() {
    let mut solver = GoldfarbIdnani::new(4, 4);
    // x ≥ 1 and −x ≥ 0 (x ≤ 0): infeasible.
    let qp = Qp {
        g: DMatrix::from_element(1, 1, 1.0),
        c: DVector::zeros(1),
        ae: DMatrix::zeros(0, 1),
        be: DVector::zeros(0),
        ai: DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
        bi: DVector::from_row_slice(&[1.0, 0.0]),
    };
    assert!(matches!(
        solver.solve(&qp.problem()),
        Err(QpError::Infeasible { .. })
    ));
    let not_pd = Qp {
        g: DMatrix::from_element(1, 1, -1.0),
        ..qp
    };
    assert!(matches!(
        solver.solve(&not_pd.problem()),
        Err(QpError::NotPositiveDefinite)
    ));
    let nan = Qp {
        c: DVector::from_element(1, f64::NAN),
        g: DMatrix::from_element(1, 1, 1.0),
        ..not_pd
    };
    assert!(matches!(
        solver.solve(&nan.problem()),
        Err(QpError::NotFinite { what: "gradient" })
    ));
    let mut small = GoldfarbIdnani::new(1, 1);
    assert!(matches!(
        small.solve(&nan.problem()),
        Err(QpError::Dimensions { .. })
    ));
}

/// The warm start: on 500 random inequality-only QPs, the last solve's active set as the guess
/// ends at once at the same solution; a wrong guess (the active set of another problem, or
/// a violated subset) falls back to the dual iterations and the same solution.
#[test]
fn a_guessed_active_set_gives_the_cold_solution() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(17);
    let mut solver = GoldfarbIdnani::new(18, 30);
    let (mut warm_hits, mut constrained) = (0, 0);
    let mut previous: Vec<usize> = Vec::new();
    for _ in 0..500 {
        let mut qp = random_qp(&mut rng);
        qp.ae = DMatrix::zeros(0, qp.g.nrows());
        qp.be = DVector::zeros(0);
        let cold = solver.solve(&qp.problem()).unwrap().to_vec();
        let active = solver.active_set().to_vec();
        assert!(!solver.warm_started);
        for guess in [&active, &previous] {
            let warm = solver.solve_from(&qp.problem(), guess).unwrap().to_vec();
            let gap = cold
                .iter()
                .zip(&warm)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            let scale = cold.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            assert!(
                gap <= 1e-9 * scale,
                "warm start {gap} off (guess {guess:?})"
            );
            assert_kkt(&qp, &warm, solver.multipliers(), 1e-7);
        }
        // The right guess is taken (unless the unconstrained minimum is the answer).
        solver.solve_from(&qp.problem(), &active).unwrap();
        if !active.is_empty() {
            constrained += 1;
            warm_hits += usize::from(solver.warm_started);
        }
        previous = active;
    }
    assert!(constrained > 400, "{constrained} constrained problems");
    assert!(
        warm_hits >= constrained * 99 / 100,
        "the right guess ended at once on {warm_hits} of {constrained}"
    );
}
