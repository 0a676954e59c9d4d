//! MJCF for a locoman model. Written by hand because MuJoCo's own URDF import merges and renames
//! bodies by its own rules and adds no free joint; this keeps bodies, joint order and frames
//! identical to `locoman_model::Model`, so states map one to one.

use locoman_model::spatial::{matrix_to_quat_xyzw, Se3};
use locoman_model::{FrameIndex, FrameKind, JointIndex, JointKind, Model, RobotLayout, Shape};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;

/// MuJoCo's integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Semi-implicit Euler.
    Euler,
    /// Implicit in velocity for damping and actuators (MuJoCo's recommended default).
    ImplicitFast,
    /// Fourth-order Runge–Kutta (energy tests).
    Rk4,
}

/// What to put into the MJCF besides the robot's bodies and joints.
#[derive(Debug, Clone, PartialEq)]
pub struct MjcfOptions {
    /// Physics time step, s.
    pub timestep: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Add the URDF collision shapes as geoms (meshes are skipped).
    pub collision_geoms: bool,
    /// Add a ground plane at z = 0 with this friction coefficient, which the robot's collision
    /// shapes (not the jaw pads) get too, so that it is the robot–floor coefficient.
    pub floor_friction: Option<f64>,
    /// Contacts on (they are off for pure rigid-body comparisons).
    pub contacts: bool,
    /// A torque motor on every 1-DoF joint, limited to the joint's effort limit.
    pub actuators: bool,
    /// Two actuated slide jaws on each gripper of the layout (sim-only DoFs, see [`JAW_TRAVEL`]).
    pub gripper_jaws: bool,
    /// IMU (orientation, gyro, accelerometer) at the root body and touch sensors at the feet.
    pub sensors: bool,
    /// Rotor armature added to every 1-DoF joint, kg·m².
    pub armature: f64,
    /// Per joint (by [`locoman_model::JointIndex`], 0 the universe; missing entries: none), armature (kg·m²) and Coulomb friction
    /// (N·m) on top of [`Self::armature`]: the actuator model's.
    pub joint_dynamics: Vec<JointDynamics>,
    /// Each jaw finger's position actuator.
    pub jaw_actuator: JawActuator,
    /// Extra MJCF for the world body (scene objects).
    pub world_extra: String,
    /// Extra top-level MJCF sections (the scene's tendons).
    pub sections_extra: String,
    /// Have MuJoCo compute the potential and kinetic energy every step (`mjData.energy`; off
    /// by default: nothing in a run reads it, and it costs about 3 % of a step).
    pub energy: bool,
    /// Robot body pairs (MuJoCo body names) never tested for contact: pairs that cannot touch
    /// within the joint ranges ([`crate::self_collision`]).
    pub excluded_body_pairs: Vec<(String, String)>,
}

/// A jaw finger's position actuator in MuJoCo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawActuator {
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N·s/m.
    pub damping: f64,
    /// Force limit, N.
    pub force: f64,
    /// How far beyond the end of its travel a finger's target goes when the jaws are commanded
    /// closed (0 rad), m: 0 for a gripper whose closed command is its end stop; a servo gripper's
    /// closed goal is where its fingers meet, [`JAW_STOP_GAP`]` / 2` past the simulated stop, so
    /// that what they hold is squeezed by the servo's position loop (up to `force`) instead of
    /// by a finger that barely reaches its target. The commanded opening runs linearly from
    /// `−closing_overdrive` at 0 rad to [`JAW_TRAVEL`] at [`JAW_MAX_ANGLE`].
    pub closing_overdrive: f64,
}

/// The jaw fingers' actuator of the ideal model: 200 N/m, no damping of its own, at most 8 N,
/// closed at the end stop.
pub const IDEAL_JAW_ACTUATOR: JawActuator = JawActuator {
    stiffness: 200.0,
    damping: 0.0,
    force: 8.0,
    closing_overdrive: 0.0,
};

