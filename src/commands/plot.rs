//! `flexsweep plot`: figures of a sweep's results folder.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PlotArgs {
    /// A results folder of `flexsweep run` (holds metrics.csv, trajectories/).
    pub dir: PathBuf,
    /// Where the figures go (default DIR/plots).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Metric of the heat map (a metrics.csv column, e.g. settling_time_s).
    #[arg(long, default_value = "max_e_over_rho")]
    pub metric: String,
    /// Most trajectory figures drawn.
    #[arg(long, default_value_t = 24)]
    pub max_trajectories: usize,
    /// Write into the figures folder even when it holds files flexsweep plot did not write there
    /// (they may be replaced); without it such a folder is refused.
    #[arg(long)]
    pub overwrite: bool,
    #[command(flatten)]
    pub figures: super::FigureArgs,
}

pub fn cmd_plot(a: PlotArgs) -> super::CmdResult {
    a.figures.apply();
    let mut opts = flexsweep::plot::PlotOptions::new(&a.dir);
    opts.out = a.out;
    opts.metric = a.metric;
    opts.max_trajectories = a.max_trajectories;
    let r = flexsweep::plot::results::plot_results_with(&opts, a.overwrite)?;
    for n in &r.notes {
        outln!("  {n}");
    }
    outln!(
        "{} figures (PNG + SVG) in {}: {}",
        r.figures.len(),
        r.out.display(),
        r.out.join("index.md").display()
    );
    Ok(())
}
