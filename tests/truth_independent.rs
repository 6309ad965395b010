//! The truth tier's own law, envelope, noise and metric accumulator (`src/truth/{law, envelope,
//! noise, metrics}.rs`) against the kernels' (`src/kernels/shared/`), on the same seeded random
//! samples and on the edge cases of each definition: at and outside the envelope, the clamp's
//! edge, NaN errors, zero gains, zero noise, knots, delayed torques, divergence.
//!
//! The two are written apart (the truth's in plain f64, its own operation order), so a bug in one
//! shows up in the truth-vs-kernel comparisons of `tests/truth.rs` and the others. Tolerances:
//! exact where the definition is discrete (flags, counts, the noise's integer hash and its knots,
//! which are exact in f64); otherwise the round-off of a few operations, derived at each check.
//! The law, noise and metric comparisons are also run against a deliberately wrong partner (a
//! sign-flipped rate gain, the neighbouring instance's noise stream, every sample one step late)
//! and must then fail, so the checks can fail.

use flexsweep::kernels::shared::control::{tip_force, torque_cmd, AffineLaw};
use flexsweep::kernels::shared::envelope as k_env;
use flexsweep::kernels::shared::metrics::{metrics_init, metrics_update, MetricConfig, Sample};
use flexsweep::kernels::shared::noise as k_noise;
use flexsweep::metrics::Metrics;
use flexsweep::params::{Envelope, Law, PidGains, PpcGains};
use flexsweep::truth::envelope as t_env;
use flexsweep::truth::law::{Measured, TruthLaw};
use flexsweep::truth::metrics::{MetricGrid, TruthMetrics, TruthSampleMetrics};
use flexsweep::truth::noise as t_noise;

const EPS: f64 = f64::EPSILON;

/// SplitMix64: a seeded, reproducible stream of test inputs.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [a, b).
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }
}

/// `|a - b| <= tol`, or both NaN.
fn near(a: f64, b: f64, tol: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= tol
}

/// The round-off bound of the two atanh evaluations at `u`: the kernels' own bound for theirs
/// (`kernels::shared::envelope` tests: 1e-14 relative plus the conditioning 4 eps / (1 - u^2))
/// plus 2 ulp for the standard library's.
fn atanh_tol(u: f64) -> f64 {
    let at = u.atanh().abs();
    1e-14 * at + 2.0 * EPS * at + 4.0 * EPS / ((1.0 - u) * (1.0 + u))
}

/// The ratio `e / rho` as the clamp rule leaves it (a NaN ratio clamps to `+(1 - delta)`).
fn clamped_ratio(e: f64, rho: f64, delta: f64) -> f64 {
    let u = e / rho;
    if u.is_nan() {
        1.0 - delta
    } else {
        u.clamp(-(1.0 - delta), 1.0 - delta)
    }
}

/// A measured error with its ratio to the envelope at the interesting places: anywhere in and
/// out of the envelope, exactly on it, at the clamp's edge and an ulp either side of it, zero,
/// NaN.
fn error_sample(rng: &mut Rng, rho: f64, delta: f64) -> f64 {
    let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
    let edge = 1.0 - delta;
    let u = match rng.below(8) {
        0 => 1.0,
        1 => edge,
        2 => edge * (1.0 + EPS),
        3 => edge * (1.0 - EPS),
        4 => 0.0,
        5 => return f64::NAN,
        _ => rng.uniform(0.0, 1.3),
    };
    sign * u * rho
}

fn random_law(rng: &mut Rng) -> Law {
    // Some gains exactly zero: a proposed law without barrier or tip feedback, PID without I.
    let gain = |rng: &mut Rng, hi: f64| {
        if rng.chance(0.15) {
            0.0
        } else {
            rng.uniform(0.0, hi)
        }
    };
    if rng.chance(0.6) {
        Law::Ppc(PpcGains {
            k1: gain(rng, 60.0),
            k2: gain(rng, 2.0),
            k3: gain(rng, 200.0),
            k4: gain(rng, 20.0),
        })
    } else {
        Law::Pid(PidGains {
            kp: gain(rng, 60.0),
            kd: gain(rng, 200.0),
            ki: gain(rng, 5.0),
        })
    }
}

