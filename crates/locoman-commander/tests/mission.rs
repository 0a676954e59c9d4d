//! Mission files: the built-in tour parses; bad files are errors naming the step or line.

use locoman_commander::Side;
use locoman_commander::{Mission, MissionError, Mode};

#[test]
fn the_tour_parses() {
    let m = Mission::from_toml(include_str!("../../../assets/missions/tour.toml")).unwrap();
    assert!(m.steps.iter().any(|s| s.request == Some(Mode::Locomotion)));
    assert!(m
        .steps
        .iter()
        .any(|s| s.request == Some(Mode::SingleGripper(Side::Right))));
    assert!(m.steps.iter().any(|s| s.manipulation.is_some()));
    assert!(m.steps.windows(2).all(|w| w[0].at <= w[1].at));
}

#[test]
fn bad_missions_name_the_step_or_line() {
    let e = Mission::from_toml("[[step]]\nat = 1.0\nrequest = \"moonwalk\"\n").unwrap_err();
    assert!(
        matches!(&e, MissionError::Parse(m) if m.contains("moonwalk") && m.contains("line 3")),
        "{e}"
    );
    let e = Mission::from_toml("[[step]]\nat = 1.0\nvelocity = { vx = 3.0 }\n").unwrap_err();
    assert!(
        matches!(&e, MissionError::Step { step: 1, .. }) && e.to_string().contains("velocity.vx"),
        "{e}"
    );
    let e = Mission::from_toml(
        "[[step]]\nat = 2.0\nrequest = \"stance\"\n[[step]]\nat = 1.0\nrequest = \"locomotion\"\n",
    )
    .unwrap_err();
    assert!(
        matches!(&e, MissionError::Step { step: 2, .. }) && e.to_string().contains("time order"),
        "{e}"
    );
    let e = Mission::from_toml("[[step]]\nat = 1.0\n").unwrap_err();
    assert!(e.to_string().contains("needs"), "{e}");
    let e = Mission::from_toml("[[step]]\nat = 1.0\ntorso = { z = 0.5 }\n").unwrap_err();
    assert!(e.to_string().contains("torso.z"), "{e}");
    let e = Mission::from_toml("[[step]]\nat = 1.0\nmanipulation = { yaw = inf }\n").unwrap_err();
    assert!(e.to_string().contains("manipulation.yaw"), "{e}");
    let e = Mission::from_toml("[[step]]\nat = 1.0\nheight = 0.05\n").unwrap_err();
    assert!(e.to_string().contains("height"), "{e}");
    let e =
        Mission::from_toml("[[step]]\nat = 1.0\nrequest = \"stance\"\nspeed = 2\n").unwrap_err();
    assert!(e.to_string().contains("speed"), "{e}");
    let e =
        Mission::from_toml("[[step]]\nat = 1.0\nbimanual = { left = { z = 0.5 } }\n").unwrap_err();
    assert!(e.to_string().contains("bimanual.left.z"), "{e}");
    let e = Mission::from_toml("[[step]]\nat = 1.0\nbimanual = { middle = {} }\n").unwrap_err();
    assert!(e.to_string().contains("middle"), "{e}");
    let ok = Mission::from_toml(
        "[[step]]\nat = 1.0\nrequest = \"bimanual\"\n[[step]]\nat = 5.0\nbimanual = { right = { z = 0.3 } }\n",
    )
    .unwrap();
    assert_eq!(ok.steps[1].bimanual.unwrap().right.z, 0.3);
}
