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
