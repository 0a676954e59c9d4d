//! Dense quadratic programming for the whole-body controller.

mod goldfarb_idnani;

pub use goldfarb_idnani::{GoldfarbIdnani, QpError, QpProblem};
