use super::{skew, Force, Mat3, Mat6, Motion, Vec3};
use std::ops::Mul;

/// A rigid transform `a_m_b` (rotation and translation) that maps coordinates in frame `b` to
/// frame `a`: `x_a = rotation · x_b + translation`. Translation in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3 {
    /// Rotation `R_ab` (columns: the axes of `b` written in `a`).
    pub rotation: Mat3,
    /// Position of the origin of `b` written in `a`, m.
    pub translation: Vec3,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity transform.
    #[inline]
    pub fn identity() -> Self {
        Self {
            rotation: Mat3::identity(),
            translation: Vec3::zeros(),
        }
    }

    /// Builds a transform from a rotation matrix and a translation.
    #[inline]
    pub fn new(rotation: Mat3, translation: Vec3) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// The inverse transform `b_m_a`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// Maps a point from `b` to `a` coordinates.
    #[inline]
    pub fn act_point(&self, x: &Vec3) -> Vec3 {
        self.rotation * x + self.translation
    }

    /// Maps a point from `a` to `b` coordinates.
    #[inline]
    pub fn act_inv_point(&self, x: &Vec3) -> Vec3 {
        self.rotation.tr_mul(&(x - self.translation))
    }

    /// Re-expresses a motion given in `b` in frame `a`.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let angular = self.rotation * m.angular;
        Motion {
            linear: self.rotation * m.linear + self.translation.cross(&angular),
            angular,
        }
    }

    /// Re-expresses a motion given in `a` in frame `b`.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        Motion {
            linear: self
                .rotation
                .tr_mul(&(m.linear - self.translation.cross(&m.angular))),
            angular: self.rotation.tr_mul(&m.angular),
        }
    }

    /// Re-expresses a force given in `b` in frame `a`.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let linear = self.rotation * f.linear;
        Force {
            linear,
            angular: self.rotation * f.angular + self.translation.cross(&linear),
        }
    }

    /// Re-expresses a force given in `a` in frame `b`.
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        Force {
            linear: self.rotation.tr_mul(&f.linear),
            angular: self
                .rotation
                .tr_mul(&(f.angular - self.translation.cross(&f.linear))),
        }
    }

    /// The 6×6 motion transform `X` with `[v_a; ω_a] = X [v_b; ω_b]`.
    pub fn action_matrix(&self) -> Mat6 {
        let mut x = Mat6::zeros();
        let pr = skew(&self.translation) * self.rotation;
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(0, 3).copy_from(&pr);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        x
    }

    /// The 6×6 force transform `X*` with `[f_a; τ_a] = X* [f_b; τ_b]` (equal to `X⁻ᵀ`).
    pub fn force_action_matrix(&self) -> Mat6 {
        let mut x = Mat6::zeros();
        let pr = skew(&self.translation) * self.rotation;
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&pr);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        x
    }
}

impl Mul for Se3 {
    type Output = Se3;
    /// Composition `a_m_b * b_m_c = a_m_c`.
    #[inline]
    fn mul(self, o: Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * o.rotation,
            translation: self.rotation * o.translation + self.translation,
        }
    }
}

impl Mul<&Se3> for &Se3 {
    type Output = Se3;
    #[inline]
    fn mul(self, o: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * o.rotation,
            translation: self.rotation * o.translation + self.translation,
        }
    }
}
