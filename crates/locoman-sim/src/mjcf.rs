//! MJCF for a locoman model. Written by hand because MuJoCo's own URDF import merges and renames
//! bodies by its own rules and adds no free joint; this keeps bodies, joint order and frames
//! identical to `locoman_model::Model`, so states map one to one.

use locoman_model::spatial::{matrix_to_quat_xyzw, Se3};
use locoman_model::{FrameKind, JointIndex, JointKind, Model, Shape};
use std::fmt::Write;

/// What to put into the MJCF besides the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct MjcfOptions {
    /// Physics time step, s.
    pub timestep: f64,
    /// Add the URDF collision shapes as geoms (meshes are skipped).
    pub collision_geoms: bool,
    /// Add a ground plane at z = 0 with this friction coefficient.
    pub floor_friction: Option<f64>,
    /// Contacts on (they are off for pure rigid-body comparisons).
    pub contacts: bool,
}

impl Default for MjcfOptions {
    fn default() -> Self {
        Self {
            timestep: 0.0005,
            collision_geoms: true,
            floor_friction: Some(0.8),
            contacts: true,
        }
    }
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

/// The name of the body a joint carries: its first link (the URDF child link).
fn body_name(model: &Model, joint: JointIndex) -> String {
    model
        .frames
        .iter()
        .find(|f| f.parent_joint == joint && f.kind == FrameKind::Body)
        .map(|f| f.name.clone())
        .unwrap_or_else(|| format!("body_{joint}"))
}

fn geoms(model: &Model, joint: JointIndex, out: &mut String, indent: usize) {
    let pad = " ".repeat(indent);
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
        let _ = writeln!(
            out,
            r#"{pad}<geom name="{}_collision_{k}" type="{kind}" size="{size}" {}/>"#,
            c.link,
            pose_attrs(&c.placement)
        );
    }
}

fn body(model: &Model, joint: JointIndex, options: &MjcfOptions, out: &mut String, indent: usize) {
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
        JointKind::Revolute { axis, bounded } => {
            let range = if bounded && j.limits.lower.is_finite() && j.limits.upper.is_finite() {
                format!(r#" range="{} {}""#, j.limits.lower, j.limits.upper)
            } else {
                String::new()
            };
            let _ = writeln!(
                out,
                r#"{pad2}<joint name="{}" type="hinge" axis="{}"{range}/>"#,
                j.name,
                vec3(axis.as_slice())
            );
        }
        JointKind::Prismatic { axis } => {
            let range = if j.limits.lower.is_finite() && j.limits.upper.is_finite() {
                format!(r#" range="{} {}""#, j.limits.lower, j.limits.upper)
            } else {
                String::new()
            };
            let _ = writeln!(
                out,
                r#"{pad2}<joint name="{}" type="slide" axis="{}"{range}/>"#,
                j.name,
                vec3(axis.as_slice())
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
        geoms(model, joint, out, indent + 2);
    }
    for (k, child) in model.joints.iter().enumerate() {
        if child.parent == joint {
            body(model, k + 1, options, out, indent + 2);
        }
    }
    let _ = writeln!(out, "{pad}</body>");
}

/// MJCF text for `model`: bodies in the model's joint order (so MuJoCo's DoFs come in the same
/// order as ours), exact inertias (`inertiafromgeom="false"`), radians.
pub fn model_to_mjcf(model: &Model, options: &MjcfOptions) -> String {
    let mut out = String::new();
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
    let _ = writeln!(
        out,
        r#"  <option timestep="{}" gravity="{} {} {}"><flag contact="{contact}"/></option>"#,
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
        geoms(model, 0, &mut out, 4);
    }
    for (k, j) in model.joints.iter().enumerate() {
        if j.parent == 0 {
            body(model, k + 1, options, &mut out, 4);
        }
    }
    let _ = writeln!(out, "  </worldbody>");
    let _ = writeln!(out, "</mujoco>");
    out
}
