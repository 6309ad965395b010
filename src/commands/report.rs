//! `flexsweep report`: a results folder's self-contained HTML report (`DIR/report.html`).

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A results folder of `flexsweep run`, `search`, `falsify`, `margin` or `paper`.
    pub dir: PathBuf,
}

pub fn cmd_report(a: ReportArgs) -> super::CmdResult {
    let label = a.dir.to_string_lossy().trim_end_matches('/').to_string();
    let r = flexsweep::report::write_report(&a.dir, &label)?;
    outln!(
        "report of the {} folder ({} figures, {} instances in the table): {}",
        r.kind.command(),
        r.figures,
        r.instances,
        r.path.display()
    );
    Ok(())
}
