//! Choosing the robot model from the command line.

use anyhow::{Context, Result};
use clap::ValueEnum;
use locoman_model::assets::BuiltinRobot;
use locoman_model::{load_urdf_file, BaseKind, Model};
use std::path::PathBuf;

/// A built-in robot.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Robot {
    /// Go1 with two loco-manipulators (default).
    Locoman,
    /// Plain Go1.
    Go1,
}

/// How the root link is attached.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Base {
    /// Free-flyer root joint.
    Floating,
    /// Root welded to the world.
    Fixed,
}

/// Robot selection shared by the subcommands.
#[derive(clap::Args, Debug)]
pub struct RobotArgs {
    /// A URDF file to load instead of a built-in robot.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// Built-in robot, when no --urdf is given.
    #[arg(long, value_enum, default_value = "locoman")]
    pub robot: Robot,
    /// Base attachment.
    #[arg(long, value_enum, default_value = "floating")]
    pub base: Base,
}

impl RobotArgs {
    /// Loads the selected model.
    pub fn load(&self) -> Result<Model> {
        let base = match self.base {
            Base::Floating => BaseKind::Floating,
            Base::Fixed => BaseKind::Fixed,
        };
        match &self.urdf {
            Some(path) => {
                load_urdf_file(path, base).with_context(|| format!("loading {}", path.display()))
            }
            None => {
                let builtin = match self.robot {
                    Robot::Locoman => BuiltinRobot::Locoman,
                    Robot::Go1 => BuiltinRobot::Go1,
                };
                Ok(locoman_model::load_urdf_str(builtin.urdf(), base)?)
            }
        }
    }
}
