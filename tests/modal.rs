//! The modal kernel scheme against theory and against the truth tier.
//!
//! - its closed-form modes against the frequency equation solved independently by the truth tier
//!   (and its Ih -> inf and pinned-free limits), and the mass-orthonormality of the shapes;
//! - second order in the step where the law is smooth (measured);
//! - the envelope theorem: without delay the proposed law never leaves, on tight envelopes;
//! - agreement with the converged truth tier on random instances like the sweeps';
//! - one verdict: max |e|/rho >= 1 exactly when a first violation is reported.

mod common;

use common::stamp;
use flexsweep::conform::{random_instance, random_plant};
use flexsweep::engine::{simulate_kernel, Backend, Precision};
use flexsweep::metrics::Metrics;
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::scheme::modal::modes::{
    deflection_shapes, elastic_frequencies, modes, modes_for_target, truncation_tail,
};
use flexsweep::scheme::prepare_batch;
use flexsweep::truth::{
    analytic_frequencies, clamped_free_frequencies, simulate_truth, TruthOptions,
};

/// The kernel's roots (its own well-scaled determinant, Illinois in clamped-free brackets) against
/// the truth tier's (a different 5x5 form, scanned and bisected): both solve the same equation,
/// so they agree to round-off amplified by the conditioning of a root, 1e-10 relative.
#[test]
fn modal_frequencies_solve_the_frequency_equation() {
    let mut rng = SplitMix64::new(5);
    let mut plants = vec![Plant::table1(), Plant::und()];
    plants.extend((0..8).map(|_| random_plant(&mut rng)));
    for pl in &plants {
        let a = analytic_frequencies(pl, 10);
        let m = elastic_frequencies(pl, 10);
        for (k, (x, y)) in a.iter().zip(&m).enumerate() {
            assert!(
                (x - y).abs() <= 1e-10 * x,
                "{pl:?} mode {}: truth {x} kernel {y}",
                k + 1
            );
        }
    }
    // Ih -> inf: the clamped-free beam; Ih = 0, r = 0: the pinned-free beam, beta l = 3.9266, 7.0686, 10.2102.
    let huge = Plant {
        ih: 1e14,
        ..Plant::table1()
    };
    for (x, y) in clamped_free_frequencies(&huge, 6)
        .iter()
        .zip(elastic_frequencies(&huge, 6))
    {
        assert!((x - y).abs() <= 1e-9 * x, "hub-clamped limit: {x} vs {y}");
    }
    let pf = Plant {
        ih: 0.0,
        r: 0.0,
        ..Plant::table1()
    };
    let scale = (pf.ei / (pf.rho_m * pf.l.powi(4))).sqrt();
    for (bl, w) in [3.926602, 7.068583, 10.210176]
        .iter()
        .zip(elastic_frequencies(&pf, 3))
    {
        // The literature's values carry 7 digits.
        assert!(
            (bl * bl * scale - w).abs() <= 2e-6 * w,
            "pinned-free: {} vs {w}",
            bl * bl * scale
        );
    }
}

