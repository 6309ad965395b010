//! The metric registry: one row per column of `metrics.csv`, in column order, holding everything
//! the rest of the program says about a metric. Derived from it: the CSV header and fields
//! ([`super::Metrics::HEADER`], [`super::Metrics::fields`], [`super::Metrics::value`]), the units
//! of `run.toml` ([`super::COLUMN_UNITS`]), the ranked rows of `summary.md`
//! (`crate::sweep::summary`), the plot labels (`crate::plot::labels::metric`), the search
//! objectives (`crate::search::OBJECTIVE_METRICS`) and the conformance tolerances
//! (`crate::conform::tolerance`). The WGSL slot constants come from [`super::slot::NAMED`].
//!
//! Adding a metric (see docs/conformance.md, "Adding a metric"): the accumulator (a slot in
//! [`super::slot`], its update in [`crate::kernels::shared::metrics::metrics_update`] and, line for line, in
//! `shaders/shared/metrics.wgsl`, a field of [`super::Metrics`] read in
//! [`super::Metrics::from_slots`]) and one row here. A peak metric is a row of `peaks!` in
//! [`super`] plus one line per executor's `peak_values`; a new per-sample quantity a row of
//! [`super::sample`] (docs/adding-a-metric.md).

use super::Metrics;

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

/// Every metric, in the column order of `metrics.csv` (the first fifteen are the contract of
/// `simulate`; append new metrics at the end).
pub const METRICS: &[MetricDef] = &[
    MetricDef {
        key: "max_e_over_rho",
        unit: "1",
        label: "max |e|/ρ (–)",
        ranked: ranked("max \\|e\\|/ρ", "", Over::All),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Ratio,
        value: |m| Some(m.max_e_over_rho),
    },
    MetricDef {
        key: "first_violation_s",
        unit: "s",
        label: "first envelope violation (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Optional,
        value: |m| m.first_violation_s,
    },
    MetricDef {
        key: "violation_time_s",
        unit: "s",
        label: "time outside the envelope (s)",
        ranked: ranked("time outside the envelope", "s", Over::All),
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
        value: |m| Some(m.violation_time_s),
    },
    MetricDef {
        key: "settling_time_s",
        unit: "s",
        label: "settling time, |e| ≤ tol (s)",
        ranked: ranked("settling time (settled runs)", "s", Over::Settled),
        objective: true,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
        value: |m| Some(m.settling_time_s),
    },
    MetricDef {
        key: "settled",
        unit: "flag",
        label: "settled at the horizon (0/1)",
        ranked: None,
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: COUNT_EXACT,
        format: Format::Integer,
        value: |m| Some(m.settled as u8 as f64),
    },
    MetricDef {
        key: "e_final_rad",
        unit: "rad",
        label: "e at the horizon (rad)",
        ranked: ranked("\\|e\\| at the horizon", "rad", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
        value: |m| Some(m.e_final_rad),
    },
    MetricDef {
        key: "theta_max_rad",
        unit: "rad",
        label: "max θ (rad)",
        ranked: ranked("max θ", "rad", Over::All),
        objective: false,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Real,
        value: |m| Some(m.theta_max_rad),
    },
    MetricDef {
        key: "tip_min_m",
        unit: "m",
        label: "min tip deflection w(l) (m)",
        ranked: ranked("min tip deflection", "m", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
        value: |m| Some(m.tip_min_m),
    },
    MetricDef {
        key: "tip_max_m",
        unit: "m",
        label: "max tip deflection w(l) (m)",
        ranked: ranked("max tip deflection", "m", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
        value: |m| Some(m.tip_max_m),
    },
    MetricDef {
        key: "tip_residual_m",
        unit: "m",
        label: "residual tip vibration, last 20 % (m)",
        ranked: ranked("residual tip vibration", "m", Over::All),
        objective: false,
        tol_f64: F64_ANGLE_TIP,
        tol_f32: F32_ANGLE_TIP,
        format: Format::Real,
        value: |m| Some(m.tip_residual_m),
    },
    MetricDef {
        key: "tau_max_nm",
        unit: "N m",
        label: "max |τ| (N m)",
        ranked: ranked("max \\|τ\\|", "N m", Over::All),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: tol(1e-3, 1e-3),
        format: Format::Real,
        value: |m| Some(m.tau_max_nm),
    },
    MetricDef {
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
        value: |m| Some(m.f_max_n),
    },
    MetricDef {
        key: "clamped_steps",
        unit: "count",
        label: "clamped samples (–)",
        ranked: ranked("clamped samples", "", Over::All),
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: tol(3.0, 1e-3),
        format: Format::Integer,
        value: |m| Some(m.clamped_steps as f64),
    },
    MetricDef {
        key: "diverged",
        unit: "flag",
        label: "diverged (0/1)",
        ranked: None,
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: COUNT_EXACT,
        format: Format::Integer,
        value: |m| Some(m.diverged as u8 as f64),
    },
    MetricDef {
        key: "diverged_at_s",
        unit: "s",
        label: "divergence time (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Optional,
        value: |m| m.diverged_at_s,
    },
    MetricDef {
        key: "effort_tau_n2m2s",
        unit: "N^2 m^2 s",
        label: "torque effort ∫τ² dt (N² m² s)",
        ranked: ranked("∫ τ² dt", "N² m² s", Over::All),
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Real,
        value: |m| Some(m.effort_tau),
    },
    MetricDef {
        key: "effort_f_n2s",
        unit: "N^2 s",
        label: "tip-force effort ∫f² dt (N² s)",
        ranked: None,
        objective: true,
        tol_f64: F64_VALUE,
        tol_f32: F32_VALUE,
        format: Format::Real,
        value: |m| Some(m.effort_f),
    },
    MetricDef {
        key: "peaks_unresolved",
        unit: "flag",
        label: "torque and force peaks unresolved (0/1)",
        ranked: None,
        objective: false,
        tol_f64: COUNT_EXACT,
        tol_f32: COUNT_EXACT,
        format: Format::Integer,
        value: |m| Some(m.peaks_unresolved() as u8 as f64),
    },
    MetricDef {
        key: "tau_saturated_s",
        unit: "s",
        label: "time the actuator limited the torque (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
        value: |m| Some(m.tau_saturated_s),
    },
    MetricDef {
        key: "f_saturated_s",
        unit: "s",
        label: "time the thrusters limited the tip force (s)",
        ranked: None,
        objective: false,
        tol_f64: F64_TIME,
        tol_f32: F32_TIME,
        format: Format::Real,
        value: |m| Some(m.f_saturated_s),
    },
];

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
    use crate::metrics::{slot, COLUMN_UNITS};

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
    }
}
