//! The digital-controller table of `docs/sampled.md`: the kernel tier against the truth tier on
//! instances with a sampled controller (`control.sample_period_s`), alone (seed 95) and with
//! everything else issue 25 added drawn beside it (seed 96).
//!
//!     cargo run --release --example sampled_convergence
//!
//! Seeded (SplitMix64), so every number but the wall time is the same on any machine. Instances
//! like those of the sweeps (plants +-20 %, both laws with random gains, angle noise on half) with
//! a sample period log-uniform over [0.005, 0.1] s and a torque delay over [0, 0.3] s on a third;
//! seed 96 adds torque limits over [5, 200] N m (half), slew limits over [20, 2000] N m/s (a
//! quarter), damping over [0, 2] %, a rate sensor (bias +-1e-3 rad/s, noise std up to 5e-4 rad/s,
//! each on half). 40 s, one batch at the automatic step and at finer ones, against the truth with
//! 16 Hermite elements.

mod support;

use flexsweep::conform::sampled_instance;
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
    println!("| set | dt (s) | modes | {DEV_HEADER} | abs. tau_saturated_s (s) |");
    println!("|---|---|---|{DEV_RULE}|---|");
    let mut worst = Vec::new();
    for (seed, everything) in [(95u64, false), (96, true)] {
        let mut rng = SplitMix64::new(seed);
        let insts: Vec<Instance> = (0..COUNT)
            .map(|_| sampled_instance(&mut rng, everything))
            .collect();
        let truth = truth_runs(&insts, &ids, &horizon(HORIZON), &opts);
        for dt in [None, Some(0.01), Some(0.0025)] {
            let num = Numerics {
                dt,
                ..horizon(HORIZON)
            };
            let (kernel, dt, modes) = kernel_batch(&insts, &ids, &num);
            let d = deviation(&truth, &kernel);
            let sat = truth
                .iter()
                .zip(&kernel)
                .map(|(t, k)| (t.tau_saturated_s - k.tau_saturated_s).abs())
                .fold(0.0, f64::max);
            let name = format!(
                "seed {seed}, {}",
                if everything {
                    "sampled + all"
                } else {
                    "sampled"
                }
            );
            println!(
                "| {name} | {dt:.4e} | {modes} | {} | {sat:.1e} |",
                dev_cells(&d)
            );
            worst.push(worst_line(&format!("{name}, dt {dt}"), &d, &ids));
        }
    }
    for w in worst {
        println!("{w}");
    }
    println!("wall time {:.0} s", start.elapsed().as_secs_f64());
}
