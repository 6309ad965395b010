//! `flexsweep paper`: the paper's eight runs (DESIGN.md §3: cases 1 and 2, proposed law and PID,
//! without and with UND), its figures 3-12, and its four claims decided from the computed numbers.
//!
//! The eight runs go through the kernel tier as one batch on the chosen backend (GPU when there is
//! an adapter), all eight trajectories captured. The GPU reads back no nodal state, so the beam's
//! deformation `w(x, t)` (Figs. 7 and 12) is recomputed for the four runs without UND by the f64 CPU
//! mirror of the same scheme ([`crate::scheme::field`]), and checked against the batch's tip
//! trajectory.
//!
//! Output folder:
//!
//! ```text
//! DIR/metrics.csv              one row per run: case, law, und, the `simulate` metric columns, context
//! DIR/trajectories/SLUG.csv    t, theta, omega, e, rho, w_tip, tau, f every 0.1 s (SLUG: case1-ppc-nominal, ...)
//! DIR/fields/caseC-LAW.csv     w(x, t) at every node, every 0.5 s (runs without UND)
//! DIR/figures/figNN-*.png|svg  the paper's figures 3-12
//! DIR/claims.csv               every check of every claim: its number, rule and verdict
//! DIR/report.md                the claims with their deciding numbers and PASS/FAIL, the figures
//! ```

use crate::engine::{Backend, Precision};
use crate::metrics::Metrics;
use crate::output::{trajectory_csv, write_atomic};
use crate::params::{Instance, Numerics};
use crate::plot::trajectory::{col, max_abs_after, series, valid, Trajectory};
use crate::plot::{color, labels, ColorMap, Figure, HeatMap, Legend, LineChart, Panel, Scale, Series, Written};
use crate::scheme::field::{capture_field, Field};
use crate::scheme::{prepare_batch, BatchSetup};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One of the paper's eight runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperCase {
    /// Gain case, 1 or 2.
    pub case: u32,
    /// `ppc` (the proposed law) or `pid`.
    pub law: &'static str,
    /// With the paper's UND (uncertain plant, sensor noise, torque delay).
    pub und: bool,
}

impl PaperCase {
    /// The eight runs in the order of `sweeps/paper.toml`: case, then law (ppc, pid), then UND
    /// (without, with), the last fastest.
    pub fn all() -> Vec<PaperCase> {
        let mut v = Vec::new();
        for case in [1, 2] {
            for law in ["ppc", "pid"] {
                for und in [false, true] {
                    v.push(PaperCase { case, law, und });
                }
            }
        }
        v
    }

    pub fn instance(&self) -> Instance {
        Instance::paper(self.case, self.law, self.und).expect("paper presets exist")
    }

    /// File-name form: `case1-ppc-nominal`, `case2-pid-und`.
    pub fn slug(&self) -> String {
        format!("case{}-{}-{}", self.case, self.law, if self.und { "und" } else { "nominal" })
    }

    /// `proposed` or `PID`.
    pub fn law_name(&self) -> &'static str {
        if self.law == "ppc" {
            "proposed"
        } else {
            "PID"
        }
    }

    /// `case 1, proposed, without UND`.
    pub fn describe(&self) -> String {
        format!("case {}, {}, {} UND", self.case, self.law_name(), if self.und { "with" } else { "without" })
    }

    /// Index of (case, law, und) in [`PaperCase::all`].
    pub fn index(case: u32, law: &str, und: bool) -> usize {
        PaperCase::all().iter().position(|c| c.case == case && c.law == law && c.und == und).expect("a paper case")
    }
}

/// Options of [`run_paper`].
#[derive(Debug, Clone)]
pub struct PaperOptions {
    pub out: PathBuf,
    /// `auto`, `gpu` or `cpu`.
    pub backend: String,
    pub precision: Precision,
    /// The paper's: `Numerics::default()` (200 s, modal kernel, automatic step, samples every 0.1 s).
    pub numerics: Numerics,
    /// Spacing of the deformation field's samples, s (rounded to a multiple of the trajectory's).
    pub field_interval_s: f64,
    /// Write into `out` even when it holds files flexsweep did not write there (default false).
    pub overwrite: bool,
}

