//! Sweep files: parsing, checking, and expansion into the instance table. The format is documented
//! key by key in `sweeps/README.md`.
//!
//! Errors name the file, the line and the key, and say what was expected.

use super::keys::{self, Value};
pub(crate) use super::sections::{distribution, parse_base, parse_numerics};
use super::sections::{
    parse_axes, parse_instances, parse_random, parse_sweep_section, parse_trajectories,
    InstancesSection, RandomSection, SweepSection,
};
use super::table::InstanceTable;
use crate::params::{Instance, LawKind, Numerics};
use crate::scheme::{BatchSetup, PlanFacts};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A sweep file that cannot be used.
#[derive(Debug, Clone, Error)]
#[error("{file}{}: {}{msg}", line.map(|l| format!(":{l}")).unwrap_or_default(), key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
pub struct SweepError {
    /// The file, as its path was given.
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// The offending key (`section.key`), when there is one.
    pub key: Option<String>,
    /// What is wrong, and what was expected.
    pub msg: String,
}

/// How the axes of `[axes]` combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// Every combination of the axes' values (`"product"`, the default).
    Product,
    /// Element by element: instance k takes value k of every axis (axes of one length; `"zip"`).
    Zip,
}

/// A parsed, checked sweep file.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// The sweep file's path.
    pub path: PathBuf,
    /// The file's text (copied beside the results).
    pub text: String,
    /// Label in `summary.md` (`[sweep] name`; default the file stem).
    pub name: String,
    /// `[sweep] seed` (default 1): seeds `[random]` (unless it has its own) and is every instance's
    /// noise seed unless set.
    pub seed: u64,
    /// Instances per result batch (the unit of `--resume`).
    pub batch_size: usize,
    /// Instance ids whose trajectories are written.
    pub trajectories: Vec<usize>,
    /// Sweep-wide numerics (`[numerics]`): every instance steps in lockstep.
    pub numerics: Numerics,
    /// The instance table, id = position, built per instance on demand (see [`InstanceTable`]).
    pub table: InstanceTable,
    /// The step and grid planned over every instance (one plan for all shards and batches).
    pub setup: BatchSetup,
    /// What the plan was made from (`check` names what sets the step).
    pub facts: PlanFacts,
    /// The paper presets the file sets (`case`, `und`, in that order; empty when it sets neither):
    /// they become columns of `metrics.csv` beside `law`.
    pub preset_columns: Vec<&'static str>,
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
    /// Instances of the sweep.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// Whether the sweep has no instance.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Instance `id < len()`.
    pub fn instance(&self, id: usize) -> Instance {
        self.table.instance(id)
    }

    /// Every instance, in id order: for small sweeps (tests, tools); a run builds its chunks only.
    pub fn instances(&self) -> Vec<Instance> {
        super::table::instances_of(&self.table, &(0..self.len()).collect::<Vec<_>>())
    }

    /// The paper preset instance `id` was built from.
    pub fn preset(&self, id: usize) -> Preset {
        self.table.preset(id)
    }

    /// The values of [`SweepSpec::preset_columns`] for instance `id`.
    pub fn preset_fields(&self, id: usize) -> Vec<String> {
        self.table.preset_fields(id)
    }
}

/// Most instances one sweep file may expand to. No instance table is held: instances are built
/// per chunk (`table.rs`), results stream through disk (`metrics.csv`, the summary, `merge`), so
/// memory is the CSV rows, the Latin-hypercube permutations (4 bytes per sample and drawn
/// dimension) and one chunk. At this limit `metrics.csv` is ~50 GB: shard across machines.
pub const MAX_INSTANCES: usize = 100_000_000;

/// Instances the axes give (product or zip), `None` when the count overflows.
pub(super) fn axes_total(axes: &[(String, Vec<Value>)], combine: Combine) -> Option<usize> {
    match combine {
        Combine::Product => axes
            .iter()
            .try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len())),
        Combine::Zip => Some(axes.first().map(|(_, v)| v.len()).unwrap_or(1)),
    }
}

