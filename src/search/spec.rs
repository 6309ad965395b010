//! The search file: its model (`SearchSpec`, the gain box, constraints, objective) and its parsing,
//! with the instances a spec builds for given gains and samples.

use crate::error::{Error, Result};
use crate::metrics::METRICS;
use crate::params::{Instance, Numerics};
use crate::sweep::keys::{self, Value};
use crate::sweep::sample::{draw, Distribution, Method};
use crate::sweep::spec::{
    build_instance, distribution, number, parse_base, parse_numerics, Ctx, SweepError,
};
use std::path::{Path, PathBuf};

/// Most instances one search generation may run: a generation is one batch, held in memory
/// (several KiB an instance with its kernel tables: tens of GiB at this limit, so the memory a
/// generation needs is checked too, by [`super::refuse_beyond_limits`], before it runs).
pub const MAX_GENERATION_INSTANCES: usize = 10_000_000;

/// One searched gain: its key and box.
#[derive(Debug, Clone)]
pub struct GainAxis {
    /// The searched key (`law.k1`, `envelope.beta`, ...).
    pub key: String,
    /// Lower end of the box, in the key's unit.
    pub min: f64,
    /// Upper end of the box (> `min`).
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
    /// Tip peak max |w(l)| <= this, m.
    pub tip_max_m: Option<f64>,
}

/// One limit of `[constraints]`: the worst-case metric it bounds (a `WorstCase::get` key), its
/// label and unit, the limit.
pub struct Limit {
    /// The worst-case metric bounded.
    pub metric: &'static str,
    /// How search.md names it.
    pub label: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// The largest value allowed, in `unit`.
    pub limit: f64,
}

impl Constraints {
    /// The limits set, in a fixed order (tip, torque, force, settling).
    pub fn limits(&self) -> Vec<Limit> {
        [
            (TIP_PEAK, "max |w(l)|", "m", self.tip_max_m),
            ("tau_max_nm", "max |τ|", "N m", self.tau_max_nm),
            ("f_max_n", "max |f|", "N", self.f_max_n),
            ("settling_time_s", "settling time", "s", self.settle_by_s),
        ]
        .into_iter()
        .filter_map(|(metric, label, unit, l)| {
            Some(Limit {
                metric,
                label,
                unit,
                limit: l?,
            })
        })
        .collect()
    }
}

/// The largest weight of `[objective]`: weight x metric must stay finite (1e308 x 40 s is inf in
/// `candidates.csv`), with room for the largest plausible metrics and a sum of several.
pub const MAX_OBJECTIVE_WEIGHT: f64 = 1e12;

/// Fresh samples of the truth-tier verification when `[uncertainty] verify_samples` is not given.
/// With all n inside the envelope, the share of the set that leaves it is below 1 - 0.05^(1/n) at
/// 95 % confidence: 60 bound it by 4.9 % (about 3/n), at about 0.55 s of truth tier per 200 s
/// instance, over the cores.
pub const DEFAULT_VERIFY_SAMPLES: usize = 60;

/// Worst-case metric names an objective may weight: the metrics marked `objective` in the metric
/// registry ([`crate::metrics::METRICS`], in column order), then the search's own `tip_peak_m`
/// (max |w(l)|).
pub const OBJECTIVE_METRICS: [&str; OBJECTIVE_COUNT + 1] = {
    let mut out = [TIP_PEAK; OBJECTIVE_COUNT + 1];
    let (mut i, mut n) = (0, 0);
    while i < METRICS.len() {
        if METRICS[i].objective {
            out[n] = METRICS[i].key;
            n += 1;
        }
        i += 1;
    }
    out
};

/// The worst case of max |w(l)| = max(|tip_max_m|, |tip_min_m|) over the set, m: an objective that
/// is no column of `metrics.csv`.
pub const TIP_PEAK: &str = "tip_peak_m";

const OBJECTIVE_COUNT: usize = {
    let (mut i, mut n) = (0, 0);
    while i < METRICS.len() {
        n += METRICS[i].objective as usize;
        i += 1;
    }
    n
};

