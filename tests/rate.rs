//! Issue 25 item 4: the rate sensor. The law's rate term (`k3 e_t`, PID's `kd e_t`) reads the
//! measured rate `e_t + und.rate_bias + r(t)`, `r` the seeded rate noise (the angle noise's knot
//! model on a stream of its own). Checked here: the default kernel against the converged truth
//! tier, which evaluates the law on the measured rate in its own code; the static equilibrium a
//! constant bias leaves (proposed law) and removes (PID); the FD scheme's refusal. Bit identity of
//! the lanes and the GPU with the mirror on rate-sensing instances: the conformance set of
//! `tests/lanes.rs` and `tests/gpu.rs` draws them (`conform::conformance_instances`).

mod common;

use common::stamp;
use flexsweep::metrics::Metrics;
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;

/// The accuracy targets of the issue, relative: max |e|/rho 0.15 %, tips 0.3 % (where the
/// reference `b`'s is larger than 1 mm), theta_max 0.15 % (as `tests/delay.rs`). The worst name
/// and deviation in units of its target on success, the first one beyond it otherwise.
fn within_targets(a: &Metrics, b: &Metrics) -> Result<(&'static str, f64), String> {
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-12);
    let mut worst = ("", 0.0);
    for (name, x, y, tol) in [
        ("max_e_over_rho", a.max_e_over_rho, b.max_e_over_rho, 1.5e-3),
        ("tip_max_m", a.tip_max_m, b.tip_max_m, 3e-3),
        ("tip_min_m", a.tip_min_m, b.tip_min_m, 3e-3),
        ("theta_max_rad", a.theta_max_rad, b.theta_max_rad, 1.5e-3),
    ] {
        if name.starts_with("tip") && y.abs() <= 1e-3 {
            continue;
        }
        let r = rel(x, y) / tol;
        if r > 1.0 {
            return Err(format!("{name}: {x} against {y} (rel {:.2e})", rel(x, y)));
        }
        if r > worst.1 {
            worst = (name, r);
        }
    }
    Ok(worst)
}

/// Instances like the sweeps' (plants +-20 %, both laws with random gains, rho_inf 0.01-0.05,
/// beta 0.02-0.08) with a rate sensor: by thirds a bias alone (uniform over +-1e-3 rad/s), noise
/// alone (std uniform over [2e-4, 1e-3] rad/s, knots 0.05-0.3 s apart) and both; the angle noise
/// on half of them and a torque delay (0-0.2 s) on a quarter.
fn random_rate_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = SplitMix64::new(seed);
    (0..count)
        .map(|k| {
            let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
            for x in [
                &mut inst.plant.l,
                &mut inst.plant.ei,
                &mut inst.plant.rho_m,
                &mut inst.plant.ih,
            ] {
                *x *= rng.uniform(0.8, 1.2);
            }
            let law = LawKind::random(&mut rng);
            inst.law = flexsweep::conform::random_law(&mut rng, law);
            inst.envelope.rho_inf = rng.uniform(0.01, 0.05);
            inst.envelope.beta = rng.uniform(0.02, 0.08);
            let und = &mut inst.und;
            und.noise.random_interval_s = rng.uniform(0.05, 0.3);
            und.noise.seed = k as u32 + 7;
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
            inst
        })
        .collect()
}

const RANDOM_HORIZON_S: f64 = 30.0;

/// The truth tier (16 Hermite elements, as `tests/delay.rs`) on [`random_rate_instances`]. Seed
/// 2505: under seed 2504 one instance had its 3.5 mm tip peak at 0.9997 of the tip target, and at
/// 0.945 of it without the rate sensor (a 0.17 s delay: the kernel's own accuracy there, which
/// `tests/delay.rs` covers), a margin any change of the plant model would tip over.
fn random_rate_truth() -> &'static (Vec<Instance>, Vec<Metrics>) {
    static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
    TRUTH.get_or_init(|| {
        use rayon::prelude::*;
        let insts = random_rate_instances(9, 2505);
        let opts = flexsweep::truth::TruthOptions {
            elements: 16,
            ..Default::default()
        };
        let truth = insts
            .par_iter()
            .enumerate()
            .map(|(k, i)| {
                flexsweep::truth::simulate_truth(i, &numerics(), &opts, k as u32)
                    .expect("truth run")
                    .metrics
            })
            .collect();
        (insts, truth)
    })
}

