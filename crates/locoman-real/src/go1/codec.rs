//! Encoding and decoding of the Go1 low-level packets (offsets and fixed-point scales in
//! [`super::layout`]).
//!
//! Written by hand: the packets are a few fixed offsets of plain little-endian fields, and the
//! only Rust Go1 crates on crates.io wrap the vendor's C++ SDK (which needs its binary blobs and
//! another toolchain) rather than the wire format.

use super::layout::{cmd, state, CMD_LENGTH, HEAD, LOW_LEVEL, MOTOR_SLOTS, STATE_LENGTH};

/// Unitree's CRC-32 over little-endian u32 words (see [`super::layout`]): polynomial
/// `0x04C11DB7`, initial `0xFFFFFFFF`, each word's bits fed most significant first.
pub fn crc32_words(bytes: &[u8]) -> u32 {
    const POLY: u32 = 0x04C1_1DB7;
    let mut crc: u32 = 0xFFFF_FFFF;
    for word in bytes.chunks_exact(4) {
        let data = u32::from_le_bytes([word[0], word[1], word[2], word[3]]);
        for bit in (0..32).rev() {
            let top = crc & 0x8000_0000 != 0;
            crc <<= 1;
            if top {
                crc ^= POLY;
            }
            if data & (1 << bit) != 0 {
                crc ^= POLY;
            }
        }
    }
    crc
}

/// Which CRC a command carries. Which one a given Go1 firmware accepts is not settled on
/// public record, so it is a setting: a robot that sends states but whose joints do not follow
/// the commands may want the other one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CrcMode {
    /// The plain CRC-32 of the words before the CRC field (the C++ tools' default).
    #[default]
    Plain,
    /// The manufacturer's "encrypted" variant: the CRC XOR `0xEDCAB9DE`, its four
    /// little-endian bytes then rotated by one (`[b1, b2, b3, b0]`).
    Encrypted,
}

/// XOR mask of the "encrypted" command CRC.
pub const CRC_ENCRYPTION_MASK: u32 = 0xEDCA_B9DE;

impl CrcMode {
    /// The four CRC bytes on the wire for a computed CRC.
    pub fn wire_bytes(self, crc: u32) -> [u8; 4] {
        match self {
            Self::Plain => crc.to_le_bytes(),
            Self::Encrypted => {
                let [b0, b1, b2, b3] = (crc ^ CRC_ENCRYPTION_MASK).to_le_bytes();
                [b1, b2, b3, b0]
            }
        }
    }
}

/// Motor mode byte: servo (closed-loop PD + feed-forward in the drive).
pub const MODE_SERVO: u8 = 0x0A;
/// Motor mode byte: off / brake.
pub const MODE_OFF: u8 = 0x00;

/// One motor's command. `tau`, `kp` and `kd` travel as fixed-point integers
/// ([`super::layout`]): a decoded command carries the quantised values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCmd {
    /// Mode byte ([`MODE_SERVO`] to drive).
    pub mode: u8,
    /// Target position, rad.
    pub q: f32,
    /// Target velocity, rad/s.
    pub dq: f32,
    /// Feed-forward torque, N·m (resolution 1/256, range ±128).
    pub tau: f32,
    /// Position gain, N·m/rad (resolution 1/32, range 0–2047.97).
    pub kp: f32,
    /// Velocity gain, N·m·s/rad (resolution 1/16, range 0–4095.94).
    pub kd: f32,
}

/// The largest representable feed-forward torque, N·m.
pub const TAU_MAX: f64 = i16::MAX as f64 / cmd::TAU_SCALE;
/// The smallest representable feed-forward torque, N·m.
pub const TAU_MIN: f64 = i16::MIN as f64 / cmd::TAU_SCALE;
/// The largest representable Kp.
pub const KP_MAX: f64 = u16::MAX as f64 / cmd::KP_SCALE;
/// The largest representable Kd.
pub const KD_MAX: f64 = u16::MAX as f64 / cmd::KD_SCALE;