/// A parsed search specification (`sweeps/README.md`, "Search files").
#[derive(Debug, Clone)]
pub struct SearchSpec {
    /// The search file's path.
    pub path: PathBuf,
    /// The file's text (copied to `search.toml` beside the results).
    pub text: String,
    /// Label (`[search] name`; default the file stem).
    pub name: String,
    /// `[search] seed` (default 1): seeds the candidate draws and the instances' noise.
    pub seed: u64,
    /// Cross-entropy generations (`[search] generations`, 1..=100; default 6).
    pub generations: usize,
    /// Candidates per generation (`[search] population`; default 48).
    pub population: usize,
    /// Share of the ranked candidates the next generation is fitted to (default 0.2).
    pub elite_fraction: f64,
    /// The two gains of the feasible-region map, and its cells per side.
    pub map: Option<(usize, usize)>,
    /// Cells per side of the feasible-region map (`[search] map_cells`; default 12).
    pub map_cells: usize,
    /// The searched gains and their boxes (`[gains]`).
    pub gains: Vec<GainAxis>,
    /// Fixed values (`[base]`), as in sweep files.
    pub base: Vec<(String, Value)>,
    /// Uncertain parameters and their distributions.
    pub uncertain: Vec<(String, Distribution)>,
    /// The samples the search runs on: Monte Carlo draws, then corners.
    pub samples: Vec<Vec<f64>>,
    /// How many of `samples` are Monte Carlo draws (the first ones).
    pub monte_carlo: usize,
    /// How many of `samples` are corners of the set (the last ones; 0 without `corners = true`).
    pub corners: usize,
    /// Seed of the Monte Carlo draws (`[uncertainty] seed`; default the search seed + 1).
    pub uncertainty_seed: u64,
    /// Fresh samples of the set for the truth-tier verification (default
    /// [`DEFAULT_VERIFY_SAMPLES`]), every uncertain key drawn (delay and noise ranges included).
    pub verify_samples: usize,
    /// Limits every sample must satisfy (`[constraints]`).
    pub constraints: Constraints,
    /// (worst-case metric, weight): objective = sum of weight x metric.
    pub objective: Vec<(String, f64)>,
    /// Numerics of every run (`[numerics]`), as in sweep files.
    pub numerics: Numerics,
    /// Counterexample-guided mode (`[search] defend`): elite candidates falsified per generation
    /// (0: off). Their witnesses join the sample set of the following generations.
    pub defend: usize,
    /// Instance-runs of each of those falsifications (`[search] defend_budget`, default 120); the
    /// chosen gains are falsified with 4x this at the end, in both modes.
    pub defend_budget: usize,
}

const SECTIONS: [&str; 7] = [
    "search",
    "gains",
    "base",
    "uncertainty",
    "constraints",
    "objective",
    "numerics",
];

/// Reads a search file.
pub fn load_search(path: &Path) -> Result<SearchSpec, SweepError> {
    load_search_with(path, &SearchOverrides::default())
}

/// Command-line overrides of a search file's budget (`search --generations/--population/--samples`):
/// they replace `[search] generations`, `[search] population` and `[uncertainty] samples`.
#[derive(Debug, Clone, Copy, Default)]
pub struct SearchOverrides {
    /// Replaces `[search] generations`.
    pub generations: Option<usize>,
    /// Replaces `[search] population`.
    pub population: Option<usize>,
    /// Monte Carlo samples of the uncertainty set (corners come on top when `corners = true`).
    pub samples: Option<usize>,
    /// `[search] defend`: elite candidates falsified per generation (counterexample-guided mode).
    pub defend: Option<usize>,
}

