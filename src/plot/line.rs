//! Line charts: several series over one x axis, optional shaded bands (the `±rho(t)` envelope),
//! a legend.

use super::{color, err, fmt_tick, XyChart};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// Most points drawn per series; longer series are thinned by an even stride (a 200 s trajectory
/// at 0.1 s has 2001).
pub const MAX_POINTS: usize = 6000;

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry (none: not in the legend).
    pub label: Option<String>,
    /// (x, y) in data units; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line or dot colour.
    pub color: RGBColor,
    /// Stroke width, px.
    pub width: u32,
    /// Draw the line dashed.
    pub dashed: bool,
    /// Draw the points as markers instead of joining them (a scatter).
    pub markers: bool,
    /// Shape of the markers (with `markers`).
    pub shape: Shape,
}

/// Shape of a scatter's markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// A filled dot (what [`Series::dots`] sets).
    Dot,
    /// A cross `×` (e.g. violating runs, beside dots for the others).
    Cross,
    /// A filled triangle pointing up (e.g. diverged or unsettled runs drawn at the top edge).
    Triangle,
}

impl Series {
    /// A solid 2 px line.
    pub fn line(label: &str, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: Some(label.to_string()),
            points,
            color,
            width: 2,
            dashed: false,
            markers: false,
            shape: Shape::Dot,
        }
    }

    /// Dots, 4 px radius (a scatter).
    pub fn dots(label: &str, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            markers: true,
            ..Self::line(label, points, color)
        }
    }

    /// Markers of `shape` (a scatter).
    pub fn marks(label: &str, points: Vec<(f64, f64)>, color: RGBColor, shape: Shape) -> Self {
        Self {
            shape,
            ..Self::dots(label, points, color)
        }
    }

    /// A vertical dashed line at `x` over the chart's y range (drawn at the y range's ends when
    /// the chart is drawn), e.g. the first violation.
    pub fn vertical(label: &str, x: f64, color: RGBColor) -> Self {
        Self {
            dashed: true,
            ..Self::line(
                label,
                vec![(x, f64::NEG_INFINITY), (x, f64::INFINITY)],
                color,
            )
        }
    }

    /// A dashed 2 px line.
    pub fn dashed(label: &str, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            dashed: true,
            ..Self::line(label, points, color)
        }
    }
}

/// A shaded region between `lo(x)` and `hi(x)`, with its edges drawn dashed in `color`.
#[derive(Debug, Clone)]
pub struct Band {
    /// Legend entry of the edges.
    pub label: Option<String>,
    /// (x, lo, hi) in data units.
    pub points: Vec<(f64, f64, f64)>,
    /// Colour of the edges; the fill is this colour at 10 % opacity.
    pub color: RGBColor,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// Inside the chart, upper right (what [`LineChart::new`] sets).
    UpperRight,
    /// Inside the chart, lower right.
    LowerRight,
    /// Inside the chart, upper left.
    UpperLeft,
    /// Inside the chart, lower left.
    LowerLeft,
    /// No legend.
    None,
}

/// A line chart.
#[derive(Debug, Clone)]
pub struct LineChart {
    /// Title above the chart.
    pub title: String,
    /// Axis labels, with units.
    pub x_label: String,
    /// The y axis's label, with units.
    pub y_label: String,
    /// The curves, drawn in order.
    pub series: Vec<Series>,
    /// The shaded bands, drawn under the curves.
    pub bands: Vec<Band>,
    /// Axis ranges (default: the data's, y padded by 6 %).
    pub x_range: Option<(f64, f64)>,
    /// The y range (default: the data's, padded by 6 %).
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes.
    pub legend: Legend,
    /// A note appended to the x axis's label (e.g. "y clipped: the run diverges"); empty: none.
    pub note: String,
}

