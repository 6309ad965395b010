//! `flexsweep paper`: the paper's eight runs, its figures and its claims decided.

use super::BackendArgs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PaperArgs {
    /// Output folder (created).
    #[arg(long, help_heading = "Output")]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long, help_heading = "Output")]
    overwrite: bool,
    #[command(flatten)]
    figures: super::FigureArgs,
}

pub fn cmd_paper(a: PaperArgs) -> super::CmdResult {
    a.figures.apply();
    let mut opts = flexsweep::paper::PaperOptions::new(&a.out);
    opts.precision = a.exec.precision()?;
    opts.backend = a.exec.backend();
    opts.overwrite = a.overwrite;
    let r = flexsweep::paper::run_paper(&opts, &super::STDERR)?;
    for c in &r.claims {
        outln!(
            "claim {}: {}  {}",
            c.number,
            if c.pass { "PASS" } else { "FAIL" },
            c.statement
        );
    }
    outln!(
        "8 runs on the {} backend ({}) in {:.2} s; {} figures (PNG + SVG) in {}; report: {}",
        r.run.backend,
        r.run.adapter,
        r.run.wall_s,
        r.figures.len(),
        a.out.join("figures").display(),
        r.report.display()
    );
    Ok(())
}
