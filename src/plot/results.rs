//! Figures of a sweep's results folder (`flexsweep plot DIR`, `flexsweep run --plot`).
//!
//! From `DIR/metrics.csv` (columns `instance`, `law`, the parameter keys, the metrics) it finds
//! which parameters vary and how:
//! - **grid axes**: numeric parameter columns with repeated values; the first pair of them whose
//!   value pairs form a full grid gives a heat map of a metric (default `max_e_over_rho`) over the
//!   two, with the cells that stay inside the envelope (no violation, not diverged) outlined. Other
//!   parameters varying within a cell are folded into it (the largest value; inside only if every
//!   instance is). One heat map per law when the law varies.
//! - **random draws**: numeric columns whose values are all distinct and not evenly spaced
//!   (Monte Carlo / Latin hypercube): histograms of the main metrics over the instances.
//! - **trajectories**: each `DIR/trajectories/instance-N.csv` (up to a limit): the figure of
//!   [`super::trajectory::figure`] (θ, e in ±ρ, e/ρ with the closest approach, tip, torque, tip
//!   force; the first violation marked; titled with the run's parameters and tier).
//!
//! Figures go to `DIR/plots/` (or another folder), each as PNG and SVG, with `index.md` listing
//! them.

use super::heatmap::{
    edges_from_centers, evenly_spaced, log_evenly_spaced, ColorMap, HeatMap, Mark, MarkShape, Scale,
};
use super::histogram::Histogram;
use super::line::{LineChart, Series, Shape};
use super::trajectory::read_trajectory;
use super::{color, labels, Figure, Panel, Written};
use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::output::{claim_out_dir, remove_own_files, Claim, MARKER};
use crate::sweep::keys;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Options of [`plot_results`].
#[derive(Debug, Clone)]
pub struct PlotOptions {
    /// The results folder (holds `metrics.csv`).
    pub dir: PathBuf,
    /// Where figures go (default `DIR/plots`).
    pub out: Option<PathBuf>,
    /// Metric of the heat map: a column of `metrics.csv` (see the main README).
    pub metric: String,
    /// Most trajectory figures drawn (in instance order).
    pub max_trajectories: usize,
}

impl PlotOptions {
    /// Defaults: `DIR/plots`, `max_e_over_rho`, 24 trajectories.
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            out: None,
            metric: "max_e_over_rho".into(),
            max_trajectories: 24,
        }
    }
}

/// What [`plot_results`] drew.
#[derive(Debug, Clone)]
pub struct PlotReport {
    /// Folder the figures were written to.
    pub out: PathBuf,
    /// The figures written (PNG and SVG each), in drawing order.
    pub figures: Vec<Written>,
    /// What was found and drawn, or why something was not (one line each).
    pub notes: Vec<String>,
}

/// A parsed `metrics.csv`.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Result<Self> {
        let file = crate::input::open_regular(path).map_err(Error::io("read", path))?;
        let mut rdr = csv::Reader::from_reader(file);
        let header = rdr
            .headers()
            .map_err(Error::csv(path))?
            .iter()
            .map(String::from)
            .collect();
        let rows = rdr
            .records()
            .map(|r| r.map(|r| r.iter().map(String::from).collect()))
            .collect::<std::result::Result<Vec<Vec<String>>, _>>()
            .map_err(Error::csv(path))?;
        Ok(Self { header, rows })
    }
    fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
    /// A cell as a number (`und`'s true/false as 1/0, so the paper presets can be axes too).
    fn num(&self, row: usize, c: usize) -> Option<f64> {
        match self.rows[row][c].trim() {
            "true" => Some(1.0),
            "false" => Some(0.0),
            v => v.parse::<f64>().ok(),
        }
    }
    /// The rows whose `key` is `v`.
    fn with_value(&self, key: &str, v: f64) -> Table {
        let c = self.col(key);
        Table {
            header: self.header.clone(),
            rows: (0..self.rows.len())
                .filter(|&r| c.and_then(|c| self.num(r, c)) == Some(v))
                .map(|r| self.rows[r].clone())
                .collect(),
        }
    }
    /// The run diverged (`diverged` is 1).
    fn diverged(&self, row: usize) -> bool {
        self.col("diverged")
            .is_some_and(|c| self.rows[row][c].trim() == "1")
    }
    /// The run settled (`settled` is 1; true without the column): else its settling time is the
    /// horizon, not a time.
    fn settled(&self, row: usize) -> bool {
        self.col("settled")
            .is_none_or(|c| self.rows[row][c].trim() == "1")
    }
    /// Inside the envelope throughout and not diverged.
    fn inside(&self, row: usize) -> bool {
        let fv = self
            .col("first_violation_s")
            .map(|c| self.rows[row][c].trim().is_empty())
            .unwrap_or(false);
        let dv = self
            .col("diverged")
            .map(|c| self.rows[row][c].trim() != "1")
            .unwrap_or(false);
        fv && dv
    }
}

/// How a numeric parameter column varies.
#[derive(Debug, Clone, PartialEq)]
enum Variation {
    /// Repeated values: a grid axis with these sorted distinct values.
    Axis(Vec<f64>),
    /// All distinct and not evenly spaced: random draws.
    Random,
}

/// The distinct values of `values`, sorted.
fn distinct(values: &[f64]) -> Vec<f64> {
    let mut d: Vec<f64> = values.to_vec();
    d.sort_by(f64::total_cmp);
    d.dedup();
    d
}

