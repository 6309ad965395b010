//! The search's outputs: candidates.csv, pareto.csv, feasible_region.csv, search.toml, best.toml,
//! search.md and the figures.

use super::evaluate::{fresh_seed, Candidate, Verification, Witness, WorstCase};
use super::spec::{dist_toml, GainAxis, SearchSpec};
use super::MapRow;
use crate::engine::Backend;
use crate::error::{Error, Result};
use crate::output::write_atomic;
use crate::sweep::keys::Value;
use crate::sweep::summary::plain;
use std::path::Path;

fn csv_bytes(header: &[String], rows: &[Vec<String>]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).unwrap();
    for r in rows {
        w.write_record(r).unwrap();
    }
    w.into_inner().unwrap()
}

/// Feasible candidates not dominated in (worst settling time, worst effort_tau), by settling time.
pub fn pareto(cands: &[Candidate]) -> Vec<&Candidate> {
    let f: Vec<&Candidate> = cands.iter().filter(|c| c.feasible).collect();
    let mut front: Vec<&Candidate> = f
        .iter()
        .filter(|c| {
            !f.iter().any(|o| {
                let (a, b) = (pareto_axes(&o.worst), pareto_axes(&c.worst));
                a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
            })
        })
        .copied()
        .collect();
    front.sort_by(|a, b| pareto_axes(&a.worst).0.total_cmp(&pareto_axes(&b.worst).0));
    front
}

/// The two axes of the Pareto front: worst settling time (s) and worst torque effort
/// (N^2 m^2 s).
fn pareto_axes(w: &WorstCase) -> (f64, f64) {
    (w.metric("settling_time_s"), w.metric("effort_tau_n2m2s"))
}

/// What a finished search hands to [`write_outputs`]: everything its files report.
pub(super) struct SearchOutcome<'a> {
    /// Every candidate evaluated, in evaluation order.
    pub all: &'a [Candidate],
    /// The chosen (best robustly feasible) candidate, if any.
    pub best: Option<&'a Candidate>,
    /// The feasibility map's cells: (gain a, gain b, worst max |e|/ρ, feasible, objective).
    pub map_rows: &'a [MapRow],
    /// search.md's generation table rows.
    pub gen_lines: &'a [String],
    /// Kernel instance-runs of the whole search.
    pub runs: usize,
    /// The truth-tier verification of the best gains, if run.
    pub ver: Option<&'a Verification>,
    /// The backend the search ran on.
    pub be: &'a Backend,
    /// Wall time of the search, in seconds.
    pub wall: f64,
    /// Warnings on the best gains (on the bounds of the box).
    pub bounds: &'a [String],
    /// Counterexample-guided mode: the witnesses that joined the set.
    pub witnesses: &'a [Witness],
    /// Counterexample-guided mode: how many falsifications ran during the search.
    pub falsified: usize,
    /// The falsified worst case of the chosen gains, if any.
    pub falsified_worst: Option<&'a Witness>,
}

impl SearchOutcome<'_> {
    /// The size of the set the search ended on (it grows in counterexample-guided mode).
    fn final_samples(&self, spec: &SearchSpec) -> usize {
        self.all
            .iter()
            .map(|c| c.samples)
            .max()
            .unwrap_or(spec.samples.len())
    }
}

/// Writes `bytes` to `out/name` atomically, naming the file in the error.
fn write_file(out: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    write_atomic(&out.join(name), bytes).map_err(Error::io("write", out.join(name)))
}

/// Writes the search's files (candidates.csv, pareto.csv, feasible_region.csv, search.toml, the
/// figures, best.toml, search.md) into `out`, in that order.
pub(super) fn write_outputs(spec: &SearchSpec, out: &Path, o: &SearchOutcome) -> Result<()> {
    let header = candidate_header(spec);
    write_file(
        out,
        "candidates.csv",
        &csv_bytes(
            &header,
            &o.all.iter().map(candidate_row).collect::<Vec<_>>(),
        ),
    )?;
    let front = pareto(o.all);
    write_file(
        out,
        "pareto.csv",
        &csv_bytes(
            &header,
            &front.iter().map(|c| candidate_row(c)).collect::<Vec<_>>(),
        ),
    )?;
    if let Some((ia, ib)) = spec.map {
        write_file(
            out,
            "feasible_region.csv",
            &feasible_region_csv(spec, ia, ib, o.map_rows),
        )?;
    }
    write_file(out, "search.toml", spec.text.as_bytes())?;
    let figures = draw_figures(spec, out, o.all, &front, o.map_rows)?;
    if let Some(b) = o.best {
        write_file(out, "best.toml", best_toml(spec, b)?.as_bytes())?;
    }
    let s = search_md(spec, o, front.len(), &figures);
    write_file(out, "search.md", s.as_bytes())
}