fn numerics() -> Numerics {
    Numerics {
        horizon_s: RANDOM_HORIZON_S,
        ..Numerics::default()
    }
}

/// The default kernel's metrics of `insts` (one batch, ids = positions) on `backend`.
fn kernel(
    insts: &[Instance],
    backend: &flexsweep::engine::Backend,
    p: flexsweep::engine::Precision,
) -> Vec<Metrics> {
    let rows: Vec<(u32, Instance)> = insts
        .iter()
        .enumerate()
        .map(|(k, i)| (k as u32, *i))
        .collect();
    let batch = flexsweep::scheme::prepare_batch(&rows, &numerics(), &[]).expect("batch");
    backend.run(&batch, p, &|_| {}).expect("kernel run").metrics
}

stamp! {
    /// The default kernel against the converged truth tier on [`random_rate_instances`]: every
    /// metric within the targets (max |e|/rho and theta_max 0.15 %, tips 0.3 % where larger
    /// than 1 mm; the kernel's accuracy targets of docs/convergence.md) and no verdict differs, in
    /// f64 and in f32 (measured, both: max |e|/rho within 1e-5, tips within 0.09 of their target).
    /// The rate sensor matters at these targets: the kernel without it misses them on most
    /// instances (else this test could not see a kernel that ignored the measured rate).
    fn the_default_kernel_matches_the_truth_with_a_rate_sensor(backend, precision) for cpu_f64, cpu_f32, gpu_f64, gpu_f32 {
        let (insts, truth) = random_rate_truth();
        let with = kernel(insts, &backend, precision);
        let exact: Vec<Instance> = insts
            .iter()
            .map(|i| Instance { und: Und { rate_bias: 0.0, rate_noise_std: 0.0, ..i.und }, ..*i })
            .collect();
        let without = kernel(&exact, &backend, precision);
        let mut missed = 0;
        for (k, (t, m)) in truth.iter().zip(&with).enumerate() {
            let u = &insts[k].und;
            let worst = within_targets(m, t).unwrap_or_else(|e| {
                panic!("instance {k} (bias {:.2e}, std {:.2e}): {e}", u.rate_bias, u.rate_noise_std)
            });
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
            eprintln!(
                "instance {k} ({}, bias {:+.2e} rad/s, std {:.2e} rad/s): max|e|/rho {:.4}, rel {:.1e}; theta_max rel {:.1e}; worst {} at {:.3} of its target",
                insts[k].law.name(), u.rate_bias, u.rate_noise_std, t.max_e_over_rho,
                rel(m.max_e_over_rho, t.max_e_over_rho), rel(m.theta_max_rad, t.theta_max_rad), worst.0, worst.1
            );
            assert_eq!(
                t.first_violation_s.is_some(),
                m.first_violation_s.is_some(),
                "instance {k}: verdicts differ"
            );
            missed += within_targets(&without[k], t).is_err() as usize;
        }
        eprintln!("without the rate sensor {missed} of {} instances miss the targets", insts.len());
        assert!(missed * 3 >= insts.len() * 2, "only {missed} instances feel the rate sensor");
    }
}

