//! A calibrated camera: the pinhole model with the usual Brown–Conrady distortion (OpenCV's
//! five coefficients `k1 k2 p1 p2 k3`), and its pose in the world.
//!
//! Camera frame as OpenCV's: `z` along the optical axis, `x` to the right of the image, `y`
//! down it; pixels `(u, v)` from the top-left pixel's centre at `(0, 0)`.
//!
//! With `(x, y)` a point's normalised coordinates (`X/Z`, `Y/Z`) and `r² = x² + y²`, the
//! distorted coordinates are
//! `x' = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2 x²)`,
//! `y' = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y²) + 2 p2 x y`, and the pixel is
//! `(fx x' + cx, fy y' + cy)`.

use locoman_model::spatial::{Mat3, Se3, Vec3};
use nalgebra::{Matrix2, Matrix2x3, Vector2};

/// A pixel position `(u, v)`, px.
pub type Pixel = Vector2<f64>;

/// A camera's intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal lengths `fx, fy`, px.
    pub focal: [f64; 2],
    /// Principal point `cx, cy`, px.
    pub principal: [f64; 2],
    /// Distortion `k1 k2 p1 p2 k3` (radial, tangential, radial).
    pub distortion: [f64; 5],
}

impl Intrinsics {
    /// Distorted normalised coordinates of undistorted ones, and the 2 × 2 Jacobian.
    pub fn distort(&self, x: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (a, b) = (x.x, x.y);
        let r2 = a * a + b * b;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // d radial / d r².
        let dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        let xd = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a);
        let yd = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b;
        let j = Matrix2::new(
            radial + 2.0 * a * a * dradial + 2.0 * p1 * b + 6.0 * p2 * a,
            2.0 * a * b * dradial + 2.0 * p1 * a + 2.0 * p2 * b,
            2.0 * a * b * dradial + 2.0 * p1 * a + 2.0 * p2 * b,
            radial + 2.0 * b * b * dradial + 6.0 * p1 * b + 2.0 * p2 * a,
        );
        (Vector2::new(xd, yd), j)
    }

    /// Undistorted normalised coordinates of distorted ones (Newton's method on
    /// [`Self::distort`]; `None` where it does not converge, far outside the calibrated field).
    pub fn undistort(&self, xd: Vector2<f64>) -> Option<Vector2<f64>> {
        if self.distortion == [0.0; 5] {
            return Some(xd);
        }
        let mut x = xd;
        for _ in 0..30 {
            let (d, j) = self.distort(x);
            let e = d - xd;
            if e.norm() < 1e-14 {
                return Some(x);
            }
            x -= j.try_inverse()? * e;
        }
        ((self.distort(x).0 - xd).norm() < 1e-9).then_some(x)
    }

    /// The pixel of undistorted normalised coordinates `x`, and its Jacobian.
    pub fn pixel_of(&self, x: Vector2<f64>) -> (Pixel, Matrix2<f64>) {
        let (d, j) = self.distort(x);
        let f = Matrix2::new(self.focal[0], 0.0, 0.0, self.focal[1]);
        (
            Pixel::new(
                self.focal[0] * d.x + self.principal[0],
                self.focal[1] * d.y + self.principal[1],
            ),
            f * j,
        )
    }

    /// The undistorted normalised coordinates of pixel `px`.
    pub fn normalised(&self, px: Pixel) -> Option<Vector2<f64>> {
        self.undistort(Vector2::new(
            (px.x - self.principal[0]) / self.focal[0],
            (px.y - self.principal[1]) / self.focal[1],
        ))
    }
}

/// A camera of a rig: its image size, intrinsics and pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Name (a replay folder's sub-folder, a log label).
    pub name: String,
    /// Image width and height, px.
    pub resolution: [u32; 2],
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// The camera frame in the world: `p_w = world_from_camera · p_c`.
    pub world_from_camera: Se3,
}

/// Points nearer the image plane than this (m, along the optical axis) do not project.
const MIN_DEPTH: f64 = 1e-3;

impl Camera {
    /// The point `p_c` in the camera frame, m.
    pub fn to_camera(&self, p_w: &Vec3) -> Vec3 {
        self.world_from_camera.act_inv_point(p_w)
    }

