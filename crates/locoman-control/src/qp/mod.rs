//! Dense quadratic programming for the whole-body controller.

#[cfg(feature = "clarabel")]
pub mod clarabel_backend;
mod goldfarb_idnani;

pub use goldfarb_idnani::{GoldfarbIdnani, QpError, QpProblem};
