//! Locomotion: trotting at the commanded velocity. Stance → locomotion starts the gait at
//! once; locomotion → stance commands zero velocity, waits at least
//! [`STOP_SETTLE_S`](crate::commander::STOP_SETTLE_S), and ends at the first instant the gait
//! has all four feet down, anchoring the stance pose at the gait's torso target (no jump).

use super::shared::Shared;
use super::{ModeCommander, Step};
use crate::commander::STOP_SETTLE_S;
use crate::directive::Directive;
use crate::{LocomotionCommander, VelocityCommand};
use locoman_control::wbic::OrientationTarget;

/// The locomotion commander: the gait, and how long the robot has been stopping, s.
pub(crate) struct LocomotionMode {
    gait: LocomotionCommander,
    stopping_for: f64,
}

impl LocomotionMode {
    pub fn new(gait: LocomotionCommander) -> Self {
        Self {
            gait,
            stopping_for: 0.0,
        }
    }

    pub fn gait_mut(&mut self) -> &mut LocomotionCommander {
        &mut self.gait
    }
}

impl ModeCommander for LocomotionMode {
    fn enter(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Step {
        shared.anchor = None;
        Step::Finished(self.tick(shared, q, v, dt))
    }

    fn tick(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Directive {
        let arms = shared.folded_arms(q);
        Directive::WholeBody(self.gait.command(q, v, dt, shared.velocity, arms))
    }

    fn leave(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Step {
        let arms = shared.folded_arms(q);
        self.stopping_for += dt;
        stop_trotting(
            shared,
            &mut self.gait,
            self.stopping_for,
            Tick { q, v, dt },
            arms,
            true,
            arms,
        )
    }
}

/// One tick's state and time step.
#[derive(Clone, Copy)]
pub(crate) struct Tick<'a> {
    pub q: &'a [f64],
    pub v: &'a [f64],
    pub dt: f64,
}

/// A trotting mode → stance, `stopping_for` seconds into the stop: trots on the spot at zero
/// velocity with the arms at `held`; once `ready`, at least [`STOP_SETTLE_S`] in, the tracked
/// velocity ramped down to rest and at an instant with four feet down, anchors stance at the
/// gait's torso target (no jump) and finishes with the stance command with `arms`.
pub(crate) fn stop_trotting(
    shared: &mut Shared,
    gait: &mut LocomotionCommander,
    stopping_for: f64,
    t: Tick<'_>,
    held: [OrientationTarget; 2],
    ready: bool,
    arms: [OrientationTarget; 2],
) -> Step {
    let cmd = gait.command(t.q, t.v, t.dt, VelocityCommand::default(), held);
    let at_rest = gait.tracked_velocity() == VelocityCommand::default();
    if ready && stopping_for >= STOP_SETTLE_S && at_rest && gait.all_feet_down() {
        let (p, yaw) = gait.torso_target();
        shared.anchor_stance(p, yaw);
        return Step::Finished(Directive::WholeBody(shared.stance_command(t.q, t.dt, arms)));
    }
    Step::Running(Directive::WholeBody(cmd))
}
