//! Where each field sits in the Go1 low-level UDP packets (unitree_legged_sdk v3.8, packed,
//! little-endian). **All offsets are in this one file so that they can be corrected.**
//!
//! What is known, and how well:
//! * the lengths on the wire: 614 bytes per command and 807 per state (the SDK's
//!   `LOW_CMD_LENGTH` / `LOW_STATE_LENGTH`, shorter than the C structs: the SDK "compresses");
//! * the header (22 bytes: head `FE EF`, level flag `0xFF` for low level, a reserved byte, two u32
//!   serial numbers, two u32 versions, a u16 bandwidth);
//! * the command's motor block: 20 motors of 27 bytes from offset 22 (mode u8, then f32 q, dq,
//!   τ, Kp, Kd, then 6 reserved bytes: the C struct's 12-byte reserve is cut to 6 on the wire),
//!   followed by the BMS command (4), the wireless-remote bytes (40), a reserved u32 and the
//!   CRC — which puts the CRC at 610, the last four bytes;
//! * the state's IMU right after the header (quaternion `w x y z`, gyroscope, accelerometer,
//!   rpy — f32 each — and an i8 temperature: 53 bytes) and the motor states after it;
//! * **not established**: the state's motor stride and everything after the motor block (BMS
//!   state, foot forces, tick, remote). The C struct would need 937 bytes; 807 arrive. We take
//!   a 32-byte motor state (the C struct's 8 reserved bytes cut to 2, like the command's) and a
//!   BMS state 10 bytes shorter (5 cell voltages instead of 10), which adds up to exactly 807.
//!   Check these against a real robot (or the SDK's own decoder) before trusting foot forces;
//!   the joint and IMU fields are the well-established part.
//!
//! The CRC is Unitree's CRC-32 (polynomial `0x04C11DB7`, initial value `0xFFFFFFFF`, no
//! reflection, no final XOR) over the packet's little-endian u32 words before the CRC field,
//! a trailing partial word left out.

/// Packet lengths on the wire, bytes.
pub const CMD_LENGTH: usize = 614;
/// State packet length, bytes.
pub const STATE_LENGTH: usize = 807;
/// First two bytes of every packet.
pub const HEAD: [u8; 2] = [0xFE, 0xEF];
/// `levelFlag` of low-level packets.
pub const LOW_LEVEL: u8 = 0xFF;
/// Header length, bytes.
pub const HEADER: usize = 22;
/// Motor slots in both packets (12 are used on a Go1).
pub const MOTOR_SLOTS: usize = 20;

/// Offsets in the command packet.
pub mod cmd {
    /// First motor command.
    pub const MOTORS: usize = super::HEADER;
    /// Bytes per motor command.
    pub const MOTOR_STRIDE: usize = 27;
    /// Within a motor command: mode (u8), q, dq, τ, Kp, Kd (f32).
    pub const MODE: usize = 0;
    /// q, rad.
    pub const Q: usize = 1;
    /// dq, rad/s.
    pub const DQ: usize = 5;
    /// τ, N·m.
    pub const TAU: usize = 9;
    /// Kp.
    pub const KP: usize = 13;
    /// Kd.
    pub const KD: usize = 17;
    /// The BMS command byte.
    pub const BMS: usize = MOTORS + super::MOTOR_SLOTS * MOTOR_STRIDE;
    /// CRC, u32.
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
    /// Bytes per motor state (**not established**, see the module docs).
    pub const MOTOR_STRIDE: usize = 32;
    /// Within a motor state: mode (u8).
    pub const MODE: usize = 0;
    /// q, rad (f32).
    pub const Q: usize = 1;
    /// dq, rad/s.
    pub const DQ: usize = 5;
    /// ddq, rad/s².
    pub const DDQ: usize = 9;
    /// Estimated torque, N·m.
    pub const TAU_EST: usize = 13;
    /// Temperature (i8).
    pub const TEMPERATURE: usize = 29;
    /// BMS state (**not established**).
    pub const BMS: usize = MOTORS + super::MOTOR_SLOTS * MOTOR_STRIDE;
    /// Bytes of the BMS state on the wire (**not established**).
    pub const BMS_LENGTH: usize = 24;
    /// Foot force sensors, 4 × i16 (**not established**).
    pub const FOOT_FORCE: usize = BMS + BMS_LENGTH;
    /// Estimated foot forces, 4 × i16 (**not established**).
    pub const FOOT_FORCE_EST: usize = FOOT_FORCE + 8;
    /// Controller tick, u32, µs (**not established**).
    pub const TICK: usize = FOOT_FORCE_EST + 8;
    /// Wireless remote bytes (40).
    pub const REMOTE: usize = TICK + 4;
    /// CRC, u32: the last four bytes.
    pub const CRC: usize = super::STATE_LENGTH - 4;
}

// The table must add up to the known lengths.
const _: () = assert!(cmd::CRC == cmd::BMS + 4 + 40 + 4);
const _: () = assert!(state::CRC == state::REMOTE + 40 + 4);