fn classify(values: &[f64]) -> Option<Variation> {
    let d = distinct(values);
    if d.len() < 2 {
        return None;
    }
    if d.len() < values.len() {
        return Some(Variation::Axis(d));
    }
    // All distinct: a one-instance-per-value axis (linspace/logspace) or random draws.
    if d.len() >= 3 && !evenly_spaced(&d) && !log_evenly_spaced(&d) {
        Some(Variation::Random)
    } else {
        Some(Variation::Axis(d))
    }
}

/// Draws the figures of results folder `o.dir`.
pub fn plot_results(o: &PlotOptions) -> Result<PlotReport> {
    plot_results_with(o, false)
}

/// [`plot_results`], writing into a figures folder that holds files `plot` did not write when
/// `overwrite` (by the folder rule, such a folder is refused otherwise). A folder `plot` wrote
/// before loses the figures it listed there, so no stale figure stays beside the new ones.
pub fn plot_results_with(o: &PlotOptions, overwrite: bool) -> Result<PlotReport> {
    let table = Table::read(&o.dir.join("metrics.csv"))?;
    if !Metrics::HEADER.contains(&o.metric.as_str()) {
        return Err(Error::Invalid(format!(
            "unknown metric `{}`: expected one of {}",
            o.metric,
            Metrics::HEADER.join(", ")
        )));
    }
    if table.col("instance").is_none() && o.dir.join("trajectory.csv").exists() {
        return plot_simulate_folder(o, &table, overwrite);
    }
    if table.col(&o.metric).is_none() || table.col("instance").is_none() {
        return Err(Error::Content {
            path: o.dir.join("metrics.csv"),
            line: None,
            message: format!(
                "not a sweep's metrics.csv (no `instance` or `{}` column)",
                o.metric
            ),
        });
    }
    let (out, _claim) = claim_figures_dir(o, overwrite)?;
    let mut report = PlotReport {
        out: out.clone(),
        figures: Vec::new(),
        notes: Vec::new(),
    };
    report.notes.push(format!(
        "{} instances in {}",
        table.rows.len(),
        o.dir.join("metrics.csv").display()
    ));
    let varying = Varying::of(&table, sweep_axes(&o.dir)?);
    draw_heat_maps(&table, &varying, &o.metric, &mut report)?;
    draw_random_draws(&table, &varying, &mut report)?;
    draw_trajectories(&table, o, &mut report)?;
    write_index(&out, &report)?;
    Ok(report)
}

