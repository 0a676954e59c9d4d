//! The Go1 packet codec against packets written by hand, byte by byte, from the public record
//! of the wire format (`go1-wire-format.md` of the reference notes), round trips at the wire's
//! fixed-point resolution, and that the CRC catches corruption. The CRC is checked against an
//! independent formulation (polynomial division in 64-bit arithmetic).

use locoman_real::go1::codec::{
    crc32_words, CrcMode, LowCmd, LowState, MotorCmd, MotorState, PacketError, MODE_SERVO,
};
use locoman_real::go1::layout::{CMD_LENGTH, STATE_LENGTH};
use locoman_real::go1::motor_slot;
use proptest::prelude::*;

/// The same CRC as `(crc ⊕ word) · x³² mod G`, word by word, by long division.
fn crc_by_division(bytes: &[u8]) -> u32 {
    const G: u64 = 0x1_04C1_1DB7;
    let mut crc: u32 = 0xFFFF_FFFF;
    for w in bytes.chunks_exact(4) {
        let word = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        let mut r: u64 = ((crc ^ word) as u64) << 32;
        for bit in (32..64).rev() {
            if r & (1 << bit) != 0 {
                r ^= G << (bit - 32);
            }
        }
        crc = r as u32;
    }
    crc
}

#[test]
fn the_crc_matches_polynomial_division() {
    for bytes in [vec![0u8; 8], (0..=255u8).collect(), vec![0xFF; 612]] {
        assert_eq!(crc32_words(&bytes), crc_by_division(&bytes));
    }
    // A trailing partial word is not covered.
    assert_eq!(crc32_words(&[1, 2, 3, 4, 5, 6]), crc32_words(&[1, 2, 3, 4]));
}

#[test]
fn packets_have_the_sdk_lengths_and_header() {
    let c = LowCmd::default().encode();
    assert_eq!(c.len(), CMD_LENGTH);
    assert_eq!(c.len(), 614);
    assert_eq!(&c[0..3], &[0xFE, 0xEF, 0xFF]);
    let s = LowState::default().encode();
    assert_eq!(s.len(), STATE_LENGTH);
    assert_eq!(s.len(), 807);
    assert_eq!(&s[0..3], &[0xFE, 0xEF, 0xFF]);
}

/// Writes `bytes` at `at` of a packet.
fn put(packet: &mut [u8], at: usize, bytes: &[u8]) {
    packet[at..at + bytes.len()].copy_from_slice(bytes);
}

/// A command packet written byte by byte from the public layout (not by our encoder): motor
/// slot 2 (FR calf) in servo mode at q = 1.5 rad, dq = −0.5 rad/s, τ = 1.5 N·m, Kp = 60,
/// Kd = 2.5; slot 7 (RR thigh) at τ = −2 N·m, Kp = 0.5, Kd = 1; the CRC by long division.
fn hand_written_command(crc: CrcMode) -> Vec<u8> {
    let mut p = vec![0u8; 614];
    put(&mut p, 0, &[0xFE, 0xEF, 0xFF]);
    let slot2 = 22 + 27 * 2;
    put(&mut p, slot2, &[0x0A]); // mode: servo
    put(&mut p, slot2 + 1, &[0x00, 0x00, 0xC0, 0x3F]); // q = 1.5f32
    put(&mut p, slot2 + 5, &[0x00, 0x00, 0x00, 0xBF]); // dq = -0.5f32
    put(&mut p, slot2 + 9, &[0x80, 0x01]); // τ·256 = 384
    put(&mut p, slot2 + 11, &[0x80, 0x07]); // Kp·32 = 1920
    put(&mut p, slot2 + 13, &[0x28, 0x00]); // Kd = 2.5: integer 2 in the upper 12 bits, tenths 5 → nibble 8
    let slot7 = 22 + 27 * 7;
    put(&mut p, slot7, &[0x0A]);
    put(&mut p, slot7 + 9, &[0x00, 0xFE]); // τ·256 = −512, two's complement
    put(&mut p, slot7 + 11, &[0x10, 0x00]); // Kp·32 = 16
    put(&mut p, slot7 + 13, &[0x10, 0x00]); // Kd = 1: 0x001 << 4
    let c = crc_by_division(&p[..610]);
    let wire = match crc {
        CrcMode::Plain => c.to_le_bytes(),
        CrcMode::Encrypted => {
            let b = (c ^ 0xEDCA_B9DE).to_le_bytes();
            [b[1], b[2], b[3], b[0]]
        }
    };
    put(&mut p, 610, &wire);
    p
}

