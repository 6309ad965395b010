//! The per-instance metrics: the accumulator's slots, the divergence bounds, the finished
//! [`Metrics`] of a run and their columns. The kernels' accumulator (the CPU mirror and, line for
//! line, `shaders/shared/metrics.wgsl`) is [`crate::kernels::shared::metrics`]; the truth tier
//! has its own (`truth::metrics`, checked against it by `tests/truth_independent.rs`); [`crate::cpu::lanes_metrics`] runs it across lanes.
//!
//! Metrics are accumulated sample by sample as the run goes, never from stored trajectories. A
//! sample is taken at every step `t_n = n dt`, `n = 0..=steps`. The accumulator is a flat array of
//! scalars with named slots so that it maps one-to-one onto the GPU's struct-of-arrays buffer.
//! The peak-tracked maxima among them are declared once in `peaks!` ([`peak`], [`PEAKS`]), the
//! fields of a sample in [`sample`] (docs/adding-a-metric.md).

use crate::real::Real;

pub mod registry;
pub mod sample;
pub use registry::{metric, Format, MetricDef, Over, Ranked, Tolerance, METRICS, METRIC_COUNT};

/// The closest approach to the envelope, `1 - max |e|/rho`, below which a run's torque and force
/// peaks are flagged unresolved ([`Metrics::peaks_unresolved`], the `peaks_unresolved` column).
/// Measured on 40 tight envelopes (proposed law, rho_inf 0.004-0.02, beta 0.08-0.25, 80 s,
/// `docs/convergence.md` section D): at or above 5e-3 the kernel's `tau_max_nm` is within 1.0 %
/// and `f_max_n` within 0.04 % of the 16-element truth, whose 8-element run agrees to 0.2 %;
/// below 2.5e-3 the kernel's torque peak is 6 % to 99 % low, and the truth's own changes by up
/// to 99 % between 8 and 16 elements.
pub const PEAK_RESOLVED_MARGIN: f64 = 5e-3;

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
        /// max of the tip deflection w(l, t), m.
        TIP_MAX = 7;
        /// max |w(l, t)| over samples with n >= residual_start (the last 20 % of the horizon), m.
        TIP_RESIDUAL = 8;
        /// max |tau| applied, N m; max |f|, N.
        TAU_MAX = 9;
        /// max |f| applied, N.
        F_MAX = 10;
        /// Number of samples at which the barrier clamp was active.
        CLAMPED = 11;
        /// 1 once the state left the finite range (|e| >= 100 rad, |w(l)| >= 100 l, or not finite).
        DIVERGED = 12;
        /// Time of divergence, s; -1 while none.
        DIVERGED_AT = 13;
        /// int tau^2 dt, N^2 m^2 s; int f^2 dt, N^2 s (trapezoid rule).
        EFFORT_TAU = 14;
        /// int f^2 dt, N^2 s (trapezoid rule).
        EFFORT_F = 15;
        /// Internal: |e| - rho and |e| - settle_tol at the previous sample (for interpolation).
        PREV_VIOLATION_GAP = 16;
        /// Internal: |e| - settle_tol at the previous sample.
        PREV_SETTLE_GAP = 17;
        /// Number of samples folded in (a finished run has `steps + 1`, a diverged one fewer). Lets the
        /// host tell a completed GPU run from zeros read back.
        SAMPLES = 18;
        /// Internal: the two previous values of each peak-tracked quantity, for the parabolic peak
        /// refinement (see [`crate::kernels::shared::metrics::refine_peak`]), two slots per quantity in
        /// [`super::peak`] order ([`super::peak_prev`]).
        PEAK_PREV = 19;
        /// Time the actuator limited the applied torque (magnitude or slew rate), s (trapezoid
        /// weights on the sample grid, as `VIOLATION_TIME`).
        TAU_SATURATED = PEAK_PREV + 2 * super::peak::COUNT;
        /// Time the thrusters' limit decided the tip force, s (as `TAU_SATURATED`).
        F_SATURATED = TAU_SATURATED + 1;
        /// Number of slots.
        COUNT = F_SATURATED + 1;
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

