//! The metric registry: one row per column of `metrics.csv`, in column order, holding everything
//! the rest of the program says about a metric. Derived from it: the CSV header and fields
//! ([`super::Metrics::HEADER`], [`super::Metrics::fields`], [`super::Metrics::value`]), the units
//! of `run.toml` ([`super::COLUMN_UNITS`]), the ranked rows of `summary.md`
//! (`crate::sweep::summary`), the plot labels (`crate::plot::labels::metric`), the search
//! objectives (`crate::search::OBJECTIVE_METRICS`) and the conformance tolerances
//! (`crate::conform::tolerance`). The WGSL slot constants come from [`super::slot::NAMED`].
//!
//! Adding a metric (see docs/conformance.md, "Adding a metric"): one row of the `metrics!` table
//! (which generates the field of [`Metrics`] and its reading of the accumulator), plus, when it
//! needs one, a slot in [`super::slot`] and its update in
//! [`crate::kernels::shared::metrics::metrics_update`] and, line for line, in
//! `shaders/shared/metrics.wgsl` and the lanes. A peak metric is its row, marked `[peak NAME:
//! Window]`, plus one line per executor's `peak_values`; a new per-sample quantity a row of
//! [`super::sample`] (docs/adding-a-metric.md).

use super::{slot, PeakWindow};

/// Tolerance of one compared quantity: `|gpu - cpu| <= abs + rel * |cpu|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Absolute part, in the quantity's unit.
    pub abs: f64,
    /// Relative part, a fraction of |cpu|.
    pub rel: f64,
}

const fn tol(abs: f64, rel: f64) -> Tolerance {
    Tolerance { abs, rel }
}

/// Which rows a ranked metric is judged over in `summary.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Over {
    /// Every instance that did not diverge.
    All,
    /// Only instances that settled (a settling time of an unsettled run is just the horizon).
    Settled,
    /// Only instances of this law (the tip force: only the proposed law applies one).
    Law(crate::params::LawKind),
}

/// How a metric is ranked in `summary.md` (a smaller magnitude is better).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranked {
    /// Label in the summary's table (Markdown: `|` escaped).
    pub label: &'static str,
    /// Unit shown beside it ("" for none).
    pub unit: &'static str,
    /// Which rows the best and worst instance are picked from.
    pub over: Over,
}

/// How a metric's value is written to `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    /// `{:.10e}`, always present.
    Real,
    /// `{:.10e}`, empty when absent.
    Optional,
    /// `{:.10e}` of a ratio to 1, except that a value below 1 never prints as 1: rounding up to
    /// `1.0000000000e0` would break the envelope rule (>= 1 exactly when violated) in the file.
    Ratio,
    /// An integer (a 0/1 flag or a count of samples).
    Integer,
}

/// One metric: a column of `metrics.csv`.
#[derive(Clone, Copy)]
pub struct MetricDef {
    /// Column name.
    pub key: &'static str,
    /// Unit in `run.toml`'s `[units]` ("1": dimensionless, "flag": 0/1, "count": samples).
    pub unit: &'static str,
    /// Axis label of plots, with its unit in parentheses (the title is the part before " (").
    pub label: &'static str,
    /// Ranked in `summary.md` (best and worst instance), and over which rows.
    pub ranked: Option<Ranked>,
    /// Whether a search may weight its worst case over the uncertainty set in `[objective]`.
    pub objective: bool,
    /// GPU-vs-mirror tolerances of `flexsweep conform` (see `crate::conform::tolerance`).
    pub tol_f64: Tolerance,
    /// The same for f32 kernels (`tol_f64` is for f64 kernels).
    pub tol_f32: Tolerance,
    /// How the CSV field is written.
    pub format: Format,
    /// The value of a finished run (None: absent).
    pub value: fn(&Metrics) -> Option<f64>,
}

impl MetricDef {
    /// The CSV field of this metric for `m`.
    pub fn field(&self, m: &Metrics) -> String {
        match ((self.value)(m), self.format) {
            (None, _) => String::new(),
            (Some(x), Format::Integer) => (x as u64).to_string(),
            (Some(x), Format::Ratio) => ratio_field(x),
            (Some(x), _) => format!("{x:.10e}"),
        }
    }
}

/// `x` with `decimals` decimals (`{:.N}`), a value below 1 that would round up to 1 written
/// `0.99...9` instead: for the screen, where the envelope rule must hold as in `metrics.csv`.
pub fn fixed_below_one(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if x < 1.0 && s.parse::<f64>().is_ok_and(|p| p >= 1.0) {
        return format!("0.{}", "9".repeat(decimals));
    }
    s
}

