//! The actuator-limit table of `docs/actuator.md`: the kernel tier against the truth tier on
//! instances with a torque limit and a slew-rate limit (`act.*`).
//!
//!     cargo run --release --example actuator_convergence
//!
//! Seeded (SplitMix64 seeds 91 and 92), so every number but the wall time is the same on any
//! machine. Instances like those of the sweeps (plants +-20 %, both laws with random gains,
//! angle noise on half, a torque delay over [0, 0.3] s on a third) with a torque limit over
//! [5, 50] N m (seed 91), and also a slew-rate limit over [2, 50] N m/s (seed 92), 40 s: one
//! batch at the automatic step and at finer ones, against the truth with 16 Hermite elements.

mod support;

use flexsweep::conform::{draw_law_envelope_noise, random_plant};
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::TruthOptions;
use std::time::Instant;
use support::*;

const COUNT: usize = 24;
const HORIZON: f64 = 40.0;

/// An instance with actuator limits, like those of the sweeps: a torque limit, and a slew-rate
/// limit too where `rated`; with `forced`, a tip-force limit over [0.02, 0.5] N instead of the
/// torque's (the proposed law only: PID has no tip force; its unlimited peaks are 0.1-1 N).
pub fn limited_instance(rng: &mut SplitMix64, rated: bool, forced: bool) -> Instance {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.plant = random_plant(rng);
    draw_law_envelope_noise(rng, &mut inst);
    if rng.chance(0.33) {
        inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
    }
    if forced {
        inst.law = flexsweep::conform::random_law(rng, LawKind::Ppc);
        inst.act.f_max_n = rng.uniform(0.02, 0.5);
        return inst;
    }
    inst.act.tau_max_nm = rng.uniform(5.0, 50.0);
    if rated {
        inst.act.tau_rate_max_nm_s = rng.uniform(2.0, 50.0);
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
    println!(
        "| set | dt (s) | modes | {DEV_HEADER} | abs. tau_saturated_s (s) | saturated (s, mean) |"
    );
    println!("|---|---|---|{DEV_RULE}|---|---|");
    let mut worst = Vec::new();
    for (seed, rated, forced) in [(91u64, false, false), (92, true, false), (93, false, true)] {
        let mut rng = SplitMix64::new(seed);
        let insts: Vec<Instance> = (0..COUNT)
            .map(|_| limited_instance(&mut rng, rated, forced))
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
                .map(|(t, k)| {
                    (t.tau_saturated_s - k.tau_saturated_s)
                        .abs()
                        .max((t.f_saturated_s - k.f_saturated_s).abs())
                })
                .fold(0.0, f64::max);
            let mean = truth
                .iter()
                .map(|t| t.tau_saturated_s + t.f_saturated_s)
                .sum::<f64>()
                / COUNT as f64;
            let name = format!(
                "seed {seed}, {}",
                match (rated, forced) {
                    (_, true) => "tip force",
                    (true, _) => "torque + rate",
                    _ => "torque",
                }
            );
            println!(
                "| {name} | {dt:.4e} | {modes} | {} | {sat:.1e} | {mean:.2} |",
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
