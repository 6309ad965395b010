//! Sweep files: parsing, checking, and expansion into the instance table. The format is documented
//! key by key in `sweeps/README.md`.
//!
//! Errors name the file, the line and the key, and say what was expected.

use super::keys::{self, is_known, Value};
use super::sample::{draw, linspace, logspace, Distribution, Method};
use crate::params::{Instance, Numerics};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A sweep file that cannot be used.
#[derive(Debug, Clone, Error)]
#[error("{file}{}: {}{msg}", line.map(|l| format!(":{l}")).unwrap_or_default(), key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
pub struct SweepError {
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// The offending key (`section.key`), when there is one.
    pub key: Option<String>,
    pub msg: String,
}

/// How the axes of `[axes]` combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    Product,
    Zip,
}

/// A parsed, checked sweep file.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    pub path: PathBuf,
    /// The file's text (copied beside the results).
    pub text: String,
    pub name: String,
    pub seed: u64,
    /// Instances per result batch (the unit of `--resume`).
    pub batch_size: usize,
    /// Instance ids whose trajectories are written.
    pub trajectories: Vec<usize>,
    pub numerics: Numerics,
    /// The expanded instance table, id = position.
    pub instances: Vec<Instance>,
    /// The paper presets the file sets (`case`, `und`, in that order; empty when it sets neither):
    /// they become columns of `metrics.csv` beside `law`.
    pub preset_columns: Vec<&'static str>,
    /// Per instance (when `preset_columns` is not empty): the preset it was built from, the values
    /// of `preset_columns` as written to `metrics.csv`.
    pub presets: Vec<Preset>,
    /// FNV-1a of the `[instances]` CSV file's bytes, when the sweep reads one.
    pub csv_hash: Option<u64>,
}

/// The paper preset an instance was built from (DESIGN.md: the gain cases and UND).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Preset {
    /// Gain case, 1 or 2.
    pub case: u8,
    /// Whether the paper's UND (plant, noise, delay) was applied.
    pub und: bool,
}

impl SweepSpec {
    /// The values of [`SweepSpec::preset_columns`] for instance `id`.
    pub fn preset_fields(&self, id: usize) -> Vec<String> {
        self.preset_columns
            .iter()
            .map(|c| match *c {
                "case" => self.presets[id].case.to_string(),
                _ => self.presets[id].und.to_string(),
            })
            .collect()
    }
}

/// The preset of one assignment (the last `case` and `und` assigned; defaults 1 and false).
fn preset_of(assign: &[(&str, &str, Value)]) -> Preset {
    let last = |key: &str| assign.iter().rev().find(|(_, k, _)| *k == key).map(|(_, _, v)| v.clone());
    let case = match last("case") {
        Some(Value::Integer(c)) => c as u8,
        _ => 1,
    };
    let und = matches!(last("und"), Some(Value::Bool(true)));
    Preset { case, und }
}

/// Most instances one sweep file may expand to: the instance table is held in memory (about 200
/// bytes an instance, 2 GB at this limit); shard or split larger studies.
pub const MAX_INSTANCES: usize = 10_000_000;

/// Instances the axes give (product or zip), `None` when the count overflows.
fn axes_total(axes: &[(String, Vec<Value>)], combine: Combine) -> Option<usize> {
    match combine {
        Combine::Product => axes.iter().try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len())),
        Combine::Zip => Some(axes.first().map(|(_, v)| v.len()).unwrap_or(1)),
    }
}

fn too_many(n: Option<usize>, what: &str) -> String {
    match n {
        Some(n) => format!("{what} make {n} instances; at most {MAX_INSTANCES} per sweep file (the instance table is held in memory, about 200 bytes each): shard or split the study"),
        None => format!("{what} make more instances than can be counted; at most {MAX_INSTANCES} per sweep file"),
    }
}

/// A file being read: its name and text, for located errors.
pub(crate) struct Ctx<'a> {
    pub(crate) file: String,
    pub(crate) text: &'a str,
}

impl Ctx<'_> {
    /// An error at `key` of `[section]` (its line found in the text), or at the section.
    pub(crate) fn err(&self, section: &str, key: Option<&str>, msg: impl Into<String>) -> SweepError {
        let line = key.and_then(|k| locate(self.text, section, k)).or_else(|| locate_section(self.text, section));
        SweepError {
            file: self.file.clone(),
            line,
            key: key.map(|k| if section.is_empty() { k.to_string() } else { format!("{section}.{k}") }),
            msg: msg.into(),
        }
    }
}

