//! `flexsweep falsify`: the worst case of fixed gains over an uncertainty box.

use super::BackendArgs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct FalsifyArgs {
    /// The falsification file (TOML; see sweeps/README.md, "Falsification files").
    spec: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Override the file's `[falsify] budget` (instance-runs of the falsification).
    #[arg(long, value_parser = clap::value_parser!(u64).range(4..=10_000_000))]
    budget: Option<u64>,
    /// Write into --out even when it holds files flexsweep did not write there.
    #[arg(long)]
    overwrite: bool,
    #[command(flatten)]
    figures: super::FigureArgs,
}

pub fn cmd_falsify(a: FalsifyArgs) -> super::CmdResult {
    a.figures.apply();
    let mut spec = flexsweep::falsify::load_falsify(&a.spec).map_err(|e| e.to_string())?;
    if let Some(b) = a.budget {
        spec.budget = b as usize;
    }
    let r = flexsweep::falsify::falsify_to(
        &spec,
        &a.out,
        &a.exec.backend(),
        a.exec.precision()?,
        a.overwrite,
        &super::STDERR,
    )?;
    let w = &r.evaluations[r.worst];
    let plain = flexsweep::sweep::summary::plain;
    outln!(
        "worst {} = {} after {} of {} instance-runs at {}",
        spec.objective.name(),
        plain(w.objective),
        w.run,
        r.falsify_runs,
        spec.axes
            .iter()
            .zip(&w.point)
            .map(|(ax, x)| format!("{} = {}", ax.key, plain(*x)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(j) = r.worst_mc {
        outln!(
            "Monte Carlo, {} instance-runs: worst {} = {}",
            r.mc_runs,
            spec.objective.name(),
            plain(r.evaluations[j].objective)
        );
    }
    if let Some(t) = &r.truth {
        outln!(
            "truth tier on the witness: {} = {}",
            spec.objective.name(),
            plain(spec.objective.of(t))
        );
    }
    outln!("report: {}", a.out.join("falsify.md").display());
    Ok(())
}
