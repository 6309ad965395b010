//! `flexsweep check`: a sweep file validated without running it.

use super::BackendArgs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct CheckArgs {
    /// The sweep file (TOML; see sweeps/README.md).
    sweep: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
}

pub fn cmd_check(a: CheckArgs) -> super::CmdResult {
    let spec = flexsweep::sweep::load(&a.sweep).map_err(|e| e.to_string())?;
    let r = flexsweep::sweep::check::check_sweep(
        &spec,
        &a.exec.backend(),
        a.exec.precision()?,
        &super::STDERR,
    )?;
    out!("{}", r.render(&spec));
    Ok(())
}
