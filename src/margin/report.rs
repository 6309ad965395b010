//! Writing a margin run: `margin.md`, `margins.csv`, `levels.csv`, `witnesses/`, `figures/`.

use super::{label, run_margin, Margin, MarginReport, MarginSpec, Others, Scope};
use crate::engine::{Backend, Precision};
use crate::error::{Error, Result};
use crate::falsify::FalsifySpec;
use crate::observe::Observer;
use crate::output::write_atomic;
use crate::sweep::summary::plain;
use std::path::Path;

/// An objective value for reports: `diverged` for +inf, 6 decimals in [0.01, 1e5) (a value
/// just above the limit 1 must not print as 1), else as [`plain`].
pub fn fmt_value(v: f64) -> String {
    if v == f64::INFINITY {
        "diverged".into()
    } else if (0.01..1e5).contains(&v.abs()) {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        plain(v)
    }
}

/// Runs the margins of `spec` on `backend` and writes them into `out` (claimed as falsify
/// claims its folder): `margin.md`, `margins.csv`, `levels.csv`, `witnesses/` (each witness as a
/// sweep file; the joint one also on the truth tier in `witnesses/joint/`), `figures/`
/// (`margins.png`, the per-parameter bar chart; `bisection.png`, the worst objective at each
/// scale) and `margin.toml` (the file, copied).
pub fn margin_to(
    spec: &MarginSpec,
    out: &Path,
    backend: &str,
    precision: Precision,
    overwrite: bool,
    obs: &dyn Observer,
) -> Result<MarginReport> {
    let f1 = super::scale::joint(spec, 1.0);
    f1.refuse_beyond_limits(&f1.setup()?)?;
    let _claim = crate::output::claim_out_dir(out, "margin", overwrite)?;
    let start = std::time::Instant::now();
    let be = Backend::open_for(backend, precision, false, obs)?;
    let r = run_margin(spec, &be, precision, obs)?;
    let wall = start.elapsed().as_secs_f64();
    write(out, "margins.csv", &margins_csv(spec, &r)?)?;
    write(out, "levels.csv", &levels_csv(spec, &r)?)?;
    write_witnesses(spec, out, &r)?;
    draw_bars(spec, out, &r)?;
    draw_levels(spec, out, &r)?;
    let md = margin_md(spec, &r, &be.describe(), wall);
    write(out, "margin.md", md.as_bytes())?;
    write(out, "margin.toml", spec.falsify.text.as_bytes())?;
    Ok(r)
}

fn write(out: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    let p = out.join(name);
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
    }
    write_atomic(&p, bytes).map_err(Error::io("write", &p))
}

/// The range an axis spans at scale `s` of `m`, and its nominal.
fn range_at(spec: &MarginSpec, axis: usize, s: f64) -> (f64, f64, f64) {
    let a = &spec.falsify.axes[axis];
    let n = spec.nominal[axis];
    let b = super::scale::axis(a, n, s);
    (b.lo, b.hi, n)
}

/// The witness's value of the scope's own axis (per-parameter margins).
fn witness_value(m: &Margin) -> Option<f64> {
    let w = m.bracket.witness()?;
    match m.scope {
        Scope::Parameter { axis, others } => Some(if others == Others::Box {
            w.point[axis]
        } else {
            w.point[0]
        }),
        Scope::Joint => None,
    }
}

/// "up to 0.36 (fails at 0.37)" and the like: what a per-parameter margin allows.
fn describe_parameter(spec: &MarginSpec, m: &Margin) -> String {
    let Scope::Parameter { axis, .. } = m.scope else {
        return String::new();
    };
    let (lo, hi, n) = range_at(spec, axis, m.bracket.s_lo);
    let inside = if n <= spec.falsify.axes[axis].lo {
        format!("up to {}", plain(hi))
    } else if n >= spec.falsify.axes[axis].hi {
        format!("down to {}", plain(lo))
    } else {
        format!("{} to {}", plain(lo), plain(hi))
    };
    match witness_value(m) {
        Some(v) => format!("{inside} (fails at {})", plain(v)),
        None => format!("{inside} (no violation found up to the largest scale tried)"),
    }
}

