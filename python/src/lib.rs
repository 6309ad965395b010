//! `flexsweep._flexsweep`: the Rust half of the Python package. Each function runs the same
//! library code as the command of the same name (the binary's `run`, `simulate`, `falsify`,
//! `margin`, `search`, `conform`), with the GIL released while the engine works, Python's Ctrl-C
//! turned into the library's stop request ([`interruptible`]), progress and messages passed to
//! Python callbacks ([`PyObserver`]) and the library's errors raised as the `FlexsweepError`
//! hierarchy ([`to_py`]). The typed, documented API is `python/flexsweep/__init__.py`; this
//! module's signatures are in `python/flexsweep/_flexsweep.pyi` (checked by a test).

use flexsweep::engine::Precision;
use flexsweep::observe::Observer;
use flexsweep::sweep::SweepSpec;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

create_exception!(
    _flexsweep,
    FlexsweepError,
    PyException,
    "Base of every error flexsweep raises."
);
create_exception!(
    _flexsweep,
    SpecError,
    FlexsweepError,
    "A sweep, search, falsification or margin file that cannot be used: `file:line: key ...`."
);
create_exception!(
    _flexsweep,
    ParameterError,
    FlexsweepError,
    "An invalid parameter or numerics value."
);
create_exception!(
    _flexsweep,
    RefusedError,
    FlexsweepError,
    "Work refused before it starts: a folder flexsweep did not write, a budget beyond the limits."
);
create_exception!(
    _flexsweep,
    BackendError,
    FlexsweepError,
    "The GPU backend could not be opened or failed."
);

/// The library's error as the Python exception of its kind, with the CLI's text.
fn to_py(e: flexsweep::Error) -> PyErr {
    use flexsweep::Error as E;
    let text = e.to_string();
    match e {
        E::Input(_) => SpecError::new_err(text),
        E::Gpu(_) => BackendError::new_err(text),
        E::Param(_) | E::Invalid(_) | E::Unknown { .. } | E::Scheme(_) => {
            ParameterError::new_err(text)
        }
        E::Refused { .. } => RefusedError::new_err(text),
        _ => FlexsweepError::new_err(text),
    }
}

/// A spec file's error (`file:line: key ...`) as [`SpecError`].
fn spec_err(e: flexsweep::sweep::SweepError) -> PyErr {
    SpecError::new_err(e.to_string())
}

fn precision(p: &str) -> PyResult<Precision> {
    Precision::parse(p).map_err(to_py)
}

/// Progress and messages to Python: `progress(done, total)` at most every 0.1 s (and at the
/// start and end), `log(kind, text)` for notes, warnings, status and result lines. Called from
/// the engine's threads, each call takes the GIL; an exception a callback raises is reported as
/// unraisable and the work goes on.
struct PyObserver {
    progress: Option<Py<PyAny>>,
    log: Option<Py<PyAny>>,
    total: AtomicU64,
    last: Mutex<Option<Instant>>,
}

impl PyObserver {
    fn new(progress: Option<Py<PyAny>>, log: Option<Py<PyAny>>) -> Self {
        Self {
            progress,
            log,
            total: AtomicU64::new(0),
            last: Mutex::new(None),
        }
    }

    fn say(&self, kind: &str, text: &str) {
        if let Some(cb) = &self.log {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (kind, text)) {
                    e.write_unraisable(py, None);
                }
            });
        }
    }

    fn tick(&self, done: u64, force: bool) {
        let Some(cb) = &self.progress else { return };
        let total = self.total.load(Ordering::Relaxed);
        {
            let mut last = self.last.lock().unwrap_or_else(|p| p.into_inner());
            let due = last.is_none_or(|t| t.elapsed() >= Duration::from_millis(100));
            if !(force || done >= total || due) {
                return;
            }
            *last = Some(Instant::now());
        }
        Python::attach(|py| {
            if let Err(e) = cb.call1(py, (done, total)) {
                e.write_unraisable(py, None);
            }
        });
    }
}

