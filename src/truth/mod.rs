//! The truth tier: an independent, converged CPU f64 reference (Hermite-cubic FEM + analytic
//! frequency equation + a high-order integrator).
//!
//! Independent down to its control law ([`law`]), envelope and barrier ([`envelope`]), sensor
//! noise ([`noise`]) and metric accumulator ([`metrics`]): its own plain-f64 code, not the
//! kernels', so that a bug in either shows up when the tiers are compared. Where the kernels
//! define a convention (the noise stream, the peak refinement, the settling and first-violation
//! times), these modules reproduce it and say where it is defined; `tests/truth_independent.rs`
//! checks that both agree on the same samples.

pub mod fem;
pub mod frequency;

pub use fem::FemModel;
pub use frequency::{
    analytic_betas, analytic_frequencies, clamped_free_betas, clamped_free_frequencies,
    frequency_determinant, modes_table, ModeRow,
};
mod continuous;
pub mod envelope;
pub mod integrate;
pub mod law;
pub mod metrics;
pub mod noise;
mod sampled;
pub use integrate::{
    simulate_truth, simulate_truth_observed, TruthOptions, TruthRun, TruthSample, TRUTH_ELEMENTS,
    TRUTH_OMEGA_DT,
};
