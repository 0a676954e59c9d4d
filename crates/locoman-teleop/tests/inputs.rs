//! The input mappings, as pure functions: keyboard keys, gamepad readings (dead zone,
//! calibration, press edges), and human-motion frames from a synthetic recorded stream.

use locoman_commander::{FsmState, Mode, Side, TorsoOffset};
use locoman_teleop::gamepad::{six_d, Calibration, PadButtons, PadMapper, PadState};
use locoman_teleop::human::{CurrentTargets, HumanFrame, HumanMapper, HumanMapping, TrackedPose};
use locoman_teleop::keyboard::{key_action, KeyAction, KeySteps};
use locoman_teleop::{OperatorCommand as C, Target};

const STANCE: FsmState = FsmState::In(Mode::Stance);
const TROT: FsmState = FsmState::In(Mode::Locomotion);
const RIGHT_GRIPPER: FsmState = FsmState::In(Mode::SingleGripper(Side::Right));

#[test]
fn keys_map_to_the_reference_layout() {
    let s = KeySteps::default();
    let k = |key, state, target| key_action(key, false, state, target, &s);
    assert_eq!(
        k('3', STANCE, Target::Torso),
        KeyAction::Command(C::Request {
            mode: Mode::SingleGripper(Side::Right)
        })
    );
    assert_eq!(
        k('0', TROT, Target::Torso),
        KeyAction::Command(C::Request { mode: Mode::Stance })
    );
    assert_eq!(
        k('4', STANCE, Target::Torso),
        KeyAction::Command(C::Request {
            mode: Mode::Bimanual
        })
    );
    // Pose keys: e = +x by the linear step in stance …
    assert_eq!(
        k('e', STANCE, Target::Torso),
        KeyAction::Command(C::Nudge {
            target: Target::Torso,
            delta: [s.linear, 0.0, 0.0, 0.0, 0.0, 0.0]
        })
    );
    // … but + forward speed while trotting, and h = −yaw rate.
    assert_eq!(
        k('e', TROT, Target::Torso),
        KeyAction::Command(C::Nudge {
            target: Target::Torso,
            delta: [s.speed, 0.0, 0.0, 0.0, 0.0, 0.0]
        })
    );
    assert_eq!(
        k('h', TROT, Target::Torso),
        KeyAction::Command(C::Nudge {
            target: Target::Torso,
            delta: [0.0, 0.0, 0.0, 0.0, 0.0, -s.yaw_rate]
        })
    );
    // Angular keys move the end effector by the angular step.
    assert_eq!(
        k('i', RIGHT_GRIPPER, Target::EndEffector),
        KeyAction::Command(C::Nudge {
            target: Target::EndEffector,
            delta: [0.0, 0.0, 0.0, 0.0, s.angular, 0.0]
        })
    );
    // Jaw keys open the manipulated gripper only.
    assert_eq!(
        k('v', RIGHT_GRIPPER, Target::Torso),
        KeyAction::Command(C::NudgeJaws {
            delta: [s.jaw, 0.0]
        })
    );
    assert_eq!(k(' ', TROT, Target::Torso), KeyAction::Command(C::Estop));
    assert_eq!(k('\n', STANCE, Target::Torso), KeyAction::ToggleTarget);
    assert_eq!(
        key_action('c', true, STANCE, Target::Torso, &s),
        KeyAction::Quit
    );
    assert_eq!(k('z', STANCE, Target::Torso), KeyAction::None);
}

fn pad(sticks: [f64; 4], triggers: [f64; 2], buttons: PadButtons) -> PadState {
    PadState {
        sticks,
        triggers,
        buttons,
    }
}

#[test]
fn pad_axes_follow_the_reference_with_a_dead_zone() {
    let b = PadButtons {
        r1: true,
        ..PadButtons::default()
    };
    let d = six_d(&pad([0.05, 0.5, -0.3, 0.08], [0.0, 1.0], b));
    // x = left up, y = −left right (0.05 is in the dead zone), z = (R2 − L2)/2, roll = R1 − L1,
    // pitch = −right up (dead zone), yaw = −right right.
    assert_eq!(d, [0.5, 0.0, 0.5, 1.0, 0.0, 0.3]);
}

