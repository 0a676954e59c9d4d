//! Who tells the commander what to do: an [`Operator`] is asked once per tick, before the
//! commander runs, and sees the tick's record after the robot stepped. A timed mission
//! ([`MissionOperator`]), a teleoperation command path, an experiment's script — each is an
//! operator of the same runtime.

use crate::record::TickRecord;
use locoman_commander::{Commander, Directive, Mission};
use locoman_control::joint_pd::GainSet;
use locoman_estimation::Support;

/// The runtime's clock at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Ticks since the runtime started.
    pub tick: u64,
    /// Time since the runtime started, s.
    pub time: f64,
    /// This tick's control period, s (the backend's).
    pub dt: f64,
    /// Time since the robot settled and the commander took over, s; `None` while settling.
    pub mission_time: Option<f64>,
}

/// What an operator asks of the runtime for one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Control {
    /// Run the pipeline.
    #[default]
    Run,
    /// Damp every joint this tick instead (an e-stop); the pipeline does not run.
    Damp,
    /// Start afresh — a new commander and estimators, settling on the PD stand first — then run.
    Restart,
    /// End the run after this tick's command has gone out (the pipeline runs once more).
    Stop,
}

/// Gives the commander its commands (see the module docs).
pub trait Operator {
    /// Called every tick before the commander runs (also while settling, when
    /// `clock.mission_time` is `None`: commands given then are taken when the commander starts).
    fn command(&mut self, clock: &Clock, commander: &mut Commander) -> Control;

    /// The support to estimate for this tick instead of the one the commander's mode implies
    /// (an experiment that holds the feet still while only the torso moves); `None`, the
    /// default: the mode's.
    fn support(&mut self) -> Option<Support> {
        None
    }

    /// The state `(q, v)` (model convention) the controllers run on this tick instead of the
    /// state source's (an estimator under test); `None`, the default: the source's.
    fn state(&self) -> Option<(&[f64], &[f64])> {
        None
    }

    /// The joint PD gain set for this tick instead of the one the commander's mode implies (a
    /// test of a mode commander driven on its own); `None`, the default: the mode's.
    fn gains(&self) -> Option<GainSet> {
        None
    }

    /// A directive of the operator's own for this tick, on the state `(q, v)` the controllers
    /// run on, instead of the commander's (tests and experiments that drive the controllers
    /// directly); `None`, the default: the commander's.
    fn directive(&mut self, _clock: &Clock, _q: &[f64], _v: &[f64]) -> Option<Directive> {
        None
    }

    /// Sees each tick's record after the robot stepped (state streams, progress).
    fn observe(&mut self, _record: &TickRecord) {}
}

/// No commands: the commander holds its stance.
#[derive(Debug, Clone, Copy, Default)]
pub struct Idle;

impl Operator for Idle {
    fn command(&mut self, _clock: &Clock, _commander: &mut Commander) -> Control {
        Control::Run
    }
}

/// An operator driven from outside the loop, tick by tick: a script sets the directive the
/// controllers run this tick (instead of the commander's) and, optionally, the support the
/// estimator assumes. For experiments and tests that drive the controllers directly.
#[derive(Debug, Clone, Default)]
pub struct Scripted {
    /// The directive for the next tick (taken by it); `None`: the commander's.
    pub next: Option<Directive>,
    /// The support to estimate for (kept until changed); `None`: the mode's.
    pub support: Option<Support>,
    /// The joint PD gain set (kept until changed); `None`: the mode's.
    pub gains: Option<GainSet>,
    /// The state the controllers run on (kept until changed); `None`: the state source's.
    pub state: Option<(Vec<f64>, Vec<f64>)>,
}

impl Operator for Scripted {
    fn command(&mut self, _clock: &Clock, _commander: &mut Commander) -> Control {
        Control::Run
    }
    fn support(&mut self) -> Option<Support> {
        self.support
    }
    fn directive(&mut self, _clock: &Clock, _q: &[f64], _v: &[f64]) -> Option<Directive> {
        self.next.take()
    }
    fn gains(&self) -> Option<GainSet> {
        self.gains
    }
    fn state(&self) -> Option<(&[f64], &[f64])> {
        self.state
            .as_ref()
            .map(|(q, v)| (q.as_slice(), v.as_slice()))
    }
}

/// Every joint damped, the pipeline not run (an e-stop being held).
#[derive(Debug, Clone, Copy, Default)]
pub struct Damped;

impl Operator for Damped {
    fn command(&mut self, _clock: &Clock, _commander: &mut Commander) -> Control {
        Control::Damp
    }
}

/// A timed mission: each step handed to the commander when the mission clock reaches it. A
/// refused step is logged and skipped (the robot keeps what it was doing).
#[derive(Debug, Clone)]
pub struct MissionOperator {
    mission: Mission,
    next: usize,
}

impl MissionOperator {
    /// An operator for `mission`.
    pub fn new(mission: Mission) -> Self {
        Self { mission, next: 0 }
    }

    /// True when every step has been handed to the commander.
    pub fn finished(&self) -> bool {
        self.next >= self.mission.steps.len()
    }

    /// The mission.
    pub fn mission(&self) -> &Mission {
        &self.mission
    }
}

impl Operator for MissionOperator {
    fn command(&mut self, clock: &Clock, c: &mut Commander) -> Control {
        let Some(t) = clock.mission_time else {
            return Control::Run;
        };
        while self.next < self.mission.steps.len() && self.mission.steps[self.next].at <= t {
            let step = &self.mission.steps[self.next];
            self.next += 1;
            let results = [
                step.velocity.map(|v| c.set_velocity(v.into())),
                step.torso.map(|o| c.set_torso_offset(o)),
                step.height.map(|h| c.set_locomotion_height(Some(h))),
                step.manipulation.map(|o| c.set_manipulation_offset(o)),
                step.jaws.map(|j| c.set_jaws(j)),
                step.bimanual
                    .map(|b| c.set_bimanual_offsets([b.right, b.left])),
            ];
            for e in results.into_iter().flatten().filter_map(Result::err) {
                tracing::warn!("t = {t:.2} s: {e}");
            }
            if let Some(mode) = step.request {
                match c.request(mode) {
                    Ok(()) => tracing::info!("t = {t:.2} s: {mode:?} requested"),
                    Err(e) => tracing::warn!("t = {t:.2} s: request {mode:?} refused: {e}"),
                }
            }
        }
        Control::Run
    }
}
