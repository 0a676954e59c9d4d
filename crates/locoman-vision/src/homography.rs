//! Planar homographies by the normalised DLT (Hartley's normalisation), and the least-squares
//! null vector that both they and Zhang's closed-form intrinsics ([`crate::calibrate`]) come
//! down to.

use locoman_model::spatial::{Mat3, Vec3};
use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector2};

/// The unit vector `x` minimising `|A x|` given the normal matrix `AᵀA`: its eigenvector of the
/// least eigenvalue.
pub fn least_eigenvector(normal: DMatrix<f64>) -> Option<DVector<f64>> {
    let eig = normal.symmetric_eigen();
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    Some(eig.eigenvectors.column(k).into_owned())
}

/// The similarity moving `points` to their centroid and scaling their mean distance to √2.
fn normaliser(points: impl Iterator<Item = Vector2<f64>> + Clone) -> Mat3 {
    let n = points.clone().count().max(1) as f64;
    let mean = points.clone().sum::<Vector2<f64>>() / n;
    let spread = points.map(|p| (p - mean).norm()).sum::<f64>() / n;
    let s = std::f64::consts::SQRT_2 / spread.max(1e-12);
    Mat3::new(s, 0.0, -s * mean.x, 0.0, s, -s * mean.y, 0.0, 0.0, 1.0)
}

/// The homography `H` with `image ~ H (plane, 1)` from four or more `(plane, image)` pairs.
pub fn homography(pairs: &[(Vector2<f64>, Vector2<f64>)]) -> Option<Mat3> {
    if pairs.len() < 4 {
        return None;
    }
    let tx = normaliser(pairs.iter().map(|(x, _)| *x));
    let tu = normaliser(pairs.iter().map(|(_, u)| *u));
    let mut normal = SMatrix::<f64, 9, 9>::zeros();
    for (x, u) in pairs {
        let x = tx * Vec3::new(x.x, x.y, 1.0);
        let u = tu * Vec3::new(u.x, u.y, 1.0);
        let r1 =
            SVector::<f64, 9>::from([x.x, x.y, 1.0, 0.0, 0.0, 0.0, -u.x * x.x, -u.x * x.y, -u.x]);
        let r2 =
            SVector::<f64, 9>::from([0.0, 0.0, 0.0, x.x, x.y, 1.0, -u.y * x.x, -u.y * x.y, -u.y]);
        normal += r1 * r1.transpose() + r2 * r2.transpose();
    }
    let h = least_eigenvector(DMatrix::from_column_slice(9, 9, normal.as_slice()))?;
    let hn = Mat3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    Some(tu.try_inverse()? * hn * tx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_homography_maps_its_points_back() {
        let h = Mat3::new(1.2, 0.1, 30.0, -0.05, 0.9, 20.0, 1e-3, -2e-3, 1.0);
        let apply = |h: &Mat3, p: Vector2<f64>| {
            let q = h * Vec3::new(p.x, p.y, 1.0);
            Vector2::new(q.x / q.z, q.y / q.z)
        };
        let pairs: Vec<_> = [
            [0.0, 0.0],
            [100.0, 0.0],
            [100.0, 80.0],
            [0.0, 80.0],
            [50.0, 30.0],
        ]
        .iter()
        .map(|&[a, b]| (Vector2::new(a, b), apply(&h, Vector2::new(a, b))))
        .collect();
        let got = homography(&pairs).unwrap();
        for (x, u) in &pairs {
            assert!((apply(&got, *x) - u).norm() < 1e-8);
        }
        assert!(homography(&pairs[..3]).is_none());
    }
}
