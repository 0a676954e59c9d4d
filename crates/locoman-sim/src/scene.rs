//! Scenes in TOML: the floor, static obstacles (the paper's "bed" and "cabinet"), graspable
//! objects, a sliding drawer and a swing-door cabinet. Unknown keys and impossible values are
//! errors that name them.
//!
//! ```toml
//! [floor]
//! friction = 1.0          # the robot–floor coefficient
//!
//! [[obstacle]]            # static box; size = full side lengths, m
//! name = "bed_top"
//! size = [0.6, 0.8, 0.04]
//! pos = [0.6, 0.0, 0.27]
//! rpy = [0.0, 0.0, 0.0]   # optional
//!
//! [[object]]              # free body; box: size = [x, y, z]; cylinder: [radius, length]; sphere: [radius]
//! name = "cube"
//! shape = "box"
//! size = [0.03, 0.03, 0.03]
//! mass = 0.05
//! pos = [0.4, 0.0, 0.015]
//! friction = 1.0          # optional
//!
//! [[drawer]]              # cabinet with a drawer sliding out along −x of the cabinet
//! name = "drawer"
//! pos = [0.8, 0.0, 0.15]
//! size = [0.3, 0.4, 0.3]
//! travel = 0.2
//! damping = 2.0           # N·s/m
//!
//! [[door]]                # cabinet with a door hinged on its front-left edge
//! name = "door"
//! pos = [0.8, 0.6, 0.2]
//! size = [0.3, 0.4, 0.4]
//! damping = 0.2           # N·m·s/rad
//! mass = 0.3              # optional, kg
//!
//! [[socket]]              # wall-mounted block with a rectangular hole in its front (−x) face
//! name = "socket"
//! pos = [0.45, -0.15, 0.2] # the hole's mouth, centre, m
//! hole = [0.0216, 0.0216] # full width (y) and height (z), m
//! depth = 0.035           # m, along +x
//! block = [0.08, 0.08]    # optional: the block's full width and height, m
//!
//! [[cup]]                 # an open cup: a disc bottom and 16 wall staves
//! name = "cup"
//! pos = [0.4, 0.0, 0.0]   # the centre of its bottom's underside, m
//! radius = 0.025          # inside, m
//! height = 0.06           # m
//! wall = 0.003            # optional, m
//! mass = 0.04             # kg (a free cup)
//! fixed = false           # optional: true makes it part of the scene (a target cup)
//! content = { count = 12, radius = 0.006, mass = 0.002 }  # optional: balls inside
//!
//! [[cloth]]               # a cloth (MuJoCo flex): a grid of vertices lying flat at first
//! name = "sock"
//! pos = [0.3, -0.16, 0.95] # the grid's centre, m
//! count = [16, 5]         # vertices along x and y
//! spacing = 0.01          # m between neighbours
//! radius = 0.004          # optional: each vertex's collision radius, m
//! mass = 0.05             # kg, the whole cloth
//!
//! [[rope]]                # a rope over a pulley hoisting a basket off the floor
//! name = "rope"
//! pos = [0.28, 0.0, 0.935] # centre of the run the grippers take, m; it lies along y
//! length = 0.8            # the run's length, m
//! radius = 0.0125         # optional, m
//! pulley = [0.28, -0.55, 0.935] # the rope leaves the run's −y end, turns here, hangs down
//! basket = { size = [0.16, 0.16, 0.12], mass = 0.25 } # stands on the floor under the pulley
//! friction = 0.2          # optional: the pulley's and eyelets' friction on the rope, N
//! ```

use crate::mujoco::SimError;
use locoman_model::spatial::{matrix_to_quat_xyzw, rpy_to_matrix};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Floor {
    /// Sliding friction coefficient of the floor, and of the robot's collision shapes, so that
    /// it is the robot–floor coefficient (MuJoCo takes the larger of a pair; an object on the
    /// floor gets the larger of its own and this).
    pub friction: f64,
}

impl Default for Floor {
    /// Friction 1.0: rubber feet on a dry floor, and what every scene ran on while the robot's
    /// shapes kept MuJoCo's default 1.0 whatever the floor said.
    fn default() -> Self {
        Self { friction: 1.0 }
    }
}

/// A static box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Unique name.
    pub name: String,
    /// Full side lengths, m.
    pub size: [f64; 3],
    /// Centre, m (world).
    pub pos: [f64; 3],
    /// Orientation, rad (roll, pitch, yaw).
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// Shape of a graspable object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectShape {
    /// `size = [x, y, z]` full side lengths.
    Box,
    /// `size = [radius, length]`, axis along z.
    Cylinder,
    /// `size = [radius]`.
    Sphere,
}

/// A free rigid body that can be pushed or grasped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Unique name (the MuJoCo body and free joint are called this).
    pub name: String,
    /// Shape.
    pub shape: ObjectShape,
    /// Dimensions, m (see [`ObjectShape`]).
    pub size: Vec<f64>,
    /// Mass, kg.
    pub mass: f64,
    /// Initial centre, m.
    pub pos: [f64; 3],
    /// Initial orientation, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Sliding friction coefficient.
    #[serde(default = "one")]
    pub friction: f64,
}

fn one() -> f64 {
    1.0
}

