//! The command path: every refusal reason, legality per mode, the rate limit per client, the
//! e-stop latch, the operator's lease, the stand-up gate, the settings' bounds and the
//! watchdog's two stages, against a real commander.

use locoman_commander::Side;
use locoman_commander::{Commander, FsmState, Mode, TorsoOffset};
use locoman_teleop::{
    Client, CommandPath, OperatorCommand as C, Refused, Target, TeleopConfig, Watchdog,
};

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
            mode: Mode::Locomotion,
        },
        0.03,
        &mut c,
    )
    .unwrap();
    until_in(&mut c, &q, &v, Mode::Locomotion);
    let e = path
        .submit(
            &C::Request {
                mode: Mode::SingleGripper(Side::Right),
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
            mode: Mode::Locomotion,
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
            mode: Mode::Bimanual,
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

fn net(port: u16) -> Client {
    Client::Net(std::net::SocketAddr::from(([127, 0, 0, 1], port)))
}

#[test]
fn one_operator_holds_the_lease_and_anyone_may_only_estop() {
    let (mut c, mut path, _, _) = setup();
    let (operator, other) = (net(9000), net(9001));
    let jaws = C::Jaws { jaws: [0.1, 0.1] };
    // The first client to send anything takes the lease.
    path.submit_from(&C::Heartbeat, operator, 0.0, &mut c)
        .unwrap();
    assert_eq!(path.operator(0.0), Some(operator));
    let not_operator = Err(Refused::NotOperator { holder: operator });
    assert_eq!(path.submit_from(&jaws, other, 0.1, &mut c), not_operator);
    // Another client's heartbeats do not feed the watchdog.
    assert_eq!(
        path.submit_from(&C::Heartbeat, other, 0.2, &mut c),
        not_operator
    );
    // Anyone may e-stop; only the operator may reset it.
    path.submit_from(&C::Estop, other, 0.3, &mut c).unwrap();
    assert!(path.estopped());
    assert_eq!(
        path.submit_from(&C::ResetEstop, other, 0.4, &mut c),
        not_operator
    );
    assert!(path.estopped());
    path.submit_from(&C::ResetEstop, operator, 0.5, &mut c)
        .unwrap();
    assert!(!path.estopped());
    path.submit_from(&jaws, operator, 0.6, &mut c).unwrap();
    // The lease lapses after lease_s (2 s) of silence; then another client may take it.
    assert_eq!(path.operator(2.7), None);
    path.submit_from(&jaws, other, 2.7, &mut c).unwrap();
    assert_eq!(path.operator(2.7), Some(other));
    assert_eq!(
        path.submit_from(&jaws, operator, 2.8, &mut c),
        Err(Refused::NotOperator { holder: other })
    );
}

#[test]
fn a_configured_operator_is_the_only_one_and_its_lease_never_lapses() {
    let (mut c, _, _, _) = setup();
    let operator = net(9000);
    let Client::Net(addr) = operator else {
        unreachable!()
    };
    let mut path = CommandPath::new(TeleopConfig {
        operator: Some(addr),
        ..TeleopConfig::default()
    })
    .unwrap();
    let jaws = C::Jaws { jaws: [0.1, 0.1] };
    assert_eq!(
        path.submit_from(&jaws, net(9001), 0.0, &mut c),
        Err(Refused::NotOperator { holder: operator })
    );
    path.submit_from(&jaws, operator, 100.0, &mut c).unwrap();
    assert_eq!(path.operator(1e6), Some(operator));
}

#[test]
fn a_second_clients_flood_does_not_starve_the_operator() {
    let (mut c, mut path, _, _) = setup();
    let (operator, other) = (net(9000), net(9001));
    let jaws = C::Jaws { jaws: [0.1, 0.1] };
    path.submit_from(&C::Heartbeat, operator, 0.0, &mut c)
        .unwrap();
    // 200 operator commands in 1 s (its rate), among 10,000 of another client's.
    let mut refused = 0;
    for k in 0..10_000 {
        let t = k as f64 * 1e-4;
        let _ = path.submit_from(&jaws, other, t, &mut c);
        if k % 50 == 0 && path.submit_from(&jaws, operator, t, &mut c).is_err() {
            refused += 1;
        }
    }
    assert_eq!(refused, 0, "the operator's commands all pass");
    // And one client's own flood is limited per client (as `floods_are_rate_limited`).
    let refused = (0..200)
        .filter(|k| {
            path.submit_from(&jaws, operator, 2.0 + *k as f64 * 0.0005, &mut c)
                .is_err()
        })
        .count();
    assert!((150..=165).contains(&refused), "{refused}");
}

#[test]
fn while_standing_up_only_estop_and_heartbeat_pass() {
    let (mut c, mut path, _, _) = setup();
    path.set_ready(false);
    let walk = C::Request {
        mode: Mode::Locomotion,
    };
    assert_eq!(path.submit(&walk, 0.0, &mut c), Err(Refused::NotReady));
    path.submit(&C::Heartbeat, 0.1, &mut c).unwrap();
    path.submit(&C::Estop, 0.2, &mut c).unwrap();
    assert!(path.estopped());
    path.submit(&C::ResetEstop, 0.3, &mut c).unwrap();
    path.set_ready(true);
    path.submit(&walk, 0.4, &mut c).unwrap();
}

#[test]
fn settings_beyond_their_bounds_are_refused() {
    for bad in [
        TeleopConfig {
            hold_after_s: 1e9,
            settle_after_s: 1e9,
            ..TeleopConfig::default()
        },
        TeleopConfig {
            max_rate_hz: 1e12,
            ..TeleopConfig::default()
        },
        TeleopConfig {
            burst: 1e12,
            ..TeleopConfig::default()
        },
        TeleopConfig {
            lease_s: f64::INFINITY,
            ..TeleopConfig::default()
        },
    ] {
        let e = CommandPath::new(bad).unwrap_err();
        assert!(e.contains("must be a positive number up to"), "{e}");
    }
}