/// A grid axis: its parameter key and its sorted distinct values.
type Axis = (&'static str, Vec<f64>);

/// Which numeric parameters of a table vary, and how.
struct Varying {
    /// Grid axes, in the order of the sweep file's `[axes]` (the first across, the second up),
    /// others after.
    axes: Vec<Axis>,
    /// Parameters that vary per instance (random draws, `[instances]` rows).
    random: Vec<&'static str>,
}

impl Varying {
    /// A sweep's own file says which are grid axes (`file_axes`, the keys of its `[axes]`): the
    /// others vary per instance (random draws, [instances] rows), even where an axis repeats
    /// their values (axes x random). Without the file (`None`), the values tell.
    fn of(table: &Table, file_axes: Option<Vec<String>>) -> Self {
        let n = table.rows.len();
        let mut axes: Vec<Axis> = Vec::new();
        let mut random: Vec<&'static str> = Vec::new();
        for key in ["case", "und"].into_iter().chain(keys::NUMERIC_KEYS) {
            let Some(c) = table.col(key) else { continue };
            let vals: Option<Vec<f64>> = (0..n).map(|r| table.num(r, c)).collect();
            let Some(vals) = vals else { continue }; // empty for some rows (gains of the other law)
            let on_grid = file_axes.as_ref().map(|a| a.iter().any(|k| k == key));
            match (classify(&vals), on_grid) {
                (None, _) => {}
                (Some(_), Some(true)) => axes.push((key, distinct(&vals))),
                (Some(_), Some(false)) | (Some(Variation::Random), None) => random.push(key),
                (Some(Variation::Axis(d)), None) => axes.push((key, d)),
            }
        }
        let order = file_axes.unwrap_or_default();
        axes.sort_by_key(|(k, _)| order.iter().position(|o| o == k).unwrap_or(usize::MAX));
        Self { axes, random }
    }

    /// The first pair of axes (indices into `axes`) whose value pairs form a full grid over the
    /// rows of `table`.
    fn full_grid(&self, table: &Table) -> Option<(usize, usize)> {
        let axes = &self.axes;
        (0..axes.len())
            .flat_map(|i| (i + 1..axes.len()).map(move |j| (i, j)))
            .find(|&(i, j)| {
                let (ci, cj) = (table.col(axes[i].0).unwrap(), table.col(axes[j].0).unwrap());
                let mut pairs: Vec<(u64, u64)> = (0..table.rows.len())
                    .map(|r| {
                        (
                            table.num(r, ci).unwrap().to_bits(),
                            table.num(r, cj).unwrap().to_bits(),
                        )
                    })
                    .collect();
                pairs.sort();
                pairs.dedup();
                pairs.len() == axes[i].1.len() * axes[j].1.len()
            })
    }
}

/// The distinct laws of `table`, sorted (one empty name without a `law` column).
fn laws(table: &Table) -> Vec<String> {
    match table.col("law") {
        Some(c) => {
            let mut l: Vec<String> = table.rows.iter().map(|r| r[c].clone()).collect();
            l.sort();
            l.dedup();
            l
        }
        None => vec![String::new()],
    }
}

/// The heat map of `metric` over the first pair of axes that forms a full grid (one per law when
/// the law varies), or a note saying why there is none.
fn draw_heat_maps(
    table: &Table,
    varying: &Varying,
    metric: &str,
    report: &mut PlotReport,
) -> Result<()> {
    let axes = &varying.axes;
    let laws = laws(table);
    match varying.full_grid(table) {
        Some((i, j)) => {
            for law in &laws {
                let shown = HeatQuery {
                    a: &axes[i],
                    b: &axes[j],
                    metric,
                    law,
                    per_law: laws.len() > 1,
                };
                let fig = heat_map(table, &shown)?;
                let name = if laws.len() > 1 {
                    format!("heatmap-{metric}-{law}")
                } else {
                    format!("heatmap-{metric}")
                };
                let written = fig.save(&report.out, &name)?;
                report.figures.push(written);
            }
            report.notes.push(format!(
                "grid: {} x {} ({} x {} values): heat map of {}",
                axes[i].0,
                axes[j].0,
                axes[i].1.len(),
                axes[j].1.len(),
                metric
            ));
        }
        None => report.notes.push(format!(
            "no heat map: no two parameters vary on a full grid (grid-like: {})",
            if axes.is_empty() {
                "none".to_string()
            } else {
                axes.iter().map(|a| a.0).collect::<Vec<_>>().join(", ")
            }
        )),
    }
    Ok(())
}

/// Histograms over random draws, and each main metric against each drawn parameter; with a grid
/// axis beside the draws (axes x random), histograms per value of the first axis too and the
/// scatter coloured by it. Nothing without random draws.
fn draw_random_draws(table: &Table, varying: &Varying, report: &mut PlotReport) -> Result<()> {
    let (axes, random) = (&varying.axes, &varying.random);
    if random.is_empty() {
        return Ok(());
    }
    let by = axes.iter().find(|a| a.1.len() <= MAX_SPLIT_VALUES);
    let written = histograms(table, random)?.save(&report.out, "histograms")?;
    report.figures.push(written);
    report.notes.push(format!(
        "random draws in {}: histograms of the main metrics",
        random.join(", ")
    ));
    if let Some((key, values)) = by {
        for &v in values {
            let mut fig = histograms(&table.with_value(key, v), random)?;
            fig.title = fig
                .title
                .map(|t| format!("{t}; {}", super::trajectory::with_unit(key, v)));
            let name = format!("histograms-{key}-{}", super::fmt_tick(v));
            let written = fig.save(&report.out, &name)?;
            report.figures.push(written);
        }
        report.notes.push(format!(
            "axis {key} beside the draws: histograms per value ({}), the scatter coloured by it",
            values.len()
        ));
    }
    let written = scatter(table, random, by).save(&report.out, "scatter")?;
    report.figures.push(written);
    if let Some((key, _)) = axes.first() {
        // The metrics against the first axis itself: where every draw stays inside (dots)
        // and where some leave (crosses), e.g. the smallest actuator limit that holds them all.
        let name = format!("scatter-{key}");
        let written = scatter(table, &[*key], None).save(&report.out, &name)?;
        report.figures.push(written);
        report.notes.push(format!(
            "{name}: {} against {key}",
            SCATTER_METRICS.join(", ")
        ));
    }
    report.notes.push(format!(
        "scatter: {} against {}",
        SCATTER_METRICS.join(", "),
        random.join(", ")
    ));
    Ok(())
}

/// The trajectory figures of `o.dir/trajectories/instance-N.csv`, in instance order, up to
/// `o.max_trajectories`.
fn draw_trajectories(table: &Table, o: &PlotOptions, report: &mut PlotReport) -> Result<()> {
    let trajs = trajectory_files(&o.dir.join("trajectories"));
    let total = trajs.len();
    for (id, path) in trajs.iter().take(o.max_trajectories) {
        let traj = read_trajectory(path)?;
        let row = table
            .col("instance")
            .and_then(|c| table.rows.iter().position(|r| r[c] == id.to_string()));
        let fig = trajectory_figure(table, row, Some(*id), &traj, Some(sweep_tier(&o.dir)));
        let written = fig.save(&report.out, &format!("trajectory-instance-{id}"))?;
        report.figures.push(written);
    }
    if total > 0 {
        report.notes.push(format!(
            "trajectories: {} of {} drawn",
            total.min(o.max_trajectories),
            total
        ));
    }
    Ok(())
}

/// The `instance-N.csv` files of folder `dir` with their instance ids, sorted by id (none when
/// the folder cannot be read).
fn trajectory_files(dir: &Path) -> Vec<(usize, PathBuf)> {
    let mut trajs: Vec<(usize, PathBuf)> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .filter_map(|e| {
                    let name = e.file_name().into_string().ok()?;
                    let id = name
                        .strip_prefix("instance-")?
                        .strip_suffix(".csv")?
                        .parse()
                        .ok()?;
                    Some((id, e.path()))
                })
                .collect()
        })
        .unwrap_or_default();
    trajs.sort();
    trajs
}