/// The largest 11-digit value below 1, written as `{:.10e}` writes it.
const BELOW_ONE: &str = "9.9999999999e-1";

/// `{:.10e}` of `x`, with a value below 1 that would round up to 1 written as [`BELOW_ONE`].
fn ratio_field(x: f64) -> String {
    let s = format!("{x:.10e}");
    if x < 1.0 && s.parse::<f64>().is_ok_and(|p| p >= 1.0) {
        return BELOW_ONE.to_string();
    }
    s
}

/// f64 tolerances (see `crate::conform::tolerance` for their origin): values, crossing times and
/// counts.
const F64_VALUE: Tolerance = tol(1e-12, 1e-9);
const F64_TIME: Tolerance = tol(1e-9, 1e-9);
const F64_ANGLE_TIP: Tolerance = tol(1e-13, 1e-9);
const COUNT_EXACT: Tolerance = tol(1.0, 0.0);
/// f32 tolerances.
const F32_VALUE: Tolerance = tol(1e-5, 1e-3);
const F32_TIME: Tolerance = tol(0.05, 1e-3);
const F32_ANGLE_TIP: Tolerance = tol(2e-5, 1e-3);

const fn ranked(label: &'static str, unit: &'static str, over: Over) -> Option<Ranked> {
    Some(Ranked { label, unit, over })
}

/// A metric field's value as the registry's `value` gives it (None: absent).
pub trait MetricValue {
    /// The value, as f64 (a flag is 0 or 1).
    fn metric_value(&self) -> Option<f64>;
}

impl MetricValue for f64 {
    fn metric_value(&self) -> Option<f64> {
        Some(*self)
    }
}

impl MetricValue for Option<f64> {
    fn metric_value(&self) -> Option<f64> {
        *self
    }
}

impl MetricValue for bool {
    fn metric_value(&self) -> Option<f64> {
        Some(*self as u8 as f64)
    }
}

impl MetricValue for u64 {
    fn metric_value(&self) -> Option<f64> {
        Some(*self as f64)
    }
}

/// A 0/1 flag slot, read as a bool.
fn flag(x: f64) -> bool {
    x > 0.5
}

/// A time slot that holds -1 while the event has not happened.
fn time(x: f64) -> Option<f64> {
    if x >= 0.0 {
        Some(x)
    } else {
        None
    }
}

/// Applies a row's read to a finished accumulator (`g(slot)`: the slot's value as f64).
fn read_slots<T>(g: &dyn Fn(usize) -> f64, read: impl FnOnce(&dyn Fn(usize) -> f64) -> T) -> T {
    read(g)
}