impl PaperOptions {
    pub fn new(out: &Path) -> Self {
        Self { out: out.to_path_buf(), backend: "auto".into(), precision: Precision::F64, numerics: Numerics::default(), field_interval_s: 0.5, overwrite: false }
    }
}

/// The computed runs.
#[derive(Debug, Clone)]
pub struct PaperRun {
    pub cases: Vec<PaperCase>,
    pub metrics: Vec<Metrics>,
    pub trajectories: Vec<Trajectory>,
    /// Deformation fields of the runs without UND: (index into `cases`, field).
    pub fields: Vec<(usize, Field)>,
    pub setup: BatchSetup,
    pub numerics: Numerics,
    /// `gpu` or `cpu`, and the adapter or thread count.
    pub backend: String,
    pub adapter: String,
    pub precision: Precision,
    /// Wall time of the batch, s.
    pub wall_s: f64,
}

/// Runs the eight cases (one batch, trajectories captured) and the four deformation fields.
pub fn simulate_paper(o: &PaperOptions) -> Result<PaperRun, String> {
    let cases = PaperCase::all();
    let rows: Vec<(u32, Instance)> = cases.iter().enumerate().map(|(k, c)| (k as u32, c.instance())).collect();
    let capture: Vec<usize> = (0..rows.len()).collect();
    let batch = prepare_batch(&rows, &o.numerics, &capture).map_err(|e| e.to_string())?;
    let be = Backend::open_for(&o.backend, o.precision, true)?;
    eprintln!("paper: 8 runs on the {} backend ({}), precision {}", be.name(), be.describe(), o.precision.name());
    let start = Instant::now();
    let result = be.run(&batch, o.precision, &|_| {})?;
    let wall_s = start.elapsed().as_secs_f64();
    let setup = batch.setup;
    let m = ((o.field_interval_s / o.numerics.sample_interval_s).round() as u32).max(1);
    let every = setup.decimate * m;
    let fields = cases
        .iter()
        .enumerate()
        .filter(|(_, c)| !c.und)
        .map(|(k, c)| (k, capture_field(&batch, k, &c.instance().plant, every)))
        .collect();
    Ok(PaperRun {
        cases,
        metrics: result.metrics,
        trajectories: result.trajectories,
        fields,
        setup,
        numerics: o.numerics,
        backend: be.name().to_string(),
        adapter: be.describe(),
        precision: o.precision,
        wall_s,
    })
}

// ---------------------------------------------------------------------------------------------
// Claims

/// Claim 1: the time from which the proposed law must hold theta at theta_d and theta_t at zero, s
/// (the paper: "within 160 seconds").
pub const SETTLED_FROM_S: f64 = 160.0;
/// Claim 1: tolerance on |e| = |theta - theta_d|, rad: the settling tolerance (2 % of theta_d).
pub const E_TOL_RAD: f64 = 0.01;
/// Claim 1: tolerance on |theta_t|, rad/s (2 % of the about 0.05 rad/s peak of the paper's Fig. 4).
pub const OMEGA_TOL_RAD_S: f64 = 1e-3;
/// Claim 1: PID's error is "still significant at 200 s" when max |e| over the last this many
/// seconds exceeds [`E_TOL_RAD`].
pub const PID_WINDOW_S: f64 = 20.0;

/// The paper's claims (DESIGN.md §3), as stated there.
pub const CLAIMS: [&str; 4] = [
    "Case 1, proposed: theta reaches theta_d and theta_t decays to zero within 160 s; under PID the angle error is still significant at 200 s.",
    "Tip vibration w(l,t) decays faster under the proposed law than under PID.",
    "Under the proposed law |e| < rho(t) throughout, with and without UND; under PID e leaves the bounds.",
    "Case 2 (larger gains) does better still; PID still leaves the bounds, the proposed law does not.",
];

/// One check of a claim: the number that decides it, the rule, the verdict.
#[derive(Debug, Clone)]
pub struct Check {
    /// What is measured, e.g. `max |e| for t >= 160 s`.
    pub what: String,
    /// The run(s) it is measured on.
    pub run: String,
    /// The deciding number, in `unit`.
    pub value: f64,
    pub unit: &'static str,
    /// The rule the number must satisfy, e.g. `<= 0.01 rad`.
    pub rule: String,
    pub pass: bool,
}