/// The 1-based line that assigns `key` inside `[section]` (or anywhere, if `section` is empty).
/// The 1-based line of byte offset `at` in `text` (an offset at the start of a line is on that
/// line, not the one before).
pub fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

pub fn locate(text: &str, section: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            current = line.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            continue;
        }
        if !section.is_empty() && current != section {
            continue;
        }
        for form in [key.to_string(), format!("\"{key}\""), format!("'{key}'")] {
            if let Some(rest) = line.strip_prefix(&form) {
                // `key = ...`, or `key.sub = ...` (a dotted key written without quotes).
                let rest = rest.trim_start();
                if rest.starts_with('=') || (rest.starts_with('.') && rest.contains('=')) {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

fn locate_section(text: &str, section: &str) -> Option<usize> {
    if section.is_empty() {
        return None;
    }
    text.lines().position(|l| l.trim().trim_matches(|c| c == '[' || c == ']').trim() == section && l.trim().starts_with('[')).map(|i| i + 1)
}

pub(crate) fn to_value(v: &toml::Value) -> Option<Value> {
    Some(match v {
        toml::Value::Float(x) => Value::Number(*x),
        toml::Value::Integer(i) => Value::Integer(*i),
        toml::Value::String(s) => Value::Text(s.clone()),
        toml::Value::Boolean(b) => Value::Bool(*b),
        _ => return None,
    })
}

pub(crate) fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

const TOP_LEVEL: [&str; 6] = ["sweep", "base", "numerics", "axes", "random", "instances"];

/// Reads and expands a sweep file.
pub fn load(path: &Path) -> Result<SweepSpec, SweepError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| SweepError { file: file.clone(), line: None, key: None, msg: format!("cannot read: {e}") })?;
    parse(&text, path)
}

/// Parses and expands sweep text read from `path` (used to name it in errors and to resolve
/// relative paths).
pub fn parse(text: &str, path: &Path) -> Result<SweepSpec, SweepError> {
    let cx = Ctx { file: path.display().to_string(), text };
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e.span().map(|s| crate::sweep::spec::line_of(&text, s.start));
        SweepError { file: cx.file.clone(), line, key: None, msg: format!("not valid TOML: {}", e.message()) }
    })?;
    for k in doc.keys() {
        if !TOP_LEVEL.contains(&k.as_str()) {
            return Err(cx.err("", Some(k), format!("unknown section; expected one of [{}]", TOP_LEVEL.join("], ["))));
        }
    }
    let table = |name: &str| -> Result<toml::Table, SweepError> {
        match doc.get(name) {
            None => Ok(toml::Table::new()),
            Some(toml::Value::Table(t)) => Ok(t.clone()),
            Some(_) => Err(cx.err("", Some(name), "expected a table, e.g. [".to_string() + name + "]")),
        }
    };

    // [sweep]
    let sweep = table("sweep")?;
    let mut name = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let mut seed = 1u64;
    let mut combine = Combine::Product;
    let mut batch_size = 4096usize;
    let mut traj_spec: Option<toml::Value> = None;
    for (k, v) in &sweep {
        match (k.as_str(), v) {
            ("name", toml::Value::String(s)) => name = s.clone(),
            // The sweep seed is also every instance's default noise seed (a u32): no silent truncation.
            ("seed", toml::Value::Integer(i)) if (0..=u32::MAX as i64).contains(i) => seed = *i as u64,
            ("combine", toml::Value::String(s)) if s == "product" => combine = Combine::Product,
            ("combine", toml::Value::String(s)) if s == "zip" => combine = Combine::Zip,
            ("batch_size", toml::Value::Integer(i)) if *i >= 1 && *i <= 1 << 24 => batch_size = *i as usize,
            ("trajectories", v) => traj_spec = Some(v.clone()),
            ("name", _) => return Err(cx.err("sweep", Some(k), "expected a string")),
            ("seed", _) => return Err(cx.err("sweep", Some(k), "expected an integer in 0..=4294967295 (it is also the default noise seed, a 32-bit number)")),
            ("combine", _) => return Err(cx.err("sweep", Some(k), "expected \"product\" or \"zip\"")),
            ("batch_size", _) => return Err(cx.err("sweep", Some(k), "expected an integer in 1..=16777216")),
            _ => return Err(cx.err("sweep", Some(k), "unknown key; expected name, seed, combine, batch_size or trajectories")),
        }
    }

    // [numerics]
    let numerics = parse_numerics(&cx, &table("numerics")?)?;

    // [base]: fixed values.
    let base = parse_base(&cx, &table("base")?)?;

    // [axes]: lists of values.
    let mut seen: Vec<(String, &'static str)> = base.iter().map(|(k, _)| (k.clone(), "base")).collect();
    let mut axes: Vec<(String, Vec<Value>)> = Vec::new();
    for (k, v) in &table("axes")? {
        if !is_known(k) || unquoted(k, v).is_some() {
            return Err(cx.err("axes", Some(k), unquoted_or_unknown(k, v)));
        }
        if let Some((_, s)) = seen.iter().find(|(s, _)| s == k) {
            return Err(cx.err("axes", Some(k), format!("already set in [{s}]; a key may be given in one place only")));
        }
        seen.push((k.clone(), "axes"));
        axes.push((k.clone(), axis_values(&cx, k, v)?));
    }
    if combine == Combine::Zip {
        if let Some((k0, v0)) = axes.first() {
            for (k, v) in &axes[1..] {
                if v.len() != v0.len() {
                    return Err(cx.err("axes", Some(k), format!("combine = \"zip\" needs axes of one length: `{k0}` has {}, this one {}", v0.len(), v.len())));
                }
            }
        }
    }

    // [random]: jointly drawn samples.
    let random_t = table("random")?;
    let mut random_keys: Vec<String> = Vec::new();
    let mut relative: Vec<bool> = Vec::new();
    let mut random_rows: Vec<Vec<f64>> = Vec::new();
    if !random_t.is_empty() {
        let mut samples: Option<usize> = None;
        let mut method = Method::MonteCarlo;
        let mut rseed = seed;
        let mut dists = Vec::new();
        for (k, v) in &random_t {
            match k.as_str() {
                "samples" => match v {
                    toml::Value::Integer(i) if *i >= 1 && *i <= MAX_INSTANCES as i64 => samples = Some(*i as usize),
                    _ => return Err(cx.err("random", Some(k), format!("expected an integer in 1..={MAX_INSTANCES}"))),
                },
                "method" => match v.as_str() {
                    Some("monte_carlo") => method = Method::MonteCarlo,
                    Some("latin_hypercube") => method = Method::LatinHypercube,
                    _ => return Err(cx.err("random", Some(k), "expected \"monte_carlo\" or \"latin_hypercube\"")),
                },
                "seed" => match v {
                    toml::Value::Integer(i) if *i >= 0 => rseed = *i as u64,
                    _ => return Err(cx.err("random", Some(k), "expected a non-negative integer")),
                },
                _ => {
                    if let Some(sub) = unquoted(k, v) {
                        return Err(cx.err("random", Some(k), format!("`{sub}` must be quoted in TOML: write \"{sub}\" = {{ ... }}")));
                    }
                    if !keys::NUMERIC_KEYS.contains(&k.as_str()) {
                        return Err(cx.err("random", Some(k), format!("expected samples, method, seed, or a numeric parameter key ({})", keys::NUMERIC_KEYS.join(", "))));
                    }
                    if let Some((_, s)) = seen.iter().find(|(s, _)| s == k) {
                        return Err(cx.err("random", Some(k), format!("already set in [{s}]; a key may be given in one place only")));
                    }
                    seen.push((k.clone(), "random"));
                    // `{ rel_uniform = r }`: uniform within +-r (a fraction, 0 < r < 1) of the
                    // value the instance has without the draw (its preset, [base] or axis value).
                    let rel = v.as_table().filter(|t| t.len() == 1).and_then(|t| t.get("rel_uniform"));
                    let d = match rel {
                        Some(r) => match number(r) {
                            Some(r) if r > 0.0 && r < 1.0 => {
                                relative.push(true);
                                Distribution::Uniform { min: -r, max: r }
                            }
                            _ => return Err(cx.err("random", Some(k), format!("rel_uniform = r: r must be a fraction in (0, 1) (0.2 for +-20 %), found {r}"))),
                        },
                        None => {
                            relative.push(false);
                            distribution(&cx, "random", k, v)?
                        }
                    };
                    random_keys.push(k.clone());
                    dists.push(d);
                }
            }
        }
        let samples = samples.ok_or_else(|| cx.err("random", None, "needs `samples = N` (the number of draws)"))?;
        if dists.is_empty() {
            return Err(cx.err("random", Some("samples"), "no parameter to draw: add e.g. \"plant.l\" = { uniform = [4.5, 5.5] }"));
        }
        // Refuse before drawing: axes x samples already bounds the table from below.
        let with_axes = axes_total(&axes, combine).and_then(|a| a.checked_mul(samples));
        if with_axes.is_none_or(|t| t > MAX_INSTANCES) {
            return Err(cx.err("random", Some("samples"), too_many(with_axes, "the axes x samples")));
        }
        random_rows = draw(&dists, samples, method, rseed);
    }

    // [instances]: a CSV instance list.
    let inst_t = table("instances")?;
    let mut csv_keys: Vec<String> = Vec::new();
    let mut csv_hash: Option<u64> = None;
    let mut csv_rows: Vec<Vec<Value>> = Vec::new();
    for (k, v) in &inst_t {
        match (k.as_str(), v) {
            ("csv", toml::Value::String(rel)) => {
                let p = path.parent().unwrap_or(Path::new(".")).join(rel);
                let (kk, rows) = read_instance_csv(&p)?;
                // The plan of a run must change when the list does (resume and merge check it).
                csv_hash = Some(crate::sweep::run::fnv1a(&std::fs::read(&p).unwrap_or_default()));
                for key in &kk {
                    if let Some((_, s)) = seen.iter().find(|(s, _)| s == key) {
                        return Err(cx.err("instances", Some(k), format!("column `{key}` of {} is already set in [{s}]", p.display())));
                    }
                }
                csv_keys = kk;
                csv_rows = rows;
            }
            _ => return Err(cx.err("instances", Some(k), "expected csv = \"file.csv\" (relative to this sweep file)")),
        }
    }

    // Expand: axes (product or zip) x random samples x CSV rows, counted before anything is built.
    let planned = axes_total(&axes, combine).and_then(|a| a.checked_mul(random_rows.len().max(1))).and_then(|a| a.checked_mul(csv_rows.len().max(1)));
    if planned.is_none_or(|t| t > MAX_INSTANCES) {
        return Err(cx.err("axes", None, too_many(planned, "the axes x random samples x CSV rows")));
    }
    let axis_points: Vec<Vec<(usize, usize)>> = match combine {
        Combine::Product => {
            let mut pts: Vec<Vec<(usize, usize)>> = vec![vec![]];
            for (a, (_, vals)) in axes.iter().enumerate() {
                let mut next = Vec::with_capacity(pts.len() * vals.len());
                for p in &pts {
                    for j in 0..vals.len() {
                        let mut q = p.clone();
                        q.push((a, j));
                        next.push(q);
                    }
                }
                pts = next;
            }
            pts
        }
        Combine::Zip => {
            let len = axes.first().map(|(_, v)| v.len()).unwrap_or(1);
            (0..len).map(|j| (0..axes.len()).map(|a| (a, j)).collect()).collect()
        }
    };
    let n_random = random_rows.len().max(1);
    let n_csv = csv_rows.len().max(1);
    let total = axis_points.len() * n_random * n_csv;
    let mut instances = Vec::with_capacity(total);
    // `case` and `und` become columns where the file sets them (in [base], [axes] or the CSV).
    let sets = |key: &str| base.iter().any(|(k, _)| k == key) || axes.iter().any(|(k, _)| k == key) || csv_keys.iter().any(|k| k == key);
    let preset_columns: Vec<&'static str> = ["case", "und"].into_iter().filter(|k| sets(k)).collect();
    let mut presets = Vec::new();
    for pt in &axis_points {
        for r in 0..n_random {
            for c in 0..n_csv {
                let id = instances.len();
                // Assignment of this instance, in application order.
                let mut assign: Vec<(&str, &str, Value)> = Vec::new();
                for (k, v) in &base {
                    assign.push(("base", k, v.clone()));
                }
                for &(a, j) in pt {
                    assign.push(("axes", &axes[a].0, axes[a].1[j].clone()));
                }
                if !random_rows.is_empty() {
                    for (d, k) in random_keys.iter().enumerate() {
                        let x = random_rows[r][d];
                        assign.push(("random", k, if relative[d] { Value::Scale(1.0 + x) } else { Value::Number(x) }));
                    }
                }
                if !csv_rows.is_empty() {
                    for (d, k) in csv_keys.iter().enumerate() {
                        assign.push(("instances", k, csv_rows[c][d].clone()));
                    }
                }
                let inst = build_instance(&cx, &assign, id, seed)?;
                instances.push(inst);
                if !preset_columns.is_empty() {
                    presets.push(preset_of(&assign));
                }
            }
        }
    }

    let trajectories = match traj_spec {
        None => vec![],
        Some(toml::Value::String(s)) if s == "all" => {
            if total > 1000 {
                return Err(cx.err("sweep", Some("trajectories"), format!("\"all\" would write {total} trajectories; list instance ids instead (at most 1000 for \"all\")")));
            }
            (0..total).collect()
        }
        Some(toml::Value::Array(a)) => {
            let mut ids = Vec::new();
            for v in a {
                match v {
                    toml::Value::Integer(i) if i >= 0 && (i as usize) < total => ids.push(i as usize),
                    _ => return Err(cx.err("sweep", Some("trajectories"), format!("expected instance ids in 0..{total}, found {v}"))),
                }
            }
            ids.sort_unstable();
            ids.dedup();
            ids
        }
        Some(_) => return Err(cx.err("sweep", Some("trajectories"), "expected a list of instance ids or \"all\"")),
    };
    // The step must be stable for every instance: check now, before anything runs.
    crate::scheme::plan_setup(&instances, &numerics).map_err(|e| cx.err("numerics", Some("dt"), e.to_string()))?;

    Ok(SweepSpec { path: path.to_path_buf(), text: text.to_string(), name, seed, batch_size, trajectories, numerics, instances, preset_columns, presets, csv_hash })
}

