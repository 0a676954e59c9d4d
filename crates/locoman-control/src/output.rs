//! [`ControllerOutput`]: what every controller of this crate hands the joint-level PD, the
//! whole-body controller and the seated bimanual one alike.

use locoman_model::spatial::Vec3;

/// A controller's output for the joint-level PD (actuated joints, model order): a target for
/// every joint.
#[derive(Debug, PartialEq, Default)]
pub struct ControllerOutput {
    /// Position targets, rad.
    pub q_des: Vec<f64>,
    /// Velocity targets, rad/s.
    pub dq_des: Vec<f64>,
    /// Feed-forward torques, N·m.
    pub tau_ff: Vec<f64>,
    /// Contact forces of the stance feet (world frame, N), in FR, FL, RR, RL order; empty for a
    /// controller without a contact QP (the seated one).
    pub contact_forces: Vec<Vec3>,
    /// The generalized acceleration the torques realise (base in the base frame); empty for a
    /// controller that does not solve for it (the seated one).
    pub ddq: Vec<f64>,
}

impl Clone for ControllerOutput {
    fn clone(&self) -> Self {
        Self {
            q_des: self.q_des.clone(),
            dq_des: self.dq_des.clone(),
            tau_ff: self.tau_ff.clone(),
            contact_forces: self.contact_forces.clone(),
            ddq: self.ddq.clone(),
        }
    }

    /// Field by field, reusing this one's buffers (the derived one would allocate every call):
    /// the controllers keep their last safe output this way each tick.
    fn clone_from(&mut self, source: &Self) {
        self.q_des.clone_from(&source.q_des);
        self.dq_des.clone_from(&source.dq_des);
        self.tau_ff.clone_from(&source.tau_ff);
        self.contact_forces.clone_from(&source.contact_forces);
        self.ddq.clone_from(&source.ddq);
    }
}
