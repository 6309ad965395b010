//! `flexsweep run`: a sweep file run into a results folder.

use super::plot::{cmd_plot, PlotArgs};
use super::report::{cmd_report, ReportArgs};
use super::BackendArgs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RunArgs {
    /// The sweep file (TOML; see sweeps/README.md).
    sweep: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Continue an interrupted run in --out (completed batches are kept).
    #[arg(long)]
    resume: bool,
    /// Run the K-th of N deterministic shares of the instances (instance id mod N = K - 1).
    #[arg(long)]
    shard: Option<String>,
    /// No progress line.
    #[arg(long)]
    quiet: bool,
    /// Draw the results' figures into DIR/plots afterwards (as `flexsweep plot DIR`).
    #[arg(long, help_heading = "Figures")]
    plot: bool,
    /// Write DIR/report.html afterwards (as `flexsweep report DIR`; after the figures with --plot).
    #[arg(long, help_heading = "Figures")]
    report: bool,
    /// Start afresh in --out: replaces a run there (without --resume, one is refused), or writes
    /// into a folder holding files flexsweep did not write.
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,
    #[command(flatten)]
    figures: super::FigureArgs,
}

pub fn cmd_run(a: RunArgs) -> super::CmdResult {
    a.figures.apply();
    use flexsweep::sweep::{load, run_sweep, RunOptions, Shard};
    let spec = load(&a.sweep).map_err(|e| e.to_string())?;
    let shard = a
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()?
        .unwrap_or(Shard::all());
    let opts = RunOptions {
        out: a.out.clone(),
        precision: a.exec.precision()?,
        backend: a.exec.backend(),
        resume: a.resume,
        overwrite: a.overwrite,
        shard,
        quiet: a.quiet,
    };
    if !a.quiet {
        errln!(
            "sweep `{}`: {} instances, horizon {} s, kernel {}",
            spec.name,
            spec.len(),
            spec.numerics.horizon_s,
            spec.numerics.kernel_description()
        );
    }
    flexsweep::interrupt::install(|signal| {
        match signal {
        flexsweep::interrupt::Signal::First => errln!("\ninterrupt: stopping after the batch in flight (a few seconds; press again to stop at once)"),
        flexsweep::interrupt::Signal::Again => {
            errln!("\nstopped at once: finished batches are kept; --resume continues");
            std::process::exit(130);
        }
    }
    });
    let r = run_sweep(&spec, &opts, &super::STDERR)?;
    if r.interrupted {
        errln!(
            "interrupted: {} of {} instances are saved in {}; run the same command with --resume to continue",
            r.saved,
            r.instances,
            a.out.join("parts").display()
        );
        std::process::exit(130);
    }
    outln!(
        "{} instances ({} chunks run, {} already on disk) in {:.2} s on {}: {}",
        r.instances,
        r.batches_run,
        r.batches_skipped,
        r.wall_s,
        r.backend,
        a.out.join("summary.md").display()
    );
    if a.plot {
        cmd_plot(PlotArgs {
            dir: a.out.clone(),
            out: None,
            metric: "max_e_over_rho".into(),
            max_trajectories: 24,
            overwrite: a.overwrite,
            figures: Default::default(),
        })?;
    }
    if a.report {
        cmd_report(ReportArgs { dir: a.out })?;
    }
    Ok(())
}
