//! Raibert swing-leg planner (docs/reference-notes.md §14), with the velocity and acceleration of the profile as
//! feed-forward (the reference sends zeros).
//!
//! On swing onset the foot's start is latched; the foot rises along a smooth cubic to an apex
//! `foot_height` above its hip and falls to the landing point `hip + clip(v_hip · T_stance / 2)`
//! one sphere radius above the ground (spec: 46 % of the swing to the apex).

use locoman_control::wbic::PointTarget;
use locoman_model::spatial::{Mat3, Vec3};

/// Raibert planner parameters (docs/reference-notes.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaibertParams {
    /// Hip positions in the base frame (FR, FL, RR, RL), m.
    pub hips_b: [Vec3; 4],
    /// Swing apex above the ground, m.
    pub foot_height: f64,
    /// Landing clearance above the ground, m.
    pub landing_clearance: f64,
    /// Fraction of the swing spent rising to the apex.
    pub apex_fraction: f64,
    /// Clip of the landing offset along x and y, m.
    pub step_clip: (f64, f64),
    /// Foot sphere radius (the foot frame is its centre), m.
    pub foot_radius: f64,
}

impl Default for RaibertParams {
    fn default() -> Self {
        let (x, y) = (0.1881, 0.12675);
        Self {
            hips_b: [
                Vec3::new(x, -y, 0.0),
                Vec3::new(x, y, 0.0),
                Vec3::new(-x, -y, 0.0),
                Vec3::new(-x, y, 0.0),
            ],
            foot_height: 0.08,
            landing_clearance: 0.0,
            apex_fraction: 0.46,
            step_clip: (0.15, 0.08),
            foot_radius: 0.02,
        }
    }
}

/// Smooth cubic `b(t) = 3t² − 2t³` and its first two derivatives.
fn cubic(t: f64) -> (f64, f64, f64) {
    let t = t.clamp(0.0, 1.0);
    (
        3.0 * t * t - 2.0 * t * t * t,
        6.0 * t - 6.0 * t * t,
        6.0 - 12.0 * t,
    )
}

/// Swing trajectories for the four legs.
#[derive(Debug, Clone)]
pub struct SwingPlanner {
    params: RaibertParams,
    start: [Option<Vec3>; 4],
}

impl SwingPlanner {
    /// A planner with no swing in progress.
    pub fn new(params: RaibertParams) -> Self {
        Self {
            params,
            start: [None; 4],
        }
    }

    /// Sets the swing apex above the ground, m (non-finite or negative values are ignored).
    pub fn set_foot_height(&mut self, height: f64) {
        if height.is_finite() && height >= 0.0 {
            self.params.foot_height = height;
        }
    }

    /// Ends leg `leg`'s swing (on touchdown), so the next swing latches a new start.
    pub fn land(&mut self, leg: usize) {
        self.start[leg] = None;
    }

    /// The target of swinging leg `leg` at swing progress `s ∈ [0, 1]` (duration `t_swing`),
    /// given the torso position and orientation (world), its world velocity and body angular
    /// velocity, the foot's current position (latched at onset) and the stance duration.
    #[allow(clippy::too_many_arguments)]
    pub fn target(
        &mut self,
        leg: usize,
        s: f64,
        t_swing: f64,
        t_stance: f64,
        torso_p: Vec3,
        torso_r: &Mat3,
        torso_v_w: Vec3,
        torso_w_b: Vec3,
        foot_now: Vec3,
    ) -> PointTarget {
        let p = &self.params;
        let start = *self.start[leg].get_or_insert(foot_now);
        let hip_b = p.hips_b[leg];
        let hip_w = torso_p + torso_r * hip_b;
        let v_hip = torso_v_w + torso_r * torso_w_b.cross(&hip_b);
        let ground = p.foot_radius;
        let apex = Vec3::new(hip_w.x, hip_w.y, ground + p.foot_height);
        let land = Vec3::new(
            hip_w.x + (v_hip.x * t_stance / 2.0).clamp(-p.step_clip.0, p.step_clip.0),
            hip_w.y + (v_hip.y * t_stance / 2.0).clamp(-p.step_clip.1, p.step_clip.1),
            ground + p.landing_clearance,
        );
        let (a, b, seg, frac) = if s < p.apex_fraction {
            (start, apex, s / p.apex_fraction, p.apex_fraction)
        } else {
            (
                apex,
                land,
                (s - p.apex_fraction) / (1.0 - p.apex_fraction),
                1.0 - p.apex_fraction,
            )
        };
        let (f, df, ddf) = cubic(seg);
        let dur = (frac * t_swing).max(1e-6);
        PointTarget {
            position: a + (b - a) * f,
            velocity: (b - a) * (df / dur),
            acceleration: (b - a) * (ddf / (dur * dur)),
        }
    }
}
