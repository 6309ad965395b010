//! Evaluation of candidates: their worst case over the sample set on the backend, how they are
//! judged and ranked, their falsification, and the checks on the chosen gains.

use super::spec::{corner_ends, SearchSpec, TIP_PEAK};
use crate::engine::{Backend, Precision};
use crate::error::Result;
use crate::metrics::{Metrics, METRICS, METRIC_COUNT};
use crate::observe::Observer;
use crate::scheme::{prepare_rows, BatchSetup};
use crate::sweep::keys::Value;

/// Worst case of one candidate over the set: the counts, the search's own tip peak, and the
/// maximum of every registry metric ([`METRICS`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct WorstCase {
    /// Samples that left the envelope / diverged.
    pub violations: usize,
    /// Samples that diverged.
    pub diverged: usize,
    /// max over samples of max |w(l)| = max(|tip_max_m|, |tip_min_m|), m (`TIP_PEAK`).
    pub tip_peak_m: f64,
    /// The maximum over samples (and 0) of every metric, in [`METRICS`] order, in its unit;
    /// absent values are skipped. Read by [`Self::metric`] and, for objectives, [`Self::get`].
    pub by_metric: [f64; METRIC_COUNT],
}

/// The worst-case columns of candidates.csv and pareto.csv as the files have always had them, in
/// their order (a contract of the files, as `metrics.csv`'s first columns); every other objective
/// metric of the registry follows them ([`WorstCase::columns`]).
const PINNED_COLUMNS: [&str; 9] = [
    "max_e_over_rho",
    SAMPLES_VIOLATING,
    SAMPLES_DIVERGED,
    "settling_time_s",
    TIP_PEAK,
    "tau_max_nm",
    "f_max_n",
    "effort_tau_n2m2s",
    "effort_f_n2s",
];
/// The column of [`WorstCase::violations`].
const SAMPLES_VIOLATING: &str = "samples_violating";
/// The column of [`WorstCase::diverged`].
const SAMPLES_DIVERGED: &str = "samples_diverged";

impl WorstCase {
    /// The worst case over the metrics `ms` of one candidate's samples.
    pub fn of(ms: &[Metrics]) -> Self {
        let mut w = WorstCase::default();
        for m in ms {
            w.violations += m.first_violation_s.is_some() as usize;
            w.diverged += m.diverged as usize;
            w.tip_peak_m = w.tip_peak_m.max(m.tip_max_m.abs().max(m.tip_min_m.abs()));
            for (k, d) in METRICS.iter().enumerate() {
                if let Some(x) = (d.value)(m) {
                    w.by_metric[k] = w.by_metric[k].max(x);
                }
            }
        }
        w
    }

    /// The maximum over the samples of registry metric `key` (a programming error for any other
    /// name).
    pub fn metric(&self, key: &str) -> f64 {
        match METRICS.iter().position(|d| d.key == key) {
            Some(k) => self.by_metric[k],
            None => panic!("`{key}` is no metric of the registry"),
        }
    }

    /// The maximum over the samples of max |e|/rho.
    pub fn max_e_over_rho(&self) -> f64 {
        self.metric("max_e_over_rho")
    }

    /// The worst case of objective metric `name` (one of [`super::OBJECTIVE_METRICS`]; any other
    /// name reads max |e|/rho).
    pub fn get(&self, name: &str) -> f64 {
        if name == TIP_PEAK {
            return self.tip_peak_m;
        }
        match METRICS.iter().position(|d| d.objective && d.key == name) {
            Some(k) => self.by_metric[k],
            None => self.max_e_over_rho(),
        }
    }

    /// The names of the worst-case columns of candidates.csv: the pinned ones, then every other
    /// objective of the registry, in its order.
    pub fn column_names() -> Vec<&'static str> {
        let mut names = PINNED_COLUMNS.to_vec();
        for key in super::OBJECTIVE_METRICS {
            if !names.contains(&key) {
                names.push(key);
            }
        }
        names
    }

    /// The values of [`Self::column_names`], in that order.
    pub fn columns(&self) -> Vec<f64> {
        Self::column_names()
            .into_iter()
            .map(|name| match name {
                SAMPLES_VIOLATING => self.violations as f64,
                SAMPLES_DIVERGED => self.diverged as f64,
                TIP_PEAK => self.tip_peak_m,
                key => self.metric(key),
            })
            .collect()
    }
}

