//! The sections of a sweep file, one function each: `[sweep]`, `[numerics]`, `[base]`, `[axes]`,
//! `[random]` and `[instances]`, called in that order by [`super::spec::parse`]. Each returns what
//! its section gives; errors name the file, the line and the key.

use super::keys::{self, is_known, Value};
use super::sample::{linspace, logspace, Distribution, Draws, Method};
use super::spec::{
    axes_total, number, to_value, too_many, Combine, Ctx, SweepError, MAX_INSTANCES,
};
use crate::params::Numerics;
use std::path::Path;

/// What `[sweep]` sets (`trajectories` is checked once the instance count is known).
pub(super) struct SweepSection {
    pub(super) name: String,
    pub(super) seed: u64,
    pub(super) combine: Combine,
    pub(super) batch_size: usize,
    pub(super) traj_spec: Option<toml::Value>,
}

/// `[sweep]`: name (default: the file stem), seed, combine, batch_size and trajectories.
pub(super) fn parse_sweep_section(
    cx: &Ctx,
    sweep: &toml::Table,
    path: &Path,
) -> Result<SweepSection, SweepError> {
    let mut name = super::spec::printable_stem(path);
    let mut seed = 1u64;
    let mut combine = Combine::Product;
    let mut batch_size = 4096usize;
    let mut traj_spec: Option<toml::Value> = None;
    for (k, v) in sweep {
        match (k.as_str(), v) {
            ("name", v) => name = cx.name("sweep", v)?,
            // The sweep seed is also every instance's default noise seed (a u32): no silent truncation.
            ("seed", toml::Value::Integer(i)) if (0..=u32::MAX as i64).contains(i) => seed = *i as u64,
            ("combine", toml::Value::String(s)) if s == "product" => combine = Combine::Product,
            ("combine", toml::Value::String(s)) if s == "zip" => combine = Combine::Zip,
            ("batch_size", toml::Value::Integer(i)) if *i >= 1 && *i <= 1 << 24 => batch_size = *i as usize,
            ("trajectories", v) => traj_spec = Some(v.clone()),
            ("seed", _) => return Err(cx.err("sweep", Some(k), "expected an integer in 0..=4294967295 (it is also the default noise seed, a 32-bit number)")),
            ("combine", _) => return Err(cx.err("sweep", Some(k), "expected \"product\" or \"zip\"")),
            ("batch_size", _) => return Err(cx.err("sweep", Some(k), "expected an integer in 1..=16777216")),
            _ => return Err(cx.err("sweep", Some(k), "unknown key; expected name, seed, combine, batch_size or trajectories")),
        }
    }
    Ok(SweepSection {
        name,
        seed,
        combine,
        batch_size,
        traj_spec,
    })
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
        cx.err(
            "numerics",
            Some(&key),
            format!("{} = {}: {}", e.field, crate::params::shown(e.value), e.why),
        )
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
        let val = to_value(v)
            .ok_or_else(|| cx.err("base", Some(k), "expected a number, string or boolean"))?;
        base.push((k.clone(), val));
    }
    Ok(base)
}

