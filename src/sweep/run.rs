//! Running a sweep: batches written as they complete (atomic renames), resumable, shardable.
//!
//! Output folder:
//!
//! ```text
//! DIR/sweep.toml        the sweep file, copied
//! DIR/version.txt       the program version
//! DIR/plan.txt          what the results depend on (checked by --resume and merge)
//! DIR/parts/part-AAAAAAAAA-BBBBBBBBB.csv  one completed chunk each: rows of the shard's
//!                       instances at positions A..B (exclusive) of its id list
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

/// FNV-1a, 64 bit: a stable fingerprint of the sweep file.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// The position ranges `(A, B)` of the completed parts in `parts` (`part-A-B.csv`), sorted.
fn part_ranges(parts: &Path) -> Result<Vec<(usize, usize)>> {
    let mut r: Vec<(usize, usize)> = std::fs::read_dir(parts)
        .map_err(Error::io("read", &parts))?
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let (a, b) = name
                .strip_prefix("part-")?
                .strip_suffix(".csv")?
                .split_once('-')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        })
        .collect();
    r.sort_unstable();
    Ok(r)
}

/// One writer per results folder: `DIR/.lock` holds the writer's process id while it runs. A
/// second run on the same folder fails at once, naming the folder and the process; a lock left by
/// a process that no longer exists (killed) is taken over.
struct RunLock {
    path: PathBuf,
}

