//! The kernel scheme: the discretisation the sweep kernels step, on one instance.
//!
//! ## Space: finite differences = a discrete Lagrangian
//! Nodes `x_j = j h`, `h = l / N`, `j = 0..=N`; `w_0 = 0` (clamp) with the ghost `w_{-1} = w_1`
//! (clamp slope). Curvatures `kappa_i = (w_{i+1} - 2 w_i + w_{i-1}) / h^2`, `i = 0..N-1`;
//! `kappa_N = 0` is the free end's `w_xx(l) = 0`. The discrete Lagrangian
//!
//! ```text
//! T = 1/2 J0 theta_t^2 + sum_j 1/2 M_j z_j_t^2,  z_j = (x_j + r) theta + w_j,
//! V = EI h (kappa_0^2 / 2 + sum_{i=1}^{N-1} kappa_i^2)
//! ```
//!
//! with lumped (trapezoid) masses `M_j = 2 rho_m h` (interior), `M_N = rho_m h` (tip) and
//! `J0 = Ih + rho_m h r^2` (hub plus the half cell at the root) gives, exactly,
//!
//! ```text
//! M_j z_j_tt = F_j + 2 f delta_jN,   F_j = -dV/dw_j = -(2 EI / h) (kappa_{j-1} - 2 kappa_j + kappa_{j+1})
//! J0 theta_tt = tau - sum_j (x_j + r) F_j
//! ```
//!
//! The hub acceleration is the moment of the nodal internal forces: the root is eliminated exactly,
//! no one-sided `w_xx(0)`, `w_xxx(0)` stencils (DESIGN.md §4). It is the standard second-order FD
//! beam (ghost nodes for `w_x(0) = 0`, `w_xx(l) = 0`, `EI w_xxx(l) = -f`), O(h^2) in space.
//! Discrete angular momentum `L = J0 theta_t + sum M_j (x_j + r) z_j_t` obeys `dL/dt = tau + 2 (l + r) f`
//! exactly.
//!
//! ## Time: velocity Verlet, control rate terms implicit
//! Kick-drift-kick: `v_{n+1/2} = v_n + dt/2 a_n`, `q_{n+1} = q_n + dt v_{n+1/2}`,
//! `v_{n+1} = v_{n+1/2} + dt/2 a_{n+1}`. The only velocity-dependent forces are the control's
//! `-k_rate e_t` (hub) and `-k_tip z_t(l)` (tip); because the hub equation does not see `f` and the
//! tip's absolute acceleration does not see `tau`, the implicit second half-kick is two scalar
//! divisions. The discrete momentum balance then holds to round-off:
//! `L_{n+1} - L_n = dt/2 (Q_n + Q_{n+1})`, `Q = tau + 2 (l + r) f`. Second order in time.
//!
//! Precision: the state holds the error `e = theta - theta_d`, never `theta` (DESIGN.md §4: in f32
//! theta's increments near 0.5 rad vanish below its resolution).
//!
//! ## Stability
//! Verlet needs `dt omega_max < 2`. [`omega_bound`] is a rigorous Gershgorin bound of the discrete
//! system's highest frequency; the automatic step is `cfl * 2 / omega_bound` with [`DEFAULT_CFL`].
//!
//! The CPU mirror of `shaders/step.wgsl` (same names, same operation order) is
//! [`crate::kernels::step`].

pub mod batch;
pub mod field;
pub mod layout;
pub mod modal;
pub mod prepare;

pub use crate::params::KernelScheme;
pub use prepare::{
    plan_from_facts, plan_setup, prepare_batch, prepare_rows, BatchSetup, KernelBatch, PlanFacts,
    SchemeError,
};

/// Fraction of the Verlet stability limit used by the automatic step (default 0.8).
pub const DEFAULT_CFL: f64 = 0.8;

/// Hub inertia seen by the scheme, `J0 = Ih + rho_m h r^2`, kg m^2.
pub fn hub_inertia(plant: &crate::params::Plant, nodes: usize) -> f64 {
    let h = plant.l / nodes as f64;
    plant.ih + plant.rho_m * h * plant.r * plant.r
}

/// Rigorous upper bound of the discrete system's highest natural frequency, rad/s, with the
/// proportional control stiffness `k_p / J0` included.
///
/// Gershgorin on `M^-1 K` in coordinates `(phi = (h + r) theta, z_1..z_N)`, where the mass is
/// diagonal: beam rows give `16 EI / (rho_m h^4)`, the hub row `16 EI (h + r)^2 / (h^3 J0)`.
pub fn omega_bound(plant: &crate::params::Plant, nodes: usize, k_p: f64) -> f64 {
    let h = plant.l / nodes as f64;
    let j0 = hub_inertia(plant, nodes);
    let beam = 16.0 * plant.ei / (plant.rho_m * h.powi(4));
    let hub = 16.0 * plant.ei * (h + plant.r).powi(2) / (h.powi(3) * j0);
    (beam.max(hub) + k_p / j0).sqrt()
}
