//! The paper's real-world tasks (§V-E, Fig. 7, 9, 11), in simulation, each judged by a physical
//! criterion read off the simulator: a scene (`assets/scenarios/<name>.scene.toml`), a scripted
//! mission for the commander (`<name>.mission.toml`, the same format as `locoman sim
//! --mission`), and a measure.
//!
//! | scenario | what the robot does | criterion |
//! |---|---|---|
//! | `drawer` | right gripper: reach the handle where it measures it ([`Align`]), grasp, pull, let go, stance | drawer open ≥ 10 cm |
//! | `door` | right gripper: grasp the vertical handle, follow its arc, stance | door open ≥ 30° |
//! | `cabinet_grasp` | torso lowered, right gripper: reach under a 0.09 m cabinet gap, grasp the item, draw it out and lift it | item held, out of the gap, lifted |
//! | `crawl_and_grasp` | crouch to the bed's measured clearance ([`Crouch`]) and trot under a 0.25 m bed, stand on the far side, then `cabinet_grasp` | no contact with the bed; item held, out of the gap, lifted |
//! | `carry` | loco-manipulation: the gripper turns to its carrying pose, takes a cube handed over, trots 0.7 m | cube in the jaws and off the floor throughout |
//! | `bimanual_grasp` | stand up onto the rear legs; both grippers reach under a bar about 1 m up, jaws up, grasp it and lift it | bar off its hooks by ≥ 3 cm, in both grippers' jaws |
//! | `pouring` | right gripper: take a cup of 12 balls handed over, hold it over a glass and tilt it in steps to 1.9 rad by what it measures | ≥ 80 % of the balls in the glass, none on the robot |
//! | `hoisting` | stand up onto the rear legs; haul a rope over a pulley hand over hand, the grippers taking turns to grasp its run (jaws up, as the bar) and pull it along, so that it never slips back | basket ≥ 10 cm off the floor; each gripper hauled ≥ 5 cm alone; slipped back ≤ 2 cm |
//! | `socks` | stand up onto the rear legs; both grippers come under two socks (cloth) hung over pegs 0.95 m up, close on them and pull them off | both socks in the jaws, off their pegs |
//! | `charger` | right gripper: take a charger handed over, line it up with a wall socket by what it measures ([`Align`]), push it in, let go, back off | ≥ 1 cm in a hole with ≤ 1 mm of clearance a side, let go and still in |
//!
//! Every run must also keep the torso clear of everything (no body contact) and stay upright
//! (tilt < 0.3 rad); seated scenarios rest on the rear thighs by design, so there only legs
//! resting on the floor may touch anything ([`locoman_robot::GroundTruth::collision`]) and the tilt stays below
//! 2 rad.

use locoman_commander::{FsmState, Mission, MissionError, Mode};
use locoman_model::spatial::{quat_xyzw_to_matrix, tilt, Vec3};
use locoman_model::{assets, Side};
use locoman_robot::{GroundTruth, GroundTruthSource, Robot};
use locoman_runtime::{
    CommandSource, MissionOperator, Runtime, RuntimeError, TickRecord, MAX_REFUSING_S, SETTLE_S,
};
use locoman_sim::mjcf::JAW_CENTRE_Z;
use locoman_sim::{ActuatorModel, Scene, SimError, SimRobot};

mod handover;
mod measure;
mod react;
mod scripts;

pub use handover::Handover;
use measure::Tracked;
pub use react::{
    align_update, gripper_pitch, underside, Align, AlignPoint, Crouch, SeatAnchor, SeatAnchorState,
    ALIGN_GAIN, ALIGN_MAX_STEP, ALIGN_PERIOD_S,
};
use scripts::{
    CABINET_GRASP_SCRIPT, CHARGER_GRIP_OFFSET, CHARGER_SCRIPT, CRAWL_GRASP_SCRIPT, DRAWER_SCRIPT,
    POURING_SCRIPT,
};

