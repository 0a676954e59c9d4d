//! The per-tick pipeline, over any backend: read → estimator policy → commander → controller
//! (the whole-body controller, the seated controller, or joint targets straight to the joint
//! PD) → command policy → write → step. The rate is the backend's (`Robot::control_dt`: 400 Hz
//! in simulation, 500 Hz on the Go1); nothing here assumes one.
//!
//! A run first holds the PD stand for [`RuntimeConfig::settle_s`] (a freshly placed or freshly
//! stood-up robot settles onto its feet), then starts the Kalman filter and hands over to the
//! commander. Each tick fills one [`TickRecord`].
//!
//! A tick whose readings are not fresh (their time stamp did not advance: a state packet lost
//! or late on a real link) does not run the pipeline on the old readings again: the last command
//! stands ([`CommandSource::Stale`]) and the next fresh reading is taken with the time elapsed
//! since the last one, so the estimators and the commander's trajectories stay on the clock.

use crate::command_policy::{damping, CommandPolicy, CommandSource};
use crate::operator::{Clock, Control, Operator};
use crate::record::TickRecord;
use crate::state::StateSource;
use locoman_commander::{Commander, Directive, FsmState, JointTargets, Mode, Side};
use locoman_control::joint_pd::{stand_command_at, FrictionCompensation, GainSet};
use locoman_control::joint_ramp::{JointRamp, STAND_UP_S};
use locoman_control::seated::{HoldTargets, SeatedBimanual};
use locoman_control::wbic::ControllerOutput;
use locoman_control::wbic::{WbcConfig, WbcError, WholeBodyController};
use locoman_estimation::{EstimatorError, EstimatorPolicy, KalmanConfig, Support};
use locoman_model::Model;
use locoman_robot::{GroundTruth, Robot, RobotError, SensorReadings};
use std::time::Instant;

/// Settings of a run.
#[derive(Debug, Clone)]
pub struct RuntimeConfig {
    /// Time on the PD stand before the commander takes over, s (`f64::INFINITY`: the PD stand
    /// throughout).
    pub settle_s: f64,
    /// Base height of the PD stand held while settling, m (a scene's initial height in
    /// simulation; the stand-up's height on the real robot).
    pub stand_height: f64,
    /// The whole-body controller's settings.
    pub wbc: WbcConfig,
    /// The Kalman filter's noise settings.
    pub kalman: KalmanConfig,
    /// Whether the estimator follows the robot's support (Table III: the kinematic estimator
    /// on three feet, the seated one in the seat); `false` keeps the Kalman filter throughout.
    pub switch_estimators: bool,
    /// Friction fed forward on the leg motors ([`FrictionCompensation::GO1`] for the real
    /// robot and realistic simulated actuators, off for ideal ones).
    pub friction_compensation: FrictionCompensation,
}

/// Time on the PD stand before the commander takes over by default, s.
pub const SETTLE_S: f64 = 0.5;

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            settle_s: SETTLE_S,
            stand_height: 0.28,
            wbc: WbcConfig::default(),
            kalman: KalmanConfig::default(),
            switch_estimators: true,
            friction_compensation: FrictionCompensation::OFF,
        }
    }
}

impl RuntimeConfig {
    /// The defaults, with the PD stand at base height `height` (m) while settling (a scene's
    /// initial height).
    pub fn standing_at(height: f64) -> Self {
        Self {
            stand_height: height,
            ..Self::default()
        }
    }
}

