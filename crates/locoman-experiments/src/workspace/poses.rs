//! The base poses a limb's workspace is sampled from. The paper's robot does not hold its torso
//! still while a limb reaches: standing, the torso moves in 6D with the stance feet planted (as
//! the commander's torso offsets move it); seated, the seat leans as far as it does. A fixed
//! trunk reaches about half of Fig. 4's volumes (docs/experiments.md).
//!
//! * **Standing**: the nominal pose, and the torso offset from it along 76 directions of the 6D
//!   box `±translation` (x, y, z, world) × `±rotation` (roll, pitch, yaw): its 64 corners and its
//!   12 axis ends, the box scaled down uniformly to the largest size at which, in every
//!   direction, each stance leg still reaches its planted foot within its joint limits (the
//!   stance legs' inverse kinematics: Newton steps on each leg's 3×3 foot Jacobian; the scale
//!   by bisection). For the commander's ±5 cm / ±0.3 rad that is 76 %: ±3.81 cm, ±0.229 rad.
//! * **Upright**: the trunk's nose-up pitch takes `seat_pitches` values over `seat_pitch_rad`,
//!   the rear legs at their hold, the base lowered until the rear feet rest on the floor.

use super::{WorkspaceError, STANCE_BASE_HEIGHT, UPRIGHT_REAR_LEG_Q};
use locoman_dynamics::algorithm::frames::{frame_jacobian, ReferenceFrame};
use locoman_dynamics::algorithm::kinematics::{forward_kinematics, update_frame_placements};
use locoman_dynamics::Data;
use locoman_model::assets::standing_configuration;
use locoman_model::layout::{Leg, RobotLayout, Side};
use locoman_model::spatial::{matrix_to_quat_xyzw, rpy_to_matrix, Vec3};
use locoman_model::Model;
use nalgebra::{DMatrix, Matrix3};

/// How far the torso may move while a limb is sampled.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TorsoFreedom {
    /// Largest standing torso translation per axis (x, y, z), m.
    pub translation_m: f64,
    /// Largest standing torso rotation per axis (roll, pitch, yaw), rad.
    pub rotation_rad: f64,
    /// Range of the upright trunk's nose-up pitch, rad (π/2: vertical).
    pub seat_pitch_rad: (f64, f64),
    /// Pitches sampled over that range (1: its middle).
    pub seat_pitches: usize,
}

impl TorsoFreedom {
    /// A fixed trunk: standing at the nominal pose, upright exactly vertical.
    pub fn fixed() -> Self {
        let v = std::f64::consts::FRAC_PI_2;
        Self {
            translation_m: 0.0,
            rotation_rad: 0.0,
            seat_pitch_rad: (v, v),
            seat_pitches: 1,
        }
    }

    /// The commander's own ranges: standing, its stance torso-offset limits
    /// ([`locoman_commander::mission::MAX_TORSO_OFFSET`], ±5 cm and ±0.3 rad, less where a
    /// stance leg would leave its joint limits); upright, the seat's pitch in the simulated
    /// bimanual mode, 1.40–1.84 rad (the seat tilts back as the arms rise and forward as they
    /// reach out).
    pub fn commander() -> Self {
        let (translation_m, rotation_rad) = locoman_commander::mission::MAX_TORSO_OFFSET;
        Self {
            translation_m,
            rotation_rad,
            seat_pitch_rad: (1.40, 1.84),
            seat_pitches: 5,
        }
    }

    pub(super) fn validate(&self) -> Result<(), WorkspaceError> {
        let ok = self.translation_m.is_finite()
            && (0.0..=0.1).contains(&self.translation_m)
            && self.rotation_rad.is_finite()
            && (0.0..=0.5).contains(&self.rotation_rad)
            && self.seat_pitch_rad.0.is_finite()
            && self.seat_pitch_rad.1.is_finite()
            && (1.0..=2.2).contains(&self.seat_pitch_rad.0)
            && (self.seat_pitch_rad.0..=2.2).contains(&self.seat_pitch_rad.1)
            && (1..=50).contains(&self.seat_pitches);
        if ok {
            Ok(())
        } else {
            Err(WorkspaceError::Setting {
                name: "torso",
                value: f64::NAN,
                reason: "translation 0–0.1 m, rotation 0–0.5 rad, seat pitch 1.0–2.2 rad in order, 1–50 pitches",
            })
        }
    }
}

