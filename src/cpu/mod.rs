//! The CPU executors, beside [`crate::gpu`]: they run a [`KernelBatch`] on a rayon pool.
//! [`run_mirror`] is the scalar mirror of the kernels ([`crate::kernels`]), one instance per
//! task: the reference the GPU is checked against. [`run_cpu`] is the CPU backend users run: the
//! modal scheme through the lane engine ([`lanes`], the same operations on 8 f64 or 16 f32
//! instances at once, bit-identical to the mirror; its torque solve in [`lanes_solve`], its metric
//! accumulator in [`lanes_metrics`]), the FD scheme through the scalar mirror.

pub mod lanes;
pub mod lanes_metrics;
pub mod lanes_solve;

use crate::kernels::modal::run_steps as modal_run_steps;
use crate::kernels::step::run_steps;
use crate::metrics::Metrics;
use crate::real::{Precision, Real};
use crate::scheme::batch::{param_row, BatchResult, InstanceState};
use crate::scheme::layout::TRAJ_COLUMNS;
use crate::scheme::modal::layout::u as modal_u;
use crate::scheme::prepare::KernelBatch;
use crate::scheme::KernelScheme;
use lanes::{lanes_for, run_lane_group, LaneResult};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Runs one instance of the batch through its scheme's mirror: (raw metrics, trajectory).
fn run_instance<R: Real>(
    batch: &KernelBatch,
    k: usize,
    samples: usize,
) -> ([R; crate::metrics::slot::COUNT], Option<(usize, Vec<R>)>) {
    let setup = batch.setup;
    let pr = param_row::<R>(batch, k);
    let uw = setup.uparam_count();
    let ur = &batch.uparams[k * uw..(k + 1) * uw];
    let slot = ur[setup.traj_slot_index()];
    let mut traj = (slot != crate::scheme::layout::NO_TRAJECTORY).then(|| vec![R::zero(); samples]);
    let mut st = InstanceState::<R>::initial(&setup, batch.theta_d[k]);
    match setup.scheme {
        KernelScheme::Fd => run_steps(
            &pr,
            ur,
            &mut st,
            &setup,
            0,
            setup.steps + 1,
            traj.as_deref_mut(),
        ),
        KernelScheme::Modal => modal_run_steps(
            &pr,
            ur,
            &mut st,
            &setup,
            0,
            setup.steps + 1,
            traj.as_deref_mut(),
        ),
    }
    (st.metrics, traj.map(|t| (slot as usize, t)))
}

/// Runs the batch on the CPU backend in precision `R`: the modal scheme in lane groups (see the
/// module docs), the FD scheme on the scalar mirror. `progress` is called with the number of
/// instances finished so far.
pub fn run_cpu<R: Real>(batch: &KernelBatch, progress: &(dyn Fn(u64) + Sync)) -> BatchResult {
    match (batch.setup.scheme, R::PRECISION) {
        (KernelScheme::Modal, Precision::F64) => {
            run_lanes::<R, { lanes_for(Precision::F64.bytes()) }>(batch, progress)
        }
        (KernelScheme::Modal, Precision::F32) => {
            run_lanes::<R, { lanes_for(Precision::F32.bytes()) }>(batch, progress)
        }
        (KernelScheme::Fd, _) => run_mirror::<R>(batch, progress),
    }
}

fn run_lanes<R: Real, const W: usize>(
    batch: &KernelBatch,
    progress: &(dyn Fn(u64) + Sync),
) -> BatchResult {
    let setup = batch.setup;
    let done = AtomicU64::new(0);
    let samples = setup.traj_samples as usize * TRAJ_COLUMNS.len();
    // Lane groups of one step kind each where possible (undelayed, a delay shorter than the step,
    // a longer one): a group that mixes kinds runs every kind's work in all its lanes.
    let uw = setup.uparam_count();
    let kind = |k: usize| {
        let ur = &batch.uparams[k * uw..(k + 1) * uw];
        (ur[modal_u::DELAY_ON], ur[modal_u::DELAY_M] == 0)
    };
    // A digital controller's instances run the scalar mirror (their event-cut steps have no
    // lane form); the rest in lane groups.
    let (sampled, mut ks): (Vec<usize>, Vec<usize>) =
        (0..batch.len()).partition(|&k| batch.uparams[k * uw + modal_u::SAMPLED] != 0);
    ks.sort_by_key(|&k| kind(k));
    let sampled_results: Vec<LaneResult<R>> = sampled
        .par_iter()
        .map(|&k| {
            let r = run_instance::<R>(batch, k, samples);
            done.fetch_add(1, Ordering::Relaxed);
            r
        })
        .collect();
    let per_group: Vec<Vec<LaneResult<R>>> = ks
        .par_chunks(W)
        .map(|group| {
            let r = run_lane_group::<R, W>(batch, group, samples);
            let d = done.fetch_add(group.len() as u64, Ordering::Relaxed) + group.len() as u64;
            if d % 256 < group.len() as u64 {
                progress(d);
            }
            r
        })
        .collect();
    progress(batch.len() as u64);
    let mut ordered: Vec<Option<LaneResult<R>>> = (0..batch.len()).map(|_| None).collect();
    for (&k, r) in ks.iter().zip(per_group.into_iter().flatten()) {
        ordered[k] = Some(r);
    }
    for (&k, r) in sampled.iter().zip(sampled_results) {
        ordered[k] = Some(r);
    }
    collect_results(
        batch,
        ordered
            .into_iter()
            .map(|r| r.expect("every instance ran in a lane group")),
    )
}

/// Runs the batch on the scalar CPU mirror in precision `R`. `progress` is called with the number of
/// instances finished so far.
pub fn run_mirror<R: Real>(batch: &KernelBatch, progress: &(dyn Fn(u64) + Sync)) -> BatchResult {
    let setup = batch.setup;
    let done = AtomicU64::new(0);
    let samples = setup.traj_samples as usize * TRAJ_COLUMNS.len();
    let per_instance: Vec<LaneResult<R>> = (0..batch.len())
        .into_par_iter()
        .map(|k| {
            let (metrics, traj) = run_instance::<R>(batch, k, samples);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d.is_multiple_of(256) {
                progress(d);
            }
            (metrics, traj)
        })
        .collect();
    progress(batch.len() as u64);
    collect_results(batch, per_instance.into_iter())
}

/// Per-instance raw metrics and captured trajectories, in batch order, into a [`BatchResult`].
fn collect_results<R: Real>(
    batch: &KernelBatch,
    per_instance: impl Iterator<Item = LaneResult<R>>,
) -> BatchResult {
    let mut trajectories = vec![Vec::new(); batch.traj_count];
    let mut raw_metrics = Vec::with_capacity(batch.len());
    for (m, traj) in per_instance {
        if let Some((slot, t)) = traj {
            trajectories[slot] = t
                .chunks_exact(TRAJ_COLUMNS.len())
                .map(|c| std::array::from_fn(|i| c[i].to_f64()))
                .collect();
        }
        raw_metrics.push(m.iter().map(|x| x.to_f64()).collect());
    }
    let horizon_s = batch.setup.steps as f64 * batch.setup.dt;
    let metrics = raw_metrics
        .iter()
        .map(|m: &Vec<f64>| Metrics::from_kernel_slots(m, horizon_s))
        .collect();
    BatchResult {
        metrics,
        raw_metrics,
        trajectories,
    }
}