/// [`load_search`] with the budget overridden.
pub fn load_search_with(path: &Path, over: &SearchOverrides) -> Result<SearchSpec, SweepError> {
    let file = path.display().to_string();
    let text = crate::input::read_regular_to_string(path).map_err(|e| SweepError {
        file: file.clone(),
        line: None,
        key: None,
        msg: format!("cannot read: {e}"),
    })?;
    let cx = Ctx {
        file: file.clone(),
        text: &text,
    };
    let mut doc = parse_doc(&file, &text)?;
    apply_overrides(&mut doc, over);
    check_sections(&cx, &doc)?;
    let table = |name: &str| section_table(&cx, &doc, name);

    let search = parse_search_section(&cx, &table("search")?, path)?;
    let gains = parse_gains(&cx, &table("gains")?)?;
    let map = resolve_map(&cx, &gains, search.map_keys)?;
    let base = parse_base(&cx, &table("base")?)?;
    for g in &gains {
        if base.iter().any(|(k, _)| *k == g.key) {
            return Err(cx.err(
                "base",
                Some(&g.key),
                "is searched in [gains]; remove it here",
            ));
        }
    }
    let u = parse_uncertainty(&cx, &table("uncertainty")?, search.seed, &base, &gains)?;
    let (samples, n_corners) = uncertainty_samples(&cx, &u)?;
    check_generation_size(&cx, search.population, search.map_cells, samples.len())?;
    let constraints = parse_constraints(&cx, &table("constraints")?)?;
    let objective = parse_objective(&cx, &table("objective")?)?;
    let numerics = parse_numerics(&cx, &table("numerics")?)?;
    let spec = SearchSpec {
        path: path.to_path_buf(),
        text: text.clone(),
        name: search.name,
        seed: search.seed,
        generations: search.generations,
        population: search.population,
        elite_fraction: search.elite_fraction,
        map,
        map_cells: search.map_cells,
        gains,
        base,
        uncertain: u.uncertain,
        monte_carlo: samples.len() - n_corners,
        corners: n_corners,
        samples,
        uncertainty_seed: u.seed,
        verify_samples: u.verify.unwrap_or(DEFAULT_VERIFY_SAMPLES),
        constraints,
        objective,
        numerics,
        defend: search.defend,
        defend_budget: search.defend_budget,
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

/// Parses the file's text as a TOML table, the error at the offending line.
fn parse_doc(file: &str, text: &str) -> Result<toml::Table, SweepError> {
    text.parse().map_err(|e: toml::de::Error| {
        let line = e.span().map(|s| crate::sweep::spec::line_of(text, s.start));
        SweepError {
            file: file.to_string(),
            line,
            key: None,
            msg: format!("not valid TOML: {}", e.message()),
        }
    })
}

/// Writes the command-line overrides into the document, creating their sections as needed.
fn apply_overrides(doc: &mut toml::Table, over: &SearchOverrides) {
    for (section, key, value) in [
        ("search", "generations", over.generations),
        ("search", "population", over.population),
        ("uncertainty", "samples", over.samples),
        ("search", "defend", over.defend),
    ] {
        if let Some(v) = value {
            let t = doc
                .entry(section)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(t) = t.as_table_mut() {
                t.insert(key.into(), toml::Value::Integer(v as i64));
            }
        }
    }
}

/// Refuses a section that is none of [`SECTIONS`].
fn check_sections(cx: &Ctx, doc: &toml::Table) -> Result<(), SweepError> {
    for k in doc.keys() {
        if !SECTIONS.contains(&k.as_str()) {
            return Err(cx.err(
                "",
                Some(k),
                format!(
                    "unknown section; expected one of [{}]",
                    SECTIONS.join("], [")
                ),
            ));
        }
    }
    Ok(())
}

/// Section `name` of the document (empty when absent); an error when it is not a table.
fn section_table(cx: &Ctx, doc: &toml::Table, name: &str) -> Result<toml::Table, SweepError> {
    match doc.get(name) {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t.clone()),
        Some(_) => Err(cx.err("", Some(name), format!("expected a table [{name}]"))),
    }
}

/// Key `k` of `[section]` as an integer in `lo..=hi`.
fn int_in(
    cx: &Ctx,
    section: &str,
    k: &str,
    v: &toml::Value,
    (lo, hi): (i64, i64),
) -> Result<i64, SweepError> {
    match v {
        toml::Value::Integer(i) if *i >= lo && *i <= hi => Ok(*i),
        _ => Err(cx.err(
            section,
            Some(k),
            format!("expected an integer in {lo}..={hi}"),
        )),
    }
}

/// The `[search]` section's settings, defaults filled in.
struct SearchSection {
    /// `name` (default the file stem).
    name: String,
    /// `seed`.
    seed: u64,
    /// `generations`.
    generations: usize,
    /// `population`.
    population: usize,
    /// `elite_fraction`.
    elite_fraction: f64,
    /// `map`: the two gain keys, not yet resolved against `[gains]`.
    map_keys: Option<(String, String)>,
    /// `map_cells`.
    map_cells: usize,
    /// `defend`.
    defend: usize,
    /// `defend_budget`.
    defend_budget: usize,
}

/// Parses `[search]` (its defaults: the file stem of `path`, seed 1, 6 generations of 48, elite
/// 0.2, 12 map cells, no defence with budget 120).
fn parse_search_section(
    cx: &Ctx,
    t: &toml::Table,
    path: &Path,
) -> Result<SearchSection, SweepError> {
    let int = |k: &str, v: &toml::Value, lo: i64, hi: i64| int_in(cx, "search", k, v, (lo, hi));
    let mut s = SearchSection {
        name: crate::sweep::spec::printable_stem(path),
        seed: 1,
        generations: 6,
        population: 48,
        elite_fraction: 0.2,
        map_keys: None,
        map_cells: 12,
        defend: 0,
        defend_budget: 120,
    };
    for (k, v) in t {
        match k.as_str() {
            "name" => s.name = cx.name("search", v)?,
            "seed" => s.seed = int(k, v, 0, i64::MAX)? as u64,
            "generations" => s.generations = int(k, v, 1, 100)? as usize,
            "population" => s.population = int(k, v, 4, 100_000)? as usize,
            "elite_fraction" => {
                s.elite_fraction = number(v).filter(|x| *x > 0.0 && *x < 1.0).ok_or_else(|| cx.err("search", Some(k), "expected a number in (0, 1)"))?
            }
            "map" => {
                let a = v.as_array().filter(|a| a.len() == 2 && a.iter().all(|x| x.is_str()));
                let a = a.ok_or_else(|| cx.err("search", Some(k), "expected two gain keys, e.g. [\"law.k1\", \"law.k3\"]"))?;
                s.map_keys = Some((a[0].as_str().unwrap().to_string(), a[1].as_str().unwrap().to_string()));
            }
            "map_cells" => s.map_cells = int(k, v, 2, 200)? as usize,
            "defend" => s.defend = int(k, v, 0, 100)? as usize,
            "defend_budget" => s.defend_budget = int(k, v, 8, 1_000_000)? as usize,
            _ => return Err(cx.err("search", Some(k), "unknown key; expected name, seed, generations, population, elite_fraction, map, map_cells, defend or defend_budget")),
        }
    }
    Ok(s)
}

/// Parses `[gains]`: each key a law's gain or the envelope's, with its box; at least one.
fn parse_gains(cx: &Ctx, t: &toml::Table) -> Result<Vec<GainAxis>, SweepError> {
    let mut gains = Vec::new();
    for (k, v) in t {
        // Every law's gains (the registry's rows tagged with their law), and the envelope's.
        let allowed: Vec<&str> = crate::sweep::registry::gain_keys()
            .chain(["envelope.beta", "envelope.rho_inf"])
            .collect();
        if !allowed.contains(&k.as_str()) {
            return Err(cx.err(
                "gains",
                Some(k),
                format!("expected one of {}", allowed.join(", ")),
            ));
        }
        let bad = || {
            cx.err(
                "gains",
                Some(k),
                "expected [min, max] or { range = [min, max], log = true } with min < max",
            )
        };
        let (range, log) = match v {
            toml::Value::Array(_) => (v.clone(), false),
            toml::Value::Table(t) => gain_range_table(t).ok_or_else(bad)?,
            _ => return Err(bad()),
        };
        let r: Vec<f64> = range
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .filter_map(number)
            .collect();
        if r.len() != 2
            || !(r[0] < r[1])
            || (log && r[0] <= 0.0)
            || r.iter().any(|x| !x.is_finite() || *x < 0.0)
        {
            return Err(bad());
        }
        gains.push(GainAxis {
            key: k.clone(),
            min: r[0],
            max: r[1],
            log,
        });
    }
    if gains.is_empty() {
        return Err(cx.err(
            "gains",
            None,
            "no gain to search: add e.g. [gains] \"law.k1\" = [5.0, 60.0]",
        ));
    }
    Ok(gains)
}

/// The feasible-region map's two gains, as indices into `gains`: `[search] map`'s, else the
/// first two when there are two or more.
fn resolve_map(
    cx: &Ctx,
    gains: &[GainAxis],
    map_keys: Option<(String, String)>,
) -> Result<Option<(usize, usize)>, SweepError> {
    Ok(match map_keys {
        Some((a, b)) => {
            let ia = gains.iter().position(|g| g.key == a).ok_or_else(|| {
                cx.err(
                    "search",
                    Some("map"),
                    format!("`{a}` is not a searched gain"),
                )
            })?;
            let ib = gains.iter().position(|g| g.key == b).ok_or_else(|| {
                cx.err(
                    "search",
                    Some("map"),
                    format!("`{b}` is not a searched gain"),
                )
            })?;
            if ia == ib {
                return Err(cx.err("search", Some("map"), "needs two different gains"));
            }
            Some((ia, ib))
        }
        None if gains.len() >= 2 => Some((0, 1)),
        None => None,
    })
}

/// The `[uncertainty]` section: the uncertain keys and how the set is drawn.
struct UncertaintySection {
    /// Uncertain keys and their distributions, in file order.
    uncertain: Vec<(String, Distribution)>,
    /// `samples`: Monte Carlo draws (default 16).
    monte_carlo: usize,
    /// `corners`: add the set's corner plants.
    corners: bool,
    /// `seed` of the draws (default the search seed + 1).
    seed: u64,
    /// `verify_samples`, when given.
    verify: Option<usize>,
}

/// Parses `[uncertainty]`; an uncertain key may not be set in `base` or searched in `gains`.
fn parse_uncertainty(
    cx: &Ctx,
    t: &toml::Table,
    search_seed: u64,
    base: &[(String, Value)],
    gains: &[GainAxis],
) -> Result<UncertaintySection, SweepError> {
    let int =
        |k: &str, v: &toml::Value, lo: i64, hi: i64| int_in(cx, "uncertainty", k, v, (lo, hi));
    let mut u = UncertaintySection {
        uncertain: Vec::new(),
        monte_carlo: 16,
        corners: false,
        seed: search_seed.wrapping_add(1),
        verify: None,
    };
    for (k, v) in t {
        match k.as_str() {
            "samples" => u.monte_carlo = int(k, v, 0, 1_000_000)? as usize,
            "corners" => {
                u.corners = v
                    .as_bool()
                    .ok_or_else(|| cx.err("uncertainty", Some(k), "expected true or false"))?
            }
            "seed" => u.seed = int(k, v, 0, i64::MAX)? as u64,
            "verify_samples" => u.verify = Some(int(k, v, 1, 100_000)? as usize),
            _ => {
                if !keys::NUMERIC_KEYS.contains(&k.as_str()) || k.starts_with("law.") {
                    return Err(cx.err("uncertainty", Some(k), "expected samples, corners, seed, verify_samples, or a plant/envelope/UND key with a distribution"));
                }
                if base.iter().any(|(b, _)| b == k) || gains.iter().any(|g| g.key == *k) {
                    return Err(cx.err("uncertainty", Some(k), "already set in [base] or [gains]"));
                }
                u.uncertain
                    .push((k.clone(), distribution(cx, "uncertainty", k, v)?));
            }
        }
    }
    Ok(u)
}

/// The samples the search runs on: the Monte Carlo draws, then the corners (with their count);
/// the nominal plant alone when nothing is uncertain. An error when the set is empty.
fn uncertainty_samples(
    cx: &Ctx,
    u: &UncertaintySection,
) -> Result<(Vec<Vec<f64>>, usize), SweepError> {
    let uncertain = &u.uncertain;
    let mut samples = if uncertain.is_empty() {
        vec![vec![]]
    } else {
        draw(
            &uncertain.iter().map(|(_, d)| d.clone()).collect::<Vec<_>>(),
            u.monte_carlo,
            Method::MonteCarlo,
            u.seed,
        )
    };
    let mut n_corners = 0;
    if u.corners && !uncertain.is_empty() {
        if uncertain.len() > 10 {
            return Err(cx.err(
                "uncertainty",
                Some("corners"),
                "more than 10 uncertain parameters: 2^d corners would be too many",
            ));
        }
        let ends: Vec<(f64, f64)> = uncertain.iter().map(|(_, d)| corner_ends(d)).collect();
        for mask in 0..(1usize << ends.len()) {
            samples.push(
                ends.iter()
                    .enumerate()
                    .map(|(i, (lo, hi))| if mask >> i & 1 == 1 { *hi } else { *lo })
                    .collect(),
            );
        }
        n_corners = 1 << ends.len();
    }
    if samples.is_empty() {
        return Err(cx.err(
            "uncertainty",
            Some("samples"),
            "the set is empty: give samples > 0 or corners = true",
        ));
    }
    Ok((samples, n_corners))
}

/// Refuses a generation (one batch of population x samples instances) beyond
/// [`MAX_GENERATION_INSTANCES`], before anything runs.
fn check_generation_size(
    cx: &Ctx,
    population: usize,
    map_cells: usize,
    samples: usize,
) -> Result<(), SweepError> {
    let per_batch = population
        .max(map_cells * map_cells)
        .saturating_mul(samples);
    if per_batch > MAX_GENERATION_INSTANCES {
        return Err(cx.err(
            "search",
            Some("population"),
            format!("one generation would run {} x {} = {per_batch} instances at once; at most {} (lower [search] population or map_cells, or [uncertainty] samples)", population.max(map_cells * map_cells), samples, MAX_GENERATION_INSTANCES),
        ));
    }
    Ok(())
}

/// Parses `[constraints]`: each limit a number > 0.
fn parse_constraints(cx: &Ctx, t: &toml::Table) -> Result<Constraints, SweepError> {
    let mut constraints = Constraints::default();
    for (k, v) in t {
        let x = number(v)
            .filter(|x| *x > 0.0)
            .ok_or_else(|| cx.err("constraints", Some(k), "expected a number > 0"))?;
        match k.as_str() {
            "tau_max_nm" => constraints.tau_max_nm = Some(x),
            "f_max_n" => constraints.f_max_n = Some(x),
            "settle_by_s" | "settling_time_s" => constraints.settle_by_s = Some(x),
            "tip_max_m" => constraints.tip_max_m = Some(x),
            _ => return Err(cx.err("constraints", Some(k), "expected tip_max_m, tau_max_nm, f_max_n or settle_by_s (also settling_time_s; staying inside the envelope is always required)")),
        }
    }
    Ok(constraints)
}

/// Parses `[objective]`: a weight per [`OBJECTIVE_METRICS`] name; settling time alone when empty.
fn parse_objective(cx: &Ctx, t: &toml::Table) -> Result<Vec<(String, f64)>, SweepError> {
    let mut objective = Vec::new();
    for (k, v) in t {
        if !OBJECTIVE_METRICS.contains(&k.as_str()) {
            return Err(cx.err(
                "objective",
                Some(k),
                format!(
                    "expected a weight for one of {}",
                    OBJECTIVE_METRICS.join(", ")
                ),
            ));
        }
        let w = number(v)
            .filter(|x| (0.0..=MAX_OBJECTIVE_WEIGHT).contains(x))
            .ok_or_else(|| {
                let msg = format!("expected a weight in [0, {MAX_OBJECTIVE_WEIGHT:e}]");
                cx.err("objective", Some(k), msg)
            })?;
        objective.push((k.clone(), w));
    }
    if objective.is_empty() {
        objective.push(("settling_time_s".into(), 1.0));
    }
    Ok(objective)
}

/// Corners of a distribution's support for the corner plants: the bounds of bounded ones, mean
/// +- 2 std of a normal.
pub(super) fn corner_ends(d: &Distribution) -> (f64, f64) {
    match *d {
        Distribution::Uniform { min, max }
        | Distribution::LogUniform { min, max }
        | Distribution::TruncatedNormal { min, max, .. } => (min, max),
        Distribution::Normal { mean, std } => (mean - 2.0 * std, mean + 2.0 * std),
    }
}

pub(super) fn dist_toml(d: &Distribution) -> String {
    d.to_toml().to_string()
}

impl SearchSpec {
    fn instance(
        &self,
        cx: &Ctx,
        gains: &[f64],
        sample: &[f64],
        id: usize,
    ) -> Result<Instance, SweepError> {
        let mut assign: Vec<(&str, &str, Value)> = self
            .base
            .iter()
            .map(|(k, v)| ("base", k.as_str(), v.clone()))
            .collect();
        for ((k, _), x) in self.uncertain.iter().zip(sample) {
            assign.push(("uncertainty", k, Value::Number(*x)));
        }
        for (g, x) in self.gains.iter().zip(gains) {
            assign.push(("gains", &g.key, Value::Number(*x)));
        }
        build_instance(cx, &assign, id, self.seed)
    }

    pub(super) fn instances_for(
        &self,
        gains: &[f64],
        samples: &[Vec<f64>],
    ) -> Result<Vec<Instance>> {
        let cx = Ctx {
            file: self.path.display().to_string(),
            text: &self.text,
        };
        samples
            .iter()
            .enumerate()
            .map(|(s, x)| self.instance(&cx, gains, x, s).map_err(Error::from))
            .collect()
    }
}

/// `{ range = [min, max], log = true|false }`: the range and the flag; None for any other key or a
/// `log` that is not true or false (`log = "yes"` is not taken for false).
fn gain_range_table(t: &toml::Table) -> Option<(toml::Value, bool)> {
    if t.keys().any(|k| k != "range" && k != "log") {
        return None;
    }
    let log = match t.get("log") {
        None => false,
        Some(l) => l.as_bool()?,
    };
    Some((t.get("range")?.clone(), log))
}
