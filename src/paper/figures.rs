//! The paper's figures 3-12: their numbers, file stems and captions, and their drawing from the
//! runs' trajectories and deformation fields.

use super::runs::{PaperCase, PaperRun};
use crate::error::Result;
use crate::plot::trajectory::{col, series, valid};
use crate::plot::{
    color, labels, ColorMap, Figure, HeatMap, Legend, LineChart, Panel, Scale, Series, Written,
};
use crate::scheme::field::Field;
use std::path::Path;

/// The paper's figure numbers: (number, file stem, caption) for case 1 and case 2.
pub fn figure_list() -> Vec<(u32, String, String)> {
    let mut v = Vec::new();
    for case in [1u32, 2] {
        let base = if case == 1 { 3 } else { 8 };
        for (k, (stem, what)) in [
            ("angle", "attitude angle θ(t), proposed law vs PID: (a) without UND, (b) with UND"),
            ("angular-velocity", "angular velocity θ_t(t), proposed law vs PID: (a) without UND, (b) with UND"),
            ("tip-deflection", "tip deflection w(l, t), proposed law vs PID: (a) without UND, (b) with UND"),
            ("tracking-error", "tracking error e(t) between ±ρ(t), proposed law vs PID: (a) without UND, (b) with UND"),
            ("deformation", "deformation w(x, t) of the beams without UND: (a) PID, (b) proposed law"),
        ]
        .into_iter()
        .enumerate()
        {
            let n = base + k as u32;
            v.push((n, format!("fig{n:02}-case{case}-{stem}"), format!("Fig. {n} — Case {case}: {what}")));
        }
    }
    v
}

pub(super) fn paper_figures(run: &PaperRun, dir: &Path) -> Result<Vec<Written>> {
    let mut out = Vec::new();
    let list = figure_list();
    for case in [1u32, 2] {
        let figs: Vec<&(u32, String, String)> = list
            .iter()
            .filter(|f| f.1.contains(&format!("-case{case}-")))
            .collect();
        let c = CaseFigures { run, case };
        let save = |(_, stem, caption): &(u32, String, String), panels: Vec<Panel>| {
            Figure::row(caption, panels).save(dir, stem)
        };
        // Figs. 3/8: angle.
        out.push(save(figs[0], c.both(|und| c.angle(und)))?);
        // Figs. 4/9, 5/10: angular velocity, tip deflection.
        out.push(save(
            figs[1],
            c.both(|und| c.comparison(c.chart(und, labels::OMEGA), und, (col::OMEGA, "θ_t"))),
        )?);
        out.push(save(
            figs[2],
            c.both(|und| c.comparison(c.chart(und, labels::TIP), und, (col::W_TIP, "w(l, t)"))),
        )?);
        // Figs. 6/11: e(t) between ±rho(t).
        out.push(save(figs[3], c.both(|und| c.tracking_error(und)))?);
        // Figs. 7/12: w(x, t), PID then proposed.
        out.push(save(figs[4], c.deformation())?);
    }
    Ok(out)
}

/// The figures of one case of the paper's runs: each a row of two panels, (a) without and
/// (b) with UND, the proposed law beside PID in each.
struct CaseFigures<'a> {
    run: &'a PaperRun,
    case: u32,
}

impl CaseFigures<'_> {
    /// The panels of `panel(und)`, without UND then with it.
    fn both(&self, panel: impl Fn(bool) -> LineChart) -> Vec<Panel> {
        [false, true].map(|und| Panel::Line(panel(und))).to_vec()
    }

    /// The indices of the proposed law's run and PID's.
    fn pair(&self, und: bool) -> (usize, usize) {
        (
            PaperCase::index(self.case, "ppc", und),
            PaperCase::index(self.case, "pid", und),
        )
    }

    /// The valid part of run `k`'s trajectory.
    fn tr(&self, k: usize) -> &[[f64; 8]] {
        valid(&self.run.trajectories[k])
    }

    /// An empty panel against time, titled by its UND setting.
    fn chart(&self, und: bool, y_label: &str) -> LineChart {
        let sub = if und {
            "(b) with UND"
        } else {
            "(a) without UND"
        };
        LineChart::new(sub, labels::TIME, y_label)
    }

    /// `chart` with column `c` (named `sym`) of the proposed law's run and of PID's.
    fn comparison(&self, chart: LineChart, und: bool, (c, sym): (usize, &str)) -> LineChart {
        let (p, q) = self.pair(und);
        chart
            .with_series(Series::line(
                &format!("{sym} (proposed)"),
                series(self.tr(p), c),
                color::BLUE,
            ))
            .with_series(Series::line(
                &format!("{sym} (PID)"),
                series(self.tr(q), c),
                color::ORANGE,
            ))
    }

    /// θ(t) of both laws beside θ_d.
    fn angle(&self, und: bool) -> LineChart {
        let (p, _) = self.pair(und);
        let td = self.run.cases[p].instance().envelope.theta_d;
        let t_end = self.run.numerics.horizon_s;
        let chart = self.chart(und, labels::THETA).with_series(Series::dashed(
            "θ_d",
            vec![(0.0, td), (t_end, td)],
            color::BLACK,
        ));
        self.comparison(chart, und, (col::THETA, "θ"))
            .with_legend(Legend::LowerRight)
    }

    /// e(t) of both laws between the proposed law's ±ρ(t).
    fn tracking_error(&self, und: bool) -> LineChart {
        let (p, _) = self.pair(und);
        let chart = self
            .chart(und, labels::ERROR)
            .with_envelope(&series(self.tr(p), col::RHO));
        self.comparison(chart, und, (col::E, "e(t)"))
    }

    /// w(x, t) of the runs without UND, PID then proposed, one colour range for both.
    fn deformation(&self) -> Vec<Panel> {
        let field = |law: &str| {
            let k = PaperCase::index(self.case, law, false);
            &self
                .run
                .fields
                .iter()
                .find(|(i, _)| *i == k)
                .expect("fields of the runs without UND")
                .1
        };
        let (fp, fq) = (field("pid"), field("ppc"));
        let m = fp.max_abs().max(fq.max_abs()).max(1e-12);
        [("(a) PID", fp), ("(b) proposed law", fq)]
            .map(|(title, f)| Panel::Heat(deformation_map(title, f, m)))
            .to_vec()
    }
}

/// Heat map of `w(x, t)`: time across, position along the beam up, colour range `±m` m.
fn deformation_map(title: &str, f: &Field, m: f64) -> HeatMap {
    let mid = |v: &[f64], k: usize| 0.5 * (v[k] + v[k + 1]);
    let edges = |v: &[f64]| {
        let n = v.len();
        let mut e = vec![v[0]];
        e.extend((0..n.saturating_sub(1)).map(|k| mid(v, k)));
        e.push(v[n - 1]);
        e
    };
    // Time cells centred on the samples, clipped to the run; node cells likewise along the beam.
    let t_edges = edges(&f.t);
    let x_edges = edges(&f.x);
    let z = (0..f.x.len())
        .map(|j| f.w.iter().map(|row| Some(row[j])).collect())
        .collect();
    HeatMap {
        title: title.to_string(),
        x_label: labels::TIME.into(),
        y_label: labels::POSITION.into(),
        z_label: labels::DEFLECTION.into(),
        x_edges: t_edges,
        y_edges: x_edges,
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        z,
        color_map: ColorMap::Diverging,
        z_scale: Scale::Linear,
        z_range: Some((-m, m)),
        outline: None,
        outline_label: None,
        annotate: false,
        x_ticks: None,
        y_ticks: None,
        marks: Vec::new(),
    }
}