/// One law evaluation by both: Err with the case when the torque, the clamp flag or the tip force
/// differ. Torque tolerance: 4 ulp of the sum of the terms' magnitudes (a handful of roundings in
/// each order, relative to the terms, not to their possibly cancelling sum), plus the barrier
/// gain times the atanh round-off carried through `1 / (rho (1 - u^2))`.
fn law_agrees(
    law: &Law,
    kernel: &AffineLaw,
    m: &Measured,
    delta: f64,
    v: f64,
) -> Result<f64, String> {
    let truth = TruthLaw::from(law);
    let (tau_t, clamped_t) = truth.torque(m, delta);
    let (tau_k, clamped_k) = torque_cmd(kernel, m.error, m.rate, m.rho, m.integral, delta);
    let bar = k_env::transform(m.error, m.rho, delta);
    let u = clamped_ratio(m.error, m.rho, delta);
    let den = m.rho * ((1.0 - u) * (1.0 + u));
    let terms = (kernel.k_p * m.error).abs()
        + (kernel.k_i * m.integral).abs()
        + (kernel.k_rate * m.rate).abs()
        + if kernel.k_b > 0.0 {
            (kernel.k_b * bar.barrier).abs()
        } else {
            0.0
        };
    let barrier_tol = if kernel.k_b > 0.0 {
        kernel.k_b * atanh_tol(u) / den
    } else {
        0.0
    };
    let tol = 4.0 * EPS * terms + barrier_tol;
    if clamped_t != clamped_k || !near(tau_t, tau_k, tol) {
        return Err(format!("{law:?} {m:?} delta {delta}: truth ({tau_t}, {clamped_t}) kernel ({tau_k}, {clamped_k}), tol {tol:e}"));
    }
    // The tip force is one product (the sign of a zero aside: PID's is exactly 0).
    let (f_t, f_k) = (truth.tip_force(v), tip_force(kernel, v));
    if f_t != f_k {
        return Err(format!("{law:?} tip velocity {v}: {f_t} vs {f_k}"));
    }
    Ok(tol)
}

#[test]
fn the_laws_agree_on_random_and_edge_measurements() {
    let mut rng = Rng(29);
    let mut clamped = 0;
    let mut caught = 0;
    let mut flips = 0;
    let cases = 40_000;
    for _ in 0..cases {
        let law = random_law(&mut rng);
        let kernel = AffineLaw::from(&law);
        let delta = if rng.chance(0.5) { 1e-6 } else { 1e-3 };
        let rho = rng.uniform(0.004, 0.6);
        let m = Measured {
            error: error_sample(&mut rng, rho, delta),
            rate: rng.uniform(-0.5, 0.5),
            integral: rng.uniform(-2.0, 2.0),
            rho,
        };
        let v = rng.uniform(-1.0, 1.0);
        let tol = law_agrees(&law, &kernel, &m, delta, v).unwrap_or_else(|why| panic!("{why}"));
        clamped += torque_cmd(&kernel, m.error, m.rate, rho, m.integral, delta).1 as u32;
        // A sign flip of the rate term must be caught wherever the flip, twice the term, exceeds
        // the tolerance.
        let flipped = AffineLaw {
            k_rate: -kernel.k_rate,
            ..kernel
        };
        if 2.0 * (kernel.k_rate * m.rate).abs() > 2.0 * tol && m.error.is_finite() {
            flips += 1;
            caught += law_agrees(&law, &flipped, &m, delta, v).is_err() as u32;
        }
    }
    // The edge cases were exercised, and every flipped law was told apart.
    assert!(clamped > cases / 10, "only {clamped} clamped cases");
    assert!(flips > cases / 3, "only {flips} flips checked");
    assert_eq!(caught, flips, "a sign-flipped rate gain passed");
}

