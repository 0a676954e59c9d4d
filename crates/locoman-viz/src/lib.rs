//! # locoman-viz
//!
//! Looking at LocoMan runs, downstream of everything that produces them:
//!
//! * [`report`]: the self-contained HTML run report (3D replay of the robot's collision shapes,
//!   plots, mode timeline) that `locoman demo` writes, fed by the runtime's tick records;
//! * [`live`]: the same replay served live from a running robot (loopback HTTP);
//! * [`plot`]: PNG figures of the experiments (workspace, tracking), with plotters and DejaVu
//!   Sans embedded from the `dejavu` crate so that no system font is needed;
//! * `rrd` (feature `rerun`): the same run as a Rerun recording.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod live;
pub mod plot;
pub mod report;
#[cfg(feature = "rerun")]
pub mod rrd;
