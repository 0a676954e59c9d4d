//! The one record each tick produces, for every sink: logs, the report, the live view, the
//! Rerun file, the teleop state stream, tests. Its buffers are allocated once and reused.

use crate::command_policy::CommandSource;
use locoman_commander::{Directive, FsmState, Mode, ModeRequest, VelocityCommand};
use locoman_control::wbic::WbcError;
use locoman_estimation::ActiveEstimator;
use locoman_model::Model;
use locoman_robot::{RobotCommand, SensorReadings};

/// What happened in one tick.
#[derive(Debug, Clone)]
pub struct TickRecord {
    /// Ticks since the runtime started (this one is `tick`).
    pub tick: u64,
    /// Time since the runtime started at this tick, s.
    pub time: f64,
    /// The control period, s.
    pub dt: f64,
    /// Time since the commander took over, s; `None` while settling on the PD stand.
    pub mission_time: Option<f64>,
    /// The readings the tick ran on.
    pub readings: SensorReadings,
    /// Whether `estimate_q`, `estimate_v` hold a state the controllers ran on (false before
    /// the first, while settling).
    pub has_estimate: bool,
    /// The estimator of the policy that produced it (`None` for another state source).
    pub estimator: Option<ActiveEstimator>,
    /// The configuration the controllers ran on (the last one when this tick did not run them).
    pub estimate_q: Vec<f64>,
    /// The estimated velocity.
    pub estimate_v: Vec<f64>,
    /// The commander's mode.
    pub state: FsmState,
    /// The mode request the commander got this tick (the last, if several) and whether it
    /// refused it.
    pub request: Option<ModeRequest>,
    /// The commanded base velocity.
    pub velocity: VelocityCommand,
    /// The jaw targets, rad.
    pub jaws: [f64; 2],
    /// What the commander asked of the controllers (`None` while settling or damped).
    pub directive: Option<Directive>,
    /// The command sent to the robot.
    pub command: RobotCommand,
    /// How the command came about.
    pub source: CommandSource,
    /// Why the controller refused the tick, if it did.
    pub refusal: Option<WbcError>,
    /// Wall time of the pipeline (estimation, commander, controller), s.
    pub compute_s: f64,
}

impl TickRecord {
    /// An empty record sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.actuated_joints().count();
        Self {
            tick: 0,
            time: 0.0,
            dt: 0.0,
            mission_time: None,
            readings: SensorReadings {
                q: vec![0.0; n],
                dq: vec![0.0; n],
                tau: vec![0.0; n],
                ..SensorReadings::default()
            },
            has_estimate: false,
            estimator: None,
            estimate_q: model.neutral_configuration(),
            estimate_v: vec![0.0; model.nv],
            state: FsmState::In(Mode::Stance),
            request: None,
            velocity: VelocityCommand::default(),
            jaws: [0.0; 2],
            directive: None,
            command: RobotCommand {
                joints: vec![Default::default(); n],
                gripper_jaws: [0.0; 2],
            },
            source: CommandSource::Stand,
            refusal: None,
            compute_s: 0.0,
        }
    }

    /// The estimated configuration, once there is one.
    pub fn estimate(&self) -> Option<&[f64]> {
        self.has_estimate.then_some(self.estimate_q.as_slice())
    }
}