/// Mass-orthonormality of the rigid and elastic modes, `Ih Theta_i Theta_j + 2 rho_m int Z_i Z_j dx
/// = delta_ij`, by a composite Simpson rule on 4000 intervals (error ~ (h sigma)^4 / 180 < 1e-10)
/// that shares nothing with the kernel's closed-form modal masses. Orthogonality to the rigid mode is
/// the conservation of angular momentum: an elastic mode carries none.
#[test]
fn modes_are_mass_orthonormal() {
    let mut rng = SplitMix64::new(9);
    for pl in [
        Plant::table1(),
        random_plant(&mut rng),
        random_plant(&mut rng),
    ] {
        let count = 8;
        let ms = modes(&pl, count);
        let n = 4000;
        let xs: Vec<f64> = (0..=n).map(|j| pl.l * j as f64 / n as f64).collect();
        let w = deflection_shapes(&pl, count, &xs);
        // Z_k(x) = W_k(x) + (x + r) Theta_k; the rigid mode has W = 0.
        let z = |k: usize, j: usize| if k == 0 { 0.0 } else { w[k - 1][j] } + (xs[j] + pl.r) * ms[k].theta;
        for a in 0..=count {
            for b in 0..=a {
                let mut integral = 0.0;
                for j in 0..=n {
                    let c = if j == 0 || j == n {
                        1.0
                    } else if j % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    integral += c * z(a, j) * z(b, j);
                }
                integral *= pl.l / n as f64 / 3.0;
                let m = pl.ih * ms[a].theta * ms[b].theta + 2.0 * pl.rho_m * integral;
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((m - want).abs() < 1e-9, "{pl:?}: <{a},{b}> = {m}");
            }
        }
        // The tip values the kernel uses are the shapes' tip values.
        for k in 1..=count {
            assert!((ms[k].w_tip - w[k - 1][n]).abs() < 1e-12 * ms[k].w_tip.abs().max(1e-3));
        }
    }
}

/// The automatic mode count follows its stated target: the truncation tail is monotone, and the
/// chosen count is the first to meet it.
#[test]
fn automatic_mode_count_meets_its_target() {
    let tail = truncation_tail(&Plant::table1());
    assert!(tail.windows(2).all(|w| w[1] < w[0]));
    let target = flexsweep::scheme::modal::MODE_TRUNCATION_TARGET;
    let m = modes_for_target(&Plant::table1(), target);
    assert!(
        tail[m] <= target && tail[m - 1] > target,
        "m = {m}, tail {tail:?}"
    );
}

fn paper_num(horizon: f64, dt: f64) -> Numerics {
    Numerics {
        horizon_s: horizon,
        dt: Some(dt),
        modes: Some(5),
        ..Numerics::default()
    }
}

/// Second order in the step where the law is smooth (Case 1 and PID Case 2, 40 s): successive
/// differences shrink by ~4 per halving. Measured ratios 3.99-4.01 on these quantities (table C of
/// docs/convergence.md); asserted in [3, 5.5] (an order between 1.6 and 2.5).
#[test]
fn modal_scheme_is_second_order_in_time() {
    for inst in [
        Instance::paper(1, "ppc", false).unwrap(),
        Instance::paper(2, "pid", false).unwrap(),
    ] {
        let runs: Vec<Metrics> = [0.08, 0.04, 0.02, 0.01]
            .iter()
            .map(|&dt| {
                simulate_kernel(&inst, &paper_num(40.0, dt), "cpu", "f64")
                    .unwrap()
                    .0
            })
            .collect();
        for name in ["theta_max_rad", "e_final_rad", "effort_tau_n2m2s"] {
            let v: Vec<f64> = runs.iter().map(|m| m.value(name).unwrap()).collect();
            let d1 = (v[0] - v[1]).abs();
            let d2 = (v[1] - v[2]).abs();
            let d3 = (v[2] - v[3]).abs();
            eprintln!(
                "{} {name}: differences {d1:.3e} {d2:.3e} {d3:.3e}, ratios {:.2} {:.2}",
                inst.law.name(),
                d1 / d2,
                d2 / d3
            );
            for r in [d1 / d2, d2 / d3] {
                assert!((3.0..=5.5).contains(&r), "{name}: ratio {r}");
            }
        }
    }
}

fn kernel_batch(insts: &[Instance], horizon: f64) -> Vec<Metrics> {
    let rows: Vec<(u32, Instance)> = insts.iter().map(|i| (0, *i)).collect();
    let batch = prepare_batch(
        &rows,
        &Numerics {
            horizon_s: horizon,
            ..Numerics::default()
        },
        &[],
    )
    .unwrap();
    Backend::Cpu
        .run(&batch, Precision::F64, &|_| {})
        .unwrap()
        .metrics
}

