//! Sweep files: parsing, checking, and expansion into the instance table. The format is documented
//! key by key in `sweeps/README.md`.
//!
//! Errors name the file, the line and the key, and say what was expected.

use super::keys::{self, Value};
pub(crate) use super::sections::{distribution, parse_base, parse_numerics};
use super::sections::{InstancesSection, RandomSection, SweepSection, parse_axes, parse_instances, parse_random, parse_sweep_section, parse_trajectories};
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
pub(super) fn axes_total(axes: &[(String, Vec<Value>)], combine: Combine) -> Option<usize> {
    match combine {
        Combine::Product => axes.iter().try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len())),
        Combine::Zip => Some(axes.first().map(|(_, v)| v.len()).unwrap_or(1)),
    }
}

pub(super) fn too_many(n: Option<usize>, what: &str) -> String {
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
    let SweepSection { name, seed, combine, batch_size, traj_spec } = parse_sweep_section(&cx, &table("sweep")?, path)?;

    // [numerics]
    let numerics = parse_numerics(&cx, &table("numerics")?)?;

    // [base]: fixed values.
    let base = parse_base(&cx, &table("base")?)?;

    // [axes]: lists of values.
    let mut seen: Vec<(String, &'static str)> = base.iter().map(|(k, _)| (k.clone(), "base")).collect();
    let axes = parse_axes(&cx, &table("axes")?, combine, &mut seen)?;

    // [random]: jointly drawn samples.
    let RandomSection { keys: random_keys, relative, rows: random_rows } = parse_random(&cx, &table("random")?, seed, &axes, combine, &mut seen)?;

    // [instances]: a CSV instance list.
    let InstancesSection { keys: csv_keys, hash: csv_hash, rows: csv_rows } = parse_instances(&cx, &table("instances")?, path, &seen)?;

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

    let trajectories = parse_trajectories(&cx, traj_spec, total)?;
    // The step must be stable for every instance: check now, before anything runs.
    crate::scheme::plan_setup(&instances, &numerics).map_err(|e| cx.err("numerics", Some("dt"), e.to_string()))?;

    Ok(SweepSpec { path: path.to_path_buf(), text: text.to_string(), name, seed, batch_size, trajectories, numerics, instances, preset_columns, presets, csv_hash })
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
