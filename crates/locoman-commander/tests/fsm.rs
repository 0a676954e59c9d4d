//! The mode FSM: the transition table (everything through stance), refusals with reasons, no
//! queueing mid-transition.

use locoman_commander::{Fsm, FsmState, Mode, Refusal, Side};

#[test]
fn every_mode_is_entered_from_stance_and_left_back_to_it() {
    for mode in Mode::ALL.into_iter().skip(1) {
        let mut fsm = Fsm::new();
        fsm.request(mode).unwrap();
        assert_eq!(
            fsm.state(),
            FsmState::Switching {
                from: Mode::Stance,
                to: mode
            }
        );
        assert_eq!(fsm.finish_transition(), mode);
        fsm.request(Mode::Stance).unwrap();
        assert_eq!(fsm.finish_transition(), Mode::Stance);
    }
}

#[test]
fn the_table_only_allows_changes_through_stance() {
    for from in Mode::ALL {
        for to in Mode::ALL {
            let expected = from != to && (from == Mode::Stance || to == Mode::Stance);
            assert_eq!(Fsm::allowed(from, to), expected, "{from:?} → {to:?}");
        }
    }
    let mut fsm = Fsm::new();
    fsm.request(Mode::Locomotion).unwrap();
    fsm.finish_transition();
    let refusal = fsm.request(Mode::Bimanual).unwrap_err();
    assert_eq!(
        refusal,
        Refusal::NotAllowed {
            from: Mode::Locomotion,
            to: Mode::Bimanual
        }
    );
    assert!(refusal.to_string().contains("passes through Stance"));
    assert_eq!(
        fsm.state(),
        FsmState::In(Mode::Locomotion),
        "the mode is kept"
    );
    assert_eq!(
        fsm.request(Mode::Locomotion),
        Err(Refusal::AlreadyThere(Mode::Locomotion))
    );
}

#[test]
fn requests_mid_transition_are_refused_not_queued() {
    let mut fsm = Fsm::new();
    fsm.request(Mode::SingleGripper(Side::Left)).unwrap();
    let r = fsm.request(Mode::Stance).unwrap_err();
    assert!(matches!(r, Refusal::InTransition { .. }) && r.to_string().contains("not queued"));
    assert_eq!(
        fsm.finish_transition(),
        Mode::SingleGripper(Side::Left),
        "the first request wins, the second is gone"
    );
}

