//! Reading a run's `run.mcap` back in Rust: [`RunReader`] walks the file with the `mcap` crate
//! and decodes the log's own per-tick messages into [`crate::messages`] types.
//!
//! The decoder is ours (a protobuf wire reader of a few dozen lines): the Foxglove SDK
//! generates only encoders, and a generic protobuf crate would need the schemas compiled at
//! build time. The field numbers are the declaration order of each message's fields (what the
//! SDK's `Encode` derive assigns); a round-trip test through the SDK's encoder keeps the two in
//! step. Unknown fields are skipped, so a newer log with fields appended still reads.
//!
//! ```no_run
//! use locoman_log::read::{RunReader, Message};
//! let bytes = std::fs::read("runs/demo/run.mcap").unwrap();
//! for m in RunReader::new(&bytes).unwrap() {
//!     if let (t, Message::Controller(c)) = m.unwrap() {
//!         println!("{t} ns: {} via {}", c.mode, c.source);
//!     }
//! }
//! ```

use crate::channels::topics;
use crate::messages::{Base, BaseStates, Controller, Joints, Sensors};

/// Why a message or the file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The MCAP container is malformed.
    #[error("MCAP: {0}")]
    Mcap(String),
    /// A message's bytes are not what its schema says.
    #[error("{topic}: {reason}")]
    Decode {
        /// The channel.
        topic: String,
        /// What is wrong.
        reason: String,
    },
}

/// One decoded message of the log.
#[derive(Debug, Clone)]
pub enum Message {
    /// `/locoman/controller`.
    Controller(Controller),
    /// `/locoman/joints`.
    Joints(Joints),
    /// `/locoman/sensors`.
    Sensors(Sensors),
    /// `/locoman/base`.
    Base(BaseStates),
    /// Any other channel (`/tf`, `/robot`, `/scene`, `/log`): its topic and raw bytes.
    Other(String, Vec<u8>),
}

/// The messages of a run's MCAP file in file order, each with its log time (ns since the Unix
/// epoch).
pub struct RunReader<'a> {
    stream: mcap::MessageStream<'a>,
}

impl<'a> RunReader<'a> {
    /// A reader over the bytes of an MCAP file.
    pub fn new(bytes: &'a [u8]) -> Result<Self, ReadError> {
        Ok(Self {
            stream: mcap::MessageStream::new(bytes).map_err(|e| ReadError::Mcap(e.to_string()))?,
        })
    }
}

impl Iterator for RunReader<'_> {
    type Item = Result<(u64, Message), ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        let m = match self.stream.next()? {
            Ok(m) => m,
            Err(e) => return Some(Err(ReadError::Mcap(e.to_string()))),
        };
        let topic = m.channel.topic.as_str();
        let data: &[u8] = &m.data;
        let decoded = match topic {
            topics::CONTROLLER => Controller::decode(data).map(Message::Controller),
            topics::JOINTS => Joints::decode(data).map(Message::Joints),
            topics::SENSORS => Sensors::decode(data).map(Message::Sensors),
            topics::BASE => BaseStates::decode(data).map(Message::Base),
            _ => Ok(Message::Other(topic.to_string(), data.to_vec())),
        };
        Some(
            decoded
                .map(|d| (m.log_time, d))
                .map_err(|reason| ReadError::Decode {
                    topic: topic.to_string(),
                    reason,
                }),
        )
    }
}

/// A field's value on the wire.
enum Wire<'a> {
    Varint(u64),
    Fixed64(u64),
    Bytes(&'a [u8]),
    Fixed32(u32),
}

