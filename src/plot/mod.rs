//! Figures: line charts with several series (optionally the `±rho(t)` envelope band), heat maps
//! with an outlined region, histograms. Each figure is written twice, `NAME.png` (bitmap) and
//! `NAME.svg` (vector), from the same drawing code.
//!
//! Pure Rust only: plotters' bitmap and SVG backends, and the DejaVu Sans font embedded in the
//! binary (the `dejavu` crate) and registered with plotters' ab_glyph text renderer, so figures need
//! no system fonts (CI machines have none). SVG text names the family `sans-serif`.
//!
//! A [`Figure`] is a grid of [`Panel`]s of one size each, with an optional overall title:
//!
//! ```no_run
//! use flexsweep::plot::{Figure, LineChart, Panel, Series, color};
//! let chart = LineChart::new("e(t)", "time t (s)", "tracking error e (rad)")
//!     .with_series(Series::line("e(t)", vec![(0.0, -0.5), (1.0, -0.2)], color::BLUE));
//! Figure::single(Panel::Line(chart)).save("out".as_ref(), "error").unwrap();
//! ```
//!
//! Sweep-specific figures (from a results folder) are in [`results`].

pub mod bar;
pub mod broken;
pub mod color;
pub mod heatmap;
pub mod histogram;
pub mod labels;
pub mod line;
pub mod raster;
pub mod results;
pub mod trajectory;

pub use bar::{Bar, BarChart};
pub use broken::BrokenChart;
pub use heatmap::{ColorMap, HeatMap, Scale};
pub use histogram::Histogram;
pub use line::{Band, Legend, LineChart, Series, Shape};
pub use results::{plot_results, PlotOptions, PlotReport};

use crate::error::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The font family every figure uses (DejaVu Sans, embedded).
pub const FONT: &str = "sans-serif";

/// Registers the embedded DejaVu Sans (regular and bold) as [`FONT`]; idempotent, called by
/// [`Figure::save`].
pub fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let ok = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok();
        assert!(ok, "the embedded DejaVu Sans font did not load");
    });
}

/// A text style of `size` px in [`FONT`].
pub(crate) fn font(size: f64) -> TextStyle<'static> {
    (FONT, size).into_font().into()
}

/// Tick label of a value: up to 4 significant digits, trailing zeros dropped, scientific notation
/// outside `[1e-3, 1e5)`.
pub fn fmt_tick(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a < 1e-12 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        // 1.50e-4 -> 1.5e-4
        return match s.split_once('e') {
            Some((m, e)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{e}")
            }
            None => s,
        };
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Draws the series legend in the one style every chart uses.
pub(crate) fn draw_legend<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
{
    chart
        .configure_series_labels()
        .position(position)
        .margin(10)
        .legend_area_size(34)
        .label_font(font(15.0))
        .background_style(WHITE.mix(0.88))
        .border_style(RGBColor(170, 170, 170))
        .draw()
        .map_err(err)
}

/// A chart in data units on two linear axes.
pub(crate) type XyChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The builder of an x-y panel (line, broken-axis and histogram charts): the title above, the
/// margins, 54 px of x labels and `y_label_area` px of y labels.
pub(crate) fn xy_chart<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    y_label_area: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, font(21.0))
        .margin(10)
        .margin_right(26)
        .x_label_area_size(54)
        .y_label_area_size(y_label_area);
    builder
}

/// The axes of an x-y panel with their descriptions and tick labels (`x_tick` and `y_tick` write
/// one), over light grey grid lines at the labelled ticks only.
pub(crate) fn draw_grid<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    (x_desc, y_desc): (&str, &str),
    x_tick: &dyn Fn(&f64) -> String,
    y_tick: &dyn Fn(&f64) -> String,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>
        + plotters::coord::ranged1d::ValueFormatter<f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>
        + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(font(16.0))
        .axis_desc_style(font(17.0))
        .x_label_formatter(x_tick)
        .y_label_formatter(y_tick)
        .x_labels(10)
        .y_labels(8)
        .bold_line_style(RGBColor(218, 218, 218))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)
}

/// Error of a drawing call as text.
pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    format!("drawing failed: {e}")
}

/// One chart of a figure.
#[derive(Debug, Clone)]
pub enum Panel {
    /// A line chart.
    Line(LineChart),
    /// A heat map.
    Heat(HeatMap),
    /// A histogram.
    Hist(Histogram),
    /// A horizontal bar chart.
    Bar(BarChart),
    /// A line chart with a `diverged` row above a y-axis break.
    Broken(BrokenChart),
}

impl Panel {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        match self {
            Panel::Line(c) => c.draw(area),
            Panel::Heat(c) => c.draw(area),
            Panel::Hist(c) => c.draw(area),
            Panel::Bar(c) => c.draw(area),
            Panel::Broken(c) => c.draw(area),
        }
    }
}

/// A grid of panels (row by row), each `panel_size` px, under an optional title.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title drawn in a strip above the panels (none: no strip).
    pub title: Option<String>,
    /// Rows of the panel grid.
    pub rows: usize,
    /// Columns of the panel grid.
    pub cols: usize,
    /// Width and height of one panel, px.
    pub panel_size: (u32, u32),
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

/// Height of the figure title strip, px (its first line).
const TITLE_HEIGHT: u32 = 44;
/// Height of each further line of a title (lines are separated by `\n`), px.
const TITLE_LINE_HEIGHT: u32 = 27;

