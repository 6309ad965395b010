//! Horizontal bar charts: one bar per labelled quantity, with an optional whisker to an upper
//! value (a bracket [lo, hi]) and a dashed reference line.

use super::{color, err, fmt_tick, font};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// One bar: drawn from 0 to `value`, a thin whisker from `value` to `upper`, `note` beside it.
#[derive(Debug, Clone)]
pub struct Bar {
    /// The category, on the y axis.
    pub label: String,
    /// The bar's length, in x units.
    pub value: f64,
    /// The whisker's end (none: no whisker).
    pub upper: Option<f64>,
    /// Text written right of the bar.
    pub note: String,
}

/// A horizontal bar chart.
#[derive(Debug, Clone)]
pub struct BarChart {
    /// Title above the chart.
    pub title: String,
    /// The x axis's label, with units.
    pub x_label: String,
    /// The bars, top to bottom.
    pub bars: Vec<Bar>,
    /// A dashed vertical reference line and the text at its top (e.g. the box as written, s = 1).
    pub reference: Option<(f64, String)>,
    /// Bar colour.
    pub color: RGBColor,
}

impl BarChart {
    /// An empty chart in blue.
    pub fn new(title: &str, x_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            bars: Vec::new(),
            reference: None,
            color: color::BLUE,
        }
    }

    /// The x range: 0 to 80 % past the largest finite value (room for the notes).
    fn x_max(&self) -> f64 {
        let m = self
            .bars
            .iter()
            .flat_map(|b| [Some(b.value), b.upper])
            .flatten()
            .chain(self.reference.as_ref().map(|r| r.0))
            .filter(|v| v.is_finite())
            .fold(0.0_f64, f64::max);
        if m > 0.0 {
            m * 1.8
        } else {
            1.0
        }
    }

    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), String> {
        let n = self.bars.len().max(1);
        let x1 = self.x_max();
        let labels: Vec<String> = self.bars.iter().map(|b| b.label.clone()).collect();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, font(21.0))
            .margin(10)
            .margin_right(26)
            .x_label_area_size(54)
            // Room for the longest category label (~8.5 px a character at 16 px).
            .y_label_area_size(label_width(&labels))
            .build_cartesian_2d(0.0..x1, -0.5..(n as f64 - 0.1))
            .map_err(err)?;
        // Bar k sits at y = n - 1 - k (the first on top).
        let y_of = |k: usize| (n - 1 - k) as f64;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .label_style(font(16.0))
            .axis_desc_style(font(17.0))
            .x_label_formatter(&|v| fmt_tick(*v))
            .y_label_formatter(&|v| {
                let k = n as f64 - 1.0 - v.round();
                if (v - v.round()).abs() < 1e-6 && k >= 0.0 && (k as usize) < labels.len() {
                    labels[k as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_labels(2 * n + 1)
            .x_labels(10)
            .disable_y_mesh()
            .bold_line_style(RGBColor(218, 218, 218))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(err)?;
        let fill = self.color.mix(0.75).filled();
        for (k, b) in self.bars.iter().enumerate() {
            let y = y_of(k);
            let v = b.value.clamp(0.0, x1);
            chart
                .draw_series([Rectangle::new([(0.0, y - 0.3), (v, y + 0.3)], fill)])
                .map_err(err)?;
            let mut end = v;
            if let Some(u) = b.upper {
                end = u.min(x1);
                chart
                    .draw_series([
                        PathElement::new(vec![(v, y), (end, y)], color::RED.stroke_width(2)),
                        PathElement::new(
                            vec![(end, y - 0.15), (end, y + 0.15)],
                            color::RED.stroke_width(2),
                        ),
                    ])
                    .map_err(err)?;
            }
            chart
                .draw_series([Text::new(
                    b.note.clone(),
                    (end + x1 * 0.01, y + 0.12),
                    font(14.0),
                )])
                .map_err(err)?;
        }
        if let Some((x, text)) = &self.reference {
            // The line, its text above the top bar (a legend box would cover the bars' notes).
            chart
                .draw_series([DashedPathElement::new(
                    vec![(*x, -0.5), (*x, n as f64 - 0.5)],
                    6,
                    4,
                    color::BLACK.stroke_width(1),
                )])
                .map_err(err)?;
            chart
                .draw_series([Text::new(
                    text.clone(),
                    (*x + x1 * 0.01, n as f64 - 0.15),
                    font(13.0),
                )])
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Width of the y label area for `labels`, px: ~8.5 px a character of the 16 px font, 120 to 420.
fn label_width(labels: &[String]) -> u32 {
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    (chars as f64 * 8.5 + 24.0).clamp(120.0, 420.0) as u32
}
