//! Issue 25 item 1: actuator limits, `act.tau_max_nm` (saturation) and `act.tau_rate_max_nm_s`
//! (slew rate). The kernel clamps the end-of-step torque of its implicit solve
//! (`kernels::modal::limit_torque`: exact for the saturated law, whose limited root is the
//! clamped unlimited one); the truth tier saturates the command at every stage and carries the
//! slew-limited torque as a state (`truth::integrate`, `Loop::actuate`), written apart.

mod common;

use common::stamp;
use common::targets::{truth16, within_targets};
use flexsweep::conform::draw_law_envelope_noise;
use flexsweep::metrics::Metrics;
use flexsweep::params::*;

const HORIZON_S: f64 = 30.0;

/// Instances like those of the sweeps with a torque limit over [5, 50] N m, a slew-rate limit
/// over [2, 50] N m/s on every third: plants +-20 %, both laws with random gains, angle noise on
/// half, a torque delay over [0, 0.3] s on a third.
fn limited_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|k| {
            let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
            inst.plant = flexsweep::conform::random_plant(&mut rng);
            draw_law_envelope_noise(&mut rng, &mut inst);
            if rng.chance(0.33) {
                inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
            }
            inst.act.tau_max_nm = rng.uniform(5.0, 50.0);
            if k % 3 == 2 {
                inst.act.tau_rate_max_nm_s = rng.uniform(2.0, 50.0);
            }
            inst
        })
        .collect()
}

/// The 16-element truth (as the delay and damping tests) on [`limited_instances`], once.
fn limited_truth() -> &'static (Vec<Instance>, Vec<Metrics>) {
    static TRUTH: std::sync::OnceLock<(Vec<Instance>, Vec<Metrics>)> = std::sync::OnceLock::new();
    TRUTH.get_or_init(|| {
        let insts = limited_instances(9, 2513);
        let truth = truth16(&insts, HORIZON_S);
        (insts, truth)
    })
}

stamp! {
    /// The default kernel (automatic step: 2.5 ms, as the batch has slew-rate limits) against
    /// the converged truth on limited instances: no verdict differs, and the targets
    /// hold (max |e|/rho and theta_max 0.15 %, tips 0.3 % where larger than 1 mm, first violation
    /// 0.09 s, settling 0.3 s, time in saturation 0.1 s). Measured on the 48 instances of
    /// `examples/actuator_convergence.rs`: at most a third of each (docs/actuator.md).
    fn the_default_kernel_matches_the_truth_with_actuator_limits(backend, precision) for cpu_f64, gpu_f64, gpu_f32 {
        let (insts, truth) = limited_truth();
        let rows: Vec<(u32, Instance)> = insts.iter().enumerate().map(|(k, i)| (k as u32, *i)).collect();
        let num = Numerics { horizon_s: HORIZON_S, ..Numerics::default() };
        let batch = flexsweep::scheme::prepare_batch(&rows, &num, &[]).expect("batch");
        assert_eq!(batch.setup.dt, flexsweep::scheme::modal::prepare::RATE_LIMIT_DT);
        let kernel = backend.run(&batch, precision, &|_| {}).expect("kernel run").metrics;
        for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
            assert!(t.tau_saturated_s > 0.0 || k % 3 != 2, "instance {k}: its limits never bind");
            within_targets(m, t, 1.0).unwrap_or_else(|e| panic!("instance {k}: {e}"));
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            if let (Some(a), Some(b)) = (t.first_violation_s, m.first_violation_s) {
                assert!((a - b).abs() < 0.09, "instance {k}: first violation {a} vs {b}");
            }
            assert!((t.settling_time_s - m.settling_time_s).abs() < 0.3, "instance {k}: settling {} vs {}", t.settling_time_s, m.settling_time_s);
            assert!((t.tau_saturated_s - m.tau_saturated_s).abs() < 0.1, "instance {k}: saturated {} vs {}", t.tau_saturated_s, m.tau_saturated_s);
        }
    }
}

