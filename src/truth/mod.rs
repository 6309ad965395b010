//! The truth tier: an independent, converged CPU f64 reference (Hermite-cubic FEM + analytic
//! frequency equation + a high-order integrator).

pub mod fem;
pub mod frequency;

pub use fem::FemModel;
pub use frequency::{
    analytic_betas, analytic_frequencies, clamped_free_betas, clamped_free_frequencies,
    frequency_determinant, modes_table, ModeRow,
};
pub mod integrate;
mod sampled;
pub use integrate::{
    simulate_truth, simulate_truth_observed, TruthOptions, TruthRun, TruthSample, TRUTH_ELEMENTS,
    TRUTH_OMEGA_DT,
};