/// Random instances like the sweeps' (plants +-20 %, random gains, rho_inf 0.01-0.05, beta
/// 0.02-0.08, half of them with noise and delay, proposed law and PID), the default kernel (automatic
/// modes and step) against the truth tier, 60 s. Bounds: half of the acceptance bounds of the modal
/// kernel issue (max |e|/rho and theta_max 0.15 %, tips 0.3 %, first violation 0.09 s, settling
/// 0.3 s). The truth tier runs with 16 Hermite elements: at its default 8, secondary tip peaks
/// still move by up to 2e-3 (8 -> 16 elements), more than the kernel's own error. Tips are compared
/// where they are larger than 1 mm (a tip that never swings to one side has an extreme of
/// round-off size).
#[test]
fn default_kernel_matches_the_truth_tier_on_random_instances() {
    let mut rng = SplitMix64::new(42);
    let insts: Vec<Instance> = (0..14).map(|_| random_instance(&mut rng, false)).collect();
    let opts = TruthOptions {
        elements: 16,
        ..Default::default()
    };
    let truth: Vec<Metrics> = insts
        .iter()
        .map(|i| {
            simulate_truth(
                i,
                &Numerics {
                    horizon_s: 40.0,
                    ..Numerics::default()
                },
                &opts,
                0,
            )
            .unwrap()
            .metrics
        })
        .collect();
    let kernel = kernel_batch(&insts, 40.0);
    for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
        let rel = |name: &str| {
            let a = t.value(name).unwrap();
            ((m.value(name).unwrap() - a) / a).abs()
        };
        assert!(
            rel("max_e_over_rho") < 0.75e-3,
            "instance {k}: max_e_over_rho {}",
            rel("max_e_over_rho")
        );
        assert!(
            rel("theta_max_rad") < 0.75e-3,
            "instance {k}: theta_max {}",
            rel("theta_max_rad")
        );
        for tip in ["tip_min_m", "tip_max_m"] {
            if t.value(tip).unwrap().abs() > 1e-3 {
                assert!(rel(tip) < 1.5e-3, "instance {k}: {tip} {}", rel(tip));
            }
        }
        assert_eq!(
            t.first_violation_s.is_some(),
            m.first_violation_s.is_some(),
            "instance {k}: verdicts differ"
        );
        if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
            assert!(
                (a - b).abs() < 0.045,
                "instance {k}: first violation {a} vs {b}"
            );
        }
        assert!(
            (t.settling_time_s - m.settling_time_s).abs() < 0.15,
            "instance {k}: settling {} vs {}",
            t.settling_time_s,
            m.settling_time_s
        );
    }
}

/// The theorem (DESIGN.md §7): without delay the proposed law never leaves the envelope. On tight
/// envelopes (rho_inf 0.004-0.02, beta 0.08-0.25) the implicit barrier step keeps every run inside,
/// with no clamped sample, and its peak max |e|/rho matches the truth tier's within the acceptance
/// bound of 0.15 % (measured worst 8.9e-5 over 48 such instances at 80 s, docs/convergence.md).
#[test]
fn tight_envelopes_never_leave_and_match_the_truth_peak() {
    let mut rng = SplitMix64::new(77);
    let insts: Vec<Instance> = (0..10).map(|_| random_instance(&mut rng, true)).collect();
    let kernel = kernel_batch(&insts, 40.0);
    let mut close = 0;
    for (k, (inst, m)) in insts.iter().zip(&kernel).enumerate() {
        assert!(
            m.inside_envelope() && m.clamped_steps == 0,
            "instance {k} left: {m:?}"
        );
        close += (m.max_e_over_rho > 0.99) as usize;
        let t = simulate_truth(
            inst,
            &Numerics {
                horizon_s: 40.0,
                ..Numerics::default()
            },
            &TruthOptions::default(),
            0,
        )
        .unwrap()
        .metrics;
        let rel = ((m.max_e_over_rho - t.max_e_over_rho) / t.max_e_over_rho).abs();
        assert!(
            rel < 1.5e-3,
            "instance {k}: max |e|/rho {} vs truth {} ({rel:.2e})",
            m.max_e_over_rho,
            t.max_e_over_rho
        );
    }
    assert!(
        close >= 3,
        "the set must press against the barrier ({close} of 10 above 0.99)"
    );
}

