//! Bimanual: stance ↔ bimanual run the stand-up and sit-down of [`crate::bimanual`] at joint
//! level; seated, the two grippers follow their poses on reaching the seat plus the bimanual
//! offsets.

use super::shared::{approach, Shared};
use super::{ModeCommander, Step};
use crate::bimanual::Progress;
use crate::directive::Directive;
use crate::mission::TorsoOffset;

/// The bimanual commander: its state is the shared [`crate::BimanualCommander`]'s, which
/// keeps the stand-up's phase and the seat.
pub(crate) struct BimanualMode;

impl ModeCommander for BimanualMode {
    /// The stand-up; seated on success, back in stance if the rise failed.
    fn enter(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Step {
        let Some(b) = shared.bimanual.as_mut() else {
            return Step::Aborted(shared.stance_directive(q, dt));
        };
        let starting = b.is_idle();
        if starting {
            b.start_stand_up(q);
            b.set_offsets([TorsoOffset::default(); 2]);
        }
        let (directive, progress) = b.tick(q, dt);
        if starting {
            shared.manip_target = TorsoOffset::default();
        }
        match progress {
            Progress::Seated => {
                let grippers = shared.limbs_at(q).map(|(_, e, _)| e);
                if let (Some(b), Some(homes)) = (shared.bimanual.as_mut(), grippers) {
                    b.seat(homes);
                }
                Step::Finished(directive)
            }
            Progress::Failed => {
                shared.unanchor_stance();
                Step::Aborted(directive)
            }
            Progress::Running | Progress::Down => Step::Running(directive),
        }
    }

    fn tick(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Directive {
        match shared.bimanual.as_mut() {
            Some(b) => b.seated(dt, approach),
            None => shared.stance_directive(q, dt),
        }
    }

    /// The sit-down; stance anchored where it ends.
    fn leave(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Step {
        let Some(b) = shared.bimanual.as_mut() else {
            return shared.finished_in_stance(q, dt);
        };
        if b.is_in_seat() {
            b.start_sit_down(q);
        }
        let (directive, progress) = b.tick(q, dt);
        if progress == Progress::Down {
            shared.unanchor_stance();
            return Step::Finished(directive);
        }
        Step::Running(directive)
    }
}
