//! What every executor of a batch shares (the CPU's, [`crate::cpu`], and the GPU's,
//! [`crate::gpu`]): an instance's state between chunks, a batch's results, and the parameter row
//! of one instance in the kernel precision.

use super::prepare::KernelBatch;
use crate::metrics::Metrics;
use crate::real::Real;

/// The per-instance state a kernel keeps between chunks, whichever scheme (the GPU keeps the same
/// in its struct-of-arrays buffers).
#[derive(Debug, Clone)]
pub struct InstanceState<R> {
    /// `setup.state_count()` slots, laid out by the scheme's `layout::s`.
    pub state: Vec<R>,
    /// Metric accumulator.
    pub metrics: [R; crate::metrics::slot::COUNT],
    /// Delayed-command ring buffer (`ring_slots` entries).
    pub ring: Vec<R>,
}

impl<R: Real> InstanceState<R> {
    /// At rest, undeformed, theta = 0: e(0) = -theta_d (the scheme's own initial state).
    pub fn initial(setup: &super::BatchSetup, theta_d: f64) -> Self {
        let state = setup
            .initial_state(theta_d)
            .into_iter()
            .map(R::from_f64)
            .collect();
        Self {
            state,
            metrics: crate::kernels::shared::metrics::metrics_init(),
            ring: vec![R::zero(); setup.ring_slots as usize],
        }
    }
}

/// Results of one batch, whichever backend ran it.
#[derive(Debug, Clone)]
pub struct BatchResult {
    /// Per instance, in batch order.
    pub metrics: Vec<Metrics>,
    /// Raw accumulator slots per instance (for conformance checks), `metrics::slot::COUNT` each.
    pub raw_metrics: Vec<Vec<f64>>,
    /// Captured trajectories, in capture-slot order: `traj_samples` rows of
    /// [`crate::scheme::layout::TRAJ_COLUMNS`] each (rows past a divergence stay zero).
    pub trajectories: Vec<Vec<[f64; 8]>>,
}

/// Casts one instance's parameter row to the kernel precision, as the GPU upload does.
pub fn param_row<R: Real>(batch: &KernelBatch, k: usize) -> Vec<R> {
    let w = batch.setup.param_count();
    batch.params[k * w..(k + 1) * w]
        .iter()
        .map(|&x| R::from_f64(x))
        .collect()
}
