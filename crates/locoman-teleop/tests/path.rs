//! The command path: every refusal reason, legality per mode, the rate limit, the e-stop latch
//! and the watchdog's two stages, against a real commander.

use locoman_commander::{Commander, FsmState, MissionMode, Mode, TorsoOffset};
use locoman_teleop::{CommandPath, OperatorCommand as C, Refused, Target, TeleopConfig, Watchdog};

fn setup() -> (Commander, CommandPath, Vec<f64>, Vec<f64>) {
    let model = locoman_model::assets::locoman();
    let q = locoman_model::assets::standing_configuration(&model, 0.28);
    let v = vec![0.0; model.nv];
    (
        Commander::new(&model),
        CommandPath::new(TeleopConfig::default()).unwrap(),
        q,
        v,
    )
}

/// Ticks the commander until it is in `mode` (at most 20 s of 2.5 ms ticks).
fn until_in(c: &mut Commander, q: &[f64], v: &[f64], mode: Mode) {
    for _ in 0..8000 {
        if c.state() == FsmState::In(mode) {
            return;
        }
        c.tick(q, v, 0.0025);
    }
    panic!("never reached {mode:?}: {:?}", c.state());
}

#[test]
fn bad_values_are_refused_with_a_reason_and_change_nothing() {
    let (mut c, mut path, _, _) = setup();
    let nan = C::Torso {
        offset: TorsoOffset {
            x: f64::NAN,
            ..TorsoOffset::default()
        },
    };
    assert!(matches!(
        path.submit(&nan, 0.0, &mut c),
        Err(Refused::NotFinite { .. })
    ));
    let far = C::Torso {
        offset: TorsoOffset {
            z: 0.2,
            ..TorsoOffset::default()
        },
    };
    let e = path.submit(&far, 0.01, &mut c).unwrap_err();
    assert!(e.to_string().contains("torso.z"), "{e}");
    assert_eq!(c.torso_offset(), TorsoOffset::default());
    let jaws = C::Jaws { jaws: [0.1, 0.9] };
    assert!(matches!(
        path.submit(&jaws, 0.02, &mut c),
        Err(Refused::OutOfRange {
            field: "jaws.left",
            ..
        })
    ));
    let height = C::Height { height: 0.05 };
    assert!(path.submit(&height, 0.03, &mut c).is_err());
    assert_eq!(path.counts, (0, 4));
}

