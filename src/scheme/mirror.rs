//! The CPU backend: runs a [`KernelBatch`] through the mirror of the kernels, one instance per
//! task on a rayon pool. It is the reference the GPU is checked against, and the backend used when
//! no adapter exists.

use super::layout::TRAJ_COLUMNS;
use super::modal::step::{run_steps as modal_run_steps, ModalState};
use super::KernelScheme;
use super::prepare::KernelBatch;
use super::step::{run_steps, InstanceState};
use crate::metrics::Metrics;
use crate::real::Real;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Results of one batch, whichever backend ran it.
#[derive(Debug, Clone)]
pub struct BatchResult {
    /// Per instance, in batch order.
    pub metrics: Vec<Metrics>,
    /// Raw accumulator slots per instance (for conformance checks), `metrics::slot::COUNT` each.
    pub raw_metrics: Vec<Vec<f64>>,
    /// Captured trajectories, in capture-slot order: `traj_samples` rows of
    /// [`TRAJ_COLUMNS`] each (rows past a divergence stay zero).
    pub trajectories: Vec<Vec<[f64; 8]>>,
}

/// Casts one instance's parameter row to the kernel precision, as the GPU upload does.
pub fn param_row<R: Real>(batch: &KernelBatch, k: usize) -> Vec<R> {
    let w = batch.setup.param_count();
    batch.params[k * w..(k + 1) * w].iter().map(|&x| R::from_f64(x)).collect()
}

/// Runs one instance of the batch through its scheme's mirror: (raw metrics, trajectory).
fn run_instance<R: Real>(batch: &KernelBatch, k: usize, samples: usize) -> ([R; crate::metrics::slot::COUNT], Option<(usize, Vec<R>)>) {
    let setup = batch.setup;
    let pr = param_row::<R>(batch, k);
    let uw = setup.uparam_count();
    let ur = &batch.uparams[k * uw..(k + 1) * uw];
    let slot = ur[setup.traj_slot_index()];
    let mut traj = (slot != super::layout::NO_TRAJECTORY).then(|| vec![R::zero(); samples]);
    let metrics = match setup.scheme {
        KernelScheme::Fd => {
            let mut st = InstanceState::<R>::initial(&setup, batch.theta_d[k]);
            run_steps(&pr, ur, &mut st, &setup, 0, setup.steps + 1, traj.as_deref_mut());
            st.metrics
        }
        KernelScheme::Modal => {
            let mut st = ModalState::<R>::initial(&setup, batch.theta_d[k]);
            modal_run_steps(&pr, ur, &mut st, &setup, 0, setup.steps + 1, traj.as_deref_mut());
            st.metrics
        }
    };
    (metrics, traj.map(|t| (slot as usize, t)))
}

/// Runs the batch on the CPU mirror in precision `R`. `progress` is called with the number of
/// instances finished so far.
pub fn run_mirror<R: Real>(batch: &KernelBatch, progress: &(dyn Fn(u64) + Sync)) -> BatchResult {
    let setup = batch.setup;
    let done = AtomicU64::new(0);
    let samples = setup.traj_samples as usize * TRAJ_COLUMNS.len();
    let per_instance: Vec<(Vec<f64>, Option<(usize, Vec<R>)>)> = (0..batch.len())
        .into_par_iter()
        .map(|k| {
            let (metrics, traj) = run_instance::<R>(batch, k, samples);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d % 256 == 0 {
                progress(d);
            }
            (metrics.iter().map(|x| x.to_f64()).collect(), traj)
        })
        .collect();
    progress(batch.len() as u64);
    let mut trajectories = vec![Vec::new(); batch.traj_count];
    let mut raw_metrics = Vec::with_capacity(batch.len());
    for (m, traj) in per_instance {
        if let Some((slot, t)) = traj {
            trajectories[slot] = t
                .chunks_exact(TRAJ_COLUMNS.len())
                .map(|c| std::array::from_fn(|i| c[i].to_f64()))
                .collect();
        }
        raw_metrics.push(m);
    }
    let metrics = raw_metrics.iter().map(|m| Metrics::from_slots(m)).collect();
    BatchResult { metrics, raw_metrics, trajectories }
}
