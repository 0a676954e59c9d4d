//! Scenes: every built-in scene loads and simulates; bad files are errors naming the key;
//! the drawer slides and the door swings, slowed by their damping; a socket's hole in MuJoCo
//! is the one its file asks for.

use locoman_control::joint_pd::stand_command;
use locoman_model::assets;
use locoman_robot::Robot;
use locoman_sim::scene::BUILTIN_SCENES;
use locoman_sim::{Scene, SimConfig, SimError, SimRobot};

#[test]
fn builtin_scenes_load_and_the_robot_stands_in_them() {
    let model = assets::locoman();
    for (name, _) in BUILTIN_SCENES {
        let scene = Scene::builtin(name).unwrap();
        let mut robot = SimRobot::new(&model, SimConfig::default(), &scene)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        locoman_runtime::testkit::hold_stand(
            &mut robot,
            &model,
            SimConfig::default().initial_height,
            200,
        )
        .unwrap();
    }
    let bed = Scene::builtin("bed").unwrap();
    let top = bed.obstacles.iter().find(|o| o.name == "bed_top").unwrap();
    assert!(
        (top.pos[2] - top.size[2] / 2.0 - 0.25).abs() < 1e-12,
        "0.25 m clearance"
    );
    let cab = Scene::builtin("cabinet").unwrap();
    let (lo, hi) = (&cab.obstacles[0], &cab.obstacles[1]);
    let gap = (hi.pos[2] - hi.size[2] / 2.0) - (lo.pos[2] + lo.size[2] / 2.0);
    assert!((gap - 0.09).abs() < 1e-12, "0.09 m gap, got {gap}");
}

