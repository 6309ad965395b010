//! `flexsweep paper`: the paper's eight runs (DESIGN.md §3: cases 1 and 2, proposed law and PID,
//! without and with UND), its figures 3-12, and its four claims decided from the computed numbers.
//!
//! The eight runs go through the kernel tier as one batch on the chosen backend (GPU when there is
//! an adapter), all eight trajectories captured. The GPU reads back no nodal state, so the beam's
//! deformation `w(x, t)` (Figs. 7 and 12) is recomputed for the four runs without UND by the f64 CPU
//! mirror of the same scheme ([`crate::scheme::field`]), and checked against the batch's tip
//! trajectory.
//!
//! Output folder:
//!
//! ```text
//! DIR/metrics.csv              one row per run: case, law, und, the `simulate` metric columns, context
//! DIR/trajectories/SLUG.csv    t, theta, omega, e, rho, w_tip, tau, f every 0.1 s (SLUG: case1-ppc-nominal, ...)
//! DIR/fields/caseC-LAW.csv     w(x, t) at every node, every 0.5 s (runs without UND)
//! DIR/figures/figNN-*.png|svg  the paper's figures 3-12
//! DIR/claims.csv               every check of every claim: its number, rule and verdict
//! DIR/report.md                the claims with their deciding numbers and PASS/FAIL, the figures
//! ```
//!
//! The module's files follow the data flow: `runs` (the eight runs and their batch), `claims` (the
//! four claims decided from the computed numbers), `figures` (the paper's figures 3-12) and
//! `report` (`claims.csv` and `report.md`); this file writes the output folder.

mod claims;
mod figures;
mod report;
mod runs;

pub use claims::{
    evaluate_claims, tip_decay_ratio, Check, Claim, CLAIMS, E_TOL_RAD, OMEGA_TOL_RAD_S,
    PID_WINDOW_S, SETTLED_FROM_S,
};
pub use figures::figure_list;
pub use report::tau0_expected;
pub use runs::{simulate_paper, PaperCase, PaperOptions, PaperRun};

use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::output::{trajectory_csv, write_atomic};
use crate::plot::Written;
use figures::paper_figures;
use report::{claims_csv, report_markdown};
use std::path::PathBuf;

/// What [`run_paper`] produced.
pub struct PaperOutcome {
    /// The eight computed runs.
    pub run: PaperRun,
    /// The four claims with their checks and verdicts (`claims.csv`).
    pub claims: Vec<Claim>,
    /// The figures written (`figures/`).
    pub figures: Vec<Written>,
    /// The report written, `DIR/report.md`.
    pub report: PathBuf,
}

/// Column names of the paper's `metrics.csv`: the case, the metrics, then the context columns
/// of a metrics.csv ([`crate::report::CONTEXT_COLUMNS`]).
pub fn metrics_header() -> Vec<&'static str> {
    let mut h = vec!["case", "law", "und"];
    h.extend(Metrics::HEADER);
    h.extend(crate::report::CONTEXT_COLUMNS);
    h
}

/// Runs the eight cases and writes everything into `o.out` (see the module docs); `obs` is told
/// which backend runs.
pub fn run_paper(o: &PaperOptions, obs: &dyn Observer) -> Result<PaperOutcome> {
    let dir = &o.out;
    // Never into a folder of someone else's (a sweep run, the user's files) unless asked.
    let _claim = crate::output::claim_out_dir(dir, "paper", o.overwrite)?;
    let run = simulate_paper(o, obs)?;
    for sub in ["trajectories", "fields", "figures"] {
        std::fs::create_dir_all(dir.join(sub)).map_err(Error::io("create", &dir.join(sub)))?;
    }
    // metrics.csv
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(metrics_header()).unwrap();
    for (c, m) in run.cases.iter().zip(&run.metrics) {
        let mut row = vec![c.case.to_string(), c.law.to_string(), c.und.to_string()];
        row.extend(m.fields());
        row.extend([
            "kernel".to_string(),
            run.backend.clone(),
            run.precision.name().to_string(),
        ]);
        row.extend(
            run.setup
                .discretisation_columns()
                .into_iter()
                .map(|(_, v)| v),
        );
        row.extend([format!("{:e}", run.setup.dt), run.setup.steps.to_string()]);
        w.write_record(&row).unwrap();
    }
    write_atomic(&dir.join("metrics.csv"), &w.into_inner().unwrap())
        .map_err(Error::io("write", dir.join("metrics.csv")))?;
    for (c, t) in run.cases.iter().zip(&run.trajectories) {
        write_atomic(
            &dir.join("trajectories").join(format!("{}.csv", c.slug())),
            &trajectory_csv(t),
        )
        .map_err(Error::io(
            "write",
            dir.join("trajectories").join(format!("{}.csv", c.slug())),
        ))?;
    }
    for (k, f) in &run.fields {
        let c = run.cases[*k];
        write_atomic(
            &dir.join("fields")
                .join(format!("case{}-{}.csv", c.case, c.law)),
            &f.to_csv(),
        )
        .map_err(Error::io(
            "write",
            dir.join("fields")
                .join(format!("case{}-{}.csv", c.case, c.law)),
        ))?;
    }
    let claims = evaluate_claims(
        &run.cases,
        &run.metrics,
        &run.trajectories,
        run.numerics.horizon_s,
    );
    write_atomic(&dir.join("claims.csv"), &claims_csv(&claims))
        .map_err(Error::io("write", dir.join("claims.csv")))?;
    let figures = paper_figures(&run, &dir.join("figures"))?;
    let report = dir.join("report.md");
    write_atomic(&report, report_markdown(&run, &claims, &figures).as_bytes())
        .map_err(Error::io("write", &report))?;
    Ok(PaperOutcome {
        run,
        claims,
        figures,
        report,
    })
}
