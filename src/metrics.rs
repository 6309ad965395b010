//! The per-instance metric accumulator shared by every backend (truth tier, CPU mirror, and, line
//! for line, `shaders/shared/metrics.wgsl`).
//!
//! Metrics are accumulated sample by sample as the run goes, never from stored trajectories. A
//! sample is taken at every step `t_n = n dt`, `n = 0..=steps`. The accumulator is a flat array of
//! scalars with named slots so that it maps one-to-one onto the GPU's struct-of-arrays buffer.

use crate::real::Real;

pub mod lanes;
pub mod registry;
pub use registry::{metric, Format, MetricDef, Over, Ranked, Tolerance, METRICS, METRIC_COUNT};

/// Declares the slot constants and [`slot::NAMED`], the list `wgsl_constants` emits as `M_*`.
macro_rules! slots {
    ($( $(#[$doc:meta])* $name:ident = $v:expr; )*) => {
        $( $(#[$doc])* pub const $name: usize = $v; )*
        /// Every slot constant by name, in declaration order (emitted as WGSL constants `M_<NAME>`
        /// by [`crate::scheme::layout::shared_wgsl_constants`]).
        pub const NAMED: &[(&str, usize)] = &[$( (stringify!($name), $name) ),*];
    };
}

/// Slot indices of the accumulator (also emitted as WGSL constants `M_*`, from [`slot::NAMED`]).
pub mod slot {
    slots! {
        /// max over samples of |e| / rho.
        MAX_E_OVER_RHO = 0;
        /// First time |e| >= rho, s, linearly interpolated between samples; -1 while none.
        FIRST_VIOLATION = 1;
        /// Total time with |e| >= rho, s (trapezoid weights on the sample grid).
        VIOLATION_TIME = 2;
        /// Last time |e| > settle_tol, s (interpolated downward crossing; the last sample's time when
        /// still above; 0 when never above).
        SETTLING_TIME = 3;
        /// e at the last finite sample, rad.
        E_FINAL = 4;
        /// max theta, rad.
        THETA_MAX = 5;
        /// -min and max of the tip deflection w(l, t), m (the minimum is kept as a maximum of -w).
        TIP_MIN = 6;
        TIP_MAX = 7;
        /// max |w(l, t)| over samples with n >= residual_start (the last 20 % of the horizon), m.
        TIP_RESIDUAL = 8;
        /// max |tau| applied, N m; max |f|, N.
        TAU_MAX = 9;
        F_MAX = 10;
        /// Number of samples at which the barrier clamp was active.
        CLAMPED = 11;
        /// 1 once the state left the finite range (|e| >= 100 rad, |w(l)| >= 100 l, or not finite).
        DIVERGED = 12;
        /// Time of divergence, s; -1 while none.
        DIVERGED_AT = 13;
        /// int tau^2 dt, N^2 m^2 s; int f^2 dt, N^2 s (trapezoid rule).
        EFFORT_TAU = 14;
        EFFORT_F = 15;
        /// Internal: |e| - rho and |e| - settle_tol at the previous sample (for interpolation).
        PREV_VIOLATION_GAP = 16;
        PREV_SETTLE_GAP = 17;
        /// Number of samples folded in (a finished run has `steps + 1`, a diverged one fewer). Lets the
        /// host tell a completed GPU run from zeros read back.
        SAMPLES = 18;
        /// Internal: the two previous values of each peak-tracked quantity, for the parabolic peak
        /// refinement (see [`super::refine_peak`]), two slots per quantity in [`super::PEAKS`] order.
        PEAK_PREV = 19;
        /// Number of slots.
        COUNT = PEAK_PREV + 2 * 7;
    }
}

/// Divergence bounds (also emitted to WGSL): |e| beyond this many rad ...
pub const DIVERGED_E_RAD: f64 = 100.0;
/// ... or |w(l)| beyond this many beam lengths ...
pub const DIVERGED_TIP_PER_L: f64 = 100.0;
/// ... or a torque or tip force beyond 2^50 (about 1.1e15) N m or N: the law then demands an
/// unbounded input, and the effort integrals (sums of tau^2 dt) would overflow f32 (3.4e38) in a
/// long run. A power of two, exact in f32 and f64, so both kernels compare the same bound.
pub const DIVERGED_INPUT: f64 = 1125899906842624.0;

/// Peak-tracked maxima, in the order of their `PEAK_PREV` slot pairs: |e|/rho, theta, w(l), -w(l),
/// |tau|, |f|, |w(l)| in the residual window.
pub const PEAKS: [usize; 7] = [
    slot::MAX_E_OVER_RHO,
    slot::THETA_MAX,
    slot::TIP_MAX,
    slot::TIP_MIN,
    slot::TAU_MAX,
    slot::F_MAX,
    slot::TIP_RESIDUAL,
];

/// Folds `x` (the value at sample n) into the running maximum `m[max_slot]`, refining an interior
/// peak at sample n - 1 by the parabola through samples n - 2, n - 1, n. A plain sampled maximum
/// is only second-order accurate in dt; the refined one converges with the scheme itself.
/// `prev` is the first of the quantity's two `PEAK_PREV` slots. `refine` allows the refinement of
/// the peak at n - 1 (false for the first sample of a window).
#[inline]
pub fn refine_peak<R: Real>(m: &mut [R; slot::COUNT], max_slot: usize, prev: usize, x: R, n: u32, refine: bool) {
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

/// One sample of the run, as every backend produces it.
#[derive(Debug, Clone, Copy)]
pub struct Sample<R> {
    /// Step index n (t = n dt).
    pub n: u32,
    /// Time, s.
    pub t: R,
    /// True attitude error e = theta - theta_d, rad (the envelope is judged on the true error).
    pub e: R,
    /// Envelope rho(t), rad.
    pub rho: R,
    /// Tip deflection w(l, t), m.
    pub w_tip: R,
    /// Applied hub torque, N m (right limit at t); tip force, N.
    pub tau: R,
    /// Applied torque's left limit at t (differs from `tau` only where the delayed torque switches
    /// on), N m: the effort integral takes the half interval before t with it.
    pub tau_left: R,
    pub f: R,
    /// Whether the controller's barrier clamp was active at this sample.
    pub clamped: bool,
}

/// Run-wide constants the accumulator needs.
#[derive(Debug, Clone, Copy)]
pub struct MetricConfig<R> {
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

/// Folds one sample into the accumulator. Returns false when the sample diverged (the accumulator
/// then holds the divergence flag and time, and the caller stops stepping this instance).
/// Operation order is mirrored in `shaders/shared/metrics.wgsl`.
pub fn metrics_update<R: Real>(m: &mut [R; slot::COUNT], s: &Sample<R>, c: &MetricConfig<R>) -> bool {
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
    let theta = s.e + c.theta_d;
    // Trapezoid weight of this sample on the grid 0..=last_step.
    let weight = if s.n == 0 || s.n == c.last_step { c.dt * R::from_f64(0.5) } else { c.dt };

    if s.n == 0 {
        // Every running maximum starts at the first sample (TIP_MIN is kept as max of -w).
        let first = [abs_e / s.rho, theta, s.w_tip, -s.w_tip, s.tau.abs(), s.f.abs()];
        for (k, &x) in first.iter().enumerate() {
            m[PEAKS[k]] = x;
            m[PEAK_PREV + 2 * k] = x;
            m[PEAK_PREV + 2 * k + 1] = x;
        }
        if violation_gap >= zero {
            m[FIRST_VIOLATION] = zero;
        }
    } else {
        let now = [abs_e / s.rho, theta, s.w_tip, -s.w_tip, s.tau.abs(), s.f.abs()];
        for (k, &x) in now.iter().enumerate() {
            refine_peak(m, PEAKS[k], PEAK_PREV + 2 * k, x, s.n, true);
        }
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
    if s.n >= c.residual_start {
        // Refine only once both earlier samples of the parabola are inside the window.
        refine_peak(m, TIP_RESIDUAL, PEAK_PREV + 12, s.w_tip.abs(), s.n, s.n >= c.residual_start + 2);
    }
    if s.n == 0 && settle_gap > zero {
        m[SETTLING_TIME] = zero;
    }
    if violation_gap >= zero {
        m[VIOLATION_TIME] += weight;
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
    // One verdict: max |e|/rho >= 1 exactly when a violation was recorded. The parabola through
    // three samples inside the envelope may overshoot 1 (it is an estimate between samples), and a
    // ratio at a violating sample may round below 1; neither may contradict the samples' verdict.
    let one_below = R::one() - R::from_f64(0.5 * R::EPSILON);
    if m[FIRST_VIOLATION] >= zero {
        m[MAX_E_OVER_RHO] = m[MAX_E_OVER_RHO].max(R::one());
    } else {
        m[MAX_E_OVER_RHO] = m[MAX_E_OVER_RHO].min(one_below);
    }
    m[PREV_VIOLATION_GAP] = violation_gap;
    m[PREV_SETTLE_GAP] = settle_gap;
    m[SAMPLES] += R::one();
    true
}

/// Finished metrics of one run, in SI units, as written to `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    pub max_e_over_rho: f64,
    /// None when |e| < rho throughout.
    pub first_violation_s: Option<f64>,
    pub violation_time_s: f64,
    pub settling_time_s: f64,
    /// Whether |e| <= settle_tol at the end of the run.
    pub settled: bool,
    pub e_final_rad: f64,
    pub theta_max_rad: f64,
    pub tip_min_m: f64,
    pub tip_max_m: f64,
    pub tip_residual_m: f64,
    pub tau_max_nm: f64,
    pub f_max_n: f64,
    pub clamped_steps: u64,
    pub diverged: bool,
    pub diverged_at_s: Option<f64>,
    pub effort_tau: f64,
    pub effort_f: f64,
}

/// The unit of every metric column (`DIR/run.toml`'s `[units]`; "1": dimensionless, "flag": 0/1,
/// "count": a number of samples), in column order: derived from [`METRICS`].
pub const COLUMN_UNITS: [(&str, &str); METRIC_COUNT] = {
    let mut out = [("", ""); METRIC_COUNT];
    let mut i = 0;
    while i < METRIC_COUNT {
        out[i] = (METRICS[i].key, METRICS[i].unit);
        i += 1;
    }
    out
};

impl Metrics {
    /// Column names, in order (the keys of [`METRICS`]). The first fifteen are the contract of
    /// `simulate`.
    pub const HEADER: [&'static str; METRIC_COUNT] = {
        let mut out = [""; METRIC_COUNT];
        let mut i = 0;
        while i < METRIC_COUNT {
            out[i] = METRICS[i].key;
            i += 1;
        }
        out
    };

    /// Reads a finished accumulator.
    pub fn from_slots<R: Real>(m: &[R]) -> Self {
        use slot::*;
        let g = |k: usize| m[k].to_f64();
        let opt = |x: f64| if x >= 0.0 { Some(x) } else { None };
        let diverged = g(DIVERGED) > 0.5;
        Self {
            max_e_over_rho: g(MAX_E_OVER_RHO),
            first_violation_s: opt(g(FIRST_VIOLATION)),
            violation_time_s: g(VIOLATION_TIME),
            settling_time_s: g(SETTLING_TIME),
            settled: !diverged && g(PREV_SETTLE_GAP) <= 0.0,
            e_final_rad: g(E_FINAL),
            theta_max_rad: g(THETA_MAX),
            tip_min_m: -g(TIP_MIN),
            tip_max_m: g(TIP_MAX),
            tip_residual_m: g(TIP_RESIDUAL),
            tau_max_nm: g(TAU_MAX),
            f_max_n: g(F_MAX),
            clamped_steps: g(CLAMPED).round() as u64,
            diverged,
            diverged_at_s: opt(g(DIVERGED_AT)),
            effort_tau: g(EFFORT_TAU),
            effort_f: g(EFFORT_F),
        }
    }

    /// Whether |e| < rho held throughout and the run did not diverge.
    pub fn inside_envelope(&self) -> bool {
        self.first_violation_s.is_none() && !self.diverged
    }

    /// Values as CSV fields, in [`Self::HEADER`] order (empty for None), as each metric's
    /// [`Format`] writes them.
    pub fn fields(&self) -> Vec<String> {
        METRICS.iter().map(|d| d.field(self)).collect()
    }

    /// Numeric view by column name (None for an absent optional value or an unknown name), for
    /// comparisons and tests.
    pub fn value(&self, name: &str) -> Option<f64> {
        metric(name).and_then(|d| (d.value)(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> MetricConfig<f64> {
        MetricConfig { dt: 0.1, last_step: 10, residual_start: 8, settle_tol: 0.01, theta_d: 0.5, tip_bound: 500.0 }
    }

    #[test]
    fn interpolated_crossings() {
        let c = cfg();
        let mut m = metrics_init::<f64>();
        // e rises linearly from 0 to 1 over the run; rho = 0.45 constant: crossing at e = 0.45, t = 0.45.
        for n in 0..=10u32 {
            let t = n as f64 * 0.1;
            let s = Sample { n, t, e: t, rho: 0.45, w_tip: 0.0, tau: 1.0, tau_left: 1.0, f: 0.0, clamped: false };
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
        let s = Sample { n: 0, t: 0.0, e: -0.5, rho: 0.6, w_tip: 0.0, tau: 1.0, tau_left: 1.0, f: 0.0, clamped: false };
        assert!(metrics_update(&mut m, &s, &c));
        let s = Sample { n: 1, t: 0.1, e: f64::NAN, ..s };
        assert!(!metrics_update(&mut m, &s, &c));
        let r = Metrics::from_slots(&m);
        assert!(r.diverged && r.diverged_at_s == Some(0.1));
        assert_eq!(r.e_final_rad, -0.5);
        assert!(r.fields().iter().all(|f| !f.contains("NaN")));
    }
}