/// A cabinet with a drawer on a damped slide joint and a handle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drawer {
    /// Unique name (joint `<name>_slide`).
    pub name: String,
    /// Cabinet centre, m; its front faces −x.
    pub pos: [f64; 3],
    /// Cabinet outer full sizes, m.
    pub size: [f64; 3],
    /// How far the drawer slides out, m.
    pub travel: f64,
    /// Slide damping, N·s/m.
    pub damping: f64,
}

/// A cabinet whose door swings on a damped hinge, with a handle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Door {
    /// Unique name (joint `<name>_hinge`).
    pub name: String,
    /// Cabinet centre, m; its front faces −x.
    pub pos: [f64; 3],
    /// Cabinet outer full sizes, m.
    pub size: [f64; 3],
    /// Hinge damping, N·m·s/rad.
    pub damping: f64,
    /// The door's mass, kg (its inertia scales with it).
    #[serde(default = "door_mass")]
    pub mass: f64,
}

fn door_mass() -> f64 {
    0.3
}

/// A wall-mounted socket: a block whose front face (facing −x) has a rectangular hole, closed
/// at its back, for a plug pushed in along +x. The MuJoCo body `<name>` sits at the centre of
/// the hole's mouth, axes along the world's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Socket {
    /// Unique name (the MuJoCo body; its walls are `<name>_top`, `_bottom`, `_left`, `_right`,
    /// `_back`).
    pub name: String,
    /// Centre of the hole's mouth on the front face, m (world).
    pub pos: [f64; 3],
    /// The hole's full width (y) and height (z), m.
    pub hole: [f64; 2],
    /// The hole's depth along +x, m.
    pub depth: f64,
    /// The block's full width (y) and height (z), m; each more than the hole's.
    #[serde(default = "socket_block")]
    pub block: [f64; 2],
}

fn socket_block() -> [f64; 2] {
    [0.08, 0.08]
}

/// Balls filling a cup: `count` free spheres (`<cup>_ball_<k>`), stacked in layers inside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CupContent {
    /// How many.
    pub count: usize,
    /// Each one's radius, m.
    pub radius: f64,
    /// Each one's mass, kg.
    pub mass: f64,
}

/// An open cup: a disc bottom and [`CUP_STAVES`] wall staves around it; free (a body with a
/// free joint `<name>`) or fixed in the scene, and optionally filled with balls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cup {
    /// Unique name (the MuJoCo body, and its free joint).
    pub name: String,
    /// Centre of the bottom's underside, m (world); the cup's axis is the world's z.
    pub pos: [f64; 3],
    /// Inner radius, m.
    pub radius: f64,
    /// Outside height, m.
    pub height: f64,
    /// Wall and bottom thickness, m.
    #[serde(default = "cup_wall")]
    pub wall: f64,
    /// Mass, kg (of a free cup; its content not included).
    #[serde(default = "cup_mass")]
    pub mass: f64,
    /// Part of the scene (a target cup), not a free body.
    #[serde(default)]
    pub fixed: bool,
    /// Balls inside.
    #[serde(default)]
    pub content: Option<CupContent>,
}

fn cup_wall() -> f64 {
    0.003
}

fn cup_mass() -> f64 {
    0.04
}

/// How many staves make a cup's wall.
pub const CUP_STAVES: usize = 16;

impl Cup {
    /// The name of ball `k` of its content.
    pub fn ball_name(&self, k: usize) -> String {
        format!("{}_ball_{k}", self.name)
    }

    /// Where its balls start, in the cup's frame (origin at the bottom's underside centre,
    /// z up), m: layers of up to four balls in a square around the axis, from the bottom up.
    pub fn ball_positions(&self) -> Vec<[f64; 3]> {
        let Some(c) = self.content else {
            return Vec::new();
        };
        let d = 1.02 * c.radius;
        (0..c.count)
            .map(|k| {
                let (layer, slot) = (k / 4, k % 4);
                let (sx, sy) = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)][slot];
                [
                    sx * d,
                    sy * d,
                    self.wall + c.radius * (1.02 + 2.04 * layer as f64),
                ]
            })
            .collect()
    }
}

/// A cloth: a MuJoCo flex grid (`flexcomp`) of `count` vertices `spacing` apart, lying flat
/// (in the world's x–y plane) at first, its edges held at their lengths by equality
/// constraints (inextensible, free to bend), colliding through its vertices' spheres with
/// stiffer contacts than MuJoCo's default, not with itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cloth {
    /// Unique name (the MuJoCo flex).
    pub name: String,
    /// The grid's centre, m (world).
    pub pos: [f64; 3],
    /// Vertices along x and along y (each 2–40).
    pub count: [usize; 2],
    /// Distance between neighbouring vertices, m.
    pub spacing: f64,
    /// Each vertex's collision radius, m.
    #[serde(default = "cloth_radius")]
    pub radius: f64,
    /// The whole cloth's mass, kg.
    pub mass: f64,
}

fn cloth_radius() -> f64 {
    0.004
}

