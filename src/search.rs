//! Gain search: find gains that keep e(t) inside rho(t) for every plant of an uncertainty set, and
//! the best of them for an objective.
//!
//! Every candidate is run on every sample of the set, all candidates of a generation in one batch
//! on the backend (the GPU when there is one). The search is a cross-entropy method in the box
//! normalised to [0, 1]^d: generation 0 is a Latin hypercube; each later generation draws from a
//! normal fitted to the elite (feasible first, then by objective; infeasible ones by how far they
//! violate), keeping the elite. A final grid over two chosen gains (the others at the best
//! candidate's values) maps the feasible region. The chosen gains are then re-run on the CPU truth
//! tier over a fresh sample of the set that the search never saw.
//!
//! Every instance of sample `s` gets instance id `s`, hence the same noise realisation whatever
//! the candidate (common random numbers: candidates are compared on the same draws).

use crate::engine::{Backend, Precision};
use crate::metrics::Metrics;
use crate::output::write_atomic;
use crate::params::{Instance, Numerics};
use crate::scheme::{plan_setup, prepare_rows, BatchSetup};
use crate::sweep::keys::{self, Value};
use crate::sweep::sample::{draw, Distribution, Method};
use crate::sweep::spec::{build_instance, distribution, number, parse_base, parse_numerics, Ctx, SweepError};
use crate::truth::{simulate_truth, TruthOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// One searched gain: its key and box.
#[derive(Debug, Clone)]
pub struct GainAxis {
    pub key: String,
    pub min: f64,
    pub max: f64,
    /// Searched in log scale (`{ range = [min, max], log = true }`).
    pub log: bool,
}

impl GainAxis {
    /// The value at normalised position `u` in [0, 1].
    pub fn at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log {
            (self.min.ln() + u * (self.max.ln() - self.min.ln())).exp()
        } else {
            self.min + u * (self.max - self.min)
        }
    }
}

/// Limits every sample must satisfy, besides staying inside the envelope (always required).
#[derive(Debug, Clone, Copy, Default)]
pub struct Constraints {
    /// max |tau| <= this, N m.
    pub tau_max_nm: Option<f64>,
    /// max |f| <= this, N.
    pub f_max_n: Option<f64>,
    /// settling time <= this, s.
    pub settle_by_s: Option<f64>,
}

/// Worst-case metric names an objective may weight.
pub const OBJECTIVE_METRICS: [&str; 7] =
    ["settling_time_s", "tip_peak_m", "effort_tau_n2m2s", "effort_f_n2s", "tau_max_nm", "f_max_n", "max_e_over_rho"];

/// A parsed search specification (`sweeps/README.md`, "Search files").
#[derive(Debug, Clone)]
pub struct SearchSpec {
    pub path: PathBuf,
    pub text: String,
    pub name: String,
    pub seed: u64,
    pub generations: usize,
    pub population: usize,
    pub elite_fraction: f64,
    /// The two gains of the feasible-region map, and its cells per side.
    pub map: Option<(usize, usize)>,
    pub map_cells: usize,
    pub gains: Vec<GainAxis>,
    pub base: Vec<(String, Value)>,
    /// Uncertain parameters and their distributions.
    pub uncertain: Vec<(String, Distribution)>,
    /// The samples the search runs on: Monte Carlo draws, then corners.
    pub samples: Vec<Vec<f64>>,
    pub monte_carlo: usize,
    pub corners: usize,
    pub uncertainty_seed: u64,
    pub verify_samples: usize,
    pub constraints: Constraints,
    /// (worst-case metric, weight): objective = sum of weight x metric.
    pub objective: Vec<(String, f64)>,
    pub numerics: Numerics,
    /// Counterexample-guided mode (`[search] defend`): elite candidates falsified per generation
    /// (0: off). Their witnesses join the sample set of the following generations.
    pub defend: usize,
    /// Instance-runs of each of those falsifications (`[search] defend_budget`, default 120); the
    /// chosen gains are falsified with 4x this at the end.
    pub defend_budget: usize,
}

const SECTIONS: [&str; 7] = ["search", "gains", "base", "uncertainty", "constraints", "objective", "numerics"];

/// Reads a search file.
pub fn load_search(path: &Path) -> Result<SearchSpec, SweepError> {
    load_search_with(path, &SearchOverrides::default())
}

/// Command-line overrides of a search file's budget (`search --generations/--population/--samples`):
/// they replace `[search] generations`, `[search] population` and `[uncertainty] samples`.
#[derive(Debug, Clone, Copy, Default)]
pub struct SearchOverrides {
    pub generations: Option<usize>,
    pub population: Option<usize>,
    /// Monte Carlo samples of the uncertainty set (corners come on top when `corners = true`).
    pub samples: Option<usize>,
    /// `[search] defend`: elite candidates falsified per generation (counterexample-guided mode).
    pub defend: Option<usize>,
}