/// The bar chart's note: the range at s_lo, and the failing value or "none found".
fn short_note(spec: &MarginSpec, m: &Margin) -> String {
    let full = describe_parameter(spec, m);
    match witness_value(m) {
        Some(_) => full,
        None => full.replace(
            " (no violation found up to the largest scale tried)",
            ": none found",
        ),
    }
}

fn s_hi_text(m: &Margin) -> String {
    m.bracket.s_hi.map(plain).unwrap_or_else(|| "-".into())
}

fn truth_text(spec: &MarginSpec, m: &Margin) -> String {
    match (&m.truth, m.confirmed(&spec.condition)) {
        (Some(t), Some(c)) => format!(
            "{} ({})",
            fmt_value(spec.condition.objective.of(t)),
            if c { "confirmed" } else { "NOT confirmed" }
        ),
        _ if m.bracket.witness().is_none() => "-".into(),
        _ => "could not run".into(),
    }
}

fn csv_bytes(rows: Vec<Vec<String>>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.write_record(&r).map_err(Error::CsvText)?;
    }
    w.into_inner()
        .map_err(|e| Error::Invalid(format!("margins.csv: {}", e.error())))
}

fn all_margins(r: &MarginReport) -> Vec<&Margin> {
    std::iter::once(&r.joint)
        .chain(r.joint_mc.as_ref())
        .chain(&r.parameters)
        .collect()
}

fn scope_columns(spec: &MarginSpec, m: &Margin) -> [String; 3] {
    match m.scope {
        Scope::Joint => ["joint".into(), "all".into(), "".into()],
        Scope::Parameter { axis, others } => [
            "parameter".into(),
            spec.falsify.axes[axis].key.clone(),
            others.name().into(),
        ],
    }
}

fn margins_csv(spec: &MarginSpec, r: &MarginReport) -> Result<Vec<u8>> {
    let head = "scope,parameter,others,method,s_lo,s_hi,nominal,inside_lo,inside_hi,witness_value,witness_objective,truth_objective,confirmed,scales,instance_runs";
    let mut rows = vec![head.split(',').map(String::from).collect::<Vec<_>>()];
    for m in all_margins(r) {
        let mut row: Vec<String> = scope_columns(spec, m).into();
        row.push(m.method.into());
        row.push(plain(m.bracket.s_lo));
        row.push(m.bracket.s_hi.map(plain).unwrap_or_default());
        match m.scope {
            Scope::Parameter { axis, .. } => {
                let (lo, hi, n) = range_at(spec, axis, m.bracket.s_lo);
                row.extend([plain(n), plain(lo), plain(hi)]);
            }
            Scope::Joint => row.extend(["".into(), "".into(), "".into()]),
        }
        row.push(witness_value(m).map(plain).unwrap_or_default());
        row.push(
            m.bracket
                .witness()
                .map(|w| fmt_value(w.worst))
                .unwrap_or_default(),
        );
        let t = m.truth.as_ref().map(|t| spec.condition.objective.of(t));
        row.push(t.map(fmt_value).unwrap_or_default());
        row.push(
            m.confirmed(&spec.condition)
                .map(|c| c.to_string())
                .unwrap_or_default(),
        );
        row.push(m.bracket.levels.len().to_string());
        row.push(m.bracket.runs().to_string());
        rows.push(row);
    }
    csv_bytes(rows)
}

