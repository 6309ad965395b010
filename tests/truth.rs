//! The truth tier (Hermite FEM + RK4) validated against theory, part 1: its own step convergence
//! and the balance laws of DESIGN.md §1 (angular momentum and energy). Part 2, the envelope and
//! the law (tau(0), the barrier rule, claim 3, tight envelopes, a user `dt`), is
//! `tests/truth_envelope.rs`.
//!
//! Every tolerance says where it comes from. Horizons are as short as each property allows (the
//! truth integrator samples at ~6.7e-4 s, ~3e4 steps per 20 s, with sub-steps where needed).

mod common;

use common::truth::{metric_list, paper, truth, EPS};
use flexsweep::params::{Instance, Law, Numerics};
use flexsweep::truth::{simulate_truth_observed, FemModel, TruthOptions, TruthRun, TruthSample};
use nalgebra::{DMatrix, DVector};

// ---------------------------------------------------------------------------------------------
// 1. Step convergence
// ---------------------------------------------------------------------------------------------

/// Runs `inst` over the paper's 200 s at the default step and at half of it (grid step and with it
/// the sub-step cap); every metric must move by less than 1e-6 relative (the claim of
/// `src/truth/integrate.rs`, which sets the default step with it: a 4th-order scheme whose halving
/// changes results by < 1e-6 has an error of about 1e-6 / 15 at the default step).
fn step_halving(inst: &Instance) {
    let num = Numerics::default();
    let a = truth(inst, &num);
    let b = truth(
        inst,
        &Numerics {
            dt: Some(a.dt / 2.0),
            ..num
        },
    );
    // The halved run really runs at half the step, on the same grid (and, when delayed, on the
    // delay grid: the delay is an integer number of steps).
    assert!(
        (b.dt - a.dt / 2.0).abs() <= 4.0 * EPS * a.dt,
        "dt {} -> {}",
        a.dt,
        b.dt
    );
    assert_eq!(b.steps, 2 * a.steps, "steps");
    let d = inst.und.torque_delay_s;
    if d > 0.0 {
        let m = d / a.dt;
        // Integer to round-off (m ~ 100: a few ulps of m).
        assert!(
            (m - m.round()).abs() < 1e-9,
            "delay / dt = {m} is not an integer"
        );
    }
    // Inside the envelope in both: the violation time is exactly 0 (absolute, not relative: the
    // only metric that is ~0 here), no first violation, nothing clamped or diverged.
    for r in [&a, &b] {
        assert_eq!(r.metrics.violation_time_s, 0.0);
        assert!(
            r.metrics.first_violation_s.is_none()
                && r.metrics.clamped_steps == 0
                && !r.metrics.diverged
        );
    }
    let mut worst = Vec::new();
    for ((name, x), (_, y)) in metric_list(&a.metrics)
        .into_iter()
        .zip(metric_list(&b.metrics))
    {
        assert!(x.is_finite() && y.is_finite(), "{name} not finite");
        let rel = if y == 0.0 && x == 0.0 {
            0.0
        } else {
            (x - y).abs() / y.abs()
        };
        eprintln!("  {name:>18}: dt {x:.12e}  dt/2 {y:.12e}  rel change {rel:.2e}");
        if !(rel < 1e-6) {
            worst.push(format!("{name}: {x:e} -> {y:e} (rel {rel:.2e})"));
        }
    }
    assert!(
        worst.is_empty(),
        "halving the truth step (dt = {:e} s) moved metrics by more than 1e-6 relative: {}",
        a.dt,
        worst.join("; ")
    );
}

#[test]
fn truth_step_halving_case1_ppc() {
    eprintln!("case 1 ppc, 200 s:");
    step_halving(&paper(1, "ppc", false));
}

/// UND: delay (0.1 s, the step is put on the delay grid) and noise. Regression: the delayed truth
/// run used to converge at first order only (differences halved with the step: 1.6e-5 -> 8.2e-6
/// on e_final_rad), because RK4's stage 4 of the step ending at t = delay took the delayed command
/// cmd(0) instead of the left limit 0 (see
/// `balance_laws_with_torque_delay_take_the_left_limit_at_the_switch_on`).
#[test]
fn truth_step_halving_case1_ppc_und_takes_the_left_limit_at_the_delay_switch_on() {
    eprintln!("case 1 ppc UND, 200 s:");
    step_halving(&paper(1, "ppc", true));
}