/// [`load_search`] with the budget overridden.
pub fn load_search_with(path: &Path, over: &SearchOverrides) -> Result<SearchSpec, SweepError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SweepError { file: file.clone(), line: None, key: None, msg: format!("cannot read: {e}") })?;
    let cx = Ctx { file: file.clone(), text: &text };
    let mut doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e.span().map(|s| crate::sweep::spec::line_of(&text, s.start));
        SweepError { file: file.clone(), line, key: None, msg: format!("not valid TOML: {}", e.message()) }
    })?;
    for (section, key, value) in [("search", "generations", over.generations), ("search", "population", over.population), ("uncertainty", "samples", over.samples), ("search", "defend", over.defend)] {
        if let Some(v) = value {
            let t = doc.entry(section).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(t) = t.as_table_mut() {
                t.insert(key.into(), toml::Value::Integer(v as i64));
            }
        }
    }
    for k in doc.keys() {
        if !SECTIONS.contains(&k.as_str()) {
            return Err(cx.err("", Some(k), format!("unknown section; expected one of [{}]", SECTIONS.join("], ["))));
        }
    }
    let table = |name: &str| match doc.get(name) {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t.clone()),
        Some(_) => Err(cx.err("", Some(name), format!("expected a table [{name}]"))),
    };
    let int = |section: &str, k: &str, v: &toml::Value, lo: i64, hi: i64| match v {
        toml::Value::Integer(i) if *i >= lo && *i <= hi => Ok(*i),
        _ => Err(cx.err(section, Some(k), format!("expected an integer in {lo}..={hi}"))),
    };

    let mut name = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let (mut seed, mut generations, mut population, mut elite_fraction, mut map_cells) = (1u64, 6usize, 48usize, 0.2f64, 12usize);
    let mut map_keys: Option<(String, String)> = None;
    let (mut defend, mut defend_budget) = (0usize, 120usize);
    for (k, v) in &table("search")? {
        match k.as_str() {
            "name" => name = v.as_str().ok_or_else(|| cx.err("search", Some(k), "expected a string"))?.to_string(),
            "seed" => seed = int("search", k, v, 0, i64::MAX)? as u64,
            "generations" => generations = int("search", k, v, 1, 100)? as usize,
            "population" => population = int("search", k, v, 4, 100_000)? as usize,
            "elite_fraction" => {
                elite_fraction = number(v).filter(|x| *x > 0.0 && *x < 1.0).ok_or_else(|| cx.err("search", Some(k), "expected a number in (0, 1)"))?
            }
            "map" => {
                let a = v.as_array().filter(|a| a.len() == 2 && a.iter().all(|x| x.is_str()));
                let a = a.ok_or_else(|| cx.err("search", Some(k), "expected two gain keys, e.g. [\"law.k1\", \"law.k3\"]"))?;
                map_keys = Some((a[0].as_str().unwrap().to_string(), a[1].as_str().unwrap().to_string()));
            }
            "map_cells" => map_cells = int("search", k, v, 2, 200)? as usize,
            "defend" => defend = int("search", k, v, 0, 100)? as usize,
            "defend_budget" => defend_budget = int("search", k, v, 8, 1_000_000)? as usize,
            _ => return Err(cx.err("search", Some(k), "unknown key; expected name, seed, generations, population, elite_fraction, map, map_cells, defend or defend_budget")),
        }
    }

    let mut gains = Vec::new();
    for (k, v) in &table("gains")? {
        let allowed = ["law.k1", "law.k2", "law.k3", "law.k4", "law.kp", "law.kd", "law.ki", "envelope.beta", "envelope.rho_inf"];
        if !allowed.contains(&k.as_str()) {
            return Err(cx.err("gains", Some(k), format!("expected one of {}", allowed.join(", "))));
        }
        let bad = || cx.err("gains", Some(k), "expected [min, max] or { range = [min, max], log = true } with min < max");
        let (range, log) = match v {
            toml::Value::Array(_) => (v.clone(), false),
            toml::Value::Table(t) => (t.get("range").cloned().ok_or_else(bad)?, t.get("log").and_then(|l| l.as_bool()).unwrap_or(false)),
            _ => return Err(bad()),
        };
        let r: Vec<f64> = range.as_array().ok_or_else(bad)?.iter().filter_map(number).collect();
        if r.len() != 2 || !(r[0] < r[1]) || (log && r[0] <= 0.0) || r.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(bad());
        }
        gains.push(GainAxis { key: k.clone(), min: r[0], max: r[1], log });
    }
    if gains.is_empty() {
        return Err(cx.err("gains", None, "no gain to search: add e.g. [gains] \"law.k1\" = [5.0, 60.0]"));
    }
    let map = match map_keys {
        Some((a, b)) => {
            let ia = gains.iter().position(|g| g.key == a).ok_or_else(|| cx.err("search", Some("map"), format!("`{a}` is not a searched gain")))?;
            let ib = gains.iter().position(|g| g.key == b).ok_or_else(|| cx.err("search", Some("map"), format!("`{b}` is not a searched gain")))?;
            if ia == ib {
                return Err(cx.err("search", Some("map"), "needs two different gains"));
            }
            Some((ia, ib))
        }
        None if gains.len() >= 2 => Some((0, 1)),
        None => None,
    };

    let base = parse_base(&cx, &table("base")?)?;
    for g in &gains {
        if base.iter().any(|(k, _)| *k == g.key) {
            return Err(cx.err("base", Some(&g.key), "is searched in [gains]; remove it here"));
        }
    }

    let mut uncertain = Vec::new();
    let (mut mc, mut corners, mut useed, mut verify) = (16usize, false, seed.wrapping_add(1), None);
    for (k, v) in &table("uncertainty")? {
        match k.as_str() {
            "samples" => mc = int("uncertainty", k, v, 0, 1_000_000)? as usize,
            "corners" => corners = v.as_bool().ok_or_else(|| cx.err("uncertainty", Some(k), "expected true or false"))?,
            "seed" => useed = int("uncertainty", k, v, 0, i64::MAX)? as u64,
            "verify_samples" => verify = Some(int("uncertainty", k, v, 1, 100_000)? as usize),
            _ => {
                if !keys::NUMERIC_KEYS.contains(&k.as_str()) || k.starts_with("law.") {
                    return Err(cx.err("uncertainty", Some(k), "expected samples, corners, seed, verify_samples, or a plant/envelope/UND key with a distribution"));
                }
                if base.iter().any(|(b, _)| b == k) || gains.iter().any(|g| g.key == *k) {
                    return Err(cx.err("uncertainty", Some(k), "already set in [base] or [gains]"));
                }
                uncertain.push((k.clone(), distribution(&cx, "uncertainty", k, v)?));
            }
        }
    }
    let mut samples = if uncertain.is_empty() { vec![vec![]] } else { draw(&uncertain.iter().map(|(_, d)| d.clone()).collect::<Vec<_>>(), mc, Method::MonteCarlo, useed) };
    let mut n_corners = 0;
    if corners && !uncertain.is_empty() {
        if uncertain.len() > 10 {
            return Err(cx.err("uncertainty", Some("corners"), "more than 10 uncertain parameters: 2^d corners would be too many"));
        }
        let ends: Vec<(f64, f64)> = uncertain.iter().map(|(_, d)| corner_ends(d)).collect();
        for mask in 0..(1usize << ends.len()) {
            samples.push(ends.iter().enumerate().map(|(i, (lo, hi))| if mask >> i & 1 == 1 { *hi } else { *lo }).collect());
        }
        n_corners = 1 << ends.len();
    }
    if samples.is_empty() {
        return Err(cx.err("uncertainty", Some("samples"), "the set is empty: give samples > 0 or corners = true"));
    }
    // One generation is one batch of population x samples instances: bound it before anything runs.
    let per_batch = population.max(map_cells * map_cells).saturating_mul(samples.len());
    if per_batch > crate::sweep::spec::MAX_INSTANCES {
        return Err(cx.err(
            "search",
            Some("population"),
            format!("one generation would run {} x {} = {per_batch} instances at once; at most {} (lower [search] population or map_cells, or [uncertainty] samples)", population.max(map_cells * map_cells), samples.len(), crate::sweep::spec::MAX_INSTANCES),
        ));
    }

    let mut constraints = Constraints::default();
    for (k, v) in &table("constraints")? {
        let x = number(v).filter(|x| *x > 0.0).ok_or_else(|| cx.err("constraints", Some(k), "expected a number > 0"))?;
        match k.as_str() {
            "tau_max_nm" => constraints.tau_max_nm = Some(x),
            "f_max_n" => constraints.f_max_n = Some(x),
            "settle_by_s" => constraints.settle_by_s = Some(x),
            _ => return Err(cx.err("constraints", Some(k), "expected tau_max_nm, f_max_n or settle_by_s (staying inside the envelope is always required)")),
        }
    }
    let mut objective = Vec::new();
    for (k, v) in &table("objective")? {
        if !OBJECTIVE_METRICS.contains(&k.as_str()) {
            return Err(cx.err("objective", Some(k), format!("expected a weight for one of {}", OBJECTIVE_METRICS.join(", "))));
        }
        let w = number(v).filter(|x| *x >= 0.0 && x.is_finite()).ok_or_else(|| cx.err("objective", Some(k), "expected a weight >= 0"))?;
        objective.push((k.clone(), w));
    }
    if objective.is_empty() {
        objective.push(("settling_time_s".into(), 1.0));
    }
    let numerics = parse_numerics(&cx, &table("numerics")?)?;
    let spec = SearchSpec {
        path: path.to_path_buf(),
        text: text.clone(),
        name,
        seed,
        generations,
        population,
        elite_fraction,
        map,
        map_cells,
        gains,
        base,
        uncertain,
        monte_carlo: samples.len() - n_corners,
        corners: n_corners,
        samples,
        uncertainty_seed: useed,
        verify_samples: verify.unwrap_or(mc.max(8)),
        constraints,
        objective,
        numerics,
        defend,
        defend_budget,
    };
    // Every instance the search can make must be valid: check the box corners on every sample.
    for corner in [0.0, 1.0] {
        let g: Vec<f64> = spec.gains.iter().map(|a| a.at(corner)).collect();
        for s in 0..spec.samples.len() {
            spec.instance(&cx, &g, &spec.samples[s], s)?;
        }
    }
    Ok(spec)
}

