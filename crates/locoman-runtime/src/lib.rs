//! # locoman-runtime
//!
//! The one per-tick pipeline that drives every LocoMan backend — the MuJoCo simulator, the
//! real Go1 with its Dynamixel arms, the hardware-in-the-loop bench — for every caller:
//! `locoman sim`, the demo, scenarios, teleoperation, the real robot, tests.
//!
//! Each tick ([`Runtime::tick`]): read the robot → the [`Operator`] commands the commander →
//! the estimator policy picks and updates the estimate (`locoman_estimation::policy`) → the
//! commander's [`locoman_commander::Directive`] → the whole-body controller, the seated
//! controller, or joint targets → the [`CommandPolicy`] (the last safe command on a refused
//! tick, damping when the controller keeps refusing) → write → step → one [`TickRecord`] for
//! every sink. The control rate is the backend's.
//!
//! ```no_run
//! use locoman_runtime::{MissionOperator, Runtime, RuntimeConfig, RuntimeError};
//! # fn demo(robot: &mut impl locoman_robot::Robot, mission: locoman_commander::Mission) -> Result<(), RuntimeError> {
//! let model = locoman_model::assets::locoman();
//! let mut runtime = Runtime::new(&model, RuntimeConfig::default())?;
//! let mut operator = MissionOperator::new(mission);
//! let ticks = runtime.run(robot, &mut operator, Some(4000), |_robot, record| {
//!     println!("{:.3} s {} {:?}", record.time, record.state, record.source);
//!     Ok::<(), RuntimeError>(())
//! })?;
//! # Ok(()) }
//! ```

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod command_policy;
pub mod operator;
pub mod record;
pub mod runtime;
pub mod state;
#[cfg(feature = "testkit")]
pub mod testkit;

pub use command_policy::{CommandPolicy, CommandSource, MAX_REFUSING_S};
pub use operator::{Clock, Control, Damped, Idle, MissionOperator, Operator, Scripted};
pub use record::TickRecord;
pub use runtime::{Flow, Runtime, RuntimeConfig, RuntimeError, SETTLE_S};
pub use state::{GroundTruthState, StateSource};