/// A rope over a pulley, hoisting a basket (paper Fig. 10a). The grippers take it on its run:
/// the stretch between two guide eyelets, horizontal along y, which in this model is a stiff
/// rod (the body `<name>`) sliding along its own axis on the joint `<name>_slide` (m, positive
/// hauls the rope in, towards +y). From the run's −y end the rope (the spatial tendon `<name>`,
/// inextensible: a length limit) runs to the pulley and hangs straight down to the bail of the
/// basket (the free body `<name>_basket`), 5 cm above its rim. Let go, the basket's weight
/// pulls the run back until the basket rests on the floor again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rope {
    /// Unique name (the run's body and the tendon; `<name>_basket`, `<name>_slide`).
    pub name: String,
    /// Centre of the run at rest, m (world).
    pub pos: [f64; 3],
    /// The run's length, m.
    pub length: f64,
    /// The rope's radius, m.
    #[serde(default = "rope_radius")]
    pub radius: f64,
    /// Where the rope turns down to the basket, m (world): beyond the run's −y end, above the
    /// basket's bail.
    pub pulley: [f64; 3],
    /// The load.
    pub basket: Basket,
    /// Coulomb friction the rope meets when hauled (the pulley and the eyelets), N.
    #[serde(default = "rope_friction")]
    pub friction: f64,
}

/// The load a [`Rope`] hoists: an open box standing on the floor under the pulley.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Basket {
    /// Full outer sizes x, y, z, m.
    pub size: [f64; 3],
    /// Mass, kg.
    pub mass: f64,
}

fn rope_radius() -> f64 {
    0.0125
}

fn rope_friction() -> f64 {
    0.2
}

/// Height of a rope's bail above its basket's rim, m.
const BAIL_HEIGHT: f64 = 0.05;

/// How far a rope's tendon is longer than the path it starts on, m.
const ROPE_SLACK: f64 = 0.005;

impl Rope {
    /// The basket's centre at rest (on the floor under the pulley), m (world).
    pub fn basket_rest(&self) -> [f64; 3] {
        [self.pulley[0], self.pulley[1], self.basket.size[2] / 2.0]
    }

    /// The bail's height at rest, m.
    fn bail_rest_z(&self) -> f64 {
        self.basket.size[2] + BAIL_HEIGHT
    }

    /// How far the run can be hauled in, m: until the bail is 5 cm under the pulley, or the
    /// run's −y end reaches where its +y end started.
    pub fn travel(&self) -> f64 {
        (self.pulley[2] - self.bail_rest_z() - 0.05).min(self.length)
    }

    /// The rope's path now: the run's −y end, the pulley and the bail (world, m), from the
    /// poses of the run's body `<name>` and of the basket `<name>_basket` (position, rotation).
    pub fn path(
        &self,
        run: (nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>),
        basket: (nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>),
    ) -> [nalgebra::Vector3<f64>; 3] {
        let end = run.0 + run.1 * nalgebra::Vector3::new(0.0, -self.length / 2.0, 0.0);
        let bail = basket.0
            + basket.1 * nalgebra::Vector3::new(0.0, 0.0, self.basket.size[2] / 2.0 + BAIL_HEIGHT);
        [end, nalgebra::Vector3::from(self.pulley), bail]
    }

    /// The rope's length from the run's −y end over the pulley to the bail, m, at rest.
    fn rest_length(&self) -> f64 {
        let end = [self.pos[0], self.pos[1] - self.length / 2.0, self.pos[2]];
        let bail = [self.pulley[0], self.pulley[1], self.bail_rest_z()];
        let d = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        d(end, self.pulley) + d(self.pulley, bail)
    }
}

/// Thickness of a socket's back wall, m.
const SOCKET_BACK: f64 = 0.01;

/// A whole scene. Every table is optional; an empty file is a flat floor.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The ground.
    #[serde(default)]
    pub floor: Floor,
    /// Static boxes.
    #[serde(default, rename = "obstacle")]
    pub obstacles: Vec<Obstacle>,
    /// Free objects.
    #[serde(default, rename = "object")]
    pub objects: Vec<Object>,
    /// Drawers.
    #[serde(default, rename = "drawer")]
    pub drawers: Vec<Drawer>,
    /// Doors.
    #[serde(default, rename = "door")]
    pub doors: Vec<Door>,
    /// Sockets.
    #[serde(default, rename = "socket")]
    pub sockets: Vec<Socket>,
    /// Cups.
    #[serde(default, rename = "cup")]
    pub cups: Vec<Cup>,
    /// Cloths.
    #[serde(default, rename = "cloth")]
    pub cloths: Vec<Cloth>,
    /// Ropes hoisting baskets.
    #[serde(default, rename = "rope")]
    pub ropes: Vec<Rope>,
    /// Simulation settings.
    #[serde(default)]
    pub sim: crate::backend::SimConfig,
    /// Faults injected into the run ([`crate::faults`]).
    #[serde(default, rename = "fault")]
    pub faults: Vec<crate::faults::Fault>,
}

fn positive(key: String, values: &[f64]) -> Result<(), SimError> {
    match values.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        Some(x) => Err(SimError::Config {
            reason: format!("{key} = {x} must be a positive number"),
        }),
        None => Ok(()),
    }
}

fn finite(key: String, values: &[f64]) -> Result<(), SimError> {
    match values.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(SimError::Config {
            reason: format!("{key} = {x} must be finite"),
        }),
        None => Ok(()),
    }
}

fn pose(pos: &[f64; 3], rpy: &[f64; 3]) -> String {
    let [x, y, z, w] = matrix_to_quat_xyzw(&rpy_to_matrix(rpy[0], rpy[1], rpy[2]));
    format!(
        r#"pos="{} {} {}" quat="{w} {x} {y} {z}""#,
        pos[0], pos[1], pos[2]
    )
}

