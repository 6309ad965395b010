//! CPU mirror of `shaders/shared/metrics.wgsl`: the kernels' per-instance metric accumulator (the
//! CPU mirror and the GPU; the truth tier has its own, `truth::metrics`), the same functions with the same operations in the same
//! order. Its slots, peaks, the divergence bounds and the finished [`crate::metrics::Metrics`] are
//! in [`crate::metrics`]; the fields of its [`Sample`] in [`crate::metrics::sample`].

use crate::metrics::sample::with_sample_fields;
use crate::metrics::{
    peak, peak_prev, slot, DIVERGED_E_RAD, DIVERGED_INPUT, PEAKS, PEAK_IN_RESIDUAL,
};
use crate::real::Real;

/// Folds `x` (the value at sample n) into the running maximum `m[max_slot]`, refining an interior
/// peak at sample n - 1 by the parabola through samples n - 2, n - 1, n. A plain sampled maximum
/// is only second-order accurate in dt; the refined one converges with the scheme itself.
/// `prev` is the first of the quantity's two `PEAK_PREV` slots. `refine` allows the refinement of
/// the peak at n - 1 (false for the first sample of a window).
#[inline]
pub fn refine_peak<R: Real>(
    m: &mut [R; slot::COUNT],
    max_slot: usize,
    prev: usize,
    x: R,
    n: u32,
    refine: bool,
) {
    let p1 = m[prev];
    let p2 = m[prev + 1];
    if n >= 2 && refine && p1 >= p2 && p1 >= x {
        let curv = R::from_f64(2.0) * p1 - p2 - x;
        if curv > R::zero() {
            let d = p2 - x;
            let peak = p1 + d * d / (R::from_f64(8.0) * curv);
            m[max_slot] = m[max_slot].max(peak);
        }
    }
    m[max_slot] = m[max_slot].max(x);
    m[prev + 1] = p1;
    m[prev] = x;
}

