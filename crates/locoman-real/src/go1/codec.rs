//! Encoding and decoding of the Go1 low-level packets (offsets in [`super::layout`]).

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

/// Motor mode byte: servo (closed-loop PD + feed-forward in the drive).
pub const MODE_SERVO: u8 = 0x0A;
/// Motor mode byte: off / brake.
pub const MODE_OFF: u8 = 0x00;

/// One motor's command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCmd {
    /// Mode byte ([`MODE_SERVO`] to drive).
    pub mode: u8,
    /// Target position, rad.
    pub q: f32,
    /// Target velocity, rad/s.
    pub dq: f32,
    /// Feed-forward torque, N·m.
    pub tau: f32,
    /// Position gain.
    pub kp: f32,
    /// Velocity gain.
    pub kd: f32,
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
    /// Acceleration, rad/s².
    pub ddq: f32,
    /// Estimated torque, N·m.
    pub tau_est: f32,
    /// Temperature, °C.
    pub temperature: i8,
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
    /// The 20 motor slots.
    pub motors: Vec<MotorState>,
    /// Foot force sensors (raw units).
    pub foot_force: [i16; 4],
    /// Controller tick, µs.
    pub tick: u32,
}

/// Why a packet was not decoded.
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
    #[error("CRC mismatch: packet says {stored:#010x}, contents give {computed:#010x}")]
    Crc {
        /// In the packet.
        stored: u32,
        /// Computed.
        computed: u32,
    },
    /// A value is NaN or infinite.
    #[error("non-finite value in {0}")]
    NotFinite(&'static str),
}

fn put_f32(buf: &mut [u8], at: usize, v: f32) {
    buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn get_f32(buf: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]])
}

fn header(buf: &mut [u8]) {
    buf[0..2].copy_from_slice(&HEAD);
    buf[2] = LOW_LEVEL;
}

fn seal(buf: &mut [u8], crc_at: usize) {
    let crc = crc32_words(&buf[..crc_at]);
    buf[crc_at..crc_at + 4].copy_from_slice(&crc.to_le_bytes());
}

fn check(buf: &[u8], expected: usize, crc_at: usize) -> Result<(), PacketError> {
    if buf.len() != expected {
        return Err(PacketError::Length {
            got: buf.len(),
            expected,
        });
    }
    if buf[0..2] != HEAD || buf[2] != LOW_LEVEL {
        return Err(PacketError::Header([buf[0], buf[1], buf[2]]));
    }
    let stored = u32::from_le_bytes([
        buf[crc_at],
        buf[crc_at + 1],
        buf[crc_at + 2],
        buf[crc_at + 3],
    ]);
    let computed = crc32_words(&buf[..crc_at]);
    if stored != computed {
        return Err(PacketError::Crc { stored, computed });
    }
    Ok(())
}

impl LowCmd {
    /// The 614 wire bytes, CRC included.
    pub fn encode(&self) -> [u8; CMD_LENGTH] {
        let mut buf = [0u8; CMD_LENGTH];
        header(&mut buf);
        for (i, m) in self.motors.iter().enumerate() {
            let at = cmd::MOTORS + i * cmd::MOTOR_STRIDE;
            buf[at + cmd::MODE] = m.mode;
            put_f32(&mut buf, at + cmd::Q, m.q);
            put_f32(&mut buf, at + cmd::DQ, m.dq);
            put_f32(&mut buf, at + cmd::TAU, m.tau);
            put_f32(&mut buf, at + cmd::KP, m.kp);
            put_f32(&mut buf, at + cmd::KD, m.kd);
        }
        seal(&mut buf, cmd::CRC);
        buf
    }

    /// Decodes wire bytes (length, header and CRC checked; every value finite).
    pub fn decode(buf: &[u8]) -> Result<Self, PacketError> {
        check(buf, CMD_LENGTH, cmd::CRC)?;
        let mut c = Self::default();
        for (i, m) in c.motors.iter_mut().enumerate() {
            let at = cmd::MOTORS + i * cmd::MOTOR_STRIDE;
            *m = MotorCmd {
                mode: buf[at + cmd::MODE],
                q: get_f32(buf, at + cmd::Q),
                dq: get_f32(buf, at + cmd::DQ),
                tau: get_f32(buf, at + cmd::TAU),
                kp: get_f32(buf, at + cmd::KP),
                kd: get_f32(buf, at + cmd::KD),
            };
            if ![m.q, m.dq, m.tau, m.kp, m.kd].iter().all(|x| x.is_finite()) {
                return Err(PacketError::NotFinite("a motor command"));
            }
        }
        Ok(c)
    }
}

impl LowState {
    /// The 807 wire bytes, CRC included.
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
        for (i, m) in self.motors.iter().take(MOTOR_SLOTS).enumerate() {
            let at = state::MOTORS + i * state::MOTOR_STRIDE;
            buf[at + state::MODE] = m.mode;
            put_f32(&mut buf, at + state::Q, m.q);
            put_f32(&mut buf, at + state::DQ, m.dq);
            put_f32(&mut buf, at + state::DDQ, m.ddq);
            put_f32(&mut buf, at + state::TAU_EST, m.tau_est);
            buf[at + state::TEMPERATURE] = m.temperature as u8;
        }
        for k in 0..4 {
            let at = state::FOOT_FORCE + 2 * k;
            buf[at..at + 2].copy_from_slice(&self.foot_force[k].to_le_bytes());
        }
        buf[state::TICK..state::TICK + 4].copy_from_slice(&self.tick.to_le_bytes());
        seal(&mut buf, state::CRC);
        buf
    }

    /// Decodes wire bytes (length, header and CRC checked; IMU and motor values finite).
    pub fn decode(buf: &[u8]) -> Result<Self, PacketError> {
        check(buf, STATE_LENGTH, state::CRC)?;
        let imu = state::IMU;
        let f = |at: usize| get_f32(buf, at);
        let mut s = Self {
            quaternion_wxyz: [0, 1, 2, 3].map(|k| f(imu + state::QUATERNION + 4 * k)),
            gyro: [0, 1, 2].map(|k| f(imu + state::GYRO + 4 * k)),
            accel: [0, 1, 2].map(|k| f(imu + state::ACCEL + 4 * k)),
            rpy: [0, 1, 2].map(|k| f(imu + state::RPY + 4 * k)),
            motors: Vec::with_capacity(MOTOR_SLOTS),
            foot_force: [0; 4],
            tick: u32::from_le_bytes([
                buf[state::TICK],
                buf[state::TICK + 1],
                buf[state::TICK + 2],
                buf[state::TICK + 3],
            ]),
        };
        for k in 0..4 {
            let at = state::FOOT_FORCE + 2 * k;
            s.foot_force[k] = i16::from_le_bytes([buf[at], buf[at + 1]]);
        }
        for i in 0..MOTOR_SLOTS {
            let at = state::MOTORS + i * state::MOTOR_STRIDE;
            s.motors.push(MotorState {
                mode: buf[at + state::MODE],
                q: f(at + state::Q),
                dq: f(at + state::DQ),
                ddq: f(at + state::DDQ),
                tau_est: f(at + state::TAU_EST),
                temperature: buf[at + state::TEMPERATURE] as i8,
            });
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
