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
    let idx = |case: u32, law: &str, und: bool| PaperCase::index(case, law, und);
    let tr = |k: usize| valid(&run.trajectories[k]);
    let mut out = Vec::new();
    let list = figure_list();
    for case in [1u32, 2] {
        let figs: Vec<&(u32, String, String)> = list
            .iter()
            .filter(|f| f.1.contains(&format!("-case{case}-")))
            .collect();
        let pair = |und: bool| (idx(case, "ppc", und), idx(case, "pid", und));
        let sub = |und: bool| {
            if und {
                "(b) with UND"
            } else {
                "(a) without UND"
            }
        };
        let t_end = run.numerics.horizon_s;
        // Figs. 3/8: angle.
        let panels = [false, true]
            .map(|und| {
                let (p, q) = pair(und);
                let td = run.cases[p].instance().envelope.theta_d;
                Panel::Line(
                    LineChart::new(sub(und), labels::TIME, labels::THETA)
                        .with_series(Series::dashed(
                            "θ_d",
                            vec![(0.0, td), (t_end, td)],
                            color::BLACK,
                        ))
                        .with_series(Series::line(
                            "θ (proposed)",
                            series(tr(p), col::THETA),
                            color::BLUE,
                        ))
                        .with_series(Series::line(
                            "θ (PID)",
                            series(tr(q), col::THETA),
                            color::ORANGE,
                        ))
                        .with_legend(Legend::LowerRight),
                )
            })
            .to_vec();
        out.push(Figure::row(&figs[0].2, panels).save(dir, &figs[0].1)?);
        // Figs. 4/9, 5/10: angular velocity, tip deflection.
        for (f, c, sym, ylabel) in [
            (figs[1], col::OMEGA, "θ_t", labels::OMEGA),
            (figs[2], col::W_TIP, "w(l, t)", labels::TIP),
        ] {
            let panels = [false, true]
                .map(|und| {
                    let (p, q) = pair(und);
                    Panel::Line(
                        LineChart::new(sub(und), labels::TIME, ylabel)
                            .with_series(Series::line(
                                &format!("{sym} (proposed)"),
                                series(tr(p), c),
                                color::BLUE,
                            ))
                            .with_series(Series::line(
                                &format!("{sym} (PID)"),
                                series(tr(q), c),
                                color::ORANGE,
                            )),
                    )
                })
                .to_vec();
            out.push(Figure::row(&f.2, panels).save(dir, &f.1)?);
        }
        // Figs. 6/11: e(t) between ±rho(t).
        let panels = [false, true]
            .map(|und| {
                let (p, q) = pair(und);
                Panel::Line(
                    LineChart::new(sub(und), labels::TIME, labels::ERROR)
                        .with_envelope(&series(tr(p), col::RHO))
                        .with_series(Series::line(
                            "e(t) (proposed)",
                            series(tr(p), col::E),
                            color::BLUE,
                        ))
                        .with_series(Series::line(
                            "e(t) (PID)",
                            series(tr(q), col::E),
                            color::ORANGE,
                        )),
                )
            })
            .to_vec();
        out.push(Figure::row(&figs[3].2, panels).save(dir, &figs[3].1)?);
        // Figs. 7/12: w(x, t), PID then proposed, one colour range for both.
        let field = |law: &str| {
            let k = idx(case, law, false);
            &run.fields
                .iter()
                .find(|(i, _)| *i == k)
                .expect("fields of the runs without UND")
                .1
        };
        let (fp, fq) = (field("pid"), field("ppc"));
        let m = fp.max_abs().max(fq.max_abs()).max(1e-12);
        let panels = [("(a) PID", fp), ("(b) proposed law", fq)]
            .map(|(title, f)| Panel::Heat(deformation_map(title, f, m)))
            .to_vec();
        out.push(Figure::row(&figs[4].2, panels).save(dir, &figs[4].1)?);
    }
    Ok(out)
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