/// `[numerics]`: sweep-wide numerical settings, validated.
pub(crate) fn parse_numerics(cx: &Ctx, t: &toml::Table) -> Result<Numerics, SweepError> {
    let mut numerics = Numerics::default();
    for (k, v) in t {
        let x = number(v);
        match (k.as_str(), x) {
            ("horizon_s", Some(x)) => numerics.horizon_s = x,
            ("dt", Some(x)) => numerics.dt = Some(x),
            ("clamp_delta", Some(x)) => numerics.clamp_delta = x,
            ("settle_tol_rad", Some(x)) => numerics.settle_tol_rad = x,
            ("sample_interval_s", Some(x)) => numerics.sample_interval_s = x,
            ("truth_tol", Some(x)) => numerics.truth_tol = x,
            ("elements", _) => match v {
                toml::Value::Integer(i) if *i >= 0 => numerics.elements = *i as usize,
                _ => return Err(cx.err("numerics", Some(k), "expected an integer in 2..=64")),
            },
            ("scheme", _) => match v.as_str().and_then(crate::params::KernelScheme::parse) {
                Some(sc) => numerics.scheme = sc,
                None => return Err(cx.err("numerics", Some(k), "expected \"modal\" or \"fd\"")),
            },
            ("modes", _) => match v {
                toml::Value::Integer(i) if *i >= 0 => numerics.modes = Some(*i as usize),
                _ => return Err(cx.err("numerics", Some(k), "expected an integer in 1..=12")),
            },
            ("horizon_s" | "dt" | "clamp_delta" | "settle_tol_rad" | "sample_interval_s" | "truth_tol", None) => {
                return Err(cx.err("numerics", Some(k), "expected a number"))
            }
            _ => {
                return Err(cx.err(
                    "numerics",
                    Some(k),
                    "unknown key; expected horizon_s, dt, scheme, modes, elements, clamp_delta, settle_tol_rad, sample_interval_s or truth_tol (numerics are sweep-wide: instances step in lockstep)",
                ))
            }
        }
    }
    numerics.validate().map_err(|e| {
        let key = e.field.trim_start_matches("numerics.").to_string();
        cx.err("numerics", Some(&key), format!("{} = {}: {}", e.field, e.value, e.why))
    })?;
    Ok(numerics)
}

