//! The acceptance table of issue 25 (`docs/actuator.md`, "Everything at once"): the kernel tier
//! against the truth tier on instances with every parameter the issue added drawn at once
//! (`flexsweep::conform::spacecraft_instance`: torque limits 5-200 N m, tip-force limits 0.5-5 N,
//! slew limits, sample periods 0.005-0.1 s, damping 0-2 %, rate bias and noise, delays, angle
//! noise).
//!
//!     cargo run --release --example spacecraft_convergence
//!
//! Seeded (SplitMix64 seeds 97 and 98), 2 x 24 instances, 40 s, one batch at the automatic step
//! against the truth with 16 Hermite elements.

mod support;

use flexsweep::conform::spacecraft_instance;
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::TruthOptions;
use std::time::Instant;
use support::*;

const COUNT: usize = 24;
const HORIZON: f64 = 40.0;

fn main() {
    let start = Instant::now();
    let opts = TruthOptions {
        elements: 16,
        ..Default::default()
    };
    let ids: Vec<u32> = (0..COUNT as u32).collect();
    println!("| set | dt (s) | modes | {DEV_HEADER} | abs. tau_saturated_s (s) | abs. f_saturated_s (s) |");
    println!("|---|---|---|{DEV_RULE}|---|---|");
    let mut worst = Vec::new();
    for seed in [97u64, 98] {
        let mut rng = SplitMix64::new(seed);
        let insts: Vec<Instance> = (0..COUNT).map(|_| spacecraft_instance(&mut rng)).collect();
        let truth = truth_runs(&insts, &ids, &horizon(HORIZON), &opts);
        let (kernel, dt, modes) = kernel_batch(&insts, &ids, &horizon(HORIZON));
        let d = deviation(&truth, &kernel);
        let gap = |f: fn(&flexsweep::metrics::Metrics) -> f64| {
            truth
                .iter()
                .zip(&kernel)
                .map(|(t, k)| (f(t) - f(k)).abs())
                .fold(0.0, f64::max)
        };
        let (tau_sat, f_sat) = (gap(|m| m.tau_saturated_s), gap(|m| m.f_saturated_s));
        println!(
            "| seed {seed} | {dt:.4e} | {modes} | {} | {tau_sat:.1e} | {f_sat:.1e} |",
            dev_cells(&d)
        );
        worst.push(worst_line(&format!("seed {seed}"), &d, &ids));
    }
    for w in worst {
        println!("{w}");
    }
    println!("wall time {:.0} s", start.elapsed().as_secs_f64());
}