impl JawActuator {
    /// The finger opening, m, that a jaw command of `angle` rad asks for (see
    /// [`Self::closing_overdrive`]); `angle` clamped to `[0, JAW_MAX_ANGLE]`.
    pub fn target_opening(&self, angle: f64) -> f64 {
        let fraction = (angle / JAW_MAX_ANGLE).clamp(0.0, 1.0);
        fraction * (JAW_TRAVEL + self.closing_overdrive) - self.closing_overdrive
    }

    /// The jaw angle, rad, that a finger opening of `opening` m reads as: the inverse of
    /// [`Self::target_opening`], so that free fingers read what they were commanded, and
    /// fingers stopped short of their goal (on what they hold, or on their stop: with a
    /// closing overdrive, closed empty jaws read slightly open) read where they are.
    pub fn angle_of_opening(&self, opening: f64) -> f64 {
        (opening + self.closing_overdrive) / (JAW_TRAVEL + self.closing_overdrive) * JAW_MAX_ANGLE
    }
}

/// Finger travel per radian of the jaw servo, m/rad: [`JAW_TRAVEL`] over [`JAW_MAX_ANGLE`].
pub const FINGER_PER_JAW_RAD: f64 = JAW_TRAVEL / JAW_MAX_ANGLE;

/// A joint's actuator-side dynamics in MuJoCo.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointDynamics {
    /// Armature (reflected rotor inertia), kg·m².
    pub armature: f64,
    /// Coulomb friction (MuJoCo's `frictionloss`), N·m.
    pub friction: f64,
}

impl Default for MjcfOptions {
    fn default() -> Self {
        Self {
            timestep: 0.0005,
            integrator: Integrator::ImplicitFast,
            collision_geoms: true,
            floor_friction: Some(1.0),
            contacts: true,
            actuators: true,
            gripper_jaws: true,
            sensors: true,
            armature: 0.0,
            joint_dynamics: Vec::new(),
            jaw_actuator: IDEAL_JAW_ACTUATOR,
            world_extra: String::new(),
            sections_extra: String::new(),
            energy: false,
            excluded_body_pairs: Vec::new(),
        }
    }
}

impl MjcfOptions {
    /// Bodies and joints only: no geoms, contacts, actuators, jaws or sensors (for comparing
    /// rigid-body dynamics).
    pub fn rigid_body_only() -> Self {
        Self {
            collision_geoms: false,
            floor_friction: None,
            contacts: false,
            actuators: false,
            gripper_jaws: false,
            sensors: false,
            ..Self::default()
        }
    }
}

/// Travel of each simulated jaw finger from closed to fully open, m.
pub const JAW_TRAVEL: f64 = 0.03;
/// Largest jaw servo angle (fully open), rad; the jaw finger opening is proportional to it.
pub const JAW_MAX_ANGLE: f64 = 0.7;
/// Where the simulated jaws close, along the gripper frame's z axis, m: just beyond the gripper
/// point, away from the arm (the gripper housing occupies `z ∈ [0, 0.045]`).
pub const JAW_CENTRE_Z: f64 = -0.016;
/// The gap between the two fingers' pads at the end of their travel (jaws closed), m: they stop
/// short of meeting, which keeps MuJoCo's flex cloth from being squeezed through the pads
/// (docs/experiments.md, `socks`).
pub const JAW_STOP_GAP: f64 = 0.012;

/// Names of the jaw joints of a gripper body (`<eef>_jaw_a`, `<eef>_jaw_b`); each finger's
/// body has its joint's name.
pub fn jaw_joint_names(eef: &str) -> [String; 2] {
    [format!("{eef}_jaw_a"), format!("{eef}_jaw_b")]
}

/// The gripper body whose jaw finger `name` is (see [`jaw_joint_names`]), if it is one.
pub fn jaw_finger_gripper(name: &str) -> Option<&str> {
    name.strip_suffix("_jaw_a")
        .or_else(|| name.strip_suffix("_jaw_b"))
}

/// Name of the touch sensor of a foot.
pub fn foot_sensor_name(foot: &str) -> String {
    format!("{foot}_touch")
}

