//! Keyboard teleoperation: the key → command mapping as a pure function (tested without a
//! terminal), and a terminal adapter (crossterm raw mode) that reads key presses.
//!
//! Keys (the reference's layout, docs/reference-notes.md §17, plus safety keys):
//!
//! | key | command |
//! |---|---|
//! | `0`–`7` | mode: 0 stance, 1 locomotion, 2 left gripper, 3 right gripper, 4 bimanual, 5 loco-manipulation, 6 left foot, 7 right foot |
//! | Enter | toggle what the pose keys move: torso (velocity and height when trotting) or end effector |
//! | `e`/`d`, `s`/`f`, `t`/`g` | ± x, ± y, ± z (trotting: ± forward speed, ± sideways speed, ± height) |
//! | `l`/`j`, `i`/`k`, `y`/`h` | ± roll, ± pitch, ± yaw (trotting: ± yaw rate) |
//! | `v`/`n` | open / close the jaws (the manipulated gripper's, else both) |
//! | `x` | stop: zero velocity |
//! | Space | **e-stop** (damping); `r` resets it |
//! | `?` | help; `q`, Esc or Ctrl-C quit |

use crate::command::{jaw_delta, OperatorCommand, Target};
use locoman_commander::Side;
use locoman_commander::{FsmState, Mode};
use std::time::Duration;

/// How far one key press moves a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeySteps {
    /// Position step, m.
    pub linear: f64,
    /// Angle step, rad.
    pub angular: f64,
    /// Speed step, m/s.
    pub speed: f64,
    /// Yaw-rate step, rad/s.
    pub yaw_rate: f64,
    /// Height step while trotting, m.
    pub height: f64,
    /// Jaw step, rad.
    pub jaw: f64,
}

impl Default for KeySteps {
    fn default() -> Self {
        Self {
            linear: 0.005,
            angular: 0.02,
            speed: 0.05,
            yaw_rate: 0.1,
            height: 0.01,
            jaw: 0.1,
        }
    }
}

/// What a key press does.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyAction {
    /// Send this command down the command path.
    Command(OperatorCommand),
    /// Toggle the pose keys' target.
    ToggleTarget,
    /// Show the help.
    Help,
    /// Leave teleoperation.
    Quit,
    /// Tell the operator something (e.g. a mode that does not exist yet).
    Note(&'static str),
    /// Nothing.
    None,
}

/// The key → action mapping (see the module table). `state` is the commander's state and
/// `target` what the pose keys move; `ctrl` is true with the Control key held.
pub fn key_action(
    key: char,
    ctrl: bool,
    state: FsmState,
    target: Target,
    steps: &KeySteps,
) -> KeyAction {
    use KeyAction as A;
    use OperatorCommand as C;
    if ctrl && key == 'c' {
        return A::Quit;
    }
    let request = |mode| A::Command(C::Request { mode });
    let mode = state.settled();
    let trotting = matches!(mode, Some(Mode::Locomotion | Mode::LocoManipulation));
    let pose = |axis: usize, sign: f64| {
        let mut delta = [0.0; 6];
        delta[axis] = sign
            * if trotting && target == Target::Torso {
                match axis {
                    0 | 1 => steps.speed,
                    2 => steps.height,
                    5 => steps.yaw_rate,
                    _ => 0.0,
                }
            } else if axis < 3 {
                steps.linear
            } else {
                steps.angular
            };
        A::Command(C::Nudge { target, delta })
    };
    let jaw = |sign: f64| {
        A::Command(C::NudgeJaws {
            delta: jaw_delta(mode, sign * steps.jaw),
        })
    };
    match key {
        '0' => request(Mode::Stance),
        '1' => request(Mode::Locomotion),
        '2' => request(Mode::SingleGripper(Side::Left)),
        '3' => request(Mode::SingleGripper(Side::Right)),
        '4' => request(Mode::Bimanual),
        '5' => request(Mode::LocoManipulation),
        '6' => request(Mode::SingleFoot(Side::Left)),
        '7' => request(Mode::SingleFoot(Side::Right)),
        '\n' | '\r' => A::ToggleTarget,
        'e' => pose(0, 1.0),
        'd' => pose(0, -1.0),
        's' => pose(1, 1.0),
        'f' => pose(1, -1.0),
        't' => pose(2, 1.0),
        'g' => pose(2, -1.0),
        'l' => pose(3, 1.0),
        'j' => pose(3, -1.0),
        'i' => pose(4, 1.0),
        'k' => pose(4, -1.0),
        'y' => pose(5, 1.0),
        'h' => pose(5, -1.0),
        'v' => jaw(1.0),
        'n' => jaw(-1.0),
        'x' => A::Command(C::Velocity {
            vx: 0.0,
            vy: 0.0,
            yaw_rate: 0.0,
        }),
        ' ' => A::Command(C::Estop),
        'r' => A::Command(C::ResetEstop),
        '?' => A::Help,
        'q' | '\u{1b}' => A::Quit,
        _ => A::None,
    }
}

/// The help text shown on `?` and at start.
pub const HELP: &str = "\
keys: 0 stance · 1 locomotion · 2/3 left/right gripper · 5 loco-manipulation · 6/7 left/right foot
      Enter: torso ↔ end effector · e/d s/f t/g: ±x ±y ±z (trotting: speed, height)
      l/j i/k y/h: ±roll ±pitch ±yaw (trotting: yaw rate) · v/n: jaws open/close · x: stop
      Space: E-STOP (damping) · r: reset e-stop · ?: help · q: quit";

/// Key presses from the terminal, in raw mode for as long as it lives (restored on drop).
pub struct TerminalKeys {
    _raw: (),
}

impl TerminalKeys {
    /// Puts the terminal in raw mode.
    pub fn new() -> std::io::Result<Self> {
        crossterm::terminal::enable_raw_mode()?;
        Ok(Self { _raw: () })
    }

    /// The keys pressed since the last call, without blocking: `(character, ctrl held)`.
    pub fn poll(&mut self) -> std::io::Result<Vec<(char, bool)>> {
        use crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
        let mut keys = Vec::new();
        while event::poll(Duration::ZERO)? {
            if let Event::Key(k) = event::read()? {
                if k.kind == KeyEventKind::Release {
                    continue;
                }
                let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
                match k.code {
                    KeyCode::Char(c) => keys.push((c, ctrl)),
                    KeyCode::Enter => keys.push(('\n', false)),
                    KeyCode::Esc => keys.push(('\u{1b}', false)),
                    _ => {}
                }
            }
        }
        Ok(keys)
    }
}

impl Drop for TerminalKeys {
    fn drop(&mut self) {
        let _ = crossterm::terminal::disable_raw_mode();
    }
}
