//! Issue 25's acceptance check: random instances with every parameter the issue added drawn at
//! once (torque limits 5-200 N m, tip-force limits 0.5-5 N, slew-rate limits, sample periods
//! 0.005-0.1 s, damping 0-2 %, rate-sensor bias and noise, torque delays, angle noise), the default
//! kernel against the converged truth tier on the CPU and on lavapipe. Targets: max |e|/rho
//! 0.15 %, tips 0.3 %, theta_max 0.15 %, first violation 0.09 s, settling 0.3 s, time in
//! saturation 0.1 s (torque and tip force); no verdict may differ. Each feature alone has its own
//! test (`tests/actuator.rs`, `tests/sampled.rs`, `tests/damping.rs`, `tests/rate.rs`).

mod common;

use common::stamp;
use common::targets::{truth16, within_targets};
use flexsweep::metrics::Metrics;
use flexsweep::params::*;

const HORIZON_S: f64 = 30.0;

/// `count` instances of [`flexsweep::conform::spacecraft_instance`] from `seed`.
fn spacecraft_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|_| flexsweep::conform::spacecraft_instance(&mut rng))
        .collect()
}

fn spacecraft_truth() -> &'static (Vec<Instance>, Vec<Metrics>) {
    static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
    TRUTH.get_or_init(|| {
        let insts = spacecraft_instances(12, 2541);
        let truth = truth16(&insts, HORIZON_S);
        (insts, truth)
    })
}

stamp! {
    /// The acceptance check of issue 25 (see the module docs), at the automatic step.
    fn the_default_kernel_matches_the_truth_on_the_spacecraft_users_have(backend, precision) for cpu_f64, cpu_f32, gpu_f64, gpu_f32 {
        let (insts, truth) = spacecraft_truth();
        let rows: Vec<(u32, Instance)> = insts.iter().enumerate().map(|(k, i)| (k as u32, *i)).collect();
        let num = Numerics { horizon_s: HORIZON_S, ..Numerics::default() };
        let batch = flexsweep::scheme::prepare_batch(&rows, &num, &[]).expect("batch");
        let kernel = backend.run(&batch, precision, &|_| {}).expect("kernel run").metrics;
        for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
            within_targets(m, t, 1.0).unwrap_or_else(|e| panic!("instance {k}: {e}"));
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
                assert!((a - b).abs() < 0.09, "instance {k}: first violation {a} vs {b}");
            }
            assert!((t.settling_time_s - m.settling_time_s).abs() < 0.3, "instance {k}: settling {} vs {}", t.settling_time_s, m.settling_time_s);
            assert!((t.tau_saturated_s - m.tau_saturated_s).abs() < 0.1, "instance {k}: torque saturated {} vs {}", t.tau_saturated_s, m.tau_saturated_s);
            assert!((t.f_saturated_s - m.f_saturated_s).abs() < 0.1, "instance {k}: force saturated {} vs {}", t.f_saturated_s, m.f_saturated_s);
        }
    }
}

/// Tight envelopes (rho_inf 0.004-0.02, beta 0.08-0.25, the proposed law: `conform::random_instance`
/// with `tight`), drawn anew with issue 25's parameters beside them: a digital controller with
/// its period log-uniform over [0.005, 0.05] s (half), a tip-force limit over [0.02, 0.5] N
/// (half), a torque limit over [5, 200] N m (a quarter), damping over [0, 2] %.
fn tight_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let mut inst = flexsweep::conform::random_instance(&mut rng, true);
            if rng.chance(0.5) {
                inst.control.sample_period_s =
                    10f64.powf(rng.uniform(0.005f64.log10(), 0.05f64.log10()));
            }
            if rng.chance(0.5) {
                inst.act.f_max_n = rng.uniform(0.02, 0.5);
            }
            if rng.chance(0.25) {
                inst.act.tau_max_nm = rng.uniform(5.0, 200.0);
            }
            inst.plant.zeta = rng.uniform(0.0, 0.02);
            inst
        })
        .collect()
}

stamp! {
    /// On [`tight_instances`] the default kernel matches the converged truth: no verdict differs,
    /// and max |e|/rho (the quantity a tight envelope presses on), theta_max and the tips are
    /// within the targets, as are the times in saturation, on every run that stays bounded
    /// (see the comment on unstable runs).
    fn tight_envelopes_with_the_new_parameters_match_the_truth(backend, precision) for cpu_f64, gpu_f64, gpu_f32 {
        static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
        let (insts, truth) = TRUTH.get_or_init(|| {
            let insts = tight_instances(8, 2551);
            let truth = truth16(&insts, HORIZON_S);
            (insts, truth)
        });
        let rows: Vec<(u32, Instance)> = insts.iter().enumerate().map(|(k, i)| (k as u32, *i)).collect();
        let num = Numerics { horizon_s: HORIZON_S, ..Numerics::default() };
        let batch = flexsweep::scheme::prepare_batch(&rows, &num, &[]).expect("batch");
        let kernel = backend.run(&batch, precision, &|_| {}).expect("kernel run").metrics;
        let mut unstable = 0;
        for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
            eprintln!("instance {k}: T {:.4} F {:.3}: max|e|/rho {:.5} vs {:.5}", insts[k].control.sample_period_s, insts[k].act.f_max_n, m.max_e_over_rho, t.max_e_over_rho);
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            // A run whose error grows without bound (a digital loop made unstable by the barrier's
            // gain near the clamp: max |e|/rho in the thousands) is ill-conditioned: the clamp's
            // decisions at the samples amplify round-off, and the kernel's own first violation of
            // seed 2551's instance 7 moves from 1.08 s to 1.31 s between grid steps of 0.01 and
            // 0.04 s (the truth's: 0.92 s; max |e|/rho 18 % apart). Only its verdict is compared.
            if t.max_e_over_rho > 2.0 {
                unstable += 1;
                continue;
            }
            if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
                assert!((a - b).abs() < 0.09, "instance {k}: first violation {a} vs {b}");
            }
            within_targets(m, t, 1.0).unwrap_or_else(|e| panic!("instance {k}: {e}"));
            assert!((t.tau_saturated_s - m.tau_saturated_s).abs() < 0.1, "instance {k}: torque saturated {} vs {}", t.tau_saturated_s, m.tau_saturated_s);
            assert!((t.f_saturated_s - m.f_saturated_s).abs() < 0.1, "instance {k}: force saturated {} vs {}", t.f_saturated_s, m.f_saturated_s);
        }
        assert!(unstable * 2 < insts.len(), "{unstable} of {} runs unstable: too few compared", insts.len());
    }
}
