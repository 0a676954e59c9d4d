//! The network command stream: JSON over UDP, one message per datagram, for external programs
//! (a motion-capture bridge, a planner, a script). Loopback by default.
//!
//! # Protocol, version 1
//! Client → robot, one of `cmd`, `human` or `subscribe` per message:
//! ```json
//! {"v": 1, "seq": 7, "cmd": {"type": "request", "mode": "locomotion"}}
//! {"v": 1, "seq": 8, "cmd": {"type": "velocity", "vx": 0.1, "vy": 0.0, "yaw_rate": 0.0}}
//! {"v": 1, "seq": 9, "cmd": {"type": "nudge", "target": "end_effector", "delta": [0.01, 0, 0, 0, 0, 0]}}
//! {"v": 1, "seq": 10, "human": {"clutch": true, "torso": {"p": [0, 0, 1], "q": [0, 0, 0, 1]}}}
//! {"v": 1, "seq": 11, "subscribe": {"rate_hz": 20}}
//! ```
//! `cmd` is an [`OperatorCommand`]: `request`, `velocity`, `torso`,
//! `manipulation`, `bimanual` (`{"right": offset, "left": offset}`), `height`, `jaws`, `nudge`,
//! `nudge_jaws`, `estop`, `reset_estop`, `heartbeat`
//! (field names as in the Rust types; offsets are `{"x":…, "y":…, "z":…, "roll":…, "pitch":…,
//! "yaw":…}` with missing fields 0). `human` is a [`HumanFrame`]. `seq` is echoed in the reply.
//!
//! Robot → client: a reply to every message,
//! `{"v": 1, "seq": 7, "ok": true}` or `{"v": 1, "seq": 7, "ok": false, "error": "…"}`, and, to a
//! subscriber, state messages at the subscribed rate (at most [`MAX_STATE_HZ`]):
//! `{"v": 1, "type": "state", "t": …, "mode": "…", "estop": false, "watchdog": "fresh",
//! "base": {"p": [x, y, z], "q": [x, y, z, w]}, "velocity": [vx, vy, yaw_rate], "jaws": [r, l]}`.
//! A subscription lapses after [`SUBSCRIPTION_S`] without any message from that client; send
//! `subscribe` (or `heartbeat`) again to keep it. `rate_hz: 0` unsubscribes. At most
//! [`MAX_SUBSCRIBERS`] subscriptions live at once. Any client may subscribe; only the operator
//! holding the lease may command (`locoman_teleop::path`).
//!
//! Malformed JSON, an unknown field, a wrong version, a message over [`MAX_MESSAGE_BYTES`] or an
//! out-of-range value is answered with `ok: false` and never moves the robot.

use crate::command::OperatorCommand;
use crate::human::HumanFrame;
use serde::{Deserialize, Serialize};
use std::net::{SocketAddr, UdpSocket};

/// The protocol version this build speaks.
pub const PROTOCOL_VERSION: u32 = 1;
/// Default UDP port.
pub const DEFAULT_PORT: u16 = 7447;
/// Largest message accepted, bytes.
pub const MAX_MESSAGE_BYTES: usize = 8192;
/// Highest state rate a subscriber gets, Hz.
pub const MAX_STATE_HZ: f64 = 100.0;
/// A subscription lapses after this long without a message from the client, s.
pub const SUBSCRIPTION_S: f64 = 10.0;
/// Most live subscriptions; a new one beyond it is refused (state messages cost a send each).
pub const MAX_SUBSCRIBERS: usize = 32;

/// A subscription request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Subscribe {
    /// State messages per second (0 unsubscribes).
    pub rate_hz: f64,
}

/// One client message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClientMessage {
    /// Protocol version.
    pub v: u32,
    /// Sequence number, echoed in the reply.
    #[serde(default)]
    pub seq: u64,
    /// An operator command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cmd: Option<OperatorCommand>,
    /// A human-motion frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub human: Option<HumanFrame>,
    /// A state subscription.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subscribe: Option<Subscribe>,
}

/// What a client message asks for, once parsed and checked.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// An operator command.
    Command(OperatorCommand),
    /// A human-motion frame.
    Human(Box<HumanFrame>),
    /// A (re)subscription, already handled by the server.
    Subscribed,
}

/// Parses one datagram: the message or the reason it is refused (with the `seq` if readable).
pub fn parse_message(bytes: &[u8]) -> Result<(u64, Incoming), (u64, String)> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err((
            0,
            format!(
                "message of {} bytes exceeds {MAX_MESSAGE_BYTES}",
                bytes.len()
            ),
        ));
    }
    let text = std::str::from_utf8(bytes).map_err(|_| (0, "message is not UTF-8".to_string()))?;
    // Read the seq even from a message that fails the strict parse, to echo it.
    let seq = serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| v.get("seq").and_then(|s| s.as_u64()))
        .unwrap_or(0);
    let m: ClientMessage =
        serde_json::from_str(text).map_err(|e| (seq, format!("malformed message: {e}")))?;
    if m.v != PROTOCOL_VERSION {
        return Err((
            m.seq,
            format!(
                "protocol version {} is not supported (this robot speaks {PROTOCOL_VERSION})",
                m.v
            ),
        ));
    }
    match (m.cmd, m.human, m.subscribe) {
        (Some(c), None, None) => Ok((m.seq, Incoming::Command(c))),
        (None, Some(h), None) => Ok((m.seq, Incoming::Human(Box::new(h)))),
        (None, None, Some(_)) => Ok((m.seq, Incoming::Subscribed)),
        _ => Err((
            m.seq,
            "a message holds exactly one of `cmd`, `human` or `subscribe`".into(),
        )),
    }
}

