//! Heat maps: a value per cell of a (possibly non-uniform, possibly logarithmic) grid, a colour
//! bar, optional cell annotations, and an outlined region (e.g. the sweep cells that stay inside
//! the envelope).

use super::{color, err, fmt_tick, font};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::BackendCoord;

/// Scale of an axis (or of the colour).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear in the value.
    Linear,
    /// Logarithmic in the value (positive values only).
    Log,
}

impl Scale {
    /// `Log` when `values` (sorted, distinct, at least 3) are positive and evenly spaced in ln x
    /// but not in x (a `logspace` axis); `Linear` otherwise.
    pub fn detect(values: &[f64]) -> Scale {
        if values.len() >= 3 && !evenly_spaced(values) && log_evenly_spaced(values) {
            Scale::Log
        } else {
            Scale::Linear
        }
    }
}

/// Whether sorted `values` (at least 2) are evenly spaced, to 1e-6 of the largest step.
pub fn evenly_spaced(values: &[f64]) -> bool {
    let steps: Vec<f64> = values.windows(2).map(|w| w[1] - w[0]).collect();
    let (lo, hi) = steps
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    !steps.is_empty() && hi - lo <= 1e-6 * hi.abs()
}

/// Whether sorted `values` are all positive and evenly spaced in ln x (a `logspace` axis).
pub fn log_evenly_spaced(values: &[f64]) -> bool {
    let logs: Option<Vec<f64>> = values
        .iter()
        .map(|&x| (x > 0.0 && x.is_finite()).then(|| x.ln()))
        .collect();
    logs.map(|l| evenly_spaced(&l)).unwrap_or(false)
}

/// Cell edges around sorted cell centres: midpoints between neighbours (geometric ones for a log
/// axis), the outer edges mirrored. One value gets a cell of +-10 % (or +-0.5 around 0).
pub fn edges_from_centers(values: &[f64], scale: Scale) -> Vec<f64> {
    match values.len() {
        0 => vec![0.0, 1.0],
        1 => {
            let v = values[0];
            let d = if v == 0.0 { 0.5 } else { 0.1 * v.abs() };
            vec![v - d, v + d]
        }
        n => {
            let mid = |a: f64, b: f64| match scale {
                Scale::Linear => 0.5 * (a + b),
                Scale::Log => (a * b).sqrt(),
            };
            let mut e = Vec::with_capacity(n + 1);
            let first = match scale {
                Scale::Linear => values[0] - 0.5 * (values[1] - values[0]),
                Scale::Log => values[0] / (values[1] / values[0]).sqrt(),
            };
            e.push(first);
            for w in values.windows(2) {
                e.push(mid(w[0], w[1]));
            }
            let last = match scale {
                Scale::Linear => values[n - 1] + 0.5 * (values[n - 1] - values[n - 2]),
                Scale::Log => values[n - 1] * (values[n - 1] / values[n - 2]).sqrt(),
            };
            e.push(last);
            e
        }
    }
}

/// Colour map of a heat map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorMap {
    /// Sequential (viridis): low dark blue, high yellow.
    Viridis,
    /// Diverging, symmetric about 0: negative blue, 0 white, positive red.
    Diverging,
}

