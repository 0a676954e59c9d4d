//! The one command path every input goes through before it reaches the commander.
//!
//! Each command is checked, in order:
//! 0. **e-stop first**: `estop` from anyone latches the e-stop at once, before any other check;
//! 1. **authority**: one operator holds the lease ([`Client`]; the configured
//!    [`TeleopConfig::operator`], else the first client to send anything, until it is silent
//!    for [`TeleopConfig::lease_s`]). Anyone may e-stop; only the holder may command, send the
//!    heartbeats that feed the watchdog, or reset an e-stop ([`Refused::NotOperator`]);
//! 2. **e-stop**: while an e-stop is latched only the holder's `reset_estop` and `heartbeat`
//!    pass; after the reset the robot stands up slowly and nothing but `estop` and
//!    `heartbeat` passes until it stands ([`CommandPath::set_ready`], [`Refused::NotReady`]);
//! 3. **rate**: a token bucket per client ([`TeleopConfig::max_rate_hz`], burst
//!    [`TeleopConfig::burst`]) refuses floods, so a second client's flood never starves the
//!    operator's bucket;
//! 4. **finite**: NaN or ±inf anywhere is refused;
//! 5. **range**: absolute targets beyond the commander's limits are refused (not clamped, so that
//!    an operator program learns of its mistake); increments are clamped by the commander;
//! 6. **mode**: the command must mean something in the current mode (velocity in locomotion, a
//!    manipulation offset in a single-arm mode…); a mode request must pass the FSM.
//!
//! A refused command changes nothing and returns a [`Refused`] with the reason.
//!
//! Times are the caller's clock, in seconds; a real-time run passes monotonic wall time, so a
//! control loop that falls behind and catches up does not age the operator's commands.
//!
//! **Watchdog** ([`CommandPath::tick`], every control tick): once an operator has sent anything,
//! if no command has been accepted for [`TeleopConfig::hold_after_s`] (100 ms) the robot holds
//! its current targets (the locomotion velocity goes to zero); after
//! [`TeleopConfig::settle_after_s`] (500 ms) it settles to a stance hold (a stance request,
//! retried until the FSM takes it). A fresh command re-arms it.

use crate::command::{OperatorCommand, Target};
use locoman_commander::commander::{MAX_BIMANUAL_OFFSET, MAX_MANIPULATION_OFFSET};
use locoman_commander::locomotion::HEIGHT_RANGE;
use locoman_commander::mission::{JAW_RANGE, MAX_SPEED, MAX_TORSO_OFFSET};
use locoman_commander::{Commander, FsmState, Mode, TorsoOffset, VelocityCommand};

/// Who sent a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Client {
    /// The input at the machine (keyboard, gamepad).
    Local,
    /// A network client, by address.
    Net(std::net::SocketAddr),
}

impl std::fmt::Display for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Client::Local => write!(f, "the local input"),
            Client::Net(a) => write!(f, "{a}"),
        }
    }
}

/// Most clients whose rate buckets are kept; beyond it the longest-silent one is forgotten.
pub const MAX_CLIENTS: usize = 64;

/// Upper bounds of the settings: a watchdog that waits longer, or a rate limit higher, is no
/// watchdog or limit at all (s, s, Hz, commands, s).
pub const CONFIG_BOUNDS: TeleopConfig = TeleopConfig {
    hold_after_s: 1.0,
    settle_after_s: 10.0,
    max_rate_hz: 2000.0,
    burst: 200.0,
    lease_s: 60.0,
    operator: None,
};

/// Watchdog, rate and authority settings of the command path.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeleopConfig {
    /// No fresh command for this long → hold the current targets (zero velocity), s.
    pub hold_after_s: f64,
    /// No fresh command for this long → settle to a stance hold, s.
    pub settle_after_s: f64,
    /// Sustained command rate accepted from each client, Hz.
    pub max_rate_hz: f64,
    /// Commands accepted from each client in a burst above the sustained rate.
    pub burst: f64,
    /// The operator's lease lapses after this long without a message from it, s (another
    /// client may then take it). Unused with a configured `operator`.
    pub lease_s: f64,
    /// The one network client that may operate (`"127.0.0.1:9000"`); without it the first
    /// client to send anything takes the lease.
    pub operator: Option<std::net::SocketAddr>,
}

impl Default for TeleopConfig {
    fn default() -> Self {
        Self {
            hold_after_s: 0.1,
            settle_after_s: 0.5,
            max_rate_hz: 200.0,
            burst: 20.0,
            lease_s: 2.0,
            operator: None,
        }
    }
}

