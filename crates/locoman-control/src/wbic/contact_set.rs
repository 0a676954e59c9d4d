//! Stage 2 of the tick: the contact set, the stacked LOCAL_WORLD_ALIGNED linear Jacobians of
//! the stance feet and their drifts `J̇ q̇`, in FR, FL, RR, RL order.

use locoman_dynamics::Data;
use locoman_model::{FrameIndex, Model};
use nalgebra::{DMatrix, DVector};

use super::tasks::{frame_terms, FramePart};
use super::WbcError;

/// The stance feet's terms of one tick.
#[derive(Debug, Clone)]
pub(super) struct ContactSet {
    /// Rows `3 i .. 3 i + 3`: the linear Jacobian of the `i`-th stance foot (12 × nv).
    pub jc: DMatrix<f64>,
    /// The feet's drifts `J̇ q̇`, m/s² (12).
    pub drift: DVector<f64>,
    /// How many feet are in contact.
    pub count: usize,
    /// The leg (FR, FL, RR, RL as 0..4) of each stance foot, `count` of them.
    pub legs: [usize; 4],
    /// A frame's 6 × nv Jacobian, scratch.
    jac: DMatrix<f64>,
}

impl ContactSet {
    /// Buffers for a model with `nv` velocity DoFs.
    pub fn new(nv: usize) -> Self {
        Self {
            jc: DMatrix::zeros(12, nv),
            drift: DVector::zeros(12),
            count: 0,
            legs: [0; 4],
            jac: DMatrix::zeros(6, nv),
        }
    }

    /// Gathers the feet marked in `contacts` (the kinematics in `data` are current).
    pub fn gather(
        &mut self,
        model: &Model,
        data: &Data,
        feet: &[FrameIndex; 4],
        contacts: &[bool; 4],
    ) -> Result<(), WbcError> {
        let mut nc = 0;
        for leg in 0..4 {
            if !contacts[leg] {
                continue;
            }
            let terms = frame_terms(model, data, feet[leg], FramePart::Linear, &mut self.jac)?;
            self.jc.rows_mut(3 * nc, 3).copy_from(&self.jac.rows(0, 3));
            for a in 0..3 {
                self.drift[3 * nc + a] = terms.drift[a];
            }
            self.legs[nc] = leg;
            nc += 1;
        }
        self.count = nc;
        Ok(())
    }
}
