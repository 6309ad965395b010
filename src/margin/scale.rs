//! The box scaled by s about its nominal point, as the falsification file each scale runs.
//!
//! An axis [lo, hi] with nominal n becomes [n - s (n - lo), n + s (hi - n)]: s = 1 is the box as
//! written, s = 0 the nominal point, s = 2 twice its extent on each side. A noise-seed axis is
//! never scaled (its integers are draws, not a size). An axis of non-negative values whose lower
//! end lies below its nominal is scaled at most until that end reaches 5 % of the nominal
//! ([`cap`]): a plant ±20 % stops at s = 4.75, a length or stiffness never reaches 0.

use super::spec::MarginSpec;
use crate::falsify::{BoxAxis, FalsifySpec};
use crate::sweep::keys::Value;

/// Axis `a` (nominal `n`) scaled by `s`.
pub fn axis(a: &BoxAxis, n: f64, s: f64) -> BoxAxis {
    if a.key == "und.noise_seed" {
        return a.clone();
    }
    BoxAxis {
        key: a.key.clone(),
        lo: n - s * (n - a.lo),
        hi: n + s * (a.hi - n),
    }
}

/// The largest scale of axis `a` (nominal `n`) that keeps its values of one sign: its lower end
/// at least 5 % of `n` when the box is non-negative and reaches below `n`; unbounded otherwise.
pub fn cap(a: &BoxAxis, n: f64) -> f64 {
    if a.lo >= 0.0 && n > a.lo && a.key != "und.noise_seed" {
        0.95 * n / (n - a.lo)
    } else {
        f64::INFINITY
    }
}

/// The largest scale a bracket of `scope` tries: `[margin] s_max` (joint) or `parameter_s_max`
/// (per parameter), lowered to the [`cap`] of the axes it scales.
pub fn s_max(spec: &MarginSpec, scope: super::Scope) -> f64 {
    let axes = &spec.falsify.axes;
    match scope {
        super::Scope::Joint => axes
            .iter()
            .zip(&spec.nominal)
            .map(|(a, n)| cap(a, *n))
            .fold(spec.s_max, f64::min),
        super::Scope::Parameter { axis, .. } => spec
            .parameter_s_max
            .min(cap(&axes[axis], spec.nominal[axis])),
    }
}

/// A copy of the file's falsification with `axes` as its box, one falsification per call: no
/// Monte Carlo yardstick and no truth-tier run (the margin does both itself).
fn level(spec: &MarginSpec, axes: Vec<BoxAxis>, budget: usize, tag: &str) -> FalsifySpec {
    let f = &spec.falsify;
    FalsifySpec {
        name: format!("{}_{tag}", f.name),
        budget,
        population: f.population.min(budget).max(4),
        mc_factor: 0,
        stop_at_violation: false,
        verify_truth: false,
        axes,
        ..f.clone()
    }
}

/// The whole box scaled by `s`.
pub fn joint(spec: &MarginSpec, s: f64) -> FalsifySpec {
    let axes = spec
        .falsify
        .axes
        .iter()
        .zip(&spec.nominal)
        .map(|(a, n)| axis(a, *n, s))
        .collect();
    level(spec, axes, spec.falsify.budget, "joint")
}

/// Axis `i` alone scaled by `s`, the others fixed at their nominal values (moved into `[base]`).
pub fn alone(spec: &MarginSpec, i: usize, s: f64) -> FalsifySpec {
    let f = &spec.falsify;
    let a = &f.axes[i];
    let mut out = level(
        spec,
        vec![axis(a, spec.nominal[i], s)],
        spec.parameter_budget,
        &a.key,
    );
    for (j, b) in f.axes.iter().enumerate().filter(|(j, _)| *j != i) {
        let v = if b.key == "und.noise_seed" {
            Value::Integer(b.lo.ceil() as i64)
        } else {
            Value::Number(spec.nominal[j])
        };
        out.base.retain(|(k, _)| k != &b.key);
        out.base.push((b.key.clone(), v));
    }
    out
}

/// Axis `i` scaled by `s`, the others over their whole box as written (s = 1).
pub fn within_box(spec: &MarginSpec, i: usize, s: f64) -> FalsifySpec {
    let f = &spec.falsify;
    let mut axes = f.axes.clone();
    axes[i] = axis(&f.axes[i], spec.nominal[i], s);
    level(spec, axes, f.budget, &format!("{}_box", f.axes[i].key))
}

/// `point` (in the axes' units) normalised to `f`'s box, clamped into it: a witness found at
/// another scale becomes a start point of this one.
pub fn normalise(f: &FalsifySpec, point: &[f64]) -> Vec<f64> {
    f.axes
        .iter()
        .zip(point)
        .map(|(a, x)| ((x - a.lo) / (a.hi - a.lo)).clamp(0.0, 1.0))
        .collect()
}