/// The fields of a protobuf message, in wire order.
fn fields(mut buf: &[u8]) -> Result<Vec<(u32, Wire<'_>)>, String> {
    fn varint(buf: &mut &[u8]) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let (&b, rest) = buf.split_first().ok_or("truncated varint")?;
            *buf = rest;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err("varint too long".into())
    }
    fn take<'b>(buf: &mut &'b [u8], n: usize) -> Result<&'b [u8], String> {
        if buf.len() < n {
            return Err(format!("truncated field ({n} bytes wanted)"));
        }
        let (head, rest) = buf.split_at(n);
        *buf = rest;
        Ok(head)
    }
    let mut out = Vec::new();
    while !buf.is_empty() {
        let key = varint(&mut buf)?;
        let number = u32::try_from(key >> 3).map_err(|_| "field number out of range")?;
        let value = match key & 7 {
            0 => Wire::Varint(varint(&mut buf)?),
            1 => Wire::Fixed64(u64::from_le_bytes(take(&mut buf, 8)?.try_into().unwrap())),
            2 => {
                let n = usize::try_from(varint(&mut buf)?).map_err(|_| "length out of range")?;
                Wire::Bytes(take(&mut buf, n)?)
            }
            5 => Wire::Fixed32(u32::from_le_bytes(take(&mut buf, 4)?.try_into().unwrap())),
            w => return Err(format!("wire type {w} of field {number}")),
        };
        out.push((number, value));
    }
    Ok(out)
}

/// Appends the floats of a (packed or single) `float` field.
fn push_f32s(out: &mut Vec<f32>, w: &Wire<'_>) -> Result<(), String> {
    match w {
        Wire::Bytes(b) if b.len() % 4 == 0 => {
            out.extend(
                b.chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap())),
            );
            Ok(())
        }
        Wire::Fixed32(x) => {
            out.push(f32::from_bits(*x));
            Ok(())
        }
        _ => Err("a float field of the wrong wire type".into()),
    }
}

fn f32s<const N: usize>(w: &Wire<'_>, dst: &mut [f32; N], at: &mut usize) -> Result<(), String> {
    let mut v = Vec::with_capacity(N);
    push_f32s(&mut v, w)?;
    for x in v {
        *dst.get_mut(*at).ok_or("too many floats in a fixed array")? = x;
        *at += 1;
    }
    Ok(())
}

fn bools<const N: usize>(w: &Wire<'_>, dst: &mut [bool; N], at: &mut usize) -> Result<(), String> {
    let mut set = |x: u64| -> Result<(), String> {
        *dst.get_mut(*at).ok_or("too many bools in a fixed array")? = x != 0;
        *at += 1;
        Ok(())
    };
    match w {
        Wire::Varint(x) => set(*x),
        Wire::Bytes(b) => b.iter().try_for_each(|&x| set(u64::from(x))),
        _ => Err("a bool field of the wrong wire type".into()),
    }
}

fn string(w: &Wire<'_>) -> Result<String, String> {
    match w {
        Wire::Bytes(b) => String::from_utf8(b.to_vec()).map_err(|_| "a string not UTF-8".into()),
        _ => Err("a string field of the wrong wire type".into()),
    }
}

fn varint(w: &Wire<'_>) -> Result<u64, String> {
    match w {
        Wire::Varint(x) => Ok(*x),
        _ => Err("an integer field of the wrong wire type".into()),
    }
}

fn f64_of(w: &Wire<'_>) -> Result<f64, String> {
    match w {
        Wire::Fixed64(x) => Ok(f64::from_bits(*x)),
        _ => Err("a double field of the wrong wire type".into()),
    }
}

fn f32_of(w: &Wire<'_>) -> Result<f32, String> {
    match w {
        Wire::Fixed32(x) => Ok(f32::from_bits(*x)),
        _ => Err("a float field of the wrong wire type".into()),
    }
}

/// Fixed-array fields are decoded with a fill counter per field number.
struct Counters([usize; 32]);

impl Counters {
    fn at(&mut self, field: u32) -> &mut usize {
        &mut self.0[field as usize % 32]
    }
}