/// The header of candidates.csv and pareto.csv: id, generation, gains, feasible, worst metrics,
/// objective, violation.
fn candidate_header(spec: &SearchSpec) -> Vec<String> {
    let mut header: Vec<String> = vec!["candidate".into(), "generation".into()];
    header.extend(spec.gains.iter().map(|g| g.key.clone()));
    header.push("feasible".into());
    header.extend(
        WorstCase::column_names()
            .iter()
            .map(|c| format!("worst_{c}")),
    );
    header.extend(["objective".into(), "violation".into()]);
    header
}

/// One candidate's row of candidates.csv and pareto.csv (columns of [`candidate_header`]).
fn candidate_row(c: &Candidate) -> Vec<String> {
    let w = &c.worst;
    let mut r = vec![c.id.to_string(), c.generation.to_string()];
    r.extend(c.gains.iter().map(|x| format!("{x}")));
    r.push((c.feasible as u8).to_string());
    r.extend(w.columns().iter().map(|x| format!("{x}")));
    r.extend([format!("{}", c.objective), format!("{}", c.violation)]);
    r
}

/// feasible_region.csv: the map's cells over gains `ia` and `ib`.
fn feasible_region_csv(spec: &SearchSpec, ia: usize, ib: usize, map_rows: &[MapRow]) -> Vec<u8> {
    let h: Vec<String> = vec![
        spec.gains[ia].key.clone(),
        spec.gains[ib].key.clone(),
        "worst_max_e_over_rho".into(),
        "feasible".into(),
        "objective".into(),
    ];
    let rows: Vec<Vec<String>> = map_rows
        .iter()
        .map(|r| {
            vec![
                format!("{}", r.0),
                format!("{}", r.1),
                format!("{}", r.2),
                (r.3 as u8).to_string(),
                format!("{}", r.4),
            ]
        })
        .collect();
    csv_bytes(&h, &rows)
}

/// best.toml: usable as a sweep file, serialised from a table (values round-trip exactly).
fn best_toml(spec: &SearchSpec, b: &Candidate) -> Result<String> {
    use toml::{Table, Value as T};
    let mut sweep = Table::new();
    sweep.insert("name".into(), T::String(format!("{}_best", spec.name)));
    sweep.insert("seed".into(), T::Integer(spec.seed as i64));
    let mut base = Table::new();
    for (k, v) in &spec.base {
        base.insert(k.clone(), v.to_toml());
    }
    for (g, x) in spec.gains.iter().zip(&b.gains) {
        base.insert(g.key.clone(), T::Float(*x));
    }
    let mut numerics = Table::new();
    numerics.insert("horizon_s".into(), T::Float(spec.numerics.horizon_s));
    numerics.insert("elements".into(), T::Integer(spec.numerics.elements as i64));
    if let Some(dt) = spec.numerics.dt {
        numerics.insert("dt".into(), T::Float(dt));
    }
    let mut doc = Table::new();
    doc.insert("sweep".into(), T::Table(sweep));
    doc.insert("base".into(), T::Table(base));
    doc.insert("numerics".into(), T::Table(numerics));
    if !spec.uncertain.is_empty() {
        let mut random = Table::new();
        random.insert(
            "samples".into(),
            T::Integer(spec.verify_samples.max(1) as i64),
        );
        random.insert("seed".into(), T::Integer(fresh_seed(spec) as i64));
        for (k, d) in &spec.uncertain {
            random.insert(k.clone(), d.to_toml());
        }
        doc.insert("random".into(), T::Table(random));
    }
    Ok(format!(
        "# Chosen by `flexsweep search {}`: the best robustly feasible gains.\n# Usable as a sweep file: the gains fixed, the uncertainty set drawn at random with a seed the\n# search never used (the truth verification's fresh plants of search.md, {} of them).\n{}",
        spec.path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default(),
        spec.verify_samples.max(1),
        toml::to_string(&doc).map_err(|e| Error::Invalid(format!("best.toml: {e}")))?
    ))
}