fn levels_csv(spec: &MarginSpec, r: &MarginReport) -> Result<Vec<u8>> {
    let head = "scope,parameter,others,method,s,verdict,objective,instance_runs,point";
    let mut rows = vec![head.split(',').map(String::from).collect::<Vec<_>>()];
    for m in all_margins(r) {
        let f = m.scope.at(spec, 1.0);
        for l in &m.bracket.levels {
            let mut row: Vec<String> = scope_columns(spec, m).into();
            row.push(m.method.into());
            row.push(plain(l.s));
            row.push(if l.fails { "violated" } else { "inside" }.into());
            row.push(fmt_value(l.worst));
            row.push(l.runs.to_string());
            let point: Vec<String> = f
                .axes
                .iter()
                .zip(&l.point)
                .map(|(a, x)| format!("{}={}", a.key, plain(*x)))
                .collect();
            row.push(point.join(";"));
            rows.push(row);
        }
    }
    csv_bytes(rows)
}

/// The file name (without `.toml`) of a margin's witness.
fn witness_name(spec: &MarginSpec, m: &Margin) -> String {
    let base = match m.scope {
        Scope::Joint => "joint".to_string(),
        Scope::Parameter { axis, others } => {
            let k = &spec.falsify.axes[axis].key;
            if others == Others::Box {
                format!("{k}_box")
            } else {
                k.clone()
            }
        }
    };
    if m.method == "falsify" {
        base
    } else {
        format!("{base}_{}", m.method)
    }
}

fn write_witnesses(spec: &MarginSpec, out: &Path, r: &MarginReport) -> Result<()> {
    let dir = out.join("witnesses");
    std::fs::create_dir_all(&dir).map_err(Error::io("create", &dir))?;
    for m in all_margins(r) {
        let Some(w) = m.bracket.witness() else {
            continue;
        };
        // Named `{file's name}_{witness}` (the scale's own name would repeat the scope).
        let f = FalsifySpec {
            name: spec.falsify.name.clone(),
            ..m.scope.at(spec, w.s)
        };
        let name = witness_name(spec, m);
        let what = format!(
            "The witness of the {} margin ({}) at s = {}: {} = {}, violating {}.",
            label(spec, m.scope),
            m.method,
            plain(w.s),
            spec.condition.objective.name(),
            fmt_value(w.worst),
            spec.condition.describe()
        );
        let t = crate::falsify::witness_toml(&f, &f.setup()?, &w.point, &what, &name)?;
        write(&dir, &format!("{name}.toml"), t.as_bytes())?;
        if m.scope == Scope::Joint && m.method == "falsify" {
            crate::falsify::write_truth_witness(&f, &f.instance(&w.u)?, &dir.join("joint"))?;
        }
    }
    Ok(())
}

fn draw_bars(spec: &MarginSpec, out: &Path, r: &MarginReport) -> Result<()> {
    use crate::plot::{Bar, BarChart, Figure, Panel};
    if r.parameters.is_empty() {
        return Ok(());
    }
    let mut chart = BarChart::new(
        "Per-parameter margins (bar: s_lo, whisker: to s_hi)",
        "scale s of the parameter's range (1 = as written)",
    );
    for m in &r.parameters {
        let Scope::Parameter { axis, others } = m.scope else {
            continue;
        };
        let mode = if others == Others::Box {
            ", others box"
        } else {
            ""
        };
        chart.bars.push(Bar {
            label: format!(
                "{}{mode}",
                crate::plot::labels::parameter(&spec.falsify.axes[axis].key)
            ),
            value: m.bracket.s_lo,
            upper: m.bracket.s_hi,
            note: short_note(spec, m),
        });
    }
    chart.reference = Some((1.0, "s = 1: the box as written".into()));
    Figure::single(Panel::Bar(chart))
        .save(&out.join("figures"), "margins")
        .map(|_| ())
}