impl MotorCmd {
    /// Whether every field can be sent as it is (finite, and τ, Kp, Kd within the wire's
    /// fixed-point ranges); the name and value of the first that cannot.
    pub fn check_range(&self) -> Result<(), PacketError> {
        for (field, x, lo, hi) in [
            ("q", self.q as f64, f64::MIN, f64::MAX),
            ("dq", self.dq as f64, f64::MIN, f64::MAX),
            ("tau", self.tau as f64, TAU_MIN, TAU_MAX),
            ("kp", self.kp as f64, 0.0, KP_MAX),
            ("kd", self.kd as f64, 0.0, KD_MAX),
        ] {
            if !x.is_finite() || x < lo || x > hi {
                return Err(PacketError::OutOfRange { field, value: x });
            }
        }
        Ok(())
    }
}

/// A low-level command.
#[derive(Debug, Clone, PartialEq)]
pub struct LowCmd {
    /// The 20 motor slots (Go1 uses 0–11: FR, FL, RR, RL × hip, thigh, calf).
    pub motors: [MotorCmd; MOTOR_SLOTS],
}

impl Default for LowCmd {
    fn default() -> Self {
        Self {
            motors: [MotorCmd::default(); MOTOR_SLOTS],
        }
    }
}

/// One motor's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    /// Mode byte.
    pub mode: u8,
    /// Position, rad.
    pub q: f32,
    /// Velocity, rad/s.
    pub dq: f32,
    /// Acceleration (the drive's raw int16).
    pub ddq: i16,
    /// Estimated torque, N·m (resolution 1/256).
    pub tau_est: f32,
    /// Raw encoder position.
    pub q_raw: f32,
    /// Raw encoder velocity.
    pub dq_raw: f32,
    /// Raw acceleration.
    pub ddq_raw: i16,
    /// Temperature, °C.
    pub temperature: i8,
}

/// The battery management system's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BmsState {
    /// Firmware version, high byte.
    pub version_h: u8,
    /// Firmware version, low byte.
    pub version_l: u8,
    /// Status byte.
    pub status: u8,
    /// State of charge, %.
    pub soc: u8,
    /// Current, mA (negative while discharging).
    pub current: i32,
    /// Charge cycles.
    pub cycle: u16,
    /// Battery-board temperatures, °C.
    pub bq_ntc: [i8; 2],
    /// MCU temperatures, °C.
    pub mcu_ntc: [i8; 2],
    /// Cell voltages (raw).
    pub cell_vol: [u8; 10],
}

/// A low-level state.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LowState {
    /// IMU orientation quaternion `w x y z`.
    pub quaternion_wxyz: [f32; 4],
    /// Gyroscope, rad/s (body frame).
    pub gyro: [f32; 3],
    /// Accelerometer, m/s² (body frame).
    pub accel: [f32; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f32; 3],
    /// IMU temperature, °C.
    pub imu_temperature: i8,
    /// The 20 motor slots.
    pub motors: [MotorState; MOTOR_SLOTS],
    /// Battery.
    pub bms: BmsState,
    /// Foot force sensors (raw units).
    pub foot_force: [i16; 4],
    /// Estimated foot forces (raw units).
    pub foot_force_est: [i16; 4],
    /// Controller tick.
    pub tick: u32,
}

