//! Bimanual manipulation while **seated** on the rear legs: the controller of LocoMan's upright
//! pose once it is reached (the stand-up itself is not here yet).
//!
//! Seated with the reference's rear-leg hold `(0, 2.35, −2.17)`, the trunk rests on the rear
//! thighs and feet at about 100° of pitch. The base is *supported*, not balanced. The
//! floating-base WBIC does not model that support: its hierarchy puts the grippers' corrections
//! into base motion through the rear legs. Once the rear legs are held, as the reference holds
//! them, the front joints barely move, so the grippers sit off target. Left free, the rear
//! legs are asked for accelerations past the safety limit.
//!
//! So this controller treats each front limb (hip, thigh, calf, `joint_1..3`) as a 6-DoF arm
//! rooted at the measured base. Per tick and per side:
//! * the kinematic step `Δq = J⁺ e`, with `e` the gripper's 6D error `[p* − p; log(R* Rᵀ)]` in
//!   the world and `J` the 6×6 block of the gripper's LOCAL_WORLD_ALIGNED Jacobian on that limb;
//! * the rate `q̇* = J⁺ [ṗ*; ω*]`;
//! * feed-forward torques from the nonlinear effects `h(q, v)` of those joints.
//!
//! `J⁺` is a damped least-squares inverse (λ = 0.01), so a near-singular limb degrades
//! gracefully. Targets are clamped inside the joint limits. The rear legs hold their seat at
//! joint level; their targets are the caller's.

use crate::output::ControllerOutput;
use crate::wbic::{PoseTarget, WbcError};
use locoman_dynamics::algorithm::frames::{frame_jacobian, ReferenceFrame};
use locoman_dynamics::algorithm::kinematics::{forward_kinematics, update_frame_placements};
use locoman_dynamics::algorithm::rnea::nonlinear_effects;
use locoman_dynamics::Data;
use locoman_model::layout::{RobotLayout, Side};
use locoman_model::spatial::{log_so3, Vec3};
use locoman_model::{FrameIndex, Model};
use nalgebra::{DMatrix, Matrix6, Vector6};

/// Damping of the least-squares inverse.
const LAMBDA: f64 = 0.01;

/// One front limb: its joints (indices into `q` and `v`, and into the actuated order) and its
/// gripper frame.
#[derive(Debug, Clone)]
struct Limb {
    q_idx: [usize; 6],
    v_idx: [usize; 6],
    actuated: [usize; 6],
    gripper: FrameIndex,
    limits: [(f64, f64); 6],
}

/// What the joints the seated controller does not drive (the rear legs and the jaws' joints)
/// are to do, per actuated joint (model order); the front limbs' entries are overwritten.
#[derive(Debug, Clone, Copy)]
pub struct HoldTargets<'a> {
    /// Position targets, rad.
    pub q_des: &'a [f64],
    /// Velocity targets, rad/s.
    pub dq_des: &'a [f64],
    /// Feed-forward torques, N·m.
    pub tau_ff: &'a [f64],
}

/// The seated bimanual controller (see the module docs).
pub struct SeatedBimanual {
    model: Model,
    data: Data,
    jacobian: DMatrix<f64>,
    limbs: [Limb; 2],
    out: ControllerOutput,
}

impl SeatedBimanual {
    /// A controller for a LocoMan model: both front limbs (leg and arm joints) and their
    /// grippers from the model's [`RobotLayout`] ([`LayoutError::NoGrippers`](locoman_model::LayoutError::NoGrippers) for a Go1).
    ///
    /// ```
    /// use locoman_control::seated::SeatedBimanual;
    /// use locoman_control::wbic::WbcError;
    /// use locoman_model::{assets, LayoutError};
    ///
    /// assert!(SeatedBimanual::new(&assets::locoman()).is_ok());
    /// let go1 = SeatedBimanual::new(&assets::go1());
    /// assert!(matches!(go1, Err(WbcError::Layout(LayoutError::NoGrippers { .. }))));
    /// ```
    pub fn new(model: &Model) -> Result<Self, WbcError> {
        let layout = RobotLayout::from_model(model)?;
        let actuated: Vec<&locoman_model::Joint> = model.actuated_joints().collect();
        let limb = |side: Side| -> Result<Limb, WbcError> {
            let arm = layout.arm(side)?;
            let leg = layout.leg(side.front_leg());
            let mut l = Limb {
                q_idx: [0; 6],
                v_idx: [0; 6],
                actuated: [0; 6],
                gripper: arm.gripper,
                limits: [(0.0, 0.0); 6],
            };
            for (k, &joint) in leg.joints.iter().chain(&arm.joints).enumerate() {
                let a = layout
                    .actuated_index(joint)
                    .expect("leg and arm joints are actuated");
                let j = model.joint(joint);
                l.q_idx[k] = j.idx_q;
                l.v_idx[k] = j.idx_v;
                l.actuated[k] = a;
                l.limits[k] = (j.limits.lower, j.limits.upper);
            }
            Ok(l)
        };
        let n = actuated.len();
        Ok(Self {
            data: Data::new(model),
            jacobian: DMatrix::zeros(6, model.nv),
            limbs: [limb(Side::Right)?, limb(Side::Left)?],
            out: ControllerOutput {
                q_des: vec![0.0; n],
                dq_des: vec![0.0; n],
                tau_ff: vec![0.0; n],
                contact_forces: Vec::new(),
                ddq: Vec::new(),
            },
            model: model.clone(),
        })
    }