#[test]
fn the_envelopes_and_barriers_agree() {
    let mut rng = Rng(2929);
    for _ in 0..20_000 {
        let rho_0 = rng.uniform(0.01, 1.0);
        let env = Envelope {
            rho_0,
            rho_inf: rng.uniform(0.001, 0.99) * rho_0,
            beta: rng.uniform(0.01, 1.0),
            theta_d: rng.uniform(-0.5, 0.5),
        };
        let t = if rng.chance(0.1) {
            0.0
        } else {
            rng.uniform(0.0, 500.0)
        };
        // The same expression up to the order of one addition: exp's rounding is the same, the
        // sum's at most 1 ulp apart.
        let (r_t, r_k) = (t_env::rho(&env, t), k_env::rho(&env, t));
        assert!(near(r_t, r_k, 2.0 * EPS * r_k), "rho({t}) {r_t} vs {r_k}");
        let delta = if rng.chance(0.5) { 1e-6 } else { 1e-3 };
        let e = error_sample(&mut rng, r_k, delta);
        let (b_t, b_k) = (
            t_env::barrier(e, r_k, delta),
            k_env::transform(e, r_k, delta),
        );
        assert_eq!(b_t.clamped, b_k.clamped, "clamp at e = {e}, rho = {r_k}");
        let u = clamped_ratio(e, r_k, delta);
        let eps_tol = atanh_tol(u);
        assert!(
            near(b_t.eps, b_k.eps, eps_tol),
            "eps at e = {e}: {} vs {}",
            b_t.eps,
            b_k.eps
        );
        // The factor divides eps by the same rho (1 - u)(1 + u): the eps tolerance carried
        // through, plus 2 ulp for the product and the division.
        let den = r_k * ((1.0 - u) * (1.0 + u));
        let f_tol = eps_tol / den + 2.0 * EPS * b_k.barrier.abs();
        assert!(near(b_t.factor, b_k.barrier, f_tol), "factor at e = {e}");
        assert!(b_t.eps.is_finite() && b_t.factor.is_finite(), "never NaN");
    }
}

/// Both noise generators on one stream: keys and knots exactly (integer hashes, and knots exact in
/// f64 up to the one product by the scale, the same product in both); interpolated values to 2
/// ulp of the knots' bound `2 sqrt(3) std` (one subtraction, product and sum, each order's own).
fn noise_agrees(seed: u32, instance: u32, other: u32, rng: &mut Rng) -> Result<(), String> {
    let key = t_noise::instance_key(seed, instance);
    if key != k_noise::noise_key(seed, instance) {
        return Err(format!("keys of ({seed}, {instance})"));
    }
    let rate = t_noise::rate_key(key);
    if rate != k_noise::rate_noise_key(key) {
        return Err(format!("rate keys of ({seed}, {instance})"));
    }
    let kernel_key = k_noise::noise_key(seed, other);
    let std = if rng.chance(0.1) {
        0.0
    } else {
        rng.uniform(1e-6, 0.1)
    };
    let interval = rng.uniform(0.001, 1.0);
    for _ in 0..50 {
        let k = rng.below(1 << 20) as u32;
        let (a, b) = (
            t_noise::knot(key, k, std),
            k_noise::knot_value::<f64>(kernel_key, k, std * 3f64.sqrt()),
        );
        if a.to_bits() != b.to_bits() {
            return Err(format!("knot {k} of key {key}: {a} vs {b}"));
        }
        // On a knot (frac = 0) and between knots.
        let t = if rng.chance(0.2) {
            k as f64 * interval
        } else {
            rng.uniform(0.0, 1000.0)
        };
        let (r_t, r_k) = (
            t_noise::random(key, t, interval, std),
            k_noise::random_noise_at(kernel_key, t, interval, std),
        );
        let tol = 2.0 * EPS * 2.0 * 3f64.sqrt() * std;
        if !near(r_t, r_k, tol) || (std == 0.0 && r_t != 0.0) {
            return Err(format!("noise at {t}: {r_t} vs {r_k}"));
        }
    }
    Ok(())
}

#[test]
fn the_noise_streams_agree_bit_for_bit() {
    let mut rng = Rng(7);
    let mut caught = 0;
    for _ in 0..2_000 {
        let seed = rng.next_u64() as u32;
        let instance = if rng.chance(0.1) {
            0
        } else {
            rng.next_u64() as u32
        };
        if let Err(why) = noise_agrees(seed, instance, instance, &mut rng) {
            panic!("{why}");
        }
        // The neighbouring instance's stream (an off-by-one instance id) must be told apart.
        caught += noise_agrees(seed, instance, instance.wrapping_add(1), &mut rng).is_err() as u32;
    }
    assert_eq!(caught, 2_000, "a neighbouring stream passed for this one");
}