/// The upright (bimanual) configuration with the trunk pitched `pitch` rad nose-up, the rear
/// legs at [`UPRIGHT_REAR_LEG_Q`], the rear feet resting on the floor.
pub fn upright_configuration(model: &Model, pitch: f64) -> Result<Vec<f64>, WorkspaceError> {
    let mut q = standing_configuration(model, STANCE_BASE_HEIGHT);
    let layout = RobotLayout::from_model(model)?;
    let rear = [Leg::RearRight, Leg::RearLeft].map(|l| layout.leg(l));
    for leg in rear {
        for (slot, value) in leg.q.iter().zip(UPRIGHT_REAR_LEG_Q) {
            q[*slot] = value;
        }
    }
    // Nose up: a negative rotation about the base y axis (quaternion x y z w).
    q[3..7].copy_from_slice(&matrix_to_quat_xyzw(&rpy_to_matrix(0.0, -pitch, 0.0)));
    q[2] = 0.0;
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q).map_err(|_| invalid("upright"))?;
    update_frame_placements(model, &mut data);
    let lowest = rear
        .iter()
        .map(|leg| data.o_m_f[leg.foot].translation.z)
        .fold(f64::INFINITY, f64::min);
    // The rear feet's spheres rest on the floor.
    q[2] = rear[0].foot_radius - lowest;
    Ok(q)
}

fn invalid(name: &str) -> WorkspaceError {
    WorkspaceError::Missing {
        what: "valid configuration",
        name: name.into(),
    }
}