/// What the limits promise, on the paper's Case 1 (its unlimited command starts at 10.65 N m):
/// with 8 N m and 2 N m/s the applied torque never exceeds 8 N m, never slews faster than
/// 2 N m/s between samples, starts from rest (0 N m), and its recorded peak is the limit itself.
/// Regression: the parabolic peak refinement put the peak of the flat top at 8.0075 N m.
#[test]
fn the_applied_torque_keeps_its_limits_and_its_peak_is_the_limit() {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.act = Actuator {
        tau_max_nm: 8.0,
        tau_rate_max_nm_s: 2.0,
        ..Actuator::default()
    };
    let num = Numerics {
        horizon_s: 20.0,
        sample_interval_s: 0.01,
        ..Numerics::default()
    };
    let (m, traj, _) =
        flexsweep::engine::simulate_kernel(&inst, &num, "cpu", "f64").expect("kernel run");
    let tau = 6; // TRAJ_COLUMNS: t, theta, omega, e, rho, w_tip, tau, f
    assert_eq!(traj[0][tau], 0.0, "the actuator starts from rest");
    for w in traj.windows(2) {
        let dt = w[1][0] - w[0][0];
        assert!(w[1][tau].abs() <= 8.0, "|tau| {} above 8 N m", w[1][tau]);
        // Round-off of a sum of slews: 1e-9 N m.
        assert!(
            (w[1][tau] - w[0][tau]).abs() <= 2.0 * dt + 1e-9,
            "slew at t = {}",
            w[1][0]
        );
    }
    assert_eq!(m.tau_max_nm, 8.0, "the peak of a saturated torque");
    assert!(
        m.tau_saturated_s > 5.0,
        "limited for {} s",
        m.tau_saturated_s
    );
    let t = flexsweep::truth::simulate_truth(&inst, &num, &Default::default(), 0)
        .expect("truth run")
        .metrics;
    assert_eq!(t.tau_max_nm, 8.0, "the truth's peak of a saturated torque");
}

/// Without limits (the default, `inf`) nothing changes; a zero, negative or NaN limit is an
/// input error naming the field; the fd scheme refuses limits by name.
#[test]
fn limits_are_validated_and_the_fd_scheme_refuses_them() {
    assert!(!Actuator::default().limited());
    for (tau, rate, field) in [
        (0.0, f64::INFINITY, "act.tau_max_nm"),
        (-1.0, f64::INFINITY, "act.tau_max_nm"),
        (f64::INFINITY, f64::NAN, "act.tau_rate_max_nm_s"),
    ] {
        let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
        inst.act = Actuator {
            tau_max_nm: tau,
            tau_rate_max_nm_s: rate,
            ..Actuator::default()
        };
        let err = inst.validate().expect_err("bad limit");
        assert!(err.to_string().contains(field), "{err}");
    }
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.act.tau_max_nm = 10.0;
    let num = Numerics {
        scheme: flexsweep::scheme::KernelScheme::Fd,
        horizon_s: 1.0,
        ..Numerics::default()
    };
    let err = flexsweep::scheme::plan_setup(&[inst], &num).expect_err("fd with limits");
    assert!(err.to_string().contains("act.tau_max_nm"), "{err}");
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.act.f_max_n = 0.1;
    let err = flexsweep::scheme::plan_setup(&[inst], &num).expect_err("fd with a force limit");
    assert!(err.to_string().contains("act.f_max_n"), "{err}");
    inst.act.f_max_n = -0.1;
    assert!(inst
        .validate()
        .unwrap_err()
        .to_string()
        .contains("act.f_max_n"));
}

/// Proposed-law instances like those of the sweeps (plants +-20 %, random gains, angle noise on
/// half, a torque delay over [0, 0.3] s on a third) with a tip-force limit over [0.02, 0.5] N:
/// their unlimited tip forces peak at 0.1-1 N, so half of them or more saturate.
fn force_limited_instances(count: usize, seed: u64) -> Vec<Instance> {
    let mut rng = flexsweep::sampling::SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
            inst.plant = flexsweep::conform::random_plant(&mut rng);
            draw_law_envelope_noise(&mut rng, &mut inst);
            inst.law = flexsweep::conform::random_law(&mut rng, LawKind::Ppc);
            if rng.chance(0.33) {
                inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
            }
            inst.act.f_max_n = rng.uniform(0.02, 0.5);
            inst
        })
        .collect()
}