/// A random run's samples, with the edges of the metric definitions: a delayed torque (exactly 0
/// for the first samples, its switch-on a jump with a left limit 0), samples exactly on the
/// envelope, flat saturated tops, settling and unsettling, an occasional divergence.
fn random_run(rng: &mut Rng) -> (MetricGrid, Vec<TruthSampleMetrics>) {
    let last = 20 + rng.below(300) as u32;
    let dt = rng.uniform(1e-3, 0.5);
    let grid = MetricGrid {
        dt,
        last,
        residual_start: (0.8 * last as f64).ceil() as u32,
        settle_tol: rng.uniform(1e-3, 0.05),
        theta_d: rng.uniform(-0.6, 0.6),
        tip_bound: 100.0 * rng.uniform(1.0, 10.0),
    };
    let (a, w, decay) = (
        rng.uniform(0.01, 0.8),
        rng.uniform(0.1, 3.0),
        rng.uniform(0.0, 0.1),
    );
    let (rho_0, rho_inf, beta) = (
        rng.uniform(0.1, 1.0),
        rng.uniform(0.005, 0.1),
        rng.uniform(0.01, 0.3),
    );
    let (tau_amp, tau_w, tau_cap) = (
        rng.uniform(0.1, 10.0),
        rng.uniform(0.1, 5.0),
        rng.uniform(0.5, 12.0),
    );
    let switch_on = if rng.chance(0.3) {
        rng.below(5) as u32 + 1
    } else {
        0
    };
    // Not at the first sample: a run diverged there is all zeros, whatever came later.
    let diverge_at = rng.chance(0.1).then(|| rng.below(last as u64) as u32 + 1);
    let samples = (0..=last)
        .map(|n| {
            let t = n as f64 * dt;
            let rho = (rho_0 - rho_inf) * (-beta * t).exp() + rho_inf;
            let mut e = a * (w * t).cos() * (-decay * t).exp();
            if rng.chance(0.05) {
                e = if rng.chance(0.5) { rho } else { -rho };
            }
            let raw = tau_amp * (tau_w * t + 0.3).sin();
            let mut tau = raw.clamp(-tau_cap, tau_cap);
            let mut tau_left = tau;
            if n < switch_on {
                tau = 0.0;
                tau_left = 0.0;
            } else if n == switch_on {
                tau_left = 0.0;
            }
            let w_tip = 0.01 * (2.3 * t).sin() + 1e-3 * rng.uniform(-1.0, 1.0);
            if diverge_at == Some(n) {
                e = if rng.chance(0.5) { f64::NAN } else { 150.0 };
            }
            TruthSampleMetrics {
                n,
                t,
                e,
                rho,
                w_tip,
                tau,
                tau_left,
                f: 0.5 * (1.7 * t).cos(),
                clamped: rng.chance(0.1),
                limited: raw.abs() > tau_cap,
                f_limited: rng.chance(0.05),
            }
        })
        .collect();
    (grid, samples)
}

/// The kernels' accumulator over the same samples.
fn kernel_metrics(grid: &MetricGrid, samples: &[TruthSampleMetrics]) -> Metrics {
    let cfg = MetricConfig {
        dt: grid.dt,
        last_step: grid.last,
        residual_start: grid.residual_start,
        settle_tol: grid.settle_tol,
        theta_d: grid.theta_d,
        tip_bound: grid.tip_bound,
    };
    let mut m = metrics_init::<f64>();
    for s in samples {
        let sample = Sample {
            n: s.n,
            t: s.t,
            e: s.e,
            rho: s.rho,
            w_tip: s.w_tip,
            tau: s.tau,
            tau_left: s.tau_left,
            f: s.f,
            clamped: s.clamped,
            limited: s.limited,
            f_limited: s.f_limited,
        };
        if !metrics_update(&mut m, &sample, &cfg) {
            break;
        }
    }
    Metrics::from_slots(&m)
}

/// The truth's accumulator over the samples.
fn truth_metrics(grid: &MetricGrid, samples: &[TruthSampleMetrics]) -> Metrics {
    let mut acc = TruthMetrics::new(*grid);
    for s in samples {
        if !acc.push(s) {
            break;
        }
    }
    acc.finish()
}

