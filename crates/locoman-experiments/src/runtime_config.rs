//! The runtime's settings for a simulated scene.

use locoman_control::joint_pd::FrictionCompensation;
use locoman_control::wbic::WbcConfig;
use locoman_model::Model;
use locoman_runtime::RuntimeConfig;
use locoman_sim::{ActuatorModel, Scene};

/// The runtime's defaults for a run of `model` in `scene`: the PD stand at the scene's initial
/// height; when the scene's actuators are the real robot's, as on the robot, the leg motors'
/// friction fed forward ([`FrictionCompensation::GO1`]) and the actuators' rotor inertia in the
/// controller's mass matrix.
pub fn runtime_config(model: &Model, scene: &Scene) -> RuntimeConfig {
    let defaults = RuntimeConfig::standing_at(scene.sim.initial_height);
    let joint_armature = match scene.sim.actuators.model {
        ActuatorModel::Realistic => scene.sim.actuators.armature(model),
        ActuatorModel::Ideal => Vec::new(),
    };
    RuntimeConfig {
        wbc: WbcConfig {
            joint_armature,
            ..defaults.wbc.clone()
        },
        friction_compensation: friction_compensation(scene.sim.actuators.model),
        ..defaults
    }
}

/// The friction fed forward on the leg motors for `actuators`, as on the robot:
/// [`FrictionCompensation::GO1`] on the real robot's, none on ideal ones.
pub fn friction_compensation(actuators: ActuatorModel) -> FrictionCompensation {
    match actuators {
        ActuatorModel::Realistic => FrictionCompensation::GO1,
        ActuatorModel::Ideal => FrictionCompensation::OFF,
    }
}