// ---------------------------------------------------------------------------------------------
// 2. Balance laws
// ---------------------------------------------------------------------------------------------

/// One recorded truth sample.
#[derive(Clone, Copy)]
struct Rec {
    t: f64,
    /// Angular momentum, kg m^2/s, and its rate tau + 2 (l + r) f, N m.
    l: f64,
    q_moment: f64,
    /// Energy, J, and the power tau theta_t + 2 f z_t(l), W.
    h: f64,
    power: f64,
    tau: f64,
    f: f64,
    /// theta_t, rad/s.
    omega: f64,
    /// PID integral state I and the error e = theta - theta_d (no noise in these runs).
    integral: f64,
    e: f64,
}

/// Corrected trapezoid (Euler-Maclaurin end correction, i.e. Gregory's rule of order 4):
/// `int_a^b g = T - dt^2/12 (g'(b) - g'(a)) + O(dt^4)`, the end derivatives from second-order
/// one-sided 3-point differences (their O(dt^2) error enters multiplied by dt^2). `g` holds the
/// samples of one smooth piece; needs `g.len() >= 3`.
fn corrected_trapezoid(g: &[f64], dt: f64) -> f64 {
    let k = g.len() - 1;
    let sum: f64 = g.iter().sum::<f64>() - 0.5 * (g[0] + g[k]);
    let d0 = (-3.0 * g[0] + 4.0 * g[1] - g[2]) / (2.0 * dt);
    let dk = (3.0 * g[k] - 4.0 * g[k - 1] + g[k - 2]) / (2.0 * dt);
    dt * sum - dt * dt / 12.0 * (dk - d0)
}

/// Max over check times of |X(t_k) - X(0) - int_0^{t_k} rate dt|, the integral by the corrected
/// trapezoid of the samples. `jump`: (index j, left-limit value of the rate at t_j) of a jump of
/// the rate at a grid time (the delayed torque switching on); the pieces [0, t_j] (with the left
/// limit) and [t_j, t_k] (with the sampled right limit) are integrated separately. Check times:
/// every 50th sample and the last, each piece at least 2 intervals long.
fn balance_mismatch(
    recs: &[Rec],
    dt: f64,
    x: impl Fn(&Rec) -> f64,
    rate: impl Fn(&Rec) -> f64,
    breaks: &[(usize, f64)],
) -> (f64, f64) {
    // The corrected trapezoid is 4th order on smooth pieces only: it is applied piecewise between
    // `breaks` (sample index, left limit of the rate there). A torque delay d puts a jump at d and
    // kinks (then jumps of higher derivatives) at 2d, 3d, ...: the delayed copy of the first.
    let g: Vec<f64> = recs.iter().map(&rate).collect();
    let n = recs.len() - 1;
    let mut worst: f64 = 0.0;
    let mut worst_t = 0.0;
    let mut ks: Vec<usize> = (2..=n).step_by(50).collect();
    ks.push(n);
    'k: for k in ks {
        let mut integral = 0.0;
        let mut start = 0;
        for &(j, left) in breaks.iter().filter(|(j, _)| *j < k) {
            if j < start + 2 {
                continue 'k;
            }
            let mut piece = g[start..=j].to_vec();
            *piece.last_mut().unwrap() = left;
            integral += corrected_trapezoid(&piece, dt);
            start = j;
        }
        if k < start + 2 {
            continue;
        }
        integral += corrected_trapezoid(&g[start..=k], dt);
        let m = (x(&recs[k]) - x(&recs[0]) - integral).abs();
        if m > worst {
            worst = m;
            worst_t = recs[k].t;
        }
    }
    (worst, worst_t)
}

/// Plain trapezoid mismatch at the last sample (reported only: its O(dt^2) size shows what the
/// corrected rule removes).
fn plain_trapezoid_mismatch(
    recs: &[Rec],
    dt: f64,
    x: impl Fn(&Rec) -> f64,
    rate: impl Fn(&Rec) -> f64,
) -> f64 {
    let n = recs.len() - 1;
    let s: f64 = recs.iter().map(&rate).sum::<f64>() - 0.5 * (rate(&recs[0]) + rate(&recs[n]));
    (x(&recs[n]) - x(&recs[0]) - dt * s).abs()
}

