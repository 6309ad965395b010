//! The per-instance metrics: the accumulator's slots, the divergence bounds, the finished
//! [`Metrics`] of a run and their columns. The kernels' accumulator (the CPU mirror and, line for
//! line, `shaders/shared/metrics.wgsl`) is [`crate::kernels::shared::metrics`]; the truth tier
//! has its own (`truth::metrics`, checked against it by `tests/truth_independent.rs`); [`crate::cpu::lanes_metrics`] runs it across lanes.
//!
//! Metrics are accumulated sample by sample as the run goes, never from stored trajectories. A
//! sample is taken at every step `t_n = n dt`, `n = 0..=steps`. The accumulator is a flat array of
//! scalars with named slots so that it maps one-to-one onto the GPU's struct-of-arrays buffer.
//! The peak-tracked maxima among them are declared with their metrics, by the `[peak ...]` rows
//! of the registry ([`peak`], [`PEAKS`]); the fields of a sample in [`sample`]
//! (docs/adding-a-metric.md).

use crate::real::Real;

pub mod registry;
pub mod sample;
pub use registry::{
    metric, peak, peak_slot, Format, MetricDef, MetricValue, Metrics, Over, Ranked, Tolerance,
    METRICS, METRIC_COUNT, PEAKS, PEAK_NAMED, PEAK_WINDOWS,
};

/// The closest approach to the envelope, `1 - max |e|/rho`, below which a run's torque and force
/// peaks are flagged unresolved ([`peaks_unresolved`], the column of that name).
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

/// Slot indices of the accumulator (also emitted as WGSL constants `M_*`, from [`slot::NAMED`]):
/// the fixed slots, then the peak-tracked maxima (declared with their metrics in [`METRICS`],
/// re-exported here from [`peak_slot`]), then their previous values.
pub mod slot {
    pub use super::peak_slot::*;
    slots! {
        /// First time |e| >= rho, s, linearly interpolated between samples; -1 while none.
        FIRST_VIOLATION = 0;
        /// Total time with |e| >= rho, s (trapezoid weights on the sample grid).
        VIOLATION_TIME = 1;
        /// Last time |e| > settle_tol, s (interpolated downward crossing; the last sample's time when
        /// still above; 0 when never above).
        SETTLING_TIME = 2;
        /// e at the last finite sample, rad.
        E_FINAL = 3;
        /// Number of samples at which the barrier clamp was active.
        CLAMPED = 4;
        /// 1 once the state left the finite range (|e| >= 100 rad, |w(l)| >= 100 l, or not finite).
        DIVERGED = 5;
        /// Time of divergence, s; -1 while none.
        DIVERGED_AT = 6;
        /// int tau^2 dt, N^2 m^2 s (trapezoid halves with the left and right limits).
        EFFORT_TAU = 7;
        /// int f^2 dt, N^2 s (trapezoid rule).
        EFFORT_F = 8;
        /// Internal: |e| - rho at the previous sample (for interpolation).
        PREV_VIOLATION_GAP = 9;
        /// Internal: |e| - settle_tol at the previous sample.
        PREV_SETTLE_GAP = 10;
        /// Number of samples folded in (a finished run has `steps + 1`, a diverged one fewer). Lets the
        /// host tell a completed GPU run from zeros read back.
        SAMPLES = 11;
        /// Time the actuator limited the applied torque (magnitude or slew rate), s (trapezoid
        /// weights on the sample grid, as `VIOLATION_TIME`).
        TAU_SATURATED = 12;
        /// Time the thrusters' limit decided the tip force, s (as `TAU_SATURATED`).
        F_SATURATED = TAU_SATURATED + 1;
        /// The first peak-tracked maximum: peak `k`'s running maximum is slot `PEAK_MAX + k`
        /// ([`super::peak_slot`], named after it: `MAX_E_OVER_RHO`, `TAU_MAX`, ...).
        PEAK_MAX = F_SATURATED + 1;
        /// Internal: the two previous values of each peak-tracked quantity, for the parabolic peak
        /// refinement (see [`crate::kernels::shared::metrics::refine_peak`]), two slots per quantity in
        /// [`super::peak`] order ([`super::peak_prev`]).
        PEAK_PREV = PEAK_MAX + super::peak::COUNT;
        /// Number of slots.
        COUNT = PEAK_PREV + 2 * super::peak::COUNT;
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

/// When a peak-tracked quantity is sampled (its window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PeakWindow {
    /// Every sample of the run.
    EverySample,
    /// The samples with n >= residual_start (the last 20 % of the horizon), refined once both
    /// earlier samples of the parabola are inside the window.
    Residual,
}

/// Whether each peak's window is the residual one, in [`peak`] order (the executors' loops
/// over the peaks read it; emitted to WGSL as `peak_in_residual()`).
pub const PEAK_IN_RESIDUAL: [bool; peak::COUNT] = {
    let mut out = [false; peak::COUNT];
    let mut k = 0;
    while k < peak::COUNT {
        out[k] = matches!(PEAK_WINDOWS[k], PeakWindow::Residual);
        k += 1;
    }
    out
};

/// Whether a run's `tau_max_nm` and `f_max_n` are not resolved by either tier (the
/// `peaks_unresolved` column): it came within [`PEAK_RESOLVED_MARGIN`] of the envelope (or left
/// it: `max_e_over_rho` >= 1), or it diverged. There the unsaturated barrier law's torque grows
/// like `1 / (1 - max |e|/rho)`, and that closest approach is what the tiers resolve least in
/// relative terms (`docs/convergence.md`, section D). A NaN ratio is unresolved.
pub fn peaks_unresolved(max_e_over_rho: f64, diverged: bool) -> bool {
    diverged || !(1.0 - max_e_over_rho >= PEAK_RESOLVED_MARGIN)
}

/// The first of peak `k`'s two `PEAK_PREV` slots (its values at the two previous samples).
pub const fn peak_prev(k: usize) -> usize {
    slot::PEAK_PREV + 2 * k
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
