use super::{skew, Force, Mat3, Mat6, Motion, Se3, Vec3};
use std::ops::{Add, AddAssign};

/// The spatial inertia of a rigid body, stored compactly as mass [kg], centre of mass [m] and
/// rotational inertia about the centre of mass [kg·m²], all in the axes of the frame it is
/// expressed in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, m.
    pub com: Vec3,
    /// Rotational inertia about the centre of mass, kg·m² (symmetric).
    pub inertia_com: Mat3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// A massless body.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vec3::zeros(),
            inertia_com: Mat3::zeros(),
        }
    }

    /// Builds an inertia from mass, centre of mass and rotational inertia about the COM.
    pub fn new(mass: f64, com: Vec3, inertia_com: Mat3) -> Self {
        Self {
            mass,
            com,
            inertia_com,
        }
    }

    /// `I · m`: the momentum of a body moving with twist `m`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        let linear = (m.linear - self.com.cross(&m.angular)) * self.mass;
        Force {
            linear,
            angular: self.inertia_com * m.angular + self.com.cross(&linear),
        }
    }

    /// Kinetic energy `½ mᵀ I m` of a body moving with twist `m`, J.
    pub fn kinetic_energy(&self, m: &Motion) -> f64 {
        0.5 * m.dot(&self.mul_motion(m))
    }

    /// The inertia expressed in frame `a`, given `a_m_b` and this inertia in `b`.
    #[inline]
    pub fn transformed(&self, a_m_b: &Se3) -> Inertia {
        Inertia {
            mass: self.mass,
            com: a_m_b.act_point(&self.com),
            inertia_com: a_m_b.rotation * self.inertia_com * a_m_b.rotation.transpose(),
        }
    }

    /// The 6×6 spatial inertia matrix (linear block first).
    pub fn to_matrix(&self) -> Mat6 {
        let mut out = Mat6::zeros();
        let c = skew(&self.com);
        let mc = c * self.mass;
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Mat3::identity() * self.mass));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mc));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc);
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.inertia_com - mc * c));
        out
    }
}

impl Add for Inertia {
    type Output = Inertia;
    /// Inertia of the rigid union of two bodies expressed in the same frame.
    fn add(self, o: Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia::zero();
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let d = skew(&(self.com - o.com));
        let inertia_com = self.inertia_com + o.inertia_com - d * d * (self.mass * o.mass / mass);
        Inertia {
            mass,
            com,
            inertia_com,
        }
    }
}

impl AddAssign for Inertia {
    fn add_assign(&mut self, o: Inertia) {
        *self = *self + o;
    }
}
