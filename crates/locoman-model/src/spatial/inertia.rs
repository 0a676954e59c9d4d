use super::{skew, Force, Mat3, Mat6, Motion, Se3, Vec3};
use std::ops::{Add, AddAssign};

/// The parallel-axis term `m (|d|² E − d dᵀ) = −m [d]×²` (symmetric), kg·m²: what a point mass
/// `m` at offset `d` adds to a rotational inertia.
#[inline]
fn parallel_axis(d: &Vec3, m: f64) -> Mat3 {
    let (xx, yy, zz) = (d.x * d.x, d.y * d.y, d.z * d.z);
    let (xy, xz, yz) = (-m * d.x * d.y, -m * d.x * d.z, -m * d.y * d.z);
    Mat3::new(
        m * (yy + zz),
        xy,
        xz,
        xy,
        m * (xx + zz),
        yz,
        xz,
        yz,
        m * (xx + yy),
    )
}

/// The spatial inertia of a rigid body, stored compactly as mass (kg), centre of mass (m) and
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
    /// Inertia of the rigid union of two bodies expressed in the same frame (parallel-axis
    /// theorem about the common centre of mass).
    #[inline]
    fn add(self, o: Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: Vec3::zeros(),
                inertia_com: self.inertia_com + o.inertia_com,
            };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let d = self.com - o.com;
        let k = self.mass * o.mass / mass;
        let shift = parallel_axis(&d, k);
        Inertia {
            mass,
            com,
            inertia_com: self.inertia_com + o.inertia_com + shift,
        }
    }
}

impl AddAssign for Inertia {
    #[inline]
    fn add_assign(&mut self, o: Inertia) {
        *self = *self + o;
    }
}

/// A spatial inertia stored by its moments about the frame origin: mass (kg), first moment
/// `h = m c` [kg·m] and rotational inertia about the origin `I_O = I_c − m [c]×²` [kg·m²].
///
/// Unlike [`Inertia`], two of these in the same frame add component-wise (no division, no
/// parallel-axis shift), which makes it the cheap accumulator for composite bodies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaMoments {
    /// Mass, kg.
    pub mass: f64,
    /// First moment of mass `m c`, kg·m.
    pub first_moment: Vec3,
    /// Rotational inertia about the frame origin, kg·m² (symmetric).
    pub inertia_origin: Mat3,
}

impl InertiaMoments {
    /// A massless body.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vec3::zeros(),
            inertia_origin: Mat3::zeros(),
        }
    }

    /// The moments of inertia `i` (expressed in frame `b`) expressed in frame `a`, given `a_m_b`.
    #[inline]
    pub fn from_inertia(i: &Inertia, a_m_b: &Se3) -> Self {
        let c = a_m_b.act_point(&i.com);
        let r = &a_m_b.rotation;
        // R I Rᵀ, computing only the six distinct entries of the symmetric result.
        let ri = r * i.inertia_com;
        let e = |a: usize, b: usize| ri.row(a).dot(&r.row(b));
        let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
        let rotated = Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let m = i.mass;
        let shift = parallel_axis(&c, m);
        Self {
            mass: m,
            first_moment: c * m,
            inertia_origin: rotated + shift,
        }
    }

    /// `I · v`: the momentum of a body moving with twist `v` (both in this frame).
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            linear: v.linear * self.mass - self.first_moment.cross(&v.angular),
            angular: self.inertia_origin * v.angular + self.first_moment.cross(&v.linear),
        }
    }
}

impl AddAssign for InertiaMoments {
    #[inline]
    fn add_assign(&mut self, o: InertiaMoments) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.inertia_origin += o.inertia_origin;
    }
}