/// When a peak-tracked quantity is sampled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PeakWindow {
    /// Every sample of the run (a quantity of [`crate::kernels::shared::metrics::peak_values`]).
    EverySample,
    /// The samples with n >= residual_start (the last 20 % of the horizon), refined once both
    /// earlier samples of the parabola are inside the window.
    Residual,
}

/// Declares the peak-tracked maxima: their indices [`peak`], the slots they track [`PEAKS`],
/// their windows and names; every row's maximum is the slot of the same name in [`slot`].
macro_rules! peaks {
    ($( $(#[$doc:meta])* $name:ident: $window:ident; )*) => {
        #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
        #[repr(usize)]
        enum PeakIndex { $($name),* }

        /// The peak-tracked maxima, numbered in declaration order: peak `k` keeps its running
        /// maximum in slot `PEAKS[k]` and its two previous values in `peak_prev(k)` and the slot
        /// after it (also emitted as WGSL constants `M_PEAK_<NAME>`).
        pub mod peak {
            $( $(#[$doc])* pub const $name: usize = super::PeakIndex::$name as usize; )*
            /// Number of peak-tracked maxima.
            pub const COUNT: usize = [$($name),*].len();
            /// Number of them tracked at every sample (the first ones, see
            /// [`super::PeakWindow::EverySample`]).
            pub const EVERY_SAMPLE: usize = super::every_sample_count(&super::PEAK_WINDOWS);
        }

        /// The slot of each peak-tracked maximum, in [`peak`] order.
        pub const PEAKS: [usize; peak::COUNT] = [$(slot::$name),*];
        /// When each peak is sampled, in [`peak`] order.
        pub const PEAK_WINDOWS: [PeakWindow; peak::COUNT] = [$(PeakWindow::$window),*];
        /// Every peak by name, in [`peak`] order (emitted as WGSL constants `M_PEAK_<NAME>`).
        pub const PEAK_NAMED: [(&str, usize); peak::COUNT] = [$((stringify!($name), peak::$name)),*];
    };
}

peaks! {
    /// |e| / rho.
    MAX_E_OVER_RHO: EverySample;
    /// theta.
    THETA_MAX: EverySample;
    /// w(l).
    TIP_MAX: EverySample;
    /// -w(l).
    TIP_MIN: EverySample;
    /// |tau|: its parabola is not refined from a sample where the applied torque is exactly 0 (a
    /// delayed torque before its switch-on: the parabola would span the jump;
    /// `crate::kernels::shared::metrics::metrics_update`).
    TAU_MAX: EverySample;
    /// |f|.
    F_MAX: EverySample;
    /// |w(l)| in the residual window.
    TIP_RESIDUAL: Residual;
}

/// The number of leading [`PeakWindow::EverySample`] rows; compilation fails where one follows a
/// windowed row (the every-sample peaks are folded by one loop over `0..EVERY_SAMPLE`).
const fn every_sample_count(windows: &[PeakWindow]) -> usize {
    let mut n = 0;
    while n < windows.len() && matches!(windows[n], PeakWindow::EverySample) {
        n += 1;
    }
    let mut k = n;
    while k < windows.len() {
        assert!(
            !matches!(windows[k], PeakWindow::EverySample),
            "every-sample peaks come first"
        );
        k += 1;
    }
    n
}

/// The first of peak `k`'s two `PEAK_PREV` slots (its values at the two previous samples).
pub const fn peak_prev(k: usize) -> usize {
    slot::PEAK_PREV + 2 * k
}

/// Finished metrics of one run, in SI units, as written to `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// max over samples of |e| / rho (dimensionless).
    pub max_e_over_rho: f64,
    /// None when |e| < rho throughout.
    pub first_violation_s: Option<f64>,
    /// Total time with |e| >= rho, s.
    pub violation_time_s: f64,
    /// Last time |e| > settle_tol, s (0 when never above; the last sample's time when still above).
    pub settling_time_s: f64,
    /// Whether |e| <= settle_tol at the end of the run.
    pub settled: bool,
    /// e at the last finite sample, rad.
    pub e_final_rad: f64,
    /// max theta, rad.
    pub theta_max_rad: f64,
    /// min of the tip deflection w(l, t), m.
    pub tip_min_m: f64,
    /// max of the tip deflection w(l, t), m.
    pub tip_max_m: f64,
    /// max |w(l, t)| over the last 20 % of the horizon, m (residual vibration).
    pub tip_residual_m: f64,
    /// max |tau| applied, N m.
    pub tau_max_nm: f64,
    /// max |f| applied, N.
    pub f_max_n: f64,
    /// Number of samples at which the barrier clamp was active.
    pub clamped_steps: u64,
    /// Whether the state left the finite range (see [`DIVERGED_E_RAD`] and the bounds after it).
    pub diverged: bool,
    /// Time of divergence, s; None when the run did not diverge.
    pub diverged_at_s: Option<f64>,
    /// Torque effort int tau^2 dt, N^2 m^2 s.
    pub effort_tau: f64,
    /// Tip-force effort int f^2 dt, N^2 s.
    pub effort_f: f64,
    /// Time the actuator limited the applied torque (`act.*`: magnitude or slew rate), s; 0
    /// without limits.
    pub tau_saturated_s: f64,
    /// Time the tip thrusters' limit (`act.f_max_n`) decided the tip force, s; 0 without it.
    pub f_saturated_s: f64,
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
            tau_saturated_s: g(TAU_SATURATED),
            f_saturated_s: g(F_SATURATED),
        }
    }

    /// Reads a finished kernel accumulator of a run over `[0, horizon_s]`, its times clamped to the
    /// horizon: an f32 kernel forms t = n dt in f32, which at the last step can lie a few ulps past
    /// the horizon (40.000004 s for 40 s), and no time of a run may lie after its end. In f64,
    /// t = n dt is formed as the horizon is, so nothing changes there.
    pub fn from_kernel_slots<R: Real>(m: &[R], horizon_s: f64) -> Self {
        let within = |t: f64| t.min(horizon_s);
        let mut r = Self::from_slots(m);
        r.first_violation_s = r.first_violation_s.map(within);
        r.violation_time_s = within(r.violation_time_s);
        r.settling_time_s = within(r.settling_time_s);
        r.diverged_at_s = r.diverged_at_s.map(within);
        r.tau_saturated_s = within(r.tau_saturated_s);
        r.f_saturated_s = within(r.f_saturated_s);
        r
    }

    /// Whether |e| < rho held throughout and the run did not diverge.
    pub fn inside_envelope(&self) -> bool {
        self.first_violation_s.is_none() && !self.diverged
    }

    /// Whether `tau_max_nm` and `f_max_n` are not resolved by either tier: the run came within
    /// [`PEAK_RESOLVED_MARGIN`] of the envelope (or left it, or diverged). There the unsaturated
    /// barrier law's torque grows like `1 / (1 - max |e|/rho)`, and that closest approach is
    /// what the tiers resolve least in relative terms (`docs/convergence.md`, section D).
    pub fn peaks_unresolved(&self) -> bool {
        self.diverged || !(1.0 - self.max_e_over_rho >= PEAK_RESOLVED_MARGIN)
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

    /// Issue 24, item 10: an f32 kernel's last sample lies at f32(n) * f32(dt), past the horizon;
    /// the settling time of an unsettled run is the horizon, not 40.000004 s.
    #[test]
    fn f32_times_past_the_horizon_are_the_horizon() {
        let (steps, dt) = (1224_u32, 40.0 / 1224.0);
        let last = steps as f32 * dt as f32;
        assert!(f64::from(last) > 40.0, "f32 lands past the horizon");
        let mut m = crate::kernels::shared::metrics::metrics_init::<f32>();
        m[slot::SETTLING_TIME] = last;
        m[slot::VIOLATION_TIME] = last;
        m[slot::PREV_SETTLE_GAP] = 1.0;
        let horizon_s = steps as f64 * dt;
        let r = Metrics::from_kernel_slots(&m, horizon_s);
        assert_eq!(
            (r.settling_time_s, r.violation_time_s),
            (horizon_s, horizon_s)
        );
        assert_eq!(r.first_violation_s, None);
        let early = Metrics::from_kernel_slots(&m, 50.0);
        assert_eq!(early.settling_time_s, f64::from(last), "inside: unchanged");
    }
}