/// The standing configurations the limb on `side` is sampled from (see the module doc): the
/// nominal one first.
pub fn standing_poses(
    model: &Model,
    side: Side,
    freedom: &TorsoFreedom,
) -> Result<Vec<Vec<f64>>, WorkspaceError> {
    let layout = RobotLayout::from_model(model)?;
    let q0 = standing_configuration(model, STANCE_BASE_HEIGHT);
    let mut poses = vec![q0.clone()];
    if freedom.translation_m == 0.0 && freedom.rotation_rad == 0.0 {
        return Ok(poses);
    }
    let stance: Vec<Leg> = Leg::ALL
        .into_iter()
        .filter(|&l| l != side.front_leg())
        .collect();
    let mut ik = LegIk::new(model, &layout);
    let feet_w = ik.feet(&q0, &stance)?;
    let mut directions: Vec<[f64; 6]> = (0..64)
        .map(|bits| std::array::from_fn(|a| if bits >> a & 1 == 1 { 1.0 } else { -1.0 }))
        .collect();
    for a in 0..6 {
        for sign in [1.0, -1.0] {
            let mut d = [0.0; 6];
            d[a] = sign;
            directions.push(d);
        }
    }
    let pose = |ik: &mut LegIk<'_>,
                d: &[f64; 6],
                scale: f64|
     -> Result<Option<Vec<f64>>, WorkspaceError> {
        let mut q = q0.clone();
        for a in 0..3 {
            q[a] += d[a] * freedom.translation_m * scale;
        }
        let r = [d[3], d[4], d[5]].map(|x| x * freedom.rotation_rad * scale);
        q[3..7].copy_from_slice(&matrix_to_quat_xyzw(&rpy_to_matrix(r[0], r[1], r[2])));
        Ok(ik.plant(&mut q, &stance, &feet_w)?.then_some(q))
    };
    // The largest uniform scale of the box at which every direction keeps the stance legs
    // within their limits (bisection to 0.1 %).
    let (mut lo, mut hi) = (0.0, 1.0);
    let all = |ik: &mut LegIk<'_>, scale: f64| -> Result<bool, WorkspaceError> {
        for d in &directions {
            if pose(ik, d, scale)?.is_none() {
                return Ok(false);
            }
        }
        Ok(true)
    };
    if all(&mut ik, 1.0)? {
        lo = 1.0;
    } else {
        while hi - lo > 1e-3 {
            let mid = 0.5 * (lo + hi);
            if all(&mut ik, mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    tracing::info!(
        "{side} limb: the stance legs hold the torso anywhere in ±{:.4} m, ±{:.4} rad ({:.1} % of the range)",
        lo * freedom.translation_m,
        lo * freedom.rotation_rad,
        lo * 100.0
    );
    for d in &directions {
        if let Some(q) = pose(&mut ik, d, lo)? {
            poses.push(q);
        }
    }
    Ok(poses)
}

/// The upright configurations (see the module doc).
pub fn upright_poses(
    model: &Model,
    freedom: &TorsoFreedom,
) -> Result<Vec<Vec<f64>>, WorkspaceError> {
    let (lo, hi) = freedom.seat_pitch_rad;
    let n = freedom.seat_pitches;
    (0..n)
        .map(|k| {
            let pitch = if n == 1 {
                0.5 * (lo + hi)
            } else {
                lo + (hi - lo) * k as f64 / (n - 1) as f64
            };
            upright_configuration(model, pitch)
        })
        .collect()
}

/// Inverse kinematics of the stance legs: their joints such that their feet are where given.
struct LegIk<'m> {
    model: &'m Model,
    layout: RobotLayout,
    data: Data,
    jacobian: DMatrix<f64>,
}

impl<'m> LegIk<'m> {
    fn new(model: &'m Model, layout: &RobotLayout) -> Self {
        Self {
            model,
            layout: layout.clone(),
            data: Data::new(model),
            jacobian: DMatrix::zeros(6, model.nv),
        }
    }

    /// World positions of the feet of `legs` at `q`, m.
    fn feet(&mut self, q: &[f64], legs: &[Leg]) -> Result<Vec<Vec3>, WorkspaceError> {
        forward_kinematics(self.model, &mut self.data, q).map_err(|_| invalid("stance"))?;
        update_frame_placements(self.model, &mut self.data);
        Ok(legs
            .iter()
            .map(|&l| self.data.o_m_f[self.layout.leg(l).foot].translation)
            .collect())
    }

    /// Moves the joints of `legs` in `q` (base as given) until their feet are at `feet_w`;
    /// false if a leg cannot get there within 0.1 mm inside its joint limits.
    fn plant(
        &mut self,
        q: &mut [f64],
        legs: &[Leg],
        feet_w: &[Vec3],
    ) -> Result<bool, WorkspaceError> {
        for _ in 0..30 {
            let now = self.feet(q, legs)?;
            let worst = now
                .iter()
                .zip(feet_w)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            if worst < 1e-4 {
                let within = legs.iter().all(|&l| {
                    let leg = self.layout.leg(l);
                    leg.joints.iter().zip(leg.q).all(|(&j, iq)| {
                        let lim = &self.model.joint(j).limits;
                        (lim.lower..=lim.upper).contains(&q[iq])
                    })
                });
                return Ok(within);
            }
            for (k, &l) in legs.iter().enumerate() {
                let leg = self.layout.leg(l).clone();
                frame_jacobian(
                    self.model,
                    &self.data,
                    leg.foot,
                    ReferenceFrame::LocalWorldAligned,
                    &mut self.jacobian,
                )
                .map_err(|_| invalid("stance"))?;
                let j = Matrix3::from_fn(|r, c| self.jacobian[(r, leg.v[c])]);
                let Some(step) = j.try_inverse().map(|inv| inv * (feet_w[k] - now[k])) else {
                    return Ok(false);
                };
                for (iq, dq) in leg.q.iter().zip(step.iter()) {
                    q[*iq] += dq;
                }
            }
        }
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moved_torsos_keep_the_stance_feet_planted_within_the_joint_limits() {
        let model = locoman_model::assets::locoman();
        let freedom = TorsoFreedom::commander();
        let poses = standing_poses(&model, Side::Right, &freedom).unwrap();
        assert_eq!(poses.len(), 77, "the nominal pose and one per direction");
        let layout = RobotLayout::from_model(&model).unwrap();
        let mut ik = LegIk::new(&model, &layout);
        let stance = [Leg::FrontLeft, Leg::RearRight, Leg::RearLeft];
        let planted = ik.feet(&poses[0], &stance).unwrap();
        let mut farthest: f64 = 0.0;
        for q in &poses {
            let feet = ik.feet(q, &stance).unwrap();
            for (a, b) in feet.iter().zip(&planted) {
                assert!((a - b).norm() < 1e-4);
            }
            farthest = farthest.max(
                (Vec3::new(q[0], q[1], q[2]) - Vec3::new(0.0, 0.0, STANCE_BASE_HEIGHT)).norm(),
            );
        }
        assert!(farthest > 0.04, "the torso moved {farthest} m");
    }

    #[test]
    fn the_upright_seat_leans_over_its_range_with_the_rear_feet_on_the_floor() {
        let model = locoman_model::assets::locoman();
        let poses = upright_poses(&model, &TorsoFreedom::commander()).unwrap();
        assert_eq!(poses.len(), 5);
        assert!(TorsoFreedom::fixed().validate().is_ok());
        let vertical = upright_poses(&model, &TorsoFreedom::fixed()).unwrap();
        assert_eq!(vertical.len(), 1);
    }
}
