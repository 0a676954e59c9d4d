//! # locoman-control
//!
//! The controller stage of the data flow (model → dynamics → **controller** → commander →
//! robot backends): LocoMan's unified whole-body impulse controller and the dense QP solver it
//! runs every tick, the seated bimanual controller, the joint PD gain sets and PD stand
//! that every backend is commanded with ([`joint_pd`]), and the slow joint-space moves of the
//! controlled sit-down and stand-up ([`joint_ramp`]).

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod joint_pd;
pub mod joint_ramp;
pub mod output;
pub mod qp;
pub mod seated;
pub mod wbic;