/// A claim and its verdict: PASS when every check passes.
#[derive(Debug, Clone)]
pub struct Claim {
    pub number: usize,
    pub statement: &'static str,
    /// How the claim is decided, in words.
    pub criterion: String,
    pub checks: Vec<Check>,
    pub pass: bool,
}

fn verdict(pass: bool) -> &'static str {
    if pass {
        "PASS"
    } else {
        "FAIL"
    }
}

/// Peak-normalised residual tip vibration: max |w(l)| over the last 20 % of the horizon divided by
/// max |w(l)| over the run.
pub fn tip_decay_ratio(m: &Metrics) -> f64 {
    m.tip_residual_m / m.tip_min_m.abs().max(m.tip_max_m.abs())
}

/// Decides the four claims from the runs' metrics and trajectories (`cases[k]` <-> `metrics[k]`,
/// `trajectories[k]`), over a run of `horizon_s`.
pub fn evaluate_claims(cases: &[PaperCase], metrics: &[Metrics], trajectories: &[Trajectory], horizon_s: f64) -> Vec<Claim> {
    let at = |case: u32, law: &str, und: bool| {
        let k = cases.iter().position(|c| c.case == case && c.law == law && c.und == und).expect("all eight runs");
        (cases[k], &metrics[k], &trajectories[k])
    };
    let mut claims = Vec::new();

    // 1. Case 1: proposed settled from 160 s on; PID not settled in the last 20 s.
    let mut checks = Vec::new();
    for und in [false, true] {
        let (c, _, tr) = at(1, "ppc", und);
        let e = max_abs_after(tr, col::E, SETTLED_FROM_S).unwrap_or(f64::INFINITY);
        checks.push(Check { what: format!("max |e| for t ≥ {SETTLED_FROM_S} s"), run: c.describe(), value: e, unit: "rad", rule: format!("≤ {E_TOL_RAD} rad"), pass: e <= E_TOL_RAD });
        let w = max_abs_after(tr, col::OMEGA, SETTLED_FROM_S).unwrap_or(f64::INFINITY);
        checks.push(Check { what: format!("max |θ_t| for t ≥ {SETTLED_FROM_S} s"), run: c.describe(), value: w, unit: "rad/s", rule: format!("≤ {OMEGA_TOL_RAD_S} rad/s"), pass: w <= OMEGA_TOL_RAD_S });
    }
    for und in [false, true] {
        let (c, _, tr) = at(1, "pid", und);
        let from = horizon_s - PID_WINDOW_S;
        let e = max_abs_after(tr, col::E, from).unwrap_or(0.0);
        checks.push(Check { what: format!("max |e| for t ≥ {from} s"), run: c.describe(), value: e, unit: "rad", rule: format!("> {E_TOL_RAD} rad"), pass: e > E_TOL_RAD });
    }
    claims.push(Claim {
        number: 1,
        statement: CLAIMS[0],
        criterion: format!(
            "from the trajectories (samples every {} s), without and with UND: under the proposed law |e| ≤ {E_TOL_RAD} rad (the settling tolerance, 2 % of θ_d) and |θ_t| ≤ {OMEGA_TOL_RAD_S} rad/s (2 % of the ≈ 0.05 rad/s peak in the paper's Fig. 4) at every sample from {SETTLED_FROM_S} s on; under PID, \"significant\" means |e| > {E_TOL_RAD} rad at some sample of the last {PID_WINDOW_S} s",
            trajectories.first().and_then(|t| (t.len() > 1).then(|| t[1][col::T] - t[0][col::T])).map(crate::plot::fmt_tick).unwrap_or_else(|| "?".into())
        ),
        pass: checks.iter().all(|c| c.pass),
        checks,
    });

    // 2. Tip vibration decays faster: peak-normalised residual, case 1 (the paper's Fig. 5).
    let mut checks = Vec::new();
    for und in [false, true] {
        let (cp, mp, _) = at(1, "ppc", und);
        let (ci, mi, _) = at(1, "pid", und);
        let (rp, ri) = (tip_decay_ratio(mp), tip_decay_ratio(mi));
        checks.push(Check {
            what: "residual/peak |w(l)| (residual: max over the last 20 %)".into(),
            run: cp.describe(),
            value: rp,
            unit: "",
            rule: format!("< PID's {} ({})", crate::plot::fmt_tick(ri), ci.describe()),
            pass: rp < ri,
        });
    }
    claims.push(Claim {
        number: 2,
        statement: CLAIMS[1],
        criterion: "case 1 (the paper's Fig. 5), without and with UND: the decay ratio tip_residual_m / max(|tip_min_m|, |tip_max_m|) — the largest |w(l,t)| over the last 20 % of the horizon relative to the largest over the run — is smaller under the proposed law than under PID".into(),
        pass: checks.iter().all(|c| c.pass),
        checks,
    });

    // 3 and 4: envelope, per case; case 2 also settles sooner.
    let envelope_checks = |case: u32| {
        let mut checks = Vec::new();
        for und in [false, true] {
            let (c, m, _) = at(case, "ppc", und);
            checks.push(Check {
                what: "max |e|/ρ (no violation recorded, not diverged)".into(),
                run: c.describe(),
                value: m.max_e_over_rho,
                unit: "",
                rule: "inside: first_violation_s empty, diverged = 0".into(),
                pass: m.inside_envelope(),
            });
        }
        for und in [false, true] {
            let (c, m, _) = at(case, "pid", und);
            checks.push(Check {
                what: format!(
                    "max |e|/ρ (first violation at {})",
                    m.first_violation_s.map(|t| format!("{t:.2} s")).unwrap_or_else(|| "none".into())
                ),
                run: c.describe(),
                value: m.max_e_over_rho,
                unit: "",
                rule: "leaves: first_violation_s recorded".into(),
                pass: m.first_violation_s.is_some(),
            });
        }
        checks
    };
    let checks = envelope_checks(1);
    claims.push(Claim {
        number: 3,
        statement: CLAIMS[2],
        criterion: "case 1 (the paper's Fig. 6), from the in-kernel envelope metric on every time step: the proposed law never reaches |e| ≥ ρ(t) (first_violation_s empty) and does not diverge, without and with UND; PID reaches it (first_violation_s recorded), without and with UND".into(),
        pass: checks.iter().all(|c| c.pass),
        checks,
    });
    let mut checks = envelope_checks(2);
    for und in [false, true] {
        let (c2, m2, _) = at(2, "ppc", und);
        let (_, m1, _) = at(1, "ppc", und);
        checks.push(Check {
            what: format!("settling time (last time |e| > {E_TOL_RAD} rad)"),
            run: c2.describe(),
            value: m2.settling_time_s,
            unit: "s",
            rule: format!("< case 1's {:.2} s", m1.settling_time_s),
            pass: m2.settled && m2.settling_time_s < m1.settling_time_s,
        });
    }
    claims.push(Claim {
        number: 4,
        statement: CLAIMS[3],
        criterion: format!("case 2 (the paper's Figs. 8-11), without and with UND: as claim 3 for the envelope; \"does better still\" means the proposed law settles (|e| ≤ {E_TOL_RAD} rad for good, settling_time_s) sooner than in case 1 and stays settled to the horizon"),
        pass: checks.iter().all(|c| c.pass),
        checks,
    });
    claims
}

