//! The URDF loader: the embedded LocoMan and Go1 descriptions against the figures of the
//! reference spec, and every kind of malformed input as a typed error naming the culprit.

use locoman_model::spatial::Vec3;
use locoman_model::{assets, load_urdf_str, BaseKind, FrameKind, JointKind, ModelError};

#[test]
fn locoman_has_the_paper_structure_and_mass() {
    let m = assets::locoman();
    assert_eq!((m.nq, m.nv), (25, 24));
    assert!(
        (m.total_mass() - 13.2779).abs() < 5e-5,
        "mass {}",
        m.total_mass()
    );
    let names: Vec<&str> = m.actuated_joints().map(|j| j.name.as_str()).collect();
    let expected = [
        "1_FR_hip_joint",
        "1_FR_thigh_joint",
        "1_FR_calf_joint",
        "1_FR_joint_1",
        "1_FR_joint_2",
        "1_FR_joint_3",
        "2_FL_hip_joint",
        "2_FL_thigh_joint",
        "2_FL_calf_joint",
        "2_FL_joint_1",
        "2_FL_joint_2",
        "2_FL_joint_3",
        "3_RR_hip_joint",
        "3_RR_thigh_joint",
        "3_RR_calf_joint",
        "4_RL_hip_joint",
        "4_RL_thigh_joint",
        "4_RL_calf_joint",
    ];
    assert_eq!(names, expected);
    for f in [
        "1_FR_foot",
        "2_FL_foot",
        "3_RR_foot",
        "4_RL_foot",
        "1_FR_eef",
        "2_FL_eef",
        "trunk",
        "base",
    ] {
        let id = m.frame_id(f).unwrap_or_else(|| panic!("frame {f}"));
        assert_eq!(m.frames[id].kind, FrameKind::Body);
    }
    // Merged bodies as the reference's composite bodies: base = trunk + 4 hip rotors, front calf = calf + foot + link_1.
    assert!((m.joint(1).inertia.mass - 5.56).abs() < 1e-12);
    let fr_calf = m.joint(m.joint_id("1_FR_calf_joint").unwrap());
    assert!((fr_calf.inertia.mass - 0.204496).abs() < 1e-6);
    assert!((fr_calf.inertia.com - Vec3::new(0.004770, 0.000569, -0.147541)).amax() < 1e-6);
    let rr_calf = m.joint(m.joint_id("3_RR_calf_joint").unwrap());
    assert!((rr_calf.inertia.mass - 0.195862).abs() < 1e-9);
    // Limits and axes read from the description.
    let j2 = m.joint(m.joint_id("2_FL_joint_2").unwrap());
    assert_eq!(
        (j2.limits.lower, j2.limits.upper, j2.limits.effort),
        (-0.6, 2.4, 1.0)
    );
    assert_eq!(
        j2.kind,
        JointKind::Revolute {
            axis: Vec3::x(),
            bounded: true
        }
    );
    let calf = m.joint(m.joint_id("4_RL_calf_joint").unwrap());
    assert_eq!(
        (
            calf.limits.lower,
            calf.limits.upper,
            calf.limits.effort,
            calf.limits.velocity
        ),
        (-2.818, -0.888, 35.55, 20.06)
    );
}

#[test]
fn go1_mass_and_joints() {
    let m = assets::go1();
    assert_eq!((m.nq, m.nv), (19, 18));
    assert!(
        (m.total_mass() - 13.0994).abs() < 5e-5,
        "mass {}",
        m.total_mass()
    );
    assert!(m.frame_id("1_FR_eef").is_none());
}

#[test]
fn fixed_base_ignores_the_root_and_has_only_joint_coordinates() {
    let m = load_urdf_str(assets::LOCOMAN_URDF, BaseKind::Fixed).unwrap();
    assert_eq!((m.nq, m.nv), (18, 18));
    assert!((m.total_mass() - (13.27793 - 5.56)).abs() < 1e-4);
}

const GOOD_INERTIA: &str = r#"<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;

