//! Stance: four feet down, the torso at its anchor plus the approached offset (or on the
//! operator's torso path). It is the hub: there is no switch into or out of it.

use super::shared::Shared;
use super::{ModeCommander, Step};
use crate::directive::Directive;

/// The stance commander (all its state is the shared torso target).
pub(crate) struct StanceMode;

impl ModeCommander for StanceMode {
    fn enter(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Step {
        shared.finished_in_stance(q, dt)
    }

    fn tick(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Directive {
        shared.stance_directive(q, dt)
    }

    fn leave(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Step {
        shared.finished_in_stance(q, dt)
    }
}