/// A `simulate` folder (`trajectory.csv`, a one-row `metrics.csv` with the instance's
/// parameters): its trajectory figure, titled with the law's gains and the envelope.
fn plot_simulate_folder(o: &PlotOptions, table: &Table, overwrite: bool) -> Result<PlotReport> {
    let (out, _claim) = claim_figures_dir(o, overwrite)?;
    let mut report = PlotReport {
        out: out.clone(),
        figures: Vec::new(),
        notes: vec![format!("one run (a simulate folder): {}", o.dir.display())],
    };
    let traj = read_trajectory(&o.dir.join("trajectory.csv"))?;
    let id = table
        .col("from_instance")
        .and_then(|c| table.num(0, c))
        .map(|v| v as usize);
    let fig = trajectory_figure(
        table,
        (!table.rows.is_empty()).then_some(0),
        id,
        &traj,
        None,
    );
    report.figures.push(fig.save(&out, "trajectory")?);
    write_index(&out, &report)?;
    Ok(report)
}

/// The figures folder of `o` (default `DIR/plots`), claimed for `plot` by the folder rule, with
/// the figures of an earlier `plot` there removed.
fn claim_figures_dir(o: &PlotOptions, overwrite: bool) -> Result<(PathBuf, Claim)> {
    let out = o.out.clone().unwrap_or_else(|| o.dir.join("plots"));
    crate::output::refuse_out_into_input(&out, &o.dir, "the results folder being plotted")?;
    let claim = claim_out_dir(&out, "plot", overwrite)?;
    if claim.ours {
        remove_figures(&out)?;
    }
    Ok((out, claim))
}

/// Removes the figures `plot` wrote in `dir` (those its `index.md` lists, PNG and SVG, and the
/// index itself), when `plot` claimed `dir`; anything else there stays.
pub fn remove_figures(dir: &Path) -> Result<()> {
    let marker = crate::input::read_regular_to_string(&dir.join(MARKER)).unwrap_or_default();
    if marker.trim() != "plot" {
        return Ok(());
    }
    let index = crate::input::read_regular_to_string(&dir.join("index.md")).unwrap_or_default();
    // `![NAME.png](NAME.png)`: each figure's bitmap; its drawing is NAME.svg.
    let stems: Vec<&str> = index
        .lines()
        .filter_map(|l| {
            l.strip_prefix("![")?
                .split_once("](")?
                .1
                .strip_suffix(".png)")
        })
        .collect();
    remove_own_files(dir, |p| {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        name == "index.md"
            || stems
                .iter()
                .any(|s| name == format!("{s}.png") || name == format!("{s}.svg"))
    })
}

/// Keys of `[axes]` in `DIR/sweep.toml`, in file order; `None` when there is no such file (a
/// hand-made or `simulate` table) or it does not parse; a `sweep.toml` that is not a regular file
/// (a FIFO) is refused by name.
fn sweep_axes(dir: &Path) -> Result<Option<Vec<String>>> {
    let path = dir.join("sweep.toml");
    let text = match crate::input::read_regular_to_string(&path) {
        Ok(t) => Some(t),
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => {
            return Err(Error::io("read", &path)(e))
        }
        Err(_) => None,
    };
    Ok(text.and_then(|t| t.parse::<toml::Table>().ok()).map(|t| {
        t.get("axes")
            .and_then(|a| a.as_table())
            .map(|a| a.keys().cloned().collect())
            .unwrap_or_default()
    }))
}

/// What one heat map shows: `metric` over axes `a` (across) × `b` (up), of the rows of law `law`
/// when `per_law` (else of every row; `law` then names the table's one law, or is empty).
struct HeatQuery<'a> {
    a: &'a Axis,
    b: &'a Axis,
    metric: &'a str,
    law: &'a str,
    per_law: bool,
}

/// A heat map's cells, each `[iy][ix]`, from the rows that fall in them.
struct HeatCells {
    /// The largest value of the metric in the cell (`None`: no value, or a run that never
    /// settled for the settling time).
    z: Vec<Vec<Option<f64>>>,
    /// Every run of the cell stayed inside the envelope and did not diverge (and there is one).
    inside: Vec<Vec<bool>>,
    /// Runs in the cell.
    count: Vec<Vec<usize>>,
    /// The cell holds a diverged run (its value is left out of the colour scale).
    div: Vec<Vec<bool>>,
    /// For the settling time, the cell holds a run that never settled (no value: "–").
    unsettled: Vec<Vec<bool>>,
}

impl HeatCells {
    /// The cells of `q` over the rows of `table`.
    fn of(table: &Table, q: &HeatQuery) -> Self {
        let (a, b, metric) = (q.a, q.b, q.metric);
        let (ca, cb, cm) = (
            table.col(a.0).unwrap(),
            table.col(b.0).unwrap(),
            table.col(metric).unwrap(),
        );
        let c_law = table.col("law");
        let (nx, ny) = (a.1.len(), b.1.len());
        let mut z = vec![vec![None::<f64>; nx]; ny];
        let mut inside = vec![vec![true; nx]; ny];
        let mut count = vec![vec![0usize; nx]; ny];
        let mut div = vec![vec![false; nx]; ny];
        let mut unsettled = vec![vec![false; nx]; ny];
        for r in 0..table.rows.len() {
            if q.per_law && c_law.map(|c| table.rows[r][c] != q.law).unwrap_or(false) {
                continue;
            }
            let ix =
                a.1.iter()
                    .position(|&v| v == table.num(r, ca).unwrap())
                    .unwrap();
            let iy =
                b.1.iter()
                    .position(|&v| v == table.num(r, cb).unwrap())
                    .unwrap();
            count[iy][ix] += 1;
            if let Some(v) = table.num(r, cm) {
                z[iy][ix] = Some(z[iy][ix].map_or(v, |old: f64| old.max(v)));
            }
            inside[iy][ix] &= table.inside(r);
            div[iy][ix] |= table.diverged(r);
            unsettled[iy][ix] |=
                metric == "settling_time_s" && !table.settled(r) && !table.diverged(r);
        }
        for (zr, ur) in z.iter_mut().zip(&unsettled) {
            for (zc, &u) in zr.iter_mut().zip(ur) {
                if u {
                    *zc = None;
                }
            }
        }
        for iy in 0..ny {
            for ix in 0..nx {
                inside[iy][ix] &= count[iy][ix] > 0;
            }
        }
        Self {
            z,
            inside,
            count,
            div,
            unsettled,
        }
    }
}