/// Runs `inst` with an observer that checks the state layout at every sample and records the
/// balance-law quantities. Returns the records and the run.
fn observed(inst: &Instance, horizon: f64) -> (Vec<Rec>, TruthRun) {
    let num = Numerics {
        horizon_s: horizon,
        ..Numerics::default()
    };
    let opts = TruthOptions::default();
    let mut recs = Vec::new();
    let mut layout_rows: Vec<(f64, f64, f64, f64)> = Vec::new();
    let k_tip = match inst.law {
        Law::Ppc(g) => g.k4,
        Law::Pid(_) => 0.0,
    };
    let run = simulate_truth_observed(
        inst,
        &num,
        &opts,
        0,
        &mut |fem: &FemModel, s: &TruthSample| {
            let n = fem.dofs();
            // Documented layout: q = [theta, w_1, w_x1, ..., w_N, w_xN] (n = 2N + 1), y = [q, q', I].
            assert_eq!(n, 2 * opts.elements + 1, "dofs");
            assert_eq!(s.y.len(), 2 * n + 1, "state length");
            assert_eq!(fem.theta_index(), Some(0));
            assert_eq!(fem.tip_w_index(), fem.w_index(opts.elements));
            assert_eq!(fem.w_index(opts.elements), 2 * opts.elements - 1);
            let q = DVector::from_column_slice(&s.y[..n]);
            let qd = DVector::from_column_slice(&s.y[n..2 * n]);
            let lr = fem.plant.l + fem.plant.r;
            let zt = fem.tip_velocity(&qd);
            // z_t(l) = (l + r) theta_t + w_t(l) read off the layout directly (round-off: 2 ulps).
            let zt_layout = lr * s.y[n] + s.y[n + 2 * opts.elements - 1];
            assert!(
                (zt - zt_layout).abs()
                    <= 4.0 * EPS * (lr * s.y[n].abs() + s.y[n + 2 * opts.elements - 1].abs())
            );
            // The law's tip force f = -k4 z_t(l), not delayed (exact: one multiplication).
            assert!(
                (s.f - (-k_tip * zt)).abs() <= 2.0 * EPS * (k_tip * zt).abs(),
                "f at t = {}",
                s.t
            );
            recs.push(Rec {
                t: s.t,
                l: fem.angular_momentum(&qd),
                q_moment: s.tau + 2.0 * lr * s.f,
                h: fem.energy(&q, &qd),
                power: s.tau * qd[0] + 2.0 * s.f * zt,
                tau: s.tau,
                f: s.f,
                omega: qd[0],
                integral: s.y[2 * n],
                e: s.y[0] - inst.envelope.theta_d,
            });
            layout_rows.push((s.t, s.y[0], s.y[n], s.y[fem.tip_w_index()]));
        },
    )
    .expect("valid instance");
    assert_eq!(
        recs.len() as u32,
        run.steps + 1,
        "one observer call per sample"
    );
    // The decimated trajectory [t, theta, omega, e, rho, w_tip, tau, f] holds exactly the
    // observed y[0], y[n], y[tip] of its samples (same numbers, no arithmetic in between).
    let dec = ((num.sample_interval_s / run.dt).round() as usize).max(1);
    for (i, row) in run.trajectory.iter().enumerate() {
        let (t, th, om, wt) = layout_rows[i * dec];
        assert_eq!(
            (row[0], row[1], row[2], row[5]),
            (t, th, om, wt),
            "trajectory row {i}"
        );
        assert_eq!(row[3], th - inst.envelope.theta_d);
    }
    (recs, run)
}

