//! Leg kinematics shared by the estimators: the four feet relative to the base, from joint
//! positions and rates alone (base at the identity, at rest).

use crate::EstimatorError;
use locoman_dynamics::algorithm::{frames, kinematics};
use locoman_dynamics::{Data, ReferenceFrame};
use locoman_model::spatial::{Mat3, Vec3};
use locoman_model::{FrameIndex, JointKind, Model, RobotLayout};

/// The feet relative to the base (base frame): positions, velocities, orientations and angular
/// velocities of the foot-sphere centres.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Feet {
    pub pos: [Vec3; 4],
    pub vel: [Vec3; 4],
    pub rot: [Mat3; 4],
    pub omega: [Vec3; 4],
}

/// Forward kinematics of the legs with preallocated buffers.
pub(crate) struct Legs {
    pub model: Model,
    data: Data,
    feet: [FrameIndex; 4],
    /// Configuration with the base at the identity and the last measured joints.
    pub q: Vec<f64>,
    /// Velocity with the base at rest and the last measured joint rates.
    pub v: Vec<f64>,
    /// Foot sphere radius, m.
    pub radius: f64,
}

impl Legs {
    pub fn new(model: &Model) -> Result<Self, EstimatorError> {
        if model.free_flyers.first() != Some(&1) {
            return Err(EstimatorError::Model {
                reason: "needs a floating base".into(),
            });
        }
        let layout = RobotLayout::from_model(model).map_err(|e| EstimatorError::Model {
            reason: e.to_string(),
        })?;
        let feet = layout.feet();
        let radius = layout.legs()[0].foot_radius;
        Ok(Self {
            model: model.clone(),
            data: Data::new(model),
            feet,
            q: model.neutral_configuration(),
            v: vec![0.0; model.nv],
            radius,
        })
    }

    /// Measures the feet from joint positions and rates (actuated order).
    pub fn measure(&mut self, joints_q: &[f64], joints_dq: &[f64]) -> Result<Feet, EstimatorError> {
        let n = self.model.actuated_joints().count();
        if joints_q.len() != n || joints_dq.len() != n {
            return Err(EstimatorError::BadMeasurement {
                reason: format!(
                    "{} / {} joint values for {n} joints",
                    joints_q.len(),
                    joints_dq.len()
                ),
            });
        }
        if joints_q.iter().chain(joints_dq).any(|x| !x.is_finite()) {
            return Err(EstimatorError::BadMeasurement {
                reason: "a joint reading is not finite".into(),
            });
        }
        for (k, j) in self
            .model
            .joints
            .iter()
            .filter(|j| j.kind != JointKind::FreeFlyer)
            .enumerate()
        {
            self.q[j.idx_q] = joints_q[k];
            self.v[j.idx_v] = joints_dq[k];
        }
        self.q[..7].copy_from_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        self.v[..6].fill(0.0);
        let bad = |e: locoman_dynamics::DynamicsError| EstimatorError::BadMeasurement {
            reason: e.to_string(),
        };
        kinematics::forward_kinematics_velocity(&self.model, &mut self.data, &self.q, &self.v)
            .map_err(bad)?;
        let mut feet = Feet {
            pos: [Vec3::zeros(); 4],
            vel: [Vec3::zeros(); 4],
            rot: [Mat3::identity(); 4],
            omega: [Vec3::zeros(); 4],
        };
        for (k, &f) in self.feet.iter().enumerate() {
            let fr = &self.model.frames[f];
            let m = self.data.o_m_i[fr.parent_joint] * fr.placement;
            feet.pos[k] = m.translation;
            feet.rot[k] = m.rotation;
            let tw = frames::frame_velocity(
                &self.model,
                &self.data,
                f,
                ReferenceFrame::LocalWorldAligned,
            )
            .map_err(bad)?;
            feet.vel[k] = tw.linear;
            feet.omega[k] = tw.angular;
        }
        Ok(feet)
    }
}
