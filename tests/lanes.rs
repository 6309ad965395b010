//! The CPU lane engine (`cpu/lanes.rs`) against the scalar CPU mirror
//! (`kernels/modal.rs`): the same operations in the same order, so every raw metric slot and
//! every trajectory sample must be bit-identical, in f64 and in f32. The instance set takes every
//! path of the step: the conformance set (random gains and plants, noise, common and differing
//! delays, rate-sensor bias and noise, instances that leave the envelope and instances that
//! diverge) plus tight envelopes, half of them with a rate sensor, whose barrier turns stiff (the
//! lanes' fallback to the mirror's sub-steps), in batches whose size is not a multiple of the
//! lane width (padding lanes).

mod common;

use common::stamp;
use flexsweep::conform::conformance_instances;
use flexsweep::engine::{Backend, Precision};
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::scheme::batch::BatchResult;
use flexsweep::scheme::prepare_batch;

fn tight_instances(n: usize, seed: u64) -> Vec<Instance> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let mut inst = Instance::paper(1, "ppc", false).unwrap();
            inst.plant.l *= rng.uniform(0.8, 1.2);
            inst.plant.ei *= rng.uniform(0.8, 1.2);
            inst.envelope.rho_inf = rng.uniform(0.004, 0.02);
            inst.envelope.beta = rng.uniform(0.08, 0.25);
            inst.law = Law::Ppc(PpcGains {
                k1: rng.uniform(10.0, 40.0),
                k2: rng.uniform(0.05, 0.3),
                k3: rng.uniform(150.0, 500.0),
                k4: rng.uniform(0.3, 3.0),
            });
            inst
        })
        .enumerate()
        .map(|(k, mut inst)| {
            // A rate sensor on every other instance (no draw: the others stay as they were), so
            // that the sub-steps of stiff barriers read the measured rate too.
            if k % 2 == 1 {
                inst.und.rate_bias = if k % 4 == 1 { 3e-4 } else { -2e-4 };
                inst.und.rate_noise_std = 4e-4;
            }
            inst
        })
        .collect()
}

fn assert_identical(name: &str, a: &BatchResult, b: &BatchResult) {
    assert_eq!(a.raw_metrics.len(), b.raw_metrics.len());
    for (i, (x, y)) in a.raw_metrics.iter().zip(&b.raw_metrics).enumerate() {
        for (k, (p, q)) in x.iter().zip(y).enumerate() {
            assert!(
                p.to_bits() == q.to_bits(),
                "{name}: instance {i}, metric slot {k}: lanes {q:e} vs mirror {p:e}"
            );
        }
    }
    assert_eq!(a.trajectories.len(), b.trajectories.len());
    for (s, (x, y)) in a.trajectories.iter().zip(&b.trajectories).enumerate() {
        assert_eq!(x.len(), y.len());
        for (r, (p, q)) in x.iter().zip(y).enumerate() {
            for c in 0..8 {
                assert!(
                    p[c].to_bits() == q[c].to_bits(),
                    "{name}: trajectory {s}, row {r}, column {c}: lanes {:e} vs mirror {:e}",
                    q[c],
                    p[c]
                );
            }
        }
    }
}

/// The lane engine (`lanes`, the CPU backend) against the scalar mirror in precision `p`.
fn check(
    lanes: &Backend,
    p: Precision,
    name: &str,
    insts: &[Instance],
    horizon: f64,
    capture: &[usize],
) {
    assert!(
        matches!(lanes, Backend::Cpu),
        "the lanes are the CPU backend"
    );
    let rows: Vec<(u32, Instance)> = insts
        .iter()
        .enumerate()
        .map(|(i, x)| (i as u32, *x))
        .collect();
    let batch = prepare_batch(
        &rows,
        &Numerics {
            horizon_s: horizon,
            ..Numerics::default()
        },
        capture,
    )
    .unwrap();
    let mirror = Backend::CpuMirror.run(&batch, p, &|_| {}).unwrap();
    let lanes = lanes.run(&batch, p, &|_| {}).unwrap();
    assert_identical(&format!("{name}, {}", p.name()), &mirror, &lanes);
}

stamp! {
    fn lanes_match_the_mirror_bit_for_bit_on_the_conformance_set(backend, p) for cpu_f64, cpu_f32 {
        // 45 instances: 5 full groups of 8 f64 lanes and a partial one; differing delays.
        let insts: Vec<Instance> = conformance_instances(45, 11).into_iter().map(|(_, i)| i).collect();
        check(&backend, p, "conformance set", &insts, 20.0, &[0, 5, 44]);
    }
}

stamp! {
    fn lanes_match_the_mirror_on_a_common_delay_and_on_stiff_barriers(backend, p) for cpu_f64, cpu_f32 {
        // One common delay (put on the grid: the switch-on and ring paths at phi = 0).
        let mut insts = tight_instances(12, 3);
        for (i, inst) in insts.iter_mut().enumerate() {
            if i % 3 == 0 {
                inst.und = Und::paper();
            }
        }
        check(&backend, p, "common delay", &insts, 30.0, &[1]);
        // Tight envelopes, no delay: the barrier turns stiff and lanes fall back to sub-steps.
        let insts = tight_instances(19, 5);
        check(&backend, p, "tight envelopes", &insts, 60.0, &[2, 18]);
    }
}