// ---------------------------------------------------------------------------------------------
// Outputs

/// What [`run_paper`] produced.
pub struct PaperOutcome {
    pub run: PaperRun,
    pub claims: Vec<Claim>,
    pub figures: Vec<Written>,
    pub report: PathBuf,
}

/// Column names of the paper's `metrics.csv`.
pub fn metrics_header() -> Vec<&'static str> {
    let mut h = vec!["case", "law", "und"];
    h.extend(Metrics::HEADER);
    h.extend(["tier", "backend", "precision", "scheme", "modes", "elements", "dt_s", "steps"]);
    h
}

/// Runs the eight cases and writes everything into `o.out` (see the module docs).
pub fn run_paper(o: &PaperOptions) -> Result<PaperOutcome, String> {
    let dir = &o.out;
    // Never into a folder of someone else's (a sweep run, the user's files) unless asked.
    crate::output::claim_out_dir(dir, "paper", o.overwrite)?;
    let run = simulate_paper(o)?;
    let io = |e: std::io::Error| e.to_string();
    for sub in ["trajectories", "fields", "figures"] {
        std::fs::create_dir_all(dir.join(sub)).map_err(|e| format!("cannot create {}: {e}", dir.join(sub).display()))?;
    }
    // metrics.csv
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(metrics_header()).unwrap();
    for (c, m) in run.cases.iter().zip(&run.metrics) {
        let mut row = vec![c.case.to_string(), c.law.to_string(), c.und.to_string()];
        row.extend(m.fields());
        row.extend([
            "kernel".to_string(),
            run.backend.clone(),
            run.precision.name().to_string(),
        ]);
        row.extend(run.setup.discretisation_columns().into_iter().map(|(_, v)| v));
        row.extend([
            format!("{:e}", run.setup.dt),
            run.setup.steps.to_string(),
        ]);
        w.write_record(&row).unwrap();
    }
    write_atomic(&dir.join("metrics.csv"), &w.into_inner().unwrap()).map_err(io)?;
    for (c, t) in run.cases.iter().zip(&run.trajectories) {
        write_atomic(&dir.join("trajectories").join(format!("{}.csv", c.slug())), &trajectory_csv(t)).map_err(io)?;
    }
    for (k, f) in &run.fields {
        let c = run.cases[*k];
        write_atomic(&dir.join("fields").join(format!("case{}-{}.csv", c.case, c.law)), &f.to_csv()).map_err(io)?;
    }
    let claims = evaluate_claims(&run.cases, &run.metrics, &run.trajectories, run.numerics.horizon_s);
    write_atomic(&dir.join("claims.csv"), &claims_csv(&claims)).map_err(io)?;
    let figures = paper_figures(&run, &dir.join("figures"))?;
    let report = dir.join("report.md");
    write_atomic(&report, report_markdown(&run, &claims, &figures).as_bytes()).map_err(io)?;
    Ok(PaperOutcome { run, claims, figures, report })
}

