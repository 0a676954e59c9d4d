//! The Go1 packet codec: lengths and offsets of the layout table, round trips, and that the
//! CRC catches corruption. The CRC is checked against an independent formulation (polynomial
//! division in 64-bit arithmetic).

use locoman_real::go1::codec::{
    crc32_words, LowCmd, LowState, MotorCmd, MotorState, PacketError, MODE_SERVO,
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
    let s = LowState {
        motors: vec![MotorState::default(); 20],
        ..LowState::default()
    }
    .encode();
    assert_eq!(s.len(), STATE_LENGTH);
    assert_eq!(s.len(), 807);
    // The first motor's q sits at byte 23 of the command (22-byte header, then the mode byte).
    let mut cmd = LowCmd::default();
    cmd.motors[0].q = 1.5;
    cmd.motors[1].kd = 2.0;
    let bytes = cmd.encode();
    assert_eq!(f32::from_le_bytes(bytes[23..27].try_into().unwrap()), 1.5);
    assert_eq!(
        f32::from_le_bytes(bytes[22 + 27 + 17..22 + 27 + 21].try_into().unwrap()),
        2.0
    );
}

#[test]
fn corrupted_or_wrong_packets_are_refused() {
    let mut cmd = LowCmd::default();
    cmd.motors[2] = MotorCmd {
        mode: MODE_SERVO,
        q: -1.8,
        dq: 0.0,
        tau: 1.0,
        kp: 60.0,
        kd: 2.0,
    };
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
}

#[test]
fn leg_joints_map_to_the_sdk_motor_order() {
    assert_eq!(motor_slot("1_FR_hip_joint"), Some(0));
    assert_eq!(motor_slot("2_FL_calf_joint"), Some(5));
    assert_eq!(motor_slot("3_RR_thigh_joint"), Some(7));
    assert_eq!(motor_slot("4_RL_calf_joint"), Some(11));
    assert_eq!(motor_slot("1_FR_joint_1"), None);
}

proptest! {
    #[test]
    fn states_round_trip(q in prop::collection::vec(-10.0f32..10.0, 20), quat in prop::array::uniform4(-1.0f32..1.0),
                         force in prop::array::uniform4(any::<i16>()), tick in any::<u32>()) {
        let s = LowState {
            quaternion_wxyz: quat,
            gyro: [0.1, -0.2, 0.3],
            accel: [0.0, 0.1, 9.8],
            rpy: [0.01, 0.02, 0.03],
            motors: q.iter().map(|&q| MotorState { mode: MODE_SERVO, q, dq: -q, ddq: 0.0, tau_est: q / 2.0, temperature: -5 }).collect(),
            foot_force: force,
            tick,
        };
        prop_assert_eq!(LowState::decode(&s.encode()).unwrap(), s);
    }

    #[test]
    fn commands_round_trip(v in prop::collection::vec(-100.0f32..100.0, 100)) {
        let mut c = LowCmd::default();
        for (i, m) in c.motors.iter_mut().enumerate() {
            *m = MotorCmd { mode: (i as u8) % 3, q: v[i], dq: v[20 + i], tau: v[40 + i], kp: v[60 + i], kd: v[80 + i] };
        }
        prop_assert_eq!(LowCmd::decode(&c.encode()).unwrap(), c);
    }
}