impl TeleopConfig {
    /// Checks the settings: positive and finite, at most [`CONFIG_BOUNDS`], hold before
    /// settle.
    pub fn validate(&self) -> Result<(), String> {
        let b = CONFIG_BOUNDS;
        for (name, x, max) in [
            ("hold_after_s", self.hold_after_s, b.hold_after_s),
            ("settle_after_s", self.settle_after_s, b.settle_after_s),
            ("max_rate_hz", self.max_rate_hz, b.max_rate_hz),
            ("burst", self.burst, b.burst),
            ("lease_s", self.lease_s, b.lease_s),
        ] {
            if !(x.is_finite() && x > 0.0 && x <= max) {
                return Err(format!(
                    "{name} = {x} must be a positive number up to {max}"
                ));
            }
        }
        if self.settle_after_s < self.hold_after_s {
            return Err(format!(
                "settle_after_s ({}) must not be shorter than hold_after_s ({})",
                self.settle_after_s, self.hold_after_s
            ));
        }
        Ok(())
    }
}

/// Why a command was refused (nothing changed).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refused {
    /// Another client holds the operator's lease: this one may only e-stop.
    #[error("{holder} is the operator: this client may e-stop, nothing else")]
    NotOperator {
        /// The lease holder.
        holder: Client,
    },
    /// An e-stop is latched.
    #[error("e-stopped: the operator must send reset_estop first")]
    Estopped,
    /// The robot is standing up after an e-stop reset (or a restart).
    #[error("standing up: wait until the robot stands")]
    NotReady,
    /// Commands arrive faster than the path accepts.
    #[error("rate limit: more than {rate} commands/s")]
    RateLimited {
        /// The sustained rate, Hz.
        rate: f64,
    },
    /// A value is NaN or infinite.
    #[error("{value} is not a finite number")]
    NotFinite {
        /// The value.
        value: f64,
    },
    /// An absolute target is out of range.
    #[error("{field} = {value} is outside ±{limit}")]
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The limit (a symmetric bound, or the upper end of a range).
        limit: f64,
    },
    /// The command means nothing in the current mode.
    #[error("{command} is not taken in {mode}")]
    NotInMode {
        /// The command kind.
        command: &'static str,
        /// The mode now.
        mode: String,
    },
    /// The FSM refused the mode request.
    #[error("mode request refused: {0}")]
    Fsm(String),
}

/// What the watchdog is doing; `fresh`, `holding`, `settling` in the state stream and logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Watchdog {
    /// No operator yet, or commands are fresh.
    Fresh,
    /// Commands are stale: targets held, velocity zero.
    Holding,
    /// Commands are stale for long: settling to (or holding) stance.
    Settling,
}

impl std::fmt::Display for Watchdog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Watchdog::Fresh => "fresh",
            Watchdog::Holding => "holding",
            Watchdog::Settling => "settling",
        })
    }
}

/// One client's token bucket: tokens and the time they were counted at, s.
#[derive(Debug, Clone, Copy)]
struct Bucket {
    client: Client,
    tokens: f64,
    at: f64,
}

/// The command path (see the module docs).
#[derive(Debug, Clone)]
pub struct CommandPath {
    config: TeleopConfig,
    last_fresh: Option<f64>,
    buckets: Vec<Bucket>,
    /// The client that took the lease and when it was last heard from, s (unused with a
    /// configured operator).
    lease: Option<(Client, f64)>,
    estopped: bool,
    ready: bool,
    watchdog: Watchdog,
    /// Commands accepted and refused so far.
    pub counts: (usize, usize),
}

fn mode_name(state: FsmState) -> String {
    match state {
        FsmState::In(m) => format!("{m:?}"),
        FsmState::Switching { from, to } => format!("a switch {from:?} → {to:?}"),
    }
}

fn check_range(field: &'static str, value: f64, limit: f64) -> Result<(), Refused> {
    if value.abs() > limit + 1e-12 {
        return Err(Refused::OutOfRange {
            field,
            value,
            limit,
        });
    }
    Ok(())
}

fn check_offset(
    prefix: &'static [&'static str; 6],
    o: &TorsoOffset,
    (lin, ang): (f64, f64),
) -> Result<(), Refused> {
    for (k, (_, v, angular)) in o.fields().into_iter().enumerate() {
        check_range(prefix[k], v, if angular { ang } else { lin })?;
    }
    Ok(())
}

