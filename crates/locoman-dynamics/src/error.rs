/// Why a dynamics call refused its input. Nothing in [`crate::Data`] is meaningful after an
/// error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// A vector has the wrong length for the model.
    #[error("{what} has length {got}, the model needs {expected}")]
    WrongLength {
        /// Which argument (`q`, `v`, `a`, `tau`, …).
        what: &'static str,
        /// Length the model needs.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A vector holds NaN or an infinity.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the first bad entry.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// The free-flyer quaternion is not of unit norm (tolerance 1e-6).
    #[error("the base quaternion of joint `{joint}` has norm {norm}, not 1")]
    NotUnitQuaternion {
        /// The free-flyer joint.
        joint: String,
        /// Its norm.
        norm: f64,
    },
    /// A frame index out of range.
    #[error("frame index {index} out of range (the model has {count} frames)")]
    NoSuchFrame {
        /// Index given.
        index: usize,
        /// Number of frames.
        count: usize,
    },
    /// The mass matrix is not positive definite (non-physical inertias).
    #[error("the mass matrix is not positive definite (pivot {pivot} at DoF {dof})")]
    NotPositiveDefinite {
        /// Velocity index of the failing pivot.
        dof: usize,
        /// Pivot value.
        pivot: f64,
    },
}

/// Checks length and finiteness of a vector argument.
pub(crate) fn check_vector(
    what: &'static str,
    x: &[f64],
    expected: usize,
) -> Result<(), DynamicsError> {
    if x.len() != expected {
        return Err(DynamicsError::WrongLength {
            what,
            expected,
            got: x.len(),
        });
    }
    // Branch-free scan first (vectorises); look for the culprit only when there is one.
    if x.iter().fold(false, |bad, v| bad | !v.is_finite()) {
        if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DynamicsError::NonFinite { what, index, value });
        }
    }
    Ok(())
}

/// Checks a configuration vector: length, finiteness and unit quaternions.
pub(crate) fn check_configuration(
    model: &locoman_model::Model,
    q: &[f64],
) -> Result<(), DynamicsError> {
    check_vector("q", q, model.nq)?;
    for &f in &model.free_flyers {
        let j = model.joint(f);
        let s = &q[j.idx_q + 3..j.idx_q + 7];
        let norm = s.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(DynamicsError::NotUnitQuaternion {
                joint: j.name.clone(),
                norm,
            });
        }
    }
    Ok(())
}
