//! What the kernel-vs-truth tests of issues 23 and 25 share (`tests/delay.rs`, `tests/damping.rs`,
//! `tests/actuator.rs`): the converged truth tier on a set of instances, and the accuracy targets.

use flexsweep::metrics::Metrics;
use flexsweep::params::{Instance, Numerics};

/// The truth tier with 16 Hermite elements (at 8, secondary tip peaks still move by 2e-3) over
/// `horizon_s`, instance `k` with noise id `k`, in parallel.
pub fn truth16(insts: &[Instance], horizon_s: f64) -> Vec<Metrics> {
    use rayon::prelude::*;
    let num = Numerics {
        horizon_s,
        ..Numerics::default()
    };
    let opts = flexsweep::truth::TruthOptions {
        elements: 16,
        ..Default::default()
    };
    insts
        .par_iter()
        .enumerate()
        .map(|(k, i)| {
            flexsweep::truth::simulate_truth(i, &num, &opts, k as u32)
                .expect("truth run")
                .metrics
        })
        .collect()
}

/// The accuracy targets, relative, times `scale`: max |e|/rho 0.15 %, tips 0.3 % (where the
/// reference `b`'s is larger than 1 mm: a tip that never swings to one side has an extreme of
/// round-off size), theta_max 0.15 %.
pub fn within_targets(a: &Metrics, b: &Metrics, scale: f64) -> Result<(), String> {
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-12);
    for (name, x, y, tol) in [
        ("max_e_over_rho", a.max_e_over_rho, b.max_e_over_rho, 1.5e-3),
        ("tip_max_m", a.tip_max_m, b.tip_max_m, 3e-3),
        ("tip_min_m", a.tip_min_m, b.tip_min_m, 3e-3),
        ("theta_max_rad", a.theta_max_rad, b.theta_max_rad, 1.5e-3),
    ] {
        if name.starts_with("tip") && y.abs() <= 1e-3 {
            continue;
        }
        if rel(x, y) > tol * scale {
            return Err(format!("{name}: {x} against {y} (rel {:.2e})", rel(x, y)));
        }
    }
    Ok(())
}