/// Corners of a distribution's support for the corner plants: the bounds of bounded ones, mean
/// +- 2 std of a normal.
fn corner_ends(d: &Distribution) -> (f64, f64) {
    match *d {
        Distribution::Uniform { min, max } | Distribution::LogUniform { min, max } | Distribution::TruncatedNormal { min, max, .. } => (min, max),
        Distribution::Normal { mean, std } => (mean - 2.0 * std, mean + 2.0 * std),
    }
}

fn dist_toml(d: &Distribution) -> String {
    match *d {
        Distribution::Uniform { min, max } => format!("{{ uniform = [{min:?}, {max:?}] }}"),
        Distribution::Normal { mean, std } => format!("{{ normal = [{mean:?}, {std:?}] }}"),
        Distribution::LogUniform { min, max } => format!("{{ log_uniform = [{min:?}, {max:?}] }}"),
        Distribution::TruncatedNormal { mean, std, min, max } => format!("{{ truncated_normal = [{mean:?}, {std:?}, {min:?}, {max:?}] }}"),
    }
}

impl SearchSpec {
    fn instance(&self, cx: &Ctx, gains: &[f64], sample: &[f64], id: usize) -> Result<Instance, SweepError> {
        let mut assign: Vec<(&str, &str, Value)> = self.base.iter().map(|(k, v)| ("base", k.as_str(), v.clone())).collect();
        for ((k, _), x) in self.uncertain.iter().zip(sample) {
            assign.push(("uncertainty", k, Value::Number(*x)));
        }
        for (g, x) in self.gains.iter().zip(gains) {
            assign.push(("gains", &g.key, Value::Number(*x)));
        }
        build_instance(cx, &assign, id, self.seed)
    }

    fn instances_for(&self, gains: &[f64], samples: &[Vec<f64>]) -> Result<Vec<Instance>, String> {
        let cx = Ctx { file: self.path.display().to_string(), text: &self.text };
        samples.iter().enumerate().map(|(s, x)| self.instance(&cx, gains, x, s).map_err(|e| e.to_string())).collect()
    }
}

/// Worst case of one candidate over the set.
#[derive(Debug, Clone, Copy, Default)]
pub struct WorstCase {
    pub max_e_over_rho: f64,
    /// Samples that left the envelope / diverged.
    pub violations: usize,
    pub diverged: usize,
    pub settling_time_s: f64,
    /// max over samples of max |w(l)|, m.
    pub tip_peak_m: f64,
    pub tau_max_nm: f64,
    pub f_max_n: f64,
    pub effort_tau_n2m2s: f64,
    pub effort_f_n2s: f64,
}

impl WorstCase {
    pub fn of(ms: &[Metrics]) -> Self {
        let mut w = WorstCase::default();
        for m in ms {
            w.max_e_over_rho = w.max_e_over_rho.max(m.max_e_over_rho);
            w.violations += m.first_violation_s.is_some() as usize;
            w.diverged += m.diverged as usize;
            w.settling_time_s = w.settling_time_s.max(m.settling_time_s);
            w.tip_peak_m = w.tip_peak_m.max(m.tip_max_m.abs().max(m.tip_min_m.abs()));
            w.tau_max_nm = w.tau_max_nm.max(m.tau_max_nm);
            w.f_max_n = w.f_max_n.max(m.f_max_n);
            w.effort_tau_n2m2s = w.effort_tau_n2m2s.max(m.effort_tau);
            w.effort_f_n2s = w.effort_f_n2s.max(m.effort_f);
        }
        w
    }
    pub fn get(&self, name: &str) -> f64 {
        match name {
            "settling_time_s" => self.settling_time_s,
            "tip_peak_m" => self.tip_peak_m,
            "effort_tau_n2m2s" => self.effort_tau_n2m2s,
            "effort_f_n2s" => self.effort_f_n2s,
            "tau_max_nm" => self.tau_max_nm,
            "f_max_n" => self.f_max_n,
            _ => self.max_e_over_rho,
        }
    }
}

/// One evaluated candidate.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub id: usize,
    pub generation: usize,
    /// Normalised position in the box.
    pub u: Vec<f64>,
    pub gains: Vec<f64>,
    pub worst: WorstCase,
    pub feasible: bool,
    pub objective: f64,
    /// 0 when feasible; how far from feasible otherwise (sum of relative excesses).
    pub violation: f64,
    /// Size of the sample set it was judged on (it grows in the counterexample-guided mode).
    pub samples: usize,
}