fn expected_command() -> LowCmd {
    let mut c = LowCmd::default();
    c.motors[2] = MotorCmd {
        mode: MODE_SERVO,
        q: 1.5,
        dq: -0.5,
        tau: 1.5,
        kp: 60.0,
        kd: 2.5,
    };
    c.motors[7] = MotorCmd {
        mode: MODE_SERVO,
        q: 0.0,
        dq: 0.0,
        tau: -2.0,
        kp: 0.5,
        kd: 1.0,
    };
    c
}

#[test]
fn commands_match_the_public_layout_byte_for_byte() {
    for crc in [CrcMode::Plain, CrcMode::Encrypted] {
        let wire = hand_written_command(crc);
        assert_eq!(
            expected_command().encode_with(crc).to_vec(),
            wire,
            "{crc:?}"
        );
        assert_eq!(LowCmd::decode_with(&wire, crc).unwrap(), expected_command());
    }
    // A robot expecting one CRC refuses the other.
    assert!(matches!(
        LowCmd::decode_with(&hand_written_command(CrcMode::Encrypted), CrcMode::Plain),
        Err(PacketError::Crc { .. })
    ));
    // The encrypted CRC bytes of a known value, worked by hand: 0x12345678 ⊕ 0xEDCAB9DE =
    // 0xFFFEEFA6, little-endian A6 EF FE FF, rotated by one.
    assert_eq!(
        CrcMode::Encrypted.wire_bytes(0x1234_5678),
        [0xEF, 0xFE, 0xFF, 0xA6]
    );
    assert_eq!(
        CrcMode::Plain.wire_bytes(0x1234_5678),
        [0x78, 0x56, 0x34, 0x12]
    );
}