/// Every metric of `a` and `b`: flags, counts and presences exactly; peaks (the same parabola
/// and ratios in both) to 4 ulp; interpolated times (one crossing fraction times dt, added to
/// t - dt in each order) to 4 ulp of the horizon; trapezoid sums of n nonnegative terms: each
/// term two roundings (2 eps relative) from its exact value, each recursive sum within
/// (n - 1) eps of the sum of its terms, so the two within 2 (n + 1) eps of the sum; 2 (n + 2).
fn metrics_agree(a: &Metrics, b: &Metrics, grid: &MetricGrid) -> Result<(), String> {
    let n = grid.last as f64 + 1.0;
    let horizon = grid.last as f64 * grid.dt;
    let time_tol = 4.0 * EPS * horizon;
    let sum_tol = |x: f64| 2.0 * (n + 2.0) * EPS * x.abs();
    let peak_tol = |x: f64| 4.0 * EPS * x.abs();
    let opt = |x: Option<f64>, y: Option<f64>| match (x, y) {
        (Some(x), Some(y)) => near(x, y, time_tol),
        (None, None) => true,
        _ => false,
    };
    let checks = [
        (
            "max_e_over_rho",
            near(
                a.max_e_over_rho,
                b.max_e_over_rho,
                peak_tol(b.max_e_over_rho),
            ),
        ),
        (
            "first_violation_s",
            opt(a.first_violation_s, b.first_violation_s),
        ),
        (
            "violation_time_s",
            near(
                a.violation_time_s,
                b.violation_time_s,
                sum_tol(b.violation_time_s),
            ),
        ),
        (
            "settling_time_s",
            near(a.settling_time_s, b.settling_time_s, time_tol),
        ),
        ("settled", a.settled == b.settled),
        ("e_final_rad", a.e_final_rad == b.e_final_rad),
        (
            "theta_max_rad",
            near(a.theta_max_rad, b.theta_max_rad, peak_tol(b.theta_max_rad)),
        ),
        (
            "tip_min_m",
            near(a.tip_min_m, b.tip_min_m, peak_tol(b.tip_min_m)),
        ),
        (
            "tip_max_m",
            near(a.tip_max_m, b.tip_max_m, peak_tol(b.tip_max_m)),
        ),
        (
            "tip_residual_m",
            near(
                a.tip_residual_m,
                b.tip_residual_m,
                peak_tol(b.tip_residual_m),
            ),
        ),
        (
            "tau_max_nm",
            near(a.tau_max_nm, b.tau_max_nm, peak_tol(b.tau_max_nm)),
        ),
        ("f_max_n", near(a.f_max_n, b.f_max_n, peak_tol(b.f_max_n))),
        ("clamped_steps", a.clamped_steps == b.clamped_steps),
        ("diverged", a.diverged == b.diverged),
        ("diverged_at_s", a.diverged_at_s == b.diverged_at_s),
        (
            "effort_tau",
            near(a.effort_tau, b.effort_tau, sum_tol(b.effort_tau)),
        ),
        (
            "effort_f",
            near(a.effort_f, b.effort_f, sum_tol(b.effort_f)),
        ),
        (
            "tau_saturated_s",
            near(
                a.tau_saturated_s,
                b.tau_saturated_s,
                sum_tol(b.tau_saturated_s),
            ),
        ),
        (
            "f_saturated_s",
            near(a.f_saturated_s, b.f_saturated_s, sum_tol(b.f_saturated_s)),
        ),
    ];
    match checks.iter().find(|(_, ok)| !ok) {
        Some((name, _)) => Err(format!("{name}: truth {a:?}\nkernel {b:?}")),
        None => Ok(()),
    }
}

#[test]
fn the_metric_accumulators_agree_on_random_runs() {
    let mut rng = Rng(4);
    let (mut violated, mut diverged, mut delayed, mut caught) = (0, 0, 0, 0);
    let runs = 3_000;
    for _ in 0..runs {
        let (grid, samples) = random_run(&mut rng);
        let (t, k) = (
            truth_metrics(&grid, &samples),
            kernel_metrics(&grid, &samples),
        );
        if let Err(why) = metrics_agree(&t, &k, &grid) {
            panic!("{why}\ngrid {grid:?}");
        }
        violated += k.first_violation_s.is_some() as u32;
        diverged += k.diverged as u32;
        delayed += (samples[0].tau == 0.0) as u32;
        // Off by one sample: the kernel given every sample one step late (sample n holds the
        // values of n - 1) must disagree.
        let mut late = samples.clone();
        for n in (1..late.len()).rev() {
            let (nn, tt) = (late[n].n, late[n].t);
            late[n] = TruthSampleMetrics {
                n: nn,
                t: tt,
                ..late[n - 1]
            };
        }
        caught += metrics_agree(&t, &kernel_metrics(&grid, &late), &grid).is_err() as u32;
    }
    assert!(violated > runs / 10 && diverged > runs / 20 && delayed > runs / 10);
    assert_eq!(caught, runs, "an off-by-one run passed");
}