/// `[base]`: fixed parameter values (any key of `sweeps/README.md`), in file order.
pub(crate) fn parse_base(cx: &Ctx, t: &toml::Table) -> Result<Vec<(String, Value)>, SweepError> {
    let mut base: Vec<(String, Value)> = Vec::new();
    for (k, v) in t {
        if !is_known(k) || unquoted(k, v).is_some() {
            return Err(cx.err("base", Some(k), unquoted_or_unknown(k, v)));
        }
        let val = to_value(v).ok_or_else(|| cx.err("base", Some(k), "expected a number, string or boolean"))?;
        base.push((k.clone(), val));
    }
    Ok(base)
}

/// The instance of one assignment: presets (`case`, `law`, `und`: the last assignment wins,
/// defaults 1, ppc, false), then every other key in order, then validation. `assign` holds
/// (section, key, value); `id` names the instance in errors; `seed` is the default noise seed.
pub(crate) fn build_instance(cx: &Ctx, assign: &[(&str, &str, Value)], id: usize, seed: u64) -> Result<Instance, SweepError> {
    let preset = |key: &str, default: Value| {
        assign.iter().rev().find(|(_, k, _)| *k == key).map(|(s, _, v)| (*s, v.clone())).unwrap_or(("base", default))
    };
    let (cs, case) = preset("case", Value::Integer(1));
    let (ls, law) = preset("law", Value::Text("ppc".into()));
    let (us, und) = preset("und", Value::Bool(false));
    let mut inst = keys::preset_instance(&case, &law, &und).map_err(|(k, msg)| {
        let section = match k {
            "case" => cs,
            "law" => ls,
            _ => us,
        };
        cx.err(section, Some(k), format!("instance {id}: {msg}"))
    })?;
    inst.und.noise.seed = seed as u32;
    for (section, k, v) in assign {
        if keys::PRESET_KEYS.contains(k) {
            continue;
        }
        keys::set(&mut inst, k, v).map_err(|msg| cx.err(section, Some(k), format!("instance {id}: {msg}")))?;
    }
    inst.validate().map_err(|e| {
        let section = assign.iter().rev().find(|(_, k, _)| *k == e.field).map(|(s, _, _)| *s).unwrap_or("base");
        cx.err(section, Some(&e.field), format!("instance {id}: {} = {} {}", e.field, e.value, e.why))
    })?;
    Ok(inst)
}