stamp! {
    /// The default kernel (automatic step: 0.01 s, as the batch has tip-force limits) against
    /// the converged truth with tip-force limits: no verdict differs, the targets hold,
    /// and the time in saturation of the tip force is within 0.1 s (measured on the 24 instances
    /// of `examples/actuator_convergence.rs`, seed 93: tips 5.7e-4, 0.039 s). Half of the
    /// instances or more saturate for over 0.5 s, so a kernel that ignored the limit is seen.
    fn the_default_kernel_matches_the_truth_with_a_tip_force_limit(backend, precision) for cpu_f64, gpu_f64, gpu_f32 {
        let insts = force_limited_instances(8, 2531);
        let truth = truth16(&insts, HORIZON_S);
        let rows: Vec<(u32, Instance)> = insts.iter().enumerate().map(|(k, i)| (k as u32, *i)).collect();
        let num = Numerics { horizon_s: HORIZON_S, ..Numerics::default() };
        let batch = flexsweep::scheme::prepare_batch(&rows, &num, &[]).expect("batch");
        assert_eq!(batch.setup.dt, flexsweep::scheme::modal::prepare::FORCE_LIMIT_DT);
        let kernel = backend.run(&batch, precision, &|_| {}).expect("kernel run").metrics;
        let mut saturated = 0;
        for (k, (t, m)) in truth.iter().zip(&kernel).enumerate() {
            within_targets(m, t, 1.0).unwrap_or_else(|e| panic!("instance {k}: {e}"));
            assert_eq!(t.first_violation_s.is_some(), m.first_violation_s.is_some(), "instance {k}: verdicts differ");
            assert!((t.f_saturated_s - m.f_saturated_s).abs() < 0.1, "instance {k}: saturated {} vs {}", t.f_saturated_s, m.f_saturated_s);
            // (The limit as the kernel's precision holds it: f32 rounds it by up to 6e-8.)
            assert!(m.f_max_n <= insts[k].act.f_max_n * (1.0 + 1e-7), "instance {k}: f_max {} above its limit", m.f_max_n);
            eprintln!("instance {k}: limit {:.3} N, saturated {:.2} s", insts[k].act.f_max_n, t.f_saturated_s);
            saturated += (t.f_saturated_s > 0.5) as usize;
        }
        assert!(saturated * 2 >= insts.len(), "only {saturated} instances saturate");
    }
}

/// What the tip-force limit promises, on the paper's Case 1 (its unlimited tip force peaks at
/// 0.17 N): with 0.05 N the applied force never exceeds it, its recorded peak is the limit
/// itself on both tiers, and it saturates for a while. Regression: the parabolic refinement put
/// the flat top's peak at 1.0005 times a 0.01 N limit.
#[test]
fn the_tip_force_keeps_its_limit_and_its_peak_is_the_limit() {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.act.f_max_n = 0.05;
    let num = Numerics {
        horizon_s: 20.0,
        sample_interval_s: 0.01,
        ..Numerics::default()
    };
    let (m, traj, _) =
        flexsweep::engine::simulate_kernel(&inst, &num, "cpu", "f64").expect("kernel run");
    let f = 7; // TRAJ_COLUMNS: t, theta, omega, e, rho, w_tip, tau, f
    assert!(traj.iter().all(|r| r[f].abs() <= 0.05), "|f| above 0.05 N");
    assert_eq!(m.f_max_n, 0.05, "the peak of a saturated tip force");
    assert!(m.f_saturated_s > 1.0, "limited for {} s", m.f_saturated_s);
    let t = flexsweep::truth::simulate_truth(&inst, &num, &Default::default(), 0)
        .expect("truth run")
        .metrics;
    assert_eq!(t.f_max_n, 0.05, "the truth's peak of a saturated tip force");
    assert!((t.f_saturated_s - m.f_saturated_s).abs() < 0.1);
}

