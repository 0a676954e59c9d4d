use super::{Vec3, Vec6};
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A spatial force (wrench or momentum): `linear` force [N] and `angular` moment [N·m] about the
/// origin of the frame it is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Linear part (force), N.
    pub linear: Vec3,
    /// Angular part (moment about the frame origin), N·m.
    pub angular: Vec3,
}

impl Force {
    /// The zero force.
    #[inline]
    pub fn zero() -> Self {
        Self {
            linear: Vec3::zeros(),
            angular: Vec3::zeros(),
        }
    }

    /// Builds a force from its linear and angular parts.
    #[inline]
    pub fn new(linear: Vec3, angular: Vec3) -> Self {
        Self { linear, angular }
    }

    /// Builds a force from a 6-vector `[linear; angular]`.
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
}

impl Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

impl AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

impl Sub for Force {
    type Output = Force;
    #[inline]
    fn sub(self, o: Force) -> Force {
        Force {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}

impl Neg for Force {
    type Output = Force;
    #[inline]
    fn neg(self) -> Force {
        Force {
            linear: -self.linear,
            angular: -self.angular,
        }
    }
}

impl Mul<f64> for Force {
    type Output = Force;
    #[inline]
    fn mul(self, s: f64) -> Force {
        Force {
            linear: self.linear * s,
            angular: self.angular * s,
        }
    }
}
