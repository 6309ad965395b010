//! `flexsweep check SWEEP.toml`: everything `run` would decide before it runs, without running the
//! sweep: the file is validated (the same parser and the same step planning as `run`), then the
//! instance count, the kernel, step and steps, the memory and disk it needs, and a wall-time
//! estimate on the backend `run` would pick, from a timed calibration run of a few of its instances.

use super::spec::SweepSpec;
use crate::engine::{Backend, Precision};
use crate::error::Result;
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::scheme::{prepare_rows, BatchSetup};
use std::time::Instant;

/// Instances of the calibration run (the first ones of the sweep).
pub const CALIBRATION_INSTANCES: usize = 64;

/// Steps of the calibration run at most: its first steps stand for the whole horizon, so that
/// `check` answers in seconds whatever the step count (a sweep of 10^7 steps per instance used to
/// be timed whole). The first steps hold the transient, where the stiff sub-steps are most
/// frequent, so the rate they give is, if anything, low and the estimate conservative.
pub const CALIBRATION_STEPS: u32 = 2000;

/// What `check` found.
#[derive(Debug, Clone)]
pub struct CheckReport {
    /// Instances the sweep runs.
    pub instances: usize,
    /// The batch setup `run` would use (kernel, step, steps, decimation).
    pub setup: BatchSetup,
    /// Trajectories the sweep writes.
    pub trajectories: usize,
    /// Bytes the sweep holds whatever its size: its CSV rows and Latin-hypercube permutations
    /// (instances are built per chunk, never held as a table).
    pub held_bytes: u64,
    /// Bytes of one chunk: its instances and kernel tables (parameters, state, metrics).
    pub batch_bytes: u64,
    /// Estimated bytes of metrics.csv and of the trajectory files.
    pub metrics_csv_bytes: u64,
    /// Estimated bytes of the trajectory files.
    pub trajectory_bytes: u64,
    /// Backend and precision the estimate is for, in words.
    pub backend: String,
    /// Measured instance-steps per second of the calibration run, and the estimate for the sweep, s.
    pub rate: f64,
    /// Estimated wall time of the sweep at that rate, s.
    pub estimate_s: f64,
}

/// Validates and sizes `spec` for `backend` in `precision` (the calibration run uses the backend;
/// `obs` is told why `auto` chose it).
pub fn check_sweep(
    spec: &SweepSpec,
    backend: &str,
    precision: Precision,
    obs: &dyn Observer,
) -> Result<CheckReport> {
    let n = spec.len();
    let setup = spec.setup;
    let be = Backend::open_for(backend, precision, true, obs)?;
    let bytes = precision.bytes() as u64;
    let per_instance_kernel = setup.instance_bytes(bytes);
    // One CSV row: id, every parameter column and metric, ~13 characters each.
    let columns =
        1 + spec.preset_columns.len() + super::keys::column_names().len() + Metrics::HEADER.len();
    let traj_rows = setup.traj_samples as u64;
    // Calibration: the first instances of the sweep over their first steps (a GPU pipeline is
    // compiled on a tiny run first so that the compile does not count).
    let k = n.min(CALIBRATION_INSTANCES);
    let rows: Vec<(u32, crate::params::Instance)> =
        (0..k).map(|i| (i as u32, spec.instance(i))).collect();
    let calibration = calibration_setup(&setup);
    let batch = prepare_rows(&rows, &calibration, &spec.numerics, &[]);
    if let Backend::Gpu(_) = be {
        let warm = prepare_rows(&rows[..1], &calibration, &spec.numerics, &[]);
        be.run_observed(&warm, precision, &|_| {}, obs)?;
    }
    let t = Instant::now();
    be.run_observed(&batch, precision, &|_| {}, obs)?;
    let wall = t.elapsed().as_secs_f64().max(1e-6);
    let rate = k as f64 * (calibration.steps as f64 + 1.0) / wall;
    // A calibration batch smaller than the lanes or workgroups of the backend underestimates its
    // rate; the estimate is then conservative.
    let estimate_s = n as f64 * (setup.steps as f64 + 1.0) / rate;
    Ok(CheckReport {
        instances: n,
        setup,
        trajectories: spec.trajectories.len(),
        held_bytes: spec.table.held_bytes(),
        batch_bytes: spec.batch_size.min(n) as u64
            * (per_instance_kernel + std::mem::size_of::<crate::params::Instance>() as u64),
        metrics_csv_bytes: n as u64 * columns as u64 * 13,
        trajectory_bytes: spec.trajectories.len() as u64 * traj_rows * 8 * 16,
        backend: format!("{} ({}), {}", be.name(), be.describe(), precision.name()),
        rate,
        estimate_s,
    })
}

/// The sweep's setup cut to its first [`CALIBRATION_STEPS`] steps, without trajectories.
fn calibration_setup(setup: &BatchSetup) -> BatchSetup {
    let steps = setup.steps.min(CALIBRATION_STEPS);
    BatchSetup {
        steps,
        residual_start: setup.residual_start.min(steps),
        traj_samples: 0,
        ..*setup
    }
}

fn human_bytes(b: u64) -> String {
    match b {
        b if b >= 1 << 30 => format!("{:.1} GiB", b as f64 / (1u64 << 30) as f64),
        b if b >= 1 << 20 => format!("{:.1} MiB", b as f64 / (1u64 << 20) as f64),
        b if b >= 1 << 10 => format!("{:.1} KiB", b as f64 / 1024.0),
        b => format!("{b} B"),
    }
}

fn human_seconds(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl CheckReport {
    /// The report as printed by `flexsweep check`.
    pub fn render(&self, spec: &SweepSpec) -> String {
        let s = &self.setup;
        let mut out = String::new();
        out.push_str(&format!(
            "{}: valid sweep `{}`\n",
            spec.path.display(),
            spec.name
        ));
        out.push_str(&format!("  instances        {}\n", self.instances));
        out.push_str(&format!("  kernel           {}\n", s.describe()));
        out.push_str(&format!(
            "  step             {} s x {} steps (horizon {} s)\n",
            crate::sweep::summary::plain(s.dt),
            s.steps,
            spec.numerics.horizon_s
        ));
        out.push_str(&format!(
            "  batches          {} of up to {} instances\n",
            self.instances.div_ceil(spec.batch_size.max(1)),
            spec.batch_size
        ));
        out.push_str(&format!("  trajectories     {}\n", self.trajectories));
        out.push_str(&format!(
            "  memory           sweep tables {} (CSV rows, Latin-hypercube strata), one chunk {} (instances, kernel tables); results stream to disk\n",
            human_bytes(self.held_bytes),
            human_bytes(self.batch_bytes)
        ));
        out.push_str(&format!(
            "  disk             metrics.csv ~{}, trajectories ~{}\n",
            human_bytes(self.metrics_csv_bytes),
            human_bytes(self.trajectory_bytes)
        ));
        out.push_str(&format!(
            "  estimated time   {} on {} (measured {:.2e} instance-steps/s on its first {} instances over their first {} steps)\n",
            human_seconds(self.estimate_s),
            self.backend,
            self.rate,
            self.instances.min(CALIBRATION_INSTANCES),
            self.setup.steps.min(CALIBRATION_STEPS)
        ));
        out
    }
}
