//! The mode commanders behind the [`crate::Commander`]: one per operation mode, each behind
//! [`ModeCommander`] — how the robot enters the mode from stance, what it does in it, and how it
//! gets back to stance. The commander holds the active one as an [`ActiveMode`], created when
//! its request is accepted and dropped once the robot is back in stance; the FSM state says
//! which of the three runs this tick. A mode's own state lives in its commander, so nothing
//! outside it can read state that the mode does not have.

mod bimanual;
mod loco_manipulation;
mod locomotion;
pub(crate) mod shared;
mod single_limb;
mod stance;

use crate::directive::Directive;
use crate::fsm::Mode;
use crate::switchers::Manipulated;
use crate::LocomotionCommander;
use shared::Shared;

/// Where a switch between stance and a mode stands after one tick, with the tick's directive.
pub(crate) enum Step {
    /// The switch goes on.
    Running(Directive),
    /// The switch ended this tick: the robot is in the target mode.
    Finished(Directive),
    /// The switch failed: the robot is back in stance.
    Aborted(Directive),
}

/// One operation mode's commander (see the module doc). Each method is one control tick at
/// state `(q, v)` (model convention), `dt` seconds after the last.
pub(crate) trait ModeCommander {
    /// One tick of the switch from stance into the mode.
    fn enter(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Step;
    /// One tick in the mode.
    fn tick(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Directive;
    /// One tick of the switch back to stance (never [`Step::Aborted`]).
    fn leave(&mut self, shared: &mut Shared, q: &[f64], v: &[f64], dt: f64) -> Step;
}

/// The active mode's commander with its state (boxed: made at a request, never in a tick).
pub(crate) enum ActiveMode {
    Stance(stance::StanceMode),
    Locomotion(Box<locomotion::LocomotionMode>),
    LocoManipulation(Box<loco_manipulation::LocoManipulationMode>),
    SingleLimb(Box<single_limb::SingleLimbMode>),
    Bimanual(bimanual::BimanualMode),
}

impl ActiveMode {
    /// Stance, the hub every switch passes through.
    pub fn stance() -> Self {
        ActiveMode::Stance(stance::StanceMode)
    }

    /// The commander for `mode`, or why this robot cannot have that mode.
    pub fn new(mode: Mode, shared: &Shared) -> Result<Self, String> {
        let robot = &shared.model.name;
        let no_grippers = || format!("robot `{robot}` has no grippers");
        let gait = || {
            shared
                .new_gait()
                .ok_or_else(|| format!("robot `{robot}` has no legs"))
        };
        Ok(match mode {
            Mode::Stance => Self::stance(),
            Mode::Locomotion => {
                ActiveMode::Locomotion(Box::new(locomotion::LocomotionMode::new(gait()?)))
            }
            Mode::LocoManipulation => {
                shared.limbs.as_ref().ok_or_else(no_grippers)?;
                ActiveMode::LocoManipulation(Box::new(
                    loco_manipulation::LocoManipulationMode::new(gait()?),
                ))
            }
            Mode::SingleFoot(side) | Mode::SingleGripper(side) => {
                shared.limbs.as_ref().ok_or_else(no_grippers)?;
                let what = match mode {
                    Mode::SingleFoot(_) => Manipulated::Foot,
                    _ => Manipulated::Gripper,
                };
                ActiveMode::SingleLimb(Box::new(single_limb::SingleLimbMode::new(what, side)))
            }
            Mode::Bimanual => {
                if shared.limbs.is_none() || shared.bimanual.is_none() {
                    return Err(
                        "the model lacks the legs, arms or grippers the stand-up drives".into(),
                    );
                }
                ActiveMode::Bimanual(bimanual::BimanualMode)
            }
        })
    }

    /// The commander, behind the trait.
    pub fn commander(&mut self) -> &mut dyn ModeCommander {
        match self {
            ActiveMode::Stance(m) => m,
            ActiveMode::Locomotion(m) => m.as_mut(),
            ActiveMode::LocoManipulation(m) => m.as_mut(),
            ActiveMode::SingleLimb(m) => m.as_mut(),
            ActiveMode::Bimanual(m) => m,
        }
    }

    /// The gait of a trotting mode.
    pub fn gait_mut(&mut self) -> Option<&mut LocomotionCommander> {
        match self {
            ActiveMode::Locomotion(m) => Some(m.gait_mut()),
            ActiveMode::LocoManipulation(m) => Some(m.gait_mut()),
            _ => None,
        }
    }
}