fn config_error(text: &str) -> String {
    match Scene::from_toml(text) {
        Err(SimError::Config { reason }) => reason,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn bad_scenes_name_the_problem() {
    let e = config_error("[floor]\nfrction = 0.8\n");
    assert!(e.contains("frction"), "{e}");
    let e = config_error("[floor]\nfriction = -1.0\n");
    assert!(e.contains("floor.friction"), "{e}");
    let e = config_error("[[object]]\nname = \"c\"\nshape = \"box\"\nsize = [0.1, 0.1]\nmass = 1.0\npos = [0, 0, 0]\n");
    assert!(
        e.contains("object `c`") && e.contains("3 size values"),
        "{e}"
    );
    let e = config_error(
        "[[object]]\nname = \"c\"\nshape = \"blob\"\nsize = [0.1]\nmass = 1.0\npos = [0, 0, 0]\n",
    );
    assert!(e.contains("blob"), "{e}");
    let e = config_error("[[obstacle]]\nname = \"w\"\nsize = [1, 0, 1]\npos = [0, 0, 0]\n");
    assert!(e.contains("obstacle `w` size"), "{e}");
    let e = config_error("[[obstacle]]\nname = \"w\"\nsize = [1, 1, 1]\npos = [0, 0, 0]\n[[obstacle]]\nname = \"w\"\nsize = [1, 1, 1]\npos = [2, 0, 0]\n");
    assert!(e.contains("`w`") && e.contains("twice"), "{e}");
    let e = config_error("[[drawer]]\nname = \"d\"\npos = [1, 0, 0.2]\nsize = [0.3, 0.4, 0.3]\ntravel = 0.5\ndamping = 1.0\n");
    assert!(e.contains("drawer `d` travel"), "{e}");
    let e = config_error("[sim]\ncontrol_dt = 0.0013\n");
    assert!(e.contains("sim.control_dt"), "{e}");
    let e = config_error("[sim]\ncontrol_dt = inf\n");
    assert!(e.contains("sim.control_dt"), "{e}");
    let e = config_error("[sim.noise]\ngyro_bias = [0.0, nan, 0.0]\n");
    assert!(e.contains("sim.noise.gyro_bias"), "{e}");
    let e = config_error("[sim.noise]\naccel_bias = [1e300, 0.0, 0.0]\n");
    assert!(e.contains("sim.noise.accel_bias"), "{e}");
    // A name that would close the MJCF attribute and inject an element.
    let e = config_error("[[obstacle]]\nname = 'w\"/><include file=\"/etc/passwd\"/><geom name=\"x'\nsize = [1, 1, 1]\npos = [0, 0, 0]\n");
    assert!(
        e.contains("obstacle name") && e.contains("letters, digits"),
        "{e}"
    );
    let e = config_error(
        "[[socket]]\nname = \"s\"\npos = [0.5, 0, 0.2]\nhole = [0.1, 0.02]\ndepth = 0.03\n",
    );
    assert!(e.contains("socket `s`") && e.contains("wider"), "{e}");
    let e = config_error(
        "[[socket]]\nname = \"s\"\npos = [0.5, 0, 0.2]\nhole = [0.02, 0.02]\ndepth = 0\n",
    );
    assert!(e.contains("socket `s` depth"), "{e}");
    let e = config_error("[[cup]]\nname = \"c\"\npos = [0.5, 0, 0]\nradius = 0.01\nheight = 0.05\ncontent = { count = 4, radius = 0.006, mass = 0.001 }\n");
    assert!(e.contains("cup `c`") && e.contains("do not fit"), "{e}");
    let e =
        config_error("[[cup]]\nname = \"c\"\npos = [0.5, 0, 0]\nradius = 0.02\nheight = 0.004\n");
    assert!(e.contains("cup `c`") && e.contains("twice its wall"), "{e}");
    let e = config_error(
        "[[cloth]]\nname = \"c\"\npos = [0.5, 0, 1]\ncount = [1, 5]\nspacing = 0.01\nmass = 0.01\n",
    );
    assert!(e.contains("cloth `c`") && e.contains("2–40"), "{e}");
    let rope = |pulley: &str, mass: &str| {
        format!("[[rope]]\nname = \"r\"\npos = [0.3, 0, 0.9]\nlength = 0.6\npulley = {pulley}\nbasket = {{ size = [0.1, 0.1, 0.1], mass = {mass} }}\n")
    };
    let e = config_error(&rope("[0.3, -0.2, 0.9]", "0.2"));
    assert!(
        e.contains("rope `r`") && e.contains("beyond the run"),
        "{e}"
    );
    let e = config_error(&rope("[0.3, -0.5, 0.2]", "0.2"));
    assert!(e.contains("rope `r`") && e.contains("10 cm to rise"), "{e}");
    let e = config_error(&rope("[0.3, -0.5, 0.9]", "-1"));
    assert!(e.contains("rope `r`") && e.contains("mass"), "{e}");
    assert!(matches!(
        Scene::builtin("moon"),
        Err(SimError::Config { .. })
    ));
}

#[test]
fn drawer_slides_and_door_swings_with_damping() {
    use locoman_model::spatial::Vec3;
    let model = assets::locoman();
    let scene = Scene::builtin("objects").unwrap();
    let mut robot = SimRobot::new(&model, SimConfig::default(), &scene).unwrap();
    // Start the drawer and the door moving and watch damping stop them.
    let drawer0 = robot.mujoco().body_pose("drawer").unwrap().0;
    let door0 = robot.mujoco().body_pose("door").unwrap().1;
    {
        let sim = robot.mujoco_mut();
        let (jd, jh) = (
            sim.mj.name_to_id(mujoco_rs_obj(), "drawer_slide").unwrap(),
            sim.mj.name_to_id(mujoco_rs_obj(), "door_hinge").unwrap(),
        );
        let (dd, dh) = (
            sim.mj.jnt_dofadr()[jd] as usize,
            sim.mj.jnt_dofadr()[jh] as usize,
        );
        sim.data.qvel_mut()[dd] = 0.5;
        sim.data.qvel_mut()[dh] = -2.0;
    }
    let q = assets::standing_configuration(&model, SimConfig::default().initial_height);
    let cmd = stand_command(&model, &q);
    for _ in 0..800 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let drawer1 = robot.mujoco().body_pose("drawer").unwrap().0;
    let door1 = robot.mujoco().body_pose("door").unwrap().1;
    let slid = drawer0 - drawer1;
    assert!(
        slid.x > 0.02 && slid.x <= 0.2 + 1e-3,
        "the drawer slid out along -x by {}",
        slid.x
    );
    assert!(
        Vec3::new(slid.y, slid.z, 0.0).norm() < 1e-3,
        "only along its rail"
    );
    let swung = locoman_model::spatial::log_so3(&(door0.transpose() * door1));
    assert!(
        swung.z < -0.1 && swung.z >= -1.9 - 1e-2,
        "the door swung open by {} rad",
        swung.z
    );
    // Damped: 2 s later both are at rest.
    let sim = robot.mujoco();
    let speed: f64 = ["drawer_slide", "door_hinge"]
        .iter()
        .map(|n| {
            sim.data.qvel()
                [sim.mj.jnt_dofadr()[sim.mj.name_to_id(mujoco_rs_obj(), n).unwrap()] as usize]
                .abs()
        })
        .sum();
    assert!(speed < 1e-2, "damping stops them, speed {speed}");
}

fn mujoco_rs_obj() -> locoman_sim::mujoco::MjtObj {
    locoman_sim::mujoco::MjtObj::mjOBJ_JOINT
}

/// The robot held on its PD stand in `scene` for `ticks` control ticks.
fn standing_in(scene: &Scene, ticks: usize) -> SimRobot {
    let model = assets::locoman();
    let mut robot = SimRobot::new(&model, SimConfig::default(), scene).unwrap();
    let q = assets::standing_configuration(&model, SimConfig::default().initial_height);
    let cmd = stand_command(&model, &q);
    for _ in 0..ticks {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    robot
}

/// A cup of balls left standing on the floor keeps them: after 1 s every ball is inside it, and
/// at rest.
#[test]
fn a_cup_holds_its_balls() {
    let scene = Scene::from_toml(
        "[[cup]]\nname = \"c\"\npos = [0.6, 0.4, 0.0]\nradius = 0.012\nheight = 0.06\ncontent = { count = 12, radius = 0.004, mass = 0.001 }\n",
    )
    .unwrap();
    let cup = scene.cup("c").unwrap();
    let robot = standing_in(&scene, 400);
    let (base, _) = robot.mujoco().body_pose("c").unwrap();
    for k in 0..12 {
        let (p, _) = robot.mujoco().body_pose(&cup.ball_name(k)).unwrap();
        let d = p - base;
        let radial = (d.x * d.x + d.y * d.y).sqrt();
        assert!(
            radial < 0.012 - 0.004 + 1e-3 && d.z > 0.0 && d.z < 0.06,
            "ball {k} at {d:?}"
        );
    }
}

/// A cloth laid over a bar drapes over it: its middle rests on the bar, its two halves hang on
/// either side, no vertex below the bar by more than half the cloth's length, and its
/// contacts with the bar carry the cloth's name.
#[test]
fn a_cloth_drapes_over_a_bar() {
    use locoman_robot::GroundTruthSource;
    let scene = Scene::from_toml(
        "[[obstacle]]\nname = \"bar\"\nsize = [0.01, 0.3, 0.01]\npos = [0.6, 0.4, 0.6]\n[[cloth]]\nname = \"sock\"\npos = [0.6, 0.4, 0.613]\ncount = [12, 4]\nspacing = 0.013\nmass = 0.03\n",
    )
    .unwrap();
    let robot = standing_in(&scene, 400);
    let v = robot.mujoco().flex_vertices("sock").unwrap();
    assert_eq!(v.len(), 48);
    let (low, high) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p[2]), h.max(p[2]))
        });
    let half_length = 11.0 * 0.013 / 2.0;
    assert!(high < 0.62 && high > 0.6, "rests on the bar: top at {high}");
    assert!(
        low < 0.6 - 0.5 * half_length,
        "its halves hang: lowest at {low}"
    );
    assert!(low > 0.6 - half_length - 0.01, "and no lower: {low}");
    for side in [-1.0, 1.0] {
        assert!(
            v.iter().any(|p| (p[0] - 0.6) * side > 0.008 && p[2] < 0.58),
            "a half hangs on the {side} side"
        );
    }
    let touching = robot
        .ground_truth()
        .contacts
        .iter()
        .any(|c| c.involves("sock") && c.involves("bar"));
    assert!(touching, "its contacts with the bar name it");
}