impl Observer for PyObserver {
    fn note(&self, text: &str) {
        self.say("note", text)
    }
    fn warn(&self, text: &str) {
        self.say("warning", text)
    }
    fn status(&self, text: &str) {
        self.say("status", text)
    }
    fn result(&self, text: &str) {
        self.say("result", text)
    }
    fn progress_start(&self, total: u64, done: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.tick(done, true)
    }
    fn progress(&self, done: u64) {
        self.tick(done, false)
    }
    fn progress_finish(&self) {
        let total = self.total.load(Ordering::Relaxed);
        self.tick(total, true)
    }
}

/// Runs `work` on a worker thread with the GIL released. The calling (main) thread polls Python's
/// signal handlers every 25 ms: on Ctrl-C it asks the library to stop after the work in flight
/// (`run` saves its chunks; the others finish), waits for it, and raises the `KeyboardInterrupt`.
fn interruptible<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    flexsweep::interrupt::clear();
    let mut pending: Option<PyErr> = None;
    let joined = py.detach(|| {
        std::thread::scope(|s| {
            let h = s.spawn(work);
            while !h.is_finished() {
                std::thread::sleep(Duration::from_millis(25));
                if pending.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        flexsweep::interrupt::request();
                        pending = Some(e);
                    }
                }
            }
            h.join()
        })
    });
    flexsweep::interrupt::clear();
    let out = joined.map_err(|_| PyRuntimeError::new_err("flexsweep: the engine panicked"))?;
    match pending {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

/// A sweep spec from a path (`is_path`) or TOML text named `label` in messages.
fn load_sweep(source: &str, is_path: bool, label: &str) -> PyResult<SweepSpec> {
    if is_path {
        flexsweep::sweep::load(Path::new(source)).map_err(spec_err)
    } else {
        flexsweep::sweep::spec::parse(source, Path::new(label)).map_err(spec_err)
    }
}

/// `flexsweep run`: runs the sweep into `out` (resuming a run there, as `run --resume`).
#[pyfunction]
#[pyo3(signature = (source, is_path, label, out, backend="auto", precision="f64", progress=None, log=None))]
#[allow(clippy::too_many_arguments, reason = "the Python keyword arguments")]
fn run_sweep<'py>(
    py: Python<'py>,
    source: &str,
    is_path: bool,
    label: &str,
    out: PathBuf,
    backend: &str,
    precision: &str,
    progress: Option<Py<PyAny>>,
    log: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = load_sweep(source, is_path, label)?;
    let resume = out.join("plan.txt").is_file();
    let opts = flexsweep::sweep::RunOptions {
        out,
        backend: backend.to_string(),
        precision: self::precision(precision)?,
        resume,
        overwrite: false,
        shard: flexsweep::sweep::Shard { index: 0, count: 1 },
        quiet: false,
    };
    let obs = PyObserver::new(progress, log);
    let r =
        interruptible(py, || flexsweep::sweep::run_sweep(&spec, &opts, &obs))?.map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("instances", r.instances)?;
    d.set_item("saved", r.saved)?;
    d.set_item("resumed", resume)?;
    d.set_item("backend", r.backend)?;
    d.set_item("wall_s", r.wall_s)?;
    Ok(d)
}

/// The unit of a column of a results table: a metric's, a parameter's, or none.
fn unit_of(column: &str) -> &'static str {
    let bare = column.strip_prefix("worst_").unwrap_or(column);
    flexsweep::metrics::registry::metric(bare)
        .map(|m| m.unit)
        .or_else(|| flexsweep::sweep::registry::param(column).map(|p| p.unit))
        .unwrap_or("")
}

/// A CSV results table as columns: `(names, data, units)`. A column of integers is an int64
/// array; one whose every non-empty cell is a number a float64 array (empty cells NaN); any other is `(codes, categories)`, int32
/// codes into its distinct values, so that no column builds a Python object per row.
#[pyfunction]
fn read_table<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Vec<String>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let (names, cells) = py
        .detach(|| read_columns(&path))
        .map_err(FlexsweepError::new_err)?;
    let data = PyDict::new(py);
    let units = PyDict::new(py);
    for (name, col) in names.iter().zip(cells) {
        units.set_item(name, unit_of(name))?;
        match col {
            Column::Integers(v) => data.set_item(name, PyArray1::from_vec(py, v))?,
            Column::Numbers(v) => data.set_item(name, PyArray1::from_vec(py, v))?,
            Column::Text(codes, cats) => {
                data.set_item(name, (PyArray1::from_vec(py, codes), cats))?
            }
        }
    }
    Ok((names, data, units))
}

