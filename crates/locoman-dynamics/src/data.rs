use locoman_model::spatial::{Force, InertiaMoments, Mat6, Motion, Se3, Vec3, Vec6};
use locoman_model::Model;
use nalgebra::{DMatrix, DVector};

/// Scratch space and results of the dynamics algorithms for one [`Model`] (Pinocchio's
/// `Data`). Create it once with [`Data::new`] and reuse it: the algorithms never allocate.
///
/// Per-joint arrays have [`Model::njoints`] entries, entry 0 being the world. Quantities named
/// `o_*` are in the world frame; the others are in each joint's own frame.
#[derive(Debug, Clone)]
pub struct Data {
    /// Placement `parent_m_joint(q)` of each joint in its parent.
    pub li_m_i: Vec<Se3>,
    /// Placement `world_m_joint(q)` of each joint.
    pub o_m_i: Vec<Se3>,
    /// Placement `world_m_frame(q)` of each frame (after `update_frame_placements`).
    pub o_m_f: Vec<Se3>,
    /// Spatial velocity of each joint body, in the joint frame.
    pub v: Vec<Motion>,
    /// Spatial acceleration of each joint body, in the joint frame (without gravity).
    pub a: Vec<Motion>,
    /// Spatial acceleration of each body with gravity folded in (`a − g`), for RNEA/ABA.
    pub a_gf: Vec<Motion>,
    /// Net spatial force transmitted by each joint, in the joint frame (RNEA).
    pub f: Vec<Force>,
    /// Joint torques of the last RNEA call, N·m / N.
    pub tau: DVector<f64>,
    /// Nonlinear effects `h(q, v) = C(q, v) v + g(q)` of the last call.
    pub nle: DVector<f64>,
    /// Generalized gravity `g(q)` of the last call.
    pub g: DVector<f64>,
    /// Joint accelerations of the last ABA call.
    pub ddq: DVector<f64>,
    /// Joint-space mass matrix of the last CRBA call (full, symmetric).
    pub mass_matrix: DMatrix<f64>,
    /// Unit upper-triangular factor `U` of `M = U D Uᵀ`, row-major `nv × nv` (`U[i, k]` at
    /// `i * nv + k`; only entries with `i` an ancestor of `k` are meaningful, the rest are
    /// scratch). Read it through [`Data::cholesky_u`].
    pub(crate) chol_u: Vec<f64>,
    /// Diagonal `D` of `M = U D Uᵀ`.
    pub chol_d: DVector<f64>,
    pub(crate) chol_tmp: Vec<f64>,
    /// Centre of mass of the whole robot in the world frame, m.
    pub com: Vec3,
    /// Total mass, kg.
    pub mass: f64,
    pub(crate) ycrb: Vec<InertiaMoments>,
    pub(crate) o_s: Vec<Motion>,
    pub(crate) aba_ia: Vec<Mat6>,
    pub(crate) aba_pa: Vec<Vec6>,
    pub(crate) aba_c: Vec<Motion>,
    pub(crate) aba_u: Vec<Vec6>,
    pub(crate) aba_dinv: Vec<f64>,
    pub(crate) aba_uu: Vec<f64>,
    pub(crate) aba_ff_u: Vec<Vec6>,
    pub(crate) aba_ff_chol: Vec<Option<nalgebra::Cholesky<f64, nalgebra::U6>>>,
}

impl Data {
    /// Entry `(i, k)` of the unit upper-triangular factor `U` of `M = U D Uᵀ` computed by
    /// `cholesky::decompose` (zero unless `i == k` or DoF `i` is an ancestor of DoF `k`).
    pub fn cholesky_u(&self, model: &Model, i: usize, k: usize) -> f64 {
        let n = model.nv;
        if i == k {
            1.0
        } else if i < k && k < model.dof_subtree_end[i] && model.dof_ancestors[k].contains(&i) {
            self.chol_u[i * n + k]
        } else {
            0.0
        }
    }

    /// Allocates every buffer the algorithms need for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.njoints();
        let nv = model.nv;
        Data {
            li_m_i: vec![Se3::identity(); n],
            o_m_i: vec![Se3::identity(); n],
            o_m_f: vec![Se3::identity(); model.frames.len()],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            a_gf: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            tau: DVector::zeros(nv),
            nle: DVector::zeros(nv),
            g: DVector::zeros(nv),
            ddq: DVector::zeros(nv),
            mass_matrix: DMatrix::zeros(nv, nv),
            chol_u: vec![0.0; nv * nv],
            chol_tmp: vec![0.0; nv],
            chol_d: DVector::zeros(nv),
            com: Vec3::zeros(),
            mass: 0.0,
            ycrb: vec![InertiaMoments::zero(); n],
            o_s: vec![Motion::zero(); nv],
            aba_ia: vec![Mat6::zeros(); n],
            aba_pa: vec![Vec6::zeros(); n],
            aba_c: vec![Motion::zero(); n],
            aba_u: vec![Vec6::zeros(); n],
            aba_dinv: vec![0.0; n],
            aba_uu: vec![0.0; n],
            aba_ff_u: vec![Vec6::zeros(); n],
            aba_ff_chol: vec![None; n],
        }
    }
}