const TORSO_FIELDS: [&str; 6] = [
    "torso.x",
    "torso.y",
    "torso.z",
    "torso.roll",
    "torso.pitch",
    "torso.yaw",
];
const MANIP_FIELDS: [&str; 6] = [
    "manipulation.x",
    "manipulation.y",
    "manipulation.z",
    "manipulation.roll",
    "manipulation.pitch",
    "manipulation.yaw",
];

impl CommandPath {
    /// A path with `config` (see [`TeleopConfig::validate`]).
    ///
    /// ```
    /// use locoman_commander::{Commander, Mode};
    /// use locoman_teleop::{CommandPath, OperatorCommand, Refused, TeleopConfig};
    ///
    /// let model = locoman_model::assets::locoman();
    /// let mut commander = Commander::new(&model);
    /// let mut path = CommandPath::new(TeleopConfig::default()).unwrap();
    /// let json = r#"{"type": "velocity", "vx": 0.1, "vy": 0.0, "yaw_rate": 0.0}"#;
    /// let walk: OperatorCommand = serde_json::from_str(json)?;
    /// // A velocity means nothing in stance: refused, and nothing moves.
    /// let refused = path.submit(&walk, 0.0, &mut commander);
    /// assert!(matches!(refused, Err(Refused::NotInMode { .. })));
    /// let trot = OperatorCommand::Request { mode: Mode::Locomotion };
    /// path.submit(&trot, 0.1, &mut commander).unwrap();
    /// let q = locoman_model::assets::standing_configuration(&model, 0.28);
    /// commander.tick(&q, &vec![0.0; model.nv], 0.0025); // the gait starts at once
    /// path.submit(&walk, 0.2, &mut commander).unwrap();
    /// assert_eq!(commander.velocity().vx, 0.1);
    /// // Once e-stopped, only the operator's reset passes.
    /// path.estop();
    /// assert!(matches!(path.submit(&walk, 0.3, &mut commander), Err(Refused::Estopped)));
    /// # Ok::<(), serde_json::Error>(())
    /// ```
    pub fn new(config: TeleopConfig) -> Result<Self, String> {
        config.validate()?;
        Ok(Self {
            config,
            last_fresh: None,
            buckets: Vec::with_capacity(MAX_CLIENTS),
            lease: None,
            estopped: false,
            ready: true,
            watchdog: Watchdog::Fresh,
            counts: (0, 0),
        })
    }

    /// True while an e-stop is latched: the robot backend must command damping.
    pub fn estopped(&self) -> bool {
        self.estopped
    }

    /// Latches the e-stop (from a path of its own: a dedicated socket, a hardware button).
    pub fn estop(&mut self) {
        if !self.estopped {
            tracing::warn!("e-stop");
        }
        self.estopped = true;
    }

    /// Tells the path whether the robot is ready for commands: `false` while it stands up
    /// after an e-stop reset or a restart (then only `estop` and `heartbeat` pass).
    pub fn set_ready(&mut self, ready: bool) {
        self.ready = ready;
    }

    /// The lease holder at time `now` (s), if any: the configured operator, or the last client
    /// to take the lease and heard from within [`TeleopConfig::lease_s`].
    pub fn operator(&self, now: f64) -> Option<Client> {
        if let Some(a) = self.config.operator {
            return Some(Client::Net(a));
        }
        self.lease
            .filter(|(_, seen)| now - seen <= self.config.lease_s)
            .map(|(c, _)| c)
    }

    /// What the watchdog is doing.
    pub fn watchdog(&self) -> Watchdog {
        self.watchdog
    }

    /// The settings.
    pub fn config(&self) -> &TeleopConfig {
        &self.config
    }

    /// Checks `cmd` from the local input at time `now` (s) and, if it passes, applies it to
    /// `commander` (see [`Self::submit_from`]).
    pub fn submit(
        &mut self,
        cmd: &OperatorCommand,
        now: f64,
        commander: &mut Commander,
    ) -> Result<(), Refused> {
        self.submit_from(cmd, Client::Local, now, commander)
    }

    /// Checks `cmd` from client `from` at time `now` (s) and, if it passes, applies it to
    /// `commander`.
    pub fn submit_from(
        &mut self,
        cmd: &OperatorCommand,
        from: Client,
        now: f64,
        commander: &mut Commander,
    ) -> Result<(), Refused> {
        let result = self.check_and_apply(cmd, from, now, commander);
        match &result {
            Ok(()) => {
                self.counts.0 += 1;
                self.last_fresh = Some(now);
                self.watchdog = Watchdog::Fresh;
            }
            Err(e) => {
                self.counts.1 += 1;
                tracing::debug!("operator command refused: {e}");
            }
        }
        result
    }