/// `[axes]`: lists of values, in file order; each key is recorded in `seen` (a key may be given in
/// one place only).
pub(super) fn parse_axes(
    cx: &Ctx,
    t: &toml::Table,
    combine: Combine,
    seen: &mut Vec<(String, &'static str)>,
) -> Result<Vec<(String, Vec<Value>)>, SweepError> {
    let mut axes: Vec<(String, Vec<Value>)> = Vec::new();
    for (k, v) in t {
        if !is_known(k) || unquoted(k, v).is_some() {
            return Err(cx.err("axes", Some(k), unquoted_or_unknown(k, v)));
        }
        if let Some((_, s)) = seen.iter().find(|(s, _)| s == k) {
            return Err(cx.err(
                "axes",
                Some(k),
                format!("already set in [{s}]; a key may be given in one place only"),
            ));
        }
        seen.push((k.clone(), "axes"));
        axes.push((k.clone(), axis_values(cx, k, v)?));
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
    Ok(axes)
}

/// What `[random]` gives: the drawn keys, whether each is relative (`rel_uniform`), and the draws
/// with their sample count (`None` when the section is absent).
pub(super) struct RandomSection {
    pub(super) keys: Vec<String>,
    pub(super) relative: Vec<bool>,
    pub(super) draws: Option<(Draws, usize)>,
}

/// `[random]`: jointly drawn samples; each key is recorded in `seen`. `seed` is the sweep seed (the
/// default draw seed); the axes bound the table before anything is drawn.
pub(super) fn parse_random(
    cx: &Ctx,
    random_t: &toml::Table,
    seed: u64,
    axes: &[(String, Vec<Value>)],
    combine: Combine,
    seen: &mut Vec<(String, &'static str)>,
) -> Result<RandomSection, SweepError> {
    let mut section = RandomSection {
        keys: Vec::new(),
        relative: Vec::new(),
        draws: None,
    };
    if random_t.is_empty() {
        return Ok(section);
    }
    let mut settings = RandomSettings {
        samples: None,
        method: Method::MonteCarlo,
        seed,
    };
    let mut dists = Vec::new();
    for (k, v) in random_t {
        if !settings.set(cx, k, v)? {
            let (relative, d) = random_key(cx, k, v, seen)?;
            section.relative.push(relative);
            section.keys.push(k.clone());
            dists.push(d);
        }
    }
    let samples = settings
        .samples
        .ok_or_else(|| cx.err("random", None, "needs `samples = N` (the number of draws)"))?;
    if dists.is_empty() {
        return Err(cx.err(
            "random",
            Some("samples"),
            "no parameter to draw: add e.g. \"plant.l\" = { uniform = [4.5, 5.5] }",
        ));
    }
    // Refuse before drawing: axes x samples already bounds the table from below.
    let with_axes = axes_total(axes, combine).and_then(|a| a.checked_mul(samples));
    if with_axes.is_none_or(|t| t > MAX_INSTANCES) {
        return Err(cx.err(
            "random",
            Some("samples"),
            too_many(with_axes, "the axes x samples"),
        ));
    }
    section.draws = Some((
        Draws::new(&dists, samples, settings.method, settings.seed),
        samples,
    ));
    Ok(section)
}

/// The settings of `[random]` (its keys other than the drawn parameters): the sample count, the
/// sampling method and the draw seed (default the sweep seed).
struct RandomSettings {
    samples: Option<usize>,
    method: Method,
    seed: u64,
}

impl RandomSettings {
    /// Takes `k = v` when `k` is a setting (`samples`, `method`, `seed`): true when it was one,
    /// false for a parameter key; an error for a setting's bad value.
    fn set(&mut self, cx: &Ctx, k: &str, v: &toml::Value) -> Result<bool, SweepError> {
        match k {
            "samples" => match v {
                toml::Value::Integer(i) if *i >= 1 && *i <= MAX_INSTANCES as i64 => {
                    self.samples = Some(*i as usize)
                }
                _ => {
                    return Err(cx.err(
                        "random",
                        Some(k),
                        format!("expected an integer in 1..={MAX_INSTANCES}"),
                    ))
                }
            },
            "method" => match v.as_str() {
                Some("monte_carlo") => self.method = Method::MonteCarlo,
                Some("latin_hypercube") => self.method = Method::LatinHypercube,
                _ => {
                    return Err(cx.err(
                        "random",
                        Some(k),
                        "expected \"monte_carlo\" or \"latin_hypercube\"",
                    ))
                }
            },
            "seed" => match v {
                toml::Value::Integer(i) if *i >= 0 => self.seed = *i as u64,
                _ => return Err(cx.err("random", Some(k), "expected a non-negative integer")),
            },
            _ => return Ok(false),
        }
        Ok(true)
    }
}

/// A drawn parameter `k = v` of `[random]` (recorded in `seen`): whether it is relative
/// (`rel_uniform`) and its distribution.
fn random_key(
    cx: &Ctx,
    k: &str,
    v: &toml::Value,
    seen: &mut Vec<(String, &'static str)>,
) -> Result<(bool, Distribution), SweepError> {
    if let Some(sub) = unquoted(k, v) {
        return Err(cx.err(
            "random",
            Some(k),
            format!("`{sub}` must be quoted in TOML: write \"{sub}\" = {{ ... }}"),
        ));
    }
    if !keys::NUMERIC_KEYS.contains(&k) {
        return Err(cx.err(
            "random",
            Some(k),
            format!(
                "expected samples, method, seed, or a numeric parameter key ({})",
                keys::NUMERIC_KEYS.join(", ")
            ),
        ));
    }
    if let Some((_, s)) = seen.iter().find(|(s, _)| s == k) {
        return Err(cx.err(
            "random",
            Some(k),
            format!("already set in [{s}]; a key may be given in one place only"),
        ));
    }
    seen.push((k.to_string(), "random"));
    // `{ rel_uniform = r }`: uniform within +-r (a fraction, 0 < r < 1) of the value the
    // instance has without the draw (its preset, [base] or axis value).
    let rel = v
        .as_table()
        .filter(|t| t.len() == 1)
        .and_then(|t| t.get("rel_uniform"));
    match rel {
        Some(r) => match number(r) {
            Some(r) if r > 0.0 && r < 1.0 => Ok((true, Distribution::Uniform { min: -r, max: r })),
            _ => Err(cx.err(
                "random",
                Some(k),
                format!(
                    "rel_uniform = r: r must be a fraction in (0, 1) (0.2 for +-20 %), found {r}"
                ),
            )),
        },
        None => Ok((false, distribution(cx, "random", k, v)?)),
    }
}

/// What `[instances]` gives: the CSV columns, the FNV-1a of its bytes and its rows (all empty
/// without a CSV).
pub(super) struct InstancesSection {
    pub(super) keys: Vec<String>,
    pub(super) hash: Option<u64>,
    pub(super) rows: Vec<Vec<Value>>,
}

/// `[instances]` (None when the file has none): a CSV instance list, read relative to `path`; no
/// column may repeat a key in `seen`.
pub(super) fn parse_instances(
    cx: &Ctx,
    inst_t: Option<&toml::Table>,
    path: &Path,
    seen: &[(String, &'static str)],
) -> Result<InstancesSection, SweepError> {
    let present = inst_t.is_some();
    let empty = toml::Table::new();
    let inst_t = inst_t.unwrap_or(&empty);
    let mut csv_keys: Vec<String> = Vec::new();
    let mut csv_hash: Option<u64> = None;
    let mut csv_rows: Vec<Vec<Value>> = Vec::new();
    for (k, v) in inst_t {
        match (k.as_str(), v) {
            ("csv", toml::Value::String(rel)) => {
                if let Some(name) = clashing_csv_name(rel) {
                    return Err(cx.err(
                        "instances",
                        Some(k),
                        format!(
                            "csv = \"{rel}\": the CSV is copied into the results folder under this name, where `{name}` is one of the results' own names ({}); rename the CSV (say plants.csv)",
                            crate::sweep::run::RESULT_NAMES.join(", ")
                        ),
                    ));
                }
                let p = path.parent().unwrap_or(Path::new(".")).join(rel);
                let (kk, rows) = read_instance_csv(&p)?;
                // The plan of a run must change when the list does (resume and merge check it).
                csv_hash = Some(crate::sweep::run::fnv1a(
                    &std::fs::read(&p).unwrap_or_default(),
                ));
                for key in &kk {
                    if let Some((_, s)) = seen.iter().find(|(s, _)| s == key) {
                        return Err(cx.err(
                            "instances",
                            Some(k),
                            format!("column `{key}` of {} is already set in [{s}]", p.display()),
                        ));
                    }
                }
                csv_keys = kk;
                csv_rows = rows;
            }
            _ => {
                return Err(cx.err(
                    "instances",
                    Some(k),
                    "expected csv = \"file.csv\" (relative to this sweep file)",
                ))
            }
        }
    }
    if csv_hash.is_none() && present {
        // Without its list the section would run the base instance alone.
        return Err(cx.err(
            "instances",
            None,
            "no csv: expected csv = \"file.csv\" (relative to this sweep file), or remove [instances]",
        ));
    }
    Ok(InstancesSection {
        keys: csv_keys,
        hash: csv_hash,
        rows: csv_rows,
    })
}

/// `[sweep] trajectories`: the instance ids whose trajectories are written, checked against the
/// instance count `total`.
pub(super) fn parse_trajectories(
    cx: &Ctx,
    traj_spec: Option<toml::Value>,
    total: usize,
) -> Result<Vec<usize>, SweepError> {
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
                    toml::Value::Integer(i) if i >= 0 && (i as usize) < total => {
                        ids.push(i as usize)
                    }
                    _ => {
                        return Err(cx.err(
                            "sweep",
                            Some("trajectories"),
                            format!("expected instance ids in 0..{total}, found {v}"),
                        ))
                    }
                }
            }
            ids.sort_unstable();
            ids.dedup();
            ids
        }
        Some(_) => {
            return Err(cx.err(
                "sweep",
                Some("trajectories"),
                "expected a list of instance ids or \"all\"",
            ))
        }
    };
    Ok(trajectories)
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
    v.as_table()?
        .keys()
        .map(|s| format!("{k}.{s}"))
        .find(|full| is_known(full))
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
        a.iter()
            .map(|x| {
                to_value(x).ok_or_else(|| {
                    cx.err(
                        "axes",
                        Some(key),
                        format!("values must be numbers, strings or booleans, found {x}"),
                    )
                })
            })
            .collect()
    };
    match v {
        toml::Value::Array(a) => list(a),
        toml::Value::Table(t) if t.len() == 1 => {
            let (kind, arg) = t.iter().next().unwrap();
            match (kind.as_str(), arg) {
                ("list", toml::Value::Array(a)) => list(a),
                ("linspace" | "logspace", toml::Value::Array(a)) if a.len() == 3 => {
                    let (Some(start), Some(stop)) = (number(&a[0]), number(&a[1])) else {
                        return Err(cx.err(
                            "axes",
                            Some(key),
                            format!(
                                "{kind} = [start, stop, count]: start and stop must be numbers"
                            ),
                        ));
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
                    let vals = if kind == "linspace" {
                        linspace(start, stop, count)
                    } else {
                        logspace(start, stop, count)
                    };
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
pub(crate) fn distribution(
    cx: &Ctx,
    section: &str,
    key: &str,
    v: &toml::Value,
) -> Result<Distribution, SweepError> {
    let expected = "expected { uniform = [min, max] }, { normal = [mean, std] }, { log_uniform = [min, max] } or { truncated_normal = [mean, std, min, max] }";
    let toml::Value::Table(t) = v else {
        return Err(cx.err(section, Some(key), expected));
    };
    if t.len() != 1 {
        return Err(cx.err(section, Some(key), expected));
    }
    let (kind, arg) = t.iter().next().unwrap();
    let nums: Option<Vec<f64>> = arg
        .as_array()
        .map(|a| a.iter().filter_map(number).collect::<Vec<_>>())
        .filter(|n| Some(n.len()) == arg.as_array().map(|a| a.len()));
    let d = match (kind.as_str(), nums.as_deref()) {
        ("uniform", Some(&[min, max])) => Distribution::Uniform { min, max },
        ("normal", Some(&[mean, std])) => Distribution::Normal { mean, std },
        ("log_uniform", Some(&[min, max])) => Distribution::LogUniform { min, max },
        ("truncated_normal", Some(&[mean, std, min, max])) => Distribution::TruncatedNormal {
            mean,
            std,
            min,
            max,
        },
        _ => return Err(cx.err(section, Some(key), expected)),
    };
    d.validate().map_err(|m| cx.err(section, Some(key), m.0))?;
    Ok(d)
}

/// The offsets of every `byte` in `bytes`, in order.
fn offsets_of(byte: u8, bytes: &[u8]) -> Vec<usize> {
    (0..bytes.len()).filter(|&i| bytes[i] == byte).collect()
}

/// The 1-based line of a quote that opens a field and is never closed, if any (quotes pair up:
/// `""` inside a quoted field is two of them).
fn unclosed_quote_line(bytes: &[u8]) -> Option<usize> {
    let mut open_at = None;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'"' {
            open_at = if open_at.is_some() { None } else { Some(i) };
        }
    }
    open_at.map(|i| bytes[..i].iter().filter(|&&c| c == b'\n').count() + 1)
}

/// The name in an `[instances] csv` path that its copy in a results folder would share with the
/// results (`metrics.csv`, `plan.txt`, `parts`, ...), which would overwrite it: the path's first
/// component, compared without case, for a path inside the sweep file's folder (the only kind
/// copied). A temporary of a result's name (`metrics.csv.tmp`) clashes too.
fn clashing_csv_name(rel: &str) -> Option<String> {
    let mut parts = Path::new(rel).components();
    let inside = Path::new(rel)
        .components()
        .all(|c| matches!(c, std::path::Component::Normal(_)));
    let first = parts.next()?.as_os_str().to_str()?.to_ascii_lowercase();
    let clashes = crate::sweep::run::RESULT_NAMES
        .iter()
        .any(|r| first == *r || first == format!("{r}.tmp"));
    (inside && clashes).then_some(first)
}

/// Reads an instance list: a header of parameter keys, one instance per row.
fn read_instance_csv(p: &Path) -> Result<(Vec<String>, Vec<Vec<Value>>), SweepError> {
    let file = p.display().to_string();
    let e = |line: Option<usize>, key: Option<String>, msg: String| SweepError {
        file: file.clone(),
        line,
        key,
        msg,
    };
    let bytes =
        crate::input::read_regular(p).map_err(|x| e(None, None, format!("cannot read: {x}")))?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|x| e(Some(1), None, x.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    if let Some((key, msg)) = csv_header_fault(&header) {
        return Err(e(Some(1), Some(key), msg));
    }
    // Line numbers from the bytes: the reader skips blank lines, and the position it gives (in
    // errors too) is where it started reading, before the blank lines it then skipped. The
    // newlines are found once; counting them again for each row was quadratic in the rows.
    let lines = CsvLines {
        bytes: &bytes,
        newlines: offsets_of(b'\n', &bytes),
    };
    if let Some(line) = unclosed_quote_line(&bytes) {
        // The reader would take the rest of the file as one field (`"5.0` read as 5.0).
        let msg = "a quote (\") that is never closed".to_string();
        return Err(e(Some(line), None, msg));
    }
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|x| {
            let msg = match x.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => format!("{len} fields, but the header has {expected_len}"),
                _ => x.to_string(),
            };
            e(lines.line_at(x.position()), None, msg)
        })?;
        let line = lines.line_at(rec.position()).unwrap_or(0);
        let mut row = Vec::with_capacity(header.len());
        for (h, field) in header.iter().zip(rec.iter()) {
            let v = csv_field(h, field).map_err(|msg| e(Some(line), Some(h.clone()), msg))?;
            row.push(v);
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(e(Some(1), None, "no instance rows after the header".into()));
    }
    Ok((header, rows))
}

/// The first fault of a CSV header, as its column and what is wrong: a column that is no
/// parameter key, or one that repeats.
fn csv_header_fault(header: &[String]) -> Option<(String, String)> {
    for (k, h) in header.iter().enumerate() {
        if !is_known(h) {
            return Some((h.clone(), format!("unknown column; {}", unknown_key_msg())));
        }
        if header[..k].contains(h) {
            return Some((
                h.clone(),
                format!("column `{h}` appears twice in the header; give each parameter once"),
            ));
        }
    }
    None
}

/// The bytes of a CSV and the offsets of its newlines, for the 1-based line of a record.
struct CsvLines<'a> {
    bytes: &'a [u8],
    newlines: Vec<usize>,
}

impl CsvLines<'_> {
    /// The line of the record that starts at `pos`: the first line at or after it that is not
    /// blank (the reader's position is before the blank lines it skipped).
    fn line_at(&self, pos: Option<&csv::Position>) -> Option<usize> {
        let bytes = self.bytes;
        pos.map(|pos| {
            let mut b = (pos.byte() as usize).min(bytes.len());
            while b < bytes.len() && (bytes[b] == b'\n' || bytes[b] == b'\r') {
                b += 1;
            }
            self.newlines.partition_point(|&at| at < b) + 1
        })
    }
}

/// The value of one CSV field in column `h`: `law` as text, `und` as a boolean (`true`/`1`,
/// `false`/`0`), `case` and the integer keys as integers, the rest as numbers; else what was
/// expected.
fn csv_field(h: &str, field: &str) -> Result<Value, String> {
    Ok(if h == "law" {
        Value::Text(field.to_string())
    } else if h == "und" {
        match field {
            "true" | "1" => Value::Bool(true),
            "false" | "0" => Value::Bool(false),
            _ => return Err(format!("expected true or false, found `{field}`")),
        }
    } else if h == "case" || keys::INTEGER_KEYS.contains(&h) {
        Value::Integer(
            field
                .parse()
                .map_err(|_| format!("expected an integer, found `{field}`"))?,
        )
    } else {
        Value::Number(
            field
                .parse()
                .map_err(|_| format!("expected a number, found `{field}`"))?,
        )
    })
}
