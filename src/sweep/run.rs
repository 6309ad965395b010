//! Running a sweep: batches written as they complete (atomic renames), resumable, shardable.
//!
//! Output folder:
//!
//! ```text
//! DIR/sweep.toml        the sweep file, copied
//! DIR/version.txt       the program version
//! DIR/plan.txt          what the results depend on (checked by --resume and merge)
//! DIR/parts/part-AAAAAAAAA-BBBBBBBBB-PLAN-SUM.csv  one completed chunk each: rows of the
//!                       shard's instances at positions A..B (exclusive) of its id list, the
//!                       hash of the plan they belong to, the checksum of the file
//! DIR/checksum.txt      the row count and checksum of metrics.csv (checked by merge)
//! DIR/trajectories/instance-N.csv
//! DIR/metrics.csv       every row, by instance id (assembled from the parts at the end)
//! DIR/summary.md
//! ```
//!
//! The step is planned over the whole sweep (all shards), so an instance's numbers do not depend
//! on the batch size, the chunking, the shard count or the thread count; only on the backend and
//! precision. Chunks are sized from the measured rate to about [`CHECKPOINT_S`] of work each (at
//! most `batch_size` instances), so an interruption loses at most that much whatever the batch
//! size; `--resume` runs the positions no part covers.

use super::keys;
use super::spec::SweepSpec;
use super::summary::write_summary;
use crate::engine::{Backend, Precision};
use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::output::{trajectory_csv, write_atomic, write_atomic_with};
use crate::scheme::prepare_rows;
use rayon::prelude::*;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// N of a plan's `shard K/N` value, when it reads as one.
fn shard_count(shard: &str) -> Option<usize> {
    shard.split_once('/').and_then(|(_, n)| n.parse().ok())
}

/// Refuses a `shard K/N` of `dir`'s plan with N above [`MAX_SHARDS`] (an edited plan.txt), before
/// anything counts its shards.
fn require_shard_bound(shard: &str, dir: &Path) -> Result<()> {
    match shard_count(shard) {
        Some(n) if n > MAX_SHARDS => Err(Error::refused(
            dir,
            format!(
                "{}: shard {shard}: a run has at most {MAX_SHARDS} shards",
                dir.join("plan.txt").display()
            ),
        )),
        _ => Ok(()),
    }
}

/// Refuses a merge that lacks a shard of the plan (`shards_seen`: the `K/N` of each folder
/// given), naming the first few missing; a plan of more than [`MAX_SHARDS`] shards (`first_dir`
/// holds one) is refused before any list is built.
fn require_every_shard(shards_seen: &[String], first_dir: &Path) -> Result<()> {
    let Some(n) = shards_seen.first().and_then(|s| shard_count(s)) else {
        return Ok(());
    };
    require_shard_bound(&shards_seen[0], first_dir)?;
    let given: std::collections::HashSet<&str> = shards_seen.iter().map(String::as_str).collect();
    let missing: Vec<String> = (1..=n)
        .map(|k| format!("{k}/{n}"))
        .filter(|k| !given.contains(k.as_str()))
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    const NAMED: usize = 10;
    let more = match missing.len().saturating_sub(NAMED) {
        0 => String::new(),
        m => format!(" and {m} more"),
    };
    Err(Error::Invalid(format!(
        "merge needs every shard of the run: missing {}{more} (given {})",
        missing[..missing.len().min(NAMED)].join(", "),
        shards_seen.join(", ")
    )))
}

/// Most shards a sweep/// Most shards a sweep may be split into (`--shard K/N`, N at most this): a merge opens every
/// shard's folder and names the missing ones, and a Slurm job array is far smaller.
pub const MAX_SHARDS: usize = 10_000;