/// `sweeps/actuator_sizing.toml` answers "the smallest torque limit that keeps every plant
/// inside" (its `summary.md`, "By `act.tau_max_nm`"), and the truth tier confirms the answer on
/// the instances that decide it: the worst plant at that limit stays inside, the worst at the
/// limit below it leaves.
#[test]
fn the_actuator_sizing_answer_holds_on_the_truth_tier() {
    let bin = env!("CARGO_BIN_EXE_flexsweep");
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("sizing");
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/actuator_sizing.toml");
    let run = |args: &[&std::ffi::OsStr]| {
        let o = std::process::Command::new(bin).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[
        "run".as_ref(),
        file.as_os_str(),
        "--backend".as_ref(),
        "cpu".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let mut rdr = csv::Reader::from_path(out.join("metrics.csv")).unwrap();
    let h = rdr.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (ci, ct, cm, cf) = (
        col("instance"),
        col("act.tau_max_nm"),
        col("max_e_over_rho"),
        col("first_violation_s"),
    );
    // Per limit: (all inside, worst max |e|/rho, its instance).
    let mut by: Vec<(f64, bool, f64, String)> = Vec::new();
    for r in rdr.records() {
        let r = r.unwrap();
        let (t, m) = (r[ct].parse::<f64>().unwrap(), r[cm].parse::<f64>().unwrap());
        let k = match by.iter().position(|b| b.0 == t) {
            Some(k) => k,
            None => {
                by.push((t, true, f64::NEG_INFINITY, String::new()));
                by.len() - 1
            }
        };
        by[k].1 &= r[cf].is_empty();
        if m > by[k].2 {
            (by[k].2, by[k].3) = (m, r[ci].to_string());
        }
    }
    by.sort_by(|a, b| a.0.total_cmp(&b.0));
    let at = by
        .iter()
        .position(|b| b.1)
        .expect("some limit keeps every plant inside");
    assert!(
        at > 0,
        "even the smallest limit keeps every plant inside: the axis shows nothing"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains(&format!(
            "the first such value in the table: **{}**",
            by[at].0
        )),
        "{summary}"
    );
    let truth_leaves = |id: &str| {
        let dir = d.path().join(format!("truth-{id}"));
        run(&[
            "simulate".as_ref(),
            "--from".as_ref(),
            out.as_os_str(),
            "--instance".as_ref(),
            id.as_ref(),
            "--out".as_ref(),
            dir.as_os_str(),
        ]);
        let mut r = csv::Reader::from_path(dir.join("metrics.csv")).unwrap();
        let h = r.headers().unwrap().clone();
        let c = h.iter().position(|x| x == "first_violation_s").unwrap();
        !r.records().next().unwrap().unwrap()[c].is_empty()
    };
    assert!(
        !truth_leaves(&by[at].3),
        "the worst plant at {} N m leaves on the truth tier",
        by[at].0
    );
    assert!(
        truth_leaves(&by[at - 1].3),
        "the worst plant at {} N m stays inside on the truth tier",
        by[at - 1].0
    );
}

/// The truth tier converges in its step with saturated inputs (the clamps are kinks of its
/// right-hand side, located by its error control): on Case 1 with a 0.05 N tip-force limit and a
/// 10 N m torque limit, halving the sub-step cap (omega_dt 0.25 -> 0.125) moves max |e|/rho and
/// theta_max by < 1e-6 relative, the tips by < 1e-5 and the times in saturation by < 1e-3 s, each
/// far below what the kernel is held to (measured: 1e-11, 5e-10, 2e-4 s; the last is the sample
/// grid's, which follows the cap).
#[test]
fn the_truth_tier_converges_in_its_step_with_saturated_inputs() {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.act.f_max_n = 0.05;
    inst.act.tau_max_nm = 10.0;
    let num = Numerics {
        horizon_s: 20.0,
        ..Numerics::default()
    };
    let run = |omega_dt: f64| {
        let opts = flexsweep::truth::TruthOptions {
            omega_dt,
            ..Default::default()
        };
        flexsweep::truth::simulate_truth(&inst, &num, &opts, 0)
            .expect("truth run")
            .metrics
    };
    let (a, b) = (run(0.25), run(0.125));
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    eprintln!(
        "e/rho {:.1e} theta {:.1e} tips {:.1e} {:.1e} sat {:.1e} {:.1e}",
        rel(a.max_e_over_rho, b.max_e_over_rho),
        rel(a.theta_max_rad, b.theta_max_rad),
        rel(a.tip_max_m, b.tip_max_m),
        rel(a.tip_min_m, b.tip_min_m),
        (a.tau_saturated_s - b.tau_saturated_s).abs(),
        (a.f_saturated_s - b.f_saturated_s).abs()
    );
    assert!(
        a.f_saturated_s > 1.0 && a.tau_saturated_s > 0.1,
        "both limits bind"
    );
    assert!(rel(a.max_e_over_rho, b.max_e_over_rho) < 1e-6);
    assert!(rel(a.theta_max_rad, b.theta_max_rad) < 1e-6);
    assert!(rel(a.tip_max_m, b.tip_max_m) < 1e-5 && rel(a.tip_min_m, b.tip_min_m) < 1e-5);
    assert!((a.tau_saturated_s - b.tau_saturated_s).abs() < 1e-3);
    assert!((a.f_saturated_s - b.f_saturated_s).abs() < 1e-3);
}
