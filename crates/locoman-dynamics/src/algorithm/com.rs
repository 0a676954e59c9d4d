//! Centre of mass and total mass.

use crate::error::check_configuration;
use crate::{Data, DynamicsError, Model};
use locoman_model::spatial::Vec3;

/// Computes the world position of the whole-robot centre of mass into `data.com` (m) and the
/// total mass into `data.mass` (kg); returns the centre of mass.
pub fn center_of_mass(model: &Model, data: &mut Data, q: &[f64]) -> Result<Vec3, DynamicsError> {
    check_configuration(model, q)?;
    super::kinematics::placements(model, data, q);
    let mut weighted = Vec3::zeros();
    let mut mass = 0.0;
    for (k, j) in model.joints.iter().enumerate() {
        let m = j.inertia.mass;
        weighted += data.o_m_i[k + 1].act_point(&j.inertia.com) * m;
        mass += m;
    }
    data.mass = mass;
    data.com = if mass > 0.0 {
        weighted / mass
    } else {
        Vec3::zeros()
    };
    Ok(data.com)
}