    /// The pixel of world point `p_w` (m); `None` behind or at the camera.
    pub fn project(&self, p_w: &Vec3) -> Option<Pixel> {
        let p = self.to_camera(p_w);
        (p.z > MIN_DEPTH).then(|| {
            self.intrinsics
                .pixel_of(Vector2::new(p.x / p.z, p.y / p.z))
                .0
        })
    }

    /// The pixel of world point `p_w` and its Jacobian with respect to `p_w` (px/m).
    pub fn project_with_jacobian(&self, p_w: &Vec3) -> Option<(Pixel, Matrix2x3<f64>)> {
        let p = self.to_camera(p_w);
        if p.z <= MIN_DEPTH {
            return None;
        }
        let iz = 1.0 / p.z;
        let (px, j) = self.intrinsics.pixel_of(Vector2::new(p.x * iz, p.y * iz));
        let dn_dpc = Matrix2x3::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz);
        let r_cw: Mat3 = self.world_from_camera.rotation.transpose();
        Some((px, j * dn_dpc * r_cw))
    }

    /// Whether pixel `px` lies inside the image (with `margin` px to spare).
    pub fn sees(&self, px: &Pixel, margin: f64) -> bool {
        px.x >= margin
            && px.y >= margin
            && px.x <= self.resolution[0] as f64 - 1.0 - margin
            && px.y <= self.resolution[1] as f64 - 1.0 - margin
    }

    /// The world ray through pixel `px`: the camera centre and a unit direction.
    pub fn ray(&self, px: Pixel) -> Option<(Vec3, Vec3)> {
        let n = self.intrinsics.normalised(px)?;
        let d = self.world_from_camera.rotation * Vec3::new(n.x, n.y, 1.0).normalize();
        Some((self.world_from_camera.translation, d))
    }

    /// The camera's world rotation looking from `position` at `target` with the world `up`
    /// (z) above the image: optical axis towards the target, image x to the right.
    pub fn look_at(position: Vec3, target: Vec3) -> Option<Se3> {
        let z = (target - position).try_normalize(1e-9)?;
        let up = Vec3::z();
        let x = z.cross(&up).try_normalize(1e-6)?;
        let y = z.cross(&x);
        Some(Se3::new(Mat3::from_columns(&[x, y, z]), position))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            name: "c".into(),
            resolution: [1280, 720],
            intrinsics: Intrinsics {
                focal: [910.0, 905.0],
                principal: [642.0, 357.0],
                distortion: [-0.12, 0.05, 0.001, -0.0007, -0.01],
            },
            world_from_camera: Camera::look_at(Vec3::new(1.5, 0.3, 1.2), Vec3::new(0.0, 0.0, 1.0))
                .unwrap(),
        }
    }

    #[test]
    fn look_at_puts_the_target_on_the_optical_axis_with_up_above() {
        let c = camera();
        let px = c.project(&Vec3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((px - Pixel::new(642.0, 357.0)).norm() < 1e-9, "{px}");
        let above = c.project(&Vec3::new(0.0, 0.0, 1.3)).unwrap();
        assert!(above.y < 357.0, "up is up the image: {above}");
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let c = camera();
        let p = Vec3::new(0.1, -0.2, 1.1);
        let (_, j) = c.project_with_jacobian(&p).unwrap();
        let h = 1e-6;
        for k in 0..3 {
            let mut e = Vec3::zeros();
            e[k] = h;
            let d = (c.project(&(p + e)).unwrap() - c.project(&(p - e)).unwrap()) / (2.0 * h);
            assert!(
                (d - j.column(k)).norm() < 1e-4 * d.norm().max(1.0),
                "{k}: {d} vs {}",
                j.column(k)
            );
        }
    }

    proptest::proptest! {
        #[test]
        fn undistort_inverts_distort(x in -0.6f64..0.6, y in -0.4f64..0.4) {
            let c = camera();
            let n = Vector2::new(x, y);
            let back = c.intrinsics.undistort(c.intrinsics.distort(n).0).unwrap();
            proptest::prop_assert!((back - n).norm() < 1e-10);
        }

        #[test]
        fn a_pixel_ray_passes_through_the_point(x in -0.4f64..0.4, y in -0.4f64..0.4, z in 0.5f64..2.0) {
            let c = camera();
            let p = Vec3::new(x, y, z);
            let (o, d) = c.ray(c.project(&p).unwrap()).unwrap();
            let off = (p - o) - d * (p - o).dot(&d);
            proptest::prop_assert!(off.norm() < 1e-9);
        }
    }
}