#[test]
fn command_fields_are_quantised_and_range_checked() {
    let mut c = LowCmd::default();
    c.motors[0] = MotorCmd {
        mode: MODE_SERVO,
        q: 0.0,
        dq: 0.0,
        tau: 1.0 / 512.0 * 3.0, // 1.5 LSB → rounds to 2/256
        kp: 60.01,
        kd: 0.6,
    };
    let d = LowCmd::decode(&c.encode()).unwrap().motors[0];
    assert_eq!(d.tau, 2.0 / 256.0);
    assert_eq!(d.kp, 60.0);
    assert_eq!(d.kd, 10.0 / 16.0);
    for (bad, field) in [
        (
            MotorCmd {
                tau: 130.0,
                ..MotorCmd::default()
            },
            "tau",
        ),
        (
            MotorCmd {
                kp: -1.0,
                ..MotorCmd::default()
            },
            "kp",
        ),
        (
            MotorCmd {
                kp: 3000.0,
                ..MotorCmd::default()
            },
            "kp",
        ),
        (
            MotorCmd {
                kd: f32::NAN,
                ..MotorCmd::default()
            },
            "kd",
        ),
        (
            MotorCmd {
                q: f32::INFINITY,
                ..MotorCmd::default()
            },
            "q",
        ),
    ] {
        match bad.check_range() {
            Err(PacketError::OutOfRange { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{bad:?}: {other:?}"),
        }
    }
    // The Go1's own limits fit with room to spare.
    let ok = MotorCmd {
        mode: MODE_SERVO,
        q: -2.8,
        dq: 30.0,
        tau: 35.55,
        kp: 200.0,
        kd: 8.0,
    };
    assert!(ok.check_range().is_ok());
}

/// A state packet written byte by byte from the public layout: the IMU, motor slot 5 (FL calf)
/// and slot 11, the BMS, foot forces and tick at their offsets, CRC over 200 words.
fn hand_written_state() -> Vec<u8> {
    let mut p = vec![0u8; 807];
    put(&mut p, 0, &[0xFE, 0xEF, 0xFF]);
    put(&mut p, 22, &[0x00, 0x00, 0x80, 0x3F]); // quaternion w = 1.0
    put(&mut p, 22 + 16 + 8, &[0x00, 0x00, 0x00, 0x3F]); // gyro z = 0.5
    put(&mut p, 22 + 28 + 8, &[0x00, 0x00, 0x1C, 0x41]); // accel z = 9.75
    put(&mut p, 22 + 52, &[0xE7]); // IMU temperature −25 °C
    let m5 = 75 + 32 * 5;
    put(&mut p, m5, &[0x0A]);
    put(&mut p, m5 + 1, &[0x00, 0x00, 0x00, 0xC0]); // q = −2.0
    put(&mut p, m5 + 5, &[0x00, 0x00, 0x20, 0x40]); // dq = 2.5
    put(&mut p, m5 + 9, &[0x07, 0x00]); // ddq = 7
    put(&mut p, m5 + 11, &[0x00, 0xFD]); // τ_est·256 = −768 → −3 N·m
    put(&mut p, m5 + 13, &[0x00, 0x00, 0x80, 0xBF]); // q_raw = −1.0
    put(&mut p, m5 + 17, &[0x00, 0x00, 0x80, 0x3F]); // dq_raw = 1.0
    put(&mut p, m5 + 21, &[0xFF, 0xFF]); // ddq_raw = −1
    put(&mut p, m5 + 23, &[0x2A]); // 42 °C
    let m11 = 75 + 32 * 11;
    put(&mut p, m11 + 11, &[0x40, 0x01]); // τ_est = 320/256 = 1.25 N·m
    put(&mut p, 715, &[1, 2, 3, 87]); // BMS versions, status, SOC 87 %
    put(&mut p, 719, &[0x18, 0xFC, 0xFF, 0xFF]); // current −1000 mA
    put(&mut p, 723, &[0x2C, 0x01]); // 300 cycles
    put(&mut p, 729, &[33, 34, 35, 36, 37, 38, 39, 40, 41, 42]); // cell voltages
    put(
        &mut p,
        739,
        &[0x64, 0x00, 0xC8, 0x00, 0x2C, 0x01, 0x9C, 0xFF],
    ); // 100, 200, 300, −100
    put(
        &mut p,
        747,
        &[0x01, 0x00, 0x02, 0x00, 0x03, 0x00, 0x04, 0x00],
    ); // 1, 2, 3, 4
    put(&mut p, 755, &[0x78, 0x56, 0x34, 0x12]); // tick
    let c = crc_by_division(&p[..803]);
    put(&mut p, 803, &c.to_le_bytes());
    p
}

#[test]
fn states_match_the_public_layout_byte_for_byte() {
    let s = LowState::decode(&hand_written_state()).unwrap();
    assert_eq!(s.quaternion_wxyz, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(s.gyro, [0.0, 0.0, 0.5]);
    assert_eq!(s.accel, [0.0, 0.0, 9.75]);
    assert_eq!(s.imu_temperature, -25);
    let m = s.motors[5];
    assert_eq!(
        m,
        MotorState {
            mode: 0x0A,
            q: -2.0,
            dq: 2.5,
            ddq: 7,
            tau_est: -3.0,
            q_raw: -1.0,
            dq_raw: 1.0,
            ddq_raw: -1,
            temperature: 42,
        }
    );
    assert_eq!(s.motors[11].tau_est, 1.25);
    assert_eq!((s.bms.soc, s.bms.current, s.bms.cycle), (87, -1000, 300));
    assert_eq!(s.bms.cell_vol[9], 42);
    assert_eq!(s.foot_force, [100, 200, 300, -100]);
    assert_eq!(s.foot_force_est, [1, 2, 3, 4]);
    assert_eq!(s.tick, 0x1234_5678);
    // Our encoder writes the same bytes.
    assert_eq!(s.encode().to_vec(), hand_written_state());
}

#[test]
fn corrupted_or_wrong_packets_are_refused() {
    let cmd = expected_command();
    let good = cmd.encode();
    assert_eq!(LowCmd::decode(&good).unwrap(), cmd);
    for byte in [3usize, 100, 400, 607] {
        let mut bad = good;
        bad[byte] ^= 0x10;
        assert!(
            matches!(LowCmd::decode(&bad), Err(PacketError::Crc { .. })),
            "byte {byte}"
        );
    }
    // Bytes 608–609 (the reserved field's tail, a partial word before the CRC) are not covered,
    // as the CRC runs over whole words.
    let mut tail = good;
    tail[609] ^= 0x10;
    assert!(LowCmd::decode(&tail).is_ok());
    assert!(matches!(
        LowCmd::decode(&good[..600]),
        Err(PacketError::Length { .. })
    ));
    let mut head = good;
    head[2] = 0xEE;
    assert!(matches!(LowCmd::decode(&head), Err(PacketError::Header(_))));
    let mut nan = LowCmd::default();
    nan.motors[0].q = f32::NAN;
    assert!(matches!(
        LowCmd::decode(&nan.encode()),
        Err(PacketError::NotFinite(_))
    ));
    let mut state = hand_written_state();
    state[75 + 32 * 5 + 3] ^= 1;
    assert!(matches!(
        LowState::decode(&state),
        Err(PacketError::Crc { .. })
    ));
}

#[test]
fn leg_joints_map_to_the_sdk_motor_order() {
    // The SDK's motor order, by the URDF's joint names: FR, FL, RR, RL × hip, thigh, calf.
    let model = locoman_model::assets::locoman();
    let roles = locoman_model::layout::actuated_roles(&model);
    let motor_slot = |name: &str| {
        let k = model
            .actuated_joints()
            .position(|j| j.name == name)
            .unwrap();
        motor_slot(roles[k])
    };
    assert_eq!(motor_slot("1_FR_hip_joint"), Some(0));
    assert_eq!(motor_slot("2_FL_calf_joint"), Some(5));
    assert_eq!(motor_slot("3_RR_thigh_joint"), Some(7));
    assert_eq!(motor_slot("4_RL_calf_joint"), Some(11));
    assert_eq!(motor_slot("1_FR_joint_1"), None);
}

proptest! {
    #[test]
    fn states_round_trip(q in prop::collection::vec(-10.0f32..10.0, 20), quat in prop::array::uniform4(-1.0f32..1.0),
                         force in prop::array::uniform4(any::<i16>()), tau in -127.0f64..127.0, tick in any::<u32>()) {
        let mut s = LowState {
            quaternion_wxyz: quat,
            gyro: [0.1, -0.2, 0.3],
            accel: [0.0, 0.1, 9.8],
            rpy: [0.01, 0.02, 0.03],
            foot_force: force,
            tick,
            ..LowState::default()
        };
        for (m, &q) in s.motors.iter_mut().zip(&q) {
            // τ_est travels in 1/256 N·m.
            let tau_est = ((tau * 256.0).round() / 256.0) as f32;
            *m = MotorState { mode: MODE_SERVO, q, dq: -q, ddq: 3, tau_est, q_raw: q, dq_raw: q, ddq_raw: -3, temperature: -5 };
        }
        prop_assert_eq!(LowState::decode(&s.encode()).unwrap(), s);
    }

    #[test]
    fn commands_round_trip_to_the_wire_resolution(v in prop::collection::vec(-100.0f32..100.0, 100)) {
        let mut c = LowCmd::default();
        for (i, m) in c.motors.iter_mut().enumerate() {
            *m = MotorCmd { mode: (i as u8) % 3, q: v[i], dq: v[20 + i], tau: v[40 + i], kp: v[60 + i].abs() * 10.0, kd: v[80 + i].abs() };
        }
        let d = LowCmd::decode(&c.encode()).unwrap();
        for (a, b) in c.motors.iter().zip(&d.motors) {
            prop_assert_eq!((a.mode, a.q, a.dq), (b.mode, b.q, b.dq));
            prop_assert!((a.tau - b.tau).abs() <= 0.5 / 256.0 + 1e-6);
            prop_assert!((a.kp - b.kp).abs() <= 0.5 / 32.0 + 1e-4);
            prop_assert!((a.kd - b.kd).abs() <= 0.5 / 16.0 + 1e-6);
        }
        // Decoded values are exactly representable: a second trip changes nothing.
        prop_assert_eq!(LowCmd::decode(&d.encode()).unwrap(), d);
    }
}
