//! URDF → [`Model`] for any tree robot, with a floating (free-flyer) or fixed base.
//!
//! Parsing is urdf-rs; this module checks the description and builds the tree the way
//! Pinocchio's URDF parser does, so that joint order, frames and merged inertias agree:
//! * children of a link are visited in the byte order of their joint names (urdfdom keeps
//!   joints in a sorted map), depth first;
//! * a fixed joint merges its child link's inertia into the parent body, and both the fixed
//!   joint and the child link stay available as frames;
//! * with a floating base the root link hangs on a free flyer named `root_joint`; with a fixed
//!   base the root link is welded to the world;
//! * mimic joints are loaded as independent joints (as Pinocchio does by default).
//!
//! Continuous joints take **one** angle in `q` here (Pinocchio uses a `(cos, sin)` pair).

use crate::multibody::{BaseKind, Frame, FrameKind, JointIndex, JointKind, JointLimits, Model};
use crate::spatial::{rpy_to_matrix, Inertia, Mat3, Se3, Vec3};
use crate::ModelError;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Loads a URDF file into a [`Model`].
pub fn load_urdf_file(path: impl AsRef<Path>, base: BaseKind) -> Result<Model, ModelError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_urdf_str(&text, base)
}

/// Parses URDF text into a [`Model`].
///
/// ```
/// use locoman_model::{load_urdf_str, BaseKind};
///
/// let urdf = r#"<robot name="pendulum">
///   <link name="base"/>
///   <link name="arm">
///     <inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
///       <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
///   </link>
///   <joint name="hinge" type="revolute">
///     <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
///     <limit lower="-3" upper="3" effort="10" velocity="5"/>
///   </joint>
/// </robot>"#;
/// let model = load_urdf_str(urdf, BaseKind::Fixed)?;
/// assert_eq!((model.nq, model.nv), (1, 1));
/// assert_eq!(model.joint(1).name, "hinge");
/// assert!((model.total_mass() - 1.0).abs() < 1e-12);
/// // Bad input is an error that says what is wrong, never a panic.
/// assert!(load_urdf_str("<robot name=\"x\"/>", BaseKind::Fixed).is_err());
/// # Ok::<(), locoman_model::ModelError>(())
/// ```
pub fn load_urdf_str(text: &str, base: BaseKind) -> Result<Model, ModelError> {
    check_size(text)?;
    let robot = match urdf_rs::read_from_string(text) {
        Ok(robot) => robot,
        Err(err) => {
            if let Some(e) = diagnose(text) {
                return Err(e);
            }
            // Dynamics needs no geometry: a description whose visual/collision/material blocks
            // urdf-rs refuses (e.g. an empty <texture/>) still loads without them.
            match strip_geometry(text).and_then(|t| urdf_rs::read_from_string(&t).ok()) {
                Some(robot) => {
                    tracing::warn!("URDF geometry ignored (it did not parse: {err}); kinematics and inertias are intact");
                    robot
                }
                None => {
                    return Err(ModelError::Parse {
                        message: err.to_string(),
                    })
                }
            }
        }
    };
    build(&robot, base)
}

/// The deepest element nesting accepted: a URDF's deepest path (`robot/link/visual/geometry/
/// mesh`) is 5 deep; the margin is for vendor extensions.
pub const MAX_XML_DEPTH: usize = 64;

/// The most links accepted. The model keeps each joint's supporting chain, so memory grows
/// with links × depth: a 2,048-link chain takes about 40 MB, a 30,000-link one 14 GB.
pub const MAX_LINKS: usize = 2048;

/// Refuses, before the XML is parsed into a tree, a description nested deeper than
/// [`MAX_XML_DEPTH`] or with more than [`MAX_LINKS`] links (one streaming pass, no recursion).
fn check_size(text: &str) -> Result<(), ModelError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let (mut depth, mut links) = (0usize, 0usize);
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) => {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Err(ModelError::TooDeep {
                        depth,
                        limit: MAX_XML_DEPTH,
                    });
                }
                links += usize::from(e.name().as_ref() == b"link");
            }
            Ok(Event::Empty(e)) => links += usize::from(e.name().as_ref() == b"link"),
            Ok(Event::End(_)) => depth = depth.saturating_sub(1),
            // Malformed XML is the parser's to report.
            Ok(Event::Eof) | Err(_) => return Ok(()),
            _ => {}
        }
        if links > MAX_LINKS {
            return Err(ModelError::TooManyLinks {
                links,
                limit: MAX_LINKS,
            });
        }
    }
}