pub(super) fn too_many(n: Option<usize>, what: &str) -> String {
    match n {
        Some(n) => format!("{what} make {n} instances; at most {MAX_INSTANCES} per sweep file (every instance is validated when the file is read, and metrics.csv takes ~500 bytes each): split the study into several sweep files (e.g. different seeds)"),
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
    pub(crate) fn err(
        &self,
        section: &str,
        key: Option<&str>,
        msg: impl Into<String>,
    ) -> SweepError {
        let line = key
            .and_then(|k| locate(self.text, section, k))
            .or_else(|| locate_section(self.text, section));
        SweepError {
            file: self.file.clone(),
            line,
            key: key.map(|k| {
                if section.is_empty() {
                    k.to_string()
                } else {
                    format!("{section}.{k}")
                }
            }),
            msg: msg.into(),
        }
    }
}

impl Ctx<'_> {
    /// The `name` key of `[section]`: a string without control characters (a name with escape
    /// codes or a newline would be echoed raw to the terminal and break `summary.md`'s heading).
    pub(crate) fn name(&self, section: &str, v: &toml::Value) -> Result<String, SweepError> {
        let s = v
            .as_str()
            .ok_or_else(|| self.err(section, Some("name"), "expected a string"))?;
        if s.chars().any(char::is_control) {
            let msg = format!("{s:?} holds control characters; expected printable text");
            return Err(self.err(section, Some("name"), msg));
        }
        Ok(s.to_string())
    }
}

/// A step that cannot be planned, blamed on `numerics.dt` only where that is what sets it (a
/// step count too large for a tiny delay or noise interval names that key in its message).
fn step_error(cx: &Ctx, e: crate::scheme::SchemeError) -> SweepError {
    use crate::scheme::SchemeError::TooManySteps;
    match e {
        TooManySteps { cause, .. } if cause != "numerics.dt" => SweepError {
            file: cx.file.clone(),
            line: None,
            key: None,
            msg: e.to_string(),
        },
        _ => cx.err("numerics", Some("dt"), e.to_string()),
    }
}

/// A file stem as a default name, its control characters (if any) replaced by `?`.
pub(crate) fn printable_stem(path: &Path) -> String {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    stem.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

/// The 1-based line that assigns `key` inside `[section]` (or anywhere, if `section` is empty).
/// The 1-based line of byte offset `at` in `text` (an offset at the start of a line is on that
/// line, not the one before).
pub fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The 1-based line that assigns `key` inside `[section]` (or anywhere, if `section` is empty),
/// quoted or not, also as `key.sub = ...`.
pub fn locate(text: &str, section: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            current = line
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string();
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
    text.lines()
        .position(|l| {
            l.trim().trim_matches(|c| c == '[' || c == ']').trim() == section
                && l.trim().starts_with('[')
        })
        .map(|i| i + 1)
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
    let text = crate::input::read_regular_to_string(path).map_err(|e| SweepError {
        file: file.clone(),
        line: None,
        key: None,
        msg: format!("cannot read: {e}"),
    })?;
    parse(&text, path)
}

/// Parses and expands sweep text read from `path` (used to name it in errors and to resolve
/// relative paths).
pub fn parse(text: &str, path: &Path) -> Result<SweepSpec, SweepError> {
    let cx = Ctx {
        file: path.display().to_string(),
        text,
    };
    let doc = parse_document(&cx)?;
    let Sections {
        sweep,
        numerics,
        table,
        csv_hash,
    } = parse_sections(&cx, &doc, path)?;
    let planned = table.checked_len();
    if planned.is_none_or(|t| t > MAX_INSTANCES) {
        return Err(cx.err(
            "axes",
            None,
            too_many(planned, "the axes x random samples x CSV rows"),
        ));
    }
    // Every instance is built and validated once, and what the step depends on gathered, in
    // parallel over id ranges; the first invalid instance (lowest id) is the one reported.
    let facts = validate_and_gather(&cx, &table, &numerics)?;
    let trajectories = parse_trajectories(&cx, sweep.traj_spec, table.len())?;
    // The step must be stable for every instance: check now, before anything runs.
    let setup = crate::scheme::plan_from_facts(&facts, &numerics, &|id| table.instance(id).plant)
        .map_err(|e| step_error(&cx, e))?;

    Ok(SweepSpec {
        path: path.to_path_buf(),
        text: text.to_string(),
        name: sweep.name,
        seed: sweep.seed,
        batch_size: sweep.batch_size,
        trajectories,
        numerics,
        preset_columns: table.preset_columns.clone(),
        table,
        setup,
        facts,
        csv_hash,
    })
}

/// The text as a TOML table whose sections are all known ones.
fn parse_document(cx: &Ctx) -> Result<toml::Table, SweepError> {
    let text = cx.text;
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e.span().map(|s| crate::sweep::spec::line_of(text, s.start));
        SweepError {
            file: cx.file.clone(),
            line,
            key: None,
            msg: format!("not valid TOML: {}", e.message()),
        }
    })?;
    for k in doc.keys() {
        if !TOP_LEVEL.contains(&k.as_str()) {
            return Err(cx.err(
                "",
                Some(k),
                format!(
                    "unknown section; expected one of [{}]",
                    TOP_LEVEL.join("], [")
                ),
            ));
        }
    }
    Ok(doc)
}