/// `claim,pass,check,run,value,unit,rule,check_pass` rows.
fn claims_csv(claims: &[Claim]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["claim", "claim_pass", "check", "run", "value", "unit", "rule", "check_pass"]).unwrap();
    for c in claims {
        for k in &c.checks {
            w.write_record([
                c.number.to_string(),
                verdict(c.pass).to_string(),
                k.what.clone(),
                k.run.clone(),
                format!("{:.10e}", k.value),
                k.unit.to_string(),
                k.rule.clone(),
                verdict(k.pass).to_string(),
            ])
            .unwrap();
        }
    }
    w.into_inner().unwrap()
}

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

fn paper_figures(run: &PaperRun, dir: &Path) -> Result<Vec<Written>, String> {
    let idx = |case: u32, law: &str, und: bool| PaperCase::index(case, law, und);
    let tr = |k: usize| valid(&run.trajectories[k]);
    let mut out = Vec::new();
    let list = figure_list();
    for case in [1u32, 2] {
        let figs: Vec<&(u32, String, String)> = list.iter().filter(|f| f.1.contains(&format!("-case{case}-"))).collect();
        let pair = |und: bool| (idx(case, "ppc", und), idx(case, "pid", und));
        let sub = |und: bool| if und { "(b) with UND" } else { "(a) without UND" };
        let t_end = run.numerics.horizon_s;
        // Figs. 3/8: angle.
        let panels = [false, true]
            .map(|und| {
                let (p, q) = pair(und);
                let td = run.cases[p].instance().envelope.theta_d;
                Panel::Line(
                    LineChart::new(sub(und), labels::TIME, labels::THETA)
                        .with_series(Series::dashed("θ_d", vec![(0.0, td), (t_end, td)], color::BLACK))
                        .with_series(Series::line("θ (proposed)", series(tr(p), col::THETA), color::BLUE))
                        .with_series(Series::line("θ (PID)", series(tr(q), col::THETA), color::ORANGE))
                        .with_legend(Legend::LowerRight),
                )
            })
            .to_vec();
        out.push(Figure::row(&figs[0].2, panels).save(dir, &figs[0].1)?);
        // Figs. 4/9, 5/10: angular velocity, tip deflection.
        for (f, c, sym, ylabel) in [(figs[1], col::OMEGA, "θ_t", labels::OMEGA), (figs[2], col::W_TIP, "w(l, t)", labels::TIP)] {
            let panels = [false, true]
                .map(|und| {
                    let (p, q) = pair(und);
                    Panel::Line(
                        LineChart::new(sub(und), labels::TIME, ylabel)
                            .with_series(Series::line(&format!("{sym} (proposed)"), series(tr(p), c), color::BLUE))
                            .with_series(Series::line(&format!("{sym} (PID)"), series(tr(q), c), color::ORANGE)),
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
                        .with_series(Series::line("e(t) (proposed)", series(tr(p), col::E), color::BLUE))
                        .with_series(Series::line("e(t) (PID)", series(tr(q), col::E), color::ORANGE)),
                )
            })
            .to_vec();
        out.push(Figure::row(&figs[3].2, panels).save(dir, &figs[3].1)?);
        // Figs. 7/12: w(x, t), PID then proposed, one colour range for both.
        let field = |law: &str| {
            let k = idx(case, law, false);
            &run.fields.iter().find(|(i, _)| *i == k).expect("fields of the runs without UND").1
        };
        let (fp, fq) = (field("pid"), field("ppc"));
        let m = fp.max_abs().max(fq.max_abs()).max(1e-12);
        let panels = [("(a) PID", fp), ("(b) proposed law", fq)].map(|(title, f)| Panel::Heat(deformation_map(title, f, m))).to_vec();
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
    let z = (0..f.x.len()).map(|j| f.w.iter().map(|row| Some(row[j])).collect()).collect();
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
    }
}

/// `tau(0)` of the proposed law from DESIGN.md §3: `0.5 k1 + k2 rho_0 |eps_0| / (rho_0^2 - 0.25)`,
/// `eps_0 = atanh(-0.5 / 0.6)` (at rest, e(0) = -theta_d = -0.5 rad, no delay).
pub fn tau0_expected(inst: &Instance) -> Option<f64> {
    let crate::params::Law::Ppc(g) = inst.law else { return None };
    let env = inst.envelope;
    let e0 = -env.theta_d;
    let eps0 = (e0 / env.rho_0).atanh();
    Some(-g.k1 * e0 + g.k2 * env.rho_0 * eps0.abs() / (env.rho_0 * env.rho_0 - e0 * e0))
}

/// A number for the report: 5 significant digits, scientific outside [1e-3, 1e4).
fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (4 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.4e}")
    }
}