/// The description without its `<visual>`, `<collision>` and top-level `<material>` elements.
fn strip_geometry(text: &str) -> Option<String> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut writer = quick_xml::Writer::new(Vec::new());
    let mut skip_depth = 0usize;
    let mut depth = 0usize;
    loop {
        let event = reader.read_event().ok()?;
        match &event {
            Event::Eof => break,
            Event::Start(e) => {
                depth += 1;
                let name = e.name();
                let drop = matches!(name.as_ref(), b"visual" | b"collision")
                    || (name.as_ref() == b"material" && depth == 2);
                if skip_depth == 0 && drop {
                    skip_depth = depth;
                }
                if skip_depth == 0 {
                    writer.write_event(event.borrow()).ok()?;
                }
            }
            Event::End(_) => {
                if skip_depth == 0 {
                    writer.write_event(event.borrow()).ok()?;
                }
                if skip_depth == depth {
                    skip_depth = 0;
                }
                depth = depth.saturating_sub(1);
            }
            _ => {
                if skip_depth == 0 {
                    writer.write_event(event.borrow()).ok()?;
                }
            }
        }
    }
    String::from_utf8(writer.into_inner()).ok()
}

/// Finds, in text urdf-rs refused, a joint whose `type` is not a URDF joint type, so the error
/// can name it.
fn diagnose(text: &str) -> Option<ModelError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) if e.name().as_ref() == b"joint" => {
                let mut name = String::new();
                let mut kind = None;
                for attr in e.attributes().flatten() {
                    let value = String::from_utf8_lossy(&attr.value).into_owned();
                    match attr.key.as_ref() {
                        b"name" => name = value,
                        b"type" => kind = Some(value),
                        _ => {}
                    }
                }
                const KNOWN: [&str; 7] = [
                    "revolute",
                    "continuous",
                    "prismatic",
                    "fixed",
                    "floating",
                    "planar",
                    "spherical",
                ];
                match kind {
                    Some(k) if !KNOWN.contains(&k.as_str()) => {
                        return Some(ModelError::UnknownJointType {
                            joint: name,
                            kind: k,
                        })
                    }
                    None => {
                        return Some(ModelError::Parse {
                            message: format!("joint `{name}` has no type attribute"),
                        })
                    }
                    _ => {}
                }
            }
            Ok(Event::Eof) | Err(_) => return None,
            _ => {}
        }
    }
}

fn finite_link(link: &str, field: &'static str, values: &[f64]) -> Result<(), ModelError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(ModelError::NonFiniteLink {
            link: link.into(),
            field,
            value,
        }),
        None => Ok(()),
    }
}

fn finite_joint(joint: &str, field: &'static str, values: &[f64]) -> Result<(), ModelError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(ModelError::NonFiniteJoint {
            joint: joint.into(),
            field,
            value,
        }),
        None => Ok(()),
    }
}

fn pose(p: &urdf_rs::Pose) -> Se3 {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Se3::new(rpy_to_matrix(r, pi, ya), Vec3::new(x, y, z))
}

/// Checks a link's inertial block and returns its inertia in the link frame.
fn link_inertia(link: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let inertial = &link.inertial;
    let name = link.name.as_str();
    finite_link(name, "inertial origin xyz", &inertial.origin.xyz.0)?;
    finite_link(name, "inertial origin rpy", &inertial.origin.rpy.0)?;
    finite_link(name, "mass", &[inertial.mass.value])?;
    let i = &inertial.inertia;
    finite_link(name, "inertia", &[i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz])?;
    let mass = inertial.mass.value;
    if mass < 0.0 {
        return Err(ModelError::NegativeMass {
            link: name.into(),
            mass,
        });
    }
    let local = Mat3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    // Physical rotational inertias are positive semi-definite. Point masses (zero inertia) are
    // common in real descriptions (contact links) and accepted, as is round-off of a few ulps;
    // a clearly negative eigenvalue is not.
    let eigen = local.symmetric_eigenvalues();
    let (min_eigenvalue, max_eigenvalue) = (eigen.min(), eigen.max());
    if min_eigenvalue < -(1e-9 * max_eigenvalue.abs()).max(1e-12) {
        return Err(ModelError::InertiaNotPositiveDefinite {
            link: name.into(),
            min_eigenvalue,
        });
    }
    let origin = pose(&inertial.origin);
    Ok(Inertia::new(
        mass,
        origin.translation,
        origin.rotation * local * origin.rotation.transpose(),
    ))
}