/// The colour scale of a heat map's cells: it spans the cells that did not diverge, since a
/// diverged cell's ~4000 would otherwise flatten feasible cells' 0.84-0.93 into one colour.
struct ZScale {
    /// Some cell that did not diverge has a finite value.
    any: bool,
    /// Cells that diverged with a value (they take the top colour).
    clipped: usize,
    /// The smallest and largest value of the cells that did not diverge.
    lo: f64,
    /// See `lo`.
    hi: f64,
    /// Logarithmic when the values are positive and span more than a factor 20.
    scale: Scale,
}

impl ZScale {
    fn of(cells: &HeatCells) -> Self {
        let (z, div) = (&cells.z, &cells.div);
        let vals: Vec<f64> = z
            .iter()
            .flatten()
            .zip(div.iter().flatten())
            .filter_map(|(v, &d)| v.filter(|v| v.is_finite() && !d))
            .collect();
        let clipped = z
            .iter()
            .flatten()
            .zip(div.iter().flatten())
            .filter(|(v, &d)| d && v.is_some())
            .count();
        let positive = !vals.is_empty() && vals.iter().all(|&v| v > 0.0);
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let scale = if positive && hi / lo > 20.0 {
            Scale::Log
        } else {
            Scale::Linear
        };
        Self {
            any: !vals.is_empty(),
            clipped,
            lo,
            hi,
            scale,
        }
    }
}

/// What the outline of a heat map means, with the counts that qualify it.
fn outline_label(cells: &HeatCells, zs: &ZScale) -> String {
    let cell_count = cells.z.len() * cells.z.first().map_or(0, Vec::len);
    let feasible = cells.inside.iter().flatten().filter(|&&x| x).count();
    let per_cell = cells.count.iter().flatten().copied().max().unwrap_or(0);
    let not_settled = cells.unsettled.iter().flatten().filter(|&&u| u).count();
    let clipped = zs.clipped;
    format!(
        "outlined: inside the envelope |e| < ρ(t) throughout, not diverged ({feasible} of {} cells){}{}{}",
        cell_count,
        if per_cell > 1 { format!("; worst of {per_cell} instances per cell") } else { String::new() },
        if clipped > 0 && zs.any { format!("; {clipped} diverged cells take the top colour") } else { String::new() },
        if not_settled > 0 { format!("; –: not settled ({not_settled} of {} cells)", cell_count) } else { String::new() },
    )
}

fn heat_map(table: &Table, q: &HeatQuery) -> Result<Figure> {
    let (a, b, metric, law) = (q.a, q.b, q.metric, q.law);
    let cells = HeatCells::of(table, q);
    let zs = ZScale::of(&cells);
    let (nx, ny) = (a.1.len(), b.1.len());
    let (xs, ys) = (Scale::detect(&a.1), Scale::detect(&b.1));
    let law_txt = if law.is_empty() {
        String::new()
    } else {
        format!(", law {law}")
    };
    let title = format!(
        "{} over {} × {}{law_txt}",
        labels::metric_title(metric),
        labels::symbol(a.0),
        labels::symbol(b.0)
    );
    let marks = heat_marks(table, q, &cells.z, &cells.inside);
    let outline_label = outline_label(&cells, &zs);
    let map = HeatMap {
        title,
        x_label: labels::parameter(a.0),
        y_label: labels::parameter(b.0),
        z_label: labels::metric(metric),
        x_edges: edges_from_centers(&a.1, xs),
        y_edges: edges_from_centers(&b.1, ys),
        x_scale: xs,
        y_scale: ys,
        z: cells.z,
        color_map: ColorMap::Viridis,
        z_scale: zs.scale,
        // Only a scale with diverged cells beyond it is fixed (to the others'); else the data's.
        z_range: (zs.clipped > 0 && zs.lo < zs.hi).then_some((zs.lo, zs.hi)),
        outline: Some(cells.inside),
        outline_label: Some(outline_label),
        annotate: nx * ny <= 160,
        x_ticks: Some(a.1.clone()),
        y_ticks: Some(b.1.clone()),
        marks,
    };
    let mut fig = Figure::single(Panel::Heat(map));
    fig.panel_size = crate::plot::panel_size_or((980, 640));
    Ok(fig)
}

