//! Trajectories as the kernels capture them (rows of [`TRAJ_COLUMNS`]): reading them back from
//! CSV, taking one column as an `(t, y)` series, and the one trajectory figure every command draws
//! (sweep trajectories, `simulate --plot`, `simulate --from`, the falsification witness):
//! θ(t), e(t) in its envelope, e/ρ(t) with the closest approach marked, the tip deflection, the
//! torque and the tip force, under a title that names the run (plant, gains, envelope, delay,
//! noise, tier, each value with its unit). The first violation is marked; a diverging run's axes
//! are clipped to the part of the run that is still under control.

use super::line::{Legend, LineChart, Series, Shape};
use super::{color, fmt_tick, labels, Figure, Panel};
use crate::error::{Error, Result};
use crate::scheme::layout::TRAJ_COLUMNS;
use std::path::Path;

/// Column indices of a trajectory row, defined beside [`TRAJ_COLUMNS`].
pub use crate::scheme::layout::traj_col as col;

/// A trajectory: rows of the 8 columns above.
pub type Trajectory = Vec<[f64; 8]>;

/// `(t, row[c])` for every row. Rows past a divergence (all zero after t = 0) are dropped.
pub fn series(traj: &[[f64; 8]], c: usize) -> Vec<(f64, f64)> {
    valid(traj).iter().map(|r| (r[col::T], r[c])).collect()
}

/// The rows up to the last one actually written (the kernels leave rows past a divergence zero).
pub fn valid(traj: &[[f64; 8]]) -> &[[f64; 8]] {
    let end = traj
        .iter()
        .rposition(|r| r[col::T] > 0.0 || r[col::RHO] > 0.0)
        .map(|k| k + 1)
        .unwrap_or(0);
    &traj[..end]
}

/// Reads a trajectory CSV (header [`TRAJ_COLUMNS`]).
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let file = crate::input::open_regular(path).map_err(Error::io("read", path))?;
    let mut rdr = csv::Reader::from_reader(file);
    let head: Vec<String> = rdr
        .headers()
        .map_err(Error::csv(path))?
        .iter()
        .map(String::from)
        .collect();
    if head != TRAJ_COLUMNS {
        return Err(Error::Content {
            path: path.into(),
            line: None,
            message: format!("header {:?}, expected {:?}", head, TRAJ_COLUMNS),
        });
    }
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(Error::csv(path))?;
        let mut row = [0.0; 8];
        for (i, v) in rec.iter().enumerate().take(8) {
            row[i] = v.trim().parse().map_err(|_| Error::Content {
                path: path.into(),
                line: Some(k + 2),
                message: format!("`{v}` is not a number"),
            })?;
        }
        out.push(row);
    }
    Ok(out)
}

/// Largest `|row[c]|` over rows with `t >= t0`; `None` when there are none.
pub fn max_abs_after(traj: &[[f64; 8]], c: usize, t0: f64) -> Option<f64> {
    valid(traj)
        .iter()
        .filter(|r| r[col::T] >= t0 - 1e-9)
        .map(|r| r[c].abs())
        .reduce(f64::max)
}

/// What a trajectory figure says about its run (from its row of `metrics.csv`).
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// What the run is: `instance 7` (a sweep's, or `simulate --from`'s), `one run` (`simulate`, the
    /// falsification witness).
    pub name: String,
    /// The control law (`ppc`, `pid`).
    pub law: Option<String>,
    /// The tier and how it ran: `truth tier (Hermite FEM + RK4, f64, CPU)`, `kernel tier (...)`.
    pub tier: Option<String>,
    /// Every numeric parameter of the run: (registry key, value).
    pub params: Vec<(String, f64)>,
    /// The metrics' first violation, s (exact, not at the sample interval).
    pub first_violation_s: Option<f64>,
    /// The metrics' max |e|/ρ over every step.
    pub max_e_over_rho: Option<f64>,
    /// The run diverged.
    pub diverged: bool,
}

/// `|e|/ρ` above which a run is taken as no longer under control, for clipping the axes of a
/// diverging run: three times the envelope (a run that leaves it and comes back stays well below).
const CLIP_E_OVER_RHO: f64 = 3.0;