/// The message for an unknown key `k`: a dotted key written without quotes (TOML reads
/// `plant.l = 5` as a table `plant` holding `l`) is named as such, with the fix.
fn unquoted_or_unknown(k: &str, v: &toml::Value) -> String {
    match unquoted(k, v) {
        Some(sub) => format!("`{sub}` must be quoted in TOML: write \"{sub}\" = ... (unquoted, {sub} = ... means a table `{k}`)"),
        None => unknown_key_msg(),
    }
}

/// The flexsweep key a TOML table `k = { sub = ... }` stands for when it is a dotted key written
/// without quotes.
fn unquoted(k: &str, v: &toml::Value) -> Option<String> {
    v.as_table()?.keys().map(|s| format!("{k}.{s}")).find(|full| is_known(full))
}

fn unknown_key_msg() -> String {
    format!(
        "unknown parameter; expected one of {}, {}, {}",
        keys::PRESET_KEYS.join(", "),
        keys::NUMERIC_KEYS.join(", "),
        keys::INTEGER_KEYS.join(", ")
    )
}

/// The values of one axis: a plain array, or `{ list = [...] }`, `{ linspace = [start, stop, count] }`,
/// `{ logspace = [start, stop, count] }`.
fn axis_values(cx: &Ctx, key: &str, v: &toml::Value) -> Result<Vec<Value>, SweepError> {
    let expected = "expected a list of values, { list = [...] }, { linspace = [start, stop, count] } or { logspace = [start, stop, count] }";
    let list = |a: &Vec<toml::Value>| -> Result<Vec<Value>, SweepError> {
        if a.is_empty() {
            return Err(cx.err("axes", Some(key), "an axis needs at least one value"));
        }
        a.iter().map(|x| to_value(x).ok_or_else(|| cx.err("axes", Some(key), format!("values must be numbers, strings or booleans, found {x}")))).collect()
    };
    match v {
        toml::Value::Array(a) => list(a),
        toml::Value::Table(t) if t.len() == 1 => {
            let (kind, arg) = t.iter().next().unwrap();
            match (kind.as_str(), arg) {
                ("list", toml::Value::Array(a)) => list(a),
                ("linspace" | "logspace", toml::Value::Array(a)) if a.len() == 3 => {
                    let (Some(start), Some(stop)) = (number(&a[0]), number(&a[1])) else {
                        return Err(cx.err("axes", Some(key), format!("{kind} = [start, stop, count]: start and stop must be numbers")));
                    };
                    let count = match &a[2] {
                        toml::Value::Integer(c) if *c >= 2 && *c <= 10_000_000 => *c as usize,
                        // One value cannot hold both ends: refuse rather than drop the stop.
                        toml::Value::Integer(1) if start == stop => 1,
                        toml::Value::Integer(1) => return Err(cx.err("axes", Some(key), format!("{kind} = [start, stop, 1] would drop the stop: give count >= 2, or a single value as a list [{start}]"))),
                        _ => return Err(cx.err("axes", Some(key), format!("{kind} = [start, stop, count]: count must be an integer in 2..=10000000"))),
                    };
                    if kind == "logspace" && !(start > 0.0 && stop > 0.0) {
                        return Err(cx.err("axes", Some(key), "logspace = [start, stop, count]: start and stop must be > 0 (they are the values, not exponents)"));
                    }
                    let vals = if kind == "linspace" { linspace(start, stop, count) } else { logspace(start, stop, count) };
                    Ok(vals.into_iter().map(Value::Number).collect())
                }
                _ => Err(cx.err("axes", Some(key), expected)),
            }
        }
        _ => Err(cx.err("axes", Some(key), expected)),
    }
}

