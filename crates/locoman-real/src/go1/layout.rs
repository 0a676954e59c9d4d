//! Where each field sits in the Go1 low-level UDP packets, as on public record (the
//! reverse-engineered protocol that public tools use to drive real Go1s at low level; our own
//! summary is in the project's reference notes, `go1-wire-format.md`). Packed, little-endian.
//! **All offsets are in this one file.**
//!
//! The packets on the wire are a "compressed" form of the SDK's C structs (614 and 807 bytes
//! instead of 734 and 937): in a motor command the feed-forward torque and the two gains are
//! 2-byte fixed-point fields, not f32 —
//!
//! | field | bytes | encoding |
//! |---|---|---|
//! | τ | int16 at 9 | `round(τ · 256)`, N·m |
//! | Kp | uint16 at 11 | `round(Kp · 32)` |
//! | Kd | uint16 at 13 | `round(Kd · 16)` (public tools write the integer part in the upper 12 bits and tenths in the low nibble; on multiples of 1/16 the two agree, elsewhere by one unit) |
//!
//! then 12 reserved bytes. In a motor state, `ddq` and `τ_est` are int16 (`τ_est · 256`), and
//! the raw encoder readings follow (q_raw, dq_raw f32, ddq_raw int16) before the temperature at
//! 23. An older revision of the public tools wrote τ, Kp and Kd as f32 (the C struct's view);
//! the byte counts agree with the fixed-point layout only.
//!
//! The CRC is CRC-32/MPEG-2 over the packet's little-endian u32 words before the CRC field
//! (polynomial `0x04C11DB7`, initial value `0xFFFFFFFF`, each word fed most significant bit
//! first, no reflection, no final XOR); a trailing partial word is left out. Commands may carry
//! the manufacturer's "encrypted" variant of it instead ([`super::codec::CrcMode`]).

/// Command packet length on the wire, bytes.
pub const CMD_LENGTH: usize = 614;
/// State packet length, bytes.
pub const STATE_LENGTH: usize = 807;
/// First two bytes of every packet.
pub const HEAD: [u8; 2] = [0xFE, 0xEF];
/// `levelFlag` of low-level packets.
pub const LOW_LEVEL: u8 = 0xFF;
/// Header length (head, levelFlag, frameReserve, SN, version, bandWidth), bytes.
pub const HEADER: usize = 22;
/// Motor slots in both packets (12 are used on a Go1).
pub const MOTOR_SLOTS: usize = 20;

/// Offsets in the command packet.
pub mod cmd {
    /// First motor command.
    pub const MOTORS: usize = super::HEADER;
    /// Bytes per motor command.
    pub const MOTOR_STRIDE: usize = 27;
    /// Within a motor command: mode (u8).
    pub const MODE: usize = 0;
    /// q, rad (f32).
    pub const Q: usize = 1;
    /// dq, rad/s (f32).
    pub const DQ: usize = 5;
    /// τ, int16 = round(τ · [`TAU_SCALE`]), N·m.
    pub const TAU: usize = 9;
    /// Kp, uint16 = round(Kp · [`KP_SCALE`]).
    pub const KP: usize = 11;
    /// Kd, uint16 = round(Kd · [`KD_SCALE`]).
    pub const KD: usize = 13;
    /// The reserved tail of a motor command (zero).
    pub const RESERVED: usize = 15;
    /// Fixed-point scale of τ.
    pub const TAU_SCALE: f64 = 256.0;
    /// Fixed-point scale of Kp.
    pub const KP_SCALE: f64 = 32.0;
    /// Fixed-point scale of Kd.
    pub const KD_SCALE: f64 = 16.0;
    /// The BMS command (off byte and 3 reserved).
    pub const BMS: usize = MOTORS + super::MOTOR_SLOTS * MOTOR_STRIDE;
    /// The wireless remote bytes (40).
    pub const REMOTE: usize = BMS + 4;
    /// Reserved u32.
    pub const RESERVE: usize = REMOTE + 40;
    /// CRC, u32: the last four bytes.
    pub const CRC: usize = super::CMD_LENGTH - 4;
}

/// Offsets in the state packet.
pub mod state {
    /// IMU block.
    pub const IMU: usize = super::HEADER;
    /// Quaternion `w x y z` (4 × f32) within the IMU block.
    pub const QUATERNION: usize = 0;
    /// Gyroscope (3 × f32), rad/s.
    pub const GYRO: usize = 16;
    /// Accelerometer (3 × f32), m/s².
    pub const ACCEL: usize = 28;
    /// Roll, pitch, yaw (3 × f32), rad.
    pub const RPY: usize = 40;
    /// Temperature (i8).
    pub const IMU_TEMPERATURE: usize = 52;
    /// Bytes of the IMU block.
    pub const IMU_LENGTH: usize = 53;
    /// First motor state.
    pub const MOTORS: usize = IMU + IMU_LENGTH;
    /// Bytes per motor state.
    pub const MOTOR_STRIDE: usize = 32;
    /// Within a motor state: mode (u8).
    pub const MODE: usize = 0;
    /// q, rad (f32).
    pub const Q: usize = 1;
    /// dq, rad/s (f32).
    pub const DQ: usize = 5;
    /// ddq (int16, the drive's raw units).
    pub const DDQ: usize = 9;
    /// Estimated torque, int16 = τ · [`TAU_SCALE`], N·m.
    pub const TAU_EST: usize = 11;
    /// Raw encoder position (f32).
    pub const Q_RAW: usize = 13;
    /// Raw encoder velocity (f32).
    pub const DQ_RAW: usize = 17;
    /// Raw acceleration (int16).
    pub const DDQ_RAW: usize = 21;
    /// Temperature (i8), °C.
    pub const TEMPERATURE: usize = 23;
    /// Fixed-point scale of τ_est.
    pub const TAU_SCALE: f64 = 256.0;
    /// BMS state: version_h, version_l, status, SOC (u8), current i32, cycle u16, 2 + 2 NTC
    /// bytes, 10 cell voltages (u8).
    pub const BMS: usize = MOTORS + super::MOTOR_SLOTS * MOTOR_STRIDE;
    /// Bytes of the BMS state.
    pub const BMS_LENGTH: usize = 24;
    /// Foot force sensors, 4 × i16 (raw units).
    pub const FOOT_FORCE: usize = BMS + BMS_LENGTH;
    /// Estimated foot forces, 4 × i16.
    pub const FOOT_FORCE_EST: usize = FOOT_FORCE + 8;
    /// Controller tick, u32.
    pub const TICK: usize = FOOT_FORCE_EST + 8;
    /// Wireless remote bytes (40).
    pub const REMOTE: usize = TICK + 4;
    /// CRC, u32: the last four bytes.
    pub const CRC: usize = super::STATE_LENGTH - 4;
}

// The table must add up to the lengths and offsets on record.
const _: () = assert!(cmd::BMS == 562 && cmd::REMOTE == 566 && cmd::RESERVE == 606);
const _: () = assert!(cmd::CRC == cmd::RESERVE + 4 && cmd::CRC == 610);
const _: () = assert!(cmd::RESERVED + 12 == cmd::MOTOR_STRIDE);
const _: () = assert!(state::MOTORS == 75 && state::BMS == 715 && state::FOOT_FORCE == 739);
const _: () = assert!(state::TICK == 755 && state::REMOTE == 759 && state::CRC == 803);
const _: () = assert!(state::CRC == state::REMOTE + 40 + 4);
const _: () = assert!(state::TEMPERATURE + 1 + 8 == state::MOTOR_STRIDE);