fn robot(body: &str) -> String {
    format!(r#"<?xml version="1.0"?><robot name="t">{body}</robot>"#)
}

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{GOOD_INERTIA}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn err(text: &str) -> ModelError {
    load_urdf_str(text, BaseKind::Floating).expect_err("must be refused")
}

#[test]
fn missing_parent_link_is_named() {
    let e = err(&robot(
        &(link("a") + &link("b") + &joint("j", "revolute", "ghost", "b")),
    ));
    assert!(
        matches!(&e, ModelError::MissingParentLink { joint, link } if joint == "j" && link == "ghost"),
        "{e}"
    );
    assert!(e.to_string().contains("ghost"));
}

#[test]
fn missing_child_link_is_named() {
    let e = err(&robot(
        &(link("a") + &joint("j", "revolute", "a", "nobody")),
    ));
    assert!(
        matches!(&e, ModelError::MissingChildLink { joint, link } if joint == "j" && link == "nobody"),
        "{e}"
    );
}

#[test]
fn cycle_is_refused() {
    // a -> b -> c -> b: c's joint closes a loop, so b has two parents.
    let text = robot(
        &(link("a")
            + &link("b")
            + &link("c")
            + &joint("j1", "revolute", "a", "b")
            + &joint("j2", "revolute", "b", "c")
            + &joint("j3", "revolute", "c", "b")),
    );
    let e = err(&text);
    assert!(
        matches!(&e, ModelError::TwoParentJoints { link, .. } if link == "b"),
        "{e}"
    );
    // A pure loop: every link has exactly one parent, so there is no root at all.
    let ring = robot(
        &(link("a")
            + &link("b")
            + &joint("j1", "revolute", "a", "b")
            + &joint("j2", "revolute", "b", "a")),
    );
    assert!(matches!(err(&ring), ModelError::Cycle { .. }));
    // A detached loop beside a valid tree.
    let detached = robot(
        &(link("root")
            + &link("x")
            + &link("y")
            + &joint("j1", "revolute", "x", "y")
            + &joint("j2", "revolute", "y", "x")),
    );
    assert!(matches!(err(&detached), ModelError::Cycle { link } if link == "x" || link == "y"));
}

#[test]
fn two_roots_are_named() {
    let e = err(&robot(
        &(link("a") + &link("b") + &link("c") + &joint("j", "revolute", "a", "c")),
    ));
    assert!(
        matches!(&e, ModelError::MultipleRoots { roots } if roots == &vec!["a".to_string(), "b".to_string()]),
        "{e}"
    );
    assert!(e.to_string().contains("a, b"));
}

#[test]
fn non_positive_definite_inertia_is_named() {
    let bad = r#"<link name="wobbly"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#;
    let e = err(&robot(
        &(link("a") + bad + &joint("j", "revolute", "a", "wobbly")),
    ));
    assert!(
        matches!(&e, ModelError::InertiaNotPositiveDefinite { link, min_eigenvalue } if link == "wobbly" && *min_eigenvalue < 0.0),
        "{e}"
    );
    let negative = r#"<link name="neg"><inertial><mass value="-2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#;
    assert!(
        matches!(err(&robot(&(link("a") + negative + &joint("j", "revolute", "a", "neg")))), ModelError::NegativeMass { link, .. } if link == "neg")
    );
}

#[test]
fn unknown_joint_type_is_named() {
    let e = err(&robot(
        &(link("a") + &link("b") + &joint("wheel", "twisty", "a", "b")),
    ));
    assert!(
        matches!(&e, ModelError::UnknownJointType { joint, kind } if joint == "wheel" && kind == "twisty"),
        "{e}"
    );
    let e = err(&robot(
        &(link("a") + &link("b") + &joint("plane", "planar", "a", "b")),
    ));
    assert!(
        matches!(&e, ModelError::UnsupportedJointType { joint, .. } if joint == "plane"),
        "{e}"
    );
}

#[test]
fn nan_is_named() {
    let nan_origin = r#"<joint name="jn" type="revolute"><origin xyz="0 NaN 0"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    let e = err(&robot(&(link("a") + &link("b") + nan_origin)));
    assert!(
        matches!(&e, ModelError::NonFiniteJoint { joint, .. } if joint == "jn"),
        "{e}"
    );
    let nan_mass = r#"<link name="heavy"><inertial><mass value="nan"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#;
    let e = err(&robot(
        &(link("a") + nan_mass + &joint("j", "revolute", "a", "heavy")),
    ));
    assert!(
        matches!(&e, ModelError::NonFiniteLink { link, field: "mass", .. } if link == "heavy"),
        "{e}"
    );
    let nan_limit = r#"<joint name="jl" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="NaN" upper="1" effort="1" velocity="1"/></joint>"#;
    assert!(
        matches!(err(&robot(&(link("a") + &link("b") + nan_limit))), ModelError::NonFiniteJoint { joint, .. } if joint == "jl")
    );
}

#[test]
fn other_malformed_inputs() {
    assert!(matches!(err("this is not xml <"), ModelError::Parse { .. }));
    assert!(matches!(
        err(&robot("")),
        ModelError::NoLinks | ModelError::Parse { .. }
    ));
    assert!(
        matches!(err(&robot(&(link("a") + &link("a")))), ModelError::DuplicateLink { link } if link == "a")
    );
    let dup = robot(
        &(link("a")
            + &link("b")
            + &link("c")
            + &joint("j", "revolute", "a", "b")
            + &joint("j", "revolute", "a", "c")),
    );
    assert!(matches!(err(&dup), ModelError::DuplicateJoint { joint } if joint == "j"));
    let zero_axis = r#"<joint name="jz" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    assert!(
        matches!(err(&robot(&(link("a") + &link("b") + zero_axis))), ModelError::ZeroAxis { joint } if joint == "jz")
    );
    let inverted = r#"<joint name="ji" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#;
    assert!(
        matches!(err(&robot(&(link("a") + &link("b") + inverted))), ModelError::InvertedLimits { joint, .. } if joint == "ji")
    );
    let neg_effort = r#"<joint name="je" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="-3" velocity="1"/></joint>"#;
    assert!(
        matches!(err(&robot(&(link("a") + &link("b") + neg_effort))), ModelError::NegativeLimit { joint, field: "effort", .. } if joint == "je")
    );
    let missing =
        locoman_model::load_urdf_file("/no/such/file.urdf", BaseKind::Floating).unwrap_err();
    assert!(matches!(missing, ModelError::Io { .. }));
}