fn vec3(v: &[f64]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn pose_attrs(p: &Se3) -> String {
    let [x, y, z, w] = matrix_to_quat_xyzw(&p.rotation);
    format!(
        r#"pos="{}" quat="{w} {x} {y} {z}""#,
        vec3(p.translation.as_slice())
    )
}

/// What the MJCF writer's recursion reads: the model, its limb frames, the options, and the
/// robot bodies' contact classes when the excluded pairs are written as bitmasks.
struct Writer<'a> {
    model: &'a Model,
    limbs: LimbFrames,
    options: &'a MjcfOptions,
    classes: Option<BTreeMap<String, u32>>,
}

impl Writer<'_> {
    /// ` contype=".." conaffinity=".."` for a geom of robot body `body`, or nothing. Class bits
    /// `S` as contype `S | 1` and conaffinity `S`: two robot geoms collide when their classes
    /// meet; against the floor and scene (contype 1, conaffinity 1 or their own bits) as before.
    fn contact_attrs(&self, body: &str) -> String {
        match self.classes.as_ref().and_then(|c| c.get(body)) {
            Some(s) => format!(r#" contype="{}" conaffinity="{s}""#, s | 1),
            None => String::new(),
        }
    }
}

/// The robot bodies that carry geoms (in MJCF order), each with the body MuJoCo takes as its
/// parent for its parent–child filter (the jaw fingers': their gripper's body).
fn geom_bodies(
    model: &Model,
    limbs: &LimbFrames,
    options: &MjcfOptions,
) -> Vec<(String, Option<String>)> {
    let mut out = Vec::new();
    for (k, j) in model.joints.iter().enumerate() {
        let joint = k + 1;
        let has_geoms = options.collision_geoms
            && model
                .collisions
                .iter()
                .any(|c| c.parent_joint == joint && !matches!(c.shape, Shape::Mesh { .. }));
        if has_geoms {
            let parent = (j.parent != 0).then(|| body_name(model, j.parent));
            out.push((body_name(model, joint), parent));
        }
    }
    if options.gripper_jaws {
        for &g in &limbs.grippers {
            let f = &model.frames[g];
            for finger in jaw_joint_names(&f.name) {
                out.push((finger, Some(body_name(model, f.parent_joint))));
            }
        }
    }
    out
}

/// The contact classes of the robot's bodies that exclude `options.excluded_body_pairs`
/// ([`crate::self_collision::contact_classes`]); `None` when nothing is excluded or the pairs
/// need more class bits than there are (then `<exclude>` entries are written).
fn contact_classes(
    model: &Model,
    limbs: &LimbFrames,
    options: &MjcfOptions,
) -> Option<BTreeMap<String, u32>> {
    if options.excluded_body_pairs.is_empty() || !options.collision_geoms {
        return None;
    }
    let bodies = geom_bodies(model, limbs, options);
    let index = |name: &str| bodies.iter().position(|(b, _)| b == name);
    let related = |a: usize, b: usize| {
        let child_of = |c: usize, p: usize| bodies[c].1.as_deref() == Some(bodies[p].0.as_str());
        child_of(a, b) || child_of(b, a)
    };
    let mut excluded = BTreeSet::new();
    for (a, b) in &options.excluded_body_pairs {
        if let (Some(a), Some(b)) = (index(a), index(b)) {
            excluded.insert((a.min(b), a.max(b)));
        }
    }
    let classes = crate::self_collision::contact_classes(bodies.len(), related, |a, b| {
        excluded.contains(&(a.min(b), a.max(b)))
    })?;
    Some(bodies.into_iter().map(|(b, _)| b).zip(classes).collect())
}

/// The model's foot and gripper frames (from its layout; none for a model without one).
struct LimbFrames {
    feet: Vec<FrameIndex>,
    grippers: Vec<FrameIndex>,
}