/// Why a run could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// The settings are not usable.
    #[error("runtime settings: {0}")]
    Config(String),
    /// The controller could not be built.
    #[error("whole-body controller: {0}")]
    Controller(#[from] WbcError),
    /// The estimator refused its readings.
    #[error("estimator: {0}")]
    Estimator(#[from] EstimatorError),
    /// The backend refused a command or failed.
    #[error("robot: {0}")]
    Robot(#[from] RobotError),
    /// The backend's control period is not a positive finite number.
    #[error("the backend's control period {0} s is not positive and finite")]
    ControlPeriod(f64),
    /// The state source needs ground truth and the backend has none (a real robot).
    #[error("this backend has no ground truth to run the controllers on")]
    NoGroundTruth,
}

/// Whether a run goes on after a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep ticking.
    Continue,
    /// The operator asked to stop.
    Stop,
}

/// The pipeline (see the module docs).
pub struct Runtime {
    model: Model,
    config: RuntimeConfig,
    commander: Commander,
    state: Box<dyn StateSource>,
    /// `None` in a [`Runtime::stand_only`] runtime (a model the WBIC cannot control).
    wbc: Option<WholeBodyController>,
    /// Whether the whole-body controller's output is this tick's.
    wbc_fresh: bool,
    seated: Option<SeatedBimanual>,
    seated_joints: Option<JointTargets>,
    commands: CommandPolicy,
    stand: locoman_robot::RobotCommand,
    damping: locoman_robot::RobotCommand,
    ticks: u64,
    time: f64,
    /// The control period in use: (tick it started at, period in s, time it started at).
    rate: (u64, f64, f64),
    /// Time stamp of the last readings the pipeline ran on, s.
    last_reading_time: Option<f64>,
    /// Control time since those readings, s (ticks that had no fresh reading).
    pending_dt: f64,
    /// Ticks without a fresh reading.
    stale: usize,
    /// An operator's own state for this tick (see `Operator::state`), and whether it is in use.
    ext_q: Vec<f64>,
    ext_v: Vec<f64>,
    external: bool,
    /// Runtime time of the last (re)start, s.
    started_at: f64,
    /// After a restart: the slow stand-up from where the joints are (made at the first tick),
    /// and the settle time it adds, s.
    stand_up: Option<JointRamp>,
    stand_up_pending: bool,
    settle_extra: f64,
    record: TickRecord,
}

impl Runtime {
    /// A runtime for `model`, on the estimator policy (Kalman filter, kinematic estimator in
    /// the single-arm modes, seated estimator in bimanual mode).
    pub fn new(model: &Model, config: RuntimeConfig) -> Result<Self, RuntimeError> {
        let policy = EstimatorPolicy::new(model, config.kalman)?;
        Self::with_state_source(model, config, Box::new(policy))
    }

    /// A runtime for `model` whose controllers run on `state` (e.g.
    /// [`crate::state::GroundTruthState`], or an estimator under test).
    pub fn with_state_source(
        model: &Model,
        config: RuntimeConfig,
        state: Box<dyn StateSource>,
    ) -> Result<Self, RuntimeError> {
        let wbc = WholeBodyController::new(model, config.wbc.clone())?;
        Self::build(model, config, state, Some(wbc))
    }

    fn build(
        model: &Model,
        config: RuntimeConfig,
        state: Box<dyn StateSource>,
        wbc: Option<WholeBodyController>,
    ) -> Result<Self, RuntimeError> {
        if config.settle_s.is_nan() || config.settle_s < 0.0 {
            return Err(RuntimeError::Config(format!(
                "settle_s = {} must be non-negative (infinite: the PD stand throughout)",
                config.settle_s
            )));
        }
        if !(config.stand_height.is_finite() && config.stand_height > 0.0) {
            return Err(RuntimeError::Config(format!(
                "stand_height = {} m must be positive",
                config.stand_height
            )));
        }
        Ok(Self {
            model: model.clone(),
            commander: Commander::new(model),
            state,
            wbc,
            wbc_fresh: false,
            seated: SeatedBimanual::new(model).ok(),
            seated_joints: None,
            commands: CommandPolicy::new(model)
                .with_friction_compensation(config.friction_compensation),
            stand: stand_command_at(model, config.stand_height),
            damping: damping(model.actuated_joints().count(), [0.0; 2]),
            ticks: 0,
            time: 0.0,
            rate: (0, 0.0, 0.0),
            last_reading_time: None,
            pending_dt: 0.0,
            stale: 0,
            ext_q: model.neutral_configuration(),
            ext_v: vec![0.0; model.nv],
            external: false,
            started_at: 0.0,
            stand_up: None,
            stand_up_pending: false,
            settle_extra: 0.0,
            record: TickRecord::new(model),
            config,
        })
    }

    /// A runtime that holds any model on the PD stand throughout (its joints at
    /// [`locoman_model::assets::standing_configuration`]'s angles, with weight feed-forward):
    /// for a fixed base or a robot other than LocoMan / Go1, which the estimators and the
    /// whole-body controller do not model. `config.settle_s` is taken as infinite.
    pub fn stand_only(model: &Model, config: RuntimeConfig) -> Result<Self, RuntimeError> {
        let config = RuntimeConfig {
            settle_s: f64::INFINITY,
            ..config
        };
        // Never settled, so the pipeline never runs: no controller and no estimate are needed.
        let state = Box::new(crate::GroundTruthState::new(model));
        Self::build(model, config, state, None)
    }

    /// Starts afresh at the current time: a new commander and estimators, settling on the PD
    /// stand first (after an e-stop is reset).
    pub fn restart(&mut self) {
        self.commander = Commander::new(&self.model);
        self.state.restart();
        self.seated_joints = None;
        self.commands = CommandPolicy::new(&self.model)
            .with_friction_compensation(self.config.friction_compensation);
        self.last_reading_time = None;
        self.pending_dt = 0.0;
        self.started_at = self.time;
        // Never a jump back onto the PD stand (a lying robot was thrown 0.9 m up): the joints
        // first move from where they are to the stand in STAND_UP_S, then settle.
        self.stand_up = None;
        self.stand_up_pending = true;
        self.settle_extra = STAND_UP_S;
    }

    /// [`Self::restart`] for a robot known to stand at the standing pose already (a backend's
    /// own checked stand-up just put it there): no slow stand-up, only the settle.
    pub fn restart_standing(&mut self) {
        self.restart();
        self.stand_up_pending = false;
        self.settle_extra = 0.0;
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The commander (its mode, velocity, jaw targets…).
    pub fn commander(&self) -> &Commander {
        &self.commander
    }

    /// The commander, to command it directly.
    pub fn commander_mut(&mut self) -> &mut Commander {
        &mut self.commander
    }

    /// The state the controllers run on.
    pub fn state(&self) -> &dyn StateSource {
        self.state.as_ref()
    }

    /// The whole-body controller's output of the last tick, if it ran and took the tick.
    pub fn wbc_output(&self) -> Option<&ControllerOutput> {
        self.wbc
            .as_ref()
            .filter(|_| self.wbc_fresh)
            .map(|w| w.output())
    }

    /// The record of the last tick.
    pub fn record(&self) -> &TickRecord {
        &self.record
    }

    /// Ticks the controller refused so far (since the last restart).
    pub fn refused(&self) -> usize {
        self.commands.refused
    }

    /// Whether the robot is sitting down (or held down) after the controller kept refusing;
    /// only [`Self::restart`] ends it.
    pub fn sitting_down(&self) -> bool {
        self.commands.sitting_down()
    }

    /// Ticks sent from the controlled sit-down because the controller kept refusing (since the
    /// last restart; see [`crate::command_policy`]).
    pub fn sat_down(&self) -> usize {
        self.commands.sat_down
    }

    /// Ticks that had no fresh reading (the last command stood), since the start.
    pub fn stale_ticks(&self) -> usize {
        self.stale
    }

    /// Time since the runtime started, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The PD stand held while settling.
    pub fn stand(&self) -> &locoman_robot::RobotCommand {
        &self.stand
    }

    /// One tick on `robot`: the pipeline on its readings, the command written, the robot
    /// stepped; then `operator` sees the record.
    pub fn tick<R: Robot + ?Sized>(
        &mut self,
        robot: &mut R,
        operator: &mut dyn Operator,
    ) -> Result<Flow, RuntimeError> {
        let dt = robot.control_dt();
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RuntimeError::ControlPeriod(dt));
        }
        let flow = self.compute(robot.read(), robot.truth(), dt, operator)?;
        robot.write(&self.record.command)?;
        robot.step()?;
        operator.observe(&self.record);
        Ok(flow)
    }

    /// Runs up to `ticks` ticks (until the operator stops when `None`), calling `each` with the
    /// robot and the record after every tick (logs, reports, metrics). Returns the ticks run.
    ///
    /// ```
    /// use locoman_commander::Mission;
    /// use locoman_robot::GroundTruthSource;
    /// use locoman_runtime::{CommandSource, MissionOperator, Runtime, RuntimeConfig, RuntimeError};
    /// use locoman_sim::{Scene, SimRobot};
    ///
    /// let model = locoman_model::assets::locoman();
    /// let scene = Scene::builtin("flat").unwrap();
    /// let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene).unwrap();
    /// let mut runtime = Runtime::new(&model, RuntimeConfig::standing_at(scene.sim.initial_height))?;
    /// // Crouch 2 cm half a second after the settling ends.
    /// let mission = Mission::from_toml("[[step]]\nat = 0.5\ntorso = { z = -0.02 }\n").unwrap();
    /// let mut operator = MissionOperator::new(mission);
    /// let mut refused = 0;
    /// let ticks = runtime.run(&mut robot, &mut operator, Some(1200), |_robot, record| {
    ///     refused += usize::from(record.source == CommandSource::LastSafe);
    ///     Ok::<(), RuntimeError>(())
    /// })?;
    /// assert_eq!((ticks, refused), (1200, 0));
    /// assert!(robot.ground_truth().q[2] > 0.2, "still standing");
    /// # Ok::<(), RuntimeError>(())
    /// ```
    pub fn run<R: Robot, E: From<RuntimeError>>(
        &mut self,
        robot: &mut R,
        operator: &mut dyn Operator,
        ticks: Option<usize>,
        mut each: impl FnMut(&R, &TickRecord) -> Result<(), E>,
    ) -> Result<usize, E> {
        let mut k = 0;
        while ticks.is_none_or(|n| k < n) {
            let flow = self.tick(robot, operator)?;
            k += 1;
            each(robot, &self.record)?;
            if flow == Flow::Stop {
                break;
            }
        }
        Ok(k)
    }

    /// Counts a tick of `dt` (s). The time is `ticks · dt` since the last change of rate,
    /// exactly, not a running sum whose rounding would drift from the tick count.
    fn advance(&mut self, dt: f64) {
        if dt != self.rate.1 {
            self.rate = (self.ticks, dt, self.time);
        }
        self.ticks += 1;
        let (since, dt, at) = self.rate;
        self.time = at + (self.ticks - since) as f64 * dt;
    }

    /// The state the controllers ran on into the record (kept as it is on ticks that run
    /// nothing).
    fn copy_estimate(&mut self) {
        let rec = &mut self.record;
        rec.has_estimate = true;
        if self.external {
            rec.estimator = None;
            rec.estimate_q.copy_from_slice(&self.ext_q);
            rec.estimate_v.copy_from_slice(&self.ext_v);
        } else {
            rec.estimator = self.state.estimator();
            rec.estimate_q.copy_from_slice(self.state.q());
            rec.estimate_v.copy_from_slice(self.state.v());
        }
    }

    /// Time since the commander took over (settling ended), s; `None` while settling. Within
    /// half a tick of the end counts as settled, as the ticks' sum of `dt` rounds.
    fn mission_time(&self, dt: f64) -> Option<f64> {
        let since = self.time - self.started_at;
        let settle = self.config.settle_s + self.settle_extra;
        (since + 0.5 * dt >= settle).then(|| (since - settle).max(0.0))
    }

    /// The pipeline for readings `r` with control period `dt` (s): fills the record, its
    /// command included, and counts the tick. For callers that talk to the robot themselves
    /// (write the record's command, then step).
    pub fn compute(
        &mut self,
        r: &SensorReadings,
        truth: Option<&GroundTruth>,
        dt: f64,
        operator: &mut dyn Operator,
    ) -> Result<Flow, RuntimeError> {
        let began = Instant::now();
        let clock = Clock {
            tick: self.ticks,
            time: self.time,
            dt,
            mission_time: self.mission_time(dt),
        };
        let requests = self.commander.requests();
        let mut control = operator.command(&clock, &mut self.commander);
        self.record.request = if self.commander.requests() != requests {
            self.commander.last_request().cloned()
        } else {
            None
        };
        if control == Control::Restart {
            self.restart();
            control = Control::Run;
        }
        let mission_time = self.mission_time(dt);
        let settled = mission_time.is_some();
        let rec = &mut self.record;
        rec.tick = self.ticks;
        rec.time = self.time;
        rec.dt = dt;
        rec.mission_time = mission_time;
        rec.readings.clone_from(r);
        rec.directive = None;
        rec.refusal = None;
        self.wbc_fresh = false;
        if control == Control::Damp {
            self.damping.gripper_jaws = self.commander.jaws();
            rec.command.clone_from(&self.damping);
            rec.source = CommandSource::Damping;
            // The estimator keeps running, so that what is streamed is where the robot is
            // (a falling robot, not the last standing pose).
            // A stale reading is skipped as in the pipeline below: its tick's time goes to the
            // next fresh one.
            if self.last_reading_time == Some(r.time) {
                self.pending_dt += dt;
            } else {
                self.last_reading_time = Some(r.time);
                let dt = dt + std::mem::take(&mut self.pending_dt);
                self.state.update(r, truth, dt, Support::Legs)?;
                self.copy_estimate();
            }
        } else if !settled {
            if std::mem::take(&mut self.stand_up_pending) {
                self.stand_up = Some(JointRamp::stand_up(&self.model, &r.q, self.time));
            }
            let jaws = self.commander.jaws();
            let rec = &mut self.record;
            match self.stand_up.as_mut() {
                Some(ramp) => rec.command = ramp.command(self.time, jaws),
                None => rec.command.clone_from(&self.stand),
            }
            rec.source = CommandSource::Stand;
        } else if self.last_reading_time == Some(r.time) && rec.has_estimate {
            // No fresh reading this tick (a state packet lost or late): the pipeline does not
            // run on the old one again; the last command stands and the next fresh reading is
            // taken with the time since the last one.
            self.pending_dt += dt;
            self.stale += 1;
            rec.source = CommandSource::Stale;
        } else {
            let dt = dt + std::mem::take(&mut self.pending_dt);
            self.last_reading_time = Some(r.time);
            let support = match self.commander.state() {
                _ if !self.config.switch_estimators => Support::Legs,
                FsmState::In(Mode::Bimanual) => Support::Seated,
                FsmState::In(Mode::SingleFoot(side) | Mode::SingleGripper(side)) => {
                    let mut stance = [true; 4];
                    stance[if side == Side::Right { 0 } else { 1 }] = false;
                    Support::Kinematic { stance }
                }
                _ => Support::Legs,
            };
            let support = operator.support().unwrap_or(support);
            self.state.update(r, truth, dt, support)?;
            self.external = match operator.state() {
                Some((q, v)) if q.len() == self.ext_q.len() && v.len() == self.ext_v.len() => {
                    self.ext_q.copy_from_slice(q);
                    self.ext_v.copy_from_slice(v);
                    true
                }
                Some((q, v)) => {
                    return Err(RuntimeError::Config(format!(
                        "an operator's state of {} / {} coordinates for a model of {} / {}",
                        q.len(),
                        v.len(),
                        self.ext_q.len(),
                        self.ext_v.len()
                    )))
                }
                None => false,
            };
            let (q, v) = if self.external {
                (self.ext_q.as_slice(), self.ext_v.as_slice())
            } else {
                (self.state.q(), self.state.v())
            };
            let directive = match operator.directive(&clock, q, v) {
                Some(d) => d,
                None => self.commander.tick(q, v, dt),
            };
            let set = operator
                .gains()
                .unwrap_or(if self.commander.state().trotting() {
                    GainSet::Locomotion
                } else {
                    GainSet::Manipulation
                });
            let jaws = self.commander.jaws();
            let time = self.time;
            let model = &self.model;
            // Sitting down after the controller kept refusing: that stands, whatever the
            // controllers would say, until the operator restarts the run.
            let sitting = self.commands.sit_down_command(time, jaws);
            let (command, source) = if let Some(c) = sitting {
                c
            } else {
                match &directive {
                    Directive::WholeBody(cmd) => {
                        let Some(wbc) = self.wbc.as_mut() else {
                            return Err(RuntimeError::Config(
                                "a whole-body directive for a runtime without the whole-body controller (stand only)".into(),
                            ));
                        };
                        let result = wbc.compute(q, v, cmd);
                        self.wbc_fresh = result.is_ok();
                        if let Err(e) = &result {
                            self.record.refusal = Some(e.clone());
                        }
                        let result = result.map(|o| {
                            (o.q_des.as_slice(), o.dq_des.as_slice(), o.tau_ff.as_slice())
                        });
                        self.commands
                            .next(model, result, set, jaws, &self.stand, &r.q, time)
                    }
                    Directive::Joints(j) => self.commands.joints(j, set, jaws),
                    Directive::Seated(s) => {
                        let seated = self.seated.as_mut().ok_or(WbcError::BadInput {
                            reason: "seated bimanual needs a LocoMan model".into(),
                        });
                        let hold = HoldTargets {
                            q_des: &s.hold.q_des,
                            dq_des: &s.hold.dq_des,
                            tau_ff: &s.hold.tau_ff,
                        };
                        match seated.and_then(|c| c.compute(q, v, &s.grippers, hold)) {
                            Ok(o) => {
                                // The hold's gains; every joint's targets from the controller.
                                let j = self.seated_joints.get_or_insert_with(|| s.hold.clone());
                                j.leg_gains = s.hold.leg_gains;
                                j.q_des.clone_from(&o.q_des);
                                j.dq_des.clone_from(&o.dq_des);
                                j.tau_ff.clone_from(&o.tau_ff);
                                self.commands.joints(j, set, jaws)
                            }
                            Err(e) => {
                                self.record.refusal = Some(e.clone());
                                self.commands.next(
                                    model,
                                    Err(e),
                                    set,
                                    jaws,
                                    &self.stand,
                                    &r.q,
                                    time,
                                )
                            }
                        }
                    }
                }
            };
            let rec = &mut self.record;
            let sent = std::mem::replace(&mut rec.command, command);
            self.commands.recycle(sent);
            rec.source = source;
            rec.directive = Some(directive);
            self.copy_estimate();
        }
        let rec = &mut self.record;
        rec.state = self.commander.state();
        rec.velocity = self.commander.velocity();
        rec.jaws = self.commander.jaws();
        rec.compute_s = began.elapsed().as_secs_f64();
        self.advance(dt);
        Ok(if control == Control::Stop {
            Flow::Stop
        } else {
            Flow::Continue
        })
    }
}