#[test]
fn pad_buttons_act_on_presses_and_the_sticks_command_velocity_while_trotting() {
    let mut m = PadMapper::default();
    let y = PadButtons {
        y: true,
        ..PadButtons::default()
    };
    let cmds = m.commands(&pad([0.0; 4], [0.0; 2], y), 0.033, STANCE);
    assert_eq!(
        cmds,
        vec![C::Request {
            mode: Mode::Locomotion
        }]
    );
    // Held, not pressed again: no second request.
    assert!(m
        .commands(&pad([0.0; 4], [0.0; 2], y), 0.033, STANCE)
        .is_empty());
    // Trotting: full left stick up is the speed limit forward; released is a stop.
    let cmds = m.commands(
        &pad([0.0, 1.0, 0.0, 0.0], [0.0; 2], PadButtons::default()),
        0.033,
        TROT,
    );
    let max = locoman_commander::mission::MAX_SPEED;
    assert_eq!(
        cmds,
        vec![C::Velocity {
            vx: max.0,
            vy: 0.0,
            yaw_rate: 0.0
        }]
    );
    let cmds = m.commands(&pad([0.0; 4], [0.0; 2], PadButtons::default()), 0.033, TROT);
    assert_eq!(
        cmds,
        vec![C::Velocity {
            vx: 0.0,
            vy: 0.0,
            yaw_rate: 0.0
        }]
    );
    // Start is the e-stop, alone.
    let start = PadButtons {
        start: true,
        a: true,
        ..PadButtons::default()
    };
    assert_eq!(
        m.commands(&pad([0.0; 4], [0.0; 2], start), 0.033, TROT),
        vec![C::Estop]
    );
    // In single-gripper mode the centre button sends the sticks to the gripper, as increments.
    let centre = PadButtons {
        centre: true,
        ..PadButtons::default()
    };
    m.commands(&pad([0.0; 4], [0.0; 2], centre), 0.033, RIGHT_GRIPPER);
    assert_eq!(m.target, Target::EndEffector);
    let cmds = m.commands(
        &pad([0.0, 1.0, 0.0, 0.0], [0.0; 2], PadButtons::default()),
        0.1,
        RIGHT_GRIPPER,
    );
    match &cmds[..] {
        [C::Nudge {
            target: Target::EndEffector,
            delta,
        }] => assert!((delta[0] - m.rates.linear * 0.1).abs() < 1e-12),
        other => panic!("{other:?}"),
    }
}

#[test]
fn calibration_removes_rest_offsets_and_refuses_a_held_stick() {
    let rest: Vec<PadState> = (0..30)
        .map(|k| {
            pad(
                [0.08, -0.06 + 0.001 * k as f64, 0.0, 0.02],
                [0.05, 0.0],
                PadButtons::default(),
            )
        })
        .collect();
    let c = Calibration::from_rest(&rest).unwrap();
    let at_rest = c.apply(&rest[15]);
    assert!(at_rest.sticks.iter().all(|v| v.abs() < 0.02), "{at_rest:?}");
    // Full deflection still reaches ±1.
    let full = c.apply(&pad(
        [1.0, -1.0, 0.0, 0.0],
        [1.0, 0.0],
        PadButtons::default(),
    ));
    assert!((full.sticks[0] - 1.0).abs() < 1e-9 && (full.sticks[1] + 1.0).abs() < 1e-9);
    assert!((full.triggers[0] - 1.0).abs() < 1e-9);
    let held = vec![pad([0.9, 0.0, 0.0, 0.0], [0.0; 2], PadButtons::default())];
    assert!(Calibration::from_rest(&held).is_none());
    assert!(Calibration::from_rest(&[]).is_none());
}

/// A rotation about z by `a` as a quaternion x y z w.
fn yaw(a: f64) -> [f64; 4] {
    [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()]
}

/// About x.
fn roll(a: f64) -> [f64; 4] {
    [(a / 2.0).sin(), 0.0, 0.0, (a / 2.0).cos()]
}