/// The trajectory figure of a run: six panels (3 × 2) under a title naming the run.
pub fn figure(traj: &[[f64; 8]], info: &RunInfo) -> Figure {
    let rows = valid(traj);
    let first_violation = info.first_violation_s.or_else(|| {
        rows.iter()
            .find(|r| r[col::E].abs() >= r[col::RHO] && r[col::RHO] > 0.0)
            .map(|r| r[col::T])
    });
    let clip = clip_time(rows, info.diverged);
    let param = |k: &str| info.params.iter().find(|p| p.0 == k).map(|p| p.1);
    let t_end = rows.last().map(|r| r[col::T]).unwrap_or(1.0);
    let mut theta = LineChart::new("attitude θ(t)", labels::TIME, labels::THETA)
        .with_legend(Legend::LowerRight);
    if let Some(td) = param("envelope.theta_d") {
        theta = theta.with_series(Series::dashed(
            "θ_d",
            vec![(0.0, td), (t_end, td)],
            color::BLACK,
        ));
    }
    theta = theta.with_series(Series::line("θ(t)", series(rows, col::THETA), color::BLUE));
    let mut error = LineChart::new("tracking error e(t) in ±ρ(t)", labels::TIME, labels::ERROR)
        .with_envelope(&series(rows, col::RHO))
        .with_series(Series::line("e(t)", series(rows, col::E), color::BLUE));
    let mut ratio = ratio_chart(rows);
    if let Some(tv) = first_violation {
        let label = format!("first violation, t = {} s", fmt_tick(tv));
        error = error.with_series(Series::vertical(&label, tv, color::RED));
        ratio = ratio.with_series(Series::vertical(&label, tv, color::RED));
    }
    let mut panels =
        vec![
            theta,
            error,
            ratio,
            LineChart::new("tip deflection w(l, t)", labels::TIME, labels::TIP).with_series(
                Series::line("w(l, t)", series(rows, col::W_TIP), color::GREEN),
            ),
            LineChart::new("hub torque τ(t)", labels::TIME, labels::TORQUE)
                .with_series(Series::line("τ(t)", series(rows, col::TAU), color::PURPLE)),
            LineChart::new("tip force f(t)", labels::TIME, labels::FORCE)
                .with_series(Series::line("f(t)", series(rows, col::F), color::ORANGE)),
        ];
    if let Some(tc) = clip {
        for p in &mut panels {
            clip_chart(p, tc);
        }
    }
    let title = title(info, first_violation);
    Figure::grid(&title, 3, panels.into_iter().map(Panel::Line).collect())
}

/// The e/ρ(t) panel: the ratio, the envelope's edges at ±1, the closest approach marked.
fn ratio_chart(rows: &[[f64; 8]]) -> LineChart {
    let ratio: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r[col::RHO] > 0.0)
        .map(|r| (r[col::T], r[col::E] / r[col::RHO]))
        .collect();
    let (t0, t1) = (
        ratio.first().map_or(0.0, |p| p.0),
        ratio.last().map_or(1.0, |p| p.0),
    );
    let mut c = LineChart::new(
        "e(t)/ρ(t): the envelope is |e/ρ| < 1",
        labels::TIME,
        "e/ρ (–)",
    )
    .with_series(Series::dashed(
        "|e| = ρ",
        vec![(t0, 1.0), (t1, 1.0)],
        color::RED,
    ))
    .with_series(Series {
        label: None,
        ..Series::dashed("", vec![(t0, -1.0), (t1, -1.0)], color::RED)
    })
    .with_series(Series::line("e/ρ", ratio.clone(), color::BLUE));
    let closest = ratio
        .iter()
        .filter(|p| p.1.is_finite())
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    if let Some(&(t, v)) = closest {
        // Inside the envelope the largest |e|/ρ is the closest approach to its edge; beyond it,
        // the worst excursion.
        let what = if v.abs() < 1.0 {
            "closest approach"
        } else {
            "largest excursion"
        };
        c = c
            .with_series(Series::marks(
                &format!(
                    "{what} |e|/ρ = {} at t = {} s",
                    fmt_tick(v.abs()),
                    fmt_tick(t)
                ),
                vec![(t, v)],
                color::RED,
                Shape::Triangle,
            ))
            // A marker alone is easy to miss against the ±1 lines: its time as a vertical line too.
            .with_series(Series {
                label: None,
                width: 1,
                ..Series::vertical("", t, color::GRAY)
            });
    }
    c
}

/// Where a diverging run stops being under control: the first sample with |e| beyond
/// [`CLIP_E_OVER_RHO`] ρ or a non-finite value. `None` unless the run diverged or has such a
/// sample before its end.
fn clip_time(rows: &[[f64; 8]], diverged: bool) -> Option<f64> {
    let bad = |r: &[f64; 8]| {
        r.iter().any(|v| !v.is_finite()) || r[col::E].abs() > CLIP_E_OVER_RHO * r[col::RHO]
    };
    let k = rows.iter().position(bad)?;
    let blows_up = diverged || rows[k..].iter().any(|r| r.iter().any(|v| !v.is_finite()));
    (blows_up && k > 0).then(|| rows[k][col::T])
}