/// Declares the metrics from their rows: the [`Metrics`] struct and
/// [`Metrics::from_slots`], [`METRICS`], and from the rows marked `[peak SLOT: Window]` the
/// peak-tracked maxima (`super::peak`: their indices and count, [`PEAKS`], [`PEAK_WINDOWS`],
/// [`PEAK_NAMED`], and the slots of their maxima, [`peak_slot`], re-exported in `super::slot`).
macro_rules! metrics {
    ($(
        $(#[$doc:meta])*
        $name:ident: $ty:ty $([peak $peak:ident: $window:ident])? = $read:expr => { $($def:tt)* };
    )*) => {
        /// Finished metrics of one run, in SI units, as written to `metrics.csv` (one field per
        /// column, declared with it in [`METRICS`]).
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Metrics {
            $( $(#[$doc])* pub $name: $ty, )*
        }

        impl Metrics {
            /// Reads a finished accumulator (each field as its row in [`METRICS`] reads it).
            pub fn from_slots<R: crate::real::Real>(m: &[R]) -> Self {
                let g = |k: usize| m[k].to_f64();
                Self { $( $name: read_slots(&g, $read), )* }
            }
        }

        /// Every metric, in the column order of `metrics.csv`.
        pub const METRICS: &[MetricDef] = &[$(
            MetricDef {
                $($def)*
                value: {
                    fn value(m: &Metrics) -> Option<f64> {
                        <$ty as MetricValue>::metric_value(&m.$name)
                    }
                    value
                },
            },
        )*];

        #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
        #[repr(usize)]
        enum PeakIndex { $($( $peak, )?)* }

        /// The peak-tracked maxima, numbered in column order: peak `k` keeps its running maximum in
        /// slot `PEAKS[k]` (`slot::<NAME>`) and its two previous values in `peak_prev(k)` and the
        /// slot after it (also emitted as WGSL constants `M_PEAK_<NAME>`).
        pub mod peak {
            $($(
                /// Index of this peak-tracked maximum (its metric's row says what it holds).
                pub const $peak: usize = super::PeakIndex::$peak as usize;
            )?)*
            /// Number of peak-tracked maxima.
            pub const COUNT: usize = [$($( $peak, )?)*].len();
        }

        /// The slot of each peak-tracked maximum (after the fixed slots, in [`peak`] order),
        /// re-exported in `crate::metrics::slot`.
        pub mod peak_slot {
            $($(
                /// Slot of this peak-tracked maximum.
                pub const $peak: usize = crate::metrics::slot::PEAK_MAX + super::peak::$peak;
            )?)*
        }

        /// The slot of each peak-tracked maximum, in [`peak`] order.
        pub const PEAKS: [usize; peak::COUNT] = [$($( peak_slot::$peak, )?)*];
        /// When each peak is sampled, in [`peak`] order.
        pub const PEAK_WINDOWS: [PeakWindow; peak::COUNT] = [$($( PeakWindow::$window, )?)*];
        /// Every peak by name, in [`peak`] order (emitted as WGSL constants `M_PEAK_<NAME>`, and
        /// its slot as `M_<NAME>`).
        pub const PEAK_NAMED: [(&str, usize); peak::COUNT] =
            [$($( (stringify!($peak), peak::$peak), )?)*];
    };
}

// Every metric, in the column order of `metrics.csv` (the first fifteen are the contract of
// `simulate`; append new metrics at the end). Each row: the doc, field and type of
// [`Metrics`], a peak-tracked maximum's declaration (`[peak SLOT: Window]`, see [`super::peak`]),
// how the field reads a finished accumulator (`g(slot)`: the slot's value as f64), and the
// column's [`MetricDef`] without its `value` (which reads the field).
metrics! {
    /// max over samples of |e| / rho (dimensionless).
    max_e_over_rho: f64 [peak MAX_E_OVER_RHO: EverySample] = |g| g(slot::MAX_E_OVER_RHO) => {
        key: "max_e_over_rho",
        unit: "1",
        label: "max |e|/ρ (–)",
        ranked: ranked("max \\|e\\|/ρ", "", Over::All),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Ratio,
    };
    /// First time |e| >= rho, s; None when |e| < rho throughout.
    first_violation_s: Option<f64> = |g| time(g(slot::FIRST_VIOLATION)) => {
        key: "first_violation_s",
        unit: "s",
        label: "first envelope violation (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Optional,
    };
    /// Total time with |e| >= rho, s.
    violation_time_s: f64 = |g| g(slot::VIOLATION_TIME) => {
        key: "violation_time_s",
        unit: "s",
        label: "time outside the envelope (s)",
        ranked: ranked("time outside the envelope", "s", Over::All),
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
    };
    /// Last time |e| > settle_tol, s (0 when never above; the last sample's time when still above).
    settling_time_s: f64 = |g| g(slot::SETTLING_TIME) => {
        key: "settling_time_s",
        unit: "s",
        label: "settling time, |e| ≤ tol (s)",
        ranked: ranked("settling time (settled runs)", "s", Over::Settled),
        objective: true,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
    };
    /// Whether |e| <= settle_tol at the end of the run.
    settled: bool = |g| !flag(g(slot::DIVERGED)) && g(slot::PREV_SETTLE_GAP) <= 0.0 => {
        key: "settled",
        unit: "flag",
        label: "settled at the horizon (0/1)",
        ranked: None,
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: COUNT_EXACT,
        format: Format::Integer,
    };
    /// e at the last finite sample, rad.
    e_final_rad: f64 = |g| g(slot::E_FINAL) => {
        key: "e_final_rad",
        unit: "rad",
        label: "e at the horizon (rad)",
        ranked: ranked("\\|e\\| at the horizon", "rad", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
    };
    /// max theta, rad.
    theta_max_rad: f64 [peak THETA_MAX: EverySample] = |g| g(slot::THETA_MAX) => {
        key: "theta_max_rad",
        unit: "rad",
        label: "max θ (rad)",
        ranked: ranked("max θ", "rad", Over::All),
        objective: false,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Real,
    };
    /// min of the tip deflection w(l, t), m (the accumulator keeps the maximum of -w).
    tip_min_m: f64 [peak TIP_MIN: EverySample] = |g| -g(slot::TIP_MIN) => {
        key: "tip_min_m",
        unit: "m",
        label: "min tip deflection w(l) (m)",
        ranked: ranked("min tip deflection", "m", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
    };
    /// max of the tip deflection w(l, t), m.
    tip_max_m: f64 [peak TIP_MAX: EverySample] = |g| g(slot::TIP_MAX) => {
        key: "tip_max_m",
        unit: "m",
        label: "max tip deflection w(l) (m)",
        ranked: ranked("max tip deflection", "m", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
    };
    /// max |w(l, t)| over the last 20 % of the horizon, m (residual vibration).
    tip_residual_m: f64 [peak TIP_RESIDUAL: Residual] = |g| g(slot::TIP_RESIDUAL) => {
        key: "tip_residual_m",
        unit: "m",
        label: "residual tip vibration, last 20 % (m)",
        ranked: ranked("residual tip vibration", "m", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
    };
    /// max |tau| applied, N m.
    tau_max_nm: f64 [peak TAU_MAX: EverySample] = |g| g(slot::TAU_MAX) => {
        key: "tau_max_nm",
        unit: "N m",
        label: "max |τ| (N m)",
        ranked: ranked("max \\|τ\\|", "N m", Over::All),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: tol(1e-3, 1e-3),
        format: Format::Real,
    };
    /// max |f| applied, N.
    f_max_n: f64 [peak F_MAX: EverySample] = |g| g(slot::F_MAX) => {
        key: "f_max_n",
        unit: "N",
        label: "max |f| (N)",
        ranked: ranked(
            "max \\|f\\| (proposed law)",
            "N",
            Over::Law(crate::params::LawKind::Ppc),
        ),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: tol(1e-4, 1e-3),
        format: Format::Real,
    };
    /// Number of samples at which the barrier clamp was active.
    clamped_steps: u64 = |g| g(slot::CLAMPED).round() as u64 => {
        key: "clamped_steps",
        unit: "count",
        label: "clamped samples (–)",
        ranked: ranked("clamped samples", "", Over::All),
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: tol(3.0, 1e-3),
        format: Format::Integer,
    };
    /// Whether the state left the finite range (see [`super::DIVERGED_E_RAD`] and the bounds after it).
    diverged: bool = |g| flag(g(slot::DIVERGED)) => {
        key: "diverged",
        unit: "flag",
        label: "diverged (0/1)",
        ranked: None,
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: COUNT_EXACT,
        format: Format::Integer,
    };
    /// Time of divergence, s; None when the run did not diverge.
    diverged_at_s: Option<f64> = |g| time(g(slot::DIVERGED_AT)) => {
        key: "diverged_at_s",
        unit: "s",
        label: "divergence time (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Optional,
    };
    /// Torque effort int tau^2 dt, N^2 m^2 s.
    effort_tau: f64 = |g| g(slot::EFFORT_TAU) => {
        key: "effort_tau_n2m2s",
        unit: "N^2 m^2 s",
        label: "torque effort ∫τ² dt (N² m² s)",
        ranked: ranked("∫ τ² dt", "N² m² s", Over::All),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Real,
    };
    /// Tip-force effort int f^2 dt, N^2 s.
    effort_f: f64 = |g| g(slot::EFFORT_F) => {
        key: "effort_f_n2s",
        unit: "N^2 s",
        label: "tip-force effort ∫f² dt (N² s)",
        ranked: None,
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Real,
    };
    /// Whether `tau_max_nm` and `f_max_n` are not resolved by either tier ([`super::peaks_unresolved`]).
    peaks_unresolved: bool = |g| super::peaks_unresolved(g(slot::MAX_E_OVER_RHO), flag(g(slot::DIVERGED))) => {
        key: "peaks_unresolved",
        unit: "flag",
        label: "torque and force peaks unresolved (0/1)",
        ranked: None,
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: COUNT_EXACT,
        format: Format::Integer,
    };
    /// Time the actuator limited the applied torque (`act.*`: magnitude or slew rate), s; 0
    /// without limits.
    tau_saturated_s: f64 = |g| g(slot::TAU_SATURATED) => {
        key: "tau_saturated_s",
        unit: "s",
        label: "time the actuator limited the torque (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
    };
    /// Time the tip thrusters' limit (`act.f_max_n`) decided the tip force, s; 0 without it.
    f_saturated_s: f64 = |g| g(slot::F_SATURATED) => {
        key: "f_saturated_s",
        unit: "s",
        label: "time the thrusters limited the tip force (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
    };
}

/// Number of metrics (columns).
pub const METRIC_COUNT: usize = METRICS.len();

/// The registry row of metric `key`.
pub fn metric(key: &str) -> Option<&'static MetricDef> {
    METRICS.iter().find(|d| d.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::shared::metrics::metrics_init;
    use crate::metrics::COLUMN_UNITS;

    /// Issue 24, item 9: 0.999999999996 rounds to 1.0000000000e0 at 11 digits, which claims a
    /// violation in the file; it prints below 1, and everything else prints as before.
    #[test]
    fn max_e_over_rho_below_one_never_prints_as_one() {
        assert_eq!(ratio_field(0.999_999_999_996), "9.9999999999e-1");
        assert_eq!(ratio_field(1.0 - f64::EPSILON / 2.0), "9.9999999999e-1");
        assert_eq!(ratio_field(1.0), "1.0000000000e0");
        assert_eq!(ratio_field(1.000_000_000_004), "1.0000000000e0");
        assert_eq!(ratio_field(0.984), format!("{:.10e}", 0.984));
        assert_eq!(ratio_field(0.999_999_999_994), "9.9999999999e-1");
        assert_eq!(ratio_field(f64::NAN), "NaN");
        assert_eq!(fixed_below_one(0.99999, 4), "0.9999");
        assert_eq!(fixed_below_one(1.0, 4), "1.0000");
        assert_eq!(fixed_below_one(0.98765, 4), "0.9877");
    }

    /// The lists derived from the registry agree with it, and the registry with the contract of
    /// `metrics.csv` (its header, pinned here: changing it changes every results folder).
    #[test]
    fn derived_lists_agree_with_the_registry() {
        let pinned = [
            "max_e_over_rho",
            "first_violation_s",
            "violation_time_s",
            "settling_time_s",
            "settled",
            "e_final_rad",
            "theta_max_rad",
            "tip_min_m",
            "tip_max_m",
            "tip_residual_m",
            "tau_max_nm",
            "f_max_n",
            "clamped_steps",
            "diverged",
            "diverged_at_s",
            "effort_tau_n2m2s",
            "effort_f_n2s",
        ];
        assert_eq!(
            Metrics::HEADER[..pinned.len()],
            pinned,
            "existing columns keep their order; new ones are appended"
        );
        let keys: Vec<&str> = METRICS.iter().map(|d| d.key).collect();
        assert_eq!(Metrics::HEADER.to_vec(), keys);
        for (i, d) in METRICS.iter().enumerate() {
            assert!(!keys[..i].contains(&d.key), "`{}` twice", d.key);
            assert_eq!(COLUMN_UNITS[i], (d.key, d.unit));
            assert!(
                !d.unit.is_empty() && d.label.ends_with(')') && d.label.contains(" ("),
                "`{}`: unit and label with its unit",
                d.key
            );
            assert_eq!(crate::plot::labels::metric(d.key), d.label);
            for p in [crate::engine::Precision::F64, crate::engine::Precision::F32] {
                let want = if p == crate::engine::Precision::F64 {
                    d.tol_f64
                } else {
                    d.tol_f32
                };
                assert_eq!(crate::conform::tolerance(p, d.key), want, "`{}`", d.key);
                assert!(want.abs > 0.0 && want.rel >= 0.0);
            }
            assert_eq!(
                d.objective,
                crate::search::OBJECTIVE_METRICS.contains(&d.key),
                "`{}`",
                d.key
            );
        }
        // Every value accessor answers for a finished run, and every field is written.
        let m = Metrics::from_slots(&metrics_init::<f64>());
        assert_eq!(m.fields().len(), METRIC_COUNT);
        for d in METRICS {
            assert_eq!(m.value(d.key), (d.value)(&m));
            assert_eq!(
                d.format == Format::Optional,
                (d.value)(&m).is_none(),
                "`{}`: only optional metrics are absent before a violation",
                d.key
            );
        }
        // Every slot is emitted to WGSL, in order, and the count is last.
        let wgsl = crate::scheme::layout::shared_wgsl_constants();
        for (name, v) in slot::NAMED {
            assert!(
                wgsl.contains(&format!("const M_{name}: u32 = {v}u;\n")),
                "M_{name}"
            );
        }
        assert_eq!(slot::NAMED.last(), Some(&("COUNT", slot::COUNT)));
        // Every peak's slot too, after the fixed slots, distinct and inside the accumulator.
        for (k, (name, _)) in crate::metrics::PEAK_NAMED.iter().enumerate() {
            let v = crate::metrics::PEAKS[k];
            assert!(
                wgsl.contains(&format!("const M_{name}: u32 = {v}u;\n")),
                "M_{name}"
            );
            assert!((slot::PEAK_MAX..slot::PEAK_PREV).contains(&v));
            assert!(slot::NAMED.iter().all(|(n, _)| n != name), "`{name}` twice");
        }
    }
}
