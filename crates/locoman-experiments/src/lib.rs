//! # locoman-experiments
//!
//! The LocoMan paper's experiments, reproduced on our model, controller and simulator:
//!
//! * [`workspace`]: reachable volumes of the grippers against Go1's feet (paper §V-B, Fig. 4);
//! * [`tracking`]: 6D trajectory tracking of the end effector and torso (§V-C, Table IV, Fig. 5);
//! * [`live`]: the live view of a running robot in a browser (loopback HTTP);
//! * [`scenarios`]: the paper's real-world tasks in simulation, each judged by a physical criterion;
//! * [`standup`]: planning the bimanual stand-up by a search over simulated rollouts;
//! * [`report`]: the self-contained HTML run report (3D replay, plots) that `locoman demo` writes;
//! * `rrd` (feature `rerun`): the same run as a Rerun recording;
//! * [`plot`]: PNG pictures of the results (plotters, with DejaVu Sans embedded from the `dejavu`
//!   crate so that no system font is needed).
//!
//! Conventions are those of `locoman-model`: world frame z up, metres, radians.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod live;
pub mod plot;
pub mod report;
#[cfg(feature = "rerun")]
pub mod rrd;
pub mod scenarios;
pub mod standup;
pub mod tracking;
pub mod workspace;