#[test]
fn a_recorded_human_motion_stream_drives_the_torso_gripper_and_jaw() {
    let mut m = HumanMapper::new(HumanMapping::default());
    let current = CurrentTargets {
        jaws: [0.02, 0.02],
        ..CurrentTargets::default()
    };
    let pose = |p: [f64; 3], q: [f64; 4]| Some(TrackedPose { p, q });
    // A synthetic recording at 100 Hz: the operator leans 4 cm forward, moves the right palm
    // 3 cm up and turns it 0.2 rad about z, and opens the thumb from the palm by 1.0 rad; the
    // clutch is held from frame 10 to 90.
    let frame = |k: usize| {
        let f = (k.saturating_sub(10) as f64 / 80.0).min(1.0);
        HumanFrame {
            clutch: (10..90).contains(&k),
            torso: pose([0.04 * f, 0.0, 1.2], [0.0, 0.0, 0.0, 1.0]),
            right_palm: pose([0.3, -0.2, 1.0 + 0.03 * f], yaw(0.2 * f)),
            right_thumb: pose([0.3, -0.22, 1.0 + 0.03 * f], {
                // The thumb turns with the palm, and away from it about x.
                let a = yaw(0.2 * f);
                let b = roll(0.2 + 0.8 * f);
                // q = a ⊗ b
                [
                    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
                    a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
                    a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
                    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
                ]
            }),
            ..HumanFrame::default()
        }
    };
    let mut last = Vec::new();
    for k in 0..100 {
        let out = m.commands(&frame(k), RIGHT_GRIPPER, &current).unwrap();
        if !(10..90).contains(&k) {
            assert!(out.is_empty(), "clutch released at frame {k}: {out:?}");
            assert!(!m.engaged());
        } else {
            last = out;
        }
    }
    // At the last engaged frame (f = 79/80): torso 0.5 × 4 cm forward, gripper 3 cm up and
    // 0.2 rad of yaw, jaw fully open (1.0 rad between palm and thumb).
    let f = 79.0 / 80.0;
    let mut seen = 0;
    for c in &last {
        match c {
            C::Torso { offset } => {
                assert!((offset.x - 0.5 * 0.04 * f).abs() < 1e-9, "{offset:?}");
                seen += 1;
            }
            C::Manipulation { offset } => {
                assert!((offset.z - 0.03 * f).abs() < 1e-9, "{offset:?}");
                assert!((offset.yaw - 0.2 * f).abs() < 1e-9, "{offset:?}");
                seen += 1;
            }
            C::Jaws { jaws } => {
                let expected = ((0.2 + 0.8 * f) - 0.2) / 0.8 * 0.7;
                assert!((jaws[0] - expected).abs() < 1e-6, "{jaws:?}");
                assert_eq!(jaws[1], 0.02, "the untracked left jaw keeps its target");
                seen += 1;
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(seen, 3);
    // Re-engaging latches afresh: the first frame moves nothing.
    let out = m.commands(&frame(50), RIGHT_GRIPPER, &current).unwrap();
    for c in out {
        if let C::Torso { offset } = c {
            assert_eq!(offset, TorsoOffset::default());
        }
    }
}

#[test]
fn malformed_tracked_poses_are_refused() {
    let mut m = HumanMapper::default();
    let bad = HumanFrame {
        clutch: true,
        torso: Some(TrackedPose {
            p: [0.0, f64::NAN, 0.0],
            q: [0.0, 0.0, 0.0, 1.0],
        }),
        ..HumanFrame::default()
    };
    assert!(m
        .commands(&bad, STANCE, &CurrentTargets::default())
        .is_err());
    let not_unit = HumanFrame {
        clutch: true,
        torso: Some(TrackedPose {
            p: [0.0; 3],
            q: [0.0, 0.0, 0.0, 2.0],
        }),
        ..HumanFrame::default()
    };
    assert!(m
        .commands(&not_unit, STANCE, &CurrentTargets::default())
        .unwrap_err()
        .contains("norm"));
}

#[test]
fn seated_in_bimanual_mode_each_palm_moves_its_own_gripper() {
    let mut m = HumanMapper::new(HumanMapping::default());
    let current = CurrentTargets {
        jaws: [0.02, 0.02],
        ..CurrentTargets::default()
    };
    let bimanual = FsmState::In(Mode::Bimanual);
    let pose = |p: [f64; 3], q: [f64; 4]| Some(TrackedPose { p, q });
    // The right palm rises 4 cm, the left turns 0.3 rad about x; the torso is ignored.
    let frame = |f: f64| HumanFrame {
        clutch: true,
        torso: pose([0.1 * f, 0.0, 1.2], [0.0, 0.0, 0.0, 1.0]),
        right_palm: pose([0.3, -0.2, 1.0 + 0.04 * f], [0.0, 0.0, 0.0, 1.0]),
        left_palm: pose([0.3, 0.2, 1.0], roll(0.3 * f)),
        ..HumanFrame::default()
    };
    assert_eq!(
        m.commands(&frame(0.0), bimanual, &current).unwrap(),
        vec![C::Bimanual {
            right: TorsoOffset::default(),
            left: TorsoOffset::default()
        }]
    );
    let out = m.commands(&frame(1.0), bimanual, &current).unwrap();
    let [C::Bimanual { right, left }] = out.as_slice() else {
        panic!("{out:?}")
    };
    assert!(
        (right.z - 0.04).abs() < 1e-9 && right.roll.abs() < 1e-9,
        "{right:?}"
    );
    assert!(
        (left.roll - 0.3).abs() < 1e-9 && left.z.abs() < 1e-9,
        "{left:?}"
    );
}
