//! The same QPs solved by clarabel (an interior-point solver), for side-by-side benchmarks of
//! the controller. It allocates on every call, so it is not for the control loop.

use super::{QpError, QpProblem};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Solves `problem` with clarabel; the solution is written to `x`.
pub fn solve(problem: &QpProblem<'_>, x: &mut Vec<f64>) -> Result<(), QpError> {
    let n = problem.hessian.nrows();
    let (meq, mi) = (problem.eq_matrix.nrows(), problem.ineq_matrix.nrows());
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for c in 0..n {
        for r in 0..=c {
            if problem.hessian[(r, c)] != 0.0 {
                rowval.push(r);
                nzval.push(problem.hessian[(r, c)]);
            }
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for c in 0..n {
        for r in 0..meq {
            if problem.eq_matrix[(r, c)] != 0.0 {
                rowval.push(r);
                nzval.push(problem.eq_matrix[(r, c)]);
            }
        }
        for r in 0..mi {
            if problem.ineq_matrix[(r, c)] != 0.0 {
                rowval.push(meq + r);
                nzval.push(-problem.ineq_matrix[(r, c)]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(meq + mi, n, colptr, rowval, nzval);
    let mut b: Vec<f64> = problem.eq_rhs.iter().copied().collect();
    b.extend(problem.ineq_rhs.iter().map(|v| -v));
    let mut cones = Vec::new();
    if meq > 0 {
        cones.push(SupportedConeT::ZeroConeT(meq));
    }
    if mi > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(mi));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .expect("valid settings");
    let q: Vec<f64> = problem.gradient.iter().copied().collect();
    let mut solver =
        DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| QpError::Dimensions {
            reason: format!("{e:?}"),
        })?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            x.clear();
            x.extend_from_slice(&solver.solution.x);
            Ok(())
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(QpError::Infeasible { constraint: 0 })
        }
        _ => Err(QpError::MaxIterations {
            iterations: solver.info.iterations as usize,
        }),
    }
}