/// Declares [`Sample`] from the one list of its fields, [`with_sample_fields`].
macro_rules! sample_struct {
    ($( $(#[$doc:meta])* $name:ident: $ty:ident; )*) => {
        /// One sample of the run, as every backend produces it (its fields are declared in
        /// `crate::metrics::sample`, which also generates the WGSL `struct Sample`).
        #[derive(Debug, Clone, Copy)]
        pub struct Sample<R> {
            $( $(#[$doc])* pub $name: $ty, )*
        }
    };
}
with_sample_fields!(sample_struct);

/// Run-wide constants the accumulator needs.
#[derive(Debug, Clone, Copy)]
pub struct MetricConfig<R> {
    /// Time step, s.
    pub dt: R,
    /// Index of the last sample (= number of steps).
    pub last_step: u32,
    /// First sample index of the residual window (last 20 % of the horizon).
    pub residual_start: u32,
    /// Settling tolerance on |e|, rad.
    pub settle_tol: R,
    /// theta_d, rad (theta = e + theta_d).
    pub theta_d: R,
    /// Divergence bound on |w(l)|, m.
    pub tip_bound: R,
}

/// A fresh accumulator (all slots as before the first sample).
pub fn metrics_init<R: Real>() -> [R; slot::COUNT] {
    let mut m = [R::zero(); slot::COUNT];
    m[slot::FIRST_VIOLATION] = R::from_f64(-1.0);
    m[slot::DIVERGED_AT] = R::from_f64(-1.0);
    m
}

/// Whether a sample is outside the finite range (then the run is flagged diverged and frozen).
#[inline]
pub fn sample_diverged<R: Real>(s: &Sample<R>, tip_bound: R) -> bool {
    let e_ok = s.e.abs() < R::from_f64(DIVERGED_E_RAD);
    let w_ok = s.w_tip.abs() < tip_bound;
    let bound = R::from_f64(DIVERGED_INPUT);
    let u_ok = s.tau.is_finite() && s.f.is_finite() && s.tau.abs() < bound && s.f.abs() < bound;
    !(e_ok && w_ok && u_ok)
}

/// The peak-tracked quantities of sample `s`, in [`peak`] order (the registry's `[peak ...]`
/// rows, column order): one line per peak.
#[inline]
pub fn peak_values<R: Real>(s: &Sample<R>, c: &MetricConfig<R>) -> [R; peak::COUNT] {
    [
        s.e.abs() / s.rho, // MAX_E_OVER_RHO
        s.e + c.theta_d,   // THETA_MAX
        -s.w_tip,          // TIP_MIN (kept as max of -w)
        s.w_tip,           // TIP_MAX
        s.w_tip.abs(),     // TIP_RESIDUAL
        s.tau.abs(),       // TAU_MAX
        s.f.abs(),         // F_MAX
    ]
}

/// The first sample of peak `k`'s window ([`crate::metrics::PeakWindow`]).
#[inline]
pub fn peak_window_start<R: Real>(k: usize, c: &MetricConfig<R>) -> u32 {
    if PEAK_IN_RESIDUAL[k] {
        c.residual_start
    } else {
        0
    }
}

/// Folds sample `n` into every running maximum inside its window: the window's first sample
/// starts the maximum and both previous values, a later one refines it ([`refine_peak`]) once
/// both earlier samples of the parabola are inside the window.
#[inline]
pub fn fold_peaks<R: Real>(
    m: &mut [R; slot::COUNT],
    now: &[R; peak::COUNT],
    c: &MetricConfig<R>,
    n: u32,
) {
    for (k, &x) in now.iter().enumerate() {
        let start = peak_window_start(k, c);
        if n == start {
            m[PEAKS[k]] = x;
            m[peak_prev(k)] = x;
            m[peak_prev(k) + 1] = x;
        } else if n > start {
            // The torque's parabola must not start before a delayed torque's switch-on (exactly 0
            // there): it would span the jump (1.6 N m too high for Case 1 at any small delay).
            let tau_on = k != peak::TAU_MAX || m[peak_prev(k) + 1] != R::zero();
            refine_peak(m, PEAKS[k], peak_prev(k), x, n, n >= start + 2 && tau_on);
        }
    }
}

/// A later sample: the first violation and the settling time, each interpolated linearly between
/// the previous sample and this one.
#[inline]
pub fn metric_crossings<R: Real>(
    m: &mut [R; slot::COUNT],
    s: &Sample<R>,
    c: &MetricConfig<R>,
    violation_gap: R,
    settle_gap: R,
) {
    use slot::*;
    let zero = R::zero();
    let prev_v = m[PREV_VIOLATION_GAP];
    if m[FIRST_VIOLATION] < zero && violation_gap >= zero {
        // prev_v < 0 here: the crossing lies inside (t - dt, t].
        m[FIRST_VIOLATION] = s.t - c.dt + c.dt * (-prev_v) / (violation_gap - prev_v);
    }
    let prev_s = m[PREV_SETTLE_GAP];
    if settle_gap > zero {
        m[SETTLING_TIME] = s.t;
    } else if prev_s > zero {
        m[SETTLING_TIME] = s.t - c.dt + c.dt * prev_s / (prev_s - settle_gap);
    }
}

/// The time integrals (trapezoid weights on the sample grid 0..=last_step) and the counts.
#[inline]
pub fn metric_totals<R: Real>(
    m: &mut [R; slot::COUNT],
    s: &Sample<R>,
    c: &MetricConfig<R>,
    violation_gap: R,
) {
    use slot::*;
    let zero = R::zero();
    // Trapezoid weight of this sample on the grid 0..=last_step.
    let weight = if s.n == 0 || s.n == c.last_step {
        c.dt * R::from_f64(0.5)
    } else {
        c.dt
    };
    if violation_gap >= zero {
        m[VIOLATION_TIME] += weight;
    }
    if s.limited {
        m[TAU_SATURATED] += weight;
    }
    if s.f_limited {
        m[F_SATURATED] += weight;
    }
    m[E_FINAL] = s.e;
    if s.clamped {
        m[CLAMPED] += R::one();
    }
    // Trapezoid halves: the half interval before the sample with the left limit, the one after
    // with the right limit, so a jump on a sample costs no O(dt) error.
    let half = c.dt * R::from_f64(0.5);
    let w_before = if s.n == 0 { zero } else { half };
    let w_after = if s.n == c.last_step { zero } else { half };
    m[EFFORT_TAU] += w_before * s.tau_left * s.tau_left + w_after * s.tau * s.tau;
    m[EFFORT_F] += weight * s.f * s.f;
}

/// One verdict: max |e|/rho >= 1 exactly when a violation was recorded. The parabola through
/// three samples inside the envelope may overshoot 1 (it is an estimate between samples), and a
/// ratio at a violating sample may round below 1; neither may contradict the samples' verdict.
#[inline]
pub fn envelope_verdict<R: Real>(m: &mut [R; slot::COUNT]) {
    use slot::*;
    let one_below = R::one() - R::from_f64(0.5 * R::EPSILON);
    if m[FIRST_VIOLATION] >= R::zero() {
        m[MAX_E_OVER_RHO] = m[MAX_E_OVER_RHO].max(R::one());
    } else {
        m[MAX_E_OVER_RHO] = m[MAX_E_OVER_RHO].min(one_below);
    }
}

/// Folds one sample into the accumulator. Returns false when the sample diverged (the accumulator
/// then holds the divergence flag and time, and the caller stops stepping this instance).
/// Operation order is mirrored in `shaders/shared/metrics.wgsl`, step for step.
pub fn metrics_update<R: Real>(
    m: &mut [R; slot::COUNT],
    s: &Sample<R>,
    c: &MetricConfig<R>,
) -> bool {
    use slot::*;
    let zero = R::zero();
    if sample_diverged(s, c.tip_bound) {
        m[DIVERGED] = R::one();
        m[DIVERGED_AT] = s.t;
        return false;
    }
    let abs_e = s.e.abs();
    let violation_gap = abs_e - s.rho;
    let settle_gap = abs_e - c.settle_tol;
    fold_peaks(m, &peak_values(s, c), c, s.n);
    if s.n == 0 {
        if violation_gap >= zero {
            m[FIRST_VIOLATION] = zero;
        }
    } else {
        metric_crossings(m, s, c, violation_gap, settle_gap);
    }
    if s.n == 0 && settle_gap > zero {
        m[SETTLING_TIME] = zero;
    }
    metric_totals(m, s, c, violation_gap);
    envelope_verdict(m);
    m[PREV_VIOLATION_GAP] = violation_gap;
    m[PREV_SETTLE_GAP] = settle_gap;
    m[SAMPLES] += R::one();
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::Metrics;

    fn cfg() -> MetricConfig<f64> {
        MetricConfig {
            dt: 0.1,
            last_step: 10,
            residual_start: 8,
            settle_tol: 0.01,
            theta_d: 0.5,
            tip_bound: 500.0,
        }
    }

    #[test]
    fn interpolated_crossings() {
        let c = cfg();
        let mut m = metrics_init::<f64>();
        // e rises linearly from 0 to 1 over the run; rho = 0.45 constant: crossing at e = 0.45, t = 0.45.
        for n in 0..=10u32 {
            let t = n as f64 * 0.1;
            let s = Sample {
                n,
                t,
                e: t,
                rho: 0.45,
                w_tip: 0.0,
                tau: 1.0,
                tau_left: 1.0,
                f: 0.0,
                clamped: false,
                limited: false,
                f_limited: false,
            };
            assert!(metrics_update(&mut m, &s, &c));
        }
        let r = Metrics::from_slots(&m);
        assert!((r.first_violation_s.unwrap() - 0.45).abs() < 1e-12);
        // Samples at 0.5..=1.0 are outside: weights 0.1 * 5 + 0.05 (last) = 0.55.
        assert!((r.violation_time_s - 0.55).abs() < 1e-12);
        assert!((r.settling_time_s - 1.0).abs() < 1e-12 && !r.settled);
        assert!((r.effort_tau - 1.0).abs() < 1e-12);
    }

    #[test]
    fn divergence_is_recorded_not_propagated() {
        let c = cfg();
        let mut m = metrics_init::<f64>();
        let s = Sample {
            n: 0,
            t: 0.0,
            e: -0.5,
            rho: 0.6,
            w_tip: 0.0,
            tau: 1.0,
            tau_left: 1.0,
            f: 0.0,
            clamped: false,
            limited: false,
            f_limited: false,
        };
        assert!(metrics_update(&mut m, &s, &c));
        let s = Sample {
            n: 1,
            t: 0.1,
            e: f64::NAN,
            ..s
        };
        assert!(!metrics_update(&mut m, &s, &c));
        let r = Metrics::from_slots(&m);
        assert!(r.diverged && r.diverged_at_s == Some(0.1));
        assert_eq!(r.e_final_rad, -0.5);
        assert!(r.fields().iter().all(|f| !f.contains("NaN")));
    }
}
