//! Dynamixel Protocol 2.0 framing, written for the servo-bus emulator (the driver side uses the
//! `dynamixel2` crate, so the two are independent implementations that must agree).
//!
//! A packet is `FF FF FD 00 | id | length (u16) | instruction | parameters | CRC (u16)`, the
//! length counting the bytes after it, the CRC-16 (polynomial 0x8005, initial 0, not
//! reflected) covering everything before it. Inside the instruction and parameters, every
//! `FF FF FD` is followed by a stuffed `FD`.

/// The header.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// Broadcast id.
pub const BROADCAST: u8 = 0xFE;
/// Instructions.
pub mod instruction {
    /// Ping.
    pub const PING: u8 = 0x01;
    /// Read.
    pub const READ: u8 = 0x02;
    /// Write.
    pub const WRITE: u8 = 0x03;
    /// Sync read.
    pub const SYNC_READ: u8 = 0x82;
    /// Sync write.
    pub const SYNC_WRITE: u8 = 0x83;
    /// Status (a reply).
    pub const STATUS: u8 = 0x55;
}

/// CRC-16 of Protocol 2.0.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &b in bytes {
        crc ^= (b as u16) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x8005
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// Adds the stuffing bytes to an instruction-and-parameters body.
pub fn stuff(body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(body.len() + 4);
    for &b in body {
        out.push(b);
        let n = out.len();
        if n >= 3 && out[n - 3..] == [0xFF, 0xFF, 0xFD] {
            out.push(0xFD);
        }
    }
    out
}

/// Removes the stuffing bytes.
pub fn unstuff(body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        out.push(body[i]);
        let n = out.len();
        if n >= 3 && out[n - 3..] == [0xFF, 0xFF, 0xFD] && body.get(i + 1) == Some(&0xFD) {
            i += 1;
        }
        i += 1;
    }
    out
}

/// A whole packet for `id` with `instruction` and `params` (stuffed, CRC appended).
pub fn packet(id: u8, instruction: u8, params: &[u8]) -> Vec<u8> {
    let mut body = vec![instruction];
    body.extend_from_slice(params);
    let body = stuff(&body);
    let length = (body.len() + 2) as u16;
    let mut out = HEADER.to_vec();
    out.push(id);
    out.extend_from_slice(&length.to_le_bytes());
    out.extend_from_slice(&body);
    let crc = crc16(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// A parsed packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// Id.
    pub id: u8,
    /// Instruction.
    pub instruction: u8,
    /// Parameters (unstuffed).
    pub params: Vec<u8>,
}

/// What [`take_packet`] found at the front of a byte stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Taken {
    /// A valid packet, and the bytes it used.
    Packet(Packet, usize),
    /// A corrupt packet (bad CRC), and the bytes to skip.
    Corrupt(usize),
    /// Not enough bytes yet.
    Incomplete,
}

/// Takes the first packet from `buf` (garbage before a header is skipped as corrupt).
pub fn take_packet(buf: &[u8]) -> Taken {
    let Some(start) = buf.windows(4).position(|w| w == HEADER) else {
        return if buf.len() > 3 {
            Taken::Corrupt(buf.len() - 3)
        } else {
            Taken::Incomplete
        };
    };
    if start > 0 {
        return Taken::Corrupt(start);
    }
    if buf.len() < 7 {
        return Taken::Incomplete;
    }
    let length = u16::from_le_bytes([buf[5], buf[6]]) as usize;
    let total = 7 + length;
    if length < 3 {
        return Taken::Corrupt(4);
    }
    if buf.len() < total {
        return Taken::Incomplete;
    }
    let crc = u16::from_le_bytes([buf[total - 2], buf[total - 1]]);
    if crc16(&buf[..total - 2]) != crc {
        return Taken::Corrupt(total);
    }
    let body = unstuff(&buf[7..total - 2]);
    Taken::Packet(
        Packet {
            id: buf[4],
            instruction: body[0],
            params: body[1..].to_vec(),
        },
        total,
    )
}