/// One evaluated candidate.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Its number, in evaluation order over the whole search.
    pub id: usize,
    /// The generation it was evaluated in (from 0).
    pub generation: usize,
    /// Normalised position in the box.
    pub u: Vec<f64>,
    /// Its gain values, in `[gains]` order.
    pub gains: Vec<f64>,
    /// Its worst case over the sample set.
    pub worst: WorstCase,
    /// Whether it met every constraint: no violation, no divergence, within the limits.
    pub feasible: bool,
    /// The weighted sum of worst-case metrics of `[objective]` (smaller is better).
    pub objective: f64,
    /// 0 when feasible; how far from feasible otherwise (sum of relative excesses).
    pub violation: f64,
    /// Size of the sample set it was judged on (it grows in the counterexample-guided mode).
    pub samples: usize,
}

pub(super) fn judge(spec: &SearchSpec, w: &WorstCase, n: usize) -> (bool, f64, f64) {
    let c = &spec.constraints;
    let mut v = (w.max_e_over_rho() - 1.0).max(0.0)
        + w.violations as f64 / n as f64
        + 10.0 * w.diverged as f64 / n as f64;
    v += c
        .limits()
        .iter()
        .map(|l| (w.get(l.metric) / l.limit - 1.0).max(0.0))
        .sum::<f64>();
    let feasible = w.violations == 0 && w.diverged == 0 && v == 0.0;
    let objective: f64 = spec.objective.iter().map(|(k, wt)| wt * w.get(k)).sum();
    // An overflow (a limit of 1e-308) ranks last but stays a number in the CSV files, never inf.
    (
        feasible,
        objective.min(f64::MAX),
        if feasible {
            0.0
        } else {
            f64::MAX.min(v.max(1e-12))
        },
    )
}

/// Ranking: feasible first by objective, then infeasible by violation.
pub(super) fn rank_key(c: &Candidate) -> (u8, f64) {
    if c.feasible {
        (0, c.objective)
    } else {
        (1, c.violation)
    }
}

/// Runs gain sets `gains` over `samples` in one batch and returns each one's worst case.
pub(super) fn evaluate(
    spec: &SearchSpec,
    be: &Backend,
    precision: Precision,
    setup: &BatchSetup,
    gains: &[Vec<f64>],
    samples: &[Vec<f64>],
    obs: &dyn Observer,
) -> Result<Vec<WorstCase>> {
    let mut rows = Vec::with_capacity(gains.len() * samples.len());
    for g in gains {
        for (s, inst) in spec.instances_for(g, samples)?.into_iter().enumerate() {
            rows.push((s as u32, inst));
        }
    }
    let batch = prepare_rows(&rows, setup, &spec.numerics, &[]);
    let r = be.run_observed(&batch, precision, &|_| {}, obs)?;
    Ok(r.metrics.chunks(samples.len()).map(WorstCase::of).collect())
}

/// A worst plant found by falsifying a candidate.
#[derive(Debug, Clone)]
pub struct Witness {
    /// Generation after which it was found (`generations` for the final falsification).
    pub generation: usize,
    /// The [`Candidate::id`] of the falsified candidate.
    pub candidate: usize,
    /// Its values of the uncertain parameters, in `[uncertainty]` order.
    pub point: Vec<f64>,
    /// max |e|/rho there on the kernel tier.
    pub max_e_over_rho: f64,
    /// The truth tier's metrics there (final falsification only).
    pub truth: Option<Metrics>,
    /// Instance-runs the falsification took.
    pub runs: usize,
}

pub(super) struct Falsified {
    pub(super) point: Vec<f64>,
    pub(super) objective: f64,
    pub(super) runs: usize,
    pub(super) truth: Option<Metrics>,
}

/// Falsifies gains `gains` over the box of the uncertainty set (each distribution's support;
/// a normal's mean +- 3 std): the worst max |e|/rho found with `budget` instance-runs.
#[allow(clippy::too_many_arguments)]
pub(super) fn falsify_candidate(
    spec: &SearchSpec,
    be: &Backend,
    precision: Precision,
    gains: &[f64],
    budget: usize,
    seed: u64,
    truth: bool,
    obs: &dyn Observer,
) -> Result<Falsified> {
    use crate::falsify::{run_falsify_observed, BoxAxis, FalsifySpec, Objective};
    let mut base = spec.base.clone();
    for (g, x) in spec.gains.iter().zip(gains) {
        base.push((g.key.clone(), Value::Number(*x)));
    }
    let axes = spec
        .uncertain
        .iter()
        .map(|(k, d)| {
            let (lo, hi) = corner_ends(d);
            BoxAxis {
                key: k.clone(),
                lo,
                hi,
            }
        })
        .collect();
    let fs = FalsifySpec {
        path: spec.path.clone(),
        text: spec.text.clone(),
        name: spec.name.clone(),
        seed,
        budget,
        population: (budget / 4).clamp(8, 64),
        elite_fraction: 0.2,
        mc_factor: 0,
        mc_seeds: 1,
        stop_at_violation: false,
        objective: Objective::MaxEOverRho,
        base,
        axes,
        numerics: spec.numerics,
        verify_truth: truth,
    };
    let r = run_falsify_observed(&fs, be, precision, obs)?;
    let w = &r.evaluations[r.worst];
    Ok(Falsified {
        point: w.point.clone(),
        objective: w.objective,
        runs: r.falsify_runs,
        truth: r.truth,
    })
}

