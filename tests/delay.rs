//! Issue 23: a torque delay of any length runs at the step the instance would have without one.
//! A delay shorter than the step blends the commands at the step's two ends inside an implicit
//! solve (`crate::kernels::modal`), so the result tends to the undelayed one continuously as
//! d -> 0, and meets the explicit one-step-delay scheme at d = h.

mod common;

use common::stamp;
use common::targets::{truth16, within_targets};
use flexsweep::conform::draw_law_envelope_noise;
use flexsweep::engine::simulate_kernel;
use flexsweep::metrics::Metrics;
use flexsweep::params::*;

/// Case 1, proposed law, the paper's plant with the UND noise, 40 s, the automatic step, with
/// torque delay `d`.
fn case1(d: f64) -> Instance {
    let mut inst = Instance::paper(1, "ppc", true).expect("paper preset");
    inst.und.torque_delay_s = d;
    inst
}

fn numerics() -> Numerics {
    Numerics {
        horizon_s: 40.0,
        ..Numerics::default()
    }
}

/// The kernel metrics and the step of `inst` on `backend` in `precision`.
fn run(inst: &Instance, backend: &str, precision: &str) -> (Metrics, f64) {
    let (m, _, ctx) = simulate_kernel(inst, &numerics(), backend, precision).expect("kernel run");
    let dt = ctx
        .iter()
        .find(|(k, _)| *k == "dt_s")
        .map(|(_, v)| v.parse().expect("dt_s is a number"))
        .expect("dt_s in the context");
    (m, dt)
}

stamp! {
    /// d = 1e-9 ... 1e-3 s: the step stays the undelayed one (it was the delay: 1e-9 s meant 4e10
    /// steps), and the metrics move smoothly away from the undelayed run. At d <= 1e-6 s they are
    /// within a hundredth of the accuracy targets of it (a delay of 1e-6 s shifts the loop by
    /// 2.5e-5 of a step: the metrics move by 2e-8 to 8e-8 relative, measured); at 1e-3 s within
    /// the targets themselves (measured: 1.8e-5 on max |e|/rho).
    fn a_tiny_delay_keeps_the_step_and_tends_to_the_undelayed_run(backend, precision) for cpu_f64, gpu_f64 {
        let (m0, dt0) = run(&case1(0.0), backend.name(), precision.name());
        let mut last = 0.0;
        for d in [1e-9, 1e-6, 1e-4, 1e-3] {
            let (m, dt) = run(&case1(d), backend.name(), precision.name());
            assert_eq!(dt, dt0, "d = {d}: the step changed");
            let scale = if d <= 1e-6 { 0.01 } else { 1.0 };
            within_targets(&m, &m0, scale).unwrap_or_else(|e| panic!("d = {d}: {e}"));
            // Smooth: the deviation grows with d (in proportion, for a smooth law).
            let dev = (m.max_e_over_rho - m0.max_e_over_rho).abs();
            assert!(dev >= last, "d = {d}: deviation {dev} below the last {last}");
            last = dev;
        }
    }
}

stamp! {
    /// Across d = h, where the scheme switches from the blended solve to the explicit step of a
    /// one-step delay, the metrics are continuous: d = h (1 - 1e-3), h, h (1 + 1e-3) differ by
    /// about the change of the delay itself, far below the accuracy targets (measured: 1.7e-6 on
    /// max |e|/rho from 0.9975 h to h), and the step does not change.
    fn the_blend_meets_the_one_step_delay_at_d_equal_h(backend, precision) for cpu_f64, gpu_f64 {
        let (_, h) = run(&case1(0.0), backend.name(), precision.name());
        let runs: Vec<(Metrics, f64)> = [1.0 - 1e-3, 1.0, 1.0 + 1e-3]
            .iter()
            .map(|f| run(&case1(f * h), backend.name(), precision.name()))
            .collect();
        for (m, dt) in &runs {
            assert_eq!(*dt, h, "the step changed");
            within_targets(m, &runs[1].0, 0.1).unwrap_or_else(|e| panic!("across d = h: {e}"));
        }
    }
}

/// A batch whose delays differ, some far shorter than the step and some off its grid, runs at the
/// step the same batch has without delays (it was the shortest delay, then a 0.02 s cap for
/// delays that differ).
#[test]
fn a_batch_of_differing_delays_runs_at_the_undelayed_step() {
    let delays = [0.0, 1e-7, 3e-3, 0.05, 0.15, 0.2873];
    let delayed: Vec<Instance> = delays.iter().map(|&d| case1(d)).collect();
    let undelayed: Vec<Instance> = delays.iter().map(|_| case1(0.0)).collect();
    let plan =
        |insts: &[Instance]| flexsweep::scheme::plan_setup(insts, &numerics()).expect("plan");
    let (with, without) = (plan(&delayed), plan(&undelayed));
    assert_eq!(with.dt, without.dt);
    assert_eq!(with.steps, without.steps);
}