/// `k1 e + k2 rho eps(e) / (rho^2 - e^2) = -k3 b` for `e` (bisection on the increasing left side).
fn ppc_equilibrium(g: &PpcGains, rho: f64, b: f64) -> f64 {
    let lhs = |e: f64| {
        let u: f64 = e / rho;
        g.k1 * e + g.k2 * rho * u.atanh() / (rho * rho - e * e)
    };
    let (mut lo, mut hi) = (-rho * (1.0 - 1e-12), rho * (1.0 - 1e-12));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if lhs(mid) + g.k3 * b > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Case 1 on a near-rigid plant (EI x 1e3: the first mode at ~30x the paper's) with a constant
/// rate bias `b`, law `law`, no other UND.
fn biased(law: &str, b: f64) -> Instance {
    let mut inst = Instance::paper(1, law, false).expect("paper preset");
    inst.plant.ei *= 1e3;
    inst.und.rate_bias = b;
    inst
}

stamp! {
    /// A constant bias b is a constant torque `-k3 b` (PID: `-kd b`) at rest. The proposed law has
    /// no integral: the hub settles where `k1 e + k2 rho eps / (rho^2 - e^2) = -k3 b` at rho =
    /// rho_inf (the torque and, with the craft at rest, the tip force vanish): e_final equals that
    /// root to 1e-3 of itself after 400 s (the slowest closed-loop pole, -0.048/s, leaves e^-19 of
    /// the initial error; rho is within 1.2e-9 of rho_inf; measured 2e-5), and without the bias
    /// e_final is below 1e-3 of that shift. PID's integral absorbs the bias: its law is linear, so
    /// the bias's share of e_final is e_final(b) - e_final(0), which after 1000 s (slowest poles
    /// -0.0114/s: e^-11.4) is below 1e-3 of the offset `kd b / kp` a PD law would keep.
    fn a_constant_bias_moves_the_equilibrium_as_the_law_predicts(backend, precision) for cpu_f64 {
        let run = |inst: &Instance, horizon_s: f64| {
            let num = Numerics { horizon_s, ..Numerics::default() };
            flexsweep::engine::simulate_kernel(inst, &num, backend.name(), precision.name())
                .expect("kernel run")
                .0
                .e_final_rad
        };
        let mut shift = 0.0f64;
        let pid0 = run(&biased("pid", 0.0), 1000.0);
        for b in [1e-3, -4e-4] {
            let inst = biased("ppc", b);
            let Law::Ppc(g) = inst.law else { unreachable!() };
            let want = ppc_equilibrium(&g, inst.envelope.rho_inf, b);
            let got = run(&inst, 400.0);
            eprintln!("ppc, b = {b:e}: e_final {got:e}, equilibrium {want:e}, rel {:.2e}", (got - want).abs() / want.abs());
            assert!(want.signum() == -b.signum() && want.abs() > 1e-5, "{want}");
            assert!((got - want).abs() < 1e-3 * want.abs(), "ppc, b = {b}: e_final {got} vs {want}");
            shift = shift.max(want.abs());
            let pid = biased("pid", b);
            let Law::Pid(g) = pid.law else { unreachable!() };
            let pd_offset = g.kd * b / g.kp;
            let share = run(&pid, 1000.0) - pid0;
            eprintln!("pid, b = {b:e}: the bias's share of e_final {share:e}, PD offset {pd_offset:e}");
            assert!(share.abs() < 1e-3 * pd_offset.abs(), "pid, b = {b}: share {share}, PD offset {pd_offset}");
        }
        let zero = run(&biased("ppc", 0.0), 400.0);
        assert!(zero.abs() < 1e-3 * shift, "unbiased e_final {zero}");
    }
}

/// The FD scheme models no rate sensor: an instance with a bias or rate noise is refused, naming
/// it, and one without runs as before.
#[test]
fn the_fd_scheme_refuses_a_rate_sensor() {
    let num = Numerics {
        scheme: KernelScheme::Fd,
        horizon_s: 1.0,
        ..Numerics::default()
    };
    let plain = Instance::paper(1, "ppc", false).expect("paper preset");
    for und in [
        Und {
            rate_bias: 1e-4,
            ..Und::default()
        },
        Und {
            rate_noise_std: 1e-4,
            ..Und::default()
        },
    ] {
        let insts = [plain, Instance { und, ..plain }];
        let e = flexsweep::scheme::plan_setup(&insts, &num).unwrap_err();
        let text = e.to_string();
        assert!(
            text.starts_with("instance 1: und.rate_") && text.contains("modal kernel only"),
            "{e}"
        );
    }
    flexsweep::scheme::plan_setup(&[plain], &num).expect("no rate sensor: planned");
}
