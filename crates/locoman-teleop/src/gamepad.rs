//! Gamepad teleoperation: the reference's button and axis layout (docs/reference-notes.md §17) as a pure mapping
//! from a [`PadState`] to commands, dead zones, a calibration of the sticks' rest positions, and a
//! gilrs adapter that reads the first connected pad.
//!
//! Layout (axes in the up/right-positive convention, triggers 0 … 1):
//! * mode buttons, on a press: A stance, Y locomotion, X left gripper, B right gripper, D-pad
//!   down bimanual, D-pad up loco-manipulation, D-pad left left foot, D-pad right right
//!   foot;
//! * 6D: `x` = left stick up, `y` = −left stick right, `z` = (R2 − L2) / 2, `roll` = R1 − L1,
//!   `pitch` = −right stick up, `yaw` = −right stick right; jaws: L3 opens, R3 closes;
//! * the centre (mode) button toggles torso ↔ end effector; Start is the e-stop, Select resets it.
//!
//! Every element with |v| below the dead zone (0.1, as the reference) is zero. While trotting
//! with the torso target the sticks command the velocity *absolutely* (full deflection = the
//! commander's speed limit; released = stop) — the reference integrates and holds the velocity
//! instead, which keeps a robot walking when the operator lets go. Elsewhere the 6D is an
//! increment per input period: full deflection moves [`PadRates`] per second.

use crate::command::{jaw_delta, OperatorCommand, Target};
use locoman_commander::mission::MAX_SPEED;
use locoman_commander::Side;
use locoman_commander::{FsmState, Mode};

/// Buttons of a pad (true = held).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PadButtons {
    /// South face button (A / Cross).
    pub a: bool,
    /// East face button (B / Circle).
    pub b: bool,
    /// West face button (X / Square).
    pub x: bool,
    /// North face button (Y / Triangle).
    pub y: bool,
    /// Left shoulder.
    pub l1: bool,
    /// Right shoulder.
    pub r1: bool,
    /// Left stick press.
    pub l3: bool,
    /// Right stick press.
    pub r3: bool,
    /// D-pad up.
    pub up: bool,
    /// D-pad down.
    pub down: bool,
    /// D-pad left.
    pub left: bool,
    /// D-pad right.
    pub right: bool,
    /// Centre (mode / PS / guide) button.
    pub centre: bool,
    /// Start.
    pub start: bool,
    /// Select / back.
    pub select: bool,
}

/// One reading of a pad.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PadState {
    /// Sticks `[left right, left up, right right, right up]`, −1 … 1.
    pub sticks: [f64; 4],
    /// Triggers `[L2, R2]`, 0 … 1.
    pub triggers: [f64; 2],
    /// Buttons.
    pub buttons: PadButtons,
}

/// Full-deflection rates of the increments, per second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadRates {
    /// m/s.
    pub linear: f64,
    /// rad/s.
    pub angular: f64,
    /// Height, m/s.
    pub height: f64,
    /// Jaws, rad/s.
    pub jaw: f64,
}

impl Default for PadRates {
    fn default() -> Self {
        Self {
            linear: 0.05,
            angular: 0.3,
            height: 0.05,
            jaw: 0.7,
        }
    }
}

/// The reference's dead zone.
pub const DEAD_ZONE: f64 = 0.1;

/// Rest offsets and spans of the sticks and triggers, measured with [`Calibration::from_rest`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Stick readings at rest, subtracted.
    pub stick_centre: [f64; 4],
    /// Trigger readings at rest, subtracted (and the span rescaled to 0 … 1).
    pub trigger_rest: [f64; 2],
}

impl Default for Calibration {
    fn default() -> Self {
        Self {
            stick_centre: [0.0; 4],
            trigger_rest: [0.0; 2],
        }
    }
}

impl Calibration {
    /// The calibration from readings taken with the pad untouched (their mean). `None` without
    /// samples or when a stick rests farther than 0.5 from its centre (a stick held, not at rest).
    pub fn from_rest(samples: &[PadState]) -> Option<Self> {
        if samples.is_empty() {
            return None;
        }
        let n = samples.len() as f64;
        let mut c = Self::default();
        for s in samples {
            for k in 0..4 {
                c.stick_centre[k] += s.sticks[k] / n;
            }
            for k in 0..2 {
                c.trigger_rest[k] += s.triggers[k] / n;
            }
        }
        let far = c.stick_centre.iter().any(|x| x.abs() > 0.5)
            || c.trigger_rest.iter().any(|x| !(-0.01..0.5).contains(x));
        (!far).then_some(c)
    }

    /// `state` with the rest offsets removed, sticks kept in −1 … 1 and triggers in 0 … 1.
    pub fn apply(&self, state: &PadState) -> PadState {
        let mut s = *state;
        for k in 0..4 {
            let v = state.sticks[k] - self.stick_centre[k];
            let span = if v >= 0.0 {
                1.0 - self.stick_centre[k]
            } else {
                1.0 + self.stick_centre[k]
            };
            s.sticks[k] = (v / span.max(1e-3)).clamp(-1.0, 1.0);
        }
        for k in 0..2 {
            let rest = self.trigger_rest[k];
            s.triggers[k] = ((state.triggers[k] - rest) / (1.0 - rest).max(1e-3)).clamp(0.0, 1.0);
        }
        s
    }
}

fn dead(v: f64) -> f64 {
    if v.abs() < DEAD_ZONE {
        0.0
    } else {
        v
    }
}