/// Height of the title strip of `title`: [`TITLE_HEIGHT`] for its first line, then
/// [`TITLE_LINE_HEIGHT`] for each further one (0 without a title).
fn title_height(title: Option<&str>) -> u32 {
    title.map_or(0, |t| {
        TITLE_HEIGHT + TITLE_LINE_HEIGHT * (t.lines().count().max(1) as u32 - 1)
    })
}

/// Default panel size, px: readable when shown at half size on a page.
pub const PANEL_SIZE: (u32, u32) = (760, 500);

static PANEL_OVERRIDE: std::sync::Mutex<Option<(u32, u32)>> = std::sync::Mutex::new(None);

/// Sets the panel size of every figure made from now on (`--figure-width/--figure-height`), px;
/// text keeps its size, so a larger panel gives the data more room.
pub fn set_panel_size(width: Option<u32>, height: Option<u32>) {
    if width.is_some() || height.is_some() {
        *PANEL_OVERRIDE.lock().unwrap() = Some((
            width.unwrap_or(PANEL_SIZE.0),
            height.unwrap_or(PANEL_SIZE.1),
        ));
    }
}

/// `default` unless [`set_panel_size`] set a size (figures whose own default differs).
pub fn panel_size_or(default: (u32, u32)) -> (u32, u32) {
    PANEL_OVERRIDE.lock().unwrap().unwrap_or(default)
}

/// The panel size in force: [`PANEL_SIZE`] unless [`set_panel_size`] changed it.
pub fn panel_size() -> (u32, u32) {
    PANEL_OVERRIDE.lock().unwrap().unwrap_or(PANEL_SIZE)
}

/// Files written for one figure.
#[derive(Debug, Clone)]
pub struct Written {
    /// The bitmap, `NAME.png`.
    pub png: PathBuf,
    /// The vector drawing, `NAME.svg`.
    pub svg: PathBuf,
    /// Width and height, px (PNG) or user units (SVG).
    pub size: (u32, u32),
}

impl Figure {
    /// One panel of the default size, no overall title.
    pub fn single(panel: Panel) -> Self {
        Self {
            title: None,
            rows: 1,
            cols: 1,
            panel_size: panel_size(),
            panels: vec![panel],
        }
    }

    /// Panels side by side in one row, the default size each, under `title`.
    pub fn row(title: &str, panels: Vec<Panel>) -> Self {
        Self {
            title: Some(title.to_string()),
            rows: 1,
            cols: panels.len().max(1),
            panel_size: panel_size(),
            panels,
        }
    }

    /// Panels in a grid of `cols` columns, the default size each, under `title`.
    pub fn grid(title: &str, cols: usize, panels: Vec<Panel>) -> Self {
        let cols = cols.clamp(1, panels.len().max(1));
        let rows = panels.len().div_ceil(cols).max(1);
        Self {
            title: Some(title.to_string()),
            rows,
            cols,
            panel_size: panel_size(),
            panels,
        }
    }

    /// Total size, px.
    pub fn size(&self) -> (u32, u32) {
        let title = title_height(self.title.as_deref());
        (
            self.panel_size.0 * self.cols as u32,
            self.panel_size.1 * self.rows as u32 + title,
        )
    }

    /// Writes `dir/name.png` and `dir/name.svg` (creating `dir`).
    pub fn save(&self, dir: &Path, name: &str) -> Result<Written> {
        register_fonts();
        std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
        let size = self.size();
        let png = dir.join(format!("{name}.png"));
        let svg = dir.join(format!("{name}.svg"));
        {
            let root = raster::PngBackend::new(&png, size).into_drawing_area();
            self.draw_on(&root).map_err(|message| Error::Plot {
                path: png.clone(),
                writing: false,
                message,
            })?;
            root.present().map_err(|e| Error::Plot {
                path: png.clone(),
                writing: true,
                message: e.to_string(),
            })?;
        }
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            self.draw_on(&root).map_err(|message| Error::Plot {
                path: svg.clone(),
                writing: false,
                message,
            })?;
            root.present().map_err(|e| Error::Plot {
                path: svg.clone(),
                writing: true,
                message: e.to_string(),
            })?;
        }
        Ok(Written { png, svg, size })
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let body = match &self.title {
            Some(t) => {
                let (top, rest) = root.split_vertically(title_height(Some(t)));
                let pos = plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                );
                let (w, _) = top.dim_in_pixel();
                // The first line large, further lines (the run's details) smaller beneath it.
                for (k, line) in t.lines().enumerate() {
                    let (size, y) = if k == 0 {
                        (26.0, TITLE_HEIGHT / 2)
                    } else {
                        (18.0, TITLE_HEIGHT + TITLE_LINE_HEIGHT * (k as u32 - 1) + 10)
                    };
                    top.draw_text(line, &font(size).pos(pos), ((w / 2) as i32, y as i32))
                        .map_err(err)?;
                }
                rest
            }
            None => root.clone(),
        };
        let cells = body.split_evenly((self.rows, self.cols));
        for (panel, area) in self.panels.iter().zip(cells.iter()) {
            panel.draw(area)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::fmt_tick;

    #[test]
    fn tick_labels() {
        assert_eq!(fmt_tick(0.0), "0");
        assert_eq!(fmt_tick(40.0), "40");
        assert_eq!(fmt_tick(0.25), "0.25");
        assert_eq!(fmt_tick(0.1 + 0.2), "0.3");
        assert_eq!(fmt_tick(-0.02), "-0.02");
        assert_eq!(fmt_tick(1.5e-4), "1.5e-4");
        assert_eq!(fmt_tick(123456.0), "1.23e5");
        assert_eq!(fmt_tick(1234.0), "1234");
    }
}