stamp! {
    /// One verdict: on instances that stay, leave, and diverge, in each precision, max |e|/rho >= 1
    /// exactly when a first violation is recorded.
    fn max_ratio_and_first_violation_agree(backend, p) for cpu_f64, cpu_f32 {
        let mut rng = SplitMix64::new(3);
        let mut insts: Vec<Instance> = (0..24).map(|_| random_instance(&mut rng, false)).collect();
        // Delayed tight envelopes leave (the theorem needs no delay); weak gains leave too.
        for i in insts.iter_mut().take(8) {
            i.envelope.rho_inf = 0.005;
            i.envelope.beta = 0.3;
            i.und.torque_delay_s = 0.15;
        }
        let rows: Vec<(u32, Instance)> = insts.iter().map(|i| (0, *i)).collect();
        let batch = prepare_batch(&rows, &Numerics { horizon_s: 30.0, ..Numerics::default() }, &[]).unwrap();
        let mut left = 0;
        for m in backend.run(&batch, p, &|_| {}).unwrap().metrics {
            assert_eq!(m.max_e_over_rho >= 1.0, m.first_violation_s.is_some(), "{} {m:?}", p.name());
            left += m.first_violation_s.is_some() as usize;
        }
        assert!(left > 0, "{}: some instances must leave", p.name());
    }
}

/// The GPU runs each modal path class as its own batch: the classes must partition the batch,
/// every position in exactly one class, the class being the instance's own, and a selected
/// sub-batch must carry its rows and renumber its trajectory slots from 0.
#[test]
fn path_classes_partition_a_mixed_batch() {
    use flexsweep::scheme::modal::layout::PathClass;
    let instances = flexsweep::bench::bench_instances(12);
    let numerics = Numerics {
        horizon_s: 1.0,
        scheme: KernelScheme::Modal,
        ..Numerics::default()
    };
    let batch = flexsweep::scheme::prepare_batch(&instances, &numerics, &[1, 4, 7]).unwrap();
    let classes = batch.path_classes();
    // Every other bench instance has the paper's noise and delay: two classes.
    assert_eq!(classes.len(), 2, "{classes:?}");
    let mut seen = vec![0; batch.len()];
    let (pw, uw) = (batch.setup.param_count(), batch.setup.uparam_count());
    for (class, rows) in &classes {
        for &i in rows {
            seen[i] += 1;
            let own = PathClass::of(
                &batch.params[i * pw..(i + 1) * pw],
                &batch.uparams[i * uw..(i + 1) * uw],
            );
            assert_eq!(Some(own), *class);
        }
        let (sub, slots) = batch.select(rows);
        assert_eq!(sub.len(), rows.len());
        for (k, &i) in rows.iter().enumerate() {
            assert_eq!(
                sub.params[k * pw..(k + 1) * pw],
                batch.params[i * pw..(i + 1) * pw]
            );
            assert_eq!(sub.theta_d[k], batch.theta_d[i]);
        }
        // Captured positions 1, 4, 7 had slots 0, 1, 2: odd 1 and 7 (slots 0, 2) in one class, 4 in the other.
        let want: Vec<usize> = [(1, 0), (4, 1), (7, 2)]
            .iter()
            .filter(|(pos, _)| rows.contains(pos))
            .map(|&(_, s)| s)
            .collect();
        assert_eq!(slots, want);
        assert_eq!(sub.traj_count, want.len());
    }
    assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
}