/// Checks both balance laws on a recorded run. Returns (L mismatch, H mismatch).
fn check_balances(
    label: &str,
    recs: &[Rec],
    run: &TruthRun,
    breaks_l: &[(usize, f64)],
    breaks_h: &[(usize, f64)],
) -> (f64, f64) {
    let dt = run.dt;
    // Round-off accumulates per RK4 sub-step (>= one per sample).
    let n = (recs.len() as f64).max(run.substeps as f64);
    let max_l = recs.iter().map(|r| r.l.abs()).fold(0.0, f64::max);
    let max_h = recs.iter().map(|r| r.h.abs()).fold(0.0, f64::max);
    let int_q: f64 = recs.iter().map(|r| r.q_moment.abs()).sum::<f64>() * dt;
    let int_p: f64 = recs.iter().map(|r| r.power.abs()).sum::<f64>() * dt;
    let (ml, tl) = balance_mismatch(recs, dt, |r| r.l, |r| r.q_moment, breaks_l);
    let (mh, th) = balance_mismatch(recs, dt, |r| r.h, |r| r.power, breaks_h);
    let pl = plain_trapezoid_mismatch(recs, dt, |r| r.l, |r| r.q_moment);
    let ph = plain_trapezoid_mismatch(recs, dt, |r| r.h, |r| r.power);
    eprintln!(
        "{label}: dt {dt:.4e} s, {} steps; L: max|L| {max_l:.3e}, int|Q| {int_q:.3e}, mismatch {ml:.3e} (at t = {tl:.2} s; plain trapezoid {pl:.2e}); \
         H: max|H| {max_h:.3e}, int|P| {int_p:.3e}, mismatch {mh:.3e} (at t = {th:.2} s; plain trapezoid {ph:.2e})",
        run.steps
    );
    // Tolerance: the round-off floor. Each RK4 sub-step rounds the state, hence L and H, by a few
    // ulps of their scale (max |X| plus the integrated |rate|); linear worst-case accumulation over
    // n sub-steps with a factor 8 for the operations per step: 8 n eps scale (5e-11 relative at
    // n = 3e4). The truncation errors, O(dt^4) for both RK4 (L is linear in the state, so RK4
    // integrates dL/dt = Q as a 4th-order quadrature along its stages) and the corrected trapezoid,
    // are below it at this step: measured 1.9e-10 (L) and 5.4e-12 (H) for case 1 ppc, against the
    // plain trapezoid's O(dt^2) 3.3e-7 and 1.4e-8.
    let tol_l = 8.0 * n * EPS * (max_l + int_q);
    let tol_h = 8.0 * n * EPS * (max_h + int_p);
    assert!(
        ml <= tol_l,
        "{label}: angular momentum balance off by {ml:e} at t = {tl} s (tolerance {tol_l:e})"
    );
    assert!(
        mh <= tol_h,
        "{label}: energy balance off by {mh:e} at t = {th} s (tolerance {tol_h:e})"
    );
    (ml, mh)
}

/// (a) Control, torque only: the proposed law with k4 = 0 (f = 0 identically).
#[test]
fn balance_laws_ppc_torque_only() {
    let mut inst = paper(1, "ppc", false);
    if let Law::Ppc(g) = &mut inst.law {
        g.k4 = 0.0;
    }
    let (recs, run) = observed(&inst, 20.0);
    assert!(recs.iter().all(|r| r.f == 0.0));
    // Something happens: the hub is driven (tau(0) ~ 10.65 N m).
    assert!(recs.iter().map(|r| r.tau.abs()).fold(0.0, f64::max) > 1.0);
    check_balances("ppc k4 = 0", &recs, &run, &[], &[]);
}

/// (b) Control and tip force: the paper's proposed law (k4 = 1, f = -z_t(l) != 0).
#[test]
fn balance_laws_ppc_with_tip_force() {
    let (recs, run) = observed(&paper(1, "ppc", false), 20.0);
    let fmax = recs.iter().map(|r| r.f.abs()).fold(0.0, f64::max);
    // The tip force matters: its peak 0.169 N times the arm 2 (l + r) = 11 m is ~0.17 of tau(0).
    assert!(fmax > 0.1, "tip force peak {fmax}");
    check_balances("ppc", &recs, &run, &[], &[]);
}

/// (c) PID: torque only (f = 0); the observer also checks the integral state I = int e dt.
#[test]
fn balance_laws_pid() {
    let (recs, run) = observed(&paper(1, "pid", false), 20.0);
    assert!(recs.iter().all(|r| r.f == 0.0), "PID is torque only");
    check_balances("pid", &recs, &run, &[], &[]);
    // I(t) = int_0^t e dt (no noise): RK4 integrates it to 4th order like any state; the same
    // corrected trapezoid and the same round-off floor 8 n eps (max|I| + int|e|).
    let n = recs.len() as f64;
    let scale = recs.iter().map(|r| r.integral.abs()).fold(0.0, f64::max)
        + recs.iter().map(|r| r.e.abs()).sum::<f64>() * run.dt;
    let (mi, ti) = balance_mismatch(&recs, run.dt, |r| r.integral, |r| r.e, &[]);
    eprintln!("pid: integral state mismatch {mi:.3e} at t = {ti:.2} s (scale {scale:.3e})");
    assert!(mi <= 8.0 * n * EPS * scale, "I = int e dt off by {mi:e}");
}