/// A distribution: `{ uniform = [min, max] }`, `{ normal = [mean, std] }`,
/// `{ log_uniform = [min, max] }`, `{ truncated_normal = [mean, std, min, max] }`.
pub(crate) fn distribution(cx: &Ctx, section: &str, key: &str, v: &toml::Value) -> Result<Distribution, SweepError> {
    let expected = "expected { uniform = [min, max] }, { normal = [mean, std] }, { log_uniform = [min, max] } or { truncated_normal = [mean, std, min, max] }";
    let toml::Value::Table(t) = v else { return Err(cx.err(section, Some(key), expected)) };
    if t.len() != 1 {
        return Err(cx.err(section, Some(key), expected));
    }
    let (kind, arg) = t.iter().next().unwrap();
    let nums: Option<Vec<f64>> = arg.as_array().map(|a| a.iter().filter_map(number).collect::<Vec<_>>()).filter(|n| Some(n.len()) == arg.as_array().map(|a| a.len()));
    let d = match (kind.as_str(), nums.as_deref()) {
        ("uniform", Some(&[min, max])) => Distribution::Uniform { min, max },
        ("normal", Some(&[mean, std])) => Distribution::Normal { mean, std },
        ("log_uniform", Some(&[min, max])) => Distribution::LogUniform { min, max },
        ("truncated_normal", Some(&[mean, std, min, max])) => Distribution::TruncatedNormal { mean, std, min, max },
        _ => return Err(cx.err(section, Some(key), expected)),
    };
    d.validate().map_err(|m| cx.err(section, Some(key), m))?;
    Ok(d)
}

