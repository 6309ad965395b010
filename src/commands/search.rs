//! `flexsweep search`: robustly feasible gains searched for over an uncertainty set.

use super::BackendArgs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct SearchArgs {
    /// The search file (TOML; see sweeps/README.md, "Search files").
    spec: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// No per-generation lines.
    #[arg(long)]
    quiet: bool,
    /// Override the file's `[search] generations`.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100))]
    generations: Option<u64>,
    /// Override the file's `[search] population` (candidates per generation).
    #[arg(long, value_parser = clap::value_parser!(u64).range(4..=100_000))]
    population: Option<u64>,
    /// Override the file's `[uncertainty] samples` (Monte Carlo plants; corners come on top).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    samples: Option<u64>,
    /// Counterexample-guided: falsify the N best candidates of each generation over the set's
    /// box and add the worst plants found to the set (`[search] defend`; 0: off).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=100))]
    defend: Option<u64>,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long)]
    overwrite: bool,
    #[command(flatten)]
    figures: super::FigureArgs,
}

pub fn cmd_search(a: SearchArgs) -> super::CmdResult {
    a.figures.apply();
    let over = flexsweep::search::SearchOverrides {
        generations: a.generations.map(|v| v as usize),
        population: a.population.map(|v| v as usize),
        samples: a.samples.map(|v| v as usize),
        defend: a.defend.map(|v| v as usize),
    };
    let spec = flexsweep::search::load_search_with(&a.spec, &over).map_err(|e| e.to_string())?;
    let p = a.exec.precision()?;
    // Refused before the output folder is claimed or anything is allocated.
    flexsweep::search::refuse_beyond_limits(&spec)?;
    let _claim = flexsweep::output::claim_out_dir(&a.out, "search", a.overwrite)?;
    let r = flexsweep::search::run_search(
        &spec,
        &a.out,
        &a.exec.backend(),
        p,
        a.quiet,
        &super::STDERR,
    )?;
    match &r.best {
        Some(b) => outln!(
            "best robustly feasible gains: {} (worst max |e|/rho {:.4}); {} instance-runs; {}",
            spec.gains
                .iter()
                .zip(&b.gains)
                .map(|(g, x)| format!("{} = {x:.5}", g.key))
                .collect::<Vec<_>>()
                .join(", "),
            b.worst.max_e_over_rho(),
            r.instance_runs,
            a.out.join("search.md").display()
        ),
        None => outln!(
            "no robustly feasible gains found in {} instance-runs; {}",
            r.instance_runs,
            a.out.join("search.md").display()
        ),
    }
    for w in &r.on_bounds {
        errln!("warning: {w}");
    }
    if let Some(w) = &r.falsified_worst {
        outln!(
            "falsified worst case of the chosen gains: max |e|/rho = {:.4} in {} instance-runs{}{}",
            w.max_e_over_rho,
            w.runs,
            if spec.defend > 0 {
                format!(
                    " ({} witnesses joined the set during the search)",
                    r.witnesses.len()
                )
            } else {
                String::new()
            },
            w.truth
                .map(|t| format!("; truth tier {:.4}", t.max_e_over_rho))
                .unwrap_or_default()
        );
    }
    if let Some(v) = &r.verification {
        outln!(
            "truth-tier verification on {} fresh samples: {} inside the envelope",
            v.samples,
            v.inside
        );
    }
    Ok(())
}
