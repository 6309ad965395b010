//! The truth tier (Hermite FEM + RK4) validated against theory, part 2 (part 1, step convergence
//! and balance laws, is `tests/truth.rs`): the closed-form initial torque of DESIGN.md §3, the
//! barrier rule of §2 on a trajectory forced out of the envelope (also on the kernel tier), a
//! regression check on the paper's claim 3, and the error-controlled sub-steps: tight envelopes
//! stay inside (DESIGN.md §7) and converge in the tolerance; a user `dt` is honoured.
//!
//! Every tolerance says where it comes from.

mod common;

use common::stamp;
use common::truth::{metric_list, paper, truth, EPS};
use flexsweep::engine::simulate_kernel;
use flexsweep::kernels::shared::control::ppc_initial_torque_closed_form;
use flexsweep::metrics::Metrics;
use flexsweep::params::{Instance, Law, Numerics, PpcGains};
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::{simulate_truth, FemModel, TruthOptions, TRUTH_OMEGA_DT};

// ---------------------------------------------------------------------------------------------
// 3. tau(0)
// ---------------------------------------------------------------------------------------------

#[test]
fn initial_torque_is_the_closed_form() {
    // DESIGN.md §3: tau(0) = 0.5 k1 + k2 rho_0 |eps_0| / (rho_0^2 - 0.25), eps_0 = atanh(-0.5/0.6),
    // with Table 1's gains written out here.
    for (case, k1, k2) in [(1u32, 20.0f64, 0.1f64), (2, 25.0, 0.1)] {
        let rho0 = 0.6f64;
        let eps0 = (-0.5f64 / 0.6).atanh();
        let want = 0.5 * k1 + k2 * rho0 * eps0.abs() / (rho0 * rho0 - 0.25);
        let inst = paper(case, "ppc", false);
        let run = truth(
            &inst,
            &Numerics {
                horizon_s: 1.0,
                ..Numerics::default()
            },
        );
        let row = run.trajectory[0];
        assert_eq!(
            (row[0], row[1], row[2], row[5]),
            (0.0, 0.0, 0.0, 0.0),
            "starts at rest, undeformed"
        );
        assert_eq!(row[3], -0.5);
        assert_eq!(row[7], 0.0, "f(0) = -k4 z_t(l) = 0 at rest");
        // Round-off: the code's atanh is a series accurate to ~1e-14 relative (its unit test), the
        // rest a few operations: 1e-13 relative.
        let got = row[6];
        eprintln!("case {case}: tau(0) = {got:.15} N m, closed form {want:.15}");
        assert!(
            (got - want).abs() <= 1e-13 * want,
            "case {case}: tau(0) = {got} vs {want}"
        );
        let lib = ppc_initial_torque_closed_form(k1, k2, rho0, 0.5);
        assert!(
            (lib - want).abs() <= 1e-14 * want,
            "case {case}: control::ppc_initial_torque_closed_form = {lib} vs {want}"
        );
        // Under UND the applied torque is delayed: tau(0) = 0 exactly.
        let und = truth(
            &paper(case, "ppc", true),
            &Numerics {
                horizon_s: 1.0,
                ..Numerics::default()
            },
        );
        assert_eq!(
            und.trajectory[0][6], 0.0,
            "UND: delayed torque is 0 at t = 0"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Barrier rule on a trajectory forced out of the envelope
// ---------------------------------------------------------------------------------------------

/// Tiny gains: the hub barely moves, e stays ~ -0.5 while rho(t) decays through 0.5 at
/// t* = ln((rho_0 - rho_inf) / (0.5 - rho_inf)) / beta = 3.7848 s.
fn forced_out() -> Instance {
    let mut inst = paper(1, "ppc", false);
    inst.law = Law::Ppc(PpcGains {
        k1: 1e-6,
        k2: 1e-9,
        k3: 0.0,
        k4: 0.0,
    });
    inst
}

/// The analytic crossing time and |rho'(t*)|.
fn t_star(inst: &Instance) -> (f64, f64) {
    let env = inst.envelope;
    let ts = ((env.rho_0 - env.rho_inf) / (env.theta_d - env.rho_inf)).ln() / env.beta;
    (ts, env.beta * (env.theta_d - env.rho_inf))
}

/// Checks the barrier metrics of a run of step `dt` over `horizon`. `shift` bounds how far the
/// small motion (and the precision of rho) moves the crossing away from t*.
fn check_forced_out(label: &str, m: &Metrics, dt: f64, horizon: f64, t_s: f64, shift: f64) {
    eprintln!(
        "{label}: dt {dt:.4e}: first violation {:?} (t* = {t_s:.9}), violation time {:.6} (T - t* = {:.6}), clamped {} ((T - t*)/dt = {:.1}), max e/rho {:.4}",
        m.first_violation_s,
        m.violation_time_s,
        horizon - t_s,
        m.clamped_steps,
        (horizon - t_s) / dt,
        m.max_e_over_rho
    );
    assert!(
        !m.diverged && m.diverged_at_s.is_none(),
        "{label}: a violation is a result, not a divergence"
    );
    for (name, x) in metric_list(m) {
        assert!(x.is_finite(), "{label}: {name} = {x}");
    }
    let fv = m
        .first_violation_s
        .unwrap_or_else(|| panic!("{label}: no violation recorded"));
    // The recorded crossing interpolates |e| - rho linearly between samples: error <=
    // dt^2 max|rho''| / (8 |rho'|) (< 1e-7 s here), plus the shift of the crossing itself.
    // rho'' = beta |rho'|, so the bound is dt^2 beta / 8.
    let interp = dt * dt * forced_out().envelope.beta / 8.0;
    assert!(
        (fv - t_s).abs() <= shift + interp + 1e-9,
        "{label}: first violation {fv} vs t* {t_s} (allowed {:e})",
        shift + interp
    );
    // Violation time: samples from the first one at or after the crossing to T, trapezoid
    // weights: T - t_first + dt/2 with t_first in [t_v, t_v + dt): within dt/2 of T - t_v.
    let want = horizon - t_s;
    assert!(
        (m.violation_time_s - want).abs() <= 0.5 * dt + shift + 1e-9,
        "{label}: violation time {} vs {want}",
        m.violation_time_s
    );
    // Clamped samples: every sample from the clamp onset (|e_m| / rho >= 1 - delta: delta 1e-6 makes
    // it 2e-5 s before the crossing, a fraction of a step) to T: (T - t*) / dt + 1 within 2 (the
    // rounding at both ends plus the onset's fraction of a step).
    let want_c = want / dt + 1.0;
    assert!(
        (m.clamped_steps as f64 - want_c).abs() <= 2.0 + shift / dt,
        "{label}: clamped steps {} vs {want_c}",
        m.clamped_steps
    );
    assert!(m.max_e_over_rho > 1.0);
}

#[test]
fn barrier_rule_on_a_trajectory_forced_out_of_the_envelope() {
    let inst = forced_out();
    let horizon = 20.0; // rho(20) = 0.233: well outside by then; 20 s keeps the run short.
    let num = Numerics {
        horizon_s: horizon,
        ..Numerics::default()
    };
    let (t_s, drho) = t_star(&inst);
    assert!((t_s - 3.784_8).abs() < 1e-4, "t* = {t_s}");
    let run = truth(&inst, &num);
    // The motion: max |e + theta_d| over the samples (0.1 s apart) up to t* + 0.2 s bounds how far
    // e has moved from -0.5 when rho reaches it; it must be small for the analytic t* to apply.
    let moved = run
        .trajectory
        .iter()
        .filter(|r| r[0] <= t_s + 0.2)
        .map(|r| (r[3] + 0.5).abs())
        .fold(0.0, f64::max);
    assert!(
        moved < 1e-6,
        "e moved by {moved} before t*: gains not tiny enough"
    );
    // |e| - rho crosses zero with slope |rho'(t*)| = 0.024 rad/s, so the crossing moves by at
    // most moved / 0.024; factor 2 for motion between samples.
    let shift = 2.0 * moved / drho;
    // Outside from t* on until T (so the violation time and clamp count formulas apply).
    for r in run.trajectory.iter().filter(|r| r[0] > t_s + 0.05) {
        assert!(r[3].abs() >= r[4], "back inside at t = {}", r[0]);
    }
    check_forced_out("truth", &run.metrics, run.dt, horizon, t_s, shift);
}

stamp! {
    /// The kernel tier records the same violation as the truth tier above, in each precision.
    fn barrier_rule_on_the_kernel_forced_out_of_the_envelope(backend, p) for cpu_f64, cpu_f32 {
        let inst = forced_out();
        let horizon = 20.0;
        let num = Numerics { horizon_s: horizon, ..Numerics::default() };
        let (t_s, drho) = t_star(&inst);
        let precision = p.name();
        let (m, traj, ctx) = simulate_kernel(&inst, &num, backend.name(), precision).expect("kernel run");
        let dt: f64 = ctx.iter().find(|(k, _)| *k == "dt_s").unwrap().1.parse().unwrap();
        let moved = traj.iter().filter(|r| r[0] <= t_s + 0.2).map(|r| (r[3] + 0.5).abs()).fold(0.0, f64::max);
        assert!(moved < 1e-6, "{precision}: e moved by {moved}");
        // f32: rho(t) from f32 exp and arithmetic is off by a few ulps of 0.5 (~3e-8 x 4 rad),
        // moving the crossing by ~1.2e-7 / 0.024 = 5e-6 s; 2e-5 s covers it.
        let prec_shift = if p == flexsweep::engine::Precision::F32 { 2e-5 } else { 0.0 };
        check_forced_out(&format!("kernel {precision}"), &m, dt, horizon, t_s, 2.0 * moved / drho + prec_shift);
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Regression check on the paper's claim 3 (and 4)
// ---------------------------------------------------------------------------------------------

/// DESIGN.md §3 claim 3 (case 1) and claim 4 (case 2): over the paper's 200 s the proposed law keeps
/// |e| < rho throughout, with and without UND; PID leaves the bounds. A regression check on the
/// paper's claim (not a physics validation): measured first violations of PID 23.7 s (case 1),
/// 26.8 s (case 1 UND), 6.7 s (case 2), 6.3 s (case 2 UND).
#[test]
fn regression_paper_claim_3_pid_leaves_the_envelope_ppc_does_not() {
    let num = Numerics::default();
    for case in [1u32, 2] {
        for und in [false, true] {
            let ppc = truth(&paper(case, "ppc", und), &num).metrics;
            let pid = truth(&paper(case, "pid", und), &num).metrics;
            eprintln!(
                "case {case} und {und}: ppc max e/rho {:.4}, first violation {:?}; pid max e/rho {:.4}, first violation {:?}",
                ppc.max_e_over_rho, ppc.first_violation_s, pid.max_e_over_rho, pid.first_violation_s
            );
            assert!(
                ppc.inside_envelope() && ppc.max_e_over_rho < 1.0,
                "case {case} und {und}: ppc left the envelope"
            );
            assert_eq!(ppc.clamped_steps, 0);
            let fv = pid.first_violation_s;
            assert!(
                fv.is_some() && !pid.diverged,
                "case {case} und {und}: pid stayed inside"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Error-controlled sub-steps at the envelope boundary
// ---------------------------------------------------------------------------------------------

/// A tight envelope: plant +-20 % around Table 1, Case 1 gains each scaled by a factor in
/// [0.5, 2], rho_inf in [0.004, 0.02] rad, beta in [0.08, 0.25] 1/s (rho_0 0.6, theta_d 0.5), no
/// noise, no delay. The envelope decays faster than the closed loop's own ~0.05 1/s, so the
/// barrier does the work and the trajectories run close to |e| = rho.
fn tight_instance(rng: &mut SplitMix64) -> Instance {
    let t1 = flexsweep::params::Plant::table1();
    let mut s = |x: f64| x * rng.uniform(0.8, 1.2);
    let plant = flexsweep::params::Plant {
        l: s(t1.l),
        r: s(t1.r),
        ei: s(t1.ei),
        rho_m: s(t1.rho_m),
        ih: s(t1.ih),
        zeta: 0.0,
    };
    let mut g = |x: f64| x * rng.uniform(0.5, 2.0);
    let law = Law::Ppc(PpcGains {
        k1: g(20.0),
        k2: g(0.1),
        k3: g(250.0),
        k4: g(1.0),
    });
    let envelope = flexsweep::params::Envelope {
        rho_0: 0.6,
        rho_inf: rng.uniform(0.004, 0.02),
        beta: rng.uniform(0.08, 0.25),
        theta_d: 0.5,
    };
    Instance {
        plant,
        envelope,
        law,
        und: flexsweep::params::Und::default(),
        act: Default::default(),
        control: Default::default(),
    }
}

/// DESIGN.md §7: without delay the proposed law cannot leave the envelope (its barrier potential is
/// infinite at |e| = rho), and a fixed explicit step can step through it. On 24 tight envelopes
/// (seed 1, 25 s; before the error-controlled sub-steps, draws 12, 16 and 21 left the envelope
/// and blew up at the fixed step 6.7e-4 s) the truth tier
///   - keeps every one inside: no violation, no clamped sample, no divergence (the theorem);
///   - comes close to the boundary (so the check has teeth): max |e|/rho > 0.999 in at least 10,
///     > 0.99999 in at least 2 (measured: 12 and 2, the closest 1 - 2.9e-6);
///   - is converged in its tolerance: halving `numerics.truth_tol` moves max |e|/rho by less than
///     1e-10 absolute and 1e-5 of the gap 1 - max |e|/rho (how well the distance to the boundary
///     is known). Measured at the default tolerance: see the printed table and README.md;
///     the bounds leave a margin of > 30x.
#[test]
fn tight_envelopes_stay_inside_and_converge_in_the_tolerance() {
    let num = Numerics {
        horizon_s: 25.0,
        ..Numerics::default()
    };
    let mut rng = SplitMix64::new(1);
    let start = std::time::Instant::now();
    let (mut above_999, mut above_99999) = (0, 0);
    let (mut worst_abs, mut worst_gap): (f64, f64) = (0.0, 0.0);
    let mut closest: f64 = 0.0;
    for i in 0..24 {
        let inst = tight_instance(&mut rng);
        let a = truth(&inst, &num);
        let b = truth(
            &inst,
            &Numerics {
                truth_tol: num.truth_tol / 2.0,
                ..num
            },
        );
        assert_eq!(
            (a.tol, b.tol),
            (num.truth_tol, num.truth_tol / 2.0),
            "the tolerance used is recorded"
        );
        for (r, which) in [(&a, "tol"), (&b, "tol/2")] {
            let m = &r.metrics;
            assert!(
                m.first_violation_s.is_none() && m.clamped_steps == 0 && !m.diverged && m.max_e_over_rho < 1.0,
                "draw {i} ({which}): left the envelope: max |e|/rho {}, first violation {:?}, clamped {}, diverged {}",
                m.max_e_over_rho,
                m.first_violation_s,
                m.clamped_steps,
                m.diverged
            );
            assert!(
                r.substeps >= r.steps as u64
                    && r.min_substep > 0.0
                    && r.min_substep <= r.max_substep
            );
        }
        let (ua, ub) = (a.metrics.max_e_over_rho, b.metrics.max_e_over_rho);
        let gap = 1.0 - ub;
        let d = (ua - ub).abs();
        eprintln!(
            "draw {i:2}: rho_inf {:.4} beta {:.3}: max|e|/rho {ub:.9} (1 - u = {gap:.2e}); tol halving moves it by {d:.2e} ({:.2e} of the gap); \
             sub-steps {} / {} grid steps (tol/2: {}), smallest {:.2e} s, {} rejected",
            inst.envelope.rho_inf,
            inst.envelope.beta,
            d / gap,
            a.substeps,
            a.steps,
            b.substeps,
            a.min_substep,
            a.rejected
        );
        above_999 += (ub > 0.999) as u32;
        above_99999 += (ub > 0.99999) as u32;
        worst_abs = worst_abs.max(d);
        worst_gap = worst_gap.max(d / gap);
        closest = closest.max(ub);
    }
    eprintln!(
        "24 tight envelopes: {above_999} above 0.999, {above_99999} above 0.99999, closest 1 - {:.2e}; tol halving: max change {worst_abs:.2e} \
         absolute, {worst_gap:.2e} of the gap; {:.1} s",
        1.0 - closest,
        start.elapsed().as_secs_f64()
    );
    assert!(
        above_999 >= 10 && above_99999 >= 2,
        "the draws do not come close to the boundary: {above_999} > 0.999, {above_99999} > 0.99999"
    );
    assert!(
        worst_abs < 1e-10,
        "halving the tolerance moved max |e|/rho by {worst_abs:e}"
    );
    assert!(
        worst_gap < 1e-5,
        "halving the tolerance moved max |e|/rho by {worst_gap:e} of the gap to the boundary"
    );
}

/// A user step is the grid step (rounded to a whole number of steps over the horizon, or onto
/// the delay grid), never ignored; the sub-steps under it stay at the automatic cap, so a coarse
/// grid carries the same state. A step that needs more than 1e8 sub-steps is refused up front.
#[test]
fn user_dt_is_honoured_and_a_bad_one_refused() {
    let inst = paper(1, "ppc", false);
    let cap = TRUTH_OMEGA_DT
        / FemModel::assemble(&inst.plant, TruthOptions::default().elements).max_frequency();
    let auto = truth(
        &inst,
        &Numerics {
            horizon_s: 2.0,
            ..Numerics::default()
        },
    );
    // The default grid step is the cap, shortened to a whole number of steps over the horizon.
    assert!(
        auto.dt <= cap && auto.dt > cap * (1.0 - 1e-3) && auto.max_substep == auto.dt,
        "default grid step {} vs cap {cap}",
        auto.dt
    );
    // 1e-3 s and 5e-3 s: both above the automatic step (6.66e-4 s), which used to win.
    let mut states = Vec::new();
    for dt in [1e-3, 5e-3] {
        let run = truth(
            &inst,
            &Numerics {
                horizon_s: 2.0,
                dt: Some(dt),
                ..Numerics::default()
            },
        );
        // 2 / (2 / dt) is dt to the last bit for these dt (correctly rounded division).
        assert_eq!(run.dt, dt, "requested dt");
        assert_eq!(run.steps, (2.0 / dt).round() as u32);
        assert_eq!(run.max_substep, cap, "sub-step cap");
        // Each grid step needs ceil(dt / cap) sub-steps at least: 2 and 8.
        let per = (dt / cap).ceil() as u64;
        assert!(
            run.substeps >= per * run.steps as u64,
            "{} sub-steps for {} grid steps of {dt}",
            run.substeps,
            run.steps
        );
        eprintln!(
            "dt {dt}: {} grid steps, {} sub-steps (cap {:.4e} s), smallest {:.4e} s",
            run.steps, run.substeps, run.max_substep, run.min_substep
        );
        states.push(run.trajectory.clone());
    }
    // Same state at the common samples (every 0.1 s): the grids differ, the sub-steps are both
    // under the cap (5e-4 s vs 6.7e-4 and 2.8e-4 s), so the two differ by RK4's error at that
    // size. Measured, relative to each column's largest value: theta 1.1e-11, theta_t 1.7e-9, e
    // 5.6e-13, w(l) 1.4e-10, tau 7.0e-10; the tip force 3.7e-7 (it carries the top FEM modes, resolved by the cap to the
    // tier's documented ~1e-6). Bounds: 1e-8, and 1e-6 for f.
    let (a, b) = (&states[0], &states[1]);
    assert_eq!(a.len(), b.len());
    for (c, bound) in [
        (1, 1e-8),
        (2, 1e-8),
        (3, 1e-8),
        (5, 1e-8),
        (6, 1e-8),
        (7, 1e-6),
    ] {
        let scale = a.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for (ra, rb) in a.iter().zip(b) {
            assert_eq!(ra[0], rb[0], "sample times");
            let d = (ra[c] - rb[c]).abs() / scale;
            worst = worst.max(d);
            assert!(
                d <= bound,
                "t = {}: column {c}: {} vs {} ({d:.2e} of the column's scale)",
                ra[0],
                ra[c],
                rb[c]
            );
        }
        eprintln!("dt 1e-3 vs 5e-3: column {c} agrees to {worst:.2e} of its scale {scale:.3e}");
    }
    // With a delay the step lands on the delay grid: 0.1 / 100.
    let und = paper(1, "ppc", true);
    let run = truth(
        &und,
        &Numerics {
            horizon_s: 1.0,
            dt: Some(1e-3),
            ..Numerics::default()
        },
    );
    assert!(
        (run.dt - 1e-3).abs() <= 4.0 * EPS * 1e-3 && run.steps == 1000,
        "delayed: dt {} steps {}",
        run.dt,
        run.steps
    );
    // Refused, naming the field, without running: 2e9 and 2e10 grid steps (the limit is 1e8).
    for dt in [1e-7, 1e-8] {
        let t0 = std::time::Instant::now();
        let err = simulate_truth(
            &inst,
            &Numerics {
                dt: Some(dt),
                ..Numerics::default()
            },
            &TruthOptions::default(),
            0,
        )
        .expect_err("a dt needing > 1e8 sub-steps is refused");
        assert_eq!(err.field, "numerics.dt", "{err}");
        assert_eq!(err.value, dt);
        assert!(t0.elapsed().as_secs_f64() < 1.0, "refused up front");
        eprintln!("dt {dt}: {err}");
    }
}