/// A heat map.
#[derive(Debug, Clone)]
pub struct HeatMap {
    /// Title above the chart.
    pub title: String,
    /// Axis and colour-bar labels, with units.
    pub x_label: String,
    /// The y axis's label, with units.
    pub y_label: String,
    /// The colour bar's label, with units.
    pub z_label: String,
    /// Cell edges (nx + 1 and ny + 1 values, increasing), data units.
    pub x_edges: Vec<f64>,
    /// The y cell edges (ny + 1 values, increasing), data units.
    pub y_edges: Vec<f64>,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// `z[iy][ix]`; `None` draws the cell grey ("no value").
    pub z: Vec<Vec<Option<f64>>>,
    /// The colour map.
    pub color_map: ColorMap,
    /// Colour scale (`Log` needs positive values; non-positive ones are drawn at the low end).
    pub z_scale: Scale,
    /// Colour range (default: the data's; symmetric about 0 for `Diverging`).
    pub z_range: Option<(f64, f64)>,
    /// Cells inside the region to outline, `[iy][ix]`; its boundary is drawn as a thick black line.
    pub outline: Option<Vec<Vec<bool>>>,
    /// What the outline means, written under the chart beside a sample of the line.
    pub outline_label: Option<String>,
    /// Write each cell's value in it (for small grids).
    pub annotate: bool,
    /// Tick labels at exactly these x / y values (e.g. a sweep axis's values, at the cell centres)
    /// instead of automatic round ones (1-2-5 per decade on a log axis); thinned to at most 12.
    pub x_ticks: Option<Vec<f64>>,
    /// The same for the y axis.
    pub y_ticks: Option<Vec<f64>>,
    /// Points marked over the cells (the best cell, a reference design), each described on a
    /// line of its own under the chart.
    pub marks: Vec<Mark>,
}

/// A point marked on a heat map.
#[derive(Debug, Clone)]
pub struct Mark {
    /// Where, data units.
    pub x: f64,
    /// Where, data units.
    pub y: f64,
    /// How it is drawn.
    pub shape: MarkShape,
    /// What it is, written under the chart beside a sample of the shape.
    pub label: String,
}

/// Shape of a [`Mark`]: white with a black rim, visible on every colour of the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkShape {
    /// A ring around the point.
    Ring,
    /// A cross `×` on the point.
    Cross,
}

/// Half size of a ring, px: wide enough to leave a cell's annotation readable inside it.
const RING_PX: i32 = 26;
/// Half size of a cross, px.
const CROSS_PX: i32 = 16;
/// Half size of a mark's sample in the strip under the chart, px.
const SAMPLE_PX: i32 = 8;
/// Height of a line of the legend strip under the chart, px.
const NOTE_LINE_PX: u32 = 24;

/// A mark's shape at `p` (data or pixel coordinates), `r` px (0: the size on the map), black over
/// white so it shows on any cell.
fn mark_element<DB: DrawingBackend, C: Clone + 'static>(
    p: C,
    shape: MarkShape,
    r: i32,
) -> [DynElement<'static, DB, C>; 2] {
    let r = match (r, shape) {
        (0, MarkShape::Ring) => RING_PX,
        (0, MarkShape::Cross) => CROSS_PX,
        _ => r,
    };
    let (wide, thin) = (WHITE.stroke_width(5), color::BLACK.stroke_width(2));
    match shape {
        MarkShape::Ring => [
            Circle::new(p.clone(), r, wide).into_dyn(),
            Circle::new(p, r, thin).into_dyn(),
        ],
        MarkShape::Cross => [
            Cross::new(p.clone(), r, wide).into_dyn(),
            Cross::new(p, r, thin).into_dyn(),
        ],
    }
}

/// Where the chart ended up, absolute px: the plotting area's top and bottom, and the positions
/// of explicit ticks (x ticks at the bottom edge, y ticks at the left edge) with their values.
struct Frame {
    top: i32,
    foot: i32,
    x_ticks: Vec<(BackendCoord, f64)>,
    y_ticks: Vec<(BackendCoord, f64)>,
}

/// Width of the colour-bar strip, px.
const BAR_WIDTH: u32 = 140;