/// Instances like those of the sweeps with delays over [0, 0.3] s, a fifth of them log-uniform
/// over [1e-9, 1e-3] s: plants +-20 %, both laws with random gains, noise on half (seeded).
fn random_delayed_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
            for x in [
                &mut inst.plant.l,
                &mut inst.plant.ei,
                &mut inst.plant.rho_m,
                &mut inst.plant.ih,
            ] {
                *x *= rng.uniform(0.8, 1.2);
            }
            draw_law_envelope_noise(&mut rng, &mut inst);
            inst.und.torque_delay_s = if rng.chance(0.2) {
                rng.uniform(1e-9f64.ln(), 1e-3f64.ln()).exp()
            } else {
                rng.uniform(0.0, 0.3)
            };
            inst
        })
        .collect()
}

const RANDOM_HORIZON_S: f64 = 30.0;

/// The truth tier (16 Hermite elements: at 8, secondary tip peaks still move by 2e-3) on
/// [`random_delayed_instances`], once for every stamp of the test below.
fn random_delayed_truth() -> &'static (Vec<Instance>, Vec<Metrics>) {
    static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
    TRUTH.get_or_init(|| {
        let insts = random_delayed_instances(10, 2325);
        let truth = truth16(&insts, RANDOM_HORIZON_S);
        (insts, truth)
    })
}

stamp! {
    /// The default kernel (automatic modes and step: one batch, whose delays differ and include
    /// tiny ones) against the converged truth tier on [`random_delayed_instances`]: no verdict
    /// differs, and every metric is within half of the targets in f64 (max |e|/rho and
    /// theta_max 0.15 %, tips 0.3 % where larger than 1 mm, first violation 0.09 s, settling 0.3 s;
    /// measured on the 24 such instances of `examples/delay_convergence.rs`: at most a tenth of
    /// them, docs/convergence.md), within the targets in f32 (the f32
    /// kernel's own deviation from f64 is bounded by `conform`).
    fn the_default_kernel_matches_the_truth_on_random_delays(backend, precision) for cpu_f64, gpu_f64, gpu_f32 {
        let (insts, truth) = random_delayed_truth();
        let rows: Vec<(u32, Instance)> = insts.iter().enumerate().map(|(k, i)| (k as u32, *i)).collect();
        let num = Numerics { horizon_s: RANDOM_HORIZON_S, ..Numerics::default() };
        let batch = flexsweep::scheme::prepare_batch(&rows, &num, &[]).expect("batch");
        let undelayed: Vec<Instance> = insts.iter().map(|i| Instance { und: Und { torque_delay_s: 0.0, ..i.und }, ..*i }).collect();
        let plain = flexsweep::scheme::plan_setup(&undelayed, &num).expect("plan");
        assert_eq!(batch.setup.dt, plain.dt, "the delays changed the step");
        let kernel = backend.run(&batch, precision, &|_| {}).expect("kernel run").metrics;
        let scale = if precision == flexsweep::engine::Precision::F64 { 0.5 } else { 1.0 };
        for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
            let d = insts[k].und.torque_delay_s;
            within_targets(m, t, scale).unwrap_or_else(|e| panic!("instance {k} (delay {d:.3e} s): {e}"));
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
                assert!((a - b).abs() < 0.09 * scale, "instance {k}: first violation {a} vs {b}");
            }
            assert!((t.settling_time_s - m.settling_time_s).abs() < 0.3 * scale, "instance {k}: settling {} vs {}", t.settling_time_s, m.settling_time_s);
        }
    }
}

/// Paper Case 1 (proposed law, no UND: its peak torque is the initial command, 10.65 N m) with
/// torque delay `d`, 40 s.
fn case1_plain(d: f64) -> Instance {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.und.torque_delay_s = d;
    inst
}

stamp! {
    /// Regression: with any small delay the torque peak was the overshoot of the parabola through
    /// the zero torque before the switch-on and the first two samples after it (11.62 N m against
    /// the undelayed 10.65). Now the parabola does not start at the switch-on's zero, and the peak
    /// counts the switch-on value, the first command, which no sample holds (without it: the
    /// sampled 10.58): the undelayed peak, the same number, to round-off (1e-12).
    fn tau_peak_of_a_tiny_delay_does_not_span_the_switch_on(backend, precision) for cpu_f64, gpu_f64 {
        let (m0, _) = run(&case1_plain(0.0), backend.name(), precision.name());
        let (m, _) = run(&case1_plain(1e-9), backend.name(), precision.name());
        let rel = (m.tau_max_nm - m0.tau_max_nm) / m0.tau_max_nm;
        assert!(rel.abs() < 1e-12, "tau_max {} against {} undelayed", m.tau_max_nm, m0.tau_max_nm);
    }
}

/// The truth tier's torque peak at a tiny delay, as above (it counts the switch-on value too; it
/// gave 11.98 N m).
#[test]
fn truth_tau_peak_of_a_tiny_delay_does_not_span_the_switch_on() {
    let truth = |d: f64| {
        flexsweep::truth::simulate_truth(&case1_plain(d), &numerics(), &Default::default(), 0)
            .expect("truth run")
            .metrics
            .tau_max_nm
    };
    let (t0, t) = (truth(0.0), truth(1e-9));
    let rel = (t - t0) / t0;
    assert!(rel.abs() < 1e-12, "tau_max {t} against {t0} undelayed");
}
