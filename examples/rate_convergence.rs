//! The rate-sensor table of `docs/convergence.md` (section H): the kernel tier against the truth
//! tier on instances whose law reads a biased, noisy rate.
//!
//!     cargo run --release --example rate_convergence
//!
//! Seeded (SplitMix64 seed 2525), so every number but the wall time is the same on any machine.
//! Random instances (plants +-20 %, both laws, random gains, rho_inf 0.01-0.05, beta 0.02-0.08):
//! by thirds a rate bias alone (uniform over +-1e-3 rad/s), rate noise alone (std uniform over
//! [2e-4, 1e-3] rad/s, knots 0.05-0.3 s apart) and both; the angle noise on half, a torque delay
//! (0-0.2 s) on a quarter; 40 s, one batch at the automatic step and at fixed steps, against the
//! truth with 16 Hermite elements. The last row runs the kernel without the rate sensor: what the
//! sensor moves.

mod support;

use flexsweep::conform::{random_law, random_plant};
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::TruthOptions;
use std::time::Instant;
use support::*;

const COUNT: usize = 24;
const HORIZON: f64 = 40.0;

/// Instance `k` of the family above.
fn rate_instance(rng: &mut SplitMix64, k: usize) -> Instance {
    let plant = random_plant(rng);
    let kind = LawKind::random(rng);
    let law = random_law(rng, kind);
    let mut und = Und::default();
    und.noise.random_interval_s = rng.uniform(0.05, 0.3);
    if k % 3 != 1 {
        und.rate_bias = rng.uniform(-1e-3, 1e-3);
    }
    if !k.is_multiple_of(3) {
        und.rate_noise_std = rng.uniform(2e-4, 1e-3);
    }
    if rng.chance(0.5) {
        und.noise.sine_amp = rng.uniform(0.0, 0.002);
        und.noise.sine_freq = rng.uniform(0.05, 0.5);
        und.noise.random_std = rng.uniform(0.0, 0.001);
    }
    if rng.chance(0.25) {
        und.torque_delay_s = rng.uniform(0.0, 0.2);
    }
    Instance {
        plant,
        envelope: Envelope {
            rho_0: 0.6,
            rho_inf: rng.uniform(0.01, 0.05),
            beta: rng.uniform(0.02, 0.08),
            theta_d: 0.5,
        },
        law,
        und,
        act: Actuator::default(),
        control: Default::default(),
    }
}

fn main() {
    let mut rng = SplitMix64::new(2525);
    let insts: Vec<Instance> = (0..COUNT).map(|k| rate_instance(&mut rng, k)).collect();
    let ids: Vec<u32> = (0..COUNT as u32).collect();
    let num = horizon(HORIZON);
    let opts = TruthOptions {
        elements: 16,
        ..TruthOptions::default()
    };
    let t0 = Instant::now();
    let truth = truth_runs(&insts, &ids, &num, &opts);
    eprintln!("[truth: {:.0} s]", t0.elapsed().as_secs_f64());
    println!(
        "## Rate sensor: random instances ({COUNT}, {HORIZON} s) against the truth (16 elements)\n"
    );
    println!("| run | dt (s) | modes | {DEV_HEADER} |");
    println!("|---|---|---|{DEV_RULE}|");
    let mut notes = Vec::new();
    let (k, dt, m) = kernel_batch(&insts, &ids, &num);
    let d = deviation(&truth, &k);
    println!(
        "| one batch, automatic | {dt:.4e} | {m} | {} |",
        dev_cells(&d)
    );
    notes.push(worst_line("automatic", &d, &ids));
    for h in [0.02, 0.01] {
        let (k, dt, m) = kernel_batch(&insts, &ids, &Numerics { dt: Some(h), ..num });
        let d = deviation(&truth, &k);
        println!("| one batch | {dt:.4e} | {m} | {} |", dev_cells(&d));
        notes.push(worst_line(&format!("dt {h}"), &d, &ids));
    }
    let exact: Vec<Instance> = insts
        .iter()
        .map(|i| Instance {
            und: Und {
                rate_bias: 0.0,
                rate_noise_std: 0.0,
                ..i.und
            },
            ..*i
        })
        .collect();
    let (k, dt, m) = kernel_batch(&exact, &ids, &num);
    let d = deviation(&truth, &k);
    println!(
        "| without the rate sensor | {dt:.4e} | {m} | {} |",
        dev_cells(&d)
    );
    println!();
    for n in notes {
        println!("{n}");
    }
    let left = truth
        .iter()
        .filter(|t| t.first_violation_s.is_some())
        .count();
    println!("\n{left} of {COUNT} instances leave the envelope on the truth tier.");
}
