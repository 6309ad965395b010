//! What the convergence examples share: the runs of both tiers, and the deviation of the kernel
//! from the truth on the accuracy targets' metrics. (The seeded instance family of
//! `tests/modal.rs` is `flexsweep::conform`'s.)

#![allow(dead_code, reason = "each example uses a part")]

use flexsweep::engine::{Backend, Precision};
use flexsweep::metrics::Metrics;
use flexsweep::params::*;
use flexsweep::scheme::prepare_batch;
use flexsweep::truth::{simulate_truth, TruthOptions};
use rayon::prelude::*;

/// Tips are compared only where the truth's extreme is larger than this, m.
pub const TIP_FLOOR: f64 = 1e-3;

/// Horizon-only numerics.
pub fn horizon(h: f64) -> Numerics {
    Numerics {
        horizon_s: h,
        ..Numerics::default()
    }
}

/// Truth runs in parallel; instance `k` carries noise id `ids[k]`.
pub fn truth_runs(
    insts: &[Instance],
    ids: &[u32],
    num: &Numerics,
    opts: &TruthOptions,
) -> Vec<Metrics> {
    insts
        .par_iter()
        .zip(ids.par_iter())
        .map(|(i, &id)| simulate_truth(i, num, opts, id).expect("truth run").metrics)
        .collect()
}

/// One batch through the CPU backend (f64); returns the metrics, the step and the elastic modes.
pub fn kernel_batch(insts: &[Instance], ids: &[u32], num: &Numerics) -> (Vec<Metrics>, f64, usize) {
    let rows: Vec<(u32, Instance)> = ids.iter().zip(insts).map(|(&id, i)| (id, *i)).collect();
    let batch = prepare_batch(&rows, num, &[]).expect("kernel batch");
    let res = Backend::Cpu
        .run(&batch, Precision::F64, &|_| {})
        .expect("kernel run");
    (res.metrics, batch.setup.dt, batch.setup.slots - 1)
}

/// The metrics compared relatively (tips only where |truth| > [`TIP_FLOOR`]).
pub const REL_NAMES: [&str; 4] = ["max_e_over_rho", "tip_min_m", "tip_max_m", "theta_max_rad"];

/// Worst deviations of `kernel` from `truth`: relative on REL_NAMES, absolute on
/// first_violation_s (where both report one) and settling_time_s, and the number of verdicts that
/// differ. `worst_at` holds the local index of each worst (None where nothing).
#[derive(Debug, Clone, Copy, Default)]
pub struct Dev {
    /// Relative deviations on [`REL_NAMES`].
    pub rel: [f64; 4],
    /// Absolute deviation of the first violation, s.
    pub first_violation: f64,
    /// Absolute deviation of the settling time, s.
    pub settling: f64,
    /// Instances whose verdict (leaves or not) differs.
    pub verdicts: usize,
    /// Where each worst is.
    pub worst_at: [Option<usize>; 6],
}

/// See [`Dev`].
pub fn deviation(truth: &[Metrics], kernel: &[Metrics]) -> Dev {
    let mut d = Dev::default();
    for (k, (t, m)) in truth.iter().zip(kernel).enumerate() {
        for (j, name) in REL_NAMES.iter().enumerate() {
            let a = t.value(name).unwrap();
            if name.starts_with("tip") && a.abs() <= TIP_FLOOR {
                continue;
            }
            let r = ((m.value(name).unwrap() - a) / a).abs();
            if r > d.rel[j] || d.worst_at[j].is_none() {
                d.rel[j] = d.rel[j].max(r);
                d.worst_at[j] = Some(k);
            }
        }
        if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
            let x = (a - b).abs();
            if x >= d.first_violation {
                d.first_violation = x;
                d.worst_at[4] = Some(k);
            }
        }
        let x = (t.settling_time_s - m.settling_time_s).abs();
        if x >= d.settling {
            d.settling = x;
            d.worst_at[5] = Some(k);
        }
        d.verdicts += (t.first_violation_s.is_some() != m.first_violation_s.is_some()) as usize;
    }
    d
}

/// The table cells of a [`Dev`], in [`DEV_HEADER`]'s order.
pub fn dev_cells(d: &Dev) -> String {
    format!(
        "{:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {}",
        d.rel[0], d.rel[1], d.rel[2], d.rel[3], d.first_violation, d.settling, d.verdicts
    )
}

/// Where each worst of `d` is, as instance ids.
pub fn worst_line(label: &str, d: &Dev, ids: &[u32]) -> String {
    let names = [
        "max_e_over_rho",
        "tip_min_m",
        "tip_max_m",
        "theta_max_rad",
        "first_violation_s",
        "settling_time_s",
    ];
    let parts: Vec<String> = names
        .iter()
        .zip(d.worst_at)
        .filter_map(|(n, w)| w.map(|k| format!("{n} #{}", ids[k])))
        .collect();
    format!("  worst at ({label}): {}", parts.join(", "))
}

/// The header of the deviation columns.
pub const DEV_HEADER: &str = "rel. max_e_over_rho | rel. tip_min_m | rel. tip_max_m | rel. theta_max_rad | abs. first_violation_s (s) | abs. settling_time_s (s) | verdicts differ";
/// The rule under [`DEV_HEADER`].
pub const DEV_RULE: &str = "---|---|---|---|---|---|---";