/// The explicit ticks of `frame` (x along the bottom edge, y along the left edge of `main`'s
/// plotting area): a 5 px tick and its value.
fn draw_explicit_ticks<DB: DrawingBackend>(
    main: &DrawingArea<DB, Shift>,
    frame: &Frame,
) -> Result<(), String> {
    let (bx, by) = main.get_base_pixel();
    let tick = color::BLACK.stroke_width(1);
    for &((px, py), v) in &frame.x_ticks {
        let (x, y) = (px - bx, py - by);
        main.draw(&PathElement::new(vec![(x, y), (x, y + 5)], tick))
            .map_err(err)?;
        main.draw_text(
            &fmt_tick(v),
            &font(16.0).pos(Pos::new(HPos::Center, VPos::Top)),
            (x, y + 8),
        )
        .map_err(err)?;
    }
    for &((px, py), v) in &frame.y_ticks {
        let (x, y) = (px - bx, py - by);
        main.draw(&PathElement::new(vec![(x - 5, y), (x, y)], tick))
            .map_err(err)?;
        main.draw_text(
            &fmt_tick(v),
            &font(16.0).pos(Pos::new(HPos::Right, VPos::Center)),
            (x - 8, y),
        )
        .map_err(err)?;
    }
    Ok(())
}

impl HeatMap {
    /// The colour range used.
    pub fn z_limits(&self) -> (f64, f64) {
        if let Some(r) = self.z_range {
            return r;
        }
        let vals = self
            .z
            .iter()
            .flatten()
            .flatten()
            .copied()
            .filter(|v| v.is_finite() && (self.z_scale == Scale::Linear || *v > 0.0));
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        match self.color_map {
            ColorMap::Diverging => {
                let m = lo.abs().max(hi.abs()).max(1e-300);
                (-m, m)
            }
            ColorMap::Viridis if hi > lo => (lo, hi),
            ColorMap::Viridis => super::line::widen((lo, hi), 0.0),
        }
    }

    /// Colour of a value.
    pub fn color_of(&self, z: f64) -> RGBColor {
        let (lo, hi) = self.z_limits();
        let f = |v: f64| match self.z_scale {
            Scale::Log => v.max(lo).log10(),
            Scale::Linear => v,
        };
        // Values outside the range (a clamped `z_range`) take the end colours.
        let t = ((f(z) - f(lo)) / (f(hi) - f(lo))).clamp(0.0, 1.0);
        match self.color_map {
            ColorMap::Viridis => color::viridis(t),
            ColorMap::Diverging => color::diverging(t),
        }
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), String> {
        let (w, h) = area.dim_in_pixel();
        let (main, bar) = area.split_horizontally(w.saturating_sub(BAR_WIDTH));
        // The outline's legend and the marks' get a strip of their own under the chart.
        let lines = self.outline_label.is_some() as u32 + self.marks.len() as u32;
        let (main, note) = if lines > 0 {
            main.split_vertically(h.saturating_sub(10 + NOTE_LINE_PX * lines))
        } else {
            (main.clone(), main.clone())
        };
        let frame = self.draw_chart(&main)?;
        self.draw_notes(&note)?;
        draw_explicit_ticks(&main, &frame)?;
        let base = bar.get_base_pixel().1;
        self.draw_bar(&bar, frame.top - base, frame.foot - base)
    }