#[test]
fn commands_must_mean_something_in_the_current_mode() {
    let (mut c, mut path, q, v) = setup();
    let walk = C::Velocity {
        vx: 0.1,
        vy: 0.0,
        yaw_rate: 0.0,
    };
    let e = path.submit(&walk, 0.0, &mut c).unwrap_err();
    assert!(
        matches!(
            e,
            Refused::NotInMode {
                command: "velocity",
                ..
            }
        ),
        "{e}"
    );
    let reach = C::Manipulation {
        offset: TorsoOffset::default(),
    };
    assert!(path.submit(&reach, 0.01, &mut c).is_err());
    // A nudge of the torso is taken in stance.
    let nudge = C::Nudge {
        target: Target::Torso,
        delta: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    path.submit(&nudge, 0.02, &mut c).unwrap();
    assert!((c.torso_offset().x - 0.01).abs() < 1e-12);
    // Mode requests go through the FSM: locomotion → single gripper is not allowed directly.
    path.submit(
        &C::Request {
            mode: MissionMode::Locomotion,
        },
        0.03,
        &mut c,
    )
    .unwrap();
    until_in(&mut c, &q, &v, Mode::Locomotion);
    let e = path
        .submit(
            &C::Request {
                mode: MissionMode::SingleGripperRight,
            },
            0.04,
            &mut c,
        )
        .unwrap_err();
    assert!(matches!(e, Refused::Fsm(_)), "{e}");
    // In locomotion the velocity is taken, and a torso nudge changes the velocity.
    path.submit(&walk, 0.05, &mut c).unwrap();
    assert_eq!(c.velocity().vx, 0.1);
    path.submit(&nudge, 0.06, &mut c).unwrap();
    assert!((c.velocity().vx - 0.11).abs() < 1e-12);
    assert!(path
        .submit(
            &C::Torso {
                offset: TorsoOffset::default()
            },
            0.07,
            &mut c
        )
        .is_err());
}

#[test]
fn floods_are_rate_limited() {
    let (mut c, mut path, _, _) = setup();
    let hb = C::Jaws { jaws: [0.1, 0.1] };
    let mut refused = 0;
    // 200 commands within 0.1 s: the burst (20) plus 200 Hz × 0.1 s pass, the rest are refused.
    for k in 0..200 {
        if let Err(e) = path.submit(&hb, k as f64 * 0.0005, &mut c) {
            assert!(matches!(e, Refused::RateLimited { .. }));
            refused += 1;
        }
    }
    assert!((150..=165).contains(&refused), "{refused}");
    // After a pause the path takes commands again.
    path.submit(&hb, 1.0, &mut c).unwrap();
}

#[test]
fn the_estop_latches_until_reset() {
    let (mut c, mut path, _, _) = setup();
    path.submit(&C::Estop, 0.0, &mut c).unwrap();
    assert!(path.estopped());
    let nudge = C::Nudge {
        target: Target::Torso,
        delta: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    assert_eq!(path.submit(&nudge, 0.1, &mut c), Err(Refused::Estopped));
    path.submit(&C::Heartbeat, 0.2, &mut c).unwrap();
    assert!(path.estopped(), "a heartbeat does not clear the e-stop");
    path.submit(&C::ResetEstop, 0.3, &mut c).unwrap();
    path.submit(&nudge, 0.4, &mut c).unwrap();
}

#[test]
fn the_watchdog_holds_after_100_ms_and_settles_to_stance_after_500_ms() {
    let (mut c, mut path, q, v) = setup();
    // No operator yet: the watchdog does nothing.
    path.tick(5.0, &mut c);
    assert_eq!(path.watchdog(), Watchdog::Fresh);
    path.submit(
        &C::Request {
            mode: MissionMode::Locomotion,
        },
        0.0,
        &mut c,
    )
    .unwrap();
    until_in(&mut c, &q, &v, Mode::Locomotion);
    let walk = C::Velocity {
        vx: 0.2,
        vy: 0.0,
        yaw_rate: 0.3,
    };
    path.submit(&walk, 1.0, &mut c).unwrap();
    path.tick(1.05, &mut c);
    assert_eq!(path.watchdog(), Watchdog::Fresh);
    assert_eq!(c.velocity().vx, 0.2);
    path.tick(1.11, &mut c);
    assert_eq!(path.watchdog(), Watchdog::Holding);
    assert_eq!(c.velocity().vx, 0.0, "held: no velocity");
    assert_eq!(
        c.state(),
        FsmState::In(Mode::Locomotion),
        "still trotting in place"
    );
    path.tick(1.51, &mut c);
    assert_eq!(path.watchdog(), Watchdog::Settling);
    assert!(matches!(
        c.state(),
        FsmState::Switching {
            to: Mode::Stance,
            ..
        }
    ));
    // A fresh command re-arms it.
    path.submit(&C::Heartbeat, 1.6, &mut c).unwrap();
    assert_eq!(path.watchdog(), Watchdog::Fresh);
}

#[test]
fn bad_settings_are_refused() {
    let bad = TeleopConfig {
        hold_after_s: 0.5,
        settle_after_s: 0.1,
        ..TeleopConfig::default()
    };
    assert!(CommandPath::new(bad).is_err());
    let nan = TeleopConfig {
        max_rate_hz: f64::NAN,
        ..TeleopConfig::default()
    };
    assert!(CommandPath::new(nan).is_err());
}

/// Ticks the commander through the stand-up: standing angles while it runs, then the seated
/// trunk (pitched 1.75 rad, rear legs at the hold) so that it finds the seat.
fn until_seated(c: &mut Commander, q: &[f64], v: &[f64]) {
    let mut seated = q.to_vec();
    let half = -1.75f64 / 2.0;
    seated[3..7].copy_from_slice(&[0.0, half.sin(), 0.0, half.cos()]);
    for _ in 0..8000 {
        if c.state() == FsmState::In(Mode::Bimanual) {
            return;
        }
        c.tick(&seated, v, 0.0025);
    }
    panic!("never seated: {:?}", c.state());
}

#[test]
fn bimanual_offsets_are_taken_only_in_bimanual_mode_and_move_each_gripper() {
    let (mut c, mut path, q, v) = setup();
    let right = TorsoOffset {
        z: 0.05,
        ..TorsoOffset::default()
    };
    let left = TorsoOffset {
        roll: 0.2,
        ..TorsoOffset::default()
    };
    let both = C::Bimanual { right, left };
    let e = path.submit(&both, 0.0, &mut c).unwrap_err();
    assert!(
        matches!(
            e,
            Refused::NotInMode {
                command: "bimanual",
                ..
            }
        ),
        "{e}"
    );
    path.submit(
        &C::Request {
            mode: MissionMode::Bimanual,
        },
        0.01,
        &mut c,
    )
    .unwrap();
    until_seated(&mut c, &q, &v);
    path.submit(&both, 0.02, &mut c).unwrap();
    assert_eq!(c.bimanual_offsets(), [right, left]);
    // An end-effector increment moves both grippers alike.
    let nudge = C::Nudge {
        target: Target::EndEffector,
        delta: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    path.submit(&nudge, 0.03, &mut c).unwrap();
    let [r, l] = c.bimanual_offsets();
    assert!((r.x - 0.01).abs() < 1e-12 && (l.x - 0.01).abs() < 1e-12);
    assert_eq!((r.z, l.roll), (0.05, 0.2));
    // Out of range is refused and names the field.
    let far = C::Bimanual {
        right,
        left: TorsoOffset {
            y: 0.5,
            ..TorsoOffset::default()
        },
    };
    let e = path.submit(&far, 0.04, &mut c).unwrap_err();
    assert!(e.to_string().contains(".y"), "{e}");
    // Torso offsets mean nothing while seated.
    let torso = C::Torso {
        offset: TorsoOffset::default(),
    };
    assert!(path.submit(&torso, 0.05, &mut c).is_err());
}