fn judge(spec: &SearchSpec, w: &WorstCase, n: usize) -> (bool, f64, f64) {
    let c = &spec.constraints;
    let mut v = (w.max_e_over_rho - 1.0).max(0.0) + w.violations as f64 / n as f64 + 10.0 * w.diverged as f64 / n as f64;
    let excess = |x: f64, lim: Option<f64>| lim.map(|l| (x / l - 1.0).max(0.0)).unwrap_or(0.0);
    v += excess(w.tau_max_nm, c.tau_max_nm) + excess(w.f_max_n, c.f_max_n) + excess(w.settling_time_s, c.settle_by_s);
    let feasible = w.violations == 0 && w.diverged == 0 && v == 0.0;
    let objective: f64 = spec.objective.iter().map(|(k, wt)| wt * w.get(k)).sum();
    (feasible, objective, if feasible { 0.0 } else { v.max(1e-12) })
}

/// Ranking: feasible first by objective, then infeasible by violation.
fn rank_key(c: &Candidate) -> (u8, f64) {
    if c.feasible {
        (0, c.objective)
    } else {
        (1, c.violation)
    }
}

/// Runs gain sets `gains` over `samples` in one batch and returns each one's worst case.
fn evaluate(spec: &SearchSpec, be: &Backend, precision: Precision, setup: &BatchSetup, gains: &[Vec<f64>], samples: &[Vec<f64>]) -> Result<Vec<WorstCase>, String> {
    let mut rows = Vec::with_capacity(gains.len() * samples.len());
    for g in gains {
        for (s, inst) in spec.instances_for(g, samples)?.into_iter().enumerate() {
            rows.push((s as u32, inst));
        }
    }
    let batch = prepare_rows(&rows, setup, &spec.numerics, &[]);
    let r = be.run(&batch, precision, &|_| {})?;
    Ok(r.metrics.chunks(samples.len()).map(WorstCase::of).collect())
}

/// What a search found.
pub struct SearchReport {
    pub candidates: Vec<Candidate>,
    pub best: Option<Candidate>,
    /// [`on_bounds`] of the best candidate.
    pub on_bounds: Vec<String>,
    pub instance_runs: usize,
    pub verification: Option<Verification>,
    /// Counterexample-guided mode: the witnesses that joined the set, and the falsified worst
    /// case of the chosen gains (with its truth-tier metrics).
    pub witnesses: Vec<Witness>,
    pub defended: Option<Witness>,
}

