//! The scenarios' physical criteria ([`Measure`]), read off the simulator at the end of a run,
//! with what the run tracked on the way ([`Tracked`]).

use super::{jaw_centre, jaw_centre_of, scene_joint, Measure, ScenarioError, BAR_REST_Z};
use locoman_model::spatial::{Mat3, Vec3};
use locoman_model::Side;
use locoman_robot::GroundTruthSource;
use locoman_sim::{Scene, SimRobot};

/// What a run tracked on the way, for the measures that judge all of it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Tracked {
    /// The hand-over object's farthest distance from the jaw centre, m ([`Measure::Carried`]).
    pub farthest: f64,
    /// It touched the floor.
    pub dropped: bool,
    /// Where the base started, world x and y, m.
    pub start_xy: [f64; 2],
    /// A ball of the poured cup touched the robot ([`Measure::Poured`]).
    pub spilled_on_robot: bool,
    /// The hoisting rope's run ([`Measure::Hoisted`]).
    pub rope: Option<RopeTrack>,
}

/// What a run tracks of a hoisting rope's run ([`Measure::Hoisted`]).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct RopeTrack {
    /// The run's slide joint.
    slide: String,
    /// The run's geom.
    run: String,
    /// The jaws' shape-name prefix, right and left gripper.
    jaws: [String; 2],
    /// The run's slide last tick, m.
    last: f64,
    /// The farthest it was hauled, m.
    peak: f64,
    /// The most it slid back from its farthest, m.
    pub slipped: f64,
    /// How far it was hauled in while only the right (0) or only the left (1) gripper's jaws
    /// touched it, m.
    pub hauled_alone: [f64; 2],
}

impl RopeTrack {
    /// Tracks scene rope `rope` on `robot` (which must have both grippers).
    pub fn new(robot: &SimRobot, rope: &str) -> Result<Self, ScenarioError> {
        let no_grippers = || ScenarioError::Measure("hoisting needs both grippers".into());
        let layout = robot.layout().ok_or_else(no_grippers)?;
        let frames = &robot.mujoco().model().frames;
        let mut jaws = [String::new(), String::new()];
        for (name, side) in jaws.iter_mut().zip(Side::BOTH) {
            let arm = layout.arm(side).map_err(|_| no_grippers())?;
            *name = format!("{}_jaw_", frames[arm.gripper].name);
        }
        Ok(Self {
            slide: format!("{rope}_slide"),
            run: format!("{rope}_run"),
            jaws,
            last: 0.0,
            peak: 0.0,
            slipped: 0.0,
            hauled_alone: [0.0; 2],
        })
    }

    /// Takes in one tick.
    pub fn update(&mut self, robot: &SimRobot) {
        let Some(slide) = scene_joint(robot, &self.slide) else {
            return;
        };
        let contacts = &robot.ground_truth().contacts;
        let holding = self.jaws.each_ref().map(|jaws| {
            contacts.iter().any(|c| {
                c.involves(&self.run)
                    && c.shapes
                        .iter()
                        .any(|n| n.starts_with(jaws.as_str()) && n.ends_with("_pad"))
            })
        });
        let step = slide - self.last;
        if step > 0.0 && holding[0] != holding[1] {
            self.hauled_alone[usize::from(holding[1])] += step;
        }
        self.last = slide;
        self.peak = self.peak.max(slide);
        self.slipped = self.slipped.max(self.peak - slide);
    }
}

/// The measure's value and whether it meets its criterion, at the end of the run.
pub(super) fn evaluate(
    measure: Measure,
    robot: &SimRobot,
    scene: &Scene,
    tracked: &Tracked,
) -> Result<(f64, bool), ScenarioError> {
    Ok(match measure {
        Measure::DrawerOpen => {
            let open = scene_joint(robot, "drawer_slide").unwrap_or(f64::NAN);
            (open, open >= 0.10)
        }
        Measure::DoorOpen => {
            // The hinge opens towards negative angles.
            let open = -scene_joint(robot, "door_hinge").unwrap_or(f64::NAN);
            (open, open >= 30f64.to_radians())
        }
        Measure::ItemOut { front_x } => {
            let (p, _) = robot
                .mujoco()
                .body_pose("item")
                .unwrap_or((Vec3::repeat(f64::NAN), Mat3::identity()));
            let held = jaw_centre(robot).map_or(f64::NAN, |j| (p - j).norm());
            (held, held <= 0.025 && p.x <= front_x - 0.015 && p.z >= 0.05)
        }
        Measure::Carried => {
            let g = robot.ground_truth();
            let travelled = ((g.q[0] - tracked.start_xy[0]).powi(2)
                + (g.q[1] - tracked.start_xy[1]).powi(2))
            .sqrt();
            (
                tracked.farthest,
                tracked.farthest <= 0.025 && !tracked.dropped && travelled >= 0.5,
            )
        }
        Measure::BarLifted => {
            let (p, r) = robot
                .mujoco()
                .body_pose("bar")
                .unwrap_or((Vec3::repeat(f64::NAN), Mat3::identity()));
            let axis = r * Vec3::y();
            let off_axis = |c: Vec3| {
                let d = c - p;
                (d - axis * d.dot(&axis)).norm()
            };
            let held = Side::BOTH.map(|e| jaw_centre_of(robot, e).map_or(f64::INFINITY, off_axis));
            let on_hooks = robot
                .ground_truth()
                .contacts
                .iter()
                .any(|c| c.involves("hook") && c.involves("bar"));
            let lifted = p.z - BAR_REST_Z;
            tracing::info!(
                "bar lifted {:.1} mm, jaw centres {:.1} / {:.1} mm off its axis, on its hooks: {on_hooks}",
                lifted * 1e3,
                held[0] * 1e3,
                held[1] * 1e3
            );
            (
                lifted,
                lifted >= 0.03 && held.iter().all(|h| *h <= 0.025) && !on_hooks,
            )
        }
        Measure::Inserted { plug, socket } => inserted(robot, scene, plug, socket)?,
        Measure::ClothHeld { cloths } => {
            let held = cloths
                .iter()
                .filter(|(cloth, peg)| cloth_held(robot, cloth, peg))
                .count();
            (held as f64, held == cloths.len())
        }
        Measure::Poured { from, into } => {
            let share = poured(robot, scene, from, into)?;
            (share, share >= 0.8 && !tracked.spilled_on_robot)
        }
        Measure::Hoisted { rope } => {
            let missing = || ScenarioError::Measure(format!("no rope {rope} in the scene"));
            let r = scene.rope(rope).ok_or_else(missing)?;
            let (p, _) = robot
                .mujoco()
                .body_pose(&format!("{rope}_basket"))
                .ok_or_else(missing)?;
            let off_floor = p.z - r.basket_rest()[2];
            let t = tracked.rope.as_ref().ok_or_else(missing)?;
            tracing::info!(
                "basket {:.1} mm off the floor; hauled {:.1} mm by the right gripper alone, {:.1} mm by the left; slipped back at most {:.1} mm",
                off_floor * 1e3,
                t.hauled_alone[0] * 1e3,
                t.hauled_alone[1] * 1e3,
                t.slipped * 1e3
            );
            (
                off_floor,
                off_floor >= 0.10 && t.hauled_alone.iter().all(|h| *h >= 0.05) && t.slipped <= 0.02,
            )
        }
    })
}

