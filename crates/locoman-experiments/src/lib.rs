//! # locoman-experiments
//!
//! The LocoMan paper's experiments, reproduced on our model, controller and simulator:
//!
//! * [`workspace`]: reachable volumes of the grippers against Go1's feet (paper §V-B, Fig. 4);
//! * [`tracking`]: 6D trajectory tracking of the end effector and torso (§V-C, Table IV, Fig. 5);
//! * [`scenarios`]: the paper's real-world tasks in simulation, each judged by a physical criterion;
//! * [`standup`]: planning the bimanual stand-up by a search over simulated rollouts;
//! * [`robustness`]: every mode under pushes, friction, mass errors, latency and IMU dropout;
//!
//! Their figures, the run report and the live view are in `locoman-viz`.
//!
//! Conventions are those of `locoman-model`: world frame z up, metres, radians.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod parallel;
pub mod robustness;
mod runtime_config;
pub mod scenarios;
pub mod standup;
pub mod tracking;
pub mod workspace;

pub use runtime_config::{friction_compensation, runtime_config};