/// Records a link's collision shapes on the joint body that carries it.
fn add_collisions(
    model: &mut Model,
    link: &urdf_rs::Link,
    joint: JointIndex,
    joint_m_link: &Se3,
) -> Result<(), ModelError> {
    use crate::multibody::{Collision, Shape};
    for c in &link.collision {
        finite_link(&link.name, "collision origin xyz", &c.origin.xyz.0)?;
        finite_link(&link.name, "collision origin rpy", &c.origin.rpy.0)?;
        let shape = match &c.geometry {
            urdf_rs::Geometry::Box { size } => Shape::Box { size: size.0 },
            urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
            urdf_rs::Geometry::Mesh { filename, .. } => Shape::Mesh {
                filename: filename.clone(),
            },
        };
        let dims: Vec<f64> = match &shape {
            Shape::Box { size } => size.to_vec(),
            Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                vec![*radius, *length]
            }
            Shape::Sphere { radius } => vec![*radius],
            Shape::Mesh { .. } => vec![],
        };
        finite_link(&link.name, "collision size", &dims)?;
        model.collisions.push(Collision {
            link: link.name.clone(),
            parent_joint: joint,
            placement: *joint_m_link * pose(&c.origin),
            shape,
        });
    }
    Ok(())
}

enum Kind {
    Fixed,
    Moving(JointKind),
}

/// Checks a joint's numbers and returns its kind, placement and limits.
fn joint_parts(j: &urdf_rs::Joint) -> Result<(Kind, Se3, JointLimits), ModelError> {
    let name = j.name.as_str();
    finite_joint(name, "origin xyz", &j.origin.xyz.0)?;
    finite_joint(name, "origin rpy", &j.origin.rpy.0)?;
    let placement = pose(&j.origin);
    let axis_of = || -> Result<Vec3, ModelError> {
        finite_joint(name, "axis", &j.axis.xyz.0)?;
        let [x, y, z] = j.axis.xyz.0;
        let a = Vec3::new(x, y, z);
        let n = a.norm();
        if n < 1e-12 {
            return Err(ModelError::ZeroAxis { joint: name.into() });
        }
        Ok(a / n)
    };
    let l = &j.limit;
    for (field, value) in [
        ("limit lower", l.lower),
        ("limit upper", l.upper),
        ("limit effort", l.effort),
        ("limit velocity", l.velocity),
    ] {
        if value.is_nan() {
            return Err(ModelError::NonFiniteJoint {
                joint: name.into(),
                field,
                value,
            });
        }
    }
    for (field, value) in [("effort", l.effort), ("velocity", l.velocity)] {
        if value < 0.0 {
            return Err(ModelError::NegativeLimit {
                joint: name.into(),
                field,
                value,
            });
        }
    }
    let mut limits = JointLimits {
        lower: l.lower,
        upper: l.upper,
        effort: l.effort,
        velocity: l.velocity,
    };
    if limits.lower > limits.upper {
        return Err(ModelError::InvertedLimits {
            joint: name.into(),
            lower: limits.lower,
            upper: limits.upper,
        });
    }
    use urdf_rs::JointType as T;
    let kind = match j.joint_type {
        T::Fixed => Kind::Fixed,
        T::Revolute => Kind::Moving(JointKind::Revolute {
            axis: axis_of()?,
            bounded: true,
        }),
        T::Continuous => {
            limits.lower = f64::NEG_INFINITY;
            limits.upper = f64::INFINITY;
            Kind::Moving(JointKind::Revolute {
                axis: axis_of()?,
                bounded: false,
            })
        }
        T::Prismatic => Kind::Moving(JointKind::Prismatic { axis: axis_of()? }),
        ref other => {
            let kind = format!("{other:?}").to_lowercase();
            return Err(ModelError::UnsupportedJointType {
                joint: name.into(),
                kind,
            });
        }
    };
    Ok((kind, placement, limits))
}