impl LineChart {
    /// An empty chart: no series or bands, automatic ranges, legend upper right.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            bands: Vec::new(),
            x_range: None,
            y_range: None,
            legend: Legend::UpperRight,
            note: String::new(),
        }
    }

    /// Adds a curve.
    pub fn with_series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Adds the prescribed-performance envelope `-rho(t) < e < rho(t)` from `(t, rho)` samples: a
    /// light red band with red dashed edges (the paper's Figs. 6 and 11), legend `±ρ(t)`.
    pub fn with_envelope(mut self, t_rho: &[(f64, f64)]) -> Self {
        self.bands.push(Band {
            label: Some("±ρ(t)".into()),
            points: t_rho.iter().map(|&(t, r)| (t, -r, r)).collect(),
            color: color::RED,
        });
        self
    }

    /// Puts the legend at `l`.
    pub fn with_legend(mut self, l: Legend) -> Self {
        self.legend = l;
        self
    }

    /// Fixes the y range to `lo..hi` (data units).
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// The x and y ranges the chart will use.
    pub fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        let mut add = |x: f64, y: f64| {
            if x.is_finite() && y.is_finite() {
                xs = (xs.0.min(x), xs.1.max(x));
                ys = (ys.0.min(y), ys.1.max(y));
            }
        };
        for s in &self.series {
            for &(x, y) in &s.points {
                add(x, y);
            }
        }
        for b in &self.bands {
            for &(x, lo, hi) in &b.points {
                add(x, lo);
                add(x, hi);
            }
        }
        if !xs.0.is_finite() {
            xs = (0.0, 1.0);
            ys = (0.0, 1.0);
        }
        let x = self.x_range.unwrap_or(widen(xs, 0.0));
        let y = self
            .y_range
            .unwrap_or_else(|| self.with_legend_room(widen(ys, 0.06)));
        (x, y)
    }

    /// The y range `(lo, hi)` of the data extended by room for the legend above it (or below,
    /// for a legend at the bottom), so that the legend never covers a point.
    pub fn with_legend_room(&self, (lo, hi): (f64, f64)) -> (f64, f64) {
        let q = legend_share(self.legend_rows(), super::panel_size().1);
        let room = (hi - lo) * q / (1.0 - q);
        match self.legend {
            Legend::UpperRight | Legend::UpperLeft => (lo, hi + room),
            Legend::LowerRight | Legend::LowerLeft => (lo - room, hi),
            Legend::None => (lo, hi),
        }
    }

    /// Rows the legend takes (0 without one).
    fn legend_rows(&self) -> usize {
        if self.legend == Legend::None {
            return 0;
        }
        self.series.iter().filter(|s| s.label.is_some()).count()
            + self.bands.iter().filter(|b| b.label.is_some()).count()
    }

    /// Appends a note to the x axis's label.
    pub fn with_note(mut self, note: &str) -> Self {
        self.note = note.to_string();
        self
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), String> {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let x_desc = if self.note.is_empty() {
            self.x_label.clone()
        } else {
            format!("{}; {}", self.x_label, self.note)
        };
        let mut chart = super::xy_chart(area, &self.title, 76)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        let tick = |v: &f64| fmt_tick(*v);
        super::draw_grid(&mut chart, (&x_desc, &self.y_label), &tick, &tick)?;
        for b in &self.bands {
            draw_band(&mut chart, b, (y0, y1))?;
        }
        for s in &self.series {
            draw_curve(&mut chart, s, (y0, y1))?;
        }
        let Some(pos) = self.legend.position() else {
            return Ok(());
        };
        let any_label = self.series.iter().any(|s| s.label.is_some())
            || self.bands.iter().any(|b| b.label.is_some());
        if any_label {
            super::draw_legend(&mut chart, pos)?;
        }
        Ok(())
    }
}

/// Band `b` clipped to the y range `(y0, y1)`: its fill, then its edges dashed (the upper one
/// carries the legend entry).
fn draw_band<'a, DB: DrawingBackend + 'a>(
    chart: &mut XyChart<'a, DB>,
    b: &Band,
    (y0, y1): (f64, f64),
) -> Result<(), String> {
    let pts: Vec<(f64, f64, f64)> = thin(&b.points)
        .into_iter()
        .map(|(x, lo, hi)| (x, lo.clamp(y0, y1), hi.clamp(y0, y1)))
        .collect();
    let mut poly: Vec<(f64, f64)> = pts.iter().map(|&(x, _, hi)| (x, hi)).collect();
    poly.extend(pts.iter().rev().map(|&(x, lo, _)| (x, lo)));
    chart
        .draw_series(std::iter::once(Polygon::new(
            poly,
            b.color.mix(0.10).filled(),
        )))
        .map_err(err)?;
    let style = b.color.stroke_width(2);
    for (k, edge) in [
        pts.iter().map(|&(x, _, hi)| (x, hi)).collect::<Vec<_>>(),
        pts.iter().map(|&(x, lo, _)| (x, lo)).collect(),
    ]
    .into_iter()
    .enumerate()
    {
        let drawn = chart
            .draw_series(DashedLineSeries::new(edge, 9, 6, style))
            .map_err(err)?;
        if k == 0 {
            if let Some(l) = &b.label {
                drawn.label(l.as_str()).legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 26, y)], 7, 4, style)
                });
            }
        }
    }
    Ok(())
}

/// Curve `s` (markers, a dashed or a solid line) with its legend entry. Points beyond the y range
/// `(y0, y1)` are drawn at its edge (a diverging run's 1e30 would otherwise leave the drawing);
/// vertical lines span it.
fn draw_curve<'a, DB: DrawingBackend + 'a>(
    chart: &mut XyChart<'a, DB>,
    s: &Series,
    (y0, y1): (f64, f64),
) -> Result<(), String> {
    let clip = |(x, y): (f64, f64)| (x, y.clamp(y0, y1));
    let vertical = s.points.len() == 2 && s.points.iter().all(|p| p.1.is_infinite());
    let pts: Vec<(f64, f64)> = thin(&s.points)
        .into_iter()
        .filter(|(x, y)| x.is_finite() && (y.is_finite() || vertical))
        .map(clip)
        .collect();
    let style = s.color.stroke_width(s.width);
    let drawn = if s.markers {
        let c = s.color;
        let shape = s.shape;
        chart
            .draw_series(pts.into_iter().map(move |p| marker(p, shape, c)))
            .map_err(err)?
    } else if s.dashed {
        chart
            .draw_series(DashedLineSeries::new(pts, 9, 6, style))
            .map_err(err)?
    } else {
        chart
            .draw_series(LineSeries::new(pts, style))
            .map_err(err)?
    };
    if let (Some(l), true) = (&s.label, s.markers) {
        // A scatter's legend entry is its marker, not a line.
        let (c, shape) = (s.color, s.shape);
        drawn
            .label(l.as_str())
            .legend(move |(x, y)| marker((x + 13, y), shape, c));
    } else if let Some(l) = &s.label {
        let dashed = s.dashed;
        drawn.label(l.as_str()).legend(move |(x, y)| {
            let pts = vec![(x, y), (x + 26, y)];
            if dashed {
                DashedPathElement::new(pts, 7, 4, style)
            } else {
                DashedPathElement::new(pts, 26, 0, style)
            }
        });
    }
    Ok(())
}