/// Why a packet was not decoded or encoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PacketError {
    /// Wrong length.
    #[error("packet of {got} bytes, expected {expected}")]
    Length {
        /// Received.
        got: usize,
        /// Expected.
        expected: usize,
    },
    /// Not a low-level packet.
    #[error("bad header {0:02x?}")]
    Header([u8; 3]),
    /// The CRC does not match.
    #[error("CRC mismatch: packet carries {stored:02x?}, contents give {computed:02x?}")]
    Crc {
        /// In the packet.
        stored: [u8; 4],
        /// Computed (in the expected [`CrcMode`]).
        computed: [u8; 4],
    },
    /// A value is NaN or infinite.
    #[error("non-finite value in {0}")]
    NotFinite(&'static str),
    /// A command field cannot be represented on the wire.
    #[error("motor command {field} = {value} cannot be sent (not finite or outside the wire's fixed-point range)")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Little-endian reads and writes at byte offsets.
mod le {
    pub fn put_f32(buf: &mut [u8], at: usize, v: f32) {
        buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
    }
    pub fn put_i16(buf: &mut [u8], at: usize, v: i16) {
        buf[at..at + 2].copy_from_slice(&v.to_le_bytes());
    }
    pub fn put_u16(buf: &mut [u8], at: usize, v: u16) {
        buf[at..at + 2].copy_from_slice(&v.to_le_bytes());
    }
    pub fn f32_at(buf: &[u8], at: usize) -> f32 {
        f32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]])
    }
    pub fn i16_at(buf: &[u8], at: usize) -> i16 {
        i16::from_le_bytes([buf[at], buf[at + 1]])
    }
    pub fn u16_at(buf: &[u8], at: usize) -> u16 {
        u16::from_le_bytes([buf[at], buf[at + 1]])
    }
    pub fn i32_at(buf: &[u8], at: usize) -> i32 {
        i32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]])
    }
    pub fn u32_at(buf: &[u8], at: usize) -> u32 {
        u32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]])
    }
}
use le::*;

/// `round(x · scale)` saturated to the integer type's range (f64 → int casts saturate).
fn fixed_i16(x: f32, scale: f64) -> i16 {
    (x as f64 * scale).round() as i16
}
fn fixed_u16(x: f32, scale: f64) -> u16 {
    (x as f64 * scale).round() as u16
}

fn header(buf: &mut [u8]) {
    buf[0..2].copy_from_slice(&HEAD);
    buf[2] = LOW_LEVEL;
}

fn seal(buf: &mut [u8], crc_at: usize, mode: CrcMode) {
    let crc = mode.wire_bytes(crc32_words(&buf[..crc_at]));
    buf[crc_at..crc_at + 4].copy_from_slice(&crc);
}

fn check(buf: &[u8], expected: usize, crc_at: usize, mode: CrcMode) -> Result<(), PacketError> {
    if buf.len() != expected {
        return Err(PacketError::Length {
            got: buf.len(),
            expected,
        });
    }
    if buf[0..2] != HEAD || buf[2] != LOW_LEVEL {
        return Err(PacketError::Header([buf[0], buf[1], buf[2]]));
    }
    let stored = [
        buf[crc_at],
        buf[crc_at + 1],
        buf[crc_at + 2],
        buf[crc_at + 3],
    ];
    let computed = mode.wire_bytes(crc32_words(&buf[..crc_at]));
    if stored != computed {
        return Err(PacketError::Crc { stored, computed });
    }
    Ok(())
}

impl LowCmd {
    /// The 614 wire bytes with the plain CRC. τ, Kp and Kd are rounded to their fixed-point
    /// resolution and saturated to the wire's range: check with [`MotorCmd::check_range`]
    /// first where saturation must not happen silently.
    ///
    /// ```
    /// use locoman_real::go1::codec::{LowCmd, MODE_SERVO};
    ///
    /// let mut cmd = LowCmd::default();
    /// cmd.motors[2].mode = MODE_SERVO; // FR calf
    /// cmd.motors[2].q = -1.8;
    /// cmd.motors[2].kp = 60.0;
    /// let bytes = cmd.encode();
    /// assert_eq!(bytes.len(), 614);
    /// assert_eq!(LowCmd::decode(&bytes).unwrap(), cmd);
    /// let mut broken = bytes;
    /// broken[100] ^= 1;
    /// assert!(LowCmd::decode(&broken).is_err(), "a flipped bit fails the CRC");
    /// ```
    pub fn encode(&self) -> [u8; CMD_LENGTH] {
        self.encode_with(CrcMode::Plain)
    }