/// With the paper's 0.1 s torque delay (nominal plant, no noise): the applied torque is 0 on
/// [0, 0.1) and jumps to cmd(0) = 10.65 N m at t = 0.1, a grid time; the quadrature takes the jump
/// into account (left limit 0 on [0, 0.1], right limit after).
///
/// Regression: this used to fail by exactly dt/6 * tau(0.1+) in L: RK4's stage 4 of the step
/// [0.1 - dt, 0.1] evaluated the delayed torque at its end point with the right limit cmd(0)
/// instead of the left limit 0 that holds on the whole step (an O(dt) impulse).
#[test]
fn balance_laws_with_torque_delay_take_the_left_limit_at_the_switch_on() {
    let mut inst = paper(1, "ppc", false);
    inst.und.torque_delay_s = 0.1;
    let (recs, run) = observed(&inst, 5.0);
    let j = (0.1 / run.dt).round() as usize;
    assert!((recs[j].t - 0.1).abs() < 1e-12, "delay on the grid");
    assert!(
        recs[..j].iter().all(|r| r.tau == 0.0),
        "no torque before the delay"
    );
    let tau_on = recs[j].tau;
    assert!(
        tau_on > 10.0,
        "the delayed torque switches on at t = 0.1 with cmd(0) = {tau_on}"
    );
    // Left limit of tau + 2 (l + r) f at t_j: the tip force part only (f is continuous).
    let lr = inst.plant.l + inst.plant.r;
    let left = 2.0 * lr * recs[j].f;
    // Breaks: the jump at d (left limit: the tip-force part only), then the kinks at 2d and 3d.
    let breaks_l = [
        (j, left),
        (2 * j, recs[2 * j].q_moment),
        (3 * j, recs[3 * j].q_moment),
    ];
    let breaks_h = [
        (j, recs[j].power - recs[j].tau * recs[j].omega),
        (2 * j, recs[2 * j].power),
        (3 * j, recs[3 * j].power),
    ];
    let (ml, _) = balance_mismatch(&recs, run.dt, |r| r.l, |r| r.q_moment, &breaks_l);
    eprintln!(
        "delay: L mismatch {ml:.4e} = {:.6} * dt tau(0.1+) / 6 (dt = {:.4e} s, tau(0.1+) = {tau_on:.4} N m)",
        ml / (run.dt * tau_on / 6.0),
        run.dt
    );
    check_balances("ppc, 0.1 s delay", &recs, &run, &breaks_l, &breaks_h);
}