/// Section `name` of `doc` (empty when absent); refused when it is not a table.
fn section_table(cx: &Ctx, doc: &toml::Table, name: &str) -> Result<toml::Table, SweepError> {
    match doc.get(name) {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t.clone()),
        Some(_) => Err(cx.err(
            "",
            Some(name),
            "expected a table, e.g. [".to_string() + name + "]",
        )),
    }
}

/// What the sections of a sweep file give before the instances are checked: `[sweep]`,
/// `[numerics]`, the instance table of `[base]`, `[axes]`, `[random]` and `[instances]`, and
/// the FNV-1a of the CSV (if any).
struct Sections {
    sweep: SweepSection,
    numerics: Numerics,
    table: InstanceTable,
    csv_hash: Option<u64>,
}

/// Parses the sections in their order ([`super::sections`]) into the instance table (not yet
/// counted or checked).
fn parse_sections(cx: &Ctx, doc: &toml::Table, path: &Path) -> Result<Sections, SweepError> {
    let table = |name: &str| section_table(cx, doc, name);

    // [sweep]
    let sweep = parse_sweep_section(cx, &table("sweep")?, path)?;
    let (seed, combine) = (sweep.seed, sweep.combine);

    // [numerics]
    let numerics = parse_numerics(cx, &table("numerics")?)?;

    // [base]: fixed values.
    let base = parse_base(cx, &table("base")?)?;

    // [axes]: lists of values.
    let mut seen: Vec<(String, &'static str)> =
        base.iter().map(|(k, _)| (k.clone(), "base")).collect();
    let axes = parse_axes(cx, &table("axes")?, combine, &mut seen)?;

    // [random]: jointly drawn samples.
    let RandomSection {
        keys: random_keys,
        relative,
        draws,
    } = parse_random(cx, &table("random")?, seed, &axes, combine, &mut seen)?;

    // [instances]: a CSV instance list.
    let InstancesSection {
        keys: csv_keys,
        hash: csv_hash,
        rows: csv_rows,
    } = parse_instances(
        cx,
        doc.contains_key("instances")
            .then(|| table("instances"))
            .transpose()?
            .as_ref(),
        path,
        &seen,
    )?;

    let preset_columns = preset_columns(&base, &axes, &csv_keys);
    // Expand: axes (product or zip) x random samples x CSV rows, counted before anything is built.
    let table = InstanceTable {
        base,
        axes,
        combine,
        random_keys,
        relative,
        draws,
        csv_keys,
        csv_rows,
        seed,
        preset_columns,
    };
    Ok(Sections {
        sweep,
        numerics,
        table,
        csv_hash,
    })
}

/// `case` and `und` become columns where the file sets them (in [base], [axes] or the CSV).
fn preset_columns(
    base: &[(String, Value)],
    axes: &[(String, Vec<Value>)],
    csv_keys: &[String],
) -> Vec<&'static str> {
    let sets = |key: &str| {
        base.iter().any(|(k, _)| k == key)
            || axes.iter().any(|(k, _)| k == key)
            || csv_keys.iter().any(|k| k == key)
    };
    ["case", "und"].into_iter().filter(|k| sets(k)).collect()
}

