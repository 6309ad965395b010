//! Line charts with a broken y axis: the finite values on the axis, and a row labelled
//! `diverged` above a break for points whose y is +inf (a diverged run is the worst there is, so
//! it is drawn, not dropped).

use super::line::{widen, Legend, Series};
use super::{color, draw_grid, draw_legend, err, fmt_tick, font, xy_chart, XyChart};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// A line chart whose +inf points sit on a `diverged` row above an axis break.
#[derive(Debug, Clone)]
pub struct BrokenChart {
    /// Title above the chart.
    pub title: String,
    /// The x axis's label, with units.
    pub x_label: String,
    /// The y axis's label, with units.
    pub y_label: String,
    /// The curves; a y of +inf is drawn on the `diverged` row, NaN is skipped.
    pub series: Vec<Series>,
    /// Where the legend goes.
    pub legend: Legend,
}

/// The y layout: the finite range [lo, hi], the break band above it, the `diverged` row, the top.
struct Rows {
    lo: f64,
    hi: f64,
    row: f64,
    top: f64,
}

impl BrokenChart {
    /// An empty chart, legend lower right.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            legend: Legend::LowerRight,
        }
    }

    /// Adds a curve.
    pub fn with_series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// The x range of every point, and the y rows (from the finite y values, padded by 6 %).
    fn layout(&self) -> ((f64, f64), Rows) {
        let pts = || self.series.iter().flat_map(|s| s.points.iter());
        let fold = |f: &dyn Fn(&(f64, f64)) -> Option<f64>| {
            pts()
                .filter_map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                })
        };
        let xs = fold(&|p| p.0.is_finite().then_some(p.0));
        let ys = fold(&|p| p.1.is_finite().then_some(p.1));
        let xs = if xs.0.is_finite() { xs } else { (0.0, 1.0) };
        let ys = if ys.0.is_finite() { ys } else { (0.0, 1.0) };
        let (lo, hi) = widen(ys, 0.06);
        let span = hi - lo;
        let rows = Rows {
            lo,
            hi,
            row: hi + 0.14 * span,
            top: hi + 0.2 * span,
        };
        (widen(xs, 0.0), rows)
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), String> {
        let ((x0, x1), r) = self.layout();
        let mut chart = xy_chart(area, &self.title, 86)
            .build_cartesian_2d(x0..x1, r.lo..r.top)
            .map_err(err)?;
        // No ticks above the break: the row is labelled `diverged` below.
        let y_tick = |v: &f64| {
            if *v <= r.hi {
                fmt_tick(*v)
            } else {
                String::new()
            }
        };
        draw_grid(
            &mut chart,
            (&self.x_label, &self.y_label),
            &|v| fmt_tick(*v),
            &y_tick,
        )?;
        draw_break(&mut chart, area, (x0, x1), &r)?;
        for s in &self.series {
            draw_curve(&mut chart, s, r.row)?;
        }
        let Some(pos) = self.legend.position() else {
            return Ok(());
        };
        draw_legend(&mut chart, pos)
    }
}

/// The break over x range `(x0, x1)`: a white band with dashed edges between the finite range
/// and the row, the row's label (right-aligned in the y label area of `area`, like a tick
/// label) and its grid line.
fn draw_break<'a, DB: DrawingBackend + 'a>(
    chart: &mut XyChart<'a, DB>,
    area: &DrawingArea<DB, Shift>,
    (x0, x1): (f64, f64),
    r: &Rows,
) -> Result<(), String> {
    let row = r.row;
    let span = r.hi - r.lo;
    let (b0, b1) = (r.hi + 0.035 * span, r.hi + 0.075 * span);
    chart
        .draw_series([Rectangle::new([(x0, b0), (x1, b1)], WHITE.filled())])
        .map_err(err)?;
    for y in [b0, b1] {
        chart
            .draw_series([DashedPathElement::new(
                vec![(x0, y), (x1, y)],
                5,
                4,
                color::GRAY.stroke_width(1),
            )])
            .map_err(err)?;
    }
    let (px, py) = chart.backend_coord(&(x0, row));
    let (bx, by) = area.get_base_pixel();
    let style = font(16.0).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Right,
        plotters::style::text_anchor::VPos::Center,
    ));
    area.draw_text("diverged", &style, (px - bx - 8, py - by))
        .map_err(err)?;
    chart
        .draw_series([PathElement::new(
            vec![(x0, row), (x1, row)],
            RGBColor(218, 218, 218),
        )])
        .map_err(err)?;
    Ok(())
}

/// Curve `s` with its legend entry, its +inf points on the `diverged` row at y = `row`.
fn draw_curve<'a, DB: DrawingBackend + 'a>(
    chart: &mut XyChart<'a, DB>,
    s: &Series,
    row: f64,
) -> Result<(), String> {
    let pts: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter(|(x, y)| x.is_finite() && !y.is_nan() && *y != f64::NEG_INFINITY)
        .map(|&(x, y)| (x, if y.is_infinite() { row } else { y }))
        .collect();
    let style = s.color.stroke_width(s.width);
    let drawn = if s.markers {
        chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, s.color.filled())))
    } else if s.dashed {
        chart.draw_series(DashedLineSeries::new(pts, 9, 6, style))
    } else {
        chart.draw_series(LineSeries::new(pts, style))
    }
    .map_err(err)?;
    if let Some(l) = &s.label {
        let (c, markers, dashed) = (s.color, s.markers, s.dashed);
        drawn
            .label(l.as_str())
            .legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                if markers {
                    Circle::new((x + 13, y), 4, c.filled()).into_dyn()
                } else {
                    let gap = if dashed { 4 } else { 0 };
                    DashedPathElement::new(vec![(x, y), (x + 26, y)], 7, gap, style).into_dyn()
                }
            });
    }
    Ok(())
}