fn report_markdown(run: &PaperRun, claims: &[Claim], figures: &[Written]) -> String {
    let mut s = String::from("# The paper's claims, recomputed\n\n");
    s.push_str(&format!(
        "Ma, Wen & Jin (2019), \"PDE model-based boundary control of a spacecraft with double flexible appendages under prescribed performance\": \
         the eight runs of DESIGN.md §3 (cases 1 and 2 × proposed law and PID × without and with UND), horizon {} s, \
         computed by flexsweep {} through the kernel tier ({}, dt = {:.4e} s, {} steps) \
         as one batch on the **{} backend** ({}), precision {}, in {:.2} s.\n\n",
        run.numerics.horizon_s,
        env!("CARGO_PKG_VERSION"),
        run.setup.describe(),
        run.setup.dt,
        run.setup.steps,
        run.backend,
        run.adapter,
        run.precision.name(),
        run.wall_s
    ));
    s.push_str(
        "The deformation fields w(x, t) of Figs. 7 and 12 are not among the kernels' outputs: they come from the **CPU mirror of the kernel scheme** \
         (the same scheme and step, f64), run again for the four runs without UND.\n\n",
    );
    s.push_str("Every verdict below follows from the numbers printed next to it; `claims.csv` holds the same checks, `metrics.csv` the runs' metrics, `trajectories/` and `fields/` the data of the figures.\n\n");
    s.push_str("## Verdicts\n\n| claim | verdict | statement |\n|---|---|---|\n");
    for c in claims {
        s.push_str(&format!("| {} | **{}** | {} |\n", c.number, verdict(c.pass), c.statement.replace('|', "\\|")));
    }
    s.push('\n');
    for c in claims {
        s.push_str(&format!("## Claim {}: {}\n\n> {}\n\n", c.number, verdict(c.pass), c.statement));
        s.push_str(&format!("Criterion: {}.\n\n", c.criterion));
        s.push_str("| check | run | number | rule | verdict |\n|---|---|---:|---|---|\n");
        for k in &c.checks {
            let num = if k.unit.is_empty() { number(k.value) } else { format!("{} {}", number(k.value), k.unit) };
            s.push_str(&format!("| {} | {} | {} | {} | {} |\n", k.what.replace('|', "\\|"), k.run, num.replace('|', "\\|"), k.rule.replace('|', "\\|"), verdict(k.pass)));
        }
        s.push('\n');
    }
    // Sanity checks (not claims).
    s.push_str("## Sanity checks\n\n| check | run | computed | expected | verdict |\n|---|---|---:|---:|---|\n");
    for case in [1u32, 2] {
        let k = PaperCase::index(case, "ppc", false);
        let inst = run.cases[k].instance();
        let expected = tau0_expected(&inst).unwrap_or(f64::NAN);
        let got = run.trajectories[k].first().map(|r| r[col::TAU]).unwrap_or(f64::NAN);
        let ok = (got - expected).abs() <= 1e-6 * expected.abs();
        s.push_str(&format!("| τ(0) = 0.5 k1 + k2 ρ₀ \\|ε₀\\| / (ρ₀² − 0.25), N m (relative tolerance 1e-6) | {} | {:.9} | {:.9} | {} |\n", run.cases[k].describe(), got, expected, verdict(ok)));
    }
    for (k, f) in &run.fields {
        let traj = valid(&run.trajectories[*k]);
        let mut dev: f64 = 0.0;
        for (t, row) in f.t.iter().zip(&f.w) {
            if let Some(r) = traj.iter().find(|r| (r[col::T] - t).abs() < 1e-9 * t.max(1.0)) {
                dev = dev.max((row[row.len() - 1] - r[col::W_TIP]).abs());
            }
        }
        let tol = if run.precision == Precision::F64 { 1e-9 } else { 1e-3 };
        s.push_str(&format!(
            "| tip of the CPU-mirror field vs the {} backend's w(l, t): max deviation, m (tolerance {tol:e}) | {} | {:.3e} | 0 | {} |\n",
            run.backend,
            run.cases[*k].describe(),
            dev,
            verdict(dev <= tol)
        ));
    }
    s.push('\n');
    // Runs.
    s.push_str("## The eight runs\n\n| run | max \\|e\\|/ρ | first violation, s | settling time, s | e(T), rad | tip min, m | tip max, m | tip residual, m | decay ratio | max \\|τ\\|, N m | max \\|f\\|, N |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (c, m) in run.cases.iter().zip(&run.metrics) {
        s.push_str(&format!(
            "| {} | {:.4} | {} | {:.2} | {:.3e} | {:.4} | {:.4} | {:.3e} | {:.4} | {:.3} | {:.4} |\n",
            c.describe(),
            m.max_e_over_rho,
            m.first_violation_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "none".into()),
            m.settling_time_s,
            m.e_final_rad,
            m.tip_min_m,
            m.tip_max_m,
            m.tip_residual_m,
            tip_decay_ratio(m),
            m.tau_max_nm,
            m.f_max_n
        ));
    }
    s.push_str("\n(decay ratio: tip residual / max |w(l)|; settling tolerance 0.01 rad; the clamp count and efforts are in `metrics.csv`.)\n\n");
    s.push_str("## Figures\n\n");
    for ((_, stem, caption), w) in figure_list().iter().zip(figures) {
        let file = w.png.file_name().and_then(|f| f.to_str()).unwrap_or(stem);
        s.push_str(&format!("### {caption}\n\n![{caption}](figures/{file})\n\n"));
    }
    s
}
