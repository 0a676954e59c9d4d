use super::{Force, Vec3, Vec6};
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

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
    /// The zero motion.
    #[inline]
    pub fn zero() -> Self {
        Self {
            linear: Vec3::zeros(),
            angular: Vec3::zeros(),
        }
    }

    /// Builds a motion from its linear and angular parts.
    #[inline]
    pub fn new(linear: Vec3, angular: Vec3) -> Self {
        Self { linear, angular }
    }

    /// Builds a motion from a 6-vector `[linear; angular]`.
    #[inline]
    pub fn from_vector(v: &Vec6) -> Self {
        Self {
            linear: Vec3::new(v[0], v[1], v[2]),
            angular: Vec3::new(v[3], v[4], v[5]),
        }
    }

    /// The 6-vector `[linear; angular]`.
    #[inline]
    pub fn to_vector(&self) -> Vec6 {
        Vec6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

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

impl Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

impl AddAssign for Motion {
    #[inline]
    fn add_assign(&mut self, o: Motion) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

impl Sub for Motion {
    type Output = Motion;
    #[inline]
    fn sub(self, o: Motion) -> Motion {
        Motion {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}

impl Neg for Motion {
    type Output = Motion;
    #[inline]
    fn neg(self) -> Motion {
        Motion {
            linear: -self.linear,
            angular: -self.angular,
        }
    }
}

impl Mul<f64> for Motion {
    type Output = Motion;
    #[inline]
    fn mul(self, s: f64) -> Motion {
        Motion {
            linear: self.linear * s,
            angular: self.angular * s,
        }
    }
}
