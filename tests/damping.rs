//! Issue 25 item 3: structural damping, `plant.zeta` (a modal damping ratio of every elastic
//! mode). The modal kernel propagates each damped mode exactly
//! (`scheme::modal::prepare::damped_oscillator_coefficients`); the truth tier adds the FEM's own
//! modal damping matrix (`truth::fem::FemModel::modal_damping`). The two are written apart, so
//! their agreement checks both.

mod common;

use common::stamp;
use common::targets::{truth16, within_targets};
use flexsweep::conform::draw_law_envelope_noise;
use flexsweep::metrics::Metrics;
use flexsweep::params::*;

const HORIZON_S: f64 = 30.0;

/// Instances like those of the sweeps, damped: plants +-20 %, both laws with random gains, zeta
/// over [0, 0.02] (one in four up to 0.1, heavier than appendages have), angle noise on half,
/// a torque delay over [0, 0.3] s on a third (the damped tail and hat coefficients).
fn random_damped_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
            inst.plant = flexsweep::conform::random_plant(&mut rng);
            inst.plant.zeta = if rng.chance(0.25) {
                rng.uniform(0.02, 0.1)
            } else {
                rng.uniform(0.0, 0.02)
            };
            draw_law_envelope_noise(&mut rng, &mut inst);
            if rng.chance(0.33) {
                inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
            }
            inst
        })
        .collect()
}

/// The truth tier (16 Hermite elements, as the delay tests: at 8 secondary tip peaks move by
/// 2e-3) on [`random_damped_instances`], once for every stamp below.
fn random_damped_truth() -> &'static (Vec<Instance>, Vec<Metrics>) {
    static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
    TRUTH.get_or_init(|| {
        let insts = random_damped_instances(10, 2512);
        let truth = truth16(&insts, HORIZON_S);
        (insts, truth)
    })
}

stamp! {
    /// The default kernel against the converged truth tier on damped instances: no verdict
    /// differs, every metric within the targets. Not half of them, as the delay tests: on
    /// this set the worst is a 4.6 mm secondary tip peak (instance 3) at 1.9e-3 damped, whose
    /// undamped twin is 2.9e-3 off: the mode truncation's, not the damping's (docs/damping.md).
    /// The f32 kernel's own deviation from f64 is bounded by `conform`.
    fn the_default_kernel_matches_the_truth_on_random_damped_instances(backend, precision) for cpu_f64, gpu_f64, gpu_f32 {
        let (insts, truth) = random_damped_truth();
        let rows: Vec<(u32, Instance)> = insts.iter().enumerate().map(|(k, i)| (k as u32, *i)).collect();
        let num = Numerics { horizon_s: HORIZON_S, ..Numerics::default() };
        let batch = flexsweep::scheme::prepare_batch(&rows, &num, &[]).expect("batch");
        let kernel = backend.run(&batch, precision, &|_| {}).expect("kernel run").metrics;
        for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
            let z = insts[k].plant.zeta;
            within_targets(m, t, 1.0).unwrap_or_else(|e| panic!("instance {k} (zeta {z:.4}): {e}"));
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
                assert!((a - b).abs() < 0.09, "instance {k}: first violation {a} vs {b}");
            }
            assert!((t.settling_time_s - m.settling_time_s).abs() < 0.3, "instance {k}: settling {} vs {}", t.settling_time_s, m.settling_time_s);
        }
    }
}

/// Damping is felt alike in both tiers: on the paper's Case 1 (proposed law, 60 s) 2 % damping
/// moves the tip extreme by about 2 % (more than 1 % asserted), and the two tiers agree on the
/// damped run within the tip target (0.3 %), as on the undamped one: a damping term missing or
/// doubled in one tier would leave them 1-2 % apart.
#[test]
fn damping_moves_the_tips_alike_in_both_tiers() {
    let num = Numerics {
        horizon_s: 60.0,
        ..Numerics::default()
    };
    let run = |zeta: f64| {
        let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
        inst.plant.zeta = zeta;
        let (k, _, _) =
            flexsweep::engine::simulate_kernel(&inst, &num, "cpu", "f64").expect("kernel");
        let t = flexsweep::truth::simulate_truth(&inst, &num, &Default::default(), 0)
            .expect("truth")
            .metrics;
        (k, t)
    };
    let (k0, t0) = run(0.0);
    let (k2, t2) = run(0.02);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(
        rel(t2.tip_min_m, t0.tip_min_m) > 1e-2,
        "2 % damping moved tip_min by under 1 %"
    );
    // The accuracy target on tips (0.3 %) in both runs.
    assert!(rel(k0.tip_min_m, t0.tip_min_m) < 3e-3);
    assert!(
        rel(k2.tip_min_m, t2.tip_min_m) < 3e-3,
        "damped: kernel {} vs truth {}",
        k2.tip_min_m,
        t2.tip_min_m
    );
}

/// The fd scheme has no damping: it refuses a damped instance, naming the key.
#[test]
fn fd_scheme_refuses_damping_by_name() {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.plant.zeta = 0.01;
    let num = Numerics {
        scheme: flexsweep::scheme::KernelScheme::Fd,
        horizon_s: 1.0,
        ..Numerics::default()
    };
    let err = flexsweep::scheme::plan_setup(&[inst], &num).expect_err("fd with damping");
    assert!(err.to_string().contains("plant.zeta"), "{err}");
}

/// A negative or too large damping ratio is an input error naming the field.
#[test]
fn damping_ratio_out_of_range_is_refused_by_name() {
    for zeta in [-0.01, 0.6, f64::NAN] {
        let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
        inst.plant.zeta = zeta;
        let err = inst.validate().expect_err("bad zeta");
        assert!(err.to_string().contains("plant.zeta"), "{err}");
    }
}
