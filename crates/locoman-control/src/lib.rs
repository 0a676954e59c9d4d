//! # locoman-control
//!
//! The controller stage of the data flow (model → dynamics → **controller** → commander →
//! robot backends): LocoMan's unified whole-body impulse controller and the dense QP solver it
//! runs every tick.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod qp;
pub mod seated;
pub mod wbic;
