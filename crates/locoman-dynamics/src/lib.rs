//! # locoman-dynamics
//!
//! Rigid-body dynamics of tree robots, the second stage of the data flow
//! (model → **dynamics** → controller → commander → robot backends).
//!
//! Pinocchio's Model/Data split: the immutable [`Model`] (from `locoman-model`) describes the
//! tree; [`Data`] holds every buffer the algorithms need, allocated once by [`Data::new`], so
//! no algorithm allocates on the heap. One algorithm per module of [`algorithm`]:
//!
//! | module | what |
//! |---|---|
//! | [`algorithm::kinematics`] | forward kinematics (placements, velocities, accelerations), frame placements |
//! | [`algorithm::frames`] | frame velocity, acceleration, classical acceleration (`J̇q̇`), frame Jacobians |
//! | [`algorithm::crba`] | joint-space mass matrix `M(q)` (composite rigid bodies) |
//! | [`algorithm::rnea`] | inverse dynamics `τ = M q̈ + C q̇ + g`, nonlinear effects `h`, gravity `g` |
//! | [`algorithm::aba`] | forward dynamics `q̈ = M⁻¹(τ − h)` (articulated bodies) |
//! | [`algorithm::com`] | centre of mass and total mass |
//! | [`algorithm::cholesky`] | tree-sparse `M = Lᵀ D L` factorisation and solves (no explicit `M⁻¹`) |
//!
//! Conventions are those of `locoman_model` (quaternion `xyzw`, free-flyer velocity in the base
//! frame, `[linear; angular]` spatial vectors, rpy = `Rz Ry Rx`). Results agree with Pinocchio
//! to 1e-9 (see `tests/pinocchio.rs`). Why our own code rather than a crate: the controller
//! must share these conventions exactly and run allocation-free at kHz rates.
//!
//! ```
//! use locoman_dynamics::algorithm::{crba, kinematics, rnea};
//! use locoman_dynamics::Data;
//! use locoman_model::{assets, RobotLayout};
//!
//! let model = assets::locoman();
//! let mut data = Data::new(&model); // every buffer, once
//! let q = assets::standing_configuration(&model, 0.28);
//! let v = vec![0.0; model.nv];
//! kinematics::forward_kinematics(&model, &mut data, &q)?;
//! kinematics::update_frame_placements(&model, &mut data);
//! let foot = RobotLayout::from_model(&model).unwrap().feet()[0];
//! assert!(data.o_m_f[foot].translation.z < 0.05, "the FR foot is near the floor");
//! let m = crba::crba(&model, &mut data, &q)?.clone();
//! assert!((m.clone() - m.transpose()).norm() < 1e-12, "M(q) is symmetric");
//! let h = rnea::nonlinear_effects(&model, &mut data, &q, &v)?;
//! // At rest h is gravity: the base's vertical force carries the robot's weight.
//! assert!((h[2] - model.total_mass() * 9.81).abs() < 1e-6);
//! # Ok::<(), locoman_dynamics::DynamicsError>(())
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod algorithm;
mod data;
mod error;
pub mod sampling;

pub use algorithm::frames::ReferenceFrame;
pub use data::Data;
pub use error::DynamicsError;
pub use locoman_model::{self as model, Model};
