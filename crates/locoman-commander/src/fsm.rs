//! The operation-mode state machine (paper §IV-C, docs/reference-notes.md §5): STANCE is the hub, and every change
//! of mode passes through it.
//!
//! | from \ to | stance | locomotion | loco-manipulation | single foot (L/R) | single gripper (L/R) | bimanual |
//! |---|---|---|---|---|---|---|
//! | stance | – | ✓ | ✓ | ✓ | ✓ | ✓ |
//! | any other mode | ✓ | – | – | – | – | – |
//!
//! A request is either accepted, which starts a transition that a mode switcher drives to its
//! end (`finish_transition`), or refused with a [`Refusal`]. The refusal gives a reason and
//! leaves the mode as it was. Requests are never queued: a request that arrives mid-transition
//! is refused.

/// Which front leg (and its gripper) a single-arm mode uses (the model's layout side).
pub use locoman_model::layout::Side;

/// An operation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Four feet down, torso 6D.
    Stance,
    /// Trotting.
    Locomotion,
    /// Trotting with the gripper orientations held in the world.
    LocoManipulation,
    /// One front foot lifted and moved.
    SingleFoot(Side),
    /// One front leg lifted, its gripper moved in 6D.
    SingleGripper(Side),
    /// Standing on the rear legs, both grippers in 6D.
    Bimanual,
}

/// A mode request the commander got, and whether it refused it (for logs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModeRequest {
    /// The mode asked for.
    pub mode: Mode,
    /// Why it was refused (`None`: accepted).
    pub refusal: Option<Refusal>,
}

/// Why a request was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// The FSM is already in the requested mode.
    AlreadyThere(Mode),
    /// The change is not in the transition table (it must pass through stance).
    NotAllowed {
        /// Current mode.
        from: Mode,
        /// Requested mode.
        to: Mode,
    },
    /// The mode cannot run on this robot (e.g. no grippers in the model).
    Unavailable {
        /// Requested mode.
        mode: Mode,
        /// Why.
        reason: String,
    },
    /// A transition is under way.
    InTransition {
        /// Where it comes from.
        from: Mode,
        /// Where it goes.
        to: Mode,
    },
}

/// Where the FSM is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FsmState {
    /// Settled in a mode.
    In(Mode),
    /// Switching between two modes.
    Switching {
        /// The mode left.
        from: Mode,
        /// The mode entered.
        to: Mode,
    },
}

/// Short snake-case names for logs, reports and the teleop state stream: `stance`,
/// `locomotion`, `loco_manipulation`, `single_foot_right`, `single_gripper_left`, `bimanual`.
impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Mode::Stance => f.write_str("stance"),
            Mode::Locomotion => f.write_str("locomotion"),
            Mode::LocoManipulation => f.write_str("loco_manipulation"),
            Mode::Bimanual => f.write_str("bimanual"),
            Mode::SingleFoot(s) => write!(f, "single_foot_{s}"),
            Mode::SingleGripper(s) => write!(f, "single_gripper_{s}"),
        }
    }
}

/// A name that is not a mode's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown mode `{name}` (modes: {})", Mode::ALL.map(|m| m.to_string()).join(", "))]
pub struct UnknownMode {
    /// The name given.
    pub name: String,
}

impl Mode {
    /// Every mode, in the order of the paper's Table III (the single-limb modes right first).
    pub const ALL: [Mode; 8] = [
        Mode::Stance,
        Mode::Locomotion,
        Mode::LocoManipulation,
        Mode::SingleFoot(Side::Right),
        Mode::SingleFoot(Side::Left),
        Mode::SingleGripper(Side::Right),
        Mode::SingleGripper(Side::Left),
        Mode::Bimanual,
    ];
}

/// The names of [`Mode`]'s `Display`: `"single_gripper_right".parse::<Mode>()`.
impl std::str::FromStr for Mode {
    type Err = UnknownMode;

    fn from_str(name: &str) -> Result<Self, UnknownMode> {
        Mode::ALL
            .into_iter()
            .find(|m| m.to_string() == name)
            .ok_or_else(|| UnknownMode { name: name.into() })
    }
}

/// Modes are their names in missions, the teleop protocol, reports and logs.
impl serde::Serialize for Mode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Mode {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

/// A settled mode's name, or `from → to` during a switch.
impl std::fmt::Display for FsmState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FsmState::In(m) => write!(f, "{m}"),
            FsmState::Switching { from, to } => write!(f, "{from} → {to}"),
        }
    }
}

impl FsmState {
    /// Whether the robot trots in this state (locomotion or loco-manipulation, or switching
    /// into or out of one): the joint PD takes the locomotion gains.
    pub fn trotting(self) -> bool {
        let trots = |m: Mode| matches!(m, Mode::Locomotion | Mode::LocoManipulation);
        match self {
            FsmState::In(m) => trots(m),
            FsmState::Switching { from, to } => trots(from) || trots(to),
        }
    }

    /// The mode the FSM is settled in; `None` during a switch.
    pub fn settled(self) -> Option<Mode> {
        match self {
            FsmState::In(m) => Some(m),
            FsmState::Switching { .. } => None,
        }
    }
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct Fsm {
    state: FsmState,
}

impl Default for Fsm {
    fn default() -> Self {
        Self {
            state: FsmState::In(Mode::Stance),
        }
    }
}

impl Fsm {
    /// Starts in stance.
    pub fn new() -> Self {
        Self::default()
    }

    /// Where the FSM is.
    pub fn state(&self) -> FsmState {
        self.state
    }

    /// Whether `from → to` is in the transition table.
    pub fn allowed(from: Mode, to: Mode) -> bool {
        from != to && (from == Mode::Stance || to == Mode::Stance)
    }

    /// Asks for mode `to`. On success a transition starts (finish it with
    /// [`Fsm::finish_transition`] when the switcher is done).
    pub fn request(&mut self, to: Mode) -> Result<(), Refusal> {
        match self.state {
            FsmState::Switching { from, to: target } => {
                Err(Refusal::InTransition { from, to: target })
            }
            FsmState::In(from) if from == to => Err(Refusal::AlreadyThere(to)),
            FsmState::In(from) if !Self::allowed(from, to) => Err(Refusal::NotAllowed { from, to }),
            FsmState::In(from) => {
                self.state = FsmState::Switching { from, to };
                Ok(())
            }
        }
    }

    /// Abandons the transition under way and stays in the mode it started from (a switcher
    /// that could not complete, e.g. a stand-up that did not reach the seat); returns it.
    pub fn abort_transition(&mut self) -> Mode {
        let mode = match self.state {
            FsmState::Switching { from, .. } => from,
            FsmState::In(m) => m,
        };
        self.state = FsmState::In(mode);
        mode
    }

    /// Ends the transition under way (the switcher reached its end); returns the new mode.
    pub fn finish_transition(&mut self) -> Mode {
        let mode = match self.state {
            FsmState::Switching { to, .. } => to,
            FsmState::In(m) => m,
        };
        self.state = FsmState::In(mode);
        mode
    }
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::AlreadyThere(m) => write!(f, "already in {m:?}"),
            Refusal::NotAllowed { from, to } => write!(
                f,
                "{from:?} → {to:?} is not allowed: every change passes through Stance"
            ),
            Refusal::Unavailable { mode, reason } => write!(f, "{mode:?} is unavailable: {reason}"),
            Refusal::InTransition { from, to } => write!(
                f,
                "a transition {from:?} → {to:?} is under way; requests are not queued"
            ),
        }
    }
}

impl std::error::Error for Refusal {}
