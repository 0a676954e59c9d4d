//! `locoman model`: a human-readable summary of a robot model.

use crate::robot::RobotArgs;
use anyhow::Result;
use locoman_dynamics::algorithm::{com, kinematics};
use locoman_dynamics::Data;
use locoman_model::{FrameKind, JointKind};
use std::io::Write;

/// Arguments of `locoman model`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    robot: RobotArgs,
}

fn limit(x: f64) -> String {
    if x.is_finite() {
        format!("{x:8.3}")
    } else {
        format!("{:>8}", if x > 0.0 { "inf" } else { "-inf" })
    }
}

/// Prints the summary.
pub fn run(args: Args) -> Result<()> {
    let model = args.robot.load()?;
    let mut data = Data::new(&model);
    let q0 = model.neutral_configuration();
    let c = com::center_of_mass(&model, &mut data, &q0)?;
    kinematics::update_frame_placements(&model, &mut data);
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());

    writeln!(
        out,
        "robot `{}`: nq = {}, nv = {}, {} joints, {} frames",
        model.name,
        model.nq,
        model.nv,
        model.joints.len(),
        model.frames.len()
    )?;
    writeln!(
        out,
        "total mass {:.4} kg; centre of mass at q = neutral: ({:.4}, {:.4}, {:.4}) m",
        model.total_mass(),
        c.x,
        c.y,
        c.z
    )?;
    writeln!(out)?;
    writeln!(out, "joints (velocity index, name, type, parent; limits: position [rad or m], effort [N·m or N], velocity [rad/s or m/s])")?;
    writeln!(
        out,
        "{:>3} {:<24} {:<11} {:<24} {:>8} {:>8} {:>8} {:>8}",
        "v", "joint", "type", "parent", "lower", "upper", "effort", "vel"
    )?;
    for j in &model.joints {
        let parent = if j.parent == 0 {
            "world".to_string()
        } else {
            model.joint(j.parent).name.clone()
        };
        let (lo, hi, eff, vel) = match j.kind {
            JointKind::FreeFlyer => (
                String::from("       -"),
                String::from("       -"),
                String::from("       -"),
                String::from("       -"),
            ),
            _ => (
                limit(j.limits.lower),
                limit(j.limits.upper),
                limit(j.limits.effort),
                limit(j.limits.velocity),
            ),
        };
        writeln!(
            out,
            "{:>3} {:<24} {:<11} {:<24} {lo} {hi} {eff} {vel}",
            j.idx_v,
            j.name,
            j.kind.label(),
            parent
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "bodies (one per moving joint, all welded links merged; COM in the joint frame)"
    )?;
    writeln!(out, "{:<24} {:>9} {:>27}", "joint", "mass [kg]", "com [m]")?;
    for j in &model.joints {
        let i = &j.inertia;
        writeln!(
            out,
            "{:<24} {:>9.6} ({:>7.4}, {:>7.4}, {:>7.4})",
            j.name, i.mass, i.com.x, i.com.y, i.com.z
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "frames (kind, carried by joint, world position at q = neutral [m])"
    )?;
    for (f, frame) in model.frames.iter().enumerate() {
        let kind = match frame.kind {
            FrameKind::Body => "link",
            FrameKind::Joint => "joint",
            FrameKind::FixedJoint => "fixed",
        };
        let joint = if frame.parent_joint == 0 {
            "world"
        } else {
            model.joint(frame.parent_joint).name.as_str()
        };
        let p = data.o_m_f[f].translation;
        writeln!(
            out,
            "{:<28} {:<6} {:<20} ({:>7.4}, {:>7.4}, {:>7.4})",
            frame.name, kind, joint, p.x, p.y, p.z
        )?;
    }
    out.flush()?;
    Ok(())
}