impl RunLock {
    fn take(dir: &Path) -> Result<Self> {
        let path = dir.join(".lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    let _ = writeln!(f, "{}", std::process::id());
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid: Option<u32> = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|t| t.trim().parse().ok());
                    let alive = pid.is_some_and(|p| {
                        Path::new(&format!("/proc/{p}")).exists()
                            || !Path::new("/proc/self").exists()
                    });
                    if alive {
                        return Err(Error::refused(
                            dir,
                            format!(
                                "{} is being written by another flexsweep run (process {}); wait for it, or remove {} if that process is gone",
                                dir.display(),
                                pid.unwrap(),
                                path.display()
                            ),
                        ));
                    }
                    let _ = std::fs::remove_file(&path); // stale: its process is gone
                }
                Err(e) => return Err(Error::io("create", &path)(e)),
            }
        }
        Err(Error::refused(
            &path,
            format!("cannot take the lock {}", path.display()),
        ))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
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
    let plan_path = dir.join("plan.txt");
    crate::output::claim_out_dir(dir, "run", o.overwrite)?;
    let _lock = RunLock::take(dir)?;
    if o.overwrite && plan_path.exists() {
        // Start afresh: the previous run's results go.
        for f in ["plan.txt", "metrics.csv", "summary.md"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let _ = std::fs::remove_dir_all(&parts);
        let _ = std::fs::remove_dir_all(dir.join("trajectories"));
    }
    if plan_path.exists() {
        if !o.resume {
            return Err(Error::refused(
                dir,
                format!(
                    "{} already holds a run: add --resume to continue it, or choose another --out",
                    dir.display()
                ),
            ));
        }
        let old = std::fs::read_to_string(&plan_path).map_err(Error::io("read", &plan_path))?;
        if old != plan {
            return Err(Error::refused(
                dir,
                format!("cannot resume {}: it was started with a different sweep file, instance list, shard, backend or precision.\nthen:\n{old}now:\n{plan}", dir.display()),
            ));
        }
    } else {
        std::fs::create_dir_all(&parts).map_err(Error::io("create", &parts))?;
        write_atomic(&dir.join("sweep.toml"), spec.text.as_bytes())
            .map_err(Error::io("write", &dir.join("sweep.toml")))?;
        write_atomic(
            &dir.join("version.txt"),
            format!("flexsweep {}\n", env!("CARGO_PKG_VERSION")).as_bytes(),
        )
        .map_err(Error::io("write", &dir.join("version.txt")))?;
        write_atomic(&plan_path, plan.as_bytes()).map_err(Error::io("write", &plan_path))?;
    }
    std::fs::create_dir_all(&parts).map_err(Error::io("create", &parts))?;

    // One step for the whole sweep, whatever the shard or batch.
    let setup = spec.setup;
    if let Some(note) = super::check::delay_limited_note(spec) {
        obs.note(&format!("{note} ({} steps)", setup.steps));
    }
    // The shard's instances by position: position q holds instance `shard.index + q shard.count`
    // (computed, not listed: a list of 10^7 ids is 80 MB for nothing).
    let ids = ShardIds::new(spec.len(), o.shard);
    let part_path = |a: usize, b: usize| parts.join(format!("part-{a:09}-{b:09}.csv"));
    // Positions of `ids` already on disk, from the part names.
    let on_disk: Vec<(usize, usize)> = part_ranges(&parts)?
        .into_iter()
        .filter(|&(a, b)| a < b && b <= ids.len())
        .collect();
    // The positions no part covers.
    let mut missing: Vec<(usize, usize)> = Vec::new();
    let mut at = 0;
    for &(a, b) in &on_disk {
        if a > at {
            missing.push((at, a));
        }
        at = at.max(b);
    }
    if at < ids.len() {
        missing.push((at, ids.len()));
    }
    let done_before = ids.len() - missing.iter().map(|(a, b)| b - a).sum::<usize>();
    let progress = |done: f64| {
        if !o.quiet {
            obs.progress(done as u64);
        }
    };
    if !o.quiet {
        obs.progress_start(ids.len() as u64, done_before as u64);
    }
    let mut done = done_before;
    let (mut ran, skipped) = (0, on_disk.len());
    if !spec.trajectories.is_empty() {
        std::fs::create_dir_all(dir.join("trajectories"))
            .map_err(Error::io("create", &dir.join("trajectories")))?;
    }
    let mut chunk_len = FIRST_CHUNK.min(spec.batch_size).max(1);
    let mut interrupted = false;
    'ranges: for &(a0, b0) in &missing {
        let mut a = a0;
        while a < b0 {
            if crate::interrupt::requested() {
                interrupted = true;
                break 'ranges;
            }
            let b = (a + chunk_len).min(b0);
            let chunk: Vec<usize> = (a..b).map(|q| ids.at(q)).collect();
            let t_chunk = Instant::now();
            let built = super::table::instances_of(&spec.table, &chunk);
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
            let batch = prepare_rows(&rows, &setup, &spec.numerics, &capture);
            let n = chunk.len() as f64;
            let result = be
                .run_observed(&batch, o.precision, &|f| progress(done as f64 + f * n), obs)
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
            write_atomic(&part_path(a, b), text.as_bytes())
                .map_err(Error::io("write", &part_path(a, b)))?;
            done += chunk.len();
            ran += 1;
            progress(done as f64);
            // Next chunk: about CHECKPOINT_S of work at the rate just measured.
            let rate = n / t_chunk.elapsed().as_secs_f64().max(1e-3);
            chunk_len = ((rate * CHECKPOINT_S) as usize).clamp(1, spec.batch_size.max(1));
            a = b;
        }
    }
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
    let parts_now: Vec<(usize, usize)> = part_ranges(&parts)?
        .into_iter()
        .filter(|&(_, b)| b <= ids.len())
        .collect();
    let mut next = 0;
    for &(a, b) in &parts_now {
        if a != next {
            return Err(Error::Content {
                path: parts.clone(),
                line: None,
                message: format!(
                    "no results for instance positions {next}..{a}; run again with --resume"
                ),
            });
        }
        next = b;
    }
    if next != ids.len() {
        return Err(Error::Content {
            path: parts.clone(),
            line: None,
            message: format!(
                "no results for instance positions {next}..{}; run again with --resume",
                ids.len()
            ),
        });
    }
    let metrics_path = dir.join("metrics.csv");
    // The part that could not be opened, if that is what failed (else the write failed).
    let mut unreadable: Option<PathBuf> = None;
    write_atomic_with(&metrics_path, |w| {
        w.write_all(csv_line(&header(spec)).as_bytes())?;
        for &(a, b) in &parts_now {
            let p = part_path(a, b);
            let mut f = std::fs::File::open(&p).inspect_err(|_| unreadable = Some(p.clone()))?;
            std::io::copy(&mut f, w)?;
        }
        Ok(())
    })
    .map_err(|e| match unreadable.take() {
        Some(p) => Error::io("read", p)(e),
        None => Error::io("write", &metrics_path)(e),
    })?;
    let wall = started.elapsed().as_secs_f64();
    let context = format!(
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
    );
    write_summary(dir, &spec.name, &metrics_path, &context)?;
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
/// nothing (plans, headers, row order, every shard once, no instance twice); only then is `out`
/// claimed and the same merge written.
pub fn merge(dirs: &[PathBuf], out: &Path, overwrite: bool) -> Result<usize> {
    if dirs.is_empty() {
        return Err(Error::Invalid(
            "merge needs at least one shard folder".into(),
        ));
    }
    // Never write into an input.
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    if let Some(d) = dirs.iter().find(|d| canon(d) == canon(out)) {
        return Err(Error::refused(
            out,
            format!(
                "--out {} is one of the shard folders being merged ({}): choose a new folder",
                out.display(),
                d.display()
            ),
        ));
    }
    let read = |p: &Path| std::fs::read_to_string(p).map_err(Error::io("read", &p));
    let sweep0 = read(&dirs[0].join("sweep.toml"))?;
    // The header this version writes for that sweep file; where the copy cannot be parsed on its
    // own (an instance CSV it names is not beside it), the first shard's header.
    let spec0 = crate::sweep::spec::parse(&sweep0, &dirs[0].join("sweep.toml")).ok();
    let head = match &spec0 {
        Some(sp) => csv_line(&header(sp)),
        None => first_line(&dirs[0].join("metrics.csv"))?,
    };
    let mut shards_seen = Vec::new();
    let mut plan0: Option<(String, PathBuf)> = None;
    // Trajectory files to copy, once every shard has been checked: a refused merge writes nothing.
    let mut trajectory_files: Vec<(PathBuf, std::ffi::OsString)> = Vec::new();
    for d in dirs {
        if read(&d.join("sweep.toml"))? != sweep0 {
            return Err(Error::refused(
                d,
                format!(
                    "{} was run from a different sweep file than {}",
                    d.display(),
                    dirs[0].display()
                ),
            ));
        }
        let plan = read(&d.join("plan.txt"))?;
        let shard = plan
            .lines()
            .find_map(|l| l.strip_prefix("shard "))
            .unwrap_or("?")
            .to_string();
        if shards_seen.contains(&shard) {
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
        match &plan0 {
            None => plan0 = Some((rest, d.clone())),
            Some((p0, d0)) if *p0 != rest => {
                return Err(Error::refused(d, format!("{} and {} were run with different plans (sweep, version, backend or precision):\n{}:\n{p0}{}:\n{rest}", d0.display(), d.display(), d0.display(), d.display())))
            }
            _ => {}
        }
        shards_seen.push(shard);
        if first_line(&d.join("metrics.csv"))? != head {
            return Err(Error::refused(
                d,
                format!(
                    "{}: metrics.csv header differs from this version's",
                    d.display()
                ),
            ));
        }
        if let Ok(entries) = std::fs::read_dir(d.join("trajectories")) {
            trajectory_files.extend(entries.flatten().map(|e| (e.path(), e.file_name())));
        }
    }
    // Every shard of the plan, each once.
    let count: Option<usize> = shards_seen
        .first()
        .and_then(|s| s.split_once('/'))
        .and_then(|(_, n)| n.parse().ok());
    if let Some(n) = count {
        let missing: Vec<String> = (1..=n)
            .map(|k| format!("{k}/{n}"))
            .filter(|k| !shards_seen.contains(k))
            .collect();
        if !missing.is_empty() {
            return Err(Error::Invalid(format!(
                "merge needs every shard of the run: missing {} (given {})",
                missing.join(", "),
                shards_seen.join(", ")
            )));
        }
    }
    // The check pass: the whole merge, written nowhere.
    let rows = merge_rows(dirs, &mut std::io::sink())?;
    crate::output::claim_out_dir(out, "merge", overwrite)?;
    std::fs::create_dir_all(out).map_err(Error::io("create", &out))?;
    if !trajectory_files.is_empty() {
        std::fs::create_dir_all(out.join("trajectories"))
            .map_err(Error::io("create", &out.join("trajectories")))?;
    }
    for (from, file) in &trajectory_files {
        let to = out.join("trajectories").join(file);
        std::fs::copy(from, &to).map_err(|source| Error::Copy {
            from: from.clone(),
            to: to.clone(),
            source,
        })?;
    }
    let metrics_path = out.join("metrics.csv");
    let mut failed: Option<Error> = None;
    write_atomic_with(&metrics_path, |w| {
        w.write_all(head.as_bytes())?;
        merge_rows(dirs, w).map(|_| ()).map_err(|e| {
            failed = Some(e);
            std::io::Error::other("merge failed")
        })
    })
    .map_err(|e| {
        failed
            .take()
            .unwrap_or_else(|| Error::io("write", &metrics_path)(e))
    })?;
    write_atomic(&out.join("sweep.toml"), sweep0.as_bytes())
        .map_err(Error::io("write", &out.join("sweep.toml")))?;
    write_atomic(
        &out.join("version.txt"),
        read(&dirs[0].join("version.txt"))?.as_bytes(),
    )
    .map_err(Error::io("write", &out.join("version.txt")))?;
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
    Ok(rows)
}

/// The first line of a file, its newline included (a `metrics.csv` header).
fn first_line(path: &Path) -> Result<String> {
    let f = std::fs::File::open(path).map_err(Error::io("read", path))?;
    let mut line = String::new();
    std::io::BufReader::new(f)
        .read_line(&mut line)
        .map_err(Error::io("read", path))?;
    Ok(line)
}

/// One shard's `metrics.csv` rows after the header, read one at a time, with the id of the current row.
struct ShardRows {
    path: PathBuf,
    lines: std::io::Lines<std::io::BufReader<std::fs::File>>,
    /// The current row and its id (`None` once the file is read).
    head: Option<(usize, String)>,
}

impl ShardRows {
    fn open(dir: &Path) -> Result<Self> {
        let path = dir.join("metrics.csv");
        let f = std::fs::File::open(&path).map_err(Error::io("read", &path))?;
        let mut lines = std::io::BufReader::with_capacity(1 << 20, f).lines();
        lines.next(); // the header, checked by the caller
        let mut r = Self {
            path,
            lines,
            head: None,
        };
        r.advance(None)?;
        Ok(r)
    }
    /// Reads the next row; ids must increase within a shard (`metrics.csv` is in id order).
    fn advance(&mut self, previous: Option<usize>) -> Result<()> {
        self.head = match self.lines.next() {
            None => None,
            Some(l) => {
                let l = l.map_err(Error::io("read", &self.path))?;
                let id: usize = l
                    .split(',')
                    .next()
                    .and_then(|x| x.parse().ok())
                    .ok_or_else(|| Error::Content {
                        path: self.path.clone(),
                        line: None,
                        message: format!("bad row `{}`", l.trim()),
                    })?;
                if previous.is_some_and(|p| id <= p) {
                    return Err(Error::Content {
                        path: self.path.clone(),
                        line: None,
                        message: format!(
                            "rows are not in instance order (instance {id} after {})",
                            previous.unwrap()
                        ),
                    });
                }
                Some((id, l))
            }
        };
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
