//! Margin files: a falsification file (`[falsify]`, `[base]`, `[box]`, `[numerics]`, read by
//! [`crate::falsify::load_falsify_sections`]) with a `[margin]` table. `[falsify]` keeps its
//! meaning, now per scale: the budget, population and objective of the falsification run at
//! each scale s of the box.

use crate::falsify::{load_falsify_sections, FalsifySpec, Objective};
use crate::sweep::keys::{self, Value};
use crate::sweep::spec::{build_instance, locate, number, Ctx, SweepError};
use std::path::Path;

/// Default `[margin] tolerance`: the bracket [s_lo, s_hi] is narrowed until s_hi - s_lo <= 2 % of s_hi.
pub const DEFAULT_TOLERANCE: f64 = 0.02;
/// Default `[margin] s_max`: the largest scale of the box tried.
pub const DEFAULT_S_MAX: f64 = 4.0;
/// Default `[margin] parameter_s_max`: the largest scale of one parameter alone.
pub const DEFAULT_PARAMETER_S_MAX: f64 = 8.0;
/// Default `[margin] parameter_budget`: instance-runs of each falsification of a per-parameter margin.
pub const DEFAULT_PARAMETER_BUDGET: usize = 40;

/// The pass/fail condition: the objective of `[falsify] objective` against `[margin] limit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    /// What is measured (a diverged run is +inf: it always fails).
    pub objective: Objective,
    /// The limit, in the objective's units (default 1 for `max_e_over_rho`, required otherwise).
    pub limit: f64,
}

impl Condition {
    /// Whether a value violates the condition: `max_e_over_rho` fails at >= limit (|e| = rho is
    /// outside, as in `metrics.csv`), every other objective above it; NaN fails.
    pub fn fails(&self, v: f64) -> bool {
        match self.objective {
            Objective::MaxEOverRho => !(v < self.limit),
            _ => !(v <= self.limit),
        }
    }
    /// The condition as written in reports: `max_e_over_rho < 1`, `tip_peak_m <= 0.5`.
    pub fn describe(&self) -> String {
        let op = if self.objective == Objective::MaxEOverRho {
            "<"
        } else {
            "<="
        };
        let plain = crate::sweep::summary::plain;
        format!("{} {op} {}", self.objective.name(), plain(self.limit))
    }
}

/// Which per-parameter margins are computed (`[margin] per_parameter`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Others {
    /// None.
    Off,
    /// Each parameter scaled alone, the others at their nominal values (`"nominal"`, the default).
    Nominal,
    /// Each parameter scaled alone, the others over their whole box as written (`"box"`).
    Box,
    /// Both of the above (`"both"`).
    Both,
}

impl Others {
    /// The modes to run, in report order.
    pub fn modes(self) -> Vec<Self> {
        match self {
            Self::Off => vec![],
            Self::Both => vec![Self::Nominal, Self::Box],
            m => vec![m],
        }
    }
    /// As written in margins.csv's `others` column.
    pub fn name(self) -> &'static str {
        match self {
            Self::Off => "none",
            Self::Nominal => "nominal",
            Self::Box => "box",
            Self::Both => "both",
        }
    }
}

/// A margin file.
#[derive(Debug, Clone)]
pub struct MarginSpec {
    /// The falsification at s = 1 (the box as written); each scale's falsification copies it.
    pub falsify: FalsifySpec,
    /// The nominal point, one value per axis of the box, in the axes' units (default: the
    /// `[base]`/preset value when it lies in the box, else the box's centre).
    pub nominal: Vec<f64>,
    /// Pass/fail condition.
    pub condition: Condition,
    /// Relative width at which the bisection stops, s_hi - s_lo <= tolerance x s_hi (default 0.02).
    pub tolerance: f64,
    /// Largest scale of the joint box tried (default 4; lowered to keep positive axes positive,
    /// see [`super::scale::cap`]); the box there must still make valid instances.
    pub s_max: f64,
    /// Largest scale of one parameter alone tried (default 8; lowered likewise).
    pub parameter_s_max: f64,
    /// Per-parameter margins to compute (default [`Others::Nominal`]).
    pub per_parameter: Others,
    /// Instance-runs of each falsification of a per-parameter margin with the others at nominal
    /// (a 1-D box; default 40). With the others over their box the joint `[falsify] budget` is used.
    pub parameter_budget: usize,
    /// Run the same bisection with plain Monte Carlo (uniform over the box, the same budget per
    /// scale) beside the falsification (default true).
    pub monte_carlo: bool,
}

