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

use flexsweep::conform::{draw_law_envelope_noise, random_plant};
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::TruthOptions;
use std::time::Instant;
use support::*;

const COUNT: usize = 24;
const HORIZON: f64 = 40.0;

/// An instance with a digital controller, like those of the sweeps; with the other issue-25
/// parameters drawn too where `everything`.
pub fn sampled_instance(rng: &mut SplitMix64, everything: bool) -> Instance {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.plant = random_plant(rng);
    draw_law_envelope_noise(rng, &mut inst);
    inst.control.sample_period_s = 10f64.powf(rng.uniform(0.005f64.log10(), -1.0));
    if rng.chance(0.33) {
        inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
    }
    if everything {
        if rng.chance(0.5) {
            inst.act.tau_max_nm = rng.uniform(5.0, 200.0);
        }
        if rng.chance(0.25) {
            inst.act.tau_rate_max_nm_s = rng.uniform(20.0, 2000.0);
        }
        inst.plant.zeta = rng.uniform(0.0, 0.02);
        if rng.chance(0.5) {
            inst.und.rate_bias = rng.uniform(-1e-3, 1e-3);
        }
        if rng.chance(0.5) {
            inst.und.rate_noise_std = rng.uniform(0.0, 5e-4);
        }
    }
    inst
}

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
