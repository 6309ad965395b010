//! Issue 25 item 2: the digital controller, `control.sample_period_s`. The kernel cuts each grid
//! step at the sample and application instants and propagates every mode exactly between them
//! (`kernels::sampled`); the truth tier integrates its FEM model between the same events with
//! RK4 in its own code (`truth::sampled`). Checked here: the kernel against the converged truth,
//! with everything else issue 25 added drawn beside the sampling; independence of the grid step
//! (the sampled scheme is exact between events); first-order convergence of the zero-order hold
//! to the continuous law as the period shrinks; the parameter's validation and the FD refusal.
//! Bit identity of the lanes and the GPU with the mirror on sampled instances: the conformance
//! set of `tests/lanes.rs` and `tests/gpu.rs` draws them (`conform::conformance_instances`).

mod common;

use common::stamp;
use common::targets::{truth16, within_targets};
use flexsweep::metrics::Metrics;
use flexsweep::params::*;

const HORIZON_S: f64 = 30.0;

/// `count` instances of [`flexsweep::conform::sampled_instance`] with everything drawn beside the
/// sampling (torque and slew limits, damping, rate bias and noise, delays).
fn sampled_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|_| flexsweep::conform::sampled_instance(&mut rng, true))
        .collect()
}

/// The 16-element truth on [`sampled_instances`], once.
fn sampled_truth() -> &'static (Vec<Instance>, Vec<Metrics>) {
    static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
    TRUTH.get_or_init(|| {
        let insts = sampled_instances(10, 2525);
        let truth = truth16(&insts, HORIZON_S);
        (insts, truth)
    })
}

fn kernel(
    insts: &[Instance],
    num: &Numerics,
    backend: &flexsweep::engine::Backend,
    p: flexsweep::engine::Precision,
) -> Vec<Metrics> {
    let rows: Vec<(u32, Instance)> = insts
        .iter()
        .enumerate()
        .map(|(k, i)| (k as u32, *i))
        .collect();
    let batch = flexsweep::scheme::prepare_batch(&rows, num, &[]).expect("batch");
    backend.run(&batch, p, &|_| {}).expect("kernel run").metrics
}

stamp! {
    /// The default kernel against the converged truth on [`sampled_instances`]: no verdict
    /// differs and the targets hold (max |e|/rho and theta_max 0.15 %, tips 0.3 % where
    /// larger than 1 mm, first violation 0.09 s, settling 0.3 s, time in saturation 0.1 s).
    /// Measured on the 48 instances of `examples/sampled_convergence.rs`: max |e|/rho within
    /// 7e-6, tips 4e-4, theta_max 1.4e-6 (docs/sampled.md). The sampling is seen: on most
    /// instances the continuous twin is 10x further from the truth on max |e|/rho or theta_max
    /// than the kernel (measured: 50-5000x, 5e-5 to 1.4e-3 against 2.5e-8 to 2.2e-6).
    fn the_default_kernel_matches_the_truth_with_a_digital_controller(backend, precision) for cpu_f64, cpu_f32, gpu_f64, gpu_f32 {
        let (insts, truth) = sampled_truth();
        let num = Numerics { horizon_s: HORIZON_S, ..Numerics::default() };
        let with = kernel(insts, &num, &backend, precision);
        let twins: Vec<Instance> = insts.iter().map(|i| Instance { control: Control::default(), ..*i }).collect();
        let without = kernel(&twins, &num, &backend, precision);
        let mut missed = 0;
        for (k, (t, m)) in truth.iter().zip(&with).enumerate() {
            within_targets(m, t, 1.0).unwrap_or_else(|e| panic!("instance {k}: {e}"));
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
                assert!((a - b).abs() < 0.09, "instance {k}: first violation {a} vs {b}");
            }
            assert!((t.settling_time_s - m.settling_time_s).abs() < 0.3, "instance {k}: settling {} vs {}", t.settling_time_s, m.settling_time_s);
            assert!((t.tau_saturated_s - m.tau_saturated_s).abs() < 0.1, "instance {k}: saturated {} vs {}", t.tau_saturated_s, m.tau_saturated_s);
            // The sampling's effect against the kernel's own error, on the envelope and the angle.
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
            let dev = |a: &Metrics| rel(a.max_e_over_rho, t.max_e_over_rho).max(rel(a.theta_max_rad, t.theta_max_rad));
            eprintln!("instance {k} (T {:.4} s): kernel {:.1e}, continuous twin {:.1e}", insts[k].control.sample_period_s, dev(m), dev(&without[k]));
            missed += (dev(&without[k]) > 10.0 * dev(m)) as usize;
        }
        eprintln!("{missed} of {} continuous twins are 10x further from the truth", insts.len());
        assert!(missed * 2 > insts.len(), "only {missed} instances feel the sample period");
    }
}