    /// The chart in `main` on the axes' scales: its axes, cells, annotations, outline and marks;
    /// returns where it ended up.
    fn draw_chart<DB: DrawingBackend>(
        &self,
        main: &DrawingArea<DB, Shift>,
    ) -> Result<Frame, String> {
        let bottom = 58;
        let (x0, x1) = (self.x_edges[0], *self.x_edges.last().unwrap());
        let (y0, y1) = (self.y_edges[0], *self.y_edges.last().unwrap());
        let explicit = |given: &Option<Vec<f64>>, scale: Scale, lo: f64, hi: f64| {
            given
                .clone()
                .or_else(|| (scale == Scale::Log).then(|| ticks(lo, hi, Scale::Log)))
        };
        let xt = explicit(&self.x_ticks, self.x_scale, x0, x1);
        let yt = explicit(&self.y_ticks, self.y_scale, y0, y1);
        // Room for the longest explicit y tick label (about 9 px a character at 16 px).
        let y_area = yt
            .as_deref()
            .map(|t| {
                t.iter()
                    .map(|&v| fmt_tick(v).chars().count())
                    .max()
                    .unwrap_or(4)
            })
            .map(|n| (36 + 9 * n as u32).clamp(76, 130))
            .unwrap_or(76);
        macro_rules! go {
            ($xr:expr, $yr:expr) => {{
                let chart = ChartBuilder::on(main)
                    .caption(&self.title, font(21.0))
                    .margin(10)
                    .margin_right(14)
                    .x_label_area_size(bottom)
                    .y_label_area_size(y_area)
                    .build_cartesian_2d($xr, $yr)
                    .map_err(err)?;
                self.draw_cells(chart, xt.as_deref(), yt.as_deref())
            }};
        }
        match (self.x_scale, self.y_scale) {
            (Scale::Linear, Scale::Linear) => go!(x0..x1, y0..y1),
            (Scale::Log, Scale::Linear) => go!((x0..x1).log_scale(), y0..y1),
            (Scale::Linear, Scale::Log) => go!(x0..x1, (y0..y1).log_scale()),
            (Scale::Log, Scale::Log) => go!((x0..x1).log_scale(), (y0..y1).log_scale()),
        }
    }

    /// The strip `note` under the chart: a sample of the outline beside what it means, then one
    /// line per mark.
    fn draw_notes<DB: DrawingBackend>(&self, note: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let x = 90;
        let mut y = 14;
        if let Some(label) = &self.outline_label {
            note.draw(&Rectangle::new(
                [(x, y - 8), (x + 26, y + 8)],
                color::BLACK.stroke_width(3),
            ))
            .map_err(err)?;
            note.draw_text(
                label,
                &font(15.0).pos(Pos::new(HPos::Left, VPos::Center)),
                (x + 36, y),
            )
            .map_err(err)?;
            y += NOTE_LINE_PX as i32;
        }
        for m in &self.marks {
            // A sample of the shape, a little smaller than on the map, then what it marks.
            for e in mark_element((x + 13, y), m.shape, SAMPLE_PX) {
                note.draw(&e).map_err(err)?;
            }
            note.draw_text(
                &m.label,
                &font(15.0).pos(Pos::new(HPos::Left, VPos::Center)),
                (x + 36, y),
            )
            .map_err(err)?;
            y += NOTE_LINE_PX as i32;
        }
        Ok(())
    }