    /// The command for state `(q, v)` (model convention) and gripper targets (right, left),
    /// the other joints taking `hold`.
    pub fn compute(
        &mut self,
        q: &[f64],
        v: &[f64],
        grippers: &[PoseTarget; 2],
        hold: HoldTargets<'_>,
    ) -> Result<&ControllerOutput, WbcError> {
        if q.len() != self.model.nq || v.len() != self.model.nv {
            return Err(WbcError::BadInput {
                reason: "state of the wrong length".into(),
            });
        }
        let n = self.out.q_des.len();
        if [hold.q_des, hold.dq_des, hold.tau_ff]
            .iter()
            .any(|h| h.len() != n)
        {
            return Err(WbcError::BadInput {
                reason: format!("hold targets of the wrong length (the robot has {n} joints)"),
            });
        }
        self.out.q_des.copy_from_slice(hold.q_des);
        self.out.dq_des.copy_from_slice(hold.dq_des);
        self.out.tau_ff.copy_from_slice(hold.tau_ff);
        if q.iter().chain(v).any(|x| !x.is_finite()) {
            return Err(WbcError::BadInput {
                reason: "non-finite state".into(),
            });
        }
        let finite = |t: &PoseTarget| {
            let (p, o) = (&t.position, &t.orientation);
            [p.position, p.velocity, o.angular_velocity]
                .iter()
                .flat_map(|x| x.iter())
                .chain(o.rotation.iter())
                .all(|x| x.is_finite())
        };
        if !grippers.iter().all(finite) {
            return Err(WbcError::BadInput {
                reason: "non-finite gripper target".into(),
            });
        }
        forward_kinematics(&self.model, &mut self.data, q)?;
        update_frame_placements(&self.model, &mut self.data);
        nonlinear_effects(&self.model, &mut self.data, q, v)?;
        for (side, target) in grippers.iter().enumerate() {
            let limb = self.limbs[side].clone();
            frame_jacobian(
                &self.model,
                &self.data,
                limb.gripper,
                ReferenceFrame::LocalWorldAligned,
                &mut self.jacobian,
            )?;
            let mut j = Matrix6::zeros();
            for (c, &iv) in limb.v_idx.iter().enumerate() {
                for r in 0..6 {
                    j[(r, c)] = self.jacobian[(r, iv)];
                }
            }
            let m = &self.data.o_m_f[limb.gripper];
            let e_p = target.position.position - m.translation;
            let e_r = log_so3(&(target.orientation.rotation * m.rotation.transpose()));
            let err = Vector6::new(e_p.x, e_p.y, e_p.z, e_r.x, e_r.y, e_r.z);
            let w: Vec3 = target.orientation.angular_velocity;
            let rate = Vector6::new(
                target.position.velocity.x,
                target.position.velocity.y,
                target.position.velocity.z,
                w.x,
                w.y,
                w.z,
            );
            // Damped least squares: (JᵀJ + λ²I)⁻¹ Jᵀ.
            let jt = j.transpose();
            let Some(inv) = (jt * j + Matrix6::identity() * LAMBDA * LAMBDA).try_inverse() else {
                return Err(WbcError::BadInput {
                    reason: "singular limb Jacobian".into(),
                });
            };
            let pinv = inv * jt;
            let dq = pinv * err;
            let qd = pinv * rate;
            for k in 0..6 {
                let (lo, hi) = limb.limits[k];
                let a = limb.actuated[k];
                self.out.q_des[a] = (q[limb.q_idx[k]] + dq[k]).clamp(lo + 0.01, hi - 0.01);
                self.out.dq_des[a] = qd[k];
                self.out.tau_ff[a] = self.data.nle[limb.v_idx[k]];
            }
        }
        if self
            .out
            .q_des
            .iter()
            .zip(&self.out.dq_des)
            .zip(&self.out.tau_ff)
            .any(|((a, b), c)| !(a.is_finite() && b.is_finite() && c.is_finite()))
        {
            return Err(WbcError::BadInput {
                reason: "non-finite output".into(),
            });
        }
        Ok(&self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wbic::{OrientationTarget, PointTarget};
    use locoman_model::spatial::Mat3;

    /// The tests' controller, state `(q, v)` and hold targets `(q_des, dq_des, tau_ff)` that
    /// no controller would compute.
    struct Fixture {
        ctrl: SeatedBimanual,
        q: Vec<f64>,
        v: Vec<f64>,
        hold: (Vec<f64>, Vec<f64>, Vec<f64>),
    }

    impl Fixture {
        fn new() -> Self {
            let model = locoman_model::assets::locoman();
            let n = model.actuated_joints().count();
            Self {
                ctrl: SeatedBimanual::new(&model).unwrap(),
                q: locoman_model::assets::standing_configuration(&model, 0.37),
                v: vec![0.0; model.nv],
                hold: (
                    (0..n).map(|k| 0.01 * k as f64).collect(),
                    vec![0.0; n],
                    vec![0.5; n],
                ),
            }
        }
    }

    /// A gripper target at `x` m ahead, held still.
    fn target(x: f64) -> PoseTarget {
        PoseTarget {
            position: PointTarget::hold(Vec3::new(x, -0.16, 0.6)),
            orientation: OrientationTarget::hold(Mat3::identity()),
        }
    }

    #[test]
    fn bad_states_and_targets_are_errors_not_motion() {
        let Fixture {
            mut ctrl,
            q,
            v,
            hold: (hq, hd, ht),
        } = Fixture::new();
        let hold = HoldTargets {
            q_des: &hq,
            dq_des: &hd,
            tau_ff: &ht,
        };
        assert!(ctrl
            .compute(&q, &v, &[target(0.3), target(0.3)], hold)
            .is_ok());
        let e = ctrl
            .compute(&q, &v, &[target(f64::NAN), target(0.3)], hold)
            .unwrap_err();
        assert!(e.to_string().contains("gripper target"), "{e}");
        let mut bad = v.clone();
        bad[0] = f64::INFINITY;
        assert!(ctrl
            .compute(&q, &bad, &[target(0.3), target(0.3)], hold)
            .is_err());
        assert!(ctrl
            .compute(&q[1..], &v, &[target(0.3), target(0.3)], hold)
            .is_err());
        let short = HoldTargets {
            q_des: &hq[1..],
            ..hold
        };
        let e = ctrl
            .compute(&q, &v, &[target(0.3), target(0.3)], short)
            .unwrap_err();
        assert!(e.to_string().contains("hold targets"), "{e}");
    }

    /// Every joint gets a target: the front limbs' twelve from the controller, the others the
    /// hold's (no NaN left for the caller to merge).
    #[test]
    fn the_other_joints_take_the_hold_targets() {
        let Fixture {
            mut ctrl,
            q,
            v,
            hold: (hq, hd, ht),
        } = Fixture::new();
        let n = hq.len();
        let hold = HoldTargets {
            q_des: &hq,
            dq_des: &hd,
            tau_ff: &ht,
        };
        let target = target(0.3);
        let out = ctrl
            .compute(&q, &v, &[target, target], hold)
            .unwrap()
            .clone();
        let front: Vec<usize> = ctrl.limbs.iter().flat_map(|l| l.actuated).collect();
        assert_eq!(front.len(), 12);
        for k in 0..n {
            assert!(out.q_des[k].is_finite() && out.tau_ff[k].is_finite());
            if !front.contains(&k) {
                assert_eq!(
                    (out.q_des[k], out.dq_des[k], out.tau_ff[k]),
                    (hq[k], hd[k], ht[k]),
                    "joint {k}"
                );
            }
        }
        // The limbs are the controller's: their feed-forward is gravity, not the hold's 0.5.
        assert!(front.iter().any(|&k| out.tau_ff[k] != ht[k]));
    }
}