/// The marks of heat map `q` (cells `z`, the outlined ones `inside`): the best feasible cell
/// (smallest metric among the outlined ones) and the case's own values of the two parameters
/// (the preset of the table's `case`, `law` and `und`), when they lie on the map.
fn heat_marks(
    table: &Table,
    q: &HeatQuery,
    z: &[Vec<Option<f64>>],
    inside: &[Vec<bool>],
) -> Vec<Mark> {
    let (a, b, metric, law) = (q.a, q.b, q.metric, q.law);
    let pair = |x: f64, y: f64| {
        format!(
            "{}, {}",
            super::trajectory::with_unit(a.0, x),
            super::trajectory::with_unit(b.0, y)
        )
    };
    let mut marks = Vec::new();
    let best = z
        .iter()
        .enumerate()
        .flat_map(|(iy, r)| r.iter().enumerate().map(move |(ix, v)| (ix, iy, *v)))
        .filter_map(|(ix, iy, v)| Some((ix, iy, v.filter(|v| v.is_finite() && inside[iy][ix])?)))
        .min_by(|p, q| p.2.total_cmp(&q.2));
    if let Some((ix, iy, v)) = best {
        let (x, y) = (a.1[ix], b.1[iy]);
        marks.push(Mark {
            x,
            y,
            shape: MarkShape::Ring,
            label: format!(
                "ring: the best feasible cell, {} ({} = {})",
                pair(x, y),
                labels::metric_title(metric),
                super::fmt_tick(v)
            ),
        });
    }
    // The case's own values: one case, law and UND setting over the table, or none is marked.
    let one = |key: &str| -> Option<String> {
        let c = table.col(key)?;
        let v = table.rows.first()?[c].trim().to_string();
        table.rows.iter().all(|r| r[c].trim() == v).then_some(v)
    };
    let varies = |key: &str| table.col(key).is_some() && one(key).is_none();
    if varies("case") || varies("und") {
        return marks;
    }
    let case: u32 = one("case").and_then(|v| v.parse().ok()).unwrap_or(1);
    let law = if law.is_empty() {
        one("law").unwrap_or_else(|| crate::params::LawKind::default().name().into())
    } else {
        law.to_string()
    };
    let und = one("und").is_some_and(|v| v == "true" || v == "1");
    let on_map = |v: f64, values: &[f64]| (values[0]..=values[values.len() - 1]).contains(&v);
    let own = crate::params::Instance::paper(case, &law, und)
        .and_then(|p| Some((keys::get(&p, a.0)?, keys::get(&p, b.0)?)))
        .filter(|&(x, y)| on_map(x, &a.1) && on_map(y, &b.1));
    if let Some((x, y)) = own {
        marks.push(Mark {
            x,
            y,
            shape: MarkShape::Cross,
            label: format!("cross: the case {case} preset, {}", pair(x, y)),
        });
    }
    marks
}

/// Metrics histogrammed over random draws.
const HISTOGRAM_METRICS: [&str; 6] = [
    "max_e_over_rho",
    "settling_time_s",
    "tip_residual_m",
    "tau_max_nm",
    "f_max_n",
    "e_final_rad",
];

fn histograms(table: &Table, random: &[&str]) -> Result<Figure> {
    let ok: Vec<usize> = (0..table.rows.len())
        .filter(|&r| !table.diverged(r))
        .collect();
    let diverged = table.rows.len() - ok.len();
    let inside = ok.iter().filter(|&&r| table.inside(r)).count();
    let mut panels = Vec::new();
    for m in HISTOGRAM_METRICS {
        let Some(c) = table.col(m) else { continue };
        // An unsettled run's settling time is the horizon, not a time: counted apart.
        let counted: Vec<usize> = ok
            .iter()
            .copied()
            .filter(|&r| m != "settling_time_s" || table.settled(r))
            .collect();
        let values: Vec<f64> = counted.iter().filter_map(|&r| table.num(r, c)).collect();
        let unsettled = ok.len() - counted.len();
        let title = if unsettled > 0 {
            format!(
                "{} ({unsettled} not settled, not counted)",
                labels::metric_title(m)
            )
        } else {
            labels::metric_title(m)
        };
        let mut h = Histogram::new(&title, &labels::metric(m), values);
        if m == "max_e_over_rho" {
            h = h.with_marker(1.0, "envelope boundary |e| = ρ");
        }
        panels.push(Panel::Hist(h));
    }
    let title = format!(
        "Metrics over {} instances (random: {}); inside the envelope: {inside} ({:.1} %){}",
        table.rows.len(),
        random
            .iter()
            .map(|k| labels::symbol(k))
            .collect::<Vec<_>>()
            .join(", "),
        100.0 * inside as f64 / table.rows.len().max(1) as f64,
        if diverged > 0 {
            format!("; {diverged} diverged, not shown")
        } else {
            String::new()
        }
    );
    Ok(Figure::grid(&title, 3, panels))
}

/// Most values of a grid axis that histograms are split by and the scatter coloured by (the
/// palette's colours).
const MAX_SPLIT_VALUES: usize = 6;

/// Metrics drawn against each random parameter in the scatter figure.
const SCATTER_METRICS: [&str; 3] = ["max_e_over_rho", "settling_time_s", "tau_max_nm"];

/// Each of [`SCATTER_METRICS`] against each random parameter (rows: metrics, columns:
/// parameters). Instances inside the envelope are blue dots, those that leave it red crosses;
/// diverged runs (no metric value worth a scale) and, for the settling time, runs that never
/// settled (their value is the horizon, not a time) are triangles along the top of the panel.
fn scatter(table: &Table, random: &[&str], by: Option<&Axis>) -> Figure {
    let n = table.rows.len();
    let rows = ScatterRows {
        table,
        by,
        diverged: (0..n).filter(|&r| table.diverged(r)).collect(),
    };
    let shown: Vec<&str> = random.iter().take(4).copied().collect();
    let mut panels = Vec::new();
    for m in SCATTER_METRICS {
        let Some(cm) = table.col(m) else { continue };
        for &p in &shown {
            panels.push(Panel::Line(rows.panel(m, cm, p)));
        }
    }
    let diverged = &rows.diverged;
    let title = format!(
        "Metrics against the drawn parameters ({n} instances{}{}{})",
        by.map(|(key, _)| format!(
            "; colour: {}, dots inside the envelope, crosses leave it",
            labels::symbol(key)
        ))
        .unwrap_or_default(),
        if diverged.is_empty() {
            String::new()
        } else {
            format!("; {} diverged", diverged.len())
        },
        if random.len() > shown.len() {
            format!("; first {} of {} parameters", shown.len(), random.len())
        } else {
            String::new()
        }
    );
    Figure::grid(&title, shown.len().max(1), panels)
}