enum Column {
    Integers(Vec<i64>),
    Numbers(Vec<f64>),
    Text(Vec<i32>, Vec<String>),
}

fn read_columns(path: &Path) -> Result<(Vec<String>, Vec<Column>), String> {
    use rayon::prelude::*;
    let at = |e: csv::Error| format!("{}: {e}", path.display());
    let mut r = csv::Reader::from_path(path).map_err(at)?;
    let names: Vec<String> = r.headers().map_err(at)?.iter().map(String::from).collect();
    let records: Vec<csv::ByteRecord> = r.byte_records().collect::<Result<_, _>>().map_err(at)?;
    // Column by column, in parallel: the cells as bytes, typed once the whole column is seen.
    let cols = (0..names.len())
        .into_par_iter()
        .map(|k| {
            let cells: Vec<&[u8]> = records
                .iter()
                .map(|rec| rec.get(k).unwrap_or(b""))
                .collect();
            to_column(&cells)
        })
        .collect();
    Ok((names, cols))
}

fn to_column(cells: &[&[u8]]) -> Column {
    fn text(c: &[u8]) -> &str {
        std::str::from_utf8(c).unwrap_or("")
    }
    // Integers as written (ids, counts, flags): no empty cell, no point or exponent.
    let ints: Option<Vec<i64>> = cells.iter().map(|c| text(c).parse::<i64>().ok()).collect();
    if let Some(v) = ints.filter(|v| !v.is_empty()) {
        return Column::Integers(v);
    }
    let nums: Option<Vec<f64>> = cells
        .iter()
        .map(|c| {
            if c.is_empty() {
                Some(f64::NAN)
            } else {
                text(c).parse::<f64>().ok()
            }
        })
        .collect();
    if let Some(v) = nums {
        return Column::Numbers(v);
    }
    // Codes in order of first appearance; a map, so that many distinct values stay linear.
    let mut index: std::collections::HashMap<&[u8], i32> = std::collections::HashMap::new();
    let mut cats: Vec<String> = Vec::new();
    let codes = cells
        .iter()
        .map(|c| {
            *index.entry(c).or_insert_with(|| {
                cats.push(text(c).to_string());
                (cats.len() - 1) as i32
            })
        })
        .collect();
    Column::Text(codes, cats)
}

/// The metrics of a run as `{key: value or None}` and `{key: metrics.csv field}`.
fn metrics_dicts<'py>(
    py: Python<'py>,
    m: &flexsweep::metrics::Metrics,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let (values, fields) = (PyDict::new(py), PyDict::new(py));
    for d in flexsweep::metrics::registry::METRICS {
        values.set_item(d.key, (d.value)(m))?;
        fields.set_item(d.key, d.field(m))?;
    }
    Ok((values, fields))
}