impl LimbFrames {
    fn of(model: &Model) -> Self {
        let layout = RobotLayout::from_model(model).ok();
        Self {
            feet: layout
                .as_ref()
                .map(|l| l.feet().to_vec())
                .unwrap_or_default(),
            grippers: layout
                .as_ref()
                .and_then(|l| l.grippers().ok())
                .map(|g| g.to_vec())
                .unwrap_or_default(),
        }
    }
}

/// Sites and sim-only jaw bodies attached to a joint body: the IMU at the free flyer, touch
/// sites at the layout's foot frames, two jaws at its gripper frames.
fn extras(w: &Writer<'_>, joint: JointIndex, out: &mut String, indent: usize) {
    let (model, limbs, options) = (w.model, &w.limbs, w.options);
    let pad = " ".repeat(indent);
    if options.sensors && model.joint(joint).kind == JointKind::FreeFlyer {
        let _ = writeln!(out, r#"{pad}<site name="imu" pos="0 0 0" size="0.01"/>"#);
    }
    for (k, f) in model
        .frames
        .iter()
        .enumerate()
        .filter(|(_, f)| f.parent_joint == joint && f.kind == FrameKind::Body)
    {
        if options.sensors && limbs.feet.contains(&k) {
            let radius = model
                .collisions
                .iter()
                .find_map(|c| match (&c.shape, c.link == f.name) {
                    (Shape::Sphere { radius }, true) => Some(*radius),
                    _ => None,
                })
                .unwrap_or(0.02);
            let _ = writeln!(
                out,
                r#"{pad}<site name="{}" type="sphere" size="{}" {}/>"#,
                foot_sensor_name(&f.name),
                radius * 1.05,
                pose_attrs(&f.placement)
            );
        }
        if options.gripper_jaws && limbs.grippers.contains(&k) {
            // Two fingers facing each other along the gripper's x axis, centred at
            // JAW_CENTRE_Z (beyond the gripper point, clear of the gripper housing).
            let [a, b] = jaw_joint_names(&f.name);
            let _ = writeln!(
                out,
                r#"{pad}<body name="{}_jaws" {}>"#,
                f.name,
                pose_attrs(&f.placement)
            );
            for (name, sign) in [(a, 1.0), (b, -1.0)] {
                let _ = writeln!(
                    out,
                    r#"{pad}  <body name="{name}" pos="{} 0 {JAW_CENTRE_Z}">"#,
                    sign * JAW_STOP_GAP / 2.0
                );
                let _ = writeln!(
                    out,
                    r#"{pad}    <joint name="{name}" type="slide" axis="{sign} 0 0" range="0 {JAW_TRAVEL}" damping="1" armature="0.001"/>"#
                );
                let _ = writeln!(
                    out,
                    r#"{pad}    <inertial pos="{} 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>"#,
                    sign * 0.004
                );
                let _ = writeln!(
                    out,
                    r#"{pad}    <geom name="{name}_pad" type="box" size="0.004 0.012 0.015" pos="{} 0 0" friction="1.5 0.02 0.001" condim="4"{}/>"#,
                    sign * 0.004,
                    w.contact_attrs(&name)
                );
                let _ = writeln!(out, "{pad}  </body>");
            }
            let _ = writeln!(out, "{pad}</body>");
        }
    }
}

/// The name of the body a joint carries: its first link (the URDF child link).
/// The MJCF body name of the body joint `joint` carries (its first link).
pub(crate) fn body_name(model: &Model, joint: JointIndex) -> String {
    model
        .frames
        .iter()
        .find(|f| f.parent_joint == joint && f.kind == FrameKind::Body)
        .map(|f| f.name.clone())
        .unwrap_or_else(|| format!("body_{joint}"))
}

fn geoms(w: &Writer<'_>, joint: JointIndex, out: &mut String, indent: usize) {
    let (model, options) = (w.model, w.options);
    let pad = " ".repeat(indent);
    // The universe's geoms are the world's (a welded base), not a robot body's.
    let contact = if joint == 0 {
        String::new()
    } else {
        w.contact_attrs(&body_name(model, joint))
    };
    for (k, c) in model
        .collisions
        .iter()
        .enumerate()
        .filter(|(_, c)| c.parent_joint == joint)
    {
        let (kind, size) = match &c.shape {
            Shape::Box { size } => (
                "box",
                format!("{} {} {}", size[0] / 2.0, size[1] / 2.0, size[2] / 2.0),
            ),
            Shape::Cylinder { radius, length } => {
                ("cylinder", format!("{radius} {}", length / 2.0))
            }
            Shape::Capsule { radius, length } => ("capsule", format!("{radius} {}", length / 2.0)),
            Shape::Sphere { radius } => ("sphere", format!("{radius}")),
            Shape::Mesh { .. } => continue,
        };
        // The robot's shapes carry the floor's friction: MuJoCo takes the larger coefficient of
        // a contact pair, so with its default 1.0 on the feet a floor below 1.0 had no effect.
        // (The jaw pads keep their own; objects keep theirs against the floor and the robot.)
        let friction = options
            .floor_friction
            .map(|mu| format!(r#" friction="{mu} 0.005 0.0001""#))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            r#"{pad}<geom name="{}_collision_{k}" type="{kind}" size="{size}"{friction}{contact} {}/>"#,
            c.link,
            pose_attrs(&c.placement)
        );
    }
}

fn body(w: &Writer<'_>, joint: JointIndex, out: &mut String, indent: usize) {
    let (model, options) = (w.model, w.options);
    let pad = " ".repeat(indent);
    let j = model.joint(joint);
    let placement = if j.kind == JointKind::FreeFlyer {
        Se3::identity()
    } else {
        j.placement
    };
    let _ = writeln!(
        out,
        r#"{pad}<body name="{}" {}>"#,
        body_name(model, joint),
        pose_attrs(&placement)
    );
    let pad2 = " ".repeat(indent + 2);
    match j.kind {
        JointKind::FreeFlyer => {
            let _ = writeln!(out, r#"{pad2}<freejoint name="{}"/>"#, j.name);
        }
        JointKind::Revolute { axis, .. } | JointKind::Prismatic { axis } => {
            let (kind, bounded) = match j.kind {
                JointKind::Revolute { bounded, .. } => ("hinge", bounded),
                _ => ("slide", true),
            };
            let range = if bounded && j.limits.lower.is_finite() && j.limits.upper.is_finite() {
                format!(r#" range="{} {}""#, j.limits.lower, j.limits.upper)
            } else {
                String::new()
            };
            let extra = options
                .joint_dynamics
                .get(joint)
                .copied()
                .unwrap_or_default();
            let friction = if extra.friction > 0.0 {
                format!(r#" frictionloss="{}""#, extra.friction)
            } else {
                String::new()
            };
            let _ = writeln!(
                out,
                r#"{pad2}<joint name="{}" type="{kind}" axis="{}"{range} armature="{}"{friction}/>"#,
                j.name,
                vec3(axis.as_slice()),
                options.armature + extra.armature
            );
        }
    }
    let i = &j.inertia;
    let m = &i.inertia_com;
    let _ = writeln!(
        out,
        r#"{pad2}<inertial pos="{}" mass="{}" fullinertia="{} {} {} {} {} {}"/>"#,
        vec3(i.com.as_slice()),
        i.mass,
        m[(0, 0)],
        m[(1, 1)],
        m[(2, 2)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 2)]
    );
    if options.collision_geoms {
        geoms(w, joint, out, indent + 2);
    }
    extras(w, joint, out, indent + 2);
    for (k, child) in model.joints.iter().enumerate() {
        if child.parent == joint {
            body(w, k + 1, out, indent + 2);
        }
    }
    let _ = writeln!(out, "{pad}</body>");
}

/// MJCF text for `model`: bodies in the model's joint order (so MuJoCo's DoFs come in the same
/// order as ours), exact inertias (`inertiafromgeom="false"`), radians.
pub fn model_to_mjcf(model: &Model, options: &MjcfOptions) -> String {
    let mut out = String::new();
    let limbs = LimbFrames::of(model);
    let classes = contact_classes(model, &limbs, options);
    let writer = Writer {
        model,
        limbs,
        options,
        classes,
    };
    let limbs = &writer.limbs;
    let _ = writeln!(out, r#"<mujoco model="{}">"#, model.name);
    let _ = writeln!(
        out,
        r#"  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>"#
    );
    let g = model.gravity;
    let contact = if options.contacts {
        "enable"
    } else {
        "disable"
    };
    let integrator = match options.integrator {
        Integrator::Euler => "Euler",
        Integrator::ImplicitFast => "implicitfast",
        Integrator::Rk4 => "RK4",
    };
    let energy = if options.energy { "enable" } else { "disable" };
    let _ = writeln!(
        out,
        r#"  <option timestep="{}" gravity="{} {} {}" integrator="{integrator}" cone="elliptic" impratio="10"><flag contact="{contact}" energy="{energy}"/></option>"#,
        options.timestep, g.x, g.y, g.z
    );
    let _ = writeln!(out, "  <worldbody>");
    if let Some(mu) = options.floor_friction {
        let _ = writeln!(
            out,
            r#"    <geom name="floor" type="plane" size="0 0 0.05" friction="{mu} 0.005 0.0001"/>"#
        );
    }
    if options.collision_geoms {
        geoms(&writer, 0, &mut out, 4);
    }
    for (k, j) in model.joints.iter().enumerate() {
        if j.parent == 0 {
            body(&writer, k + 1, &mut out, 4);
        }
    }
    out.push_str(&options.world_extra);
    let _ = writeln!(out, "  </worldbody>");
    out.push_str(&options.sections_extra);
    if !options.excluded_body_pairs.is_empty() && writer.classes.is_none() {
        let _ = writeln!(out, "  <contact>");
        let emitted = |name: &str| options.gripper_jaws || jaw_finger_gripper(name).is_none();
        for (a, b) in &options.excluded_body_pairs {
            if emitted(a) && emitted(b) {
                let _ = writeln!(out, r#"    <exclude body1="{a}" body2="{b}"/>"#);
            }
        }
        let _ = writeln!(out, "  </contact>");
    }
    if options.actuators || options.gripper_jaws {
        let _ = writeln!(out, "  <actuator>");
        if options.actuators {
            for j in model.actuated_joints() {
                let effort = if j.limits.effort.is_finite() && j.limits.effort > 0.0 {
                    j.limits.effort
                } else {
                    1e3
                };
                let _ = writeln!(
                    out,
                    r#"    <motor name="{}" joint="{}" ctrlrange="{} {}"/>"#,
                    j.name, j.name, -effort, effort
                );
            }
        }
        if options.gripper_jaws {
            for &g in &limbs.grippers {
                for name in jaw_joint_names(&model.frames[g].name) {
                    let _ = writeln!(
                        out,
                        r#"    <position name="{name}" joint="{name}" kp="{kp}" kv="{kv}" ctrlrange="{lo} {JAW_TRAVEL}" forcerange="-{force} {force}"/>"#,
                        lo = -options.jaw_actuator.closing_overdrive,
                        kp = options.jaw_actuator.stiffness,
                        kv = options.jaw_actuator.damping,
                        force = options.jaw_actuator.force
                    );
                }
            }
        }
        let _ = writeln!(out, "  </actuator>");
    }
    if options.sensors && !model.free_flyers.is_empty() {
        let _ = writeln!(out, "  <sensor>");
        let _ = writeln!(
            out,
            r#"    <framequat name="imu_quat" objtype="site" objname="imu"/>"#
        );
        let _ = writeln!(out, r#"    <gyro name="imu_gyro" site="imu"/>"#);
        let _ = writeln!(out, r#"    <accelerometer name="imu_acc" site="imu"/>"#);
        for &foot in &limbs.feet {
            let name = foot_sensor_name(&model.frames[foot].name);
            let _ = writeln!(out, r#"    <touch name="{name}" site="{name}"/>"#);
        }
        let _ = writeln!(out, "  </sensor>");
    }
    let _ = writeln!(out, "</mujoco>");
    out
}
