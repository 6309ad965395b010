//! Structural damping of the FEM model: the modal (proportional) damping matrix that gives every
//! elastic mode of the assembled model the damping ratio `zeta`, and the rigid mode none.
//!
//! With the model's own M-orthonormal flexible modes `Phi` ([`FemModel::flexible_modes`]:
//! `Phi^T M Phi = I`, `Phi^T K Phi = diag(omega_k^2)`, the rigid rotation deflated exactly),
//!
//! ```text
//! C = M Phi diag(2 zeta omega_k) Phi^T M
//! ```
//!
//! so that `Phi^T C Phi = diag(2 zeta omega_k)`: each elastic mode of `M q'' + C q' + K q = 0`
//! decays as `exp(-zeta omega_k t)`, and `C e_theta = 0` (the flexible modes are M-orthogonal to
//! the rigid rotation), so the rigid mode is undamped and the angular momentum balance keeps its
//! form. This is the FEM's own eigen-solution, written apart from the modal kernel's closed-form
//! modes (`scheme::modal::modes`).

use nalgebra::DMatrix;

use super::FemModel;

impl FemModel {
    /// The modal damping matrix `C` for the damping ratio `zeta` of every elastic mode (units of
    /// `K` times s); `None` when `zeta = 0` (undamped: no term at all).
    pub fn modal_damping(&self, zeta: f64) -> Option<DMatrix<f64>> {
        if zeta == 0.0 {
            return None;
        }
        let (omega, phi) = self.flexible_modes();
        let m_phi = &self.mass * &phi;
        let mut scaled = m_phi.clone();
        for (k, w) in omega.iter().enumerate() {
            scaled.column_mut(k).scale_mut(2.0 * zeta * w);
        }
        Some(&scaled * m_phi.transpose())
    }
}