fn draw_levels(spec: &MarginSpec, out: &Path, r: &MarginReport) -> Result<()> {
    use crate::plot::{color, BrokenChart, Figure, Panel, Series};
    let name = spec.condition.objective.name();
    let pts = |m: &Margin| -> Vec<(f64, f64)> {
        m.bracket.levels.iter().map(|l| (l.s, l.worst)).collect()
    };
    // Diverged scales (+inf) sit on the chart's `diverged` row above the axis break.
    let mut chart = BrokenChart::new(
        &format!("Worst {name} found at each box scale s (joint margin)"),
        "box scale s (1 = the box as written)",
        name,
    )
    .with_series(Series::dots("falsification", pts(&r.joint), color::RED));
    if let Some(mc) = &r.joint_mc {
        chart = chart.with_series(Series::dots(
            "Monte Carlo, same budget",
            pts(mc),
            color::BLUE,
        ));
    }
    let xs: Vec<f64> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    let x0 = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let x1 = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    chart = chart.with_series(Series::dashed(
        &format!("limit: {}", spec.condition.describe()),
        vec![(x0, spec.condition.limit), (x1, spec.condition.limit)],
        color::BLACK,
    ));
    Figure::single(Panel::Broken(chart))
        .save(&out.join("figures"), "bisection")
        .map(|_| ())
}

/// The answer in one sentence.
fn answer(spec: &MarginSpec, r: &MarginReport) -> String {
    let c = spec.condition.describe();
    let b = &r.joint.bracket;
    match b.s_hi {
        None => format!(
            "**No violation of `{c}` up to s = {}**: falsification finds none with the box grown to {} times its written size about the nominal, the largest scale tried (`[margin] s_max`).",
            plain(b.s_lo), plain(b.s_lo)
        ),
        Some(h) if b.s_lo == 0.0 => format!(
            "**Joint margin below s = {}**: falsification finds a violation of `{c}` even with the box shrunk to {} of its written size about the nominal (the nominal point gives {}).",
            plain(h), plain(h), fmt_value(r.nominal)
        ),
        Some(h) => format!(
            "**Joint margin s = {} (bracket [{}, {}])**: the box can grow to {} times its written size about the nominal before falsification finds a violation of `{c}`, which it finds at {} times (witness {}, on the truth tier {}).",
            plain(b.s_lo), plain(b.s_lo), plain(h), plain(b.s_lo), plain(h),
            b.witness().map(|w| fmt_value(w.worst)).unwrap_or_default(),
            truth_text(spec, &r.joint)
        ),
    }
}