#[test]
fn fixed_joints_merge_inertia_and_keep_frames() {
    let text = robot(
        &(link("a")
            + &link("b")
            + &link("tip")
            + &joint("j", "prismatic", "a", "b")
            + r#"<joint name="weld" type="fixed"><origin xyz="0.5 0 0" rpy="0 0 1.5707963267948966"/><parent link="b"/><child link="tip"/></joint>"#),
    );
    let m = load_urdf_str(&text, BaseKind::Floating).unwrap();
    assert_eq!(m.joints.len(), 2);
    let body = &m.joint(2).inertia;
    assert!((body.mass - 2.0).abs() < 1e-12);
    assert!((body.com - Vec3::new(0.25, 0.0, 0.0)).amax() < 1e-12);
    let tip = m.frame_id("tip").unwrap();
    assert_eq!(m.frames[tip].parent_joint, 2);
    assert!((m.frames[tip].placement.translation - Vec3::new(0.5, 0.0, 0.0)).amax() < 1e-12);
    assert_eq!(
        m.frames[m.frame_id("weld").unwrap()].kind,
        FrameKind::FixedJoint
    );
}

#[test]
fn real_world_quirks_still_load() {
    // A point mass (zero rotational inertia) and round-off below zero are physical enough.
    let point = r#"<link name="contact"><inertial><mass value="0.01"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#;
    let roundoff = r#"<link name="r"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="-1e-20"/></inertial></link>"#;
    let text = robot(
        &(link("a")
            + point
            + roundoff
            + &joint("j1", "revolute", "a", "contact")
            + &joint("j2", "revolute", "a", "r")),
    );
    let m = load_urdf_str(&text, BaseKind::Floating).unwrap();
    assert!((m.total_mass() - 2.01).abs() < 1e-12);
    // Geometry urdf-rs cannot read (a texture without a file) is dropped, dynamics kept.
    let textured = r#"<link name="t"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial><visual><geometry><box size="1 1 1"/></geometry><material name="m"><texture/></material></visual></link>"#;
    let text = robot(&(link("a") + textured + &joint("j", "revolute", "a", "t")));
    let m = load_urdf_str(&text, BaseKind::Floating).unwrap();
    assert_eq!(m.nv, 7);
    assert!((m.total_mass() - 2.0).abs() < 1e-12);
}

#[test]
fn deeply_nested_xml_is_refused_before_parsing() {
    // 20,000 nested elements overflowed the stack of the tree parser; the depth is checked in
    // one streaming pass first.
    let deep = "<x>".repeat(20_000) + &"</x>".repeat(20_000);
    let e = err(&robot(&(link("a") + &deep)));
    assert!(matches!(e, ModelError::TooDeep { limit: 64, .. }), "{e:?}");
    assert!(e.to_string().contains("at most 64"), "{e}");
}

#[test]
fn too_many_links_are_refused_and_a_long_chain_below_the_limit_loads() {
    let chain = |n: usize| {
        let mut body = link("l0");
        for k in 1..n {
            body += &link(&format!("l{k}"));
            body += &joint(
                &format!("j{k}"),
                "revolute",
                &format!("l{}", k - 1),
                &format!("l{k}"),
            );
        }
        robot(&body)
    };
    let e = err(&chain(30_000));
    assert!(
        matches!(e, ModelError::TooManyLinks { limit: 2048, .. }),
        "{e:?}"
    );
    let model = load_urdf_str(&chain(2048), BaseKind::Fixed).unwrap();
    assert_eq!(model.nv, 2047);
}