impl Controller {
    /// Decodes one `/locoman/controller` message.
    pub fn decode(buf: &[u8]) -> Result<Self, String> {
        let mut m = Self::default();
        let mut c = Counters([0; 32]);
        for (f, w) in fields(buf)? {
            match f {
                1 => m.tick = varint(&w)?,
                2 => m.time = f64_of(&w)?,
                3 => m.mission_time = f64_of(&w)?,
                4 => m.dt = f32_of(&w)?,
                5 => m.mode = string(&w)?,
                6 => m.request = string(&w)?,
                7 => m.request_refusal = string(&w)?,
                8 => m.source = string(&w)?,
                9 => m.refusal = string(&w)?,
                10 => m.estimator = string(&w)?,
                11 => f32s(&w, &mut m.velocity_command, c.at(f))?,
                12 => f32s(&w, &mut m.jaw_command, c.at(f))?,
                13 => m.compute_us = f32_of(&w)?,
                14 => m.torso_active = varint(&w)? != 0,
                15 => f32s(&w, &mut m.torso_target, c.at(f))?,
                16 => f32s(&w, &mut m.torso_error, c.at(f))?,
                17 => bools(&w, &mut m.feet_in_contact, c.at(f))?,
                18 => bools(&w, &mut m.gripper_active, c.at(f))?,
                19 => f32s(&w, &mut m.right_gripper_target, c.at(f))?,
                20 => f32s(&w, &mut m.left_gripper_target, c.at(f))?,
                21 => f32s(&w, &mut m.right_gripper_error, c.at(f))?,
                22 => f32s(&w, &mut m.left_gripper_error, c.at(f))?,
                23 => f32s(&w, &mut m.gripper_error_mm, c.at(f))?,
                24 => f32s(&w, &mut m.gripper_rotation_error, c.at(f))?,
                _ => {}
            }
        }
        Ok(m)
    }
}

impl Joints {
    /// Decodes one `/locoman/joints` message.
    pub fn decode(buf: &[u8]) -> Result<Self, String> {
        let mut m = Self::default();
        for (f, w) in fields(buf)? {
            let dst = match f {
                1 => {
                    m.name.push(string(&w)?);
                    continue;
                }
                2 => &mut m.position,
                3 => &mut m.velocity,
                4 => &mut m.effort,
                5 => &mut m.position_command,
                6 => &mut m.velocity_command,
                7 => &mut m.effort_command,
                8 => &mut m.kp,
                9 => &mut m.kd,
                10 => &mut m.true_position,
                _ => continue,
            };
            push_f32s(dst, &w)?;
        }
        Ok(m)
    }
}

impl Sensors {
    /// Decodes one `/locoman/sensors` message.
    pub fn decode(buf: &[u8]) -> Result<Self, String> {
        let mut m = Self::default();
        let mut c = Counters([0; 32]);
        for (f, w) in fields(buf)? {
            match f {
                1 => f32s(&w, &mut m.orientation, c.at(f))?,
                2 => f32s(&w, &mut m.angular_velocity_b, c.at(f))?,
                3 => f32s(&w, &mut m.linear_acceleration_b, c.at(f))?,
                4 => f32s(&w, &mut m.foot_force, c.at(f))?,
                5 => f32s(&w, &mut m.jaw, c.at(f))?,
                6 => m.has_truth = varint(&w)? != 0,
                7 => f32s(&w, &mut m.true_foot_force, c.at(f))?,
                8 => m.body_contact = varint(&w)? != 0,
                9 => m.torso_contact = varint(&w)? != 0,
                10 => m.leg_floor_contact = varint(&w)? != 0,
                11 => m.other_body_contact = varint(&w)? != 0,
                _ => {}
            }
        }
        Ok(m)
    }
}

impl Base {
    /// Decodes one base state (a field of [`BaseStates`]).
    pub fn decode(buf: &[u8]) -> Result<Self, String> {
        let mut m = Self::default();
        let mut c = Counters([0; 32]);
        for (f, w) in fields(buf)? {
            match f {
                1 => m.valid = varint(&w)? != 0,
                2 => f32s(&w, &mut m.position, c.at(f))?,
                3 => f32s(&w, &mut m.orientation, c.at(f))?,
                4 => f32s(&w, &mut m.linear_velocity_b, c.at(f))?,
                5 => f32s(&w, &mut m.angular_velocity_b, c.at(f))?,
                6 => f32s(&w, &mut m.rpy, c.at(f))?,
                _ => {}
            }
        }
        Ok(m)
    }
}

impl BaseStates {
    /// Decodes one `/locoman/base` message.
    pub fn decode(buf: &[u8]) -> Result<Self, String> {
        let mut m = Self::default();
        for (f, w) in fields(buf)? {
            match (f, &w) {
                (1, Wire::Bytes(b)) => m.estimate = Base::decode(b)?,
                (2, Wire::Bytes(b)) => m.truth = Base::decode(b)?,
                (1 | 2, _) => return Err("a base of the wrong wire type".into()),
                _ => {}
            }
        }
        Ok(m)
    }
}