    /// The 614 wire bytes, with the CRC of `mode`.
    pub fn encode_with(&self, mode: CrcMode) -> [u8; CMD_LENGTH] {
        let mut buf = [0u8; CMD_LENGTH];
        header(&mut buf);
        for (i, m) in self.motors.iter().enumerate() {
            let at = cmd::MOTORS + i * cmd::MOTOR_STRIDE;
            buf[at + cmd::MODE] = m.mode;
            put_f32(&mut buf, at + cmd::Q, m.q);
            put_f32(&mut buf, at + cmd::DQ, m.dq);
            put_i16(&mut buf, at + cmd::TAU, fixed_i16(m.tau, cmd::TAU_SCALE));
            put_u16(&mut buf, at + cmd::KP, fixed_u16(m.kp, cmd::KP_SCALE));
            put_u16(&mut buf, at + cmd::KD, fixed_u16(m.kd, cmd::KD_SCALE));
        }
        seal(&mut buf, cmd::CRC, mode);
        buf
    }

    /// Decodes wire bytes with the plain CRC (length, header and CRC checked; q, dq finite).
    pub fn decode(buf: &[u8]) -> Result<Self, PacketError> {
        Self::decode_with(buf, CrcMode::Plain)
    }

    /// Decodes wire bytes whose CRC is of `mode`.
    pub fn decode_with(buf: &[u8], mode: CrcMode) -> Result<Self, PacketError> {
        check(buf, CMD_LENGTH, cmd::CRC, mode)?;
        let mut c = Self::default();
        for (i, m) in c.motors.iter_mut().enumerate() {
            let at = cmd::MOTORS + i * cmd::MOTOR_STRIDE;
            *m = MotorCmd {
                mode: buf[at + cmd::MODE],
                q: f32_at(buf, at + cmd::Q),
                dq: f32_at(buf, at + cmd::DQ),
                tau: (i16_at(buf, at + cmd::TAU) as f64 / cmd::TAU_SCALE) as f32,
                kp: (u16_at(buf, at + cmd::KP) as f64 / cmd::KP_SCALE) as f32,
                kd: (u16_at(buf, at + cmd::KD) as f64 / cmd::KD_SCALE) as f32,
            };
            if !(m.q.is_finite() && m.dq.is_finite()) {
                return Err(PacketError::NotFinite("a motor command"));
            }
        }
        Ok(c)
    }
}

impl LowState {
    /// The 807 wire bytes, plain CRC included. τ_est is rounded to 1/256 N·m and saturated.
    pub fn encode(&self) -> [u8; STATE_LENGTH] {
        let mut buf = [0u8; STATE_LENGTH];
        header(&mut buf);
        let imu = state::IMU;
        for k in 0..4 {
            put_f32(
                &mut buf,
                imu + state::QUATERNION + 4 * k,
                self.quaternion_wxyz[k],
            );
        }
        for k in 0..3 {
            put_f32(&mut buf, imu + state::GYRO + 4 * k, self.gyro[k]);
            put_f32(&mut buf, imu + state::ACCEL + 4 * k, self.accel[k]);
            put_f32(&mut buf, imu + state::RPY + 4 * k, self.rpy[k]);
        }
        buf[imu + state::IMU_TEMPERATURE] = self.imu_temperature as u8;
        for (i, m) in self.motors.iter().enumerate() {
            let at = state::MOTORS + i * state::MOTOR_STRIDE;
            buf[at + state::MODE] = m.mode;
            put_f32(&mut buf, at + state::Q, m.q);
            put_f32(&mut buf, at + state::DQ, m.dq);
            put_i16(&mut buf, at + state::DDQ, m.ddq);
            put_i16(
                &mut buf,
                at + state::TAU_EST,
                fixed_i16(m.tau_est, state::TAU_SCALE),
            );
            put_f32(&mut buf, at + state::Q_RAW, m.q_raw);
            put_f32(&mut buf, at + state::DQ_RAW, m.dq_raw);
            put_i16(&mut buf, at + state::DDQ_RAW, m.ddq_raw);
            buf[at + state::TEMPERATURE] = m.temperature as u8;
        }
        let b = &self.bms;
        let at = state::BMS;
        buf[at..at + 4].copy_from_slice(&[b.version_h, b.version_l, b.status, b.soc]);
        buf[at + 4..at + 8].copy_from_slice(&b.current.to_le_bytes());
        put_u16(&mut buf, at + 8, b.cycle);
        for k in 0..2 {
            buf[at + 10 + k] = b.bq_ntc[k] as u8;
            buf[at + 12 + k] = b.mcu_ntc[k] as u8;
        }
        buf[at + 14..at + 24].copy_from_slice(&b.cell_vol);
        for k in 0..4 {
            put_i16(&mut buf, state::FOOT_FORCE + 2 * k, self.foot_force[k]);
            put_i16(
                &mut buf,
                state::FOOT_FORCE_EST + 2 * k,
                self.foot_force_est[k],
            );
        }
        buf[state::TICK..state::TICK + 4].copy_from_slice(&self.tick.to_le_bytes());
        seal(&mut buf, state::CRC, CrcMode::Plain);
        buf
    }