/// Collision classes: cabinets collide with the robot but not with their own drawer or door.
const CABINET: &str = r#"contype="2" conaffinity="1""#;
const MOVING_PART: &str = r#"contype="4" conaffinity="1""#;

/// The scenes shipped with locoman-rs (`assets/scenes/`), embedded in the binary.
pub const BUILTIN_SCENES: [(&str, &str); 4] = [
    ("flat", include_str!("../../../assets/scenes/flat.toml")),
    ("bed", include_str!("../../../assets/scenes/bed.toml")),
    (
        "cabinet",
        include_str!("../../../assets/scenes/cabinet.toml"),
    ),
    (
        "objects",
        include_str!("../../../assets/scenes/objects.toml"),
    ),
];

/// Wall thickness of the drawer and door cabinets, m.
const CABINET_WALL: f64 = 0.01;

/// Opens the static cabinet body `<name>_cabinet` centred at `pos` and writes its back, sides,
/// top and bottom (the front, facing −x, is open). The caller adds the moving part and closes
/// the body.
fn cabinet_shell(name: &str, pos: &[f64; 3], size: &[f64; 3], out: &mut String) {
    let (hx, hy, hz) = (size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
    let wall = CABINET_WALL;
    let _ = writeln!(
        out,
        r#"    <body name="{name}_cabinet" pos="{} {} {}">"#,
        pos[0], pos[1], pos[2]
    );
    for (part, half, at) in [
        ("back", [wall, hy, hz], [hx - wall, 0.0, 0.0]),
        ("left", [hx, wall, hz], [0.0, hy - wall, 0.0]),
        ("right", [hx, wall, hz], [0.0, -hy + wall, 0.0]),
        ("top", [hx, hy, wall], [0.0, 0.0, hz - wall]),
        ("bottom", [hx, hy, wall], [0.0, 0.0, -hz + wall]),
    ] {
        let _ = writeln!(
            out,
            r#"      <geom name="{name}_{part}" type="box" size="{} {} {}" pos="{} {} {}" {CABINET} rgba="0.7 0.7 0.7 1"/>"#,
            half[0], half[1], half[2], at[0], at[1], at[2]
        );
    }
}

impl Scene {
    /// A built-in scene by name (`flat`, `bed`, `cabinet`, `objects`).
    pub fn builtin(name: &str) -> Result<Self, SimError> {
        let text = BUILTIN_SCENES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| SimError::Config {
                reason: format!(
                    "no built-in scene `{name}` (known: {})",
                    BUILTIN_SCENES
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })?;
        Self::from_toml(text).map_err(|e| match e {
            SimError::Config { reason } => SimError::Config {
                reason: format!("built-in scene `{name}`: {reason}"),
            },
            other => other,
        })
    }

    /// Parses TOML; errors name the line and key.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SimError::Config {
            reason: e.to_string(),
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Reads a scene file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Config {
            reason: format!("cannot read {}: {e}", path.display()),
        })?;
        Self::from_toml(&text).map_err(|e| match e {
            SimError::Config { reason } => SimError::Config {
                reason: format!("{}: {reason}", path.display()),
            },
            other => other,
        })
    }

    /// Checks every value and that names are unique.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("floor.friction".into(), &[self.floor.friction])?;
        self.sim.validate()?;
        let mut names = std::collections::HashSet::new();
        let mut unique = |kind: &str, name: &str| {
            // Names become MuJoCo names inside the generated MJCF: plain identifiers only, so
            // that no name can close an attribute or inject an element.
            let plain = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
            if name.len() > 64 || !name.chars().all(plain) {
                return Err(SimError::Config {
                    reason: format!(
                        "{kind} name {name:?} must be 1–64 letters, digits, `_` or `-`"
                    ),
                });
            }
            if name.is_empty() || !names.insert(name.to_string()) {
                return Err(SimError::Config {
                    reason: format!("{kind} name `{name}` is empty or used twice"),
                });
            }
            Ok(())
        };
        for o in &self.obstacles {
            unique("obstacle", &o.name)?;
            positive(format!("obstacle `{}` size", o.name), &o.size)?;
            finite(format!("obstacle `{}` pos", o.name), &o.pos)?;
            finite(format!("obstacle `{}` rpy", o.name), &o.rpy)?;
        }
        for o in &self.objects {
            unique("object", &o.name)?;
            let need = match o.shape {
                ObjectShape::Box => 3,
                ObjectShape::Cylinder => 2,
                ObjectShape::Sphere => 1,
            };
            if o.size.len() != need {
                return Err(SimError::Config {
                    reason: format!(
                        "object `{}`: a {:?} takes {need} size values, got {}",
                        o.name,
                        o.shape,
                        o.size.len()
                    ),
                });
            }
            positive(format!("object `{}` size", o.name), &o.size)?;
            positive(format!("object `{}` mass", o.name), &[o.mass])?;
            positive(format!("object `{}` friction", o.name), &[o.friction])?;
            finite(format!("object `{}` pos", o.name), &o.pos)?;
            finite(format!("object `{}` rpy", o.name), &o.rpy)?;
        }
        for d in &self.drawers {
            unique("drawer", &d.name)?;
            positive(format!("drawer `{}` size", d.name), &d.size)?;
            positive(format!("drawer `{}` travel", d.name), &[d.travel])?;
            finite(format!("drawer `{}` pos", d.name), &d.pos)?;
            if !(d.damping >= 0.0 && d.damping.is_finite()) {
                return Err(SimError::Config {
                    reason: format!("drawer `{}` damping = {} must be ≥ 0", d.name, d.damping),
                });
            }
            if d.travel > 0.9 * d.size[0] {
                return Err(SimError::Config {
                    reason: format!(
                        "drawer `{}` travel = {} m exceeds 90 % of its depth {} m",
                        d.name, d.travel, d.size[0]
                    ),
                });
            }
        }
        for d in &self.doors {
            unique("door", &d.name)?;
            positive(format!("door `{}` size", d.name), &d.size)?;
            positive(format!("door `{}` mass", d.name), &[d.mass])?;
            finite(format!("door `{}` pos", d.name), &d.pos)?;
            if !(d.damping >= 0.0 && d.damping.is_finite()) {
                return Err(SimError::Config {
                    reason: format!("door `{}` damping = {} must be ≥ 0", d.name, d.damping),
                });
            }
        }
        for k in &self.sockets {
            unique("socket", &k.name)?;
            finite(format!("socket `{}` pos", k.name), &k.pos)?;
            positive(format!("socket `{}` hole", k.name), &k.hole)?;
            positive(format!("socket `{}` depth", k.name), &[k.depth])?;
            positive(format!("socket `{}` block", k.name), &k.block)?;
            if k.block[0] <= k.hole[0] || k.block[1] <= k.hole[1] {
                return Err(SimError::Config {
                    reason: format!(
                        "socket `{}`: the block {:?} m must be wider and taller than its hole {:?} m",
                        k.name, k.block, k.hole
                    ),
                });
            }
        }
        for c in &self.cups {
            unique("cup", &c.name)?;
            finite(format!("cup `{}` pos", c.name), &c.pos)?;
            positive(
                format!("cup `{}` radius, height, wall, mass", c.name),
                &[c.radius, c.height, c.wall, c.mass],
            )?;
            if c.height <= 2.0 * c.wall {
                return Err(SimError::Config {
                    reason: format!(
                        "cup `{}`: height {} m must exceed twice its wall",
                        c.name, c.height
                    ),
                });
            }
            if let Some(b) = c.content {
                positive(format!("cup `{}` content", c.name), &[b.radius, b.mass])?;
                let fits =
                    2.04 * b.radius * std::f64::consts::SQRT_2 + 2.0 * b.radius <= 2.0 * c.radius;
                let layers = b.count.div_ceil(4) as f64;
                if b.count > 64 || !fits || layers * 2.04 * b.radius > c.height - c.wall {
                    return Err(SimError::Config {
                        reason: format!(
                            "cup `{}`: {} balls of radius {} m do not fit in it (at most 64, four a layer)",
                            c.name, b.count, b.radius
                        ),
                    });
                }
            }
        }
        for c in &self.cloths {
            unique("cloth", &c.name)?;
            finite(format!("cloth `{}` pos", c.name), &c.pos)?;
            positive(
                format!("cloth `{}` spacing, radius, mass", c.name),
                &[c.spacing, c.radius, c.mass],
            )?;
            if c.count.iter().any(|n| !(2..=40).contains(n)) {
                return Err(SimError::Config {
                    reason: format!(
                        "cloth `{}`: count {:?} must be 2–40 vertices a side",
                        c.name, c.count
                    ),
                });
            }
        }
        for r in &self.ropes {
            unique("rope", &r.name)?;
            finite(
                format!("rope `{}` pos, pulley", r.name),
                &[r.pos, r.pulley].concat(),
            )?;
            positive(
                format!("rope `{}` length, radius, basket size and mass", r.name),
                &[
                    r.length,
                    r.radius,
                    r.basket.size[0],
                    r.basket.size[1],
                    r.basket.size[2],
                    r.basket.mass,
                ],
            )?;
            if !(r.friction >= 0.0 && r.friction.is_finite()) {
                return Err(SimError::Config {
                    reason: format!("rope `{}` friction = {} must be ≥ 0", r.name, r.friction),
                });
            }
            if r.pulley[1] >= r.pos[1] - r.length / 2.0 {
                return Err(SimError::Config {
                    reason: format!(
                        "rope `{}`: the pulley (y = {}) must lie beyond the run's −y end (y = {})",
                        r.name,
                        r.pulley[1],
                        r.pos[1] - r.length / 2.0
                    ),
                });
            }
            if r.travel() < 0.1 {
                return Err(SimError::Config {
                    reason: format!(
                        "rope `{}`: the pulley at {} m leaves the basket less than 10 cm to rise",
                        r.name, r.pulley[2]
                    ),
                });
            }
        }
        Ok(())
    }

    /// A rope of the scene by name.
    pub fn rope(&self, name: &str) -> Option<&Rope> {
        self.ropes.iter().find(|r| r.name == name)
    }

    /// MJCF elements outside the world body: the ropes' tendons.
    pub fn tendons_mjcf(&self) -> String {
        let mut out = String::new();
        if self.ropes.is_empty() {
            return out;
        }
        let _ = writeln!(out, "  <tendon>");
        for r in &self.ropes {
            // Stiff limit (2 ms): the rope stretches well under a millimetre under the load.
            let _ = writeln!(
                out,
                r#"    <spatial name="{n}" limited="true" range="0 {}" solreflimit="0.002 1" width="0.004" rgba="0.8 0.7 0.4 1">"#,
                r.rest_length() + ROPE_SLACK,
                n = r.name
            );
            for site in ["end", "pulley", "bail"] {
                let _ = writeln!(out, r#"      <site site="{}_{site}"/>"#, r.name);
            }
            let _ = writeln!(out, "    </spatial>");
        }
        let _ = writeln!(out, "  </tendon>");
        out
    }

    /// A cloth of the scene by name.
    pub fn cloth(&self, name: &str) -> Option<&Cloth> {
        self.cloths.iter().find(|c| c.name == name)
    }

    /// A cup of the scene by name.
    pub fn cup(&self, name: &str) -> Option<&Cup> {
        self.cups.iter().find(|c| c.name == name)
    }

    /// A socket of the scene by name.
    pub fn socket(&self, name: &str) -> Option<&Socket> {
        self.sockets.iter().find(|k| k.name == name)
    }

    /// A free object of the scene by name.
    pub fn object(&self, name: &str) -> Option<&Object> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// MJCF for the world body (everything but the floor, which the robot's MJCF writes).
    pub fn to_mjcf(&self) -> Result<String, SimError> {
        self.validate()?;
        let mut out = String::new();
        for o in &self.obstacles {
            let s = o.size;
            let _ = writeln!(
                out,
                r#"    <geom name="{}" type="box" size="{} {} {}" {} rgba="0.6 0.5 0.4 1"/>"#,
                o.name,
                s[0] / 2.0,
                s[1] / 2.0,
                s[2] / 2.0,
                pose(&o.pos, &o.rpy)
            );
        }
        for o in &self.objects {
            let (kind, size, inertia) = match o.shape {
                ObjectShape::Box => {
                    let (x, y, z) = (o.size[0], o.size[1], o.size[2]);
                    let k = o.mass / 12.0;
                    (
                        "box",
                        format!("{} {} {}", x / 2.0, y / 2.0, z / 2.0),
                        [
                            k * (y * y + z * z),
                            k * (x * x + z * z),
                            k * (x * x + y * y),
                        ],
                    )
                }
                ObjectShape::Cylinder => {
                    let (r, l) = (o.size[0], o.size[1]);
                    let side = o.mass * (3.0 * r * r + l * l) / 12.0;
                    (
                        "cylinder",
                        format!("{r} {}", l / 2.0),
                        [side, side, o.mass * r * r / 2.0],
                    )
                }
                ObjectShape::Sphere => {
                    let r = o.size[0];
                    let i = 0.4 * o.mass * r * r;
                    ("sphere", format!("{r}"), [i, i, i])
                }
            };
            let _ = writeln!(
                out,
                r#"    <body name="{}" {}>"#,
                o.name,
                pose(&o.pos, &o.rpy)
            );
            let _ = writeln!(out, r#"      <freejoint name="{}"/>"#, o.name);
            let _ = writeln!(
                out,
                r#"      <inertial pos="0 0 0" mass="{}" diaginertia="{} {} {}"/>"#,
                o.mass, inertia[0], inertia[1], inertia[2]
            );
            let _ = writeln!(
                out,
                r#"      <geom name="{}_geom" type="{kind}" size="{size}" friction="{} 0.02 0.001" condim="4" rgba="0.2 0.5 0.9 1"/>"#,
                o.name, o.friction
            );
            let _ = writeln!(out, "    </body>");
        }
        for d in &self.drawers {
            let s = d.size;
            let (hx, hy, hz) = (s[0] / 2.0, s[1] / 2.0, s[2] / 2.0);
            let wall = CABINET_WALL;
            cabinet_shell(&d.name, &d.pos, &d.size, &mut out);
            let (dx, dy, dz) = (hx - 2.0 * wall, hy - 2.0 * wall, hz - 2.0 * wall);
            let _ = writeln!(out, r#"      <body name="{}" pos="0 0 0">"#, d.name);
            let _ = writeln!(
                out,
                r#"        <joint name="{}_slide" type="slide" axis="-1 0 0" range="0 {}" damping="{}"/>"#,
                d.name, d.travel, d.damping
            );
            let _ = writeln!(
                out,
                r#"        <inertial pos="0 0 0" mass="0.5" diaginertia="0.005 0.005 0.005"/>"#
            );
            let _ = writeln!(
                out,
                r#"        <geom name="{}_box" type="box" size="{dx} {dy} {}" pos="0 0 {}" {MOVING_PART} rgba="0.8 0.6 0.3 1"/>"#,
                d.name,
                0.8 * dz,
                -0.1 * dz
            );
            let _ = writeln!(
                out,
                r#"        <geom name="{}_handle" type="box" size="0.01 0.05 0.01" pos="{} 0 0" {MOVING_PART} rgba="0.2 0.2 0.2 1"/>"#,
                d.name,
                -dx - 0.02
            );
            let _ = writeln!(out, "      </body>");
            let _ = writeln!(out, "    </body>");
        }
        for d in &self.doors {
            let s = d.size;
            let (hx, hy, hz) = (s[0] / 2.0, s[1] / 2.0, s[2] / 2.0);
            cabinet_shell(&d.name, &d.pos, &d.size, &mut out);
            // Hinge on the front-left vertical edge; the door spans towards −y.
            let _ = writeln!(
                out,
                r#"      <body name="{}" pos="{} {} 0">"#,
                d.name,
                -hx - 0.01,
                hy
            );
            let _ = writeln!(
                out,
                r#"        <joint name="{}_hinge" type="hinge" axis="0 0 1" range="-1.9 0" damping="{}"/>"#,
                d.name, d.damping
            );
            let _ = writeln!(
                out,
                r#"        <inertial pos="0 {} 0" mass="{}" diaginertia="{i} {i} {i}"/>"#,
                -hy,
                d.mass,
                i = 0.005 * d.mass / 0.3
            );
            let _ = writeln!(
                out,
                r#"        <geom name="{}_panel" type="box" size="0.008 {hy} {hz}" pos="0 {} 0" {MOVING_PART} rgba="0.8 0.6 0.3 1"/>"#,
                d.name, -hy
            );
            let _ = writeln!(
                out,
                r#"        <geom name="{}_handle" type="box" size="0.01 0.01 0.05" pos="-0.025 {} 0" {MOVING_PART} rgba="0.2 0.2 0.2 1"/>"#,
                d.name,
                -1.8 * hy
            );
            let _ = writeln!(out, "      </body>");
            let _ = writeln!(out, "    </body>");
        }
        for k in &self.sockets {
            let [x, y, z] = k.pos;
            let _ = writeln!(out, r#"    <body name="{}" pos="{x} {y} {z}">"#, k.name);
            // Walls around the hole, from the mouth (x = 0) to its bottom (x = depth), then the
            // back wall closing it.
            let (hy, hz) = (k.hole[0] / 2.0, k.hole[1] / 2.0);
            let (by, bz) = (k.block[0] / 2.0, k.block[1] / 2.0);
            let d = k.depth / 2.0;
            let (side, rim) = ((by - hy) / 2.0, (bz - hz) / 2.0);
            for (part, half, at) in [
                ("top", [d, by, rim], [d, 0.0, hz + rim]),
                ("bottom", [d, by, rim], [d, 0.0, -hz - rim]),
                ("left", [d, side, hz], [d, hy + side, 0.0]),
                ("right", [d, side, hz], [d, -hy - side, 0.0]),
                (
                    "back",
                    [SOCKET_BACK / 2.0, by, bz],
                    [k.depth + SOCKET_BACK / 2.0, 0.0, 0.0],
                ),
            ] {
                let _ = writeln!(
                    out,
                    r#"      <geom name="{}_{part}" type="box" size="{} {} {}" pos="{} {} {}" {CABINET} rgba="0.9 0.9 0.85 1"/>"#,
                    k.name, half[0], half[1], half[2], at[0], at[1], at[2]
                );
            }
            let _ = writeln!(out, "    </body>");
        }
        for c in &self.cups {
            cup_mjcf(c, &mut out);
        }
        for c in &self.cloths {
            let [x, y, z] = c.pos;
            let _ = writeln!(
                out,
                r#"    <flexcomp name="{}" type="grid" count="{} {} 1" spacing="{s} {s} {s}" pos="{x} {y} {z}" radius="{}" dim="2" mass="{}" rgba="0.3 0.5 0.9 1">"#,
                c.name,
                c.count[0],
                c.count[1],
                c.radius,
                c.mass,
                s = c.spacing
            );
            let _ = writeln!(out, r#"      <edge equality="true" damping="0.001"/>"#);
            let _ = writeln!(
                out,
                r#"      <contact condim="3" solref="0.004 1" selfcollide="none" friction="1 0.005 0.0001"/>"#
            );
            let _ = writeln!(out, "    </flexcomp>");
        }
        for r in &self.ropes {
            rope_mjcf(r, &mut out);
        }
        Ok(out)
    }
}

/// Writes rope `r`'s run, pulley and basket into the world body (its tendon is in
/// [`Scene::tendons_mjcf`]).
fn rope_mjcf(r: &Rope, out: &mut String) {
    let [x, y, z] = r.pos;
    let half = r.length / 2.0;
    let _ = writeln!(out, r#"    <body name="{}" pos="{x} {y} {z}">"#, r.name);
    let _ = writeln!(
        out,
        r#"      <joint name="{}_slide" type="slide" axis="0 1 0" range="0 {}" frictionloss="{}" damping="0.5" armature="0.01"/>"#,
        r.name,
        r.travel(),
        r.friction
    );
    // About 0.2 kg/m, a thick rope's.
    let mass = 0.2 * r.length;
    let side = mass * r.length * r.length / 12.0;
    let _ = writeln!(
        out,
        r#"      <inertial pos="0 0 0" mass="{mass}" diaginertia="{side} 1e-5 {side}"/>"#
    );
    let _ = writeln!(
        out,
        r#"      <geom name="{}_run" type="capsule" size="{} {}" quat="0.7071068 0.7071068 0 0" {MOVING_PART} friction="1.2 0.02 0.001" condim="4" solref="0.004 1" solmix="100" rgba="0.8 0.7 0.4 1"/>"#,
        r.name,
        r.radius,
        half - r.radius
    );
    let _ = writeln!(
        out,
        r#"      <site name="{}_end" pos="0 {} 0"/>"#,
        r.name, -half
    );
    let _ = writeln!(out, "    </body>");
    let [px, py, pz] = r.pulley;
    let _ = writeln!(
        out,
        r#"    <site name="{}_pulley" pos="{px} {py} {pz}" size="0.02" rgba="0.4 0.4 0.4 1"/>"#,
        r.name
    );
    // The basket: a bottom and four walls, 5 mm thick, its bail's point above the middle.
    let [bx, by, bz] = r.basket_rest();
    let [sx, sy, sz] = r.basket.size.map(|v| v / 2.0);
    let t = 0.0025;
    let m = r.basket.mass;
    let inertia = [
        m * (sy * sy + sz * sz) / 3.0,
        m * (sx * sx + sz * sz) / 3.0,
        m * (sx * sx + sy * sy) / 3.0,
    ];
    let _ = writeln!(
        out,
        r#"    <body name="{}_basket" pos="{bx} {by} {bz}">"#,
        r.name
    );
    let _ = writeln!(out, r#"      <freejoint name="{}_basket"/>"#, r.name);
    let _ = writeln!(
        out,
        r#"      <inertial pos="0 0 0" mass="{m}" diaginertia="{} {} {}"/>"#,
        inertia[0], inertia[1], inertia[2]
    );
    for (part, size, at) in [
        ("bottom", [sx, sy, t], [0.0, 0.0, -sz + t]),
        ("front", [t, sy, sz], [-sx + t, 0.0, 0.0]),
        ("back", [t, sy, sz], [sx - t, 0.0, 0.0]),
        ("left", [sx, t, sz], [0.0, sy - t, 0.0]),
        ("right", [sx, t, sz], [0.0, -sy + t, 0.0]),
    ] {
        let _ = writeln!(
            out,
            r#"      <geom name="{}_basket_{part}" type="box" size="{} {} {}" pos="{} {} {}" rgba="0.6 0.4 0.2 1"/>"#,
            r.name, size[0], size[1], size[2], at[0], at[1], at[2]
        );
    }
    let _ = writeln!(
        out,
        r#"      <site name="{}_bail" pos="0 0 {}"/>"#,
        r.name,
        sz + BAIL_HEIGHT
    );
    let _ = writeln!(out, "    </body>");
}

/// Writes cup `c` (and its balls) into the world body.
fn cup_mjcf(c: &Cup, out: &mut String) {
    let [x, y, z] = c.pos;
    let _ = writeln!(out, r#"    <body name="{}" pos="{x} {y} {z}">"#, c.name);
    if !c.fixed {
        let _ = writeln!(out, r#"      <freejoint name="{}"/>"#, c.name);
        // A thin-walled open cylinder about its axis, roughly: the walls' mass at the radius.
        let (r, h) = (c.radius + c.wall / 2.0, c.height);
        let side = c.mass * (r * r / 2.0 + h * h / 12.0);
        let _ = writeln!(
            out,
            r#"      <inertial pos="0 0 {}" mass="{}" diaginertia="{side} {side} {}"/>"#,
            h / 2.0,
            c.mass,
            c.mass * r * r
        );
    }
    let class = if c.fixed { CABINET } else { "" };
    let colour = r#"rgba="0.9 0.9 0.95 0.6""#;
    let _ = writeln!(
        out,
        r#"      <geom name="{}_bottom" type="cylinder" size="{} {}" pos="0 0 {}" {class} friction="0.3 0.02 0.001" solref="0.004 1" {colour}/>"#,
        c.name,
        c.radius + c.wall,
        c.wall / 2.0,
        c.wall / 2.0
    );
    let staves = CUP_STAVES as f64;
    let ring = c.radius + c.wall / 2.0;
    // Each stave a little wider than its share of the circle, so that the wall has no gaps.
    let half_width = 1.1 * std::f64::consts::PI * ring / staves;
    for k in 0..CUP_STAVES {
        let a = 2.0 * std::f64::consts::PI * k as f64 / staves;
        let (s, co) = (a / 2.0).sin_cos();
        let _ = writeln!(
            out,
            r#"      <geom name="{}_wall_{k}" type="box" size="{} {half_width} {}" pos="{} {} {}" quat="{co} 0 0 {s}" {class} friction="0.3 0.02 0.001" solref="0.004 1" {colour}/>"#,
            c.name,
            c.wall / 2.0,
            c.height / 2.0,
            ring * a.cos(),
            ring * a.sin(),
            c.height / 2.0
        );
    }
    let _ = writeln!(out, "    </body>");
    if let Some(b) = c.content {
        // Stiffer contacts than MuJoCo's default (time constant 4 ms, not 20): a gram-light
        // ball falling onto a few millimetres of wall would otherwise sink through it.
        let i = 0.4 * b.mass * b.radius * b.radius;
        for (k, p) in c.ball_positions().iter().enumerate() {
            let _ = writeln!(
                out,
                r#"    <body name="{}" pos="{} {} {}">"#,
                c.ball_name(k),
                x + p[0],
                y + p[1],
                z + p[2]
            );
            let _ = writeln!(out, r#"      <freejoint name="{}"/>"#, c.ball_name(k));
            let _ = writeln!(
                out,
                r#"      <inertial pos="0 0 0" mass="{}" diaginertia="{i} {i} {i}"/>"#,
                b.mass
            );
            let _ = writeln!(
                out,
                r#"      <geom name="{}_geom" type="sphere" size="{}" friction="0.2 0.01 0.001" solref="0.004 1" rgba="0.9 0.4 0.1 1"/>"#,
                c.ball_name(k),
                b.radius
            );
            let _ = writeln!(out, "    </body>");
        }
    }
}