/// `flexsweep simulate`: the one instance of a sweep spec (`source`, TOML text) on `tier`.
#[pyfunction]
#[pyo3(signature = (source, label, tier="kernel", backend="auto", precision="f64", truth_elements=None))]
fn simulate<'py>(
    py: Python<'py>,
    source: &str,
    label: &str,
    tier: &str,
    backend: &str,
    precision: &str,
    truth_elements: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = load_sweep(source, false, label)?;
    if spec.len() != 1 {
        return Err(ParameterError::new_err(format!(
            "simulate runs one instance; the parameters give {}",
            spec.len()
        )));
    }
    let inst = spec.instance(0);
    let numerics = spec.numerics;
    let run = || -> flexsweep::Result<(flexsweep::metrics::Metrics, Vec<[f64; 8]>)> {
        match tier {
            "truth" => {
                let opts = flexsweep::truth::TruthOptions {
                    elements: truth_elements.unwrap_or(flexsweep::truth::TRUTH_ELEMENTS),
                    ..Default::default()
                };
                let r = flexsweep::truth::simulate_truth(&inst, &numerics, &opts, 0)?;
                Ok((r.metrics, r.trajectory))
            }
            "kernel" => flexsweep::engine::simulate_kernel(&inst, &numerics, backend, precision)
                .map(|(m, t, _)| (m, t)),
            other => Err(flexsweep::Error::Invalid(format!(
                "tier `{other}`: expected `kernel` or `truth`"
            ))),
        }
    };
    let (metrics, traj) = interruptible(py, run)?.map_err(to_py)?;
    let n = flexsweep::output::trajectory_len(&traj);
    let flat: Vec<f64> = traj[..n].iter().flatten().copied().collect();
    let d = PyDict::new(py);
    d.set_item("trajectory", PyArray1::from_vec(py, flat).reshape([n, 8])?)?;
    d.set_item("columns", flexsweep::scheme::layout::TRAJ_COLUMNS.to_vec())?;
    d.set_item("units", flexsweep::scheme::layout::TRAJ_UNITS.to_vec())?;
    let (values, fields) = metrics_dicts(py, &metrics)?;
    d.set_item("metrics", values)?;
    d.set_item("metrics_fields", fields)?;
    Ok(d)
}

/// A point of a box as `{key: value}`.
fn point_dict<'py>(
    py: Python<'py>,
    keys: &[String],
    point: &[f64],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, x) in keys.iter().zip(point) {
        d.set_item(k, x)?;
    }
    Ok(d)
}

/// `flexsweep falsify`: the worst case of fixed gains over the spec's box, into `out`.
#[pyfunction]
#[pyo3(signature = (path, out, backend="auto", precision="f64", budget=None, overwrite=false, progress=None, log=None))]
#[allow(clippy::too_many_arguments, reason = "the Python keyword arguments")]
fn falsify<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    backend: &str,
    precision: &str,
    budget: Option<usize>,
    overwrite: bool,
    progress: Option<Py<PyAny>>,
    log: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut spec = flexsweep::falsify::load_falsify(&path).map_err(spec_err)?;
    if let Some(b) = budget {
        spec.budget = b;
    }
    let p = self::precision(precision)?;
    let obs = PyObserver::new(progress, log);
    let r = interruptible(py, || {
        flexsweep::falsify::falsify_to(&spec, &out, backend, p, overwrite, &obs)
    })?
    .map_err(to_py)?;
    let keys: Vec<String> = spec.axes.iter().map(|a| a.key.clone()).collect();
    let w = &r.evaluations[r.worst];
    let d = PyDict::new(py);
    d.set_item("objective", spec.objective.name())?;
    d.set_item("worst_objective", w.objective)?;
    d.set_item("worst_point", point_dict(py, &keys, &w.point)?)?;
    d.set_item("falsify_runs", r.falsify_runs)?;
    d.set_item("mc_runs", r.mc_runs)?;
    d.set_item(
        "worst_mc_objective",
        r.worst_mc.map(|j| r.evaluations[j].objective),
    )?;
    d.set_item("truth_objective", r.truth.map(|t| spec.objective.of(&t)))?;
    Ok(d)
}

/// A margin's bracket as `{"label", "method", "s_lo", "s_hi"}`.
fn margin_dict<'py>(
    py: Python<'py>,
    spec: &flexsweep::margin::MarginSpec,
    m: &flexsweep::margin::Margin,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("label", flexsweep::margin::label(spec, m.scope))?;
    d.set_item("method", m.method)?;
    d.set_item("s_lo", m.bracket.s_lo)?;
    d.set_item("s_hi", m.bracket.s_hi)?;
    Ok(d)
}