    /// Draws axes, cells, annotations and the outline; returns the plotting area's top and bottom,
    /// absolute px.
    fn draw_cells<'a, DB, X, Y>(
        &self,
        mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
        xt: Option<&[f64]>,
        yt: Option<&[f64]>,
    ) -> Result<Frame, String>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64> + ValueFormatter<f64>,
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        self.draw_axes(&mut chart, xt, yt)?;
        let (nx, ny) = (self.x_edges.len() - 1, self.y_edges.len() - 1);
        let xe = &self.x_edges;
        let ye = &self.y_edges;
        let cells = (0..ny).flat_map(|iy| (0..nx).map(move |ix| (ix, iy)));
        chart
            .draw_series(cells.map(|(ix, iy)| {
                let c = match self.value(ix, iy) {
                    Some(v) if v.is_finite() => self.color_of(v),
                    _ => color::MISSING,
                };
                Rectangle::new([(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])], c.filled())
            }))
            .map_err(err)?;
        if self.annotate && nx > 0 && ny > 0 {
            self.annotate_cells(&mut chart)?;
        }
        if let Some(inside) = &self.outline {
            let style = color::BLACK.stroke_width(4);
            chart
                .draw_series(
                    self.outline_segments(inside)
                        .into_iter()
                        .map(|s| PathElement::new(s, style)),
                )
                .map_err(err)?;
        }
        for m in &self.marks {
            chart
                .draw_series(mark_element((m.x, m.y), m.shape, 0))
                .map_err(err)?;
        }
        let (_, ys) = chart.plotting_area().get_pixel_range();
        let (x_lo, y_lo) = (xe[0], ye[0]);
        let x_ticks = xt
            .map(thin_ticks)
            .unwrap_or_default()
            .into_iter()
            .map(|v| (chart.backend_coord(&(v, y_lo)), v))
            .collect();
        let y_ticks = yt
            .map(thin_ticks)
            .unwrap_or_default()
            .into_iter()
            .map(|v| (chart.backend_coord(&(x_lo, v)), v))
            .collect();
        Ok(Frame {
            top: ys.start,
            foot: ys.end,
            x_ticks,
            y_ticks,
        })
    }

    /// The value of cell `(ix, iy)`, if it has one.
    fn value(&self, ix: usize, iy: usize) -> Option<f64> {
        self.z.get(iy).and_then(|r| r.get(ix)).copied().flatten()
    }

    /// The axes, their labels and (without explicit ticks `xt` / `yt`, which are drawn
    /// afterwards) their round tick labels; no grid lines.
    fn draw_axes<'a, DB, X, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
        xt: Option<&[f64]>,
        yt: Option<&[f64]>,
    ) -> Result<(), String>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64> + ValueFormatter<f64>,
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style(font(16.0))
            .axis_desc_style(font(17.0))
            .x_label_formatter(&|v| {
                if xt.is_some() {
                    String::new()
                } else {
                    fmt_tick(*v)
                }
            })
            .y_label_formatter(&|v| {
                if yt.is_some() {
                    String::new()
                } else {
                    fmt_tick(*v)
                }
            })
            .x_labels(if xt.is_some() { 0 } else { 10 })
            .y_labels(if yt.is_some() { 0 } else { 8 })
            .draw()
            .map_err(err)
    }

    /// Each cell's value written at its centre, sized to the cell ("–" where it has none).
    fn annotate_cells<'a, DB, X, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    ) -> Result<(), String>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let (nx, ny) = (self.x_edges.len() - 1, self.y_edges.len() - 1);
        let xe = &self.x_edges;
        let ye = &self.y_edges;
        let center = |e: &[f64], i: usize, s: Scale| match s {
            Scale::Linear => 0.5 * (e[i] + e[i + 1]),
            Scale::Log => (e[i] * e[i + 1]).sqrt(),
        };
        let p0 = chart.backend_coord(&(xe[0], ye[0]));
        let p1 = chart.backend_coord(&(xe[nx], ye[ny]));
        let cell_w = (p1.0 - p0.0).abs() as f64 / nx as f64;
        let cell_h = (p1.1 - p0.1).abs() as f64 / ny as f64;
        let size = (cell_w / 4.2).min(cell_h / 1.8).clamp(9.0, 16.0);
        let mut texts = Vec::new();
        for iy in 0..ny {
            for ix in 0..nx {
                let (s, c) = match self.value(ix, iy) {
                    Some(v) if v.is_finite() => (short(v), color::text_on(self.color_of(v))),
                    _ => ("–".to_string(), color::BLACK),
                };
                let mut style = font(size).pos(Pos::new(HPos::Center, VPos::Center));
                style.color = c.to_backend_color();
                texts.push(Text::new(
                    s,
                    (center(xe, ix, self.x_scale), center(ye, iy, self.y_scale)),
                    style,
                ));
            }
        }
        chart.draw_series(texts).map_err(err)?;
        Ok(())
    }

    /// The boundary of the region `inside` (`[iy][ix]`) as segments along cell edges, data units:
    /// each side of an inside cell that borders a cell outside it (or the map's edge).
    fn outline_segments(&self, inside: &[Vec<bool>]) -> Vec<Vec<(f64, f64)>> {
        let (nx, ny) = (self.x_edges.len() - 1, self.y_edges.len() - 1);
        let xe = &self.x_edges;
        let ye = &self.y_edges;
        let is_in = |ix: isize, iy: isize| -> bool {
            ix >= 0
                && iy >= 0
                && (iy as usize) < ny
                && (ix as usize) < nx
                && inside
                    .get(iy as usize)
                    .and_then(|r| r.get(ix as usize))
                    .copied()
                    .unwrap_or(false)
        };
        let mut segs = Vec::new();
        for iy in 0..ny as isize {
            for ix in 0..nx as isize {
                if !is_in(ix, iy) {
                    continue;
                }
                let (xa, xb) = (xe[ix as usize], xe[ix as usize + 1]);
                let (ya, yb) = (ye[iy as usize], ye[iy as usize + 1]);
                if !is_in(ix - 1, iy) {
                    segs.push(vec![(xa, ya), (xa, yb)]);
                }
                if !is_in(ix + 1, iy) {
                    segs.push(vec![(xb, ya), (xb, yb)]);
                }
                if !is_in(ix, iy - 1) {
                    segs.push(vec![(xa, ya), (xb, ya)]);
                }
                if !is_in(ix, iy + 1) {
                    segs.push(vec![(xa, yb), (xb, yb)]);
                }
            }
        }
        segs
    }

    /// The colour bar in its strip `bar`, from `top` to `foot` (px within the strip): the colours,
    /// a frame, ticks with labels at round values, and the z label rotated along the right edge.
    fn draw_bar<DB: DrawingBackend>(
        &self,
        bar: &DrawingArea<DB, Shift>,
        top: i32,
        foot: i32,
    ) -> Result<(), String> {
        let (lo, hi) = self.z_limits();
        let (w, _) = bar.dim_in_pixel();
        let (x0, x1) = (10, 40);
        let f = |v: f64| match self.z_scale {
            Scale::Linear => v,
            Scale::Log => v.max(f64::MIN_POSITIVE).log10(),
        };
        let (flo, fhi) = (f(lo), f(hi));
        let inv = |u: f64| match self.z_scale {
            Scale::Linear => u,
            Scale::Log => 10f64.powf(u),
        };
        let span = (foot - top).max(1);
        for py in top..foot {
            // Pixel row py shows the value at its centre; top is hi.
            let u = fhi - (fhi - flo) * ((py - top) as f64 + 0.5) / span as f64;
            bar.draw(&Rectangle::new(
                [(x0, py), (x1, py + 1)],
                self.color_of(inv(u)).filled(),
            ))
            .map_err(err)?;
        }
        bar.draw(&Rectangle::new(
            [(x0, top), (x1, foot)],
            color::GRAY.stroke_width(1),
        ))
        .map_err(err)?;
        let label = font(15.0).pos(Pos::new(HPos::Left, VPos::Center));
        for v in ticks(lo, hi, self.z_scale) {
            let py = top + ((fhi - f(v)) / (fhi - flo) * span as f64).round() as i32;
            bar.draw(&PathElement::new(
                vec![(x1, py), (x1 + 5, py)],
                color::BLACK.stroke_width(1),
            ))
            .map_err(err)?;
            bar.draw_text(&fmt_tick(v), &label, (x1 + 8, py))
                .map_err(err)?;
        }
        let desc = font(17.0)
            .transform(FontTransform::Rotate90)
            .pos(Pos::new(HPos::Center, VPos::Center));
        bar.draw_text(&self.z_label, &desc, (w as i32 - 22, (top + foot) / 2))
            .map_err(err)?;
        Ok(())
    }
}