/// search.md, section by section; `front_len` points are on the Pareto front.
fn search_md(spec: &SearchSpec, o: &SearchOutcome, front_len: usize, figures: &[String]) -> String {
    let mut s = format!("# Gain search `{}`\n\n", spec.name);
    s.push_str(&what_was_searched(spec, o.final_samples(spec), o.be));
    s.push_str("| generation | candidates | feasible | best objective so far | best gains so far |\n|---:|---:|---:|---:|---|\n");
    for l in o.gen_lines {
        s.push_str(l);
        s.push('\n');
    }
    s.push_str(&runs_line(spec, o));
    s.push_str(&result_section(spec, o, front_len, figures));
    let at = |p: &[f64]| {
        spec.uncertain
            .iter()
            .zip(p)
            .map(|((k, _), x)| format!("`{k}` = {}", plain(*x)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if spec.defend > 0 {
        s.push_str(&defended_section(spec, o, &at));
    }
    if !spec.uncertain.is_empty() {
        s.push_str(&falsified_worst_section(o.falsified_worst, &at));
    }
    s.push_str(&verification_section(spec, o.ver));
    s
}

/// search.md's "What was searched": the gain box, the uncertainty set (of `final_samples`
/// plants at the end), the fixed keys, the constraints, the objective and the method.
fn what_was_searched(spec: &SearchSpec, final_samples: usize, be: &Backend) -> String {
    let mut s = String::from("## What was searched\n\n");
    for g in &spec.gains {
        s.push_str(&format!(
            "- `{}` in [{}, {}]{}\n",
            g.key,
            g.min,
            g.max,
            if g.log { " (log scale)" } else { "" }
        ));
    }
    s.push_str(&format!(
        "- uncertainty set: {} samples ({} Monte Carlo, seed {}; {} corner plants{}) of {}\n",
        spec.samples.len(),
        spec.monte_carlo,
        spec.uncertainty_seed,
        spec.corners,
        if final_samples > spec.samples.len() {
            format!("; grown to {final_samples} by the falsified plants below")
        } else {
            String::new()
        },
        if spec.uncertain.is_empty() {
            "nothing (the nominal plant only)".to_string()
        } else {
            spec.uncertain
                .iter()
                .map(|(k, d)| format!("`{k}` {}", dist_toml(d)))
                .collect::<Vec<_>>()
                .join(", ")
        }
    ));
    if !spec.base.is_empty() {
        s.push_str(&format!(
            "- fixed: {}\n",
            spec.base
                .iter()
                .map(|(k, v)| format!("`{k}` = {}", toml_value(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    s.push_str(&format!(
        "- constraints on every sample: |e| < rho(t) throughout, no divergence{}\n",
        spec.constraints
            .limits()
            .iter()
            .map(|l| format!(", {} <= {} {}", l.label, plain(l.limit), l.unit))
            .collect::<String>()
    ));
    s.push_str(&format!(
        "- objective: minimise {} (worst case over the set)\n",
        spec.objective
            .iter()
            .map(|(k, w)| format!("{w} x {k}"))
            .collect::<Vec<_>>()
            .join(" + ")
    ));
    s.push_str(&format!(
        "- method: cross-entropy, {} generations x {} candidates, elite {:.0} %, seed {}; horizon {} s, kernel {}; backend {} ({})\n\n",
        spec.generations, spec.population, 100.0 * spec.elite_fraction, spec.seed, spec.numerics.horizon_s, spec.numerics.kernel_description(), be.name(), be.describe()
    ));
    s
}

/// search.md's line on the instance-runs by what they were for, with the wall time, and the
/// "Result" heading after it.
fn runs_line(spec: &SearchSpec, o: &SearchOutcome) -> String {
    // The runs by what they were for: each candidate over the set as it stood in its generation,
    // the map over the final set, and the falsifications (counterexample-guided mode): the rest.
    let (all, runs, falsified) = (o.all, o.runs, o.falsified);
    let final_samples = o.final_samples(spec);
    let gen_runs: usize = all.iter().map(|c| c.samples).sum();
    let map_runs = o.map_rows.len() * final_samples;
    let falsify_runs = runs.saturating_sub(gen_runs + map_runs);
    let first_samples = all.iter().map(|c| c.samples).min().unwrap_or(final_samples);
    format!(
        "\n{runs} instance-runs in all: {gen_runs} for the {} candidates (each over the set as it stood in its generation: {}), {map_runs} for the {}-cell feasibility map ({} plants each){}; wall time {:.1} s.\n\n## Result\n\n",
        all.len(),
        if first_samples == final_samples {
            format!("{final_samples} plants")
        } else {
            format!("{first_samples} plants, growing to {final_samples}")
        },
        o.map_rows.len(),
        final_samples,
        if falsify_runs > 0 {
            format!(
                ", {falsify_runs} for the falsifications ({}{})",
                if falsified > 0 {
                    format!("{falsified} during the search")
                } else {
                    "none during the search".into()
                },
                if o.falsified_worst.is_some() {
                    ", then the chosen gains' with 4x `defend_budget`"
                } else {
                    ""
                }
            )
        } else {
            String::new()
        },
        o.wall
    )
}

/// search.md's "Result" body: how many candidates are feasible, the best one with its margins
/// and warnings, the feasibility map's count and the figures.
fn result_section(
    spec: &SearchSpec,
    o: &SearchOutcome,
    front_len: usize,
    figures: &[String],
) -> String {
    let (all, map_rows) = (o.all, o.map_rows);
    let mut s = String::new();
    let feasible = all.iter().filter(|c| c.feasible).count();
    s.push_str(&format!("{feasible} of {} candidates are robustly feasible (inside the envelope on every sample, constraints met).\n\n", all.len()));
    match o.best {
        Some(b) => {
            s.push_str(&format!(
                "Best: {} — objective {:.6e}; worst case over the set: max |e|/rho = {:.4}, settling time {:.2} s, tip peak {:.4} m, max |tau| {:.3} N m, max |f| {:.4} N, int tau^2 dt {:.4e}. Written to `best.toml`.\n\n",
                spec.gains.iter().zip(&b.gains).map(|(g, x)| format!("`{}` = {x:.6}", g.key)).collect::<Vec<_>>().join(", "),
                b.objective,
                b.worst.max_e_over_rho(),
                b.worst.metric("settling_time_s"),
                b.worst.tip_peak_m,
                b.worst.metric("tau_max_nm"),
                b.worst.metric("f_max_n"),
                b.worst.metric("effort_tau_n2m2s")
            ));
            s.push_str(&format!(
                "Constraint margins of the chosen gains (worst case over the {} plants): {}.\n\n",
                o.final_samples(spec),
                constraint_margins(spec, b).join("; ")
            ));
            for w in o.bounds {
                s.push_str(&format!("**Warning:** {w}.\n\n"));
            }
            s.push_str(&format!("Pareto front (settling time vs control effort, feasible only): {front_len} points in `pareto.csv`.\n\n"));
        }
        None => s.push_str("No candidate is robustly feasible: widen the gain box, loosen the constraints or the envelope, or add generations.\n\n"),
    }
    if spec.map.is_some() {
        let nf = map_rows.iter().filter(|r| r.3).count();
        s.push_str(&format!(
            "Feasible region map: {nf} of {} cells feasible (`feasible_region.csv`).\n\n",
            map_rows.len()
        ));
    }
    for f in figures {
        s.push_str(&format!("![{f}](figures/{f}.png)\n\n"));
    }
    s
}

/// search.md's section on the counterexample-guided defence: the witnesses that joined the set
/// (each plant named by `at` of its point).
fn defended_section(spec: &SearchSpec, o: &SearchOutcome, at: &dyn Fn(&[f64]) -> String) -> String {
    let mut s = format!(
        "## Defended against falsified plants (counterexample-guided)\n\nAfter each generation the {} best candidates were falsified over the set's box ({} instance-runs each, {} falsifications); the {} worst plants found that were not in the set yet joined it (the others were, e.g. its corners), so later generations (and the chosen gains) were judged on them too:\n\n",
        spec.defend,
        spec.defend_budget,
        o.falsified,
        o.witnesses.len()
    );
    for w in o.witnesses {
        s.push_str(&format!(
            "- after generation {}, from candidate {}: max |e|/ρ = {} at {}\n",
            w.generation + 1,
            w.candidate,
            plain(w.max_e_over_rho),
            at(&w.point)
        ));
    }
    s.push('\n');
    s
}

/// search.md's "Verification on the truth tier": the fresh plants' verdict, and the confidence
/// bound it gives when all stayed inside.
fn verification_section(spec: &SearchSpec, ver: Option<&Verification>) -> String {
    let mut s = String::from("## Verification on the truth tier\n\n");
    match ver {
        Some(v) => s.push_str(&format!(
            "The best gains re-run on the CPU truth tier (Hermite FEM + RK4, f64) over {} fresh samples of the uncertainty set{}, not used in the search: {} of {} stay inside the envelope ({}); worst max |e|/rho = {:.4}, worst settling time {:.2} s.\n",
            v.samples,
            if spec.uncertain.is_empty() {
                String::new()
            } else {
                format!(
                    " (each drawing {})",
                    spec.uncertain.iter().map(|(k, _)| format!("`{k}`")).collect::<Vec<_>>().join(", ")
                )
            },
            v.inside,
            v.samples,
            if v.inside == v.samples { "PASS: robustly inside on the fresh set" } else { "FAIL: some fresh plants leave the envelope" },
            v.worst_max_e_over_rho,
            v.worst_settling_time_s
        )),
        None => s.push_str("Not run: no feasible gains.\n"),
    }
    if let Some(v) = ver.filter(|v| v.inside == v.samples) {
        s.push_str(&format!(
            "\nWith all {n} fresh plants inside, the share of the uncertainty set that leaves the envelope is below {} at 95 % confidence (1 - 0.05^(1/n), about 3/n); {} fresh plants (`verify_samples`) would bound it by 1 %.\n",
            plain(clean_run_bound(v.samples)),
            plants_for_bound(0.01),
            n = v.samples
        ));
    }
    s
}

/// search.md's section on the chosen gains falsified over the set's box: the worst plant found
/// (at `at` of its point) and the truth tier's verdict there.
fn falsified_worst_section(w: Option<&Witness>, at: &dyn Fn(&[f64]) -> String) -> String {
    let mut s = String::from("## Falsified worst case of the chosen gains\n\n");
    match w {
        Some(w) => s.push_str(&format!(
            "The chosen gains falsified over the uncertainty set's box (cross-entropy, {} instance-runs), beyond the samples the search ran on. **Falsified worst case of the chosen gains**: max |e|/ρ = {} at {}{}.\n\n",
            w.runs,
            plain(w.max_e_over_rho),
            at(&w.point),
            match &w.truth {
                Some(t) => format!("; on the truth tier: max |e|/ρ = {} ({})", plain(t.max_e_over_rho), if t.inside_envelope() { "inside the envelope: the gains hold there" } else { "leaves the envelope: a counterexample" }),
                None => "; the truth tier could not run it".into(),
            }
        )),
        None => s.push_str("No gains were chosen, so none was falsified.\n\n"),
    }
    s
}

/// The margins of candidate `c` to the envelope and to each `[constraints]` limit, worst case
/// over its set: `max |τ| 31.2 N m of 40 N m (margin 8.8 N m, 22 %)`.
fn constraint_margins(spec: &SearchSpec, c: &Candidate) -> Vec<String> {
    let mut out = vec![format!(
        "envelope max |e|/ρ {} of 1 (margin {})",
        plain(c.worst.max_e_over_rho()),
        plain(1.0 - c.worst.max_e_over_rho())
    )];
    out.extend(spec.constraints.limits().iter().map(|l| {
        let v = c.worst.get(l.metric);
        format!(
            "{} {} {u} of {} {u} (margin {} {u}, {:.0} %)",
            l.label,
            plain(v),
            plain(l.limit),
            plain(l.limit - v),
            100.0 * (l.limit - v) / l.limit,
            u = l.unit
        )
    }));
    out
}

/// The 95 % upper confidence bound on the share of a population that fails, when `n`
/// independent draws all passed: `1 - 0.05^(1/n)` (about 3/n, the "rule of three").
pub fn clean_run_bound(n: usize) -> f64 {
    1.0 - 0.05f64.powf(1.0 / n.max(1) as f64)
}

/// The fewest clean draws that bound the failing share by `share` at 95 % confidence.
fn plants_for_bound(share: f64) -> usize {
    (0.05f64.ln() / (1.0 - share).ln()).ceil() as usize
}

/// Candidate `c`'s smallest margin, relative to its limit (envelope: 1 - max |e|/ρ), and what
/// it is to.
fn tightest_margin(spec: &SearchSpec, c: &Candidate) -> (f64, &'static str) {
    spec.constraints
        .limits()
        .iter()
        .map(|l| ((l.limit - c.worst.get(l.metric)) / l.limit, l.label))
        .chain([(1.0 - c.worst.max_e_over_rho(), "the envelope")])
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("the envelope is always there")
}

/// The Pareto figure (all feasible candidates, the front joined) and the feasible-region map, in
/// `out/figures/`. Returns the figure names.
fn draw_figures(
    spec: &SearchSpec,
    out: &Path,
    all: &[Candidate],
    front: &[&Candidate],
    map_rows: &[MapRow],
) -> Result<Vec<String>> {
    use crate::plot::{Figure, Panel};
    let dir = out.join("figures");
    let mut names = Vec::new();
    if let Some(chart) = pareto_chart(spec, all, front) {
        Figure::single(Panel::Line(chart)).save(&dir, "pareto")?;
        names.push("pareto".to_string());
    }
    if let (Some((ia, ib)), false) = (spec.map, map_rows.is_empty()) {
        let mut fig = Figure::single(Panel::Heat(feasible_region_map(spec, ia, ib, map_rows)));
        fig.panel_size = crate::plot::panel_size_or((980, 640));
        fig.save(&dir, "feasible_region")?;
        names.push("feasible_region".to_string());
    }
    Ok(names)
}

/// The Pareto chart: the feasible candidates as dots, the front joined, in a view on the front
/// and the bulk of the cloud; `None` when no candidate is feasible.
fn pareto_chart(
    spec: &SearchSpec,
    all: &[Candidate],
    front: &[&Candidate],
) -> Option<crate::plot::line::LineChart> {
    use crate::plot::color;
    use crate::plot::line::{LineChart, Series};
    let feasible: Vec<(f64, f64)> = all
        .iter()
        .filter(|c| c.feasible)
        .map(|c| pareto_axes(&c.worst))
        .collect();
    if feasible.is_empty() {
        return None;
    }
    let mut front_pts: Vec<(f64, f64)> = front.iter().map(|c| pareto_axes(&c.worst)).collect();
    front_pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (x_range, y_range, hidden) = pareto_view(&feasible, &front_pts);
    let title = format!(
        "Pareto front, worst case over {} plants",
        all.iter()
            .map(|c| c.samples)
            .max()
            .unwrap_or(spec.samples.len())
    );
    let x_label = if hidden > 0 {
        format!("worst settling time (s); {hidden} feasible candidates beyond the view")
    } else {
        "worst settling time (s)".to_string()
    };
    let mut chart = LineChart::new(&title, &x_label, "worst ∫ τ² dt (N² m² s)")
        .with_series(Series::dots(
            "feasible candidates",
            feasible.clone(),
            color::GRAY,
        ))
        .with_series(Series::line("Pareto front", front_pts.clone(), color::RED))
        .with_series(Series {
            label: None,
            ..Series::dots("", front_pts, color::RED)
        });
    chart.x_range = Some(x_range);
    chart.y_range = Some(y_range);
    // The front's tightest margin to the envelope or a `[constraints]` limit.
    if let Some((m, what)) = front
        .iter()
        .map(|c| tightest_margin(spec, c))
        .min_by(|a, b| a.0.total_cmp(&b.0))
    {
        chart = chart.with_note(&format!(
            "tightest margin on the front: {:.0} % ({what})",
            100.0 * m
        ));
    }
    Some(chart)
}

/// The Pareto chart's view: the front and the bulk of the cloud (up to its 90th percentile on
/// each axis, and at least twice the front's extent), so that one outlier does not squash the
/// front. Returns the x and y ranges and how many feasible points fall outside.
fn pareto_view(
    feasible: &[(f64, f64)],
    front_pts: &[(f64, f64)],
) -> ((f64, f64), (f64, f64), usize) {
    let pct = |mut v: Vec<f64>, q: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    };
    let span = |v: &[f64]| {
        v.iter()
            .cloned()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
    };
    let (fx, fy) = (
        span(&front_pts.iter().map(|p| p.0).collect::<Vec<_>>()),
        span(&front_pts.iter().map(|p| p.1).collect::<Vec<_>>()),
    );
    let (cx, cy) = (
        span(&feasible.iter().map(|p| p.0).collect::<Vec<_>>()),
        span(&feasible.iter().map(|p| p.1).collect::<Vec<_>>()),
    );
    let x_hi = pct(feasible.iter().map(|p| p.0).collect(), 0.9)
        .max(fx.1 + (fx.1 - fx.0).max(0.05 * fx.1.abs()))
        .min(cx.1);
    let y_hi = pct(feasible.iter().map(|p| p.1).collect(), 0.9)
        .max(fy.1 + (fy.1 - fy.0).max(0.05 * fy.1.abs()))
        .min(cy.1);
    let hidden = feasible.iter().filter(|p| p.0 > x_hi || p.1 > y_hi).count();
    let pad = |lo: f64, hi: f64| {
        let d = (hi - lo).max(1e-9 * hi.abs().max(1.0));
        (lo - 0.05 * d, hi + 0.05 * d)
    };
    (pad(cx.0.min(fx.0), x_hi), pad(cy.0.min(fy.0), y_hi), hidden)
}

/// The feasible-region heat map over gains `ia` and `ib`: worst max |e|/ρ per cell, the
/// robustly feasible cells outlined.
fn feasible_region_map(
    spec: &SearchSpec,
    ia: usize,
    ib: usize,
    map_rows: &[MapRow],
) -> crate::plot::heatmap::HeatMap {
    use crate::plot::heatmap::{edges_from_centers, ColorMap, HeatMap, Scale};
    use crate::plot::labels;
    let m = spec.map_cells;
    let xs: Vec<f64> = (0..m).map(|i| map_rows[i * m].0).collect();
    let ys: Vec<f64> = (0..m).map(|j| map_rows[j].1).collect();
    let scale = |g: &GainAxis| if g.log { Scale::Log } else { Scale::Linear };
    let (sx, sy) = (scale(&spec.gains[ia]), scale(&spec.gains[ib]));
    // z[iy][ix]: map row c = ix * m + iy.
    let z: Vec<Vec<Option<f64>>> = (0..m)
        .map(|iy| (0..m).map(|ix| Some(map_rows[ix * m + iy].2)).collect())
        .collect();
    let inside: Vec<Vec<bool>> = (0..m)
        .map(|iy| (0..m).map(|ix| map_rows[ix * m + iy].3).collect())
        .collect();
    let nf = map_rows.iter().filter(|r| r.3).count();
    let hi = map_rows.iter().map(|r| r.2).fold(0.0f64, f64::max);
    let lo = map_rows.iter().map(|r| r.2).fold(f64::INFINITY, f64::min);
    HeatMap {
        title: format!("Robust feasibility of `{}` over {} × {}", spec.name, labels::symbol(&spec.gains[ia].key), labels::symbol(&spec.gains[ib].key)),
        x_label: labels::parameter(&spec.gains[ia].key),
        y_label: labels::parameter(&spec.gains[ib].key),
        z_label: if hi > 2.0 { "worst max |e|/ρ over the set (≥ 2 at the top colour)".into() } else { "worst max |e|/ρ over the set".into() },
        x_edges: edges_from_centers(&xs, sx),
        y_edges: edges_from_centers(&ys, sy),
        x_scale: sx,
        y_scale: sy,
        z,
        color_map: ColorMap::Viridis,
        // Linear over the cells' own range up to 2 (twice the envelope): the feasible cells
        // (all below 1) keep distinct colours; cells beyond 2 are drawn at the top colour.
        z_scale: Scale::Linear,
        z_range: Some((lo.min(1.0), hi.min(2.0).max(lo.min(1.0) + 1e-3))),
        outline: Some(inside),
        outline_label: Some(format!("outlined: robustly feasible (every plant inside the envelope, constraints met): {nf} of {} cells; other gains at the best candidate's", m * m)),
        annotate: m * m <= 160,
        x_ticks: Some(xs),
        y_ticks: Some(ys),
        marks: Vec::new(),
    }
}

/// A value as TOML (numbers keep their point; shared with `falsify`'s worst.toml).
fn toml_value(v: &Value) -> String {
    match v {
        Value::Number(x) => format!("{x:?}"),
        other => other.describe(),
    }
}