    /// Decodes wire bytes (length, header and plain CRC checked; the IMU's quaternion, gyro
    /// and accelerometer and every motor's q, dq finite).
    pub fn decode(buf: &[u8]) -> Result<Self, PacketError> {
        check(buf, STATE_LENGTH, state::CRC, CrcMode::Plain)?;
        let imu = state::IMU;
        let f = |at: usize| f32_at(buf, at);
        let at = state::BMS;
        let mut s = Self {
            quaternion_wxyz: [0, 1, 2, 3].map(|k| f(imu + state::QUATERNION + 4 * k)),
            gyro: [0, 1, 2].map(|k| f(imu + state::GYRO + 4 * k)),
            accel: [0, 1, 2].map(|k| f(imu + state::ACCEL + 4 * k)),
            rpy: [0, 1, 2].map(|k| f(imu + state::RPY + 4 * k)),
            imu_temperature: buf[imu + state::IMU_TEMPERATURE] as i8,
            motors: [MotorState::default(); MOTOR_SLOTS],
            bms: BmsState {
                version_h: buf[at],
                version_l: buf[at + 1],
                status: buf[at + 2],
                soc: buf[at + 3],
                current: i32_at(buf, at + 4),
                cycle: u16_at(buf, at + 8),
                bq_ntc: [buf[at + 10] as i8, buf[at + 11] as i8],
                mcu_ntc: [buf[at + 12] as i8, buf[at + 13] as i8],
                cell_vol: buf[at + 14..at + 24].try_into().expect("10 bytes"),
            },
            foot_force: [0, 1, 2, 3].map(|k| i16_at(buf, state::FOOT_FORCE + 2 * k)),
            foot_force_est: [0, 1, 2, 3].map(|k| i16_at(buf, state::FOOT_FORCE_EST + 2 * k)),
            tick: u32_at(buf, state::TICK),
        };
        for (i, m) in s.motors.iter_mut().enumerate() {
            let at = state::MOTORS + i * state::MOTOR_STRIDE;
            *m = MotorState {
                mode: buf[at + state::MODE],
                q: f(at + state::Q),
                dq: f(at + state::DQ),
                ddq: i16_at(buf, at + state::DDQ),
                tau_est: (i16_at(buf, at + state::TAU_EST) as f64 / state::TAU_SCALE) as f32,
                q_raw: f(at + state::Q_RAW),
                dq_raw: f(at + state::DQ_RAW),
                ddq_raw: i16_at(buf, at + state::DDQ_RAW),
                temperature: buf[at + state::TEMPERATURE] as i8,
            };
        }
        let imu_ok = s
            .quaternion_wxyz
            .iter()
            .chain(&s.gyro)
            .chain(&s.accel)
            .all(|x| x.is_finite());
        if !imu_ok {
            return Err(PacketError::NotFinite("the IMU"));
        }
        if !s.motors.iter().all(|m| m.q.is_finite() && m.dq.is_finite()) {
            return Err(PacketError::NotFinite("a motor state"));
        }
        Ok(s)
    }
}