/// (d) Free vibration of the FEM model itself (no control: through the API a run starts at rest,
/// so with zero gains nothing would move). `M q'' + K q = 0` from a deflected, moving initial
/// state, integrated here with classical RK4 at the truth tier's step 0.25 / omega_max.
///
/// Theory: L = (M q')_theta is a linear invariant (K's theta row is zero), which RK4 preserves
/// exactly; the energy of each mode k is multiplied by |R(i omega_k dt)|^2 = 1 - y^6/72 + y^8/576
/// (y = omega_k dt) every step, exactly (the modal RK4 matrix is normal, its two eigenvalues are
/// conjugate). So H_n = sum_k E_k |R_k|^(2n): compared to round-off, and bounded
/// 0 <= H_0 - H_n <= H_0 (1 - |R(i omega_max dt)|^(2n)).
#[test]
fn free_vibration_conserves_momentum_and_loses_energy_as_rk4_predicts() {
    let plant = flexsweep::params::Plant::table1();
    let ne = 8;
    let fem = FemModel::assemble(&plant, ne);
    let n = fem.dofs();
    let h = plant.l / ne as f64;
    // q0: w = a x^2 (exactly representable, not a mode: all modes excited), theta = 0.
    // q0': theta_t = 0.02 rad/s, w_t = b x^3 (also exact in the cubic space).
    let (a, b) = (0.01, 0.002);
    let mut q = DVector::<f64>::zeros(n);
    let mut v = DVector::<f64>::zeros(n);
    v[0] = 0.02;
    for k in 1..=ne {
        let x = k as f64 * h;
        q[fem.w_index(k)] = a * x * x;
        q[fem.w_index(k) + 1] = 2.0 * a * x;
        v[fem.w_index(k)] = b * x * x * x;
        v[fem.w_index(k) + 1] = 3.0 * b * x * x;
    }
    // Independent modal decomposition: M = C C^T, A = C^-1 K C^-T = U diag(lambda) U^T.
    let chol = fem.mass.clone().cholesky().expect("M SPD");
    let c = chol.l();
    let ci = c.clone().try_inverse().expect("C invertible");
    let a_mat = &ci * &fem.stiffness * ci.transpose();
    let a_mat = (&a_mat + a_mat.transpose()) * 0.5;
    let eig = a_mat.symmetric_eigen();
    let lambda: Vec<f64> = eig.eigenvalues.iter().map(|&l| l.max(0.0)).collect();
    let u = eig.eigenvectors;
    let eta = u.transpose() * (c.transpose() * &q);
    let eta_d = u.transpose() * (c.transpose() * &v);
    let e_modes: Vec<f64> = (0..n)
        .map(|k| 0.5 * (eta_d[k] * eta_d[k] + lambda[k] * eta[k] * eta[k]))
        .collect();
    let omega_max = lambda.iter().cloned().fold(0.0, f64::max).sqrt();
    // The independent top frequency agrees with the model's own (both accurate at the top).
    assert!((omega_max - fem.max_frequency()).abs() < 1e-10 * omega_max);
    let dt = 0.25 / omega_max;
    let damp = |l: f64| {
        let y = l.sqrt() * dt;
        1.0 - y.powi(6) / 72.0 + y.powi(8) / 576.0
    };
    let minv_k: DMatrix<f64> = chol.solve(&fem.stiffness);
    let acc = |q: &DVector<f64>| -(&minv_k * q);
    let l0 = fem.angular_momentum(&v);
    let h0 = fem.energy(&q, &v);
    assert!(
        (h0 - e_modes.iter().sum::<f64>()).abs() < 1e-12 * h0,
        "modal energies sum to H"
    );
    assert!(l0.abs() > 1.0, "a moving state: L0 = {l0}");
    let steps = 4000;
    let (mut worst_l, mut worst_pred): (f64, f64) = (0.0, 0.0);
    let mut h_prev = h0;
    let l_scale = fem
        .mass
        .row(0)
        .iter()
        .zip(v.iter())
        .map(|(m, x)| (m * x).abs())
        .sum::<f64>();
    for step in 1..=steps {
        let k1q = v.clone();
        let k1v = acc(&q);
        let k2q = &v + &k1v * (0.5 * dt);
        let k2v = acc(&(&q + &k1q * (0.5 * dt)));
        let k3q = &v + &k2v * (0.5 * dt);
        let k3v = acc(&(&q + &k2q * (0.5 * dt)));
        let k4q = &v + &k3v * dt;
        let k4v = acc(&(&q + &k3q * dt));
        q += (&k1q + &k2q * 2.0 + &k3q * 2.0 + &k4q) * (dt / 6.0);
        v += (&k1v + &k2v * 2.0 + &k3v * 2.0 + &k4v) * (dt / 6.0);
        let l = fem.angular_momentum(&v);
        let hn = fem.energy(&q, &v);
        worst_l = worst_l.max((l - l0).abs());
        let pred: f64 = (0..n)
            .map(|k| e_modes[k] * damp(lambda[k]).powi(step))
            .sum();
        worst_pred = worst_pred.max((hn - pred).abs());
        // Energy never increases (every |R_k| <= 1 for y <= 0.25), up to round-off (1e-13 H0,
        // ~100 eps: the quadratic forms over 17 dofs).
        assert!(
            hn <= h_prev + 1e-13 * h0,
            "energy grew at step {step}: {h_prev} -> {hn}"
        );
        h_prev = hn;
        if step == steps {
            let bound = h0 * (1.0 - damp(omega_max * omega_max).powi(step));
            eprintln!(
                "free vibration: {steps} steps of dt = {dt:.4e} s: |L - L0| max {worst_l:.2e} (L0 = {l0:.4e}); \
                 H0 - H = {:.3e} (bound {bound:.3e}); |H - modal prediction| max {worst_pred:.2e} (H0 = {h0:.4e})",
                h0 - hn
            );
            assert!(
                h0 - hn >= -1e-13 * h0 && h0 - hn <= bound * (1.0 + 1e-9) + 1e-13 * h0,
                "energy loss outside RK4's bound"
            );
        }
    }
    // L: RK4 keeps linear invariants exactly; round-off of the 17-term dot product and the
    // updates, accumulated linearly over the steps: 8 n_steps eps times the sum of |terms|.
    assert!(
        worst_l <= 8.0 * steps as f64 * EPS * l_scale,
        "L drifted by {worst_l:e}"
    );
    // H against the exact modal prediction: round-off only. The modal energies carry the
    // eigensolver's error ~eps lambda_max / lambda_k relative per mode and the state rounds by a few
    // ulps per step: 8 n_steps eps H0 (7e-12 H0).
    assert!(
        worst_pred <= 8.0 * steps as f64 * EPS * h0,
        "H off the modal prediction by {worst_pred:e}"
    );
}