/// The socket's walls as MuJoCo compiled them: the free space between their inner faces is the
/// hole of the file (width, height), open at the mouth and closed by the back wall at `depth`.
#[test]
fn a_socket_has_the_hole_its_file_asks_for() {
    let scene = Scene::from_toml(
        "[[socket]]\nname = \"s\"\npos = [0.5, -0.1, 0.2]\nhole = [0.0216, 0.018]\ndepth = 0.035\n",
    )
    .unwrap();
    let model = assets::locoman();
    let robot = SimRobot::new(&model, SimConfig::default(), &scene).unwrap();
    let sim = robot.mujoco();
    let face = |part: &str, axis: usize, sign: f64| {
        let id = sim
            .mj
            .name_to_id(
                locoman_sim::mujoco::MjtObj::mjOBJ_GEOM,
                &format!("s_{part}"),
            )
            .unwrap();
        let (p, r) = sim.geom_pose(id);
        let half = sim.mj.geom_size()[id];
        assert!((r - locoman_model::spatial::Mat3::identity()).norm() < 1e-12);
        p[axis] + sign * half[axis]
    };
    let width = face("left", 1, -1.0) - face("right", 1, 1.0);
    let height = face("top", 2, -1.0) - face("bottom", 2, 1.0);
    assert!((width - 0.0216).abs() < 1e-12, "{width}");
    assert!((height - 0.018).abs() < 1e-12, "{height}");
    // Centred on pos; the walls start at the mouth, the back wall closes the hole at depth.
    assert!((face("left", 1, -1.0) + face("right", 1, 1.0) - 2.0 * -0.1).abs() < 1e-12);
    assert!((face("top", 2, -1.0) + face("bottom", 2, 1.0) - 2.0 * 0.2).abs() < 1e-12);
    for part in ["top", "bottom", "left", "right"] {
        assert!(
            (face(part, 0, -1.0) - 0.5).abs() < 1e-12,
            "{part} at the mouth"
        );
    }
    assert!((face("back", 0, -1.0) - 0.535).abs() < 1e-12);
}

