//! `flexsweep margin SPEC.toml --out DIR`: how far the uncertainty box of fixed gains can grow
//! about its nominal point before a plant in it violates the condition.
//!
//! - **Joint margin**: the largest scale s of the whole box (s = 1: the box as written, see
//!   [`scale`]) at which falsification finds no violation, bracketed and bisected on s
//!   ([`bisect`]); each scale's falsification is warm-started from the worst points found at the
//!   scales before ([`oracle::falsify`]). The witness at s_hi is re-run on the truth tier.
//! - **Per-parameter margins**: the same on one axis at a time, the others at nominal or over
//!   their whole box ([`Others`]).
//! - **Monte Carlo at the same budget**: the joint bisection again, each scale asked of plain
//!   uniform draws instead ([`oracle::monte_carlo`]), as the yardstick.

pub mod bisect;
pub mod oracle;
mod report;
pub mod scale;
pub mod spec;

pub use bisect::{Bracket, Level};
pub use report::margin_to;
pub use spec::{load_margin, Condition, MarginSpec, Others};

use crate::engine::{Backend, Precision};
use crate::error::Result;
use crate::falsify::FalsifySpec;
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::truth::{simulate_truth, TruthOptions};

/// What a margin is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// The whole box.
    Joint,
    /// Axis `axis` alone, the others at nominal ([`Others::Nominal`]) or over their box ([`Others::Box`]).
    Parameter {
        /// Index of the axis in `[box]`.
        axis: usize,
        /// Where the other axes are.
        others: Others,
    },
}

impl Scope {
    /// The falsification file of this scope at scale `s`.
    pub fn at(self, spec: &MarginSpec, s: f64) -> FalsifySpec {
        match self {
            Scope::Joint => scale::joint(spec, s),
            Scope::Parameter {
                axis,
                others: Others::Box,
            } => scale::within_box(spec, axis, s),
            Scope::Parameter { axis, .. } => scale::alone(spec, axis, s),
        }
    }
}

/// One margin found.
#[derive(Debug, Clone)]
pub struct Margin {
    /// Of what.
    pub scope: Scope,
    /// `falsify` or `monte_carlo`.
    pub method: &'static str,
    /// The scales tried and the bracket.
    pub bracket: Bracket,
    /// The witness at s_hi re-run on the truth tier (none when there is no witness or the truth
    /// tier could not run it).
    pub truth: Option<Metrics>,
}

impl Margin {
    /// Whether the truth tier confirms the witness's violation.
    pub fn confirmed(&self, cond: &Condition) -> Option<bool> {
        self.truth
            .as_ref()
            .map(|m| cond.fails(cond.objective.of(m)))
    }
}

/// Everything a margin run found.
pub struct MarginReport {
    /// The objective at the nominal point (one kernel run).
    pub nominal: f64,
    /// The joint margin by falsification.
    pub joint: Margin,
    /// The joint margin by plain Monte Carlo at the same budget per scale (when asked for).
    pub joint_mc: Option<Margin>,
    /// The per-parameter margins, by mode then axis (seed axes skipped: they are not scaled).
    pub parameters: Vec<Margin>,
}

/// Runs every margin of `spec`; reports each scale to `obs`, writes nothing.
pub fn run_margin(
    spec: &MarginSpec,
    be: &Backend,
    precision: Precision,
    obs: &dyn Observer,
) -> Result<MarginReport> {
    let cond = spec.condition;
    let f1 = scale::joint(spec, 1.0);
    let u_nom = scale::normalise(&f1, &spec.nominal);
    let nominal = crate::falsify::evaluate(&f1, be, precision, &f1.setup()?, &[u_nom], obs)?
        .first()
        .map(|(_, m)| cond.objective.of(m))
        .unwrap_or(f64::NAN);
    let joint = find(spec, Scope::Joint, "falsify", be, precision, obs)?;
    let joint_mc = if spec.monte_carlo {
        Some(find(spec, Scope::Joint, "monte_carlo", be, precision, obs)?)
    } else {
        None
    };
    let mut parameters = Vec::new();
    for others in spec.per_parameter.modes() {
        for (axis, a) in spec.falsify.axes.iter().enumerate() {
            if a.key == "und.noise_seed" {
                continue;
            }
            let scope = Scope::Parameter { axis, others };
            parameters.push(find(spec, scope, "falsify", be, precision, obs)?);
        }
    }
    Ok(MarginReport {
        nominal,
        joint,
        joint_mc,
        parameters,
    })
}

/// One bracket of `scope` by `method` (`falsify` or `monte_carlo`), its witness on the truth tier.
pub fn find(
    spec: &MarginSpec,
    scope: Scope,
    method: &'static str,
    be: &Backend,
    precision: Precision,
    obs: &dyn Observer,
) -> Result<Margin> {
    let cond = spec.condition;
    let label = label(spec, scope);
    let bracket = bisect::bracket(scale::s_max(spec, scope), spec.tolerance, |s, before| {
        let f = scope.at(spec, s);
        let l = if method == "falsify" {
            oracle::falsify(&f, s, &cond, before, be, precision, obs)?
        } else {
            let seed = spec.falsify.seed ^ 0x5851_f42d_4c95_7f2d ^ (before.len() as u64) << 32;
            oracle::monte_carlo(&f, s, &cond, seed, be, precision, obs)?
        };
        obs.status(&format!(
            "  {label} ({method}) s = {}: {} ({} = {}, {} runs)",
            crate::sweep::summary::plain(s),
            if l.fails { "violated" } else { "inside" },
            cond.objective.name(),
            report::fmt_value(l.worst),
            l.runs
        ));
        Ok(l)
    })?;
    let truth = match bracket.witness() {
        Some(w) => {
            let inst = scope.at(spec, w.s).instance(&w.u)?;
            let f = &spec.falsify;
            simulate_truth(&inst, &f.numerics, &TruthOptions::default(), 0)
                .ok()
                .map(|r| r.metrics)
        }
        _ => None,
    };
    Ok(Margin {
        scope,
        method,
        bracket,
        truth,
    })
}

/// `joint`, or the axis's key with `(others at nominal)` / `(others over the box)`.
pub fn label(spec: &MarginSpec, scope: Scope) -> String {
    match scope {
        Scope::Joint => "joint".into(),
        Scope::Parameter { axis, others } => format!(
            "{} (others {})",
            spec.falsify.axes[axis].key,
            if others == Others::Box {
                "over the box"
            } else {
                "at nominal"
            }
        ),
    }
}