/// The reply to a message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reply {
    /// Protocol version.
    pub v: u32,
    /// The message's sequence number.
    pub seq: u64,
    /// Accepted.
    pub ok: bool,
    /// Why not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A base pose in a state message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BasePose {
    /// Position, m.
    pub p: [f64; 3],
    /// Quaternion `x y z w`.
    pub q: [f64; 4],
}

/// The robot's state as streamed to subscribers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateMessage {
    /// Protocol version.
    pub v: u32,
    /// Always `state`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Robot time, s.
    pub t: f64,
    /// The commander's state.
    pub mode: String,
    /// E-stop latched.
    pub estop: bool,
    /// The watchdog's state (`fresh`, `holding`, `settling`).
    pub watchdog: crate::Watchdog,
    /// Estimated base pose.
    pub base: BasePose,
    /// Commanded velocity `[vx, vy, yaw_rate]`.
    pub velocity: [f64; 3],
    /// Jaw targets `[right, left]`, rad.
    pub jaws: [f64; 2],
}

struct Subscriber {
    addr: SocketAddr,
    period: f64,
    next: f64,
    heard: f64,
}

/// Sends the reply to message `seq` on `socket` to `to` (a lost reply is the client's to retry).
pub(crate) fn send_reply(socket: &UdpSocket, to: SocketAddr, seq: u64, result: Result<(), String>) {
    let reply = Reply {
        v: PROTOCOL_VERSION,
        seq,
        ok: result.is_ok(),
        error: result.err(),
    };
    if let Ok(text) = serde_json::to_vec(&reply) {
        let _ = socket.send_to(&text, to);
    }
}

/// The robot side of the stream: a non-blocking UDP socket.
pub struct NetServer {
    socket: UdpSocket,
    subscribers: Vec<Subscriber>,
    buffer: Vec<u8>,
}

impl NetServer {
    /// Binds `addr` (e.g. `127.0.0.1:7447`), non-blocking.
    pub fn bind(addr: SocketAddr) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            subscribers: Vec::new(),
            buffer: vec![0; MAX_MESSAGE_BYTES + 1],
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Every datagram waiting, parsed, at robot time `now` (s). Subscriptions are handled here;
    /// parse failures are answered here. The caller answers the rest with [`Self::reply`].
    pub fn poll(&mut self, now: f64) -> Vec<(SocketAddr, u64, Incoming)> {
        let mut out = Vec::new();
        loop {
            let (n, from) = match self.socket.recv_from(&mut self.buffer) {
                Ok(x) => x,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(e) => {
                    tracing::warn!("network stream: {e}");
                    break;
                }
            };
            for s in self.subscribers.iter_mut().filter(|s| s.addr == from) {
                s.heard = now;
            }
            match parse_message(&self.buffer[..n]) {
                Ok((seq, Incoming::Subscribed)) => {
                    let rate = serde_json::from_slice::<ClientMessage>(&self.buffer[..n])
                        .ok()
                        .and_then(|m| m.subscribe)
                        .map_or(0.0, |s| s.rate_hz);
                    let result = self.subscribe(from, rate, now);
                    self.reply(from, seq, result);
                }
                Ok((seq, incoming)) => out.push((from, seq, incoming)),
                Err((seq, reason)) => self.reply(from, seq, Err(reason)),
            }
        }
        out
    }

    fn subscribe(&mut self, addr: SocketAddr, rate: f64, now: f64) -> Result<(), String> {
        if !rate.is_finite() || rate < 0.0 {
            return Err(format!("rate_hz = {rate} must be a non-negative number"));
        }
        self.subscribers.retain(|s| s.addr != addr);
        // Lapsed subscriptions do not count against the cap.
        self.subscribers.retain(|s| now - s.heard <= SUBSCRIPTION_S);
        if rate > 0.0 && self.subscribers.len() >= MAX_SUBSCRIBERS {
            return Err(format!(
                "too many subscribers ({MAX_SUBSCRIBERS}): try again later"
            ));
        }
        if rate > 0.0 {
            self.subscribers.push(Subscriber {
                addr,
                period: 1.0 / rate.min(MAX_STATE_HZ),
                next: now,
                heard: now,
            });
        }
        Ok(())
    }

    /// Answers message `seq` from `to`.
    pub fn reply(&self, to: SocketAddr, seq: u64, result: Result<(), String>) {
        send_reply(&self.socket, to, seq, result);
    }

    /// Sends `state` to every subscriber whose period has come, at robot time `now` (s); drops
    /// lapsed subscriptions.
    pub fn publish(&mut self, now: f64, state: &StateMessage) {
        self.subscribers.retain(|s| now - s.heard <= SUBSCRIPTION_S);
        let mut text = None;
        for s in self.subscribers.iter_mut().filter(|s| now >= s.next) {
            let bytes = text.get_or_insert_with(|| serde_json::to_vec(state).unwrap_or_default());
            let _ = self.socket.send_to(bytes, s.addr);
            s.next = now + s.period;
        }
    }

    /// Number of live subscriptions.
    pub fn subscribers(&self) -> usize {
        self.subscribers.len()
    }
}