fn margin_md(spec: &MarginSpec, r: &MarginReport, backend: &str, wall: f64) -> String {
    let f = &spec.falsify;
    let c = spec.condition.describe();
    let mut s = format!("# Margin `{}`\n\n{}\n\n", f.name, answer(spec, r));
    s.push_str("## Method\n\n");
    s.push_str(&format!(
        "Condition: `{c}` (a diverged run violates it). The box is scaled by s about the nominal point: an axis [lo, hi] with nominal n spans [n - s (n - lo), n + s (hi - n)] (s = 1: the box as written; a positive axis is not scaled below 5 % of its nominal). The joint margin is bracketed from s = 1 (doubled while no violation is found, up to s_max = {}; halved while one is) and bisected until s_hi - s_lo <= {} x s_hi. At each scale a falsification (cross-entropy from the box's vertices and a Latin hypercube, restarts, compass refinement; `[falsify]` budget {}, population {}) looks for a violation, its first generation led by the worst points of the scales before (clamped into the box), and stops at the first violation found. s_lo is the largest scale at which it found none, s_hi the smallest at which it found one; the witness at s_hi is re-run on the truth tier (Hermite FEM + error-controlled RK4). The nominal point gives {} = {}.\n\n",
        plain(super::scale::s_max(spec, Scope::Joint)), plain(spec.tolerance), f.budget, f.population, f.objective.name(), fmt_value(r.nominal)
    ));
    s.push_str("| parameter | box as written | nominal | box at s_lo (joint) | witness at s_hi (joint) |\n|---|---|---:|---|---:|\n");
    let wit = r.joint.bracket.witness();
    for (i, a) in f.axes.iter().enumerate() {
        let (lo, hi, n) = range_at(spec, i, r.joint.bracket.s_lo);
        s.push_str(&format!(
            "| `{}` | [{}, {}] | {} | [{}, {}] | {} |\n",
            a.key,
            plain(a.lo),
            plain(a.hi),
            plain(n),
            plain(lo),
            plain(hi),
            wit.map(|w| plain(w.point[i])).unwrap_or_else(|| "-".into())
        ));
    }
    s.push_str("\n## Falsification against Monte Carlo at the same budget\n\n");
    s.push_str("The same bisection with plain Monte Carlo (uniform draws over the box, the same budget at each scale, stopped at its first violation) as the oracle:\n\n");
    s.push_str("| method | s_lo | s_hi | scales tried | instance-runs | witness at s_hi | on the truth tier |\n|---|---:|---:|---:|---:|---:|---|\n");
    for m in std::iter::once(&r.joint).chain(r.joint_mc.as_ref()) {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            if m.method == "falsify" {
                "falsification"
            } else {
                "Monte Carlo"
            },
            plain(m.bracket.s_lo),
            s_hi_text(m),
            m.bracket.levels.len(),
            m.bracket.runs(),
            m.bracket
                .witness()
                .map(|w| fmt_value(w.worst))
                .unwrap_or_else(|| "-".into()),
            truth_text(spec, m)
        ));
    }
    if let Some(mc) = &r.joint_mc {
        let verdict = if mc.bracket.s_lo > r.joint.bracket.s_lo {
            "Monte Carlo over-states the margin: it misses violations falsification finds"
        } else if mc.bracket.s_lo < r.joint.bracket.s_lo {
            "Monte Carlo found a smaller margin than falsification (falsification missed a violation at some scale)"
        } else {
            "both give the same margin"
        };
        s.push_str(&format!("\n{verdict}.\n"));
    } else {
        s.push_str("\n(`[margin] monte_carlo = false`: not run.)\n");
    }
    if !r.parameters.is_empty() {
        s.push_str("\n## Per-parameter margins\n\n");
        s.push_str(&format!("Each parameter's axis scaled alone (the same bracketing and bisection on its own scale s), the other axes at their nominal values (`others = nominal`, a 1-D falsification of {} instance-runs per scale) or over their whole box as written (`others = box`, the joint budget per scale); `[margin] per_parameter = \"{}\"`.\n\n", spec.parameter_budget, spec.per_parameter.name()));
        s.push_str("| parameter | others | s_lo | s_hi | margin | witness | on the truth tier | instance-runs |\n|---|---|---:|---:|---|---:|---|---:|\n");
        for m in &r.parameters {
            let Scope::Parameter { axis, others } = m.scope else {
                continue;
            };
            s.push_str(&format!(
                "| `{}` | {} | {} | {} | {} | {} | {} | {} |\n",
                f.axes[axis].key,
                others.name(),
                plain(m.bracket.s_lo),
                s_hi_text(m),
                describe_parameter(spec, m),
                m.bracket
                    .witness()
                    .map(|w| fmt_value(w.worst))
                    .unwrap_or_else(|| "-".into()),
                truth_text(spec, m),
                m.bracket.runs()
            ));
        }
        s.push_str("\n![per-parameter margins](figures/margins.png)\n");
    }
    let total: usize = all_margins(r).iter().map(|m| m.bracket.runs()).sum();
    s.push_str(&format!(
        "\n## Budget\n\n{} instance-runs in all (joint falsification {}{}; per-parameter {}), 1 for the nominal point; {backend}; wall time {:.1} s.\n\n",
        total + 1,
        r.joint.bracket.runs(),
        r.joint_mc.as_ref().map(|m| format!(", joint Monte Carlo {}", m.bracket.runs())).unwrap_or_default(),
        r.parameters.iter().map(|m| m.bracket.runs()).sum::<usize>(),
        wall
    ));
    s.push_str("![worst objective at each scale](figures/bisection.png)\n\nFiles: `margins.csv` (every margin: bracket, range, witness, truth tier), `levels.csv` (every scale tried, its verdict, worst objective and point), `witnesses/` (each witness as a sweep file: `flexsweep run witnesses/joint.toml --out DIR`; the joint one on the truth tier in `witnesses/joint/`), `margin.toml` (this file's input).\n");
    s
}
