//! Our decoder (`locoman_log::read`) against the Foxglove SDK's encoder: random messages of
//! every per-tick type, encoded by the SDK, decode to themselves.

use foxglove::Encode;
use locoman_log::messages::{Base, BaseStates, Controller, Joints, Sensors};
use proptest::prelude::*;

fn encoded<T: Encode>(m: &T) -> Vec<u8> {
    let mut buf = Vec::new();
    m.encode(&mut buf).unwrap();
    buf
}

fn f32s<const N: usize>() -> impl Strategy<Value = [f32; N]> {
    prop::array::uniform(-1e3f32..1e3)
}

fn base() -> impl Strategy<Value = Base> {
    (
        any::<bool>(),
        f32s::<3>(),
        f32s::<4>(),
        f32s::<3>(),
        f32s::<3>(),
        f32s::<3>(),
    )
        .prop_map(
            |(valid, position, orientation, linear_velocity_b, angular_velocity_b, rpy)| Base {
                valid,
                position,
                orientation,
                linear_velocity_b,
                angular_velocity_b,
                rpy,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn controller_messages_round_trip(
        tick in any::<u64>(), time in -1e6f64..1e6, mode in "[a-z_ →]{0,30}",
        request in "[a-z_]{0,20}", refusal in ".{0,40}", v in f32s::<3>(), e in f32s::<2>(),
        feet in prop::array::uniform4(any::<bool>()), active in prop::array::uniform2(any::<bool>()),
        t in f32s::<3>(), compute in 0f32..1e4,
    ) {
        let m = Controller {
            tick, time, mission_time: time - 0.5, dt: 0.0025, mode, request,
            request_refusal: refusal.clone(), source: "controller".into(), refusal,
            estimator: "kalman".into(), velocity_command: v, jaw_command: [e[0], e[1]],
            compute_us: compute, torso_active: active[0], torso_target: t, torso_error: v,
            feet_in_contact: feet, gripper_active: active, right_gripper_target: t,
            left_gripper_target: v, right_gripper_error: v, left_gripper_error: t,
            gripper_error_mm: e, gripper_rotation_error: e,
        };
        prop_assert_eq!(Controller::decode(&encoded(&m)).unwrap(), m);
    }

    #[test]
    fn joint_messages_round_trip(
        values in prop::collection::vec(-1e3f32..1e3, 0..24), truth in any::<bool>(),
    ) {
        let n = values.len();
        let m = Joints {
            name: (0..n).map(|k| format!("joint_{k}")).collect(),
            position: values.clone(), velocity: values.clone(), effort: values.clone(),
            position_command: values.clone(), velocity_command: values.clone(),
            effort_command: values.clone(), kp: values.clone(), kd: values.clone(),
            true_position: if truth { values } else { Vec::new() },
        };
        prop_assert_eq!(Joints::decode(&encoded(&m)).unwrap(), m);
    }

    #[test]
    fn sensor_and_base_messages_round_trip(
        a in f32s::<4>(), b in f32s::<3>(), flags in prop::array::uniform5(any::<bool>()),
        estimate in base(), truth in base(),
    ) {
        let s = Sensors {
            orientation: a, angular_velocity_b: b, linear_acceleration_b: b, foot_force: a,
            jaw: [a[0], a[1]], has_truth: flags[0], true_foot_force: a, body_contact: flags[1],
            torso_contact: flags[2], leg_floor_contact: flags[3], other_body_contact: flags[4],
        };
        prop_assert_eq!(Sensors::decode(&encoded(&s)).unwrap(), s);
        let m = BaseStates { estimate, truth };
        prop_assert_eq!(BaseStates::decode(&encoded(&m)).unwrap(), m);
    }
}

#[test]
fn truncated_or_garbled_bytes_are_errors_not_panics() {
    let m = Joints {
        name: vec!["a".into()],
        position: vec![1.0, 2.0],
        ..Joints::default()
    };
    let bytes = encoded(&m);
    for cut in 1..bytes.len() {
        let _ = Joints::decode(&bytes[..cut]);
    }
    assert!(Controller::decode(&[0xff; 12]).is_err());
    assert!(BaseStates::decode(&[0x0a, 0x05, 0x01]).is_err());
}