/// Between events the sampled scheme is exact, so the grid step only places the metrics'
/// samples: the mirror's metrics at h = 0.04 s and 0.01 s agree far inside the targets (the
/// peaks' parabolic refinement and the first violation's interpolation are what the grid step
/// changes: measured 2e-6 on max |e|/rho, 5e-5 on tips).
#[test]
fn a_sampled_run_does_not_depend_on_the_grid_step() {
    let (insts, _) = sampled_truth();
    let cpu = common::backend("cpu");
    let run = |dt: f64| {
        let num = Numerics {
            horizon_s: HORIZON_S,
            dt: Some(dt),
            ..Numerics::default()
        };
        kernel(insts, &num, &cpu, flexsweep::engine::Precision::F64)
    };
    let (coarse, fine) = (run(0.04), run(0.01));
    for (k, (a, b)) in coarse.iter().zip(&fine).enumerate() {
        // A tenth of the targets: far below the step's effect on a continuous law's FOH.
        within_targets(a, b, 0.1).unwrap_or_else(|e| panic!("instance {k}: {e}"));
    }
}

/// The zero-order hold is a first-order approximation of the continuous law in its period: on
/// Case 1 (proposed law, 40 s) the sampled run's theta_max tends to the continuous one with
/// differences halving with the period (ratios in [1.7, 2.3] for T = 0.04, 0.02, 0.01 s; the
/// next order is (T/2) relative, so 15 % on the first ratio).
#[test]
fn the_hold_converges_to_the_continuous_law_at_first_order() {
    let base = Instance::paper(1, "ppc", false).expect("paper preset");
    let num = Numerics {
        horizon_s: 40.0,
        ..Numerics::default()
    };
    let theta = |period: f64| {
        let inst = Instance {
            control: Control {
                sample_period_s: period,
            },
            ..base
        };
        flexsweep::engine::simulate_kernel(&inst, &num, "cpu", "f64")
            .expect("kernel run")
            .0
            .theta_max_rad
    };
    let cont = theta(0.0);
    let d: Vec<f64> = [0.04, 0.02, 0.01]
        .iter()
        .map(|&t| (theta(t) - cont).abs())
        .collect();
    for w in d.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (1.7..=2.3).contains(&ratio),
            "differences {d:?}: ratio {ratio}"
        );
    }
}

/// A period outside [1e-4, 10] s is refused naming the field; 0 is the continuous default.
#[test]
fn the_sample_period_is_validated() {
    for ok in [0.0, 1e-4, 0.05, 10.0] {
        Control {
            sample_period_s: ok,
        }
        .validate()
        .unwrap();
    }
    for bad in [-0.01, 5e-5, 11.0, f64::NAN] {
        let e = Control {
            sample_period_s: bad,
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "control.sample_period_s", "{bad}");
    }
}

/// The FD scheme has no digital controller and says so, naming the key.
#[test]
fn the_fd_scheme_refuses_a_sample_period() {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.control.sample_period_s = 0.02;
    let num = Numerics {
        scheme: KernelScheme::Fd,
        horizon_s: 1.0,
        ..Numerics::default()
    };
    let err = flexsweep::scheme::prepare_batch(&[(0, inst)], &num, &[])
        .unwrap_err()
        .to_string();
    assert!(err.contains("control.sample_period_s"), "{err}");
}

/// The truth tier's sampled loop converges in its step and its elements: on the first two
/// instances of the mix, halving the RK4 sub-step cap (omega_dt 0.25 -> 0.125) moves
/// max |e|/rho and theta_max by < 1e-7 relative (measured: 3e-10; RK4's fourth order between
/// events, the tier's own claim for the continuous law is < 1e-6), and 16 -> 24 elements moves
/// the tips by < 3e-4 (measured: 5e-6; a tenth of their target: the truth is converged well
/// beyond what the kernel is held to).
#[test]
fn the_truth_tier_converges_in_step_and_elements_on_a_sampled_run() {
    let (insts, _) = sampled_truth();
    let num = Numerics {
        horizon_s: 10.0,
        ..Numerics::default()
    };
    let run = |inst: &Instance, elements: usize, omega_dt: f64| {
        let opts = flexsweep::truth::TruthOptions { elements, omega_dt };
        flexsweep::truth::simulate_truth(inst, &num, &opts, 0)
            .expect("truth run")
            .metrics
    };
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    for inst in &insts[..2] {
        let base = run(inst, 16, 0.25);
        let fine = run(inst, 16, 0.125);
        let more = run(inst, 24, 0.25);
        assert!(
            rel(base.max_e_over_rho, fine.max_e_over_rho) < 1e-7,
            "{} vs {}",
            base.max_e_over_rho,
            fine.max_e_over_rho
        );
        assert!(rel(base.theta_max_rad, fine.theta_max_rad) < 1e-7);
        for (a, b) in [
            (base.tip_max_m, more.tip_max_m),
            (base.tip_min_m, more.tip_min_m),
        ] {
            assert!(
                b.abs() < 1e-3 || rel(a, b) < 3e-4,
                "tips {a} vs {b} at 24 elements"
            );
        }
    }
}