const KEYS: &str = "limit, tolerance, s_max, parameter_s_max, per_parameter, parameter_budget, monte_carlo or nominal";

/// Reads a margin file: the falsification file's sections and `[margin]`.
pub fn load_margin(path: &Path) -> Result<MarginSpec, SweepError> {
    let falsify = load_falsify_sections(path, &["margin"])?;
    let text = falsify.text.clone();
    let cx = Ctx {
        file: path.display().to_string(),
        text: &text,
    };
    // The file parsed as TOML in load_falsify_sections.
    let doc: toml::Table = text.parse().unwrap_or_default();
    let table = match doc.get("margin") {
        None => toml::Table::new(),
        Some(toml::Value::Table(t)) => t.clone(),
        Some(_) => return Err(cx.err("", Some("margin"), "expected a table [margin]")),
    };
    let objective = falsify.objective;
    let mut spec = MarginSpec {
        nominal: default_nominal(&cx, &falsify)?,
        falsify,
        condition: Condition {
            objective,
            limit: 1.0,
        },
        tolerance: DEFAULT_TOLERANCE,
        s_max: DEFAULT_S_MAX,
        parameter_s_max: DEFAULT_PARAMETER_S_MAX,
        per_parameter: Others::Nominal,
        parameter_budget: DEFAULT_PARAMETER_BUDGET,
        monte_carlo: true,
    };
    let positive = |k: &str, v: &toml::Value, lo: f64, hi: f64| {
        number(v)
            .filter(|x| x.is_finite() && *x > lo && *x <= hi)
            .ok_or_else(|| {
                cx.err(
                    "margin",
                    Some(k),
                    format!("expected a number in ({lo}, {hi}]"),
                )
            })
    };
    let mut limit_set = false;
    for (k, v) in &table {
        match k.as_str() {
            "limit" => {
                spec.condition.limit = number(v).filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| {
                    cx.err("margin", Some(k), format!("expected a positive number in the units of `{}`", objective.name()))
                })?;
                limit_set = true;
            }
            "tolerance" => spec.tolerance = positive(k, v, 0.0, 0.5)?,
            "s_max" => spec.s_max = positive(k, v, 1.0, 100.0)?,
            "parameter_s_max" => spec.parameter_s_max = positive(k, v, 1.0, 100.0)?,
            "per_parameter" => {
                spec.per_parameter = match v.as_str() {
                    Some("none") => Others::Off,
                    Some("nominal") => Others::Nominal,
                    Some("box") => Others::Box,
                    Some("both") => Others::Both,
                    _ => return Err(cx.err("margin", Some(k), "expected \"nominal\" (the others at nominal), \"box\" (the others over their box), \"both\" or \"none\"")),
                }
            }
            "parameter_budget" => {
                spec.parameter_budget = match v {
                    toml::Value::Integer(i) if (4..=1_000_000).contains(i) => *i as usize,
                    _ => return Err(cx.err("margin", Some(k), "expected an integer in 4..=1000000")),
                }
            }
            "monte_carlo" => {
                spec.monte_carlo = v
                    .as_bool()
                    .ok_or_else(|| cx.err("margin", Some(k), "expected true or false"))?
            }
            "nominal" => read_nominal(&cx, &mut spec, v)?,
            _ => return Err(cx.err("margin", Some(k), format!("unknown key; expected {KEYS}"))),
        }
    }
    if !limit_set && objective != Objective::MaxEOverRho {
        let msg = format!(
            "`[falsify] objective = \"{}\"` needs `[margin] limit` (the pass/fail condition {} <= limit)",
            objective.name(),
            objective.name()
        );
        return Err(cx.err("margin", Some("limit"), msg));
    }
    check_s_max(&cx, &spec)?;
    Ok(spec)
}