/// What every panel of the scatter figure draws from: the table, the axis the points are
/// coloured by (if any), and the rows that diverged.
struct ScatterRows<'a> {
    table: &'a Table,
    by: Option<&'a Axis>,
    diverged: Vec<usize>,
}

impl ScatterRows<'_> {
    /// Metric `m` (column `cm`) against parameter `p`.
    fn panel(&self, m: &str, cm: usize, p: &str) -> LineChart {
        let (table, by, diverged) = (self.table, self.by, &self.diverged);
        let n = table.rows.len();
        // Rows drawn at their value; the others go along the top.
        let valued = |r: usize| !table.diverged(r) && (m != "settling_time_s" || table.settled(r));
        let unsettled: Vec<usize> = (0..n)
            .filter(|&r| !table.diverged(r) && !valued(r))
            .collect();
        let cp = table.col(p).expect("a random parameter is a column");
        let pts = |inside: bool| -> Vec<(f64, f64)> {
            (0..n)
                .filter(|&r| valued(r) && table.inside(r) == inside)
                .filter_map(|r| Some((table.num(r, cp)?, table.num(r, cm)?)))
                .collect()
        };
        let (inside, leaves) = (pts(true), pts(false));
        // Colouring by an axis: one colour per value (dots inside, crosses leaving).
        let colour_of = |r: usize| -> Option<usize> {
            let (key, values) = by?;
            let v = table.num(r, table.col(key)?)?;
            values.iter().position(|&x| x == v)
        };
        let by_value = |inside: bool, k: usize| -> Vec<(f64, f64)> {
            (0..n)
                .filter(|&r| valued(r) && table.inside(r) == inside && colour_of(r) == Some(k))
                .filter_map(|r| Some((table.num(r, cp)?, table.num(r, cm)?)))
                .collect()
        };
        let ys = inside.iter().chain(&leaves).map(|p| p.1);
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| {
            (l.min(y), h.max(y))
        });
        // The top row of markers: a little above the highest value drawn.
        let top = if lo <= hi {
            hi + 0.08 * (hi - lo).max(hi.abs() * 0.1).max(1e-9)
        } else {
            1.0
        };
        let at_top = |rows: &[usize]| -> Vec<(f64, f64)> {
            rows.iter()
                .filter_map(|&r| Some((table.num(r, cp)?, top)))
                .collect()
        };
        let mut chart = LineChart::new(
            &format!("{} vs {}", labels::metric_title(m), labels::symbol(p)),
            &labels::parameter(p),
            &labels::metric(m),
        );
        match by {
            None => {
                chart = chart
                    .with_series(Series::dots("inside the envelope", inside, color::BLUE))
                    .with_series(Series::marks("leaves it", leaves, color::RED, Shape::Cross));
            }
            Some((key, values)) => {
                for (k, &v) in values.iter().enumerate() {
                    let c = color::PALETTE[k % color::PALETTE.len()];
                    let label = super::trajectory::with_unit(key, v);
                    chart = chart
                        .with_series(Series::dots(&label, by_value(true, k), c))
                        .with_series(Series {
                            label: None,
                            ..Series::marks("", by_value(false, k), c, Shape::Cross)
                        });
                }
            }
        }
        if !unsettled.is_empty() {
            chart = chart.with_series(Series::marks(
                &format!("not settled ({}), drawn at the top", unsettled.len()),
                at_top(&unsettled),
                color::RED, // not a palette colour: those may mean an axis value
                Shape::Triangle,
            ));
        }
        if !diverged.is_empty() {
            chart = chart.with_series(Series::marks(
                &format!("diverged ({}), drawn at the top", diverged.len()),
                at_top(diverged),
                color::BLACK,
                Shape::Triangle,
            ));
        }
        if m == "max_e_over_rho" {
            let (xr, _) = chart.ranges();
            chart = chart.with_series(Series::dashed(
                "|e| = ρ",
                vec![(xr.0, 1.0), (xr.1, 1.0)],
                color::BLACK,
            ));
        }
        chart
    }
}

/// The trajectory figure of instance `id` (its row `row` of `table`, when it has one), the tier
/// named `tier`.
fn trajectory_figure(
    table: &Table,
    row: Option<usize>,
    id: Option<usize>,
    traj: &[[f64; 8]],
    tier: Option<String>,
) -> Figure {
    let mut info = super::trajectory::RunInfo {
        name: id.map_or_else(|| "one run".to_string(), |i| format!("instance {i}")),
        tier,
        ..Default::default()
    };
    if let Some(r) = row {
        let text = |c: &str| table.col(c).map(|c| table.rows[r][c].trim().to_string());
        info.law = text("law").filter(|l| !l.is_empty());
        info.params = keys::NUMERIC_KEYS
            .iter()
            .filter_map(|&k| Some((k.to_string(), table.col(k).and_then(|c| table.num(r, c))?)))
            .collect();
        info.first_violation_s = table.col("first_violation_s").and_then(|c| table.num(r, c));
        info.max_e_over_rho = table.col("max_e_over_rho").and_then(|c| table.num(r, c));
        info.diverged = text("diverged").as_deref() == Some("1");
        if info.tier.is_none() {
            info.tier = text("tier").map(|t| {
                // The truth tier's scheme is fixed; the kernel tier's is a column.
                let scheme = (t == "truth").then(|| "Hermite FEM + RK4".to_string());
                let how: Vec<String> = scheme
                    .into_iter()
                    .chain(
                        ["scheme", "backend", "precision"]
                            .iter()
                            .filter_map(|c| text(c).filter(|v| !v.is_empty())),
                    )
                    .collect();
                format!("{t} tier ({})", how.join(", "))
            });
        }
        // A what-if re-run (`simulate --from` with overrides) says what it changed.
        if let Some(changed) = text("what_if").filter(|c| !c.is_empty()) {
            info.name = format!("{}, what-if: {changed}", info.name);
        }
    }
    super::trajectory::figure(traj, &info)
}