    /// Takes one token from `from`'s bucket at `now`; false when it is empty.
    fn take_token(&mut self, from: Client, now: f64) -> bool {
        let (rate, burst) = (self.config.max_rate_hz, self.config.burst);
        let k = match self.buckets.iter().position(|b| b.client == from) {
            Some(k) => k,
            None => {
                if self.buckets.len() == MAX_CLIENTS {
                    // Forget the client heard from longest ago (its bucket would be full).
                    let oldest = (0..self.buckets.len())
                        .min_by(|&a, &b| self.buckets[a].at.total_cmp(&self.buckets[b].at))
                        .unwrap_or(0);
                    self.buckets.swap_remove(oldest);
                }
                self.buckets.push(Bucket {
                    client: from,
                    tokens: burst,
                    at: now,
                });
                self.buckets.len() - 1
            }
        };
        let b = &mut self.buckets[k];
        b.tokens = (b.tokens + (now - b.at).max(0.0) * rate).min(burst);
        b.at = now;
        if b.tokens < 1.0 {
            return false;
        }
        b.tokens -= 1.0;
        true
    }

    fn check_and_apply(
        &mut self,
        cmd: &OperatorCommand,
        from: Client,
        now: f64,
        commander: &mut Commander,
    ) -> Result<(), Refused> {
        use OperatorCommand as C;
        // 0. An e-stop from anyone, before anything else.
        if *cmd == C::Estop {
            self.estop();
            return Ok(());
        }
        // 1. Authority: a free lease goes to the sender; only the holder goes on.
        match self.operator(now) {
            Some(holder) if holder != from => return Err(Refused::NotOperator { holder }),
            _ if self.config.operator.is_some() => {}
            _ => self.lease = Some((from, now)),
        }
        // 2. E-stop and stand-up.
        match cmd {
            C::ResetEstop => {
                if self.estopped {
                    tracing::info!("e-stop reset by {from}");
                }
                self.estopped = false;
                return Ok(());
            }
            C::Heartbeat => return Ok(()),
            _ if self.estopped => return Err(Refused::Estopped),
            _ if !self.ready => return Err(Refused::NotReady),
            _ => {}
        }
        // 3. rate.
        if !self.take_token(from, now) {
            return Err(Refused::RateLimited {
                rate: self.config.max_rate_hz,
            });
        }
        // 4. finite.
        if let Some(&value) = cmd.numbers().iter().find(|x| !x.is_finite()) {
            return Err(Refused::NotFinite { value });
        }
        // 5 and 6: range and mode, then apply.
        let state = commander.state();
        let mode = state.settled();
        let not_in = |command: &'static str| Refused::NotInMode {
            command,
            mode: mode_name(state),
        };
        let trotting = matches!(mode, Some(Mode::Locomotion | Mode::LocoManipulation));
        let single_arm = matches!(mode, Some(Mode::SingleFoot(_) | Mode::SingleGripper(_)));
        let torso_modes = matches!(mode, Some(Mode::Stance)) || single_arm;
        // The commander only refuses non-finite values, checked above.
        let applied = |r: Result<(), locoman_commander::CommandError>| {
            r.map_err(|e| Refused::Fsm(e.to_string()))
        };
        match cmd {
            C::Request { mode: m } => commander
                .request(*m)
                .map_err(|e| Refused::Fsm(e.to_string())),
            C::Velocity { vx, vy, yaw_rate } => {
                check_range("vx", *vx, MAX_SPEED.0)?;
                check_range("vy", *vy, MAX_SPEED.1)?;
                check_range("yaw_rate", *yaw_rate, MAX_SPEED.2)?;
                if !trotting {
                    return Err(not_in("velocity"));
                }
                applied(commander.set_velocity(cmd.velocity().unwrap_or_default()))
            }
            C::Torso { offset } => {
                check_offset(&TORSO_FIELDS, offset, MAX_TORSO_OFFSET)?;
                if !torso_modes {
                    return Err(not_in("torso"));
                }
                applied(commander.set_torso_offset(*offset))
            }
            C::Manipulation { offset } => {
                check_offset(&MANIP_FIELDS, offset, MAX_MANIPULATION_OFFSET)?;
                if !(single_arm || matches!(mode, Some(Mode::LocoManipulation | Mode::Bimanual))) {
                    return Err(not_in("manipulation"));
                }
                applied(commander.set_manipulation_offset(*offset))
            }
            C::Bimanual { right, left } => {
                check_offset(&MANIP_FIELDS, right, MAX_BIMANUAL_OFFSET)?;
                check_offset(&MANIP_FIELDS, left, MAX_BIMANUAL_OFFSET)?;
                if mode != Some(Mode::Bimanual) {
                    return Err(not_in("bimanual"));
                }
                applied(commander.set_bimanual_offsets([*right, *left]))
            }
            C::Height { height } => {
                let (lo, hi) = HEIGHT_RANGE;
                if !(lo..=hi).contains(height) {
                    return Err(Refused::OutOfRange {
                        field: "height",
                        value: *height,
                        limit: hi,
                    });
                }
                applied(commander.set_locomotion_height(Some(*height)))
            }
            C::Jaws { jaws } => {
                for (field, v) in [("jaws.right", jaws[0]), ("jaws.left", jaws[1])] {
                    if !(JAW_RANGE.0..=JAW_RANGE.1).contains(&v) {
                        return Err(Refused::OutOfRange {
                            field,
                            value: v,
                            limit: JAW_RANGE.1,
                        });
                    }
                }
                applied(commander.set_jaws(*jaws))
            }
            C::NudgeJaws { delta } => {
                let j = commander.jaws();
                applied(commander.set_jaws([j[0] + delta[0], j[1] + delta[1]]))
            }
            C::Nudge { target, delta } => {
                let d = TorsoOffset::new(
                    [delta[0], delta[1], delta[2]],
                    [delta[3], delta[4], delta[5]],
                );
                match (mode, target) {
                    (Some(Mode::Locomotion | Mode::LocoManipulation), Target::Torso) => {
                        applied(commander.nudge_velocity(VelocityCommand {
                            vx: d.x,
                            vy: d.y,
                            yaw_rate: d.yaw,
                        }))?;
                        if d.z != 0.0 {
                            let h = commander.locomotion_height().unwrap_or(0.28) + d.z;
                            let (lo, hi) = HEIGHT_RANGE;
                            applied(commander.set_locomotion_height(Some(h.clamp(lo, hi))))?;
                        }
                        Ok(())
                    }
                    (Some(Mode::LocoManipulation), Target::EndEffector) => {
                        // Only the carried gripper's orientation is taken.
                        applied(commander.nudge_manipulation_offset(TorsoOffset {
                            x: 0.0,
                            y: 0.0,
                            z: 0.0,
                            ..d
                        }))
                    }
                    (Some(Mode::Stance), Target::Torso) => applied(commander.nudge_torso_offset(d)),
                    (Some(Mode::SingleFoot(_) | Mode::SingleGripper(_)), Target::Torso) => {
                        applied(commander.nudge_torso_offset(d))
                    }
                    (Some(Mode::SingleFoot(_) | Mode::SingleGripper(_)), Target::EndEffector) => {
                        applied(commander.nudge_manipulation_offset(d))
                    }
                    (Some(Mode::Bimanual), Target::EndEffector) => {
                        let [r, l] = commander.bimanual_offsets();
                        applied(commander.set_bimanual_offsets([r + d, l + d]))
                    }
                    _ => Err(not_in(match target {
                        Target::Torso => "a torso increment",
                        Target::EndEffector => "an end-effector increment",
                    })),
                }
            }
            C::Estop | C::ResetEstop | C::Heartbeat => Ok(()),
        }
    }

    /// The watchdog, once per control tick at time `now` (s).
    pub fn tick(&mut self, now: f64, commander: &mut Commander) {
        let Some(last) = self.last_fresh else {
            return;
        };
        let age = now - last;
        if age >= self.config.settle_after_s {
            if self.watchdog != Watchdog::Settling {
                tracing::warn!("no operator command for {age:.2} s: settling to stance");
            }
            self.watchdog = Watchdog::Settling;
            let _ = commander.set_velocity(VelocityCommand::default());
            if commander.state() != FsmState::In(Mode::Stance) {
                // Refused mid-transition; retried next tick.
                let _ = commander.request(Mode::Stance);
            }
        } else if age >= self.config.hold_after_s {
            if self.watchdog == Watchdog::Fresh {
                tracing::info!("no operator command for {age:.2} s: holding the targets");
                self.watchdog = Watchdog::Holding;
            }
            let _ = commander.set_velocity(VelocityCommand::default());
        }
    }
}