/// Round tick values inside `[lo, hi]`: a 1-2-5 step giving about 6 of them (linear), or powers of ten
/// (with 2 and 5 between them when the range spans fewer than three decades) (log).
pub fn ticks(lo: f64, hi: f64, scale: Scale) -> Vec<f64> {
    if !lo.is_finite() || !hi.is_finite() || hi <= lo {
        return vec![lo];
    }
    let eps = 1e-9 * (hi - lo);
    match scale {
        Scale::Linear => {
            // The 1-2-5 step giving the count nearest 6.
            let raw = (hi - lo) / 6.0;
            let mag = 10f64.powf(raw.log10().floor());
            let count = |s: f64| ((hi - lo) / s - 6.0).abs();
            let step = [1.0, 2.0, 5.0, 10.0]
                .iter()
                .map(|m| m * mag)
                .min_by(|a, b| count(*a).total_cmp(&count(*b)))
                .unwrap();
            let mut v = (lo / step).ceil() * step;
            let mut out = Vec::new();
            while v <= hi + eps {
                out.push(if v.abs() < 1e-9 * step { 0.0 } else { v });
                v += step;
            }
            out
        }
        Scale::Log => {
            let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
            let mults: &[f64] = if (hi / lo).log10() < 3.0 {
                &[1.0, 2.0, 5.0]
            } else {
                &[1.0]
            };
            let mut out = Vec::new();
            for k in a..=b {
                for m in mults {
                    let v = m * 10f64.powi(k);
                    if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                        out.push(v);
                    }
                }
            }
            out
        }
    }
}