/// `flexsweep margin`: how far the spec's box can grow before a plant in it violates, into `out`.
#[pyfunction]
#[pyo3(signature = (path, out, backend="auto", precision="f64", budget=None, overwrite=false, progress=None, log=None))]
#[allow(clippy::too_many_arguments, reason = "the Python keyword arguments")]
fn margin<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    backend: &str,
    precision: &str,
    budget: Option<usize>,
    overwrite: bool,
    progress: Option<Py<PyAny>>,
    log: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut spec = flexsweep::margin::load_margin(&path).map_err(spec_err)?;
    if let Some(b) = budget {
        spec.falsify.budget = b;
    }
    let p = self::precision(precision)?;
    let obs = PyObserver::new(progress, log);
    let r = interruptible(py, || {
        flexsweep::margin::margin_to(&spec, &out, backend, p, overwrite, &obs)
    })?
    .map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("nominal", r.nominal)?;
    d.set_item("joint", margin_dict(py, &spec, &r.joint)?)?;
    match &r.joint_mc {
        Some(m) => d.set_item("joint_mc", margin_dict(py, &spec, m)?)?,
        None => d.set_item("joint_mc", py.None())?,
    }
    let params = PyList::empty(py);
    for m in &r.parameters {
        params.append(margin_dict(py, &spec, m)?)?;
    }
    d.set_item("parameters", params)?;
    Ok(d)
}

/// `flexsweep search`: robust gains over the spec's uncertainty set, into `out`.
#[pyfunction]
#[pyo3(signature = (path, out, backend="auto", precision="f64", overwrite=false, generations=None, population=None, samples=None, defend=None, progress=None, log=None))]
#[allow(clippy::too_many_arguments, reason = "the Python keyword arguments")]
fn search<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    backend: &str,
    precision: &str,
    overwrite: bool,
    generations: Option<usize>,
    population: Option<usize>,
    samples: Option<usize>,
    defend: Option<usize>,
    progress: Option<Py<PyAny>>,
    log: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let over = flexsweep::search::SearchOverrides {
        generations,
        population,
        samples,
        defend,
    };
    let spec = flexsweep::search::load_search_with(&path, &over).map_err(spec_err)?;
    let p = self::precision(precision)?;
    flexsweep::search::refuse_beyond_limits(&spec).map_err(to_py)?;
    let obs = PyObserver::new(progress, log);
    let r = interruptible(py, || {
        let _claim = flexsweep::output::claim_out_dir(&out, "search", overwrite)?;
        flexsweep::search::run_search(&spec, &out, backend, p, false, &obs)
    })?
    .map_err(to_py)?;
    let gains: Vec<String> = spec.gains.iter().map(|g| g.key.clone()).collect();
    let keys: Vec<String> = spec.uncertain.iter().map(|(k, _)| k.clone()).collect();
    let d = PyDict::new(py);
    match &r.best {
        Some(b) => d.set_item("best", point_dict(py, &gains, &b.gains)?)?,
        None => d.set_item("best", py.None())?,
    }
    d.set_item("instance_runs", r.instance_runs)?;
    match &r.verification {
        Some(v) => {
            let vd = PyDict::new(py);
            vd.set_item("samples", v.samples)?;
            vd.set_item("inside", v.inside)?;
            vd.set_item("worst_max_e_over_rho", v.worst_max_e_over_rho)?;
            vd.set_item("worst_settling_time_s", v.worst_settling_time_s)?;
            d.set_item("verification", vd)?;
        }
        None => d.set_item("verification", py.None())?,
    }
    match &r.falsified_worst {
        Some(w) => {
            let wd = PyDict::new(py);
            wd.set_item("point", point_dict(py, &keys, &w.point)?)?;
            wd.set_item("max_e_over_rho", w.max_e_over_rho)?;
            wd.set_item("truth_max_e_over_rho", w.truth.map(|t| t.max_e_over_rho))?;
            wd.set_item("runs", w.runs)?;
            d.set_item("falsified_worst", wd)?;
        }
        None => d.set_item("falsified_worst", py.None())?,
    }
    Ok(d)
}

/// The elastic natural frequencies (rad/s) of the plant of a one-instance spec, `count` of them.
#[pyfunction]
#[pyo3(signature = (source, label, count=5))]
fn modes<'py>(
    py: Python<'py>,
    source: &str,
    label: &str,
    count: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let max = flexsweep::scheme::modal::MAX_MODES;
    if !(1..=max).contains(&count) {
        return Err(ParameterError::new_err(format!(
            "count {count}: must be in 1..={max}"
        )));
    }
    let spec = load_sweep(source, false, label)?;
    let plant = spec.instance(0).plant;
    Ok(PyArray1::from_vec(
        py,
        flexsweep::scheme::modal::modes::elastic_frequencies(&plant, count),
    ))
}