/// Fixes `c`'s y range to what its curves and bands span up to `t_clip`, and says so.
fn clip_chart(c: &mut LineChart, t_clip: f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut add = |y: f64| {
        if y.is_finite() {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    };
    for s in &c.series {
        for &(t, y) in &s.points {
            if t <= t_clip {
                add(y);
            }
        }
    }
    for b in &c.bands {
        for &(t, l, h) in &b.points {
            if t <= t_clip {
                add(l);
                add(h);
            }
        }
    }
    if lo < hi {
        c.y_range = Some(c.with_legend_room(super::line::widen((lo, hi), 0.06)));
        c.note = format!(
            "y clipped: the run diverges after t ≈ {} s",
            fmt_tick(t_clip)
        );
    }
}

/// The figure's title: the run and its verdict, then the plant and envelope, then the gains,
/// delay and noise, each value with its unit; lines wrapped to the figure's width.
fn title(info: &RunInfo, first_violation: Option<f64>) -> String {
    let mut head = vec![info.name.clone()];
    head.extend(info.law.iter().map(|l| format!("law {l}")));
    head.extend(info.tier.clone());
    let verdict = if info.diverged {
        "diverged".to_string()
    } else if let Some(tv) = first_violation {
        format!("leaves the envelope at t = {} s", fmt_tick(tv))
    } else {
        "inside the envelope throughout".to_string()
    };
    let max = info
        .max_e_over_rho
        .map(|m| format!(" (max |e|/ρ = {})", fmt_tick(m)))
        .unwrap_or_default();
    let group = |prefix: &str| -> Vec<String> {
        info.params
            .iter()
            .filter(|(k, _)| k.starts_with(prefix))
            .map(|(k, v)| with_unit(k, *v))
            .collect()
    };
    let mut lines = vec![format!("{}: {verdict}{max}", head.join(", "))];
    let mut details = Vec::new();
    for (name, prefix) in [
        ("plant", "plant."),
        ("envelope", "envelope."),
        ("gains", "law."),
    ] {
        let g = group(prefix);
        if !g.is_empty() {
            details.push(format!("{name}: {}", g.join(", ")));
        }
    }
    let dn = delay_and_noise(info);
    if !dn.is_empty() {
        details.push(dn);
    }
    // About 10 px a character of the 18 px detail lines.
    let width = super::panel_size().0 as usize * 3 / 10;
    let mut line = String::new();
    for d in details {
        if !line.is_empty() && line.chars().count() + d.chars().count() + 2 > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push_str("; ");
        }
        line.push_str(&d);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines.join("\n")
}

/// `torque delay 0.1 s; angle noise 0.001 sin(0.1 t) rad + random std 0 rad every 1 s` (or `no
/// torque delay`, `no angle noise`); empty when the run has no such parameters.
fn delay_and_noise(info: &RunInfo) -> String {
    let param = |k: &str| info.params.iter().find(|p| p.0 == k).map(|p| p.1);
    let mut parts = Vec::new();
    match param("und.torque_delay_s") {
        Some(d) if d > 0.0 => parts.push(format!("torque delay {} s", fmt_tick(d))),
        Some(_) => parts.push("no torque delay".to_string()),
        None => {}
    }
    let amp = param("und.noise_sine_amp");
    let std = param("und.noise_random_std");
    if amp.is_some() || std.is_some() {
        let (amp, std) = (amp.unwrap_or(0.0), std.unwrap_or(0.0));
        let mut noise = Vec::new();
        if amp != 0.0 {
            let w = param("und.noise_sine_freq").unwrap_or(0.0);
            noise.push(format!(
                "{} sin({} rad/s · t) rad",
                fmt_tick(amp),
                fmt_tick(w)
            ));
        }
        if std != 0.0 {
            let every = param("und.noise_random_interval_s").unwrap_or(0.0);
            noise.push(format!(
                "random, std {} rad, every {} s",
                fmt_tick(std),
                fmt_tick(every)
            ));
        }
        parts.push(if noise.is_empty() {
            "no angle noise".to_string()
        } else {
            format!("angle noise {}", noise.join(" + "))
        });
    }
    parts.join("; ")
}

/// `symbol = value unit` (the unit from the parameter registry; none for dimensionless ones).
pub fn with_unit(key: &str, v: f64) -> String {
    let unit = crate::sweep::keys::UNITS
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, u)| *u)
        .unwrap_or("");
    if unit.is_empty() || unit == "1" {
        format!("{} = {}", labels::symbol(key), fmt_tick(v))
    } else {
        format!("{} = {} {unit}", labels::symbol(key), fmt_tick(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_indices_match_the_layout() {
        for (i, name) in [
            (col::T, "t"),
            (col::THETA, "theta"),
            (col::OMEGA, "omega"),
            (col::E, "e"),
            (col::RHO, "rho"),
            (col::W_TIP, "w_tip"),
            (col::TAU, "tau"),
            (col::F, "f"),
        ] {
            assert_eq!(TRAJ_COLUMNS[i], name);
        }
    }
}
