//! The written verdicts: `claims.csv` (every check of every claim) and `report.md` (the claims
//! with their deciding numbers, the sanity checks, the runs' metrics and the figures).

use super::claims::{tip_decay_ratio, verdict, Claim};
use super::figures::figure_list;
use super::runs::{PaperCase, PaperRun};
use crate::engine::Precision;
use crate::params::Instance;
use crate::plot::trajectory::{col, valid};
use crate::plot::Written;

/// `claim,pass,check,run,value,unit,rule,check_pass` rows.
pub(super) fn claims_csv(claims: &[Claim]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "claim",
        "claim_pass",
        "check",
        "run",
        "value",
        "unit",
        "rule",
        "check_pass",
    ])
    .unwrap();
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

/// `tau(0)` of the proposed law from DESIGN.md §3: `0.5 k1 + k2 rho_0 |eps_0| / (rho_0^2 - 0.25)`,
/// `eps_0 = atanh(-0.5 / 0.6)` (at rest, e(0) = -theta_d = -0.5 rad, no delay).
pub fn tau0_expected(inst: &Instance) -> Option<f64> {
    let crate::params::Law::Ppc(g) = inst.law else {
        return None;
    };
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

pub(super) fn report_markdown(run: &PaperRun, claims: &[Claim], figures: &[Written]) -> String {
    let mut s = String::from("# The paper's claims, recomputed\n\n");
    s.push_str(&introduction(run));
    s.push_str(&verdicts(claims));
    for c in claims {
        s.push_str(&claim_section(c));
    }
    s.push_str(&sanity_checks(run));
    s.push_str(&runs_table(run));
    s.push_str("## Figures\n\n");
    for ((_, stem, caption), w) in figure_list().iter().zip(figures) {
        let file = w.png.file_name().and_then(|f| f.to_str()).unwrap_or(stem);
        s.push_str(&format!(
            "### {caption}\n\n![{caption}](figures/{file})\n\n"
        ));
    }
    s
}

/// What was computed, how and where, and where each number comes from.
fn introduction(run: &PaperRun) -> String {
    let mut s = format!(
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
    );
    s.push_str(
        "The deformation fields w(x, t) of Figs. 7 and 12 are not among the kernels' outputs: they come from the **CPU mirror of the kernel scheme** \
         (the same scheme and step, f64), run again for the four runs without UND.\n\n",
    );
    s.push_str("Every verdict below follows from the numbers printed next to it; `claims.csv` holds the same checks, `metrics.csv` the runs' metrics, `trajectories/` and `fields/` the data of the figures.\n\n");
    s
}

/// `text` for a Markdown table cell (its `|` escaped).
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The table of the claims' verdicts.
fn verdicts(claims: &[Claim]) -> String {
    let mut s = String::from("## Verdicts\n\n| claim | verdict | statement |\n|---|---|---|\n");
    for c in claims {
        s.push_str(&format!(
            "| {} | **{}** | {} |\n",
            c.number,
            verdict(c.pass),
            cell(c.statement)
        ));
    }
    s.push('\n');
    s
}

/// One claim: its statement, its criterion and the table of its checks.
fn claim_section(c: &Claim) -> String {
    let mut s = format!(
        "## Claim {}: {}\n\n> {}\n\n",
        c.number,
        verdict(c.pass),
        c.statement
    );
    s.push_str(&format!("Criterion: {}.\n\n", c.criterion));
    s.push_str("| check | run | number | rule | verdict |\n|---|---|---:|---|---|\n");
    for k in &c.checks {
        let num = if k.unit.is_empty() {
            number(k.value)
        } else {
            format!("{} {}", number(k.value), k.unit)
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            cell(&k.what),
            k.run,
            cell(&num),
            cell(&k.rule),
            verdict(k.pass)
        ));
    }
    s.push('\n');
    s
}

/// Sanity checks (not claims): τ(0) against DESIGN.md's formula, and the CPU-mirror fields' tip
/// against the backend's trajectories.
fn sanity_checks(run: &PaperRun) -> String {
    let mut s = String::from("## Sanity checks\n\n| check | run | computed | expected | verdict |\n|---|---|---:|---:|---|\n");
    for case in [1u32, 2] {
        let k = PaperCase::index(case, "ppc", false);
        let inst = run.cases[k].instance();
        let expected = tau0_expected(&inst).unwrap_or(f64::NAN);
        let got = run.trajectories[k]
            .first()
            .map(|r| r[col::TAU])
            .unwrap_or(f64::NAN);
        let ok = (got - expected).abs() <= 1e-6 * expected.abs();
        s.push_str(&format!("| τ(0) = 0.5 k1 + k2 ρ₀ \\|ε₀\\| / (ρ₀² − 0.25), N m (relative tolerance 1e-6) | {} | {:.9} | {:.9} | {} |\n", run.cases[k].describe(), got, expected, verdict(ok)));
    }
    for (k, f) in &run.fields {
        let traj = valid(&run.trajectories[*k]);
        let mut dev: f64 = 0.0;
        for (t, row) in f.t.iter().zip(&f.w) {
            if let Some(r) = traj
                .iter()
                .find(|r| (r[col::T] - t).abs() < 1e-9 * t.max(1.0))
            {
                dev = dev.max((row[row.len() - 1] - r[col::W_TIP]).abs());
            }
        }
        let tol = if run.precision == Precision::F64 {
            1e-9
        } else {
            1e-3
        };
        s.push_str(&format!(
            "| tip of the CPU-mirror field vs the {} backend's w(l, t): max deviation, m (tolerance {tol:e}) | {} | {:.3e} | 0 | {} |\n",
            run.backend,
            run.cases[*k].describe(),
            dev,
            verdict(dev <= tol)
        ));
    }
    s.push('\n');
    s
}

/// The eight runs' metrics.
fn runs_table(run: &PaperRun) -> String {
    let mut s = String::from("## The eight runs\n\n| run | max \\|e\\|/ρ | first violation, s | settling time, s | e(T), rad | tip min, m | tip max, m | tip residual, m | decay ratio | max \\|τ\\|, N m | max \\|f\\|, N |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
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
    s
}
