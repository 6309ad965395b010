//! `flexsweep merge`: shard folders joined into the folder an unsharded run would have written.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Shard result folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder (never one of the shard folders).
    #[arg(long)]
    out: PathBuf,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long)]
    overwrite: bool,
}

pub fn cmd_merge(a: MergeArgs) -> super::CmdResult {
    let n = flexsweep::sweep::merge(&a.dirs, &a.out, a.overwrite)?;
    outln!(
        "merged {n} instances from {} folders into {}",
        a.dirs.len(),
        a.out.display()
    );
    Ok(())
}
