//! `flexsweep margin`: how far an uncertainty box of fixed gains can grow before a plant in it
//! violates the condition (joint and per-parameter margins, by falsification and Monte Carlo).

use super::BackendArgs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct MarginArgs {
    /// The margin file (TOML: a falsification file with a `[margin]` table; see sweeps/README.md,
    /// "Margin files").
    spec: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Override the file's `[falsify] budget` (instance-runs of the falsification at each scale).
    #[arg(long, value_parser = clap::value_parser!(u64).range(4..=10_000_000))]
    budget: Option<u64>,
    /// Write into --out even when it holds files flexsweep did not write there.
    #[arg(long)]
    overwrite: bool,
}

pub fn cmd_margin(a: MarginArgs) -> super::CmdResult {
    let mut spec = flexsweep::margin::load_margin(&a.spec).map_err(|e| e.to_string())?;
    if let Some(b) = a.budget {
        spec.falsify.budget = b as usize;
    }
    let r = flexsweep::margin::margin_to(
        &spec,
        &a.out,
        &a.exec.backend(),
        a.exec.precision()?,
        a.overwrite,
        &super::STDERR,
    )?;
    let plain = flexsweep::sweep::summary::plain;
    let b = &r.joint.bracket;
    outln!(
        "joint margin (falsification): s in [{}, {}]",
        plain(b.s_lo),
        b.s_hi.map(plain).unwrap_or_else(|| "none found".into())
    );
    if let Some(mc) = &r.joint_mc {
        let b = &mc.bracket;
        outln!(
            "joint margin (Monte Carlo, same budget): s in [{}, {}]",
            plain(b.s_lo),
            b.s_hi.map(plain).unwrap_or_else(|| "none found".into())
        );
    }
    for m in &r.parameters {
        let b = &m.bracket;
        outln!(
            "{}: s in [{}, {}]",
            flexsweep::margin::label(&spec, m.scope),
            plain(b.s_lo),
            b.s_hi.map(plain).unwrap_or_else(|| "none found".into())
        );
    }
    outln!("report: {}", a.out.join("margin.md").display());
    Ok(())
}