/// Builds and validates every instance of `table` once and gathers the planner's facts, in
/// parallel over id ranges joined in id order. An invalid instance stops the work above its id;
/// the error reported is the lowest id's, as a sequential pass would find.
fn validate_and_gather(
    cx: &Ctx,
    table: &InstanceTable,
    numerics: &Numerics,
) -> Result<PlanFacts, SweepError> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let first_bad = AtomicUsize::new(usize::MAX);
    type Gathered = Result<PlanFacts, (usize, SweepError)>;
    let join = |a: Gathered, b: Gathered| -> Gathered {
        match (a, b) {
            (Ok(a), Ok(b)) => Ok(a.then(b)),
            (Err(a), Err(b)) => Err(if a.0 <= b.0 { a } else { b }),
            (Err(e), _) | (_, Err(e)) => Err(e),
        }
    };
    (0..table.len())
        .into_par_iter()
        .with_min_len(1024)
        .fold(
            || Ok(PlanFacts::new(numerics)),
            |acc: Gathered, id| {
                let Ok(mut facts) = acc else { return acc };
                if id > first_bad.load(Ordering::Relaxed) {
                    return Ok(facts); // a lower id is already invalid: this range's result is not used
                }
                match table.try_instance(cx, id) {
                    Ok(inst) => {
                        facts.add(id, &inst);
                        Ok(facts)
                    }
                    Err(e) => {
                        first_bad.fetch_min(id, Ordering::Relaxed);
                        Err((id, e))
                    }
                }
            },
        )
        .reduce(|| Ok(PlanFacts::new(numerics)), join)
        .map_err(|(_, e)| e)
}

/// The instance of one assignment: presets (`case`, `law`, `und`: the last assignment wins,
/// defaults 1, ppc, false), then every other key in order, then validation. `assign` holds
/// (section, key, value); `id` names the instance in errors; `seed` is the default noise seed.
pub(crate) fn build_instance(
    cx: &Ctx,
    assign: &[(&str, &str, Value)],
    id: usize,
    seed: u64,
) -> Result<Instance, SweepError> {
    let preset = |key: &str, default: Value| {
        assign
            .iter()
            .rev()
            .find(|(_, k, _)| *k == key)
            .map(|(s, _, v)| (*s, v.clone()))
            .unwrap_or(("base", default))
    };
    let (cs, case) = preset("case", Value::Integer(1));
    let (ls, law) = preset("law", Value::Text(LawKind::default().name().into()));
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
        keys::set(&mut inst, k, v)
            .map_err(|msg| cx.err(section, Some(k), format!("instance {id}: {msg}")))?;
    }
    inst.validate().map_err(|e| {
        let section = assign
            .iter()
            .rev()
            .find(|(_, k, _)| *k == e.field)
            .map(|(s, _, _)| *s)
            .unwrap_or("base");
        cx.err(
            section,
            Some(&e.field),
            format!(
                "instance {id}: {} = {} {}",
                e.field,
                crate::params::shown(e.value),
                e.why
            ),
        )
    })?;
    Ok(inst)
}