impl Legend {
    /// Where plotters puts the legend box (`None`: no legend).
    pub(crate) fn position(self) -> Option<SeriesLabelPosition> {
        match self {
            Legend::UpperRight => Some(SeriesLabelPosition::UpperRight),
            Legend::LowerRight => Some(SeriesLabelPosition::LowerRight),
            Legend::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
            Legend::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
            Legend::None => None,
        }
    }
}

/// Legend row height, px (a 15 px label and its spacing, as drawn by `plot::draw_legend`).
const LEGEND_ROW_PX: f64 = 28.0;
/// The legend box's margin to the plotting area's edge and its padding, px.
const LEGEND_PAD_PX: f64 = 30.0;
/// What a panel of height `panel_h` px keeps for other than the plotting area (margins, caption,
/// x labels: see [`LineChart::draw`]), px.
const PANEL_CHROME_PX: f64 = 104.0;

/// Share of the plotting area's height that a legend of `rows` rows takes in a panel `panel_h` px
/// high (at most 0.7: a legend taller than that leaves the data too little room anyway).
fn legend_share(rows: usize, panel_h: u32) -> f64 {
    if rows == 0 {
        return 0.0;
    }
    let plot_h = (panel_h as f64 - PANEL_CHROME_PX).max(1.0);
    ((LEGEND_ROW_PX * rows as f64 + LEGEND_PAD_PX) / plot_h).min(0.7)
}

/// A marker of `shape` at `p` (a data point, or a pixel in a legend).
fn marker<DB: DrawingBackend, C: Clone + 'static>(
    p: C,
    shape: Shape,
    c: RGBColor,
) -> DynElement<'static, DB, C> {
    match shape {
        Shape::Dot => Circle::new(p, 4, c.filled()).into_dyn(),
        Shape::Cross => Cross::new(p, 5, c.stroke_width(2)).into_dyn(),
        Shape::Triangle => TriangleMarker::new(p, 6, c.filled()).into_dyn(),
    }
}

/// `(lo, hi)` widened by `pad` of its span on each side (a degenerate range by a little).
pub(crate) fn widen((lo, hi): (f64, f64), pad: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 0.0 || !span.is_finite() {
        let d = lo.abs() * 0.1 + 1e-9;
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}

/// Every k-th point so that at most [`MAX_POINTS`] remain (the last one always kept).
fn thin<T: Copy>(pts: &[T]) -> Vec<T> {
    if pts.len() <= MAX_POINTS {
        return pts.to_vec();
    }
    let stride = pts.len().div_ceil(MAX_POINTS);
    let mut out: Vec<T> = pts.iter().step_by(stride).copied().collect();
    if !(pts.len() - 1).is_multiple_of(stride) {
        out.push(pts[pts.len() - 1]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 27, item 2: the legend covered scatter points. The y range keeps the legend's rows
    /// (28 px each and 30 px of padding, of the ~396 px plotting area of a 500 px panel) free of
    /// data, above it for a legend at the top, below for one at the bottom.
    #[test]
    fn the_legend_gets_room_beside_the_data() {
        let pts = vec![(0.0, 0.0), (1.0, 1.0)];
        let chart = |legend: Legend| {
            let mut c = LineChart::new("t", "x", "y").with_legend(legend);
            for k in 0..4 {
                c = c.with_series(Series::dots(&format!("s{k}"), pts.clone(), color::BLUE));
            }
            c
        };
        let (lo, hi) = widen((0.0, 1.0), 0.06);
        let free = (28.0 * 4.0 + 30.0) / (500.0 - 104.0);
        let (_, (y0, y1)) = chart(Legend::UpperRight).ranges();
        assert_eq!(y0, lo);
        assert!(((y1 - hi) / (y1 - y0) - free).abs() < 1e-12, "{y0} {y1}");
        let (_, (y0, y1)) = chart(Legend::LowerLeft).ranges();
        assert_eq!(y1, hi);
        assert!(((lo - y0) / (y1 - y0) - free).abs() < 1e-12, "{y0} {y1}");
        let (_, y) = chart(Legend::None).ranges();
        assert_eq!(y, (lo, hi), "no legend, no room");
    }
}
