//! Histograms of a sample (e.g. a metric over Monte Carlo instances), with marker lines.

use super::heatmap::Scale;
use super::{color, err, fmt_tick};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// A histogram.
#[derive(Debug, Clone)]
pub struct Histogram {
    /// Title of the plot.
    pub title: String,
    /// Axis label of the values, with units.
    pub x_label: String,
    /// The sample; non-finite values (and non-positive ones on a log axis) are left out and counted
    /// in the legend.
    pub values: Vec<f64>,
    /// Number of bins (0: automatic, Freedman-Diaconis, 5..=40).
    pub bins: usize,
    /// Bins of equal width in x (`Linear`) or in log10 x (`Log`).
    pub x_scale: Scale,
    /// Vertical marker lines: (x, legend text), e.g. the envelope boundary |e|/rho = 1.
    pub markers: Vec<(f64, String)>,
    /// Colour of the bars (blue by default).
    pub color: RGBColor,
}

impl Histogram {
    /// A histogram of `values`: automatic bins, no markers, blue; a log axis when every value is
    /// positive and they span more than a factor 50, else linear.
    pub fn new(title: &str, x_label: &str, values: Vec<f64>) -> Self {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let x_scale = if !finite.is_empty() && finite.iter().all(|&v| v > 0.0) {
            let (lo, hi) = finite
                .iter()
                .fold((f64::INFINITY, 0f64), |(a, b), &v| (a.min(v), b.max(v)));
            if hi / lo > 50.0 {
                Scale::Log
            } else {
                Scale::Linear
            }
        } else {
            Scale::Linear
        };
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            values,
            bins: 0,
            x_scale,
            markers: Vec::new(),
            color: color::BLUE,
        }
    }

    /// Adds a vertical marker line at `x` with legend text `label`.
    pub fn with_marker(mut self, x: f64, label: &str) -> Self {
        self.markers.push((x, label.to_string()));
        self
    }

    /// The values that are drawn.
    fn used(&self) -> Vec<f64> {
        self.values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && (self.x_scale == Scale::Linear || *v > 0.0))
            .collect()
    }

    /// Bin edges and counts.
    pub fn bins(&self) -> (Vec<f64>, Vec<usize>) {
        let mut v = self.used();
        v.sort_by(f64::total_cmp);
        let f = |x: f64| {
            if self.x_scale == Scale::Log {
                x.log10()
            } else {
                x
            }
        };
        let g = |x: f64| {
            if self.x_scale == Scale::Log {
                10f64.powf(x)
            } else {
                x
            }
        };
        if v.is_empty() {
            return (vec![0.0, 1.0], vec![0]);
        }
        let (lo, hi) = (f(v[0]), f(v[v.len() - 1]));
        let n = v.len() as f64;
        let bins = if self.bins > 0 {
            self.bins
        } else if hi > lo {
            let q = |p: f64| f(v[((n - 1.0) * p).round() as usize]);
            let iqr = q(0.75) - q(0.25);
            let width = if iqr > 0.0 {
                2.0 * iqr / n.cbrt()
            } else {
                (hi - lo) / n.sqrt()
            };
            (((hi - lo) / width).ceil() as usize).clamp(5, 40)
        } else {
            1
        };
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            (
                lo - 0.5 * lo.abs().max(1e-9) * 0.2,
                hi + 0.5 * hi.abs().max(1e-9) * 0.2,
            )
        };
        let edges: Vec<f64> = (0..=bins)
            .map(|k| g(lo + (hi - lo) * k as f64 / bins as f64))
            .collect();
        let mut counts = vec![0usize; bins];
        for &x in &v {
            let k = (((f(x) - lo) / (hi - lo)) * bins as f64).floor() as isize;
            counts[k.clamp(0, bins as isize - 1) as usize] += 1;
        }
        (edges, counts)
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), String> {
        let (edges, counts) = self.bins();
        let mut x0 = edges[0];
        let mut x1 = *edges.last().unwrap();
        for (m, _) in &self.markers {
            if m.is_finite() && (self.x_scale == Scale::Linear || *m > 0.0) {
                x0 = x0.min(*m);
                x1 = x1.max(*m);
            }
        }
        let (x0, x1) = match self.x_scale {
            Scale::Linear => super::line::widen((x0, x1), 0.04),
            Scale::Log => (x0 / (x1 / x0).powf(0.04), x1 * (x1 / x0).powf(0.04)),
        };
        let y1 = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.3;
        macro_rules! chart {
            ($xr:expr) => {
                super::xy_chart(area, &self.title, 76)
                    .build_cartesian_2d($xr, 0.0..y1)
                    .map_err(err)?
            };
        }
        match self.x_scale {
            Scale::Linear => self.draw_in(chart!(x0..x1), &edges, &counts),
            Scale::Log => self.draw_in(chart!((x0..x1).log_scale()), &edges, &counts),
        }
    }

    fn draw_in<'a, DB, X>(
        &self,
        mut chart: ChartContext<'a, DB, Cartesian2d<X, RangedCoordf64>>,
        edges: &[f64],
        counts: &[usize],
    ) -> Result<(), String>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        // Counts are whole: no labels between them.
        let y_tick = |v: &f64| {
            if (v - v.round()).abs() < 1e-9 {
                format!("{}", v.round())
            } else {
                String::new()
            }
        };
        super::draw_grid(
            &mut chart,
            (&self.x_label, "instances"),
            &|v| fmt_tick(*v),
            &y_tick,
        )?;
        let fill = self.color.mix(0.75).filled();
        let edge = self.color.stroke_width(1);
        let bars = counts.iter().enumerate().filter(|(_, &c)| c > 0);
        chart
            .draw_series(
                bars.clone().map(|(k, &c)| {
                    Rectangle::new([(edges[k], 0.0), (edges[k + 1], c as f64)], fill)
                }),
            )
            .map_err(err)?;
        chart
            .draw_series(
                bars.map(|(k, &c)| {
                    Rectangle::new([(edges[k], 0.0), (edges[k + 1], c as f64)], edge)
                }),
            )
            .map_err(err)?;
        let used = self.used();
        let left_out = self.values.len() - used.len();
        let mut sorted = used.clone();
        sorted.sort_by(f64::total_cmp);
        let stats = if sorted.is_empty() {
            "no finite values".to_string()
        } else {
            let q = |p: f64| sorted[((sorted.len() - 1) as f64 * p).round() as usize];
            format!(
                "n = {}, median {}, 5–95 %: {} … {}",
                sorted.len(),
                fmt_tick(q(0.5)),
                fmt_tick(q(0.05)),
                fmt_tick(q(0.95))
            )
        };
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(err)?
            .label(stats)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 22, y + 6)], fill));
        if left_out > 0 {
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
                .map_err(err)?
                .label(format!(
                    "{left_out} not shown (not finite{})",
                    if self.x_scale == Scale::Log {
                        " or <= 0"
                    } else {
                        ""
                    }
                ))
                .legend(|(x, y)| EmptyElement::at((x, y)));
        }
        let (_, y_top) = (0.0, chart.y_range().end);
        for (m, label) in &self.markers {
            let style = color::RED.stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(*m, 0.0), (*m, y_top)],
                    9,
                    6,
                    style,
                ))
                .map_err(err)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 26, y)], 7, 4, style)
                });
        }
        super::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_count_every_value() {
        let h = Histogram::new(
            "t",
            "x",
            (0..100).map(|k| k as f64).chain([f64::NAN]).collect(),
        );
        let (edges, counts) = h.bins();
        assert_eq!(counts.iter().sum::<usize>(), 100);
        assert_eq!(edges.len(), counts.len() + 1);
        assert!(edges[0] <= 0.0 && *edges.last().unwrap() >= 99.0);
        let h = Histogram::new("t", "x", vec![3.0; 10]);
        let (edges, counts) = h.bins();
        assert_eq!(counts, vec![10]);
        assert!(edges[0] < 3.0 && edges[1] > 3.0);
        let h = Histogram::new("t", "x", vec![0.9, 1.0, 200.0]);
        assert_eq!(h.x_scale, Scale::Log);
    }
}