/// [`Measure::Inserted`]: the plug's tip's depth in the socket, m, and whether the criterion
/// is met.
fn inserted(
    robot: &SimRobot,
    scene: &Scene,
    plug: &str,
    socket: &str,
) -> Result<(f64, bool), ScenarioError> {
    let missing = |what: &str| ScenarioError::Measure(format!("no {what} in the scene"));
    let hole = scene.socket(socket).ok_or_else(|| missing(socket))?;
    let object = scene.object(plug).ok_or_else(|| missing(plug))?;
    if object.size.len() != 3 {
        return Err(ScenarioError::Measure(format!(
            "the plug `{plug}` must be a box"
        )));
    }
    let (p, r) = robot
        .mujoco()
        .body_pose(plug)
        .ok_or_else(|| missing(plug))?;
    let (mouth, socket_r) = robot
        .mujoco()
        .body_pose(socket)
        .ok_or_else(|| missing(socket))?;
    let tip = p - r * Vec3::new(0.0, 0.0, object.size[2] / 2.0);
    let local = socket_r.transpose() * (tip - mouth);
    let clearance = (hole.hole[0].max(hole.hole[1]) - object.size[0].min(object.size[1])) / 2.0;
    let inside = local.y.abs() < hole.hole[0] / 2.0 && local.z.abs() < hole.hole[1] / 2.0;
    let held = robot
        .ground_truth()
        .contacts
        .iter()
        .any(|c| c.involves(plug) && c.shapes.iter().any(|n| n.ends_with("_pad")));
    tracing::info!(
        "plug tip {:.1} mm deep, {:.2} mm / {:.2} mm off the hole's axis (clearance {:.2} mm a side), in the jaws: {held}",
        local.x * 1e3,
        local.y * 1e3,
        local.z * 1e3,
        clearance * 1e3
    );
    Ok((
        local.x,
        local.x >= 0.01 && inside && clearance <= 0.001 && !held,
    ))
}

/// [`Measure::ClothHeld`] for one cloth: in the jaws, off its peg, not fallen.
fn cloth_held(robot: &SimRobot, cloth: &str, peg: &str) -> bool {
    let contacts = &robot.ground_truth().contacts;
    let touches = |what: &dyn Fn(&str) -> bool| {
        contacts
            .iter()
            .any(|c| c.shapes.iter().any(|n| n == cloth) && c.shapes.iter().any(|n| what(n)))
    };
    let in_jaws = touches(&|n: &str| n.ends_with("_pad"));
    let on_peg = touches(&|n: &str| n == peg);
    let lowest = robot.mujoco().flex_vertices(cloth).map_or(f64::NAN, |v| {
        v.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min)
    });
    tracing::info!("{cloth}: in the jaws {in_jaws}, on {peg} {on_peg}, lowest point {lowest:.3} m");
    in_jaws && !on_peg && lowest >= 0.5
}

/// [`Measure::Poured`]: the share of cup `from`'s balls inside cup `into` now.
fn poured(robot: &SimRobot, scene: &Scene, from: &str, into: &str) -> Result<f64, ScenarioError> {
    let missing = |what: &str| ScenarioError::Measure(format!("no cup {what} in the scene"));
    let source = scene.cup(from).ok_or_else(|| missing(from))?;
    let glass = scene.cup(into).ok_or_else(|| missing(into))?;
    let (base, r) = robot
        .mujoco()
        .body_pose(into)
        .ok_or_else(|| missing(into))?;
    let count = source.ball_positions().len();
    let inside = (0..count)
        .filter(|&k| {
            robot
                .mujoco()
                .body_pose(&source.ball_name(k))
                .is_some_and(|(p, _)| {
                    let local = r.transpose() * (p - base);
                    local.xy().norm() < glass.radius && local.z > 0.0 && local.z < glass.height
                })
        })
        .count();
    tracing::info!("{inside} of {count} balls in the {into}");
    Ok(inside as f64 / count.max(1) as f64)
}