/// The nominal point: each axis's `[base]`/preset value when it lies in the box, else the box's centre.
fn default_nominal(cx: &Ctx, f: &FalsifySpec) -> Result<Vec<f64>, SweepError> {
    let assign: Vec<(&str, &str, Value)> = f
        .base
        .iter()
        .map(|(k, v)| ("base", k.as_str(), v.clone()))
        .collect();
    let inst = build_instance(cx, &assign, 0, f.seed)?;
    Ok(f.axes
        .iter()
        .map(|a| match keys::get(&inst, &a.key) {
            Some(v) if v >= a.lo && v <= a.hi => v,
            _ => 0.5 * (a.lo + a.hi),
        })
        .collect())
}

/// `[margin] nominal = { "und.torque_delay_s" = 0.05, ... }`: a value inside the box per key given.
fn read_nominal(cx: &Ctx, spec: &mut MarginSpec, v: &toml::Value) -> Result<(), SweepError> {
    let at = |k: &str, msg: String| {
        // The key's own line in a `[margin.nominal]` table, else the line of `nominal = {...}`.
        let mut e = cx.err("margin.nominal", Some(k), msg);
        if e.line.is_none() {
            e.line = locate(cx.text, "margin", "nominal");
        }
        e
    };
    let Some(t) = v.as_table() else {
        return Err(cx.err(
            "margin",
            Some("nominal"),
            "expected a table of box keys, e.g. { \"und.torque_delay_s\" = 0.0 }",
        ));
    };
    for (k, x) in t {
        let Some(i) = spec.falsify.axes.iter().position(|a| &a.key == k) else {
            let names: Vec<&str> = spec.falsify.axes.iter().map(|a| a.key.as_str()).collect();
            return Err(at(
                k,
                format!("not a key of [box]; expected one of {}", names.join(", ")),
            ));
        };
        let a = &spec.falsify.axes[i];
        spec.nominal[i] = number(x)
            .filter(|x| *x >= a.lo && *x <= a.hi)
            .ok_or_else(|| {
                at(
                    k,
                    format!("expected a number inside the box [{}, {}]", a.lo, a.hi),
                )
            })?;
    }
    Ok(())
}

/// The box at s_max, and each parameter alone at parameter_s_max, must plan and make a valid
/// instance at every vertex (checked now, not mid-run).
fn check_s_max(cx: &Ctx, spec: &MarginSpec) -> Result<(), SweepError> {
    use super::{scale, Scope};
    let mut checks = vec![(
        "s_max",
        scale::joint(spec, scale::s_max(spec, Scope::Joint)),
    )];
    if spec.per_parameter != Others::Off {
        for axis in 0..spec.falsify.axes.len() {
            let scope = Scope::Parameter {
                axis,
                others: Others::Nominal,
            };
            let f = scale::alone(spec, axis, scale::s_max(spec, scope));
            checks.push(("parameter_s_max", f));
        }
    }
    for (key, f) in checks {
        let bad = |e: crate::error::Error| {
            let msg = format!(
                "the box scaled to `{key}` about the nominal is not valid (lower {key}): {e}"
            );
            cx.err("margin", Some(key), msg)
        };
        f.setup().map_err(bad)?;
        let d = f.axes.len().min(12);
        for mask in 0..(1usize << d) {
            let u: Vec<f64> = (0..f.axes.len())
                .map(|i| f64::from((mask >> i & 1) as u8))
                .collect();
            f.instance(&u).map_err(bad)?;
        }
    }
    Ok(())
}
