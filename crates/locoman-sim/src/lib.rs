//! # locoman-sim
//!
//! Simulation stage of the data flow: MuJoCo (3.17, through mujoco-rs) running the same robot
//! the controller models, so control loops close on physics independent of our own dynamics.
//!
//! * [`mjcf`] writes MJCF for a [`locoman_model::Model`]: one MuJoCo body per joint body, the
//!   inertias of the merged links, the joint axes and limits, and the URDF collision shapes.
//! * [`mujoco`] loads it and moves state between our conventions and MuJoCo's (free-joint
//!   quaternion `w x y z`, free-joint linear velocity in the **world** frame where ours is in the
//!   base frame), including the mass matrix and bias forces.
//!
//! MuJoCo is a C library: this crate links `libmujoco.so`, which `cargo xtask` unpacks from
//! PyPI's `mujoco` wheel into `target/mujoco/lib` (`MUJOCO_DYNAMIC_LINK_DIR`, see
//! `.cargo/config.toml`); binaries find it through an rpath, without `LD_LIBRARY_PATH`.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod actuators;
pub mod backend;
pub mod collision;
pub mod faults;
pub mod mjcf;
pub mod mujoco;
pub mod scene;
pub mod self_collision;

pub use actuators::{ActuatorConfig, ActuatorModel};
pub use backend::{SensorNoise, SimConfig, SimRobot};
pub use collision::CollisionQuery;
pub use faults::Fault;
pub use mjcf::{model_to_mjcf, Integrator, MjcfOptions};
pub use mujoco::{MujocoModel, SceneGeom, SceneShape, SimError};
pub use scene::Scene;
