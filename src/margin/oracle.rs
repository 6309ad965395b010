//! The two oracles a bracket can ask at a scale: a falsification warm-started from the points
//! found at the scales before, and plain Monte Carlo at the same budget (the yardstick).

use super::bisect::Level;
use super::scale::normalise;
use super::spec::Condition;
use crate::engine::{Backend, Precision};
use crate::error::Result;
use crate::falsify::{evaluate, run_falsify_warm, FalsifySpec};
use crate::observe::Observer;
use crate::sampling::SplitMix64;

/// The falsification of `f` (the box at scale `s`), its generation 0 led by `before`'s worst
/// points (most recent first, clamped into this box), stopped at the first violation.
pub fn falsify(
    f: &FalsifySpec,
    s: f64,
    cond: &Condition,
    before: &[Level],
    be: &Backend,
    precision: Precision,
    obs: &dyn Observer,
) -> Result<Level> {
    let start: Vec<Vec<f64>> = before
        .iter()
        .rev()
        .map(|l| normalise(f, &l.point))
        .collect();
    let r = run_falsify_warm(f, be, precision, obs, &start, &|v| cond.fails(v))?;
    let w = &r.evaluations[r.worst];
    Ok(Level {
        s,
        fails: cond.fails(w.objective),
        worst: w.objective,
        point: w.point.clone(),
        u: w.u.clone(),
        runs: r.falsify_runs,
    })
}

/// Plain Monte Carlo over `f`'s box: `f.budget` uniform draws in batches of `f.population`,
/// stopped after the batch with the first violation (as the falsification stops).
pub fn monte_carlo(
    f: &FalsifySpec,
    s: f64,
    cond: &Condition,
    seed: u64,
    be: &Backend,
    precision: Precision,
    obs: &dyn Observer,
) -> Result<Level> {
    let setup = f.setup()?;
    f.refuse_beyond_limits(&setup)?;
    let d = f.axes.len();
    let mut rng = SplitMix64::new(seed);
    let mut best = Level {
        s,
        fails: false,
        worst: f64::NEG_INFINITY,
        point: vec![],
        u: vec![],
        runs: 0,
    };
    while best.runs < f.budget && !best.fails {
        let n = (f.budget - best.runs).min(f.population);
        let us: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..d).map(|_| rng.uniform(0.0, 1.0)).collect())
            .collect();
        let res = evaluate(f, be, precision, &setup, &us, obs)?;
        for (u, (point, m)) in us.into_iter().zip(res) {
            let v = f.objective.of(&m);
            if v > best.worst || best.point.is_empty() {
                (best.worst, best.point, best.u) = (v, point, u);
            }
        }
        best.runs += n;
        best.fails = cond.fails(best.worst);
    }
    Ok(best)
}