/// At most 12 of `values`, evenly picked (first and last kept).
fn thin_ticks(values: &[f64]) -> Vec<f64> {
    let n = values.len();
    if n <= 12 {
        return values.to_vec();
    }
    let stride = n.div_ceil(12);
    values.iter().step_by(stride).copied().collect()
}

/// A cell annotation: 3 significant digits.
fn short(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-2..1e4).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace("e-0", "e-").replace("e0", "e");
    }
    let decimals = if a == 0.0 {
        0
    } else {
        (2 - a.log10().floor() as i32).clamp(0, 4) as usize
    };
    let s = format!("{v:.decimals$}");
    // 0.99992 is inside the envelope: never written as 1.000, the boundary.
    if (0.0..1.0).contains(&v) && s.parse::<f64>().is_ok_and(|p| p >= 1.0) {
        return crate::metrics::registry::fixed_below_one(v, 4);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value just below 1 (max |e|/ρ = 0.99992 of the envelope sweep) read "1.000" in its cell.
    #[test]
    fn a_cell_below_one_never_reads_one() {
        assert_eq!(short(0.99992), "0.9999");
        assert_eq!(short(0.99999), "0.9999");
        assert_eq!(short(0.9991), "0.999");
        assert_eq!(short(1.0), "1.00");
    }

    #[test]
    fn scales_and_edges() {
        assert_eq!(Scale::detect(&[5.0, 10.0, 15.0, 20.0]), Scale::Linear);
        let log: Vec<f64> = (0..6)
            .map(|k| 0.01 * (20f64).powf(k as f64 / 5.0))
            .collect();
        assert_eq!(Scale::detect(&log), Scale::Log);
        let e = edges_from_centers(&[5.0, 10.0, 15.0], Scale::Linear);
        assert_eq!(e, vec![2.5, 7.5, 12.5, 17.5]);
        let e = edges_from_centers(&[1.0, 4.0], Scale::Log);
        assert!(
            (e[0] - 0.5).abs() < 1e-12 && (e[1] - 2.0).abs() < 1e-12 && (e[2] - 8.0).abs() < 1e-12
        );
        assert_eq!(short(0.9642), "0.964");
        assert_eq!(short(16.17), "16.2");
        assert_eq!(short(250.0), "250");
        let t = ticks(-0.35, 0.35, Scale::Linear);
        assert_eq!(t.len(), 7);
        assert!(t
            .iter()
            .zip([-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3])
            .all(|(a, b)| (a - b).abs() < 1e-12));
        assert_eq!(ticks(0.9, 16.0, Scale::Log), vec![1.0, 2.0, 5.0, 10.0]);
    }
}
