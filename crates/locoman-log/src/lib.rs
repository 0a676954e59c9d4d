//! # locoman-log
//!
//! Runs that the tools robotics people already use can open. Every run writes `run.mcap`, the
//! log container of ROS 2 and Foxglove, with typed channels (protobuf, schemas in the file):
//! joints measured and commanded, IMU and foot sensors, the estimated and the true base, the
//! controller's targets and errors, the mode and how each command came about, the timing of
//! every tick, and the robot's transforms and collision shapes so that Foxglove's 3D panel
//! shows it. The same channels can be served live over the Foxglove WebSocket protocol.
//!
//! Everything comes from the runtime's per-tick [`locoman_runtime::TickRecord`], copied on the
//! control thread into a recycled [`LogFrame`] and written on the recorder's own thread
//! ([`RunRecorder`]). Channels and rates: [`channels`]; message types: [`messages`].
//!
//! ```no_run
//! use locoman_log::{RecorderConfig, RunRecorder};
//! # fn demo(records: &[locoman_runtime::TickRecord]) -> Result<(), locoman_log::LogError> {
//! let model = locoman_model::assets::locoman();
//! let mut log = RunRecorder::start(&model, RecorderConfig::mcap("run.mcap"))?;
//! for record in records {
//!     log.record(record, None)?; // on hardware there is no ground truth
//! }
//! let stats = log.finish()?;
//! println!("{} ticks, {} messages", stats.ticks, stats.messages);
//! # Ok(()) }
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod channels;
pub mod frame;
pub mod messages;
pub mod read;
pub mod recorder;

pub use channels::{topics, Publisher, PublisherConfig};
pub use frame::{LogFrame, Targets, TruthFrame};
pub use recorder::{mcap_path, LogError, RecorderConfig, RecorderStats, RunRecorder, MCAP_FILE};
