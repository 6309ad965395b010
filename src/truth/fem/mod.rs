//! Hermite-cubic Galerkin FEM of the whole spacecraft: the rigid hub and the two identical beams
//! (`shared/DESIGN.md` §1, §4, truth tier).
//!
//! # Model
//!
//! Each beam is cut into `N` uniform elements of length `h = l / N`, `x` measured from the hub
//! surface. On each element `w` is the cubic Hermite interpolant of the nodal values `w_k` (m) and
//! slopes `w_x,k` (rad). Node 0 sits at the hub surface and is clamped, `w_0 = w_x,0 = 0`; it is
//! eliminated. Both beams deform identically, so each beam integral counts twice. The Lagrangian
//!
//! ```text
//! T = 1/2 Ih theta_t^2 + rho_m int_0^l ((x + r) theta_t + w_t)^2 dx     (= 2 * 1/2 rho_m int z_t^2)
//! V = EI int_0^l w_xx^2 dx                                              (= 2 * 1/2 EI int w_xx^2)
//! ```
//!
//! with the virtual work `tau dtheta + 2 f dz(l)`, `z(l) = (l + r) theta + w(l)`, gives
//!
//! ```text
//! M q_tt + K q = b_tau tau + b_f f
//! M_thth = Ih + 2 rho_m int (x + r)^2 dx = Ih + 2 rho_m ((l + r)^3 - r^3) / 3      kg m^2
//! M_thw  = 2 rho_m int (x + r) N dx,    M_ww = 2 rho_m int N^T N dx,    K_ww = 2 EI int N''^T N'' dx
//! b_tau  = e_theta,                     b_f  = 2 (l + r) e_theta + 2 e_{w_N}
//! ```
//!
//! All element integrals are exact (closed-form Hermite element matrices). The natural boundary
//! conditions at the tip and the hub equation hold weakly; `w_xx(0)`, `w_xxx(0)` are never needed.
//!
//! # Degrees of freedom
//!
//! Free hub ([`FemModel::assemble`]), `n = 2N + 1`:
//! `q = [theta, w_1, w_x1, w_2, w_x2, ..., w_N, w_xN]`, so `theta` is `q[0]`, `w_k` is `q[2k - 1]`,
//! `w_x,k` is `q[2k]`.
//!
//! Hub clamped ([`FemModel::assemble_hub_clamped`], the `Ih -> infinity` limit: two clamped-free
//! beams), `n = 2N`: `q = [w_1, w_x1, ..., w_N, w_xN]`, `w_k` is `q[2k - 2]`, `w_x,k` is `q[2k - 1]`.
//!
//! Units of `q`: rad for `theta` and the slopes `w_x`, m for `w`. `M` has the matching units
//! (kg, kg m, kg m^2), `K` (N/m, N, N m), `b_tau` is dimensionless (multiplies `tau` in N m),
//! `b_f` has units m (theta row) and 1 (w rows), multiplying `f` in N.
//!
//! # Files
//!
//! The model's data flow: `element` (the closed-form Hermite element matrices), `assembly` (the
//! global `M`, `K`, `b_tau`, `b_f` from the element matrices, and the dof indices), `damping` (the
//! modal damping matrix of `plant.zeta`), `modes` (the
//! flexible-mode eigen-solution: natural frequencies and mode shapes) and `quantities` (angular
//! momentum, energy and tip velocity of a state).

mod assembly;
mod damping;
mod element;
mod modes;
mod quantities;
#[cfg(test)]
mod tests;

use nalgebra::{DMatrix, DVector};

use crate::params::Plant;

/// The assembled FEM model `M q_tt + K q = b_tau tau + b_f f` of the hub and both beams.
/// See the module documentation for the dof ordering and units.
#[derive(Debug, Clone, PartialEq)]
pub struct FemModel {
    /// The plant it was assembled for.
    pub plant: Plant,
    /// Number of Hermite elements per beam, `N`.
    pub elements: usize,
    /// Consistent mass matrix, `n x n`, symmetric positive definite (`n = 2N + 1`, or `2N` when
    /// the hub is clamped).
    pub mass: DMatrix<f64>,
    /// Stiffness matrix, `n x n`, symmetric positive semi-definite; for the free hub its `theta`
    /// row and column are zero (one rigid-body mode), when clamped it is positive definite.
    pub stiffness: DMatrix<f64>,
    /// Input vector of the hub torque `tau` (N m): `e_theta`. All zero when the hub is clamped
    /// (the clamp absorbs the torque).
    pub b_tau: DVector<f64>,
    /// Input vector of the tip force `f` (N, one at each tip): `2 (l + r) e_theta + 2 e_{w_N}`
    /// (`2 e_{w_N}` when the hub is clamped).
    pub b_f: DVector<f64>,
    /// `true`: the `theta` dof is removed (`Ih -> infinity` limit), the beams are clamped-free.
    pub hub_clamped: bool,
}