fn build(robot: &urdf_rs::Robot, base: BaseKind) -> Result<Model, ModelError> {
    if robot.links.is_empty() {
        return Err(ModelError::NoLinks);
    }
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (k, link) in robot.links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), k).is_some() {
            return Err(ModelError::DuplicateLink {
                link: link.name.clone(),
            });
        }
    }
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    let mut parent_joint_of: HashMap<&str, &str> = HashMap::new();
    // Children of each link, keyed by joint name so that iteration is in byte order.
    let mut children: HashMap<&str, BTreeMap<&str, usize>> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), ()).is_some() {
            return Err(ModelError::DuplicateJoint {
                joint: j.name.clone(),
            });
        }
        if !link_index.contains_key(j.parent.link.as_str()) {
            return Err(ModelError::MissingParentLink {
                joint: j.name.clone(),
                link: j.parent.link.clone(),
            });
        }
        if !link_index.contains_key(j.child.link.as_str()) {
            return Err(ModelError::MissingChildLink {
                joint: j.name.clone(),
                link: j.child.link.clone(),
            });
        }
        if let Some(first) = parent_joint_of.insert(j.child.link.as_str(), j.name.as_str()) {
            return Err(ModelError::TwoParentJoints {
                link: j.child.link.clone(),
                first: first.into(),
                second: j.name.clone(),
            });
        }
        children
            .entry(j.parent.link.as_str())
            .or_default()
            .insert(j.name.as_str(), k);
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_joint_of.contains_key(l))
        .collect();
    if roots.is_empty() {
        // Every link has a parent: the joints close a loop.
        return Err(ModelError::Cycle {
            link: robot.links[0].name.clone(),
        });
    }
    if roots.len() > 1 {
        // A link without a parent may also be the rest of a detached cycle; both are reported
        // as several roots, which names every candidate.
        return Err(ModelError::MultipleRoots {
            roots: roots.iter().map(|s| s.to_string()).collect(),
        });
    }
    let mut inertias = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        inertias.push(link_inertia(link)?);
    }

    let root = roots[0];
    let mut model = Model::new(robot.name.clone(), base);
    let root_joint: JointIndex = if base == BaseKind::Floating { 1 } else { 0 };
    model.append_body(root_joint, &inertias[link_index[root]], &Se3::identity());
    model.add_frame(Frame {
        name: root.into(),
        parent_joint: root_joint,
        placement: Se3::identity(),
        kind: FrameKind::Body,
    });
    add_collisions(
        &mut model,
        &robot.links[link_index[root]],
        root_joint,
        &Se3::identity(),
    )?;

    // Depth-first, pre-order traversal. Each stack entry is a URDF joint still to add, with
    // the model joint carrying its parent link and that link's placement in the joint frame.
    let mut visited: HashMap<&str, ()> = HashMap::new();
    visited.insert(root, ());
    let mut stack: Vec<(usize, JointIndex, Se3)> = Vec::new();
    let push_children =
        |stack: &mut Vec<(usize, JointIndex, Se3)>, link: &str, joint: JointIndex, at: Se3| {
            if let Some(kids) = children.get(link) {
                // Reverse so that the smallest joint name is popped first.
                for (_, &k) in kids.iter().rev() {
                    stack.push((k, joint, at));
                }
            }
        };
    push_children(&mut stack, root, root_joint, Se3::identity());
    while let Some((k, joint, joint_m_link)) = stack.pop() {
        let j = &robot.joints[k];
        let (kind, origin, limits) = joint_parts(j)?;
        let child = j.child.link.as_str();
        visited.insert(child, ());
        let child_inertia = &inertias[link_index[child]];
        let placement = joint_m_link * origin;
        let (carrier, at) = match kind {
            Kind::Fixed => {
                model.add_frame(Frame {
                    name: j.name.clone(),
                    parent_joint: joint,
                    placement,
                    kind: FrameKind::FixedJoint,
                });
                model.append_body(joint, child_inertia, &placement);
                (joint, placement)
            }
            Kind::Moving(jk) => {
                let idx = model.add_joint(joint, j.name.clone(), jk, placement, limits);
                model.add_frame(Frame {
                    name: j.name.clone(),
                    parent_joint: idx,
                    placement: Se3::identity(),
                    kind: FrameKind::Joint,
                });
                model.append_body(idx, child_inertia, &Se3::identity());
                (idx, Se3::identity())
            }
        };
        model.add_frame(Frame {
            name: child.into(),
            parent_joint: carrier,
            placement: at,
            kind: FrameKind::Body,
        });
        add_collisions(&mut model, &robot.links[link_index[child]], carrier, &at)?;
        push_children(&mut stack, child, carrier, at);
    }
    if let Some(orphan) = robot
        .links
        .iter()
        .find(|l| !visited.contains_key(l.name.as_str()))
    {
        // Reached by a parent joint but not from the root: it lies on a detached loop.
        return Err(ModelError::Cycle {
            link: orphan.name.clone(),
        });
    }
    Ok(model)
}