/// Reads an instance list: a header of parameter keys, one instance per row.
fn read_instance_csv(p: &Path) -> Result<(Vec<String>, Vec<Vec<Value>>), SweepError> {
    let file = p.display().to_string();
    let e = |line: Option<usize>, key: Option<String>, msg: String| SweepError { file: file.clone(), line, key, msg };
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(p).map_err(|x| e(None, None, format!("cannot read: {x}")))?;
    let header: Vec<String> = rdr.headers().map_err(|x| e(Some(1), None, x.to_string()))?.iter().map(String::from).collect();
    for h in &header {
        if !is_known(h) {
            return Err(e(Some(1), Some(h.clone()), format!("unknown column; {}", unknown_key_msg())));
        }
    }
    let mut rows = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|x| e(Some(line), None, x.to_string()))?;
        let mut row = Vec::with_capacity(header.len());
        for (h, field) in header.iter().zip(rec.iter()) {
            let v = if h == "law" {
                Value::Text(field.to_string())
            } else if h == "und" {
                match field {
                    "true" | "1" => Value::Bool(true),
                    "false" | "0" => Value::Bool(false),
                    _ => return Err(e(Some(line), Some(h.clone()), format!("expected true or false, found `{field}`"))),
                }
            } else if h == "case" || keys::INTEGER_KEYS.contains(&h.as_str()) {
                Value::Integer(field.parse().map_err(|_| e(Some(line), Some(h.clone()), format!("expected an integer, found `{field}`")))?)
            } else {
                Value::Number(field.parse().map_err(|_| e(Some(line), Some(h.clone()), format!("expected a number, found `{field}`")))?)
            };
            row.push(v);
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(e(Some(1), None, "no instance rows after the header".into()));
    }
    Ok((header, rows))
}
