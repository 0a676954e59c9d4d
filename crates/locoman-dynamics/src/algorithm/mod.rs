//! The algorithms, one per module. Each reads the [`crate::Model`], writes into
//! [`crate::Data`] and checks its inputs (length, finiteness, unit quaternion) first.

pub mod aba;
pub mod cholesky;
pub mod com;
pub mod configuration;
pub mod crba;
pub mod frames;
pub mod kinematics;
pub mod rnea;
