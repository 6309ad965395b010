//! The paper's eight runs: their definitions ([`PaperCase`]), the options of a paper run, and the
//! batch that computes them with the deformation fields of the runs without UND.

use crate::engine::{Backend, Precision};
use crate::error::Result;
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::params::{Instance, Numerics};
use crate::plot::trajectory::Trajectory;
use crate::scheme::field::{capture_field, Field};
use crate::scheme::{prepare_batch, BatchSetup};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One of the paper's eight runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperCase {
    /// Gain case, 1 or 2.
    pub case: u32,
    /// `ppc` (the proposed law) or `pid`.
    pub law: &'static str,
    /// With the paper's UND (uncertain plant, sensor noise, torque delay).
    pub und: bool,
}

impl PaperCase {
    /// The eight runs, read from `sweeps/paper.toml` (compiled in) through the sweep loader, in
    /// its order: case, then law (ppc, pid), then UND (without, with), the last fastest. The file
    /// is the one definition of the paper's runs: `flexsweep run sweeps/paper.toml` and
    /// `flexsweep paper` run the same eight.
    pub fn all() -> Vec<PaperCase> {
        static CASES: std::sync::OnceLock<Vec<PaperCase>> = std::sync::OnceLock::new();
        CASES
            .get_or_init(|| {
                let spec = crate::sweep::spec::parse(
                    include_str!("../../sweeps/paper.toml"),
                    Path::new("sweeps/paper.toml"),
                )
                .expect("sweeps/paper.toml is a valid sweep file (tests/sweep.rs loads it)");
                (0..spec.len())
                    .map(|id| {
                        let preset = spec.preset(id);
                        PaperCase {
                            case: preset.case as u32,
                            law: spec.instance(id).law.name(),
                            und: preset.und,
                        }
                    })
                    .collect()
            })
            .clone()
    }

    /// The run's [`Instance`]: the paper preset of its case and law, with or without UND.
    pub fn instance(&self) -> Instance {
        Instance::paper(self.case, self.law, self.und).expect("paper presets exist")
    }

    /// File-name form: `case1-ppc-nominal`, `case2-pid-und`.
    pub fn slug(&self) -> String {
        format!(
            "case{}-{}-{}",
            self.case,
            self.law,
            if self.und { "und" } else { "nominal" }
        )
    }

    /// `proposed` or `PID`.
    pub fn law_name(&self) -> &'static str {
        if self.law == "ppc" {
            "proposed"
        } else {
            "PID"
        }
    }

    /// `case 1, proposed, without UND`.
    pub fn describe(&self) -> String {
        format!(
            "case {}, {}, {} UND",
            self.case,
            self.law_name(),
            if self.und { "with" } else { "without" }
        )
    }

    /// Index of (case, law, und) in [`PaperCase::all`].
    pub fn index(case: u32, law: &str, und: bool) -> usize {
        PaperCase::all()
            .iter()
            .position(|c| c.case == case && c.law == law && c.und == und)
            .expect("a paper case")
    }
}

/// Options of [`run_paper`](super::run_paper).
#[derive(Debug, Clone)]
pub struct PaperOptions {
    /// Output directory.
    pub out: PathBuf,
    /// `auto`, `gpu` or `cpu`.
    pub backend: String,
    /// Kernel precision (default f64).
    pub precision: Precision,
    /// The paper's: `Numerics::default()` (200 s, modal kernel, automatic step, samples every 0.1 s).
    pub numerics: Numerics,
    /// Spacing of the deformation field's samples, s (rounded to a multiple of the trajectory's).
    pub field_interval_s: f64,
    /// Write into `out` even when it holds files flexsweep did not write there (default false).
    pub overwrite: bool,
}

impl PaperOptions {
    /// The paper's defaults, writing into `out`: backend `auto`, f64, `Numerics::default()`,
    /// a field sample every 0.5 s, no overwrite.
    pub fn new(out: &Path) -> Self {
        Self {
            out: out.to_path_buf(),
            backend: "auto".into(),
            precision: Precision::F64,
            numerics: Numerics::default(),
            field_interval_s: 0.5,
            overwrite: false,
        }
    }
}

/// The computed runs.
#[derive(Debug, Clone)]
pub struct PaperRun {
    /// The eight runs, in [`PaperCase::all`] order.
    pub cases: Vec<PaperCase>,
    /// Each run's metrics, in the order of `cases`.
    pub metrics: Vec<Metrics>,
    /// Each run's captured trajectory, in the order of `cases`.
    pub trajectories: Vec<Trajectory>,
    /// Deformation fields of the runs without UND: (index into `cases`, field).
    pub fields: Vec<(usize, Field)>,
    /// The batch's setup (step, grid, decimation).
    pub setup: BatchSetup,
    /// The numerics the runs used.
    pub numerics: Numerics,
    /// `gpu` or `cpu`, and the adapter or thread count.
    pub backend: String,
    /// The adapter (GPU) or the CPU's thread count, as [`Backend::describe`] gives it.
    pub adapter: String,
    /// Kernel precision of the batch.
    pub precision: Precision,
    /// Wall time of the batch, s.
    pub wall_s: f64,
}

/// Runs the eight cases (one batch, trajectories captured) and the four deformation fields.
pub fn simulate_paper(o: &PaperOptions, obs: &dyn Observer) -> Result<PaperRun> {
    let cases = PaperCase::all();
    let rows: Vec<(u32, Instance)> = cases
        .iter()
        .enumerate()
        .map(|(k, c)| (k as u32, c.instance()))
        .collect();
    let capture: Vec<usize> = (0..rows.len()).collect();
    let batch = prepare_batch(&rows, &o.numerics, &capture)?;
    let be = Backend::open_for(&o.backend, o.precision, true, obs)?;
    obs.status(&format!(
        "paper: 8 runs on the {} backend ({}), precision {}",
        be.name(),
        be.describe(),
        o.precision.name()
    ));
    let start = Instant::now();
    let result = be.run_observed(&batch, o.precision, &|_| {}, obs)?;
    let wall_s = start.elapsed().as_secs_f64();
    let setup = batch.setup;
    let m = ((o.field_interval_s / o.numerics.sample_interval_s).round() as u32).max(1);
    let every = setup.decimate * m;
    let fields = cases
        .iter()
        .enumerate()
        .filter(|(_, c)| !c.und)
        .map(|(k, c)| (k, capture_field(&batch, k, &c.instance().plant, every)))
        .collect();
    Ok(PaperRun {
        cases,
        metrics: result.metrics,
        trajectories: result.trajectories,
        fields,
        setup,
        numerics: o.numerics,
        backend: be.name().to_string(),
        adapter: be.describe(),
        precision: o.precision,
        wall_s,
    })
}