/// `flexsweep conform`: random instances on the GPU and on the CPU mirror, compared.
#[pyfunction]
#[pyo3(signature = (instances=64, seed=1, precision="f64", horizon_s=20.0, log=None))]
fn conform<'py>(
    py: Python<'py>,
    instances: usize,
    seed: u64,
    precision: &str,
    horizon_s: f64,
    log: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use flexsweep::params::KernelScheme;
    if instances == 0 || horizon_s.is_nan() || horizon_s <= 0.0 {
        return Err(ParameterError::new_err(
            "conform needs at least 1 instance and a positive horizon_s",
        ));
    }
    let p = self::precision(precision)?;
    flexsweep::conform::refuse_beyond_memory(instances, KernelScheme::Modal, horizon_s)
        .map_err(to_py)?;
    let obs = PyObserver::new(None, log);
    let r = interruptible(py, || {
        let (gpu, _) = flexsweep::engine::Backend::open("gpu")?;
        flexsweep::conform::run_conformance(
            &gpu,
            KernelScheme::Modal,
            instances,
            seed,
            p,
            horizon_s,
            &obs,
        )
    })?
    .map_err(to_py)?;
    let rows = PyList::empty(py);
    for q in &r.quantities {
        let row = PyDict::new(py);
        row.set_item("output", q.output)?;
        row.set_item("quantity", &q.quantity)?;
        row.set_item("max_abs", q.max_abs)?;
        row.set_item("max_rel", q.max_rel)?;
        row.set_item("tol_abs", q.tolerance.abs)?;
        row.set_item("tol_rel", q.tolerance.rel)?;
        row.set_item("compared", q.compared)?;
        row.set_item("failures", q.failures)?;
        row.set_item("ill_conditioned", q.ill_conditioned)?;
        rows.append(row)?;
    }
    let d = PyDict::new(py);
    d.set_item("passed", r.passed())?;
    d.set_item("kernel", &r.kernel)?;
    d.set_item("precision", r.precision.name())?;
    d.set_item("instances", r.instances)?;
    d.set_item("quantities", rows)?;
    Ok(d)
}

/// A Python value as TOML: dicts become tables, lists arrays; bool, int, float and str as they
/// are (`key` names the place in messages).
fn to_toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| SpecError::new_err(format!("`{key}`: table keys must be strings")))?;
            let inner = to_toml_value(&x, &k)?;
            t.insert(k, inner);
        }
        return Ok(toml::Value::Table(t));
    }
    if let Ok(seq) = v.try_iter() {
        let items: PyResult<Vec<toml::Value>> = seq.map(|x| to_toml_value(&x?, key)).collect();
        return Ok(toml::Value::Array(items?));
    }
    Err(SpecError::new_err(format!(
        "`{key}`: a {} is no TOML value (use bool, int, float, str, list or dict)",
        v.get_type().name()?
    )))
}

/// A dict (of sections, as in a TOML spec file) as TOML text.
#[pyfunction]
fn to_toml(spec: &Bound<'_, PyAny>) -> PyResult<String> {
    match to_toml_value(spec, "spec")? {
        toml::Value::Table(t) => {
            toml::to_string(&t).map_err(|e| SpecError::new_err(format!("spec: {e}")))
        }
        _ => Err(SpecError::new_err("spec: expected a dict of sections")),
    }
}

/// The engine's version.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _flexsweep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("FlexsweepError", py.get_type::<FlexsweepError>())?;
    m.add("SpecError", py.get_type::<SpecError>())?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("RefusedError", py.get_type::<RefusedError>())?;
    m.add("BackendError", py.get_type::<BackendError>())?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(read_table, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(falsify, m)?)?;
    m.add_function(wrap_pyfunction!(margin, m)?)?;
    m.add_function(wrap_pyfunction!(search, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(conform, m)?)?;
    m.add_function(wrap_pyfunction!(to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}