/// The 6D `[x, y, z, roll, pitch, yaw]` of a (calibrated) reading, dead zone applied.
pub fn six_d(s: &PadState) -> [f64; 6] {
    let b = &s.buttons;
    let button = |on: bool| if on { 1.0 } else { 0.0 };
    [
        dead(s.sticks[1]),
        dead(-s.sticks[0]),
        dead((s.triggers[1] - s.triggers[0]) / 2.0),
        dead(button(b.r1) - button(b.l1)),
        dead(-s.sticks[3]),
        dead(-s.sticks[2]),
    ]
}

/// Turns pad readings into commands; remembers the previous buttons for press edges and the
/// target toggle.
#[derive(Debug, Clone, Default)]
pub struct PadMapper {
    previous: PadButtons,
    /// What the 6D moves.
    pub target: Target,
    /// Increment rates.
    pub rates: PadRates,
}

impl PadMapper {
    /// The commands for reading `s` (calibrated), `dt` seconds after the previous one, with the
    /// commander in `state`.
    pub fn commands(&mut self, s: &PadState, dt: f64, state: FsmState) -> Vec<OperatorCommand> {
        use OperatorCommand as C;
        let b = s.buttons;
        let p = self.previous;
        self.previous = b;
        let pressed = |now: bool, before: bool| now && !before;
        let mut out = Vec::new();
        if pressed(b.start, p.start) {
            // The e-stop goes first and alone.
            return vec![C::Estop];
        }
        if pressed(b.select, p.select) {
            out.push(C::ResetEstop);
        }
        if pressed(b.centre, p.centre) {
            self.target = match self.target {
                Target::Torso => Target::EndEffector,
                Target::EndEffector => Target::Torso,
            };
        }
        // The first pressed mode button in the reference's order.
        let modes = [
            (b.a, p.a, Mode::Stance),
            (b.y, p.y, Mode::Locomotion),
            (b.x, p.x, Mode::SingleGripper(Side::Left)),
            (b.b, p.b, Mode::SingleGripper(Side::Right)),
            (b.down, p.down, Mode::Bimanual),
            (b.up, p.up, Mode::LocoManipulation),
            (b.left, p.left, Mode::SingleFoot(Side::Left)),
            (b.right, p.right, Mode::SingleFoot(Side::Right)),
        ];
        if let Some((_, _, mode)) = modes.iter().find(|(now, before, _)| pressed(*now, *before)) {
            out.push(C::Request { mode: *mode });
        }
        let mode = state.settled();
        let d = six_d(s);
        let trotting = matches!(mode, Some(Mode::Locomotion | Mode::LocoManipulation));
        if trotting && self.target == Target::Torso {
            let (mx, my, mw) = MAX_SPEED;
            out.push(C::Velocity {
                vx: d[0] * mx,
                vy: d[1] * my,
                yaw_rate: d[5] * mw,
            });
            if d[2] != 0.0 {
                let mut delta = [0.0; 6];
                delta[2] = d[2] * self.rates.height * dt;
                out.push(C::Nudge {
                    target: Target::Torso,
                    delta,
                });
            }
        } else if d.iter().any(|v| *v != 0.0) {
            let r = &self.rates;
            let delta = [
                d[0] * r.linear * dt,
                d[1] * r.linear * dt,
                d[2] * r.linear * dt,
                d[3] * r.angular * dt,
                d[4] * r.angular * dt,
                d[5] * r.angular * dt,
            ];
            out.push(C::Nudge {
                target: self.target,
                delta,
            });
        }
        let jaw = (if b.l3 { 1.0 } else { 0.0 }) - (if b.r3 { 1.0 } else { 0.0 });
        if jaw != 0.0 {
            out.push(C::NudgeJaws {
                delta: jaw_delta(mode, jaw * self.rates.jaw * dt),
            });
        }
        out
    }
}

/// Reads the first connected gamepad through gilrs.
pub struct GilrsPad {
    gilrs: gilrs::Gilrs,
}

impl GilrsPad {
    /// Opens the gamepad subsystem (no pad needs to be connected yet).
    pub fn new() -> Result<Self, String> {
        gilrs::Gilrs::new()
            .map(|gilrs| Self { gilrs })
            .map_err(|e| format!("gamepad subsystem: {e}"))
    }

    /// The current reading of the first connected pad, after draining pending events; `None`
    /// when no pad is connected.
    pub fn read(&mut self) -> Option<PadState> {
        use gilrs::{Axis, Button};
        while self.gilrs.next_event().is_some() {}
        let (_, pad) = self.gilrs.gamepads().next()?;
        let axis = |a: Axis| pad.value(a) as f64;
        let button = |b: Button| pad.is_pressed(b);
        let trigger = |b: Button| {
            pad.button_data(b)
                .map_or(if pad.is_pressed(b) { 1.0 } else { 0.0 }, |d| {
                    d.value() as f64
                })
        };
        Some(PadState {
            sticks: [
                axis(Axis::LeftStickX),
                axis(Axis::LeftStickY),
                axis(Axis::RightStickX),
                axis(Axis::RightStickY),
            ],
            triggers: [
                trigger(Button::LeftTrigger2),
                trigger(Button::RightTrigger2),
            ],
            buttons: PadButtons {
                a: button(Button::South),
                b: button(Button::East),
                x: button(Button::West),
                y: button(Button::North),
                l1: button(Button::LeftTrigger),
                r1: button(Button::RightTrigger),
                l3: button(Button::LeftThumb),
                r3: button(Button::RightThumb),
                up: button(Button::DPadUp),
                down: button(Button::DPadDown),
                left: button(Button::DPadLeft),
                right: button(Button::DPadRight),
                centre: button(Button::Mode),
                start: button(Button::Start),
                select: button(Button::Select),
            },
        })
    }
}