#[test]
fn single_arm_modes_are_refused_on_a_robot_without_grippers() {
    use locoman_commander::{Commander, FsmState, Mode, Refusal};
    let mut c = Commander::new(&locoman_model::assets::go1());
    let e = c.request(Mode::SingleGripper(Side::Left)).unwrap_err();
    assert!(matches!(e, Refusal::Unavailable { .. }), "{e}");
    assert_eq!(c.state(), FsmState::In(Mode::Stance), "kept its mode");
    let e = c.request(Mode::Bimanual).unwrap_err();
    assert!(
        matches!(
            e,
            Refusal::Unavailable {
                mode: Mode::Bimanual,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(c.state(), FsmState::In(Mode::Stance), "kept its mode");
    let mut c = Commander::new(&locoman_model::assets::locoman());
    c.request(Mode::SingleFoot(Side::Right)).unwrap();
    assert!(matches!(
        c.request(Mode::SingleFoot(Side::Right)),
        Err(Refusal::InTransition { .. })
    ));
}

#[test]
fn commands_take_absolute_targets_and_deltas_clamp_them_and_refuse_nan() {
    use locoman_commander::mission::{MAX_SPEED, MAX_TORSO_OFFSET};
    use locoman_commander::{CommandError, Commander, TorsoOffset, VelocityCommand};
    let mut c = Commander::new(&locoman_model::assets::locoman());
    c.set_velocity(VelocityCommand {
        vx: 0.1,
        vy: 0.0,
        yaw_rate: 0.0,
    })
    .unwrap();
    for _ in 0..100 {
        c.nudge_velocity(VelocityCommand {
            vx: 0.02,
            vy: -0.01,
            yaw_rate: 0.1,
        })
        .unwrap();
    }
    let v = c.velocity();
    assert_eq!(
        (v.vx, v.vy, v.yaw_rate),
        (MAX_SPEED.0, -MAX_SPEED.1, MAX_SPEED.2)
    );
    let e = c
        .set_velocity(VelocityCommand {
            vx: f64::NAN,
            vy: 0.0,
            yaw_rate: 0.0,
        })
        .unwrap_err();
    assert!(
        matches!(e, CommandError::NotFinite { field: "vx", .. }),
        "{e}"
    );
    assert_eq!(c.velocity(), v, "a refused command changes nothing");
    c.nudge_torso_offset(TorsoOffset {
        z: -0.01,
        ..TorsoOffset::default()
    })
    .unwrap();
    c.nudge_torso_offset(TorsoOffset {
        z: -0.01,
        pitch: 1.0,
        ..TorsoOffset::default()
    })
    .unwrap();
    let o = c.torso_offset();
    assert!(
        (o.z + 0.02).abs() < 1e-15 && o.pitch == MAX_TORSO_OFFSET.1,
        "{o:?}"
    );
    assert!(c
        .nudge_torso_offset(TorsoOffset {
            yaw: f64::INFINITY,
            ..TorsoOffset::default()
        })
        .is_err());
    assert_eq!(c.torso_offset(), o);
    assert!(c.set_locomotion_height(Some(f64::NAN)).is_err());
    c.nudge_manipulation_offset(TorsoOffset {
        x: 0.5,
        ..TorsoOffset::default()
    })
    .unwrap();
    assert_eq!(
        c.manipulation_offset().x,
        locoman_commander::commander::MAX_MANIPULATION_OFFSET.0
    );
}

#[test]
fn jaw_targets_are_clamped_to_their_range_and_nan_is_refused() {
    use locoman_commander::mission::{JAW_RANGE, JAW_RESET};
    let model = locoman_model::assets::locoman();
    let mut c = locoman_commander::Commander::new(&model);
    assert_eq!(c.jaws(), [JAW_RESET; 2]);
    c.set_jaws([0.5, 9.0]).unwrap();
    assert_eq!(c.jaws(), [0.5, JAW_RANGE.1]);
    assert!(c.set_jaws([f64::NAN, 0.1]).is_err());
    assert_eq!(
        c.jaws(),
        [0.5, JAW_RANGE.1],
        "a refused command changes nothing"
    );
    let bad = locoman_commander::Mission::from_toml("[[step]]\nat = 1.0\njaws = [0.1, 2.0]\n");
    assert!(bad.unwrap_err().to_string().contains("jaws"));
    let ok = locoman_commander::Mission::from_toml("[[step]]\nat = 1.0\njaws = [0.7, 0.0]\n");
    assert_eq!(ok.unwrap().steps[0].jaws, Some([0.7, 0.0]));
}

#[test]
fn loco_manipulation_takes_the_commanded_height() {
    use locoman_commander::{Commander, FsmState, Mode};
    let model = locoman_model::assets::locoman();
    let q = locoman_model::assets::standing_configuration(&model, 0.28);
    let v = vec![0.0; model.nv];
    let mut c = Commander::new(&model);
    c.set_locomotion_height(Some(0.2)).unwrap();
    c.request(Mode::LocoManipulation).unwrap();
    let dt = 0.0025;
    let mut last = None;
    for _ in 0..2000 {
        let cmd = c
            .tick(&q, &v, dt)
            .whole_body()
            .cloned()
            .expect("whole-body control");
        if c.state() == FsmState::In(Mode::LocoManipulation) {
            last = Some(cmd);
        }
    }
    // Trotting 3 s after the 1.7 s entry: the torso target has come down at 0.05 m/s.
    let cmd = last.expect("in loco-manipulation");
    assert!(
        (cmd.torso_position.position.z - 0.2).abs() < 1e-6,
        "{}",
        cmd.torso_position.position.z
    );
}

/// One vocabulary: every mode's name parses back to it, in missions and the teleop protocol as
/// in logs; an unknown name is an error that lists the modes.
#[test]
fn mode_names_parse_back_and_unknown_ones_are_refused() {
    use locoman_commander::Mode;
    for m in Mode::ALL {
        assert_eq!(m.to_string().parse::<Mode>(), Ok(m));
    }
    let e = "moonwalk".parse::<Mode>().unwrap_err();
    assert!(
        e.to_string().contains("moonwalk") && e.to_string().contains("single_gripper_left"),
        "{e}"
    );
    let mission = locoman_commander::Mission::from_toml(
        "[[step]]\nat = 1.0\nrequest = \"single_foot_left\"\n",
    )
    .unwrap();
    assert_eq!(
        mission.steps[0].request,
        Some(Mode::SingleFoot(locoman_commander::Side::Left))
    );
    assert!(
        locoman_commander::Mission::from_toml("[[step]]\nat = 1.0\nrequest = \"fly\"\n")
            .unwrap_err()
            .to_string()
            .contains("fly")
    );
}