/// Warnings for gains of `best` that sit on an end of their box (within 1 % of its normalised
/// range): the optimum may lie outside it. Each names the gain, the box and a wider one.
pub fn on_bounds(spec: &SearchSpec, best: &Candidate) -> Vec<String> {
    let plain = crate::sweep::summary::plain;
    spec.gains
        .iter()
        .zip(&best.u)
        .zip(&best.gains)
        .filter_map(|((g, &u), &x)| {
            let (end, wider) = if u >= 0.99 {
                ("upper", if g.log { (g.min, g.max * 4.0) } else { (g.min, g.max + (g.max - g.min)) })
            } else if u <= 0.01 {
                ("lower", if g.log { (g.min / 4.0, g.max) } else { ((g.min - (g.max - g.min)).max(if g.min >= 0.0 { 0.0 } else { f64::NEG_INFINITY }), g.max) })
            } else {
                return None;
            };
            if end == "lower" && wider.0 == g.min {
                return None; // already at 0 for a gain that cannot go negative: nothing to widen
            }
            Some(format!(
                "`{}` = {} sits on the {end} end of its box [{}, {}]: the best may lie outside it; widen it (e.g. to [{}, {}]) and search again",
                g.key,
                plain(x),
                plain(g.min),
                plain(g.max),
                plain(wider.0),
                plain(wider.1)
            ))
        })
        .collect()
}

/// The best gains on the truth tier over fresh samples.
pub struct Verification {
    /// Fresh samples run (`verify_samples`; one, the nominal plant, without uncertain parameters).
    pub samples: usize,
    /// Of them, the runs that stayed inside the envelope and did not diverge.
    pub inside: usize,
    /// max over the samples of max |e|/rho.
    pub worst_max_e_over_rho: f64,
    /// max over the samples of the settling time, s.
    pub worst_settling_time_s: f64,
}

/// The seed of the fresh uncertainty samples (the truth verification's, and `best.toml`'s): never
/// the search's own (`uncertainty_seed`), so those plants were not seen while searching.
pub fn fresh_seed(spec: &SearchSpec) -> u64 {
    // Kept below 2^63 so that best.toml can state it (TOML integers are i64).
    (spec.uncertainty_seed ^ 0x9e37_79b9_7f4a_7c15) & (i64::MAX as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::shared::metrics::metrics_init;

    /// The worst case is the maximum over the samples, metric by metric, and candidates.csv keeps
    /// its columns, with every objective among them.
    #[test]
    fn worst_case_is_the_maximum_of_each_metric() {
        let mut a = Metrics::from_slots(&metrics_init::<f64>());
        let mut b = a;
        (a.settling_time_s, b.settling_time_s) = (3.0, 7.0);
        (a.effort_tau, b.effort_tau) = (5.0, 2.0);
        (a.tip_max_m, b.tip_min_m) = (0.25, -0.5);
        b.first_violation_s = Some(1.0);
        let w = WorstCase::of(&[a, b]);
        assert_eq!(w.metric("settling_time_s"), 7.0);
        assert_eq!(w.get("effort_tau_n2m2s"), 5.0);
        assert_eq!(w.get(TIP_PEAK), 0.5);
        assert_eq!((w.violations, w.diverged), (1, 0));
        let names = WorstCase::column_names();
        assert_eq!(names[..PINNED_COLUMNS.len()], PINNED_COLUMNS);
        for key in super::super::OBJECTIVE_METRICS {
            assert!(names.contains(&key), "`{key}` has no column");
        }
        assert_eq!(w.columns().len(), names.len());
        assert_eq!(w.columns()[3], 7.0, "worst_settling_time_s");
    }
}