// ---------------------------------------------------------------------------------------------
// 4. A torque delay shorter than the step (issue 23)
// ---------------------------------------------------------------------------------------------

/// Case 1 UND (the paper's plant, proposed law and sensor noise) with torque delay `d`, 20 s.
fn und_delayed(d: f64) -> (Instance, Numerics) {
    let mut inst = paper(1, "ppc", true);
    inst.und.torque_delay_s = d;
    let num = Numerics {
        horizon_s: 20.0,
        ..Numerics::default()
    };
    (inst, num)
}

/// The largest relative difference over the twelve metrics but `effort_tau` (0 where both are
/// exactly 0). `effort_tau` is left out: it is a trapezoid over the samples, and a delayed torque
/// is 0 at the first sample whatever the delay (it switches on at t = d), so at any d > 0 it loses
/// half a step of `tau(0)^2` (4e-5 relative here), and it changes with the sample grid.
fn worst_relative(a: &TruthRun, b: &TruthRun) -> (&'static str, f64) {
    metric_list(&a.metrics)
        .iter()
        .zip(metric_list(&b.metrics))
        .filter(|((name, _), _)| *name != "effort_tau")
        .map(|(&(name, x), (_, y))| {
            let rel = if x == y {
                0.0
            } else {
                (x - y).abs() / x.abs().max(y.abs())
            };
            (name, rel)
        })
        .fold(("", 0.0), |w, c| if c.1 > w.1 { c } else { w })
}

/// A delay shorter than the truth's step no longer sets it: it is integrated inside the sub-steps
/// (the state at t - d from the sub-step's own interpolant, iterated to a fixed point), and the
/// same delay run on the delay grid (a user `dt` of a quarter of it: the delay is 4 whole steps,
/// the history treatment of longer delays) gives the same metrics. Bound 1e-6 relative: the truth's
/// own accuracy claim (halving its step moves every metric by less, `step_halving`); the two runs
/// also sample on different grids (measured: 6.2e-8 at worst, on f_max_n).
#[test]
fn a_delay_shorter_than_the_truth_step_matches_the_delay_grid() {
    let (undelayed, num) = und_delayed(0.0);
    let step = truth(&undelayed, &num).dt;
    let d = 0.6 * step;
    let (inst, _) = und_delayed(d);
    let inside = truth(&inst, &num);
    assert_eq!(inside.dt, step, "the delay changed the step");
    let grid = truth(
        &inst,
        &Numerics {
            dt: Some(d / 4.0),
            ..num
        },
    );
    assert!(
        (grid.dt * 4.0 - d).abs() < 1e-15,
        "the delay is on the grid"
    );
    let (name, rel) = worst_relative(&inside, &grid);
    assert!(rel < 1e-6, "{name}: {rel:.2e} between the two treatments");
}

/// d -> 0: at d = 1e-9 and 1e-6 s the metrics are those of the undelayed run to within what a delay
/// of that size can move them (a shift of the loop by d: relative changes of order d / 0.04 s, the
/// loop's fastest time scale, so < 1e-4 at 1e-6 s and < 1e-7 at 1e-9 s; measured 8.2e-10 at
/// 1e-9 s), at the undelayed step.
#[test]
fn tiny_truth_delays_tend_to_the_undelayed_run() {
    let (undelayed, num) = und_delayed(0.0);
    let base = truth(&undelayed, &num);
    for (d, bound) in [(1e-9, 1e-7), (1e-6, 1e-4)] {
        let (inst, _) = und_delayed(d);
        let run = truth(&inst, &num);
        assert_eq!(run.dt, base.dt, "d = {d}: the step changed");
        let (name, rel) = worst_relative(&run, &base);
        assert!(rel < bound, "d = {d}: {name} moved by {rel:.2e}");
    }
}