/// Which share of the instances a run takes: instances with `id % count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based.
    pub index: usize,
    /// Number of shards N (of `K/N`).
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` (1-based K).
    pub fn parse(s: &str) -> Result<Self> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| Error::Invalid(format!("--shard `{s}`: expected K/N, e.g. 2/8")))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| Error::Invalid(format!("--shard `{s}`: K must be an integer")))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| Error::Invalid(format!("--shard `{s}`: N must be an integer")))?;
        if n == 0 || k == 0 || k > n {
            return Err(Error::Invalid(format!(
                "--shard `{s}`: expected 1 <= K <= N"
            )));
        }
        if n > MAX_SHARDS {
            return Err(Error::Invalid(format!(
                "--shard `{s}`: N must be at most {MAX_SHARDS} shards"
            )));
        }
        Ok(Self {
            index: k - 1,
            count: n,
        })
    }
    /// The whole sweep: shard 1 of 1.
    pub fn all() -> Self {
        Self { index: 0, count: 1 }
    }
}

/// The instance ids of one shard of `total`, by position: `index, index + count, ...`.
#[derive(Debug, Clone, Copy)]
struct ShardIds {
    len: usize,
    shard: Shard,
}

impl ShardIds {
    fn new(total: usize, shard: Shard) -> Self {
        let len = if total > shard.index {
            (total - shard.index - 1) / shard.count + 1
        } else {
            0
        };
        Self { len, shard }
    }
    fn len(&self) -> usize {
        self.len
    }
    /// The id at position `q < len`.
    fn at(&self, q: usize) -> usize {
        self.shard.index + q * self.shard.count
    }
    /// The position of instance `id`, when it is one of this shard's.
    fn position(&self, id: usize) -> Option<usize> {
        let q = id.checked_sub(self.shard.index)?;
        (q % self.shard.count == 0 && q / self.shard.count < self.len).then(|| q / self.shard.count)
    }
}

/// The first trajectory a part at positions `[a, b)` wrote that is not on disk: a part without
/// its trajectories is not done (a kill during `--overwrite`'s cleanup, or a user's deletion, left
/// it so, and trusting it lost the trajectory for good).
fn missing_trajectory(
    dir: &Path,
    trajectories: &[usize],
    ids: ShardIds,
    a: usize,
    b: usize,
) -> Option<usize> {
    trajectories.iter().copied().find(|&id| {
        ids.position(id).is_some_and(|q| q >= a && q < b)
            && !dir
                .join("trajectories")
                .join(format!("instance-{id}.csv"))
                .is_file()
    })
}

/// Options of one run.
pub struct RunOptions {
    /// The results folder (`DIR`).
    pub out: PathBuf,
    /// Backend choice: `auto`, `gpu`, `cpu` or `cpu-mirror`.
    pub backend: String,
    /// Kernel precision.
    pub precision: Precision,
    /// Continue the run already in `out` (its `plan.txt` must match).
    pub resume: bool,
    /// Start afresh: replace a run in `out`, or write into a folder flexsweep did not write.
    pub overwrite: bool,
    /// Which share of the instances this run takes.
    pub shard: Shard,
    /// No progress and no backend status line.
    pub quiet: bool,
}

/// Seconds of work per checkpointed chunk (the most an interruption loses).
pub const CHECKPOINT_S: f64 = 5.0;
/// Instances of the first chunk, before any rate is measured (at most `batch_size`).
const FIRST_CHUNK: usize = 64;

/// What a finished (or interrupted) run reports.
pub struct RunReport {
    /// Instances of this shard.
    pub instances: usize,
    /// Instances with results on disk at the end of this session (all of them unless interrupted).
    pub saved: usize,
    /// Whether a stop was asked for (SIGINT/SIGTERM) before every instance ran.
    pub interrupted: bool,
    /// Chunks run in this session.
    pub batches_run: usize,
    /// Chunks already on disk at the start (resumed, not run again).
    pub batches_skipped: usize,
    /// Wall time of this session, s.
    pub wall_s: f64,
    /// Name of the backend that ran.
    pub backend: String,
}

/// The header of `metrics.csv` of a sweep: `instance`, the presets the file sets (`case`, `und`),
/// every parameter, every metric.
pub fn header(spec: &SweepSpec) -> Vec<String> {
    let mut h = vec!["instance".to_string()];
    h.extend(spec.preset_columns.iter().map(|s| s.to_string()));
    h.extend(keys::column_names().into_iter().map(String::from));
    h.extend(Metrics::HEADER.iter().map(|s| s.to_string()));
    h
}

fn csv_line(fields: &[String]) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(fields).unwrap();
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

/// What the results depend on; a resumed run or a merge must match it.
fn plan_text(spec: &SweepSpec, o: &RunOptions, backend: &str) -> String {
    let csv = spec
        .csv_hash
        .map(|h| format!("instances-csv-hash {h:016x}\n"))
        .unwrap_or_default();
    csv + &format!(
        "flexsweep {}\nsweep-hash {:016x}\ninstances {}\nshard {}/{}\nbackend {}\nprecision {}\n",
        env!("CARGO_PKG_VERSION"),
        fnv1a(spec.text.as_bytes()),
        spec.len(),
        o.shard.index + 1,
        o.shard.count,
        backend,
        o.precision.name()
    )
}

/// Checks that the sweep file copy in `dir` (read as `spec`) is the one `dir/plan.txt` was
/// planned from: the same file, instance count and `[instances]` CSV. `simulate --from` checks
/// this, as `--resume` does, so an edited copy is refused rather than run.
pub fn check_plan(dir: &Path, spec: &SweepSpec) -> Result<()> {
    let plan_path = dir.join("plan.txt");
    let plan = crate::input::read_regular_to_string(&plan_path).map_err(|e| {
        Error::io("read", &plan_path)(e).context(format!(
            "{} is not the results folder of a run or a merge",
            dir.display()
        ))
    })?;
    let now = plan_text(
        spec,
        &RunOptions {
            out: dir.into(),
            backend: String::new(),
            precision: Precision::F64,
            resume: false,
            overwrite: false,
            shard: Shard::all(),
            quiet: true,
        },
        "",
    );
    let keys = ["sweep-hash ", "instances ", "instances-csv-hash "];
    let value = |text: &str, key: &str| text.lines().find(|l| l.starts_with(key)).map(String::from);
    for key in keys {
        if value(&plan, key) != value(&now, key) {
            return Err(Error::refused(
                dir,
                format!(
                    "{} does not match {}: `{}` was `{}` when the sweep ran, and is `{}` now (the sweep file copy or its [instances] CSV was edited); re-run the sweep, or restore them",
                    dir.join("sweep.toml").display(),
                    plan_path.display(),
                    key.trim(),
                    value(&plan, key).unwrap_or_default(),
                    value(&now, key).unwrap_or_default()
                ),
            ));
        }
    }
    Ok(())
}

/// Copies the `[instances]` CSV that `spec` reads beside its copy in `dir` (at the same relative
/// path), so that the results folder reads on its own when moved (`simulate --from`, `merge`).
/// A CSV named by an absolute path or one outside the sweep file's folder is not copied (the
/// plan's hash still tells whether it changed).
fn copy_instances_csv(spec: &SweepSpec, dir: &Path) -> Result<()> {
    let Some(rel) = instances_csv(&spec.text) else {
        return Ok(());
    };
    let inside = Path::new(&rel)
        .components()
        .all(|c| matches!(c, std::path::Component::Normal(_)));
    if !inside {
        return Ok(());
    }
    let from = spec.path.parent().unwrap_or(Path::new(".")).join(&rel);
    let bytes = crate::input::read_regular(&from).map_err(Error::io("read", &from))?;
    if Some(fnv1a(&bytes)) != spec.csv_hash {
        return Err(Error::Content {
            path: from,
            line: None,
            message: "changed since the sweep file was read".into(),
        });
    }
    let to = dir.join(&rel);
    if let Some(parent) = to.parent() {
        std::fs::create_dir_all(parent).map_err(Error::io("create", parent))?;
    }
    write_atomic(&to, &bytes).map_err(Error::io("write", &to))
}

/// The names a results folder's own files and folders have (lower case): an `[instances]` CSV
/// copied in under one of them would be overwritten by the results, so the sweep file refuses it.
pub const RESULT_NAMES: &[&str] = &[
    "metrics.csv",
    "summary.md",
    "plan.txt",
    CHECKSUM,
    "run.toml",
    "sweep.toml",
    "version.txt",
    crate::output::MARKER,
    crate::output::LOCK,
    "parts",
    "trajectories",
    "plots",
];

/// The `[instances] csv` path a sweep file's text names, if any.
fn instances_csv(text: &str) -> Option<String> {
    let doc: toml::Table = text.parse().ok()?;
    doc.get("instances")?.get("csv")?.as_str().map(String::from)
}

/// FNV-1a, 64 bit: a stable fingerprint of the sweep file.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = Fnv::new();
    h.update(bytes);
    h.0
}

/// FNV-1a, 64 bit, fed in pieces: the checksum of a part or of `metrics.csv`.
#[derive(Debug, Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn update(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
}

/// A completed chunk's file name, `part-A-B-P-C.csv`: the rows of positions `A..B` of the
/// shard's id list, `P` the hash of the plan they were computed under, `C` the checksum of the
/// file's bytes. The name proves the part's plan and content, and arrives with it in one rename.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct PartName {
    a: usize,
    b: usize,
    plan: u64,
    sum: u64,
}

impl PartName {
    fn parse(name: &str) -> Option<Self> {
        let fields: Vec<&str> = name
            .strip_prefix("part-")?
            .strip_suffix(".csv")?
            .split('-')
            .collect();
        let [a, b, plan, sum] = fields[..] else {
            return None;
        };
        let hex = |h: &str| (h.len() == 16).then(|| u64::from_str_radix(h, 16).ok())?;
        Some(Self {
            a: a.parse().ok()?,
            b: b.parse().ok()?,
            plan: hex(plan)?,
            sum: hex(sum)?,
        })
    }
    fn file(&self) -> String {
        format!(
            "part-{:09}-{:09}-{:016x}-{:016x}.csv",
            self.a, self.b, self.plan, self.sum
        )
    }
}

/// Whether `path` is a file `run` writes in `parts/`: a part of any plan or version
/// (`part-` hex fields `.csv`) or the temporary of one.
fn is_part_file(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    name.strip_suffix(".tmp")
        .unwrap_or(name)
        .strip_prefix("part-")
        .and_then(|s| s.strip_suffix(".csv"))
        .is_some_and(|s| {
            s.split('-')
                .all(|f| !f.is_empty() && f.bytes().all(|c| c.is_ascii_hexdigit()))
        })
}

/// Why part `path` cannot be used for positions `name.a..name.b` of `ids`, if it cannot: it
/// must hold one whole line per position, each starting with that position's instance id, and
/// bytes whose checksum is the one in its name.
fn part_fault(path: &Path, name: &PartName, ids: ShardIds) -> Option<String> {
    let f = match crate::input::open_regular(path) {
        Ok(f) => f,
        Err(e) => return Some(format!("cannot be read ({e})")),
    };
    let mut r = std::io::BufReader::with_capacity(1 << 20, f);
    let (mut sum, mut line, mut rows) = (Fnv::new(), Vec::new(), 0usize);
    loop {
        line.clear();
        match r.read_until(b'\n', &mut line) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) => return Some(format!("cannot be read ({e})")),
        }
        sum.update(&line);
        if line.last() != Some(&b'\n') {
            return Some(format!("its row {} is cut short", rows + 1));
        }
        let expected = name.a + rows;
        let id = line.split(|&c| c == b',').next().unwrap_or_default();
        if expected >= name.b || id != ids.at(expected).to_string().as_bytes() {
            return Some(format!(
                "its row {} is not instance {}",
                rows + 1,
                ids.at(expected.min(name.b - 1))
            ));
        }
        rows += 1;
    }
    if rows != name.b - name.a {
        return Some(format!("it holds {rows} rows of {}", name.b - name.a));
    }
    (sum.0 != name.sum).then(|| "its checksum does not match its name".into())
}

/// The parts in `parts` this plan can use, sorted by position. Anything else `run` wrote there
/// goes, saying why, so that its instances run again: a temporary a kill left, a part of another
/// plan or version, a part out of range, overlapping another, or whose rows, ids or checksum are
/// wrong.
fn usable_parts(
    parts: &Path,
    plan_hash: u64,
    ids: ShardIds,
    trajectories: &[usize],
    obs: &dyn Observer,
) -> Result<Vec<PartName>> {
    let dir = parts.parent().unwrap_or(parts);
    let mut named: Vec<(PartName, PathBuf)> = Vec::new();
    crate::output::remove_own_files(parts, |p| {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let why = match PartName::parse(name) {
            _ if !is_part_file(p) => return false,
            _ if name.ends_with(".tmp") => return true, // a chunk a kill cut: never counted
            None => "is of another flexsweep version".to_string(),
            Some(n) if n.plan != plan_hash => "belongs to another plan".into(),
            Some(n) if n.a >= n.b || n.b > ids.len() => "is out of this shard's range".into(),
            Some(n) => match part_fault(p, &n, ids).or_else(|| {
                missing_trajectory(dir, trajectories, ids, n.a, n.b)
                    .map(|id| format!("its trajectory instance-{id}.csv is missing"))
            }) {
                Some(why) => why,
                None => {
                    named.push((n, p.to_path_buf()));
                    return false;
                }
            },
        };
        obs.warn(&format!("{}: {why}; its instances run again", p.display()));
        true
    })?;
    named.sort();
    let mut usable = Vec::new();
    let mut next = 0;
    for (n, p) in named {
        if n.a < next {
            obs.warn(&format!(
                "{}: overlaps another part; its instances run again",
                p.display()
            ));
            std::fs::remove_file(&p).map_err(Error::io("remove", &p))?;
            continue;
        }
        next = n.b;
        usable.push(n);
    }
    Ok(usable)
}

/// What an earlier run wrote in `dir` goes before a fresh start: results, parts, figures, then
/// trajectories, so that a kill at any moment leaves parts only beside the plan they belong to
/// (`plan.txt` is replaced after this, by the new run's) and never parts without their
/// trajectories. Only flexsweep's own files go: parts by their names,
/// trajectories by name and header, the figures `plot` listed; the results (`metrics.csv`,
/// `summary.md`, ...) only in a folder `run` wrote (`ours`), elsewhere they are replaced.
fn start_afresh(dir: &Path, ours: bool) -> Result<()> {
    if ours {
        for f in [CHECKSUM, "metrics.csv", "summary.md", "run.toml"] {
            let p = dir.join(f);
            match std::fs::remove_file(&p) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(Error::io("remove", &p)(e))
                }
                _ => {}
            }
        }
    }
    // Parts before trajectories: a kill in between leaves trajectories without parts (run again),
    // never parts whose trajectories are gone.
    crate::output::remove_own_files(&dir.join("parts"), is_part_file)?;
    crate::plot::results::remove_figures(&dir.join("plots"))?;
    crate::output::remove_own_files(&dir.join("trajectories"), crate::output::is_trajectory_file)
}

/// The file beside `metrics.csv` that holds its row count and checksum, which `merge` checks.
pub const CHECKSUM: &str = "checksum.txt";

/// The line of [`CHECKSUM`] for a `metrics.csv` of `rows` rows with checksum `sum`.
fn checksum_text(rows: usize, sum: u64) -> String {
    format!("metrics.csv rows {rows} fnv1a {sum:016x}\n")
}

/// The row count and checksum [`CHECKSUM`] in `dir` records.
fn read_checksum(dir: &Path) -> Result<(usize, u64)> {
    let p = dir.join(CHECKSUM);
    let text = crate::input::read_regular_to_string(&p).map_err(|e| {
        Error::io("read", &p)(e).context(format!(
            "{} is not a finished run (its metrics.csv has no row count and checksum)",
            dir.display()
        ))
    })?;
    let fields: Vec<&str> = text.split_whitespace().collect();
    match fields[..] {
        ["metrics.csv", "rows", n, "fnv1a", h] => n
            .parse()
            .ok()
            .zip(u64::from_str_radix(h, 16).ok())
            .ok_or(()),
        _ => Err(()),
    }
    .map_err(|_| Error::Content {
        path: p.clone(),
        line: Some(1),
        message: "expected `metrics.csv rows N fnv1a HEX`".into(),
    })
}

/// A writer that passes bytes on and keeps their checksum.
struct Summing<'a> {
    inner: &'a mut dyn Write,
    sum: Fnv,
}

impl Write for Summing<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.sum.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Runs (or resumes) a sweep into `o.out`. `obs` is told which backend runs and, unless
/// `o.quiet`, the progress in instances.
pub fn run_sweep(spec: &SweepSpec, o: &RunOptions, obs: &dyn Observer) -> Result<RunReport> {
    let started = Instant::now();
    let be = Backend::open_for(&o.backend, o.precision, o.quiet, obs)?;
    let dir = &o.out;
    let parts = dir.join("parts");
    let plan = plan_text(spec, o, be.name());
    let _claim = open_run_dir(spec, o, &plan, &parts)?;
    let plan_hash = fnv1a(plan.as_bytes());

    // One step for the whole sweep, whatever the shard or batch.
    let setup = spec.setup;
    // The shard's instances by position: position q holds instance `shard.index + q shard.count`
    // (computed, not listed: a list of 10^7 ids is 80 MB for nothing).
    let ids = ShardIds::new(spec.len(), o.shard);
    // Positions of `ids` already on disk, each part checked before it is trusted.
    let on_disk: Vec<(usize, usize)> =
        usable_parts(&parts, plan_hash, ids, &spec.trajectories, obs)?
            .into_iter()
            .map(|n| (n.a, n.b))
            .collect();
    let missing = uncovered(&on_disk, ids.len());
    let done_before = ids.len() - missing.iter().map(|(a, b)| b - a).sum::<usize>();
    let progress = |done: f64| {
        if !o.quiet {
            obs.progress(done as u64);
        }
    };
    if !o.quiet {
        obs.progress_start(ids.len() as u64, done_before as u64);
    }
    let skipped = on_disk.len();
    if !spec.trajectories.is_empty() {
        std::fs::create_dir_all(dir.join("trajectories"))
            .map_err(Error::io("create", &dir.join("trajectories")))?;
    }
    let cx = ChunkRun {
        spec,
        o,
        be: &be,
        obs,
        parts: &parts,
        plan_hash,
        setup: &setup,
    };
    let (done, ran, interrupted) = run_missing(&cx, &missing, ids, done_before, &progress)?;
    if !o.quiet {
        obs.progress_finish();
    }
    if interrupted {
        return Ok(RunReport {
            instances: ids.len(),
            saved: done,
            interrupted: true,
            batches_run: ran,
            batches_skipped: skipped,
            wall_s: started.elapsed().as_secs_f64(),
            backend: be.name().into(),
        });
    }

    // Assemble metrics.csv from the parts, in position (= instance id) order, streamed part by
    // part to disk (the file of a large sweep is GBs; memory holds one part's copy buffer).
    let parts_now = usable_parts(&parts, plan_hash, ids, &spec.trajectories, obs)?;
    require_parts_cover(&parts, &parts_now, ids.len(), plan_hash)?;
    assemble_metrics(dir, spec, &parts, &parts_now, ids.len())?;
    let wall = started.elapsed().as_secs_f64();
    let context = session_context(&be, o, &setup, wall, (ran, skipped));
    write_summary(dir, &spec.name, &dir.join("metrics.csv"), &context)?;
    write_run_record(dir, spec, o, &be, &setup, wall)?;
    Ok(RunReport {
        instances: ids.len(),
        saved: ids.len(),
        interrupted: false,
        batches_run: ran,
        batches_skipped: skipped,
        wall_s: wall,
        backend: be.name().into(),
    })
}

/// Runs the positions `missing` in chunks of about [`CHECKPOINT_S`] of work each, until done
/// or interrupted; `done_before` were on disk. Returns the positions done, the chunks run and
/// whether an interrupt stopped it.
fn run_missing(
    cx: &ChunkRun,
    missing: &[(usize, usize)],
    ids: ShardIds,
    done_before: usize,
    progress: &(dyn Fn(f64) + Sync),
) -> Result<(usize, usize, bool)> {
    let mut done = done_before;
    let mut ran = 0;
    let mut chunk_len = FIRST_CHUNK.min(cx.spec.batch_size).max(1);
    let mut interrupted = false;
    'ranges: for &(a0, b0) in missing {
        let mut a = a0;
        while a < b0 {
            if crate::interrupt::requested() {
                interrupted = true;
                break 'ranges;
            }
            let b = (a + chunk_len).min(b0);
            let chunk: Vec<usize> = (a..b).map(|q| ids.at(q)).collect();
            let t_chunk = Instant::now();
            let n = chunk.len() as f64;
            let base = done as f64;
            run_chunk(cx, (a, b), &chunk, &|f| progress(base + f * n))?;
            done += chunk.len();
            ran += 1;
            progress(done as f64);
            // Next chunk: about CHECKPOINT_S of work at the rate just measured.
            let rate = n / t_chunk.elapsed().as_secs_f64().max(1e-3);
            chunk_len = ((rate * CHECKPOINT_S) as usize).clamp(1, cx.spec.batch_size.max(1));
            a = b;
        }
    }
    Ok((done, ran, interrupted))
}

/// summary.md's "Run:" context of this session: backend, precision, step, shard, wall time and
/// chunks (`ran` run, `skipped` resumed from disk).
fn session_context(
    be: &Backend,
    o: &RunOptions,
    setup: &crate::scheme::BatchSetup,
    wall: f64,
    (ran, skipped): (usize, usize),
) -> String {
    format!(
        "backend {} ({}), precision {}; step {:.4e} s x {} steps, {}; shard {}/{}; wall time of this session {:.2} s ({} chunks run, {} resumed from disk)",
        be.name(),
        be.describe(),
        o.precision.name(),
        setup.dt,
        setup.steps,
        setup.describe(),
        o.shard.index + 1,
        o.shard.count,
        wall,
        ran,
        skipped
    )
}

/// Claims `o.out` for a run of `plan` (a run already there only with `--resume` and the same
/// plan; else the folder starts afresh), then writes the sweep's copies and `plan.txt` into it.
/// Returns the claim, held for the run.
fn open_run_dir(
    spec: &SweepSpec,
    o: &RunOptions,
    plan: &str,
    parts: &Path,
) -> Result<crate::output::Claim> {
    let dir = &o.out;
    let plan_path = dir.join("plan.txt");
    let claim = crate::output::claim_out_dir(dir, "run", o.overwrite)?;
    let fresh = o.overwrite || !plan_path.exists();
    if !fresh {
        if !o.resume {
            return Err(Error::refused(
                dir,
                format!(
                    "{} already holds a run: add --resume to continue it, or choose another --out",
                    dir.display()
                ),
            ));
        }
        let old = crate::input::read_regular_to_string(&plan_path)
            .map_err(Error::io("read", &plan_path))?;
        if old != plan {
            return Err(Error::refused(
                dir,
                format!("cannot resume {}: it was started with a different sweep file, instance list, shard, backend or precision.\nthen:\n{old}now:\n{plan}", dir.display()),
            ));
        }
    } else {
        start_afresh(dir, claim.ours)?;
    }
    // The copies are written on a resume too (the plan says they are the same): a kill between
    // them and plan.txt must not leave another sweep's copy beside this plan's results.
    std::fs::create_dir_all(parts).map_err(Error::io("create", parts))?;
    write_atomic(&dir.join("sweep.toml"), spec.text.as_bytes())
        .map_err(Error::io("write", &dir.join("sweep.toml")))?;
    write_atomic(
        &dir.join("version.txt"),
        format!("flexsweep {}\n", env!("CARGO_PKG_VERSION")).as_bytes(),
    )
    .map_err(Error::io("write", &dir.join("version.txt")))?;
    copy_instances_csv(spec, dir)?;
    write_atomic(&plan_path, plan.as_bytes()).map_err(Error::io("write", &plan_path))?;
    Ok(claim)
}

/// The positions in `0..len` that no range of `on_disk` (sorted by start) covers, as ranges.
fn uncovered(on_disk: &[(usize, usize)], len: usize) -> Vec<(usize, usize)> {
    let mut missing: Vec<(usize, usize)> = Vec::new();
    let mut at = 0;
    for &(a, b) in on_disk {
        if a > at {
            missing.push((at, a));
        }
        at = at.max(b);
    }
    if at < len {
        missing.push((at, len));
    }
    missing
}

/// What every chunk of a run is run with.
struct ChunkRun<'a> {
    /// The sweep.
    spec: &'a SweepSpec,
    /// The run's options (its folder, precision).
    o: &'a RunOptions,
    /// The backend.
    be: &'a Backend,
    /// Where progress goes.
    obs: &'a dyn Observer,
    /// The folder of the part files.
    parts: &'a Path,
    /// The plan's hash, in every part's name.
    plan_hash: u64,
    /// The sweep's step plan.
    setup: &'a crate::scheme::BatchSetup,
}

/// Runs the instances `chunk` (positions `[a, b)`) and writes their trajectories, then their
/// part file: a chunk counts as done only once its part file exists.
fn run_chunk(
    cx: &ChunkRun,
    (a, b): (usize, usize),
    chunk: &[usize],
    progress: &(dyn Fn(f64) + Sync),
) -> Result<()> {
    let (spec, dir) = (cx.spec, &cx.o.out);
    let built = super::table::instances_of(&spec.table, chunk);
    let rows: Vec<(u32, crate::params::Instance)> = chunk
        .iter()
        .zip(&built)
        .map(|(&i, inst)| (i as u32, *inst))
        .collect();
    let capture: Vec<usize> = chunk
        .iter()
        .enumerate()
        .filter(|(_, i)| spec.trajectories.binary_search(i).is_ok())
        .map(|(k, _)| k)
        .collect();
    let batch = prepare_rows(&rows, cx.setup, &spec.numerics, &capture);
    let result = cx
        .be
        .run_observed(&batch, cx.o.precision, progress, cx.obs)
        .map_err(|e| {
            e.context(format!(
                "instances {}..={}",
                chunk[0],
                chunk[chunk.len() - 1]
            ))
        })?;
    // Trajectories first: a chunk counts as done only once its part file exists.
    for (slot, &k) in capture.iter().enumerate() {
        let id = chunk[k];
        let p = dir.join("trajectories").join(format!("instance-{id}.csv"));
        write_atomic(&p, &trajectory_csv(&result.trajectories[slot]))
            .map_err(Error::io("write", &p))?;
    }
    // Rows formatted in parallel (shortest round-trip floats are most of a part's cost),
    // joined in order.
    let lines: Vec<String> = chunk
        .par_iter()
        .enumerate()
        .map(|(k, &id)| {
            let mut fields = vec![id.to_string()];
            fields.extend(spec.preset_fields(id));
            fields.extend(keys::columns(&built[k]));
            fields.extend(result.metrics[k].fields());
            csv_line(&fields)
        })
        .collect();
    let text = lines.concat();
    let name = PartName {
        a,
        b,
        plan: cx.plan_hash,
        sum: fnv1a(text.as_bytes()),
    };
    let part = cx.parts.join(name.file());
    write_atomic(&part, text.as_bytes()).map_err(Error::io("write", &part))
}

/// Refuses parts that leave a gap in positions `0..len` (the run must be resumed).
fn require_parts_cover(
    parts: &Path,
    parts_now: &[PartName],
    len: usize,
    plan_hash: u64,
) -> Result<()> {
    let mut next = 0;
    for n in parts_now.iter().chain([&PartName {
        a: len,
        b: len,
        plan: plan_hash,
        sum: 0,
    }]) {
        if n.a != next {
            return Err(Error::Content {
                path: parts.to_path_buf(),
                line: None,
                message: format!(
                    "no results for instance positions {next}..{}; run again with --resume",
                    n.a
                ),
            });
        }
        next = n.b;
    }
    Ok(())
}

/// `DIR/metrics.csv` from the checked parts, in position (= instance id) order, streamed part by
/// part (the file of a large sweep is GBs; memory holds one copy buffer), then its row count and
/// checksum in [`CHECKSUM`]. The old checksum goes first, so a kill in between leaves a folder
/// that `merge` refuses and `--resume` completes.
fn assemble_metrics(
    dir: &Path,
    spec: &SweepSpec,
    parts: &Path,
    parts_now: &[PartName],
    rows: usize,
) -> Result<()> {
    let checksum = dir.join(CHECKSUM);
    match std::fs::remove_file(&checksum) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(Error::io("remove", &checksum)(e))
        }
        _ => {}
    }
    let metrics_path = dir.join("metrics.csv");
    // The part that could not be opened, if that is what failed (else the write failed).
    let mut unreadable: Option<PathBuf> = None;
    let mut sum = Fnv::new();
    write_atomic_with(&metrics_path, |w| {
        let mut w = Summing {
            inner: w,
            sum: Fnv::new(),
        };
        w.write_all(csv_line(&header(spec)).as_bytes())?;
        for n in parts_now {
            let p = parts.join(n.file());
            let mut f =
                crate::input::open_regular(&p).inspect_err(|_| unreadable = Some(p.clone()))?;
            std::io::copy(&mut f, &mut w)?;
        }
        sum = w.sum;
        Ok(())
    })
    .map_err(|e| match unreadable.take() {
        Some(p) => Error::io("read", p)(e),
        None => Error::io("write", &metrics_path)(e),
    })?;
    write_atomic(&checksum, checksum_text(rows, sum.0).as_bytes())
        .map_err(Error::io("write", &checksum))
}

/// The trajectory interval the kernel samples at: a whole number of steps, at least one (a
/// `sample_interval_s` below the step samples every step). The asked value where it is honoured
/// (to rounding), so that `run.toml` records the file's number then.
fn sample_interval_used(asked_s: f64, setup: &crate::scheme::BatchSetup) -> f64 {
    let used_s = setup.decimate as f64 * setup.dt;
    if (used_s - asked_s).abs() <= 1e-9 * asked_s {
        asked_s
    } else {
        used_s
    }
}

/// `DIR/run.toml`: how the results were computed, once per results folder, machine-readable
/// (`[run]`: program, backend, adapter, precision, shard; `[kernel]`: scheme, modes or elements,
/// step, steps, horizon; `[units]`: the unit of every column of metrics.csv and of the trajectory
/// files).
fn write_run_record(
    dir: &Path,
    spec: &SweepSpec,
    o: &RunOptions,
    be: &Backend,
    setup: &crate::scheme::BatchSetup,
    wall_s: f64,
) -> Result<()> {
    use toml::Value as V;
    let mut run = toml::Table::new();
    run.insert(
        "program".into(),
        V::String(format!("flexsweep {}", env!("CARGO_PKG_VERSION"))),
    );
    run.insert("sweep".into(), V::String(spec.name.clone()));
    run.insert("instances".into(), V::Integer(spec.len() as i64));
    run.insert(
        "shard".into(),
        V::String(format!("{}/{}", o.shard.index + 1, o.shard.count)),
    );
    run.insert("backend".into(), V::String(be.name().into()));
    run.insert("adapter".into(), V::String(be.describe()));
    run.insert("precision".into(), V::String(o.precision.name().into()));
    run.insert("wall_time_of_last_session_s".into(), V::Float(wall_s));
    let mut kernel = toml::Table::new();
    for (k, v) in setup.discretisation_columns() {
        if let Ok(n) = v.parse::<i64>() {
            kernel.insert(k.into(), V::Integer(n));
        } else if !v.is_empty() {
            kernel.insert(k.into(), V::String(v));
        }
    }
    kernel.insert("dt_s".into(), V::Float(setup.dt));
    kernel.insert("steps".into(), V::Integer(setup.steps as i64));
    kernel.insert("horizon_s".into(), V::Float(spec.numerics.horizon_s));
    kernel.insert(
        "sample_interval_s".into(),
        V::Float(sample_interval_used(spec.numerics.sample_interval_s, setup)),
    );
    let mut units = toml::Table::new();
    for (col, unit) in crate::metrics::COLUMN_UNITS
        .iter()
        .chain(super::keys::UNITS.iter())
    {
        units.insert((*col).into(), V::String((*unit).into()));
    }
    for (col, unit) in crate::scheme::layout::TRAJ_COLUMNS
        .iter()
        .zip(crate::scheme::layout::TRAJ_UNITS)
    {
        units.insert(format!("trajectory.{col}"), V::String(unit.into()));
    }
    let mut doc = toml::Table::new();
    doc.insert("run".into(), V::Table(run));
    doc.insert("kernel".into(), V::Table(kernel));
    doc.insert("units".into(), V::Table(units));
    let text = format!("# How these results were computed (flexsweep run). Units: SI; \"1\" = dimensionless, \"flag\" = 0/1.\n{}", toml::to_string(&doc).map_err(|e| Error::Invalid(e.to_string()))?);
    let p = dir.join("run.toml");
    write_atomic(&p, text.as_bytes()).map_err(Error::io("write", &p))
}

/// Joins shard folders into the folder an unsharded run would have written: `metrics.csv` rows
/// sorted by instance id (byte-identical to the unsharded file for the same backend and
/// precision), trajectories copied, the sweep file and version copied, a new summary.
///
/// Streams: each shard's `metrics.csv` is already in id order, so the rows are merged line by
/// line (memory holds one row per shard). Everything is checked in a first pass that writes
/// nothing (plans, headers, row order, every shard once, no instance twice, each shard's row
/// count against its plan and its `checksum.txt`, its checksum); only then is `out` claimed,
/// what an earlier merge wrote there removed, and the same merge written, with its own plan
/// (shard 1/1) and checksum.
pub fn merge(dirs: &[PathBuf], out: &Path, overwrite: bool) -> Result<usize> {
    if dirs.is_empty() {
        return Err(Error::Invalid(
            "merge needs at least one shard folder".into(),
        ));
    }
    // Never write into an input.
    for d in dirs {
        crate::output::refuse_out_into_input(out, d, "one of the shard folders being merged")?;
    }
    let sweep0 = read_text(&dirs[0].join("sweep.toml"))?;
    // The header this version writes for that sweep file; where the copy cannot be parsed on its
    // own (an instance CSV it names is not beside it), the first shard's header.
    let spec0 = crate::sweep::spec::parse(&sweep0, &dirs[0].join("sweep.toml")).ok();
    let head = match &spec0 {
        Some(sp) => csv_line(&header(sp)),
        None => first_line(&dirs[0].join("metrics.csv"))?,
    };
    let mut checks = ShardChecks {
        first: &dirs[0],
        sweep0: &sweep0,
        head: &head,
        shards_seen: Vec::new(),
        plan0: None,
        trajectory_files: Vec::new(),
    };
    for d in dirs {
        checks.check(d)?;
    }
    let (shards_seen, trajectory_files) = (checks.shards_seen, checks.trajectory_files);
    require_every_shard(&shards_seen, &dirs[0])?;
    // The check pass: the whole merge, written nowhere.
    let rows = merge_rows(dirs, &mut std::io::sink())?;
    let version0 = read_text(&dirs[0].join("version.txt"))?;
    let claim = crate::output::claim_out_dir(out, "merge", overwrite)?;
    if claim.ours {
        clear_merge(out)?;
    }
    copy_trajectories(out, &trajectory_files)?;
    let metrics_path = out.join("metrics.csv");
    let sum = write_merged_metrics(&metrics_path, &head, dirs)?;
    write_atomic(&out.join("sweep.toml"), sweep0.as_bytes())
        .map_err(Error::io("write", &out.join("sweep.toml")))?;
    write_atomic(&out.join("version.txt"), version0.as_bytes())
        .map_err(Error::io("write", &out.join("version.txt")))?;
    // The plan of the unsharded run this merge stands for.
    let plan: String = read_text(&dirs[0].join("plan.txt"))?
        .lines()
        .map(|l| match l.starts_with("shard ") {
            true => "shard 1/1\n".to_string(),
            false => format!("{l}\n"),
        })
        .collect();
    write_atomic(&out.join("plan.txt"), plan.as_bytes())
        .map_err(Error::io("write", &out.join("plan.txt")))?;
    if let Some(sp) = &spec0 {
        copy_instances_csv(sp, out)?;
    }
    let name = spec0.map(|s| s.name).unwrap_or_else(|| "sweep".into());
    write_summary(
        out,
        &name,
        &metrics_path,
        &format!(
            "merged from {} shard folders ({})",
            dirs.len(),
            shards_seen.join(", ")
        ),
    )?;
    let checksum = out.join(CHECKSUM);
    write_atomic(&checksum, checksum_text(rows, sum).as_bytes())
        .map_err(Error::io("write", &checksum))?;
    Ok(rows)
}

/// Reads a regular file's text, naming it in the error.
fn read_text(p: &Path) -> Result<String> {
    crate::input::read_regular_to_string(p).map_err(Error::io("read", &p))
}

/// The merge's check of its shard folders, one by one, against the first; what it gathers.
struct ShardChecks<'a> {
    /// The first shard folder.
    first: &'a Path,
    /// The first folder's sweep.toml.
    sweep0: &'a str,
    /// The metrics.csv header every shard must have.
    head: &'a str,
    /// The shards seen so far (`K/N`).
    shards_seen: Vec<String>,
    /// The first plan without its shard line, and its folder.
    plan0: Option<(String, PathBuf)>,
    /// Trajectory files to copy, once every shard has been checked: a refused merge writes
    /// nothing.
    trajectory_files: Vec<(PathBuf, std::ffi::OsString)>,
}

impl ShardChecks<'_> {
    /// Checks shard folder `d` (its sweep file, plan, shard, header and trajectories) and notes
    /// its shard and trajectory files.
    fn check(&mut self, d: &PathBuf) -> Result<()> {
        if read_text(&d.join("sweep.toml"))? != self.sweep0 {
            return Err(Error::refused(
                d,
                format!(
                    "{} was run from a different sweep file than {}",
                    d.display(),
                    self.first.display()
                ),
            ));
        }
        let plan = read_text(&d.join("plan.txt"))?;
        let shard = plan
            .lines()
            .find_map(|l| l.strip_prefix("shard "))
            .unwrap_or("?")
            .to_string();
        if self.shards_seen.contains(&shard) {
            return Err(Error::refused(
                d,
                format!("shard {shard} given twice ({})", d.display()),
            ));
        }
        // One plan: everything but the shard line must match the first folder's.
        let rest: String = plan
            .lines()
            .filter(|l| !l.starts_with("shard "))
            .map(|l| format!("{l}\n"))
            .collect();
        match &self.plan0 {
            None => self.plan0 = Some((rest, d.clone())),
            Some((p0, d0)) if *p0 != rest => {
                return Err(Error::refused(d, format!("{} and {} were run with different plans (sweep, version, backend or precision):\n{}:\n{p0}{}:\n{rest}", d0.display(), d.display(), d0.display(), d.display())))
            }
            _ => {}
        }
        require_shard_bound(&shard, d)?;
        self.shards_seen.push(shard);
        if plan_rows(&plan).is_none() {
            return Err(Error::Content {
                path: d.join("plan.txt"),
                line: None,
                message: "expected `instances N` and `shard K/N` lines".into(),
            });
        }
        if first_line(&d.join("metrics.csv"))? != self.head {
            return Err(Error::refused(
                d,
                format!(
                    "{}: metrics.csv header differs from this version's",
                    d.display()
                ),
            ));
        }
        if let Ok(entries) = std::fs::read_dir(d.join("trajectories")) {
            for e in entries.flatten() {
                // Checked here, before the output folder is claimed: a FIFO would block the
                // copy, a device grow it.
                crate::input::require_regular(&e.path()).map_err(Error::io("read", e.path()))?;
                self.trajectory_files.push((e.path(), e.file_name()));
            }
        }
        Ok(())
    }
}

/// Copies the shards' trajectory files into `out/trajectories`.
fn copy_trajectories(out: &Path, files: &[(PathBuf, std::ffi::OsString)]) -> Result<()> {
    if !files.is_empty() {
        std::fs::create_dir_all(out.join("trajectories"))
            .map_err(Error::io("create", &out.join("trajectories")))?;
    }
    for (from, file) in files {
        let to = out.join("trajectories").join(file);
        crate::input::require_regular(from)
            .and_then(|_| std::fs::copy(from, &to))
            .map_err(|source| Error::Copy {
                from: from.clone(),
                to: to.clone(),
                source,
            })?;
    }
    Ok(())
}

/// Writes the merged metrics.csv (`head`, then the shards' rows in id order) at `metrics_path`;
/// returns its checksum.
fn write_merged_metrics(metrics_path: &Path, head: &str, dirs: &[PathBuf]) -> Result<u64> {
    let mut failed: Option<Error> = None;
    let mut sum = Fnv::new();
    write_atomic_with(metrics_path, |w| {
        let mut w = Summing {
            inner: w,
            sum: Fnv::new(),
        };
        w.write_all(head.as_bytes())?;
        let merged = merge_rows(dirs, &mut w).map(|_| ()).map_err(|e| {
            failed = Some(e);
            std::io::Error::other("merge failed")
        });
        sum = w.sum;
        merged
    })
    .map_err(|e| {
        failed
            .take()
            .unwrap_or_else(|| Error::io("write", metrics_path)(e))
    })?;
    Ok(sum.0)
}

/// What an earlier merge wrote in `out` goes, its checksum first (a folder without one is not a
/// finished merge), so that nothing of another merge stays beside this one's results: its
/// trajectories (by name and header) and the figures `plot` drew there.
fn clear_merge(out: &Path) -> Result<()> {
    for f in [CHECKSUM, "metrics.csv", "summary.md", "plan.txt"] {
        let p = out.join(f);
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(Error::io("remove", &p)(e))
            }
            _ => {}
        }
    }
    crate::plot::results::remove_figures(&out.join("plots"))?;
    crate::output::remove_own_files(&out.join("trajectories"), crate::output::is_trajectory_file)
}

/// The rows a shard's `metrics.csv` must hold by its plan (`instances N`, `shard K/N`).
fn plan_rows(plan: &str) -> Option<usize> {
    let get = |key: &str| plan.lines().find_map(|l| l.strip_prefix(key));
    let total: usize = get("instances ")?.trim().parse().ok()?;
    let shard = Shard::parse(get("shard ")?.trim()).ok()?;
    Some(ShardIds::new(total, shard).len())
}

/// The first line of a file, its newline included (a `metrics.csv` header).
fn first_line(path: &Path) -> Result<String> {
    let f = crate::input::open_regular(path).map_err(Error::io("read", path))?;
    let mut line = String::new();
    std::io::BufReader::new(f)
        .read_line(&mut line)
        .map_err(Error::io("read", path))?;
    Ok(line)
}

/// One shard's `metrics.csv` rows after the header, read one at a time, with the id of the
/// current row; at its end, the rows read and their checksum are held against the shard's
/// `checksum.txt` and its plan.
struct ShardRows {
    path: PathBuf,
    reader: std::io::BufReader<std::fs::File>,
    /// The current row and its id (`None` once the file is read).
    head: Option<(usize, String)>,
    /// Rows read so far, and the checksum of the file's bytes read so far (header included).
    rows: usize,
    sum: Fnv,
    /// The rows and checksum `checksum.txt` records, and the rows the plan asks for.
    recorded: (usize, u64),
    planned: usize,
}

impl ShardRows {
    fn open(dir: &Path) -> Result<Self> {
        let path = dir.join("metrics.csv");
        let recorded = read_checksum(dir)?;
        let plan_path = dir.join("plan.txt");
        let plan = crate::input::read_regular_to_string(&plan_path)
            .map_err(Error::io("read", &plan_path))?;
        let planned = plan_rows(&plan).ok_or_else(|| Error::Content {
            path: plan_path.clone(),
            line: None,
            message: "expected `instances N` and `shard K/N` lines".into(),
        })?;
        let f = crate::input::open_regular(&path).map_err(Error::io("read", &path))?;
        let mut r = Self {
            path,
            reader: std::io::BufReader::with_capacity(1 << 20, f),
            head: None,
            rows: 0,
            sum: Fnv::new(),
            recorded,
            planned,
        };
        r.next_line()?; // the header, checked by the caller
        r.advance(None)?;
        Ok(r)
    }
    /// The next line with its line end, summed; `None` at the end of the file.
    fn next_line(&mut self) -> Result<Option<String>> {
        let mut line = Vec::new();
        let n = self
            .reader
            .read_until(b'\n', &mut line)
            .map_err(Error::io("read", &self.path))?;
        self.sum.update(&line);
        if n == 0 {
            return Ok(None);
        }
        if line.last() != Some(&b'\n') {
            return Err(self.fault(format!(
                "row {} is cut short (no line end): the file was cut",
                self.rows + 1
            )));
        }
        line.pop();
        String::from_utf8(line)
            .map(Some)
            .map_err(|_| self.fault(format!("row {} is not text", self.rows + 1)))
    }
    fn fault(&self, message: String) -> Error {
        Error::Content {
            path: self.path.clone(),
            line: None,
            message,
        }
    }
    /// Reads the next row; ids must increase within a shard (`metrics.csv` is in id order). At
    /// the end, the count and checksum must be the recorded ones and the count the plan's.
    fn advance(&mut self, previous: Option<usize>) -> Result<()> {
        let Some(l) = self.next_line()? else {
            self.head = None;
            return self.check_end();
        };
        self.rows += 1;
        let id: usize = l
            .split(',')
            .next()
            .and_then(|x| x.parse().ok())
            .ok_or_else(|| self.fault(format!("bad row `{}`", l.trim())))?;
        if previous.is_some_and(|p| id <= p) {
            return Err(self.fault(format!(
                "rows are not in instance order (instance {id} after {})",
                previous.unwrap_or_default()
            )));
        }
        self.head = Some((id, l));
        Ok(())
    }
    fn check_end(&self) -> Result<()> {
        let (rows, sum) = self.recorded;
        let again = "run that shard again with --resume to rebuild it from its parts";
        if self.rows != rows || self.rows != self.planned {
            return Err(self.fault(format!(
                "holds {} rows, but its {CHECKSUM} records {rows} and its plan {}: {again}",
                self.rows, self.planned
            )));
        }
        if self.sum.0 != sum {
            return Err(self.fault(format!(
                "its checksum differs from the one its {CHECKSUM} records (the file was changed): {again}"
            )));
        }
        Ok(())
    }
}

/// Merges the shards' rows by instance id into `w` (one line each), refusing an instance found
/// in two shards; returns the number of rows.
fn merge_rows(dirs: &[PathBuf], w: &mut dyn Write) -> Result<usize> {
    let mut shards: Vec<ShardRows> = dirs
        .iter()
        .map(|d| ShardRows::open(d))
        .collect::<Result<_>>()?;
    let mut rows = 0;
    let mut last: Option<usize> = None;
    // A linear scan of the shards' current rows per row: shard counts are small.
    while let Some(k) = (0..shards.len())
        .filter(|&k| shards[k].head.is_some())
        .min_by_key(|&k| shards[k].head.as_ref().map(|(id, _)| *id))
    {
        let (id, line) = shards[k].head.take().expect("the chosen shard has a row");
        if last == Some(id) {
            return Err(Error::Invalid(format!(
                "instance {id} appears in two shards"
            )));
        }
        w.write_all(line.as_bytes())
            .and_then(|_| w.write_all(b"\n"))
            .map_err(Error::io("write", "the merged metrics.csv"))?;
        rows += 1;
        last = Some(id);
        shards[k].advance(Some(id))?;
    }
    Ok(rows)
}