/// A rope over a pulley hoists its basket: the run hauled in with a steady pull more than the
/// basket's weight raises it by as much as the run moved (the rope does not stretch), and let
/// go, the basket's weight pulls the run back and the basket lands on the floor.
#[test]
fn a_rope_over_a_pulley_hoists_its_basket() {
    use locoman_model::spatial::Vec3;
    let scene = Scene::from_toml(
        "[[rope]]\nname = \"r\"\npos = [0.6, 0.6, 0.9]\nlength = 0.6\npulley = [0.6, 0.15, 0.9]\nbasket = { size = [0.16, 0.16, 0.12], mass = 0.25 }\n",
    )
    .unwrap();
    let rope = scene.rope("r").unwrap().clone();
    let slide = |robot: &SimRobot| {
        let a = robot.mujoco().joint_address("r_slide").unwrap();
        robot.mujoco().data.qpos()[a.qpos]
    };
    let mut robot = standing_in(&scene, 200);
    let rest = robot.mujoco().body_pose("r_basket").unwrap().0;
    assert!(
        (rest - Vec3::from(rope.basket_rest())).norm() < 2e-3,
        "on the floor under the pulley: {rest:?}"
    );
    // 0.25 kg: 2.45 N of weight, 0.2 N of friction. Haul with 4 N along +y for 0.5 s.
    let model = assets::locoman();
    let q = assets::standing_configuration(&model, SimConfig::default().initial_height);
    let cmd = stand_command(&model, &q);
    robot
        .mujoco_mut()
        .set_external_wrench("r", Vec3::new(0.0, 4.0, 0.0), Vec3::zeros())
        .unwrap();
    for _ in 0..200 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let hauled = slide(&robot);
    let up = robot.mujoco().body_pose("r_basket").unwrap().0 - rest;
    assert!(hauled > 0.1, "hauled in {hauled} m");
    // The 5 mm of slack comes first; the rope stretches < 2 mm.
    assert!(
        (up.z - (hauled - 0.005)).abs() < 0.004,
        "the basket rose {} m for {hauled} m of rope",
        up.z
    );
    // Let go: back down onto the floor, the run back to its start.
    robot
        .mujoco_mut()
        .set_external_wrench("r", Vec3::zeros(), Vec3::zeros())
        .unwrap();
    for _ in 0..800 {
        robot.write(&cmd).unwrap();
        robot.step().unwrap();
    }
    let down = robot.mujoco().body_pose("r_basket").unwrap().0;
    assert!((down.z - rest.z).abs() < 3e-3, "landed at {}", down.z);
    assert!(
        slide(&robot) < 0.01,
        "the run slid back to {}",
        slide(&robot)
    );
}