/// Why a scenario did not run.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// No scenario of that name.
    #[error("no scenario `{0}` (known: drawer, door, cabinet_grasp, crawl_and_grasp, carry, bimanual_grasp, charger, pouring, hoisting, socks)")]
    Unknown(String),
    /// The scene or the simulator refused.
    #[error("scene: {0}")]
    Sim(#[from] SimError),
    /// The mission file is invalid.
    #[error("mission: {0}")]
    Mission(#[from] MissionError),
    /// The control loop stopped.
    #[error("run: {0}")]
    Run(#[from] RuntimeError),
    /// The simulated robot refused a command or a step.
    #[error("robot: {0}")]
    Robot(#[from] locoman_robot::RobotError),
    /// The commander refused a command of the script.
    #[error("command: {0}")]
    Command(#[from] locoman_commander::CommandError),
    /// A reactive step's point or target is not in the scene.
    #[error("reactive step {step}: its object or target body `{body}` is not in the scene (or the robot has no right gripper)")]
    Align {
        /// Index in [`Scenario::react`].
        step: usize,
        /// Its target body.
        body: &'static str,
    },
    /// The measure's objects are not in the scene as it needs them.
    #[error("measure: {0}")]
    Measure(String),
}

/// What a scenario measures at its end (thresholds in [`Scenario::criterion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measure {
    /// The drawer's slide, m (≥ 0.10).
    DrawerOpen,
    /// The door's hinge, rad (≥ 30°).
    DoorOpen,
    /// The item's distance from the jaw centre, m (≤ 0.025), with the item out from under the
    /// cabinet (1.5 cm or more in front of its front face at `front_x`, m) and lifted.
    ItemOut {
        /// The cabinet's front face, world x, m.
        front_x: f64,
    },
    /// The hand-over object's farthest distance from the jaw centre, m (≤ 0.025), never on the
    /// floor, while the robot travels ≥ 0.5 m.
    Carried,
    /// The bar's height above its resting height, m (≥ 0.03), with both jaw centres within
    /// 2.5 cm of its axis and the bar off its hooks.
    BarLifted,
    /// How deep the plug's tip is in the socket at the end, m (≥ 0.01): the plug (a box object
    /// whose long axis is its z) let go of, touching neither jaw, the hole's clearance ≤ 1 mm a
    /// side.
    Inserted {
        /// The plug (a scene object).
        plug: &'static str,
        /// The socket (a scene socket).
        socket: &'static str,
    },
    /// How many of the cloths are held at the end (all must be): each touching a jaw pad, off
    /// its peg (touching it no more), and nowhere lower than 0.5 m.
    ClothHeld {
        /// The cloths (scene cloths) and the pegs they hung on (scene obstacles).
        cloths: [(&'static str, &'static str); 2],
    },
    /// The share of the balls of cup `from` inside cup `into` at the end (≥ 0.8), none of them
    /// having touched the robot.
    Poured {
        /// The cup poured from (free, with content).
        from: &'static str,
        /// The target cup (fixed).
        into: &'static str,
    },
    /// How high the basket of a scene rope hangs at the end, m off the floor (≥ 0.10), hauled
    /// hand over hand: each gripper alone hauled the rope in ≥ 5 cm, and it never slid back
    /// more than 2 cm from the farthest it had been hauled.
    Hoisted {
        /// The rope (a scene rope).
        rope: &'static str,
    },
}

/// A scenario: scene and mission text, duration and what is measured.
#[derive(Debug, Clone, Copy)]
pub struct Scenario {
    /// Name (`drawer`, …).
    pub name: &'static str,
    /// Scene TOML.
    pub scene: &'static str,
    /// Mission TOML.
    pub mission: &'static str,
    /// Simulated time, s (the mission clock starts after the 0.5 s settle).
    pub duration_s: f64,
    /// What is measured.
    pub measure: Measure,
    /// What is measured and the threshold it must reach, for people.
    pub criterion: &'static str,
    /// A hand-over: a person puts a scene object between the right gripper's jaws.
    pub handover: Option<Handover>,
    /// The script's reactive steps: the right gripper moved by what the script measures
    /// ([`Align`]), not by fixed coordinates.
    pub react: &'static [Align],
    /// A reactive crouch: the locomotion height set from the measured clearance ([`Crouch`]).
    pub crouch: Option<Crouch>,
    /// Seated: the bimanual offsets shifted by where the grippers arrive against a scene
    /// body ([`SeatAnchor`]).
    pub seat_anchor: Option<SeatAnchor>,
    /// The robot sits on its rear legs for the task (bimanual): the rear thighs touch the
    /// ground by design, so only trunk contacts count and the tilt may reach 2 rad.
    pub seated: bool,
    /// The actuators [`run_scenario`] runs it on: the real robot's for every built-in
    /// scenario (a scenario whose scripted motion works only on ideal actuators says so here).
    pub actuators: ActuatorModel,
}

/// What most scenarios share: no hand-over, no reactive steps, on four legs, on the real
/// robot's actuators (the fields every scenario sets are placeholders here).
const PLAIN: Scenario = Scenario {
    name: "",
    scene: "",
    mission: "",
    duration_s: 0.0,
    measure: Measure::DrawerOpen,
    criterion: "",
    handover: None,
    react: &[],
    crouch: None,
    seat_anchor: None,
    seated: false,
    actuators: ActuatorModel::Realistic,
};

/// The built-in scenarios.
pub const SCENARIOS: [Scenario; 10] = [
    Scenario {
        name: "drawer",
        measure: Measure::DrawerOpen,
        scene: include_str!("../../../../assets/scenarios/drawer.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/drawer.mission.toml"),
        duration_s: 21.5,
        criterion: "drawer opened ≥ 0.10 m",
        react: &DRAWER_SCRIPT,
        ..PLAIN
    },
    Scenario {
        name: "door",
        measure: Measure::DoorOpen,
        scene: include_str!("../../../../assets/scenarios/door.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/door.mission.toml"),
        duration_s: 31.0,
        criterion: "door opened ≥ 30° (0.524 rad)",
        ..PLAIN
    },
    Scenario {
        name: "cabinet_grasp",
        measure: Measure::ItemOut { front_x: 0.38 },
        scene: include_str!("../../../../assets/scenarios/cabinet_grasp.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/cabinet_grasp.mission.toml"),
        duration_s: 25.0,
        criterion: "item held (≤ 2.5 cm from the jaw centre), out from under the cabinet (x ≤ 0.365 m) and lifted (z ≥ 0.05 m)",
        react: &CABINET_GRASP_SCRIPT,
        ..PLAIN
    },
    Scenario {
        name: "crawl_and_grasp",
        measure: Measure::ItemOut { front_x: 2.336 },
        scene: include_str!("../../../../assets/scenarios/crawl_and_grasp.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/crawl_and_grasp.mission.toml"),
        duration_s: 41.5,
        criterion: "trotted under the 0.25 m bed without touching it, then the item held (≤ 2.5 cm from the jaw centre), out from under the cabinet (x ≤ 2.321 m) and lifted (z ≥ 0.05 m)",
        react: &CRAWL_GRASP_SCRIPT,
        crouch: Some(Crouch {
            at_s: 0.0,
            obstacle: "bed_top",
            margin: 0.07,
        }),
        ..PLAIN
    },
    Scenario {
        name: "carry",
        measure: Measure::Carried,
        scene: include_str!("../../../../assets/scenarios/carry.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/carry.mission.toml"),
        duration_s: 12.0,
        criterion: "cube within 2.5 cm of the jaw centre and off the floor on every tick from 0.5 s after the hand-over, while the robot trots ≥ 0.5 m",
        handover: Some(Handover {
            at_s: 2.05,
            object: "cargo",
            offset_eef: [0.0; 3],
            upright: false,
        }),
        ..PLAIN
    },
    Scenario {
        name: "bimanual_grasp",
        measure: Measure::BarLifted,
        scene: include_str!("../../../../assets/scenarios/bimanual_grasp.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/bimanual_grasp.mission.toml"),
        duration_s: 19.0,
        criterion: "bar (resting 0.935 m up) lifted ≥ 3 cm off its hooks, both jaw centres within 2.5 cm of its axis",
        // Where the grippers arrived against the bar in the run the mission was written for.
        seat_anchor: Some(SeatAnchor {
            body: "bar",
            design: [[0.0168, 0.1650, 0.3348], [0.0198, -0.1634, 0.3348]],
            design_pitch: [2.4292, 2.4292],
        }),
        seated: true,
        ..PLAIN
    },
    Scenario {
        name: "charger",
        measure: Measure::Inserted {
            plug: "charger",
            socket: "socket",
        },
        scene: include_str!("../../../../assets/scenarios/charger.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/charger.mission.toml"),
        duration_s: 25.0,
        criterion: "charger pushed ≥ 1 cm into a socket with ≤ 1 mm of clearance a side, let go and still in",
        handover: Some(Handover {
            at_s: 4.5,
            object: "charger",
            offset_eef: [0.0, 0.0, -CHARGER_GRIP_OFFSET],
            upright: false,
        }),
        react: &CHARGER_SCRIPT,
        ..PLAIN
    },
    Scenario {
        name: "pouring",
        measure: Measure::Poured {
            from: "cup",
            into: "glass",
        },
        scene: include_str!("../../../../assets/scenarios/pouring.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/pouring.mission.toml"),
        duration_s: 31.0,
        criterion: "≥ 80 % of the cup’s 12 balls poured into the glass, none on the robot",
        handover: Some(Handover {
            at_s: 12.5,
            object: "cup",
            offset_eef: [0.0; 3],
            upright: true,
        }),
        react: &POURING_SCRIPT,
        ..PLAIN
    },
    Scenario {
        name: "hoisting",
        measure: Measure::Hoisted { rope: "rope" },
        scene: include_str!("../../../../assets/scenarios/hoisting.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/hoisting.mission.toml"),
        duration_s: 36.0,
        criterion: "basket hoisted ≥ 10 cm off the floor by a rope over a pulley, hand over hand: each gripper alone hauled ≥ 5 cm, the rope never slipped back more than 2 cm",
        // Where the grippers arrived against the rope in the run the mission was written for.
        seat_anchor: Some(SeatAnchor {
            body: "rope",
            design: [[0.0168, 0.1620, 0.3348], [0.0198, -0.1664, 0.3348]],
            design_pitch: [2.4292, 2.4292],
        }),
        seated: true,
        ..PLAIN
    },
    Scenario {
        name: "socks",
        measure: Measure::ClothHeld {
            cloths: [("sock_right", "peg_right"), ("sock_left", "peg_left")],
        },
        scene: include_str!("../../../../assets/scenarios/socks.scene.toml"),
        mission: include_str!("../../../../assets/scenarios/socks.mission.toml"),
        duration_s: 19.0,
        criterion: "both socks (cloth) in the jaws, pulled off their pegs 0.95 m up, none lower than 0.5 m",
        // Where the grippers arrived against the hanger in the run the mission was written for.
        seat_anchor: Some(SeatAnchor {
            body: "hanger",
            design: [[0.0178, 0.1620, 0.3498], [0.0208, -0.1664, 0.3498]],
            design_pitch: [2.4292, 2.4292],
        }),
        seated: true,
        ..PLAIN
    },
];

/// Looks a scenario up by name.
pub fn scenario(name: &str) -> Result<Scenario, ScenarioError> {
    SCENARIOS
        .iter()
        .find(|s| s.name == name)
        .copied()
        .ok_or_else(|| ScenarioError::Unknown(name.into()))
}

/// What a scenario run measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ScenarioResult {
    /// The scenario.
    pub name: String,
    /// The criterion's measure (m for the drawer, rad for the door, m of item-to-jaw distance…).
    pub measure: f64,
    /// The measure met the criterion and the robot behaved (no torso contact, upright).
    pub passed: bool,
    /// The criterion in words.
    pub criterion: String,
    /// The torso touched something.
    pub body_contact: bool,
    /// Largest base tilt, rad.
    pub worst_tilt_rad: f64,
    /// Ticks the controller refused (the last safe command was repeated).
    pub refused_ticks: usize,
    /// The commander's state at the end.
    pub final_mode: String,
    /// Why the run stopped before its end: the robot touched something it must not (naming the
    /// shapes), or the controller kept refusing and the robot sat down. `None`: it ran to the end.
    pub aborted: Option<String>,
}

/// The touching shape pairs of a step that involve the robot's collision shapes (named
/// `{link}_collision_{k}`) other than its feet (at most three), for a reason; seated, a thigh or
/// calf on the floor is the seat, not one of them.
fn collision_names(g: &GroundTruth, seated: bool) -> String {
    let seat = |c: &locoman_robot::Contact| {
        seated
            && c.involves("floor")
            && c.shapes
                .iter()
                .any(|n| n.contains("thigh") || n.contains("calf"))
    };
    let pairs: Vec<String> = g
        .contacts
        .iter()
        .filter(|c| {
            c.shapes.iter().any(|n| n.contains("_collision_"))
                && !c.shapes.iter().any(|n| n.contains("foot"))
                && !seat(c)
        })
        .take(3)
        .map(|c| format!("{} – {}", c.shapes[0], c.shapes[1]))
        .collect();
    if pairs.is_empty() {
        "a leg link on the floor".into()
    } else {
        pairs.join(", ")
    }
}

/// Position of a scene joint (slide: m, hinge: rad) in the simulator.
pub fn scene_joint(robot: &SimRobot, name: &str) -> Option<f64> {
    let a = robot.mujoco().joint_address(name).ok()?;
    robot.mujoco().data.qpos().get(a.qpos).copied()
}

/// World position of the right gripper's jaw centre, m.
pub fn jaw_centre(robot: &SimRobot) -> Option<Vec3> {
    jaw_centre_of(robot, Side::Right)
}

/// World position of the jaw centre of gripper `side`, m (`None` without grippers).
pub fn jaw_centre_of(robot: &SimRobot, side: Side) -> Option<Vec3> {
    let eef = robot.gripper_pose(side)?;
    Some(eef.translation + eef.rotation * Vec3::new(0.0, 0.0, JAW_CENTRE_Z))
}

/// Height of the `bimanual_grasp` bar's centre resting on its hooks, m.
pub const BAR_REST_Z: f64 = 0.935;

/// Runs scenario `s` in MuJoCo through the runtime, on its actuators ([`Scenario::actuators`]:
/// the real robot's and its latencies for all but the bimanual grasp); `each_tick` sees the
/// robot and the tick's record after every step (for logging or a report).
///
/// ```no_run
/// use locoman_experiments::scenarios::{run_scenario, SCENARIOS};
///
/// for s in &SCENARIOS {
///     let result = run_scenario(s, &mut |_robot, _record| {})?;
///     println!("{}: {}", s.name, if result.passed { "passed" } else { "FAILED" });
/// }
/// # Ok::<(), locoman_experiments::scenarios::ScenarioError>(())
/// ```
pub fn run_scenario(
    s: &Scenario,
    each_tick: &mut dyn FnMut(&SimRobot, &TickRecord),
) -> Result<ScenarioResult, ScenarioError> {
    run_scenario_with(s, s.actuators, each_tick)
}

/// [`run_scenario`] with the given actuators: the real robot's (`Realistic`, with its latencies,
/// [`locoman_sim::SimConfig::realistic`]) or the scene file's own (`Ideal`).
pub fn run_scenario_with(
    s: &Scenario,
    actuators: ActuatorModel,
    each_tick: &mut dyn FnMut(&SimRobot, &TickRecord),
) -> Result<ScenarioResult, ScenarioError> {
    let model = assets::locoman();
    let mut scene = Scene::from_toml(s.scene)?;
    if actuators == ActuatorModel::Realistic {
        scene.sim = scene.sim.realistic();
    }
    let mission = Mission::from_toml(s.mission)?;
    let mut robot = SimRobot::new(&model, scene.sim.clone(), &scene)?;
    let mut runtime = Runtime::new(&model, crate::runtime_config(&model, &scene))?;
    let mut operator = MissionOperator::new(mission);
    let steps = (s.duration_s / robot.control_dt()).round() as usize;
    let (mut touched, mut worst_tilt) = (false, 0.0f64);
    let (mut aborted, mut last_refusal): (Option<String>, Option<String>) = (None, None);
    // What the measures need of the whole run: the carried cargo, the poured balls.
    let g = robot.ground_truth();
    let mut tracked = Tracked {
        farthest: 0.0,
        dropped: false,
        start_xy: [g.q[0], g.q[1]],
        spilled_on_robot: false,
        rope: match s.measure {
            Measure::Hoisted { rope } => Some(measure::RopeTrack::new(&robot, rope)?),
            _ => None,
        },
    };
    let mut next_align = 0.0;
    let mut crouched = false;
    let mut anchored = SeatAnchorState::default();
    // The poured cup's balls' name prefix (`Cup::ball_name`), made once rather than per tick.
    let poured_ball = match s.measure {
        Measure::Poured { from, .. } => Some(format!("{from}_ball_")),
        _ => None,
    };
    for _ in 0..steps {
        let mission_time = runtime.time() - SETTLE_S;
        if let Some(h) = s.handover {
            if mission_time >= h.at_s && mission_time < h.at_s + robot.control_dt() - 1e-9 {
                handover::hand_over(&mut robot, &scene, &h)?;
            }
            if s.measure == Measure::Carried && mission_time >= h.at_s + 0.5 {
                let object = h.object;
                let p = robot.mujoco().body_pose(object).map(|b| b.0);
                let d = match (p, jaw_centre(&robot)) {
                    (Some(p), Some(j)) => (p - j).norm(),
                    _ => f64::INFINITY,
                };
                if d > 0.025 && tracked.farthest <= 0.025 {
                    tracing::info!(
                        "t = {mission_time:.3} s: the cargo is {:.1} mm from the jaw centre",
                        d * 1e3
                    );
                }
                tracked.farthest = tracked.farthest.max(d);
                tracked.dropped |= robot
                    .ground_truth()
                    .contacts
                    .iter()
                    .any(|c| c.shapes.iter().any(|n| n == "floor") && c.involves(object));
            }
        }
        if let Some(c) = s.crouch.filter(|c| !crouched && mission_time >= c.at_s) {
            crouched = true;
            let under = underside(&robot, c.obstacle)
                .ok_or_else(|| ScenarioError::Measure(format!("no {} in the scene", c.obstacle)))?;
            let height = under - c.margin;
            let lowest = locoman_commander::locomotion::HEIGHT_RANGE.0;
            if height < lowest {
                aborted = Some(format!(
                    "t = {mission_time:.3} s: the {} is {under:.3} m up: the robot does not fit under it (it trots {lowest} m high at the lowest, {} m below an underside)",
                    c.obstacle, c.margin
                ));
                break;
            }
            tracing::info!(
                "t = {mission_time:.2} s: the {} is {under:.3} m up: crouching to {height:.3} m",
                c.obstacle
            );
            runtime
                .commander_mut()
                .set_locomotion_height(Some(height))?;
        }
        if let Some(ball) = &poured_ball {
            tracked.spilled_on_robot |= robot.ground_truth().contacts.iter().any(|c| {
                c.involves(ball)
                    && c.shapes
                        .iter()
                        .any(|n| n.contains("_collision_") || n.ends_with("_pad"))
            });
        }
        if let Some(anchor) = &s.seat_anchor {
            if runtime.commander().state() == FsmState::In(Mode::Bimanual) {
                anchored.apply(anchor, &robot, runtime.commander_mut())?;
            }
        }
        if mission_time >= next_align {
            next_align += ALIGN_PERIOD_S;
            for (k, a) in s.react.iter().enumerate() {
                if mission_time < a.from_s || mission_time >= a.until_s {
                    continue;
                }
                let offset = runtime.commander().manipulation_offset();
                let (next, error) =
                    align_update(&robot, a, offset).ok_or(ScenarioError::Align {
                        step: k,
                        body: a.body,
                    })?;
                runtime.commander_mut().set_manipulation_offset(next)?;
                tracing::debug!(
                    "t = {mission_time:.2} s: reactive step {k}: {:.2} mm / {:.4} rad off",
                    error.0 * 1e3,
                    error.1
                );
                if next_align >= a.until_s - 1e-9 {
                    tracing::info!(
                        "t = {mission_time:.2} s: reactive step {k} ends {:.2} mm / {:.4} rad off its target",
                        error.0 * 1e3,
                        error.1
                    );
                }
            }
        }
        runtime.tick(&mut robot, &mut operator)?;
        let g = robot.ground_truth();
        // Seated, the rear thighs rest on the floor by design (and the front calves push in
        // the stand-up); anything else is a collision.
        touched |= g.collision(s.seated);
        let r = quat_xyzw_to_matrix(g.q[3], g.q[4], g.q[5], g.q[6]);
        worst_tilt = worst_tilt.max(tilt(&r));
        let record = runtime.record();
        if let Some(e) = &record.refusal {
            last_refusal = Some(e.to_string());
        }
        if let Some(rope) = &mut tracked.rope {
            rope.update(&robot);
        }
        each_tick(&robot, record);
        // A robot that is stuck stops the run with the reason, rather than running on.
        if touched {
            aborted = Some(format!(
                "t = {mission_time:.3} s: the robot touched what it must not ({})",
                collision_names(g, s.seated)
            ));
        } else if record.source == CommandSource::SitDown {
            aborted = Some(format!(
                "t = {mission_time:.3} s: the controller refused every tick for {MAX_REFUSING_S} s and the robot sat down (last refusal: {})",
                last_refusal.as_deref().unwrap_or("none recorded")
            ));
        }
        if aborted.is_some() {
            break;
        }
    }
    if let Some(reason) = &aborted {
        tracing::warn!("scenario `{}` aborted: {reason}", s.name);
    }
    let (measure, met) = measure::evaluate(s.measure, &robot, &scene, &tracked)?;
    Ok(ScenarioResult {
        name: s.name.into(),
        measure,
        passed: met
            && !touched
            && aborted.is_none()
            && worst_tilt < if s.seated { 2.0 } else { 0.3 },
        criterion: s.criterion.into(),
        body_contact: touched,
        worst_tilt_rad: worst_tilt,
        refused_ticks: runtime.refused(),
        final_mode: runtime.commander().state().to_string(),
        aborted,
    })
}