/// The tier of a sweep's trajectories: the kernel tier, on the backend and in the precision of
/// `DIR/plan.txt`.
fn sweep_tier(dir: &Path) -> String {
    let plan = crate::input::read_regular_to_string(&dir.join("plan.txt")).unwrap_or_default();
    let planned = |key: &str| {
        plan.lines()
            .find_map(|l| l.strip_prefix(key).map(|v| v.trim().to_string()))
    };
    let how: Vec<String> = [planned("backend "), planned("precision ")]
        .into_iter()
        .flatten()
        .collect();
    if how.is_empty() {
        "kernel tier".to_string()
    } else {
        format!("kernel tier ({})", how.join(", "))
    }
}

/// What the figure named `stem` shows, for `index.md` (every axis carries its unit).
fn figure_description(stem: &str) -> String {
    if let Some(rest) = stem.strip_prefix("heatmap-") {
        let metric = Metrics::HEADER
            .iter()
            .filter(|m| rest == **m || rest.starts_with(&format!("{m}-")))
            .max_by_key(|m| m.len())
            .copied()
            .unwrap_or(rest);
        let law = rest
            .strip_prefix(metric)
            .and_then(|l| l.strip_prefix('-'))
            .map(|l| format!(" (law {l})"))
            .unwrap_or_default();
        return format!(
            "{} over the two grid axes{law}, one cell per pair of axis values (the worst instance of the cell when other parameters vary in it). Outlined: the cells inside the envelope throughout; ring: the best feasible cell; cross: the case preset's values. The colour scale spans the cells that did not diverge.",
            labels::metric(metric)
        );
    }
    match stem {
        "histograms" => "The main metrics over the random draws (diverged runs left out; the settling time over settled runs only), each histogram with its count and its metric's unit; the envelope boundary |e| = ρ marked on max |e|/ρ.".into(),
        _ if stem.starts_with("histograms-") => "The histograms of `histograms`, for the instances at one value of the grid axis beside the random draws (named in the title, with its unit).".into(),
        "scatter" => "Each main metric against each drawn parameter: dots inside the envelope, crosses for runs that leave it, triangles along the top for diverged runs and (settling time) runs that never settled; with a grid axis beside the draws, one colour per axis value.".into(),
        _ if stem.starts_with("trajectory") => "One run: attitude θ(t) (rad) with θ_d, tracking error e(t) in ±ρ(t) (rad), e/ρ (–) with its closest approach to the envelope marked, tip deflection w(l, t) (m), hub torque τ (N m) and tip force f (N) against time (s). A dashed red line marks the first violation; when the run diverges the axes are clipped to the part still under control. The title names the run, its verdict, the tier, and the plant, envelope, gains, delay and noise with units.".into(),
        _ => String::new(),
    }
}

fn write_index(out: &Path, report: &PlotReport) -> Result<()> {
    let mut s = String::from("# Figures\n\n");
    for n in &report.notes {
        s.push_str(&format!("- {n}\n"));
    }
    s.push('\n');
    let mut groups: BTreeMap<String, Vec<&Written>> = BTreeMap::new();
    for w in &report.figures {
        let name = w
            .png
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_string();
        let group = name.split('-').next().unwrap_or("").to_string();
        groups.entry(group).or_default().push(w);
    }
    for w in groups.values().flatten() {
        let file = w.png.file_name().and_then(|s| s.to_str()).unwrap_or("");
        let svg = w.svg.file_name().and_then(|s| s.to_str()).unwrap_or("");
        let stem = file.strip_suffix(".png").unwrap_or(file);
        s.push_str(&format!(
            "## `{stem}`\n\n{}\n\n![{file}]({file})\n\nVector: [{svg}]({svg}).\n\n",
            figure_description(stem)
        ));
    }
    crate::output::write_atomic(&out.join("index.md"), s.as_bytes())
        .map_err(Error::io("write", out.join("index.md")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variations() {
        assert_eq!(classify(&[1.0, 1.0]), None);
        assert_eq!(
            classify(&[1.0, 2.0, 1.0, 2.0]),
            Some(Variation::Axis(vec![1.0, 2.0]))
        );
        assert_eq!(
            classify(&[5.0, 10.0, 15.0]),
            Some(Variation::Axis(vec![5.0, 10.0, 15.0]))
        );
        assert_eq!(
            classify(&[0.01, 0.1, 1.0]),
            Some(Variation::Axis(vec![0.01, 0.1, 1.0]))
        );
        assert_eq!(classify(&[4.7, 5.2, 4.9, 5.6]), Some(Variation::Random));
    }
}