/// A worst plant found by falsifying a candidate.
#[derive(Debug, Clone)]
pub struct Witness {
    /// Generation after which it was found (`generations` for the final falsification).
    pub generation: usize,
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

struct Falsified {
    point: Vec<f64>,
    objective: f64,
    runs: usize,
    truth: Option<Metrics>,
}

/// Falsifies gains `gains` over the box of the uncertainty set (each distribution's support;
/// a normal's mean +- 3 std): the worst max |e|/rho found with `budget` instance-runs.
fn falsify_candidate(spec: &SearchSpec, be: &Backend, precision: Precision, gains: &[f64], budget: usize, seed: u64, truth: bool) -> Result<Falsified, String> {
    use crate::falsify::{run_falsify, BoxAxis, FalsifySpec, Objective};
    let mut base = spec.base.clone();
    for (g, x) in spec.gains.iter().zip(gains) {
        base.push((g.key.clone(), Value::Number(*x)));
    }
    let axes = spec
        .uncertain
        .iter()
        .map(|(k, d)| {
            let (lo, hi) = corner_ends(d);
            BoxAxis { key: k.clone(), lo, hi }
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
        stop_at_violation: false,
        objective: Objective::MaxEOverRho,
        base,
        axes,
        numerics: spec.numerics,
        verify_truth: truth,
    };
    let r = run_falsify(&fs, be, precision)?;
    let w = &r.evaluations[r.worst];
    Ok(Falsified { point: w.point.clone(), objective: w.objective, runs: r.falsify_runs, truth: r.truth })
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
    pub samples: usize,
    pub inside: usize,
    pub worst_max_e_over_rho: f64,
    pub worst_settling_time_s: f64,
}

/// Runs the search and writes its outputs into `out`.
/// The seed of the fresh uncertainty samples (the truth verification's, and `best.toml`'s): never
/// the search's own (`uncertainty_seed`), so those plants were not seen while searching.
pub fn fresh_seed(spec: &SearchSpec) -> u64 {
    // Kept below 2^63 so that best.toml can state it (TOML integers are i64).
    (spec.uncertainty_seed ^ 0x9e37_79b9_7f4a_7c15) & (i64::MAX as u64)
}

pub fn run_search(spec: &SearchSpec, out: &Path, backend: &str, precision: Precision, quiet: bool) -> Result<SearchReport, String> {
    let start = std::time::Instant::now();
    let be = Backend::open_for(backend, precision, quiet)?;
    if !quiet {
        eprintln!("search `{}`: {} gains, {} samples ({} Monte Carlo + {} corners), {} generations x {} candidates on {} ({})",
            spec.name, spec.gains.len(), spec.samples.len(), spec.monte_carlo, spec.corners, spec.generations, spec.population, be.name(), be.describe());
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    // One step for every candidate: plan over the set at the box's largest values (the step
    // bound grows with the proportional gain).
    let top: Vec<f64> = spec.gains.iter().map(|g| g.max).collect();
    let setup = plan_setup(&spec.instances_for(&top, &spec.samples)?, &spec.numerics).map_err(|e| e.to_string())?;
    let d = spec.gains.len();
    // The sample set; in the counterexample-guided mode it grows by the witnesses found.
    let mut samples = spec.samples.clone();
    let mut witnesses: Vec<Witness> = Vec::new();
    let mut falsified = 0usize;
    let elite_n = ((spec.population as f64 * spec.elite_fraction).ceil() as usize).max(2);
    let mut all: Vec<Candidate> = Vec::new();
    let mut runs = 0usize;
    let mut us: Vec<Vec<f64>> = draw(&vec![Distribution::Uniform { min: 0.0, max: 1.0 }; d], spec.population, Method::LatinHypercube, spec.seed);
    let mut gen_lines = Vec::new();
    for gen in 0..spec.generations {
        let n = samples.len();
        let gains: Vec<Vec<f64>> = us.iter().map(|u| spec.gains.iter().zip(u).map(|(g, x)| g.at(*x)).collect()).collect();
        let worst = evaluate(spec, &be, precision, &setup, &gains, &samples)?;
        runs += gains.len() * n;
        for ((u, g), w) in us.iter().zip(gains).zip(worst) {
            let (feasible, objective, violation) = judge(spec, &w, n);
            all.push(Candidate { id: all.len(), generation: gen, u: u.clone(), gains: g, worst: w, feasible, objective, violation, samples: n });
        }
        // Only candidates judged on the whole current set compete.
        let mut ranked: Vec<&Candidate> = all.iter().filter(|c| c.samples == n).collect();
        ranked.sort_by(|a, b| rank_key(a).partial_cmp(&rank_key(b)).unwrap().then(a.id.cmp(&b.id)));
        let feasible_gen = all.iter().filter(|c| c.generation == gen && c.feasible).count();
        let best = ranked[0];
        gen_lines.push(format!(
            "| {gen} | {} | {feasible_gen} | {} | {} |",
            spec.population,
            if best.feasible { format!("{:.6e}", best.objective) } else { "none feasible yet".into() },
            spec.gains.iter().zip(&best.gains).map(|(g, x)| format!("{} = {x:.4}", g.key)).collect::<Vec<_>>().join(", ")
        ));
        if !quiet {
            eprintln!(
                "  generation {}/{}: {feasible_gen} of {} candidates feasible; best so far: {}, {}",
                gen + 1,
                spec.generations,
                spec.population,
                if best.feasible { format!("objective {}", crate::sweep::summary::plain(best.objective)) } else { "none feasible yet".into() },
                spec.gains.iter().zip(&best.gains).map(|(g, x)| format!("{} = {}", g.key, crate::sweep::summary::plain(*x))).collect::<Vec<_>>().join(", ")
            );
        }
        if gen + 1 == spec.generations {
            break;
        }
        // Fit the elite and draw the next generation (the elite itself is kept in `all`).
        let elite: Vec<&Candidate> = ranked.iter().take(elite_n).copied().collect();
        // Counterexample-guided: falsify the best elite candidates over the set's box; their
        // witnesses join the set, and the elite is re-judged on it in the next generation.
        let mut carry: Vec<Vec<f64>> = Vec::new();
        if spec.defend > 0 && !spec.uncertain.is_empty() {
            let grown = samples.len();
            for (k, c) in elite.iter().take(spec.defend).enumerate() {
                let f = falsify_candidate(spec, &be, precision, &c.gains, spec.defend_budget, spec.seed.wrapping_add(31 * gen as u64 + k as u64), false)?;
                runs += f.runs;
                falsified += 1;
                if !samples.contains(&f.point) {
                    samples.push(f.point.clone());
                    witnesses.push(Witness { generation: gen, candidate: c.id, point: f.point, max_e_over_rho: f.objective, truth: None, runs: f.runs });
                }
            }
            if samples.len() > grown {
                carry = elite.iter().map(|c| c.u.clone()).collect();
                if !quiet {
                    eprintln!("  generation {}/{}: falsified {} elite candidates, {} new worst plants join the set ({} samples now)", gen + 1, spec.generations, spec.defend.min(elite.len()), samples.len() - grown, samples.len());
                }
            }
        }
        let mean: Vec<f64> = (0..d).map(|k| elite.iter().map(|c| c.u[k]).sum::<f64>() / elite.len() as f64).collect();
        let std: Vec<f64> = (0..d)
            .map(|k| (elite.iter().map(|c| (c.u[k] - mean[k]).powi(2)).sum::<f64>() / elite.len() as f64).sqrt().max(0.02))
            .collect();
        let dists: Vec<Distribution> = mean.iter().zip(&std).map(|(m, s)| Distribution::Normal { mean: *m, std: *s }).collect();
        us = draw(&dists, spec.population, Method::MonteCarlo, spec.seed.wrapping_add(1000 * (gen as u64 + 1)))
            .into_iter()
            .map(|u| u.into_iter().map(|x| x.clamp(0.0, 1.0)).collect())
            .collect();
        for (slot, u) in us.iter_mut().zip(carry) {
            *slot = u;
        }
    }
    let n = samples.len();
    let mut ranked: Vec<Candidate> = all.iter().filter(|c| c.samples == n).cloned().collect();
    ranked.sort_by(|a, b| rank_key(a).partial_cmp(&rank_key(b)).unwrap().then(a.id.cmp(&b.id)));
    let best = ranked.first().filter(|c| c.feasible).cloned();

    // The feasible region over two gains, the others at the best (or top-ranked) candidate's.
    let mut map_rows = Vec::new();
    if let Some((ia, ib)) = spec.map {
        let anchor = ranked[0].gains.clone();
        let m = spec.map_cells;
        let grid: Vec<Vec<f64>> = (0..m * m)
            .map(|c| {
                let mut g = anchor.clone();
                g[ia] = spec.gains[ia].at((c / m) as f64 / (m - 1) as f64);
                g[ib] = spec.gains[ib].at((c % m) as f64 / (m - 1) as f64);
                g
            })
            .collect();
        let worst = evaluate(spec, &be, precision, &setup, &grid, &samples)?;
        runs += grid.len() * n;
        for (g, w) in grid.iter().zip(worst) {
            let (feasible, objective, _) = judge(spec, &w, n);
            map_rows.push((g[ia], g[ib], w.max_e_over_rho, feasible, objective));
        }
    }

    // Counterexample-guided mode: the chosen gains falsified with 4x the budget, the witness on
    // the truth tier.
    let defended = match (&best, spec.defend > 0 && !spec.uncertain.is_empty()) {
        (Some(b), true) => {
            let f = falsify_candidate(spec, &be, precision, &b.gains, 4 * spec.defend_budget, spec.seed ^ 0xdef3_u64, true)?;
            runs += f.runs;
            Some(Witness { generation: spec.generations, candidate: b.id, point: f.point, max_e_over_rho: f.objective, truth: f.truth, runs: f.runs })
        }
        _ => None,
    };

    // Verification on the truth tier over samples the search never saw.
    let verification = match &best {
        Some(b) if !spec.uncertain.is_empty() || spec.verify_samples > 0 => {
            let fresh = if spec.uncertain.is_empty() {
                vec![vec![]]
            } else {
                let dists: Vec<Distribution> = spec.uncertain.iter().map(|(_, d)| d.clone()).collect();
                draw(&dists, spec.verify_samples, Method::MonteCarlo, fresh_seed(spec))
            };
            let insts = spec.instances_for(&b.gains, &fresh)?;
            let ms: Vec<Metrics> = insts
                .par_iter()
                .enumerate()
                .map(|(s, inst)| simulate_truth(inst, &spec.numerics, &TruthOptions::default(), s as u32).map(|r| r.metrics).map_err(|e| e.to_string()))
                .collect::<Result<_, _>>()?;
            let w = WorstCase::of(&ms);
            Some(Verification { samples: ms.len(), inside: ms.iter().filter(|m| m.inside_envelope()).count(), worst_max_e_over_rho: w.max_e_over_rho, worst_settling_time_s: w.settling_time_s })
        }
        _ => None,
    };

    let bounds = best.as_ref().map(|b| on_bounds(spec, b)).unwrap_or_default();
    write_outputs(spec, out, &all, best.as_ref(), &map_rows, &gen_lines, runs, verification.as_ref(), &be, start.elapsed().as_secs_f64(), &bounds, (&witnesses, falsified), defended.as_ref())?;
    Ok(SearchReport { candidates: all, best, on_bounds: bounds, instance_runs: runs, verification, witnesses, defended })
}

fn csv_bytes(header: &[String], rows: &[Vec<String>]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).unwrap();
    for r in rows {
        w.write_record(r).unwrap();
    }
    w.into_inner().unwrap()
}

/// Feasible candidates not dominated in (worst settling time, worst effort_tau), by settling time.
pub fn pareto(cands: &[Candidate]) -> Vec<&Candidate> {
    let f: Vec<&Candidate> = cands.iter().filter(|c| c.feasible).collect();
    let mut front: Vec<&Candidate> = f
        .iter()
        .filter(|c| {
            !f.iter().any(|o| {
                let (a, b) = ((o.worst.settling_time_s, o.worst.effort_tau_n2m2s), (c.worst.settling_time_s, c.worst.effort_tau_n2m2s));
                a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
            })
        })
        .copied()
        .collect();
    front.sort_by(|a, b| a.worst.settling_time_s.total_cmp(&b.worst.settling_time_s));
    front
}

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    spec: &SearchSpec,
    out: &Path,
    all: &[Candidate],
    best: Option<&Candidate>,
    map_rows: &[(f64, f64, f64, bool, f64)],
    gen_lines: &[String],
    runs: usize,
    ver: Option<&Verification>,
    be: &Backend,
    wall: f64,
    bounds: &[String],
    (witnesses, falsified): (&[Witness], usize),
    defended: Option<&Witness>,
) -> Result<(), String> {
    let io = |e: std::io::Error| e.to_string();
    let worst_cols = ["max_e_over_rho", "samples_violating", "samples_diverged", "settling_time_s", "tip_peak_m", "tau_max_nm", "f_max_n", "effort_tau_n2m2s", "effort_f_n2s"];
    let mut header: Vec<String> = vec!["candidate".into(), "generation".into()];
    header.extend(spec.gains.iter().map(|g| g.key.clone()));
    header.push("feasible".into());
    header.extend(worst_cols.iter().map(|c| format!("worst_{c}")));
    header.extend(["objective".into(), "violation".into()]);
    let row = |c: &Candidate| {
        let w = &c.worst;
        let mut r = vec![c.id.to_string(), c.generation.to_string()];
        r.extend(c.gains.iter().map(|x| format!("{x}")));
        r.push((c.feasible as u8).to_string());
        r.extend([w.max_e_over_rho, w.violations as f64, w.diverged as f64, w.settling_time_s, w.tip_peak_m, w.tau_max_nm, w.f_max_n, w.effort_tau_n2m2s, w.effort_f_n2s].iter().map(|x| format!("{x}")));
        r.extend([format!("{}", c.objective), format!("{}", c.violation)]);
        r
    };
    write_atomic(&out.join("candidates.csv"), &csv_bytes(&header, &all.iter().map(row).collect::<Vec<_>>())).map_err(io)?;
    let front = pareto(all);
    write_atomic(&out.join("pareto.csv"), &csv_bytes(&header, &front.iter().map(|c| row(c)).collect::<Vec<_>>())).map_err(io)?;
    if let Some((ia, ib)) = spec.map {
        let h: Vec<String> = vec![spec.gains[ia].key.clone(), spec.gains[ib].key.clone(), "worst_max_e_over_rho".into(), "feasible".into(), "objective".into()];
        let rows: Vec<Vec<String>> = map_rows.iter().map(|r| vec![format!("{}", r.0), format!("{}", r.1), format!("{}", r.2), (r.3 as u8).to_string(), format!("{}", r.4)]).collect();
        write_atomic(&out.join("feasible_region.csv"), &csv_bytes(&h, &rows)).map_err(io)?;
    }
    write_atomic(&out.join("search.toml"), spec.text.as_bytes()).map_err(io)?;
    let figures = draw_figures(spec, out, all, &front, map_rows)?;

    // best.toml: usable as a sweep file.
    if let Some(b) = best {
        let mut t = format!(
            "# Chosen by `flexsweep search {}`: the best robustly feasible gains.\n# Usable as a sweep file: the gains fixed, the uncertainty set drawn at random with a seed the\n# search never used (the truth verification's fresh plants of search.md, {} of them).\n[sweep]\nname = \"{}_best\"\nseed = {}\n\n[base]\n",
            spec.path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default(),
            spec.verify_samples.max(1),
            spec.name,
            spec.seed
        );
        for (k, v) in &spec.base {
            t.push_str(&format!("\"{k}\" = {}\n", toml_value(v)));
        }
        for (g, x) in spec.gains.iter().zip(&b.gains) {
            t.push_str(&format!("\"{}\" = {x:?}\n", g.key));
        }
        t.push_str(&format!("\n[numerics]\nhorizon_s = {:?}\nelements = {}\n", spec.numerics.horizon_s, spec.numerics.elements));
        if let Some(dt) = spec.numerics.dt {
            t.push_str(&format!("dt = {dt:?}\n"));
        }
        if !spec.uncertain.is_empty() {
            t.push_str(&format!("\n[random]\nsamples = {}\nseed = {}\n", spec.verify_samples.max(1), fresh_seed(spec)));
            for (k, d) in &spec.uncertain {
                t.push_str(&format!("\"{k}\" = {}\n", dist_toml(d)));
            }
        }
        write_atomic(&out.join("best.toml"), t.as_bytes()).map_err(io)?;
    }

    // search.md
    let mut s = format!("# Gain search `{}`\n\n", spec.name);
    s.push_str("## What was searched\n\n");
    for g in &spec.gains {
        s.push_str(&format!("- `{}` in [{}, {}]{}\n", g.key, g.min, g.max, if g.log { " (log scale)" } else { "" }));
    }
    s.push_str(&format!(
        "- uncertainty set: {} samples ({} Monte Carlo, seed {}; {} corner plants) of {}\n",
        spec.samples.len(),
        spec.monte_carlo,
        spec.uncertainty_seed,
        spec.corners,
        if spec.uncertain.is_empty() { "nothing (the nominal plant only)".to_string() } else { spec.uncertain.iter().map(|(k, d)| format!("`{k}` {}", dist_toml(d))).collect::<Vec<_>>().join(", ") }
    ));
    if !spec.base.is_empty() {
        s.push_str(&format!("- fixed: {}\n", spec.base.iter().map(|(k, v)| format!("`{k}` = {}", toml_value(v))).collect::<Vec<_>>().join(", ")));
    }
    let c = &spec.constraints;
    s.push_str(&format!(
        "- constraints on every sample: |e| < rho(t) throughout, no divergence{}{}{}\n",
        c.tau_max_nm.map(|x| format!(", max |tau| <= {x} N m")).unwrap_or_default(),
        c.f_max_n.map(|x| format!(", max |f| <= {x} N")).unwrap_or_default(),
        c.settle_by_s.map(|x| format!(", settled by {x} s")).unwrap_or_default()
    ));
    s.push_str(&format!("- objective: minimise {} (worst case over the set)\n", spec.objective.iter().map(|(k, w)| format!("{w} x {k}")).collect::<Vec<_>>().join(" + ")));
    s.push_str(&format!(
        "- method: cross-entropy, {} generations x {} candidates, elite {:.0} %, seed {}; horizon {} s, kernel {}; backend {} ({})\n\n",
        spec.generations, spec.population, 100.0 * spec.elite_fraction, spec.seed, spec.numerics.horizon_s, spec.numerics.kernel_description(), be.name(), be.describe()
    ));
    s.push_str("| generation | candidates | feasible | best objective so far | best gains so far |\n|---:|---:|---:|---:|---|\n");
    for l in gen_lines {
        s.push_str(l);
        s.push('\n');
    }
    s.push_str(&format!(
        "\n{} instance-runs in all ({} candidates x {} samples, plus the {}-cell feasibility map); wall time {:.1} s.\n\n## Result\n\n",
        runs,
        all.len(),
        spec.samples.len(),
        map_rows.len(),
        wall
    ));
    let feasible = all.iter().filter(|c| c.feasible).count();
    s.push_str(&format!("{feasible} of {} candidates are robustly feasible (inside the envelope on every sample, constraints met).\n\n", all.len()));
    match best {
        Some(b) => {
            s.push_str(&format!(
                "Best: {} — objective {:.6e}; worst case over the set: max |e|/rho = {:.4}, settling time {:.2} s, tip peak {:.4} m, max |tau| {:.3} N m, max |f| {:.4} N, int tau^2 dt {:.4e}. Written to `best.toml`.\n\n",
                spec.gains.iter().zip(&b.gains).map(|(g, x)| format!("`{}` = {x:.6}", g.key)).collect::<Vec<_>>().join(", "),
                b.objective,
                b.worst.max_e_over_rho,
                b.worst.settling_time_s,
                b.worst.tip_peak_m,
                b.worst.tau_max_nm,
                b.worst.f_max_n,
                b.worst.effort_tau_n2m2s
            ));
            for w in bounds {
                s.push_str(&format!("**Warning:** {w}.\n\n"));
            }
            s.push_str(&format!("Pareto front (settling time vs control effort, feasible only): {} points in `pareto.csv`.\n\n", front.len()));
        }
        None => s.push_str("No candidate is robustly feasible: widen the gain box, loosen the constraints or the envelope, or add generations.\n\n"),
    }
    if spec.map.is_some() {
        let nf = map_rows.iter().filter(|r| r.3).count();
        s.push_str(&format!("Feasible region map: {nf} of {} cells feasible (`feasible_region.csv`).\n\n", map_rows.len()));
    }
    for f in &figures {
        s.push_str(&format!("![{f}](figures/{f}.png)\n\n"));
    }
    if spec.defend > 0 {
        let plain = crate::sweep::summary::plain;
        let at = |p: &[f64]| spec.uncertain.iter().zip(p).map(|((k, _), x)| format!("`{k}` = {}", plain(*x))).collect::<Vec<_>>().join(", ");
        s.push_str(&format!(
            "## Defended against falsified plants (counterexample-guided)\n\nAfter each generation the {} best candidates were falsified over the set's box ({} instance-runs each, {} falsifications); the {} worst plants found that were not in the set yet joined it (the others were, e.g. its corners), so later generations (and the chosen gains) were judged on them too:\n\n",
            spec.defend,
            spec.defend_budget,
            falsified,
            witnesses.len()
        ));
        for w in witnesses {
            s.push_str(&format!("- after generation {}, from candidate {}: max |e|/ρ = {} at {}\n", w.generation, w.candidate, plain(w.max_e_over_rho), at(&w.point)));
        }
        match defended {
            Some(w) => {
                s.push_str(&format!(
                    "\n**Falsified worst case of the chosen gains** ({} instance-runs): max |e|/ρ = {} at {}{}.\n\n",
                    w.runs,
                    plain(w.max_e_over_rho),
                    at(&w.point),
                    match &w.truth {
                        Some(t) => format!("; on the truth tier: max |e|/ρ = {} ({})", plain(t.max_e_over_rho), if t.inside_envelope() { "inside the envelope: the gains hold there" } else { "leaves the envelope: a counterexample" }),
                        None => "; the truth tier could not run it".into(),
                    }
                ));
            }
            None => s.push_str("\nNo gains were chosen, so none was falsified at the end.\n\n"),
        }
    }
    s.push_str("## Verification on the truth tier\n\n");
    match ver {
        Some(v) => s.push_str(&format!(
            "The best gains re-run on the CPU truth tier (Hermite FEM + RK4, f64) over {} fresh samples of the uncertainty set, not used in the search: {} of {} stay inside the envelope ({}); worst max |e|/rho = {:.4}, worst settling time {:.2} s.\n",
            v.samples,
            v.inside,
            v.samples,
            if v.inside == v.samples { "PASS: robustly inside on the fresh set" } else { "FAIL: some fresh plants leave the envelope" },
            v.worst_max_e_over_rho,
            v.worst_settling_time_s
        )),
        None => s.push_str("Not run: no feasible gains.\n"),
    }
    write_atomic(&out.join("search.md"), s.as_bytes()).map_err(io)
}

/// The Pareto figure (all feasible candidates, the front joined) and the feasible-region map, in
/// `out/figures/`. Returns the figure names.
fn draw_figures(spec: &SearchSpec, out: &Path, all: &[Candidate], front: &[&Candidate], map_rows: &[(f64, f64, f64, bool, f64)]) -> Result<Vec<String>, String> {
    use crate::plot::heatmap::{edges_from_centers, ColorMap, HeatMap, Scale};
    use crate::plot::line::{LineChart, Series};
    use crate::plot::{color, labels, Figure, Panel};
    let dir = out.join("figures");
    let mut names = Vec::new();
    let feasible: Vec<(f64, f64)> = all.iter().filter(|c| c.feasible).map(|c| (c.worst.settling_time_s, c.worst.effort_tau_n2m2s)).collect();
    if !feasible.is_empty() {
        let mut front_pts: Vec<(f64, f64)> = front.iter().map(|c| (c.worst.settling_time_s, c.worst.effort_tau_n2m2s)).collect();
        front_pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        // The view: the front and the bulk of the cloud (up to its 90th percentile on each axis,
        // and at least twice the front's extent), so that one outlier does not squash the front.
        let pct = |mut v: Vec<f64>, q: f64| {
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * q).round() as usize]
        };
        let span = |v: &[f64]| v.iter().cloned().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        let (fx, fy) = (span(&front_pts.iter().map(|p| p.0).collect::<Vec<_>>()), span(&front_pts.iter().map(|p| p.1).collect::<Vec<_>>()));
        let (cx, cy) = (span(&feasible.iter().map(|p| p.0).collect::<Vec<_>>()), span(&feasible.iter().map(|p| p.1).collect::<Vec<_>>()));
        let x_hi = pct(feasible.iter().map(|p| p.0).collect(), 0.9).max(fx.1 + (fx.1 - fx.0).max(0.05 * fx.1.abs())).min(cx.1);
        let y_hi = pct(feasible.iter().map(|p| p.1).collect(), 0.9).max(fy.1 + (fy.1 - fy.0).max(0.05 * fy.1.abs())).min(cy.1);
        let hidden = feasible.iter().filter(|p| p.0 > x_hi || p.1 > y_hi).count();
        let pad = |lo: f64, hi: f64| {
            let d = (hi - lo).max(1e-9 * hi.abs().max(1.0));
            (lo - 0.05 * d, hi + 0.05 * d)
        };
        let title = format!("Pareto front, worst case over {} plants", spec.samples.len());
        let x_label = if hidden > 0 { format!("worst settling time (s); {hidden} feasible candidates beyond the view") } else { "worst settling time (s)".to_string() };
        let mut chart = LineChart::new(&title, &x_label, "worst ∫ τ² dt (N² m² s)")
            .with_series(Series::dots("feasible candidates", feasible.clone(), color::GRAY))
            .with_series(Series::line("Pareto front", front_pts.clone(), color::RED))
            .with_series(Series { label: None, ..Series::dots("", front_pts, color::RED) });
        chart.x_range = Some(pad(cx.0.min(fx.0), x_hi));
        chart.y_range = Some(pad(cy.0.min(fy.0), y_hi));
        Figure::single(Panel::Line(chart)).save(&dir, "pareto")?;
        names.push("pareto".to_string());
    }
    if let (Some((ia, ib)), false) = (spec.map, map_rows.is_empty()) {
        let m = spec.map_cells;
        let xs: Vec<f64> = (0..m).map(|i| map_rows[i * m].0).collect();
        let ys: Vec<f64> = (0..m).map(|j| map_rows[j].1).collect();
        let scale = |g: &GainAxis| if g.log { Scale::Log } else { Scale::Linear };
        let (sx, sy) = (scale(&spec.gains[ia]), scale(&spec.gains[ib]));
        // z[iy][ix]: map row c = ix * m + iy.
        let z: Vec<Vec<Option<f64>>> = (0..m).map(|iy| (0..m).map(|ix| Some(map_rows[ix * m + iy].2)).collect()).collect();
        let inside: Vec<Vec<bool>> = (0..m).map(|iy| (0..m).map(|ix| map_rows[ix * m + iy].3).collect()).collect();
        let nf = map_rows.iter().filter(|r| r.3).count();
        let hi = map_rows.iter().map(|r| r.2).fold(0.0f64, f64::max);
        let lo = map_rows.iter().map(|r| r.2).fold(f64::INFINITY, f64::min);
        let map = HeatMap {
            title: format!("Robust feasibility of `{}` over {} × {}", spec.name, labels::symbol(&spec.gains[ia].key), labels::symbol(&spec.gains[ib].key)),
            x_label: labels::parameter(&spec.gains[ia].key),
            y_label: labels::parameter(&spec.gains[ib].key),
            z_label: if hi > 2.0 { "worst max |e|/ρ over the set (≥ 2 at the top colour)".into() } else { "worst max |e|/ρ over the set".into() },
            x_edges: edges_from_centers(&xs, sx),
            y_edges: edges_from_centers(&ys, sy),
            x_scale: sx,
            y_scale: sy,
            z,
            color_map: ColorMap::Viridis,
            // Linear over the cells' own range up to 2 (twice the envelope): the feasible cells
            // (all below 1) keep distinct colours; cells beyond 2 are drawn at the top colour.
            z_scale: Scale::Linear,
            z_range: Some((lo.min(1.0), hi.min(2.0).max(lo.min(1.0) + 1e-3))),
            outline: Some(inside),
            outline_label: Some(format!("outlined: robustly feasible (every plant inside the envelope, constraints met): {nf} of {} cells; other gains at the best candidate's", m * m)),
            annotate: m * m <= 160,
            x_ticks: Some(xs),
            y_ticks: Some(ys),
        };
        let mut fig = Figure::single(Panel::Heat(map));
        fig.panel_size = crate::plot::panel_size_or((980, 640));
        fig.save(&dir, "feasible_region")?;
        names.push("feasible_region".to_string());
    }
    Ok(names)
}

/// A value as TOML (numbers keep their point; shared with `falsify`'s worst.toml).
pub(crate) fn toml_value(v: &Value) -> String {
    match v {
        Value::Number(x) => format!("{x:?}"),
        other => other.describe(),
    }
}
