//! The delay tables of `docs/convergence.md`: the kernel tier against the truth tier on delayed
//! instances, and the kernel's continuity in the delay.
//!
//!     cargo run --release --example delay_convergence
//!
//! Seeded (SplitMix64 seed 2323), so every number but the wall times is the same on any machine.
//! Tables:
//! - continuity: paper Case 1 (proposed law, UND plant and noise) at delays 0 .. 0.3 s, tiny ones
//!   included, kernel and truth;
//! - random delayed instances (plants +-20 %, both laws, random gains, noise on half, delays over
//!   [0, 0.3] s with a fifth of them log-uniform in [1e-9, 1e-3] s), 40 s: one batch at the
//!   automatic step, the same batch at fixed steps, and each instance as its own batch, against
//!   the truth with 16 Hermite elements.

mod support;

use flexsweep::conform::{random_law, random_plant};
use flexsweep::metrics::Metrics;
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::TruthOptions;
use std::time::Instant;
use support::*;

const COUNT: usize = 24;
const HORIZON: f64 = 40.0;

/// A delayed instance like those of the sweeps.
fn delayed_instance(rng: &mut SplitMix64) -> Instance {
    let plant = random_plant(rng);
    let kind = LawKind::random(rng);
    let law = random_law(rng, kind);
    let mut und = Und::default();
    if rng.chance(0.5) {
        und.noise.sine_amp = rng.uniform(0.0, 0.002);
        und.noise.sine_freq = rng.uniform(0.05, 0.5);
        und.noise.random_std = rng.uniform(0.0, 0.001);
    }
    und.torque_delay_s = if rng.chance(0.2) {
        rng.uniform(1e-9f64.ln(), 1e-3f64.ln()).exp()
    } else {
        rng.uniform(0.0, 0.3)
    };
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
        act: Default::default(),
        control: Default::default(),
    }
}

fn truth16() -> TruthOptions {
    TruthOptions {
        elements: 16,
        ..TruthOptions::default()
    }
}

fn metric_row(m: &Metrics) -> String {
    format!(
        "{:.10} | {:.10} | {:.8} | {:.8} | {:.6} | {:.4}",
        m.max_e_over_rho,
        m.theta_max_rad,
        m.tip_min_m,
        m.tip_max_m,
        m.tau_max_nm,
        m.settling_time_s
    )
}

fn continuity() {
    println!(
        "## Continuity in the delay (paper Case 1, proposed law, UND plant and noise, 60 s)\n"
    );
    println!("| delay (s) | tier | dt (s) | max_e_over_rho | theta_max_rad | tip_min_m | tip_max_m | tau_max_nm | settling_time_s |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let num = horizon(60.0);
    for d in [0.0, 1e-9, 1e-6, 1e-4, 1e-3, 0.01, 0.05, 0.1, 0.3] {
        let mut inst = Instance::paper(1, "ppc", true).expect("case 1");
        inst.und.torque_delay_s = d;
        let (k, dt, _) = kernel_batch(&[inst], &[1], &num);
        println!("| {d:e} | kernel | {dt:.4e} | {} |", metric_row(&k[0]));
        let t = truth_runs(&[inst], &[1], &num, &truth16());
        println!("| {d:e} | truth | - | {} |", metric_row(&t[0]));
    }
    println!();
}

fn random_table() {
    let mut rng = SplitMix64::new(2323);
    let insts: Vec<Instance> = (0..COUNT).map(|_| delayed_instance(&mut rng)).collect();
    let ids: Vec<u32> = (0..COUNT as u32).collect();
    let num = horizon(HORIZON);
    let t0 = Instant::now();
    let truth = truth_runs(&insts, &ids, &num, &truth16());
    eprintln!("[truth: {:.0} s]", t0.elapsed().as_secs_f64());
    println!(
        "## Random delayed instances ({COUNT}, {HORIZON} s) against the truth (16 elements)\n"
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
    notes.push(worst_line("one batch", &d, &ids));
    for h in [0.04, 0.02, 0.01] {
        let (k, dt, m) = kernel_batch(&insts, &ids, &Numerics { dt: Some(h), ..num });
        let d = deviation(&truth, &k);
        println!("| one batch | {dt:.4e} | {m} | {} |", dev_cells(&d));
        notes.push(worst_line(&format!("dt {h}"), &d, &ids));
    }
    println!();
    for n in notes {
        println!("{n}");
    }
    println!();
    println!(
        "Delays (s): {}",
        insts
            .iter()
            .map(|i| format!("{:.3e}", i.und.torque_delay_s))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

fn main() {
    continuity();
    random_table();
}
