use super::{Force, Vec3, Vec6};

/// A spatial motion vector (twist or spatial acceleration): `linear` [m/s] and `angular`
/// [rad/s], both expressed at the origin and in the axes of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Linear part (velocity of the point at the frame origin), m/s or m/s².
    pub linear: Vec3,
    /// Angular part, rad/s or rad/s².
    pub angular: Vec3,
}

impl Motion {
    /// Motion cross product `self × m` (the derivative of `m` moving with `self`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }

    /// Force cross product `self ×* f` (the dual action of a motion on a force).
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            linear: self.angular.cross(&f.linear),
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        }
    }

    /// Power pairing `⟨self, f⟩ = v·f + ω·τ` (W).
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.linear.dot(&f.linear) + self.angular.dot(&f.angular)
    }
}

spatial_vector_ops!(Motion);
