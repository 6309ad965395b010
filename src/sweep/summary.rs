//! `summary.md` of a results folder, computed from its `metrics.csv` text (so a run and a merge
//! write the same kind of summary): the counts first, then the instances that left the envelope,
//! then the best and worst instance of each metric where that discriminates, each with the
//! parameters that vary in the sweep beside its id, values in plain notation with units.

use crate::error::{Error, Result};
use crate::output::write_atomic;
use std::path::Path;

/// Which rows a ranked metric is judged over.
#[derive(Clone, Copy, PartialEq)]
enum Over {
    /// Every instance that did not diverge.
    All,
    /// Only instances that settled (a settling time of an unsettled run is just the horizon).
    Settled,
    /// Only instances of the proposed law (PID applies no tip force).
    Ppc,
}

/// Metrics ranked in the summary (for each, a smaller magnitude is better): column, label, unit.
const RANKED: [(&str, &str, &str, Over); 12] = [
    ("max_e_over_rho", "max \\|e\\|/ρ", "", Over::All),
    ("violation_time_s", "time outside the envelope", "s", Over::All),
    ("settling_time_s", "settling time (settled runs)", "s", Over::Settled),
    ("e_final_rad", "\\|e\\| at the horizon", "rad", Over::All),
    ("theta_max_rad", "max θ", "rad", Over::All),
    ("tip_min_m", "min tip deflection", "m", Over::All),
    ("tip_max_m", "max tip deflection", "m", Over::All),
    ("tip_residual_m", "residual tip vibration", "m", Over::All),
    ("tau_max_nm", "max \\|τ\\|", "N m", Over::All),
    ("f_max_n", "max \\|f\\| (proposed law)", "N", Over::Ppc),
    ("clamped_steps", "clamped samples", "", Over::All),
    ("effort_tau_n2m2s", "∫ τ² dt", "N² m² s", Over::All),
];

/// Most instances listed in the table of those that left the envelope.
const MAX_LEFT_LISTED: usize = 10;
/// Most varying parameters shown beside an instance id.
const MAX_PARAMS_SHOWN: usize = 5;

/// A number in plain notation where that reads well (4 significant digits), else scientific.
pub fn plain(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

/// Writes `dir/summary.md` for the rows of `metrics_csv` (header included).
pub fn write_summary(dir: &Path, name: &str, metrics_csv: &str, context: &str) -> Result<()> {
    let s = render_summary(name, metrics_csv, context)?;
    let p = dir.join("summary.md");
    write_atomic(&p, s.as_bytes()).map_err(Error::io("write", &p))
}

/// The text of `summary.md`.
pub fn render_summary(name: &str, metrics_csv: &str, context: &str) -> Result<String> {
    let mut rdr = csv::Reader::from_reader(metrics_csv.as_bytes());
    let header: Vec<String> = rdr.headers().map_err(Error::CsvText)?.iter().map(String::from).collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(c_id), Some(c_fv), Some(c_div), Some(c_set)) = (col("instance"), col("first_violation_s"), col("diverged"), col("settled")) else {
        return Err(Error::Invalid("metrics.csv lacks instance/first_violation_s/diverged/settled columns".into()));
    };
    let rows: Vec<csv::StringRecord> = rdr.records().collect::<std::result::Result<_, _>>().map_err(Error::CsvText)?;
    let n = rows.len();
    let is_div = |r: &csv::StringRecord| &r[c_div] == "1";
    let diverged = rows.iter().filter(|r| is_div(r)).count();
    let inside = rows.iter().filter(|r| r[c_fv].is_empty() && !is_div(r)).count();
    let left = n - inside - diverged;
    let settled = rows.iter().filter(|r| &r[c_set] == "1").count();
    let pct = |k: usize| if n == 0 { "0 %".to_string() } else { format!("{:.1} %", 100.0 * k as f64 / n as f64) };

    // The parameter columns that vary: what tells instances apart.
    let first_metric = col("max_e_over_rho").unwrap_or(header.len());
    let varying: Vec<usize> = (c_id + 1..first_metric).filter(|&c| rows.iter().any(|r| r[c] != rows[0][c])).collect();
    let describe = |r: &csv::StringRecord| -> String {
        let parts: Vec<String> = varying
            .iter()
            .take(MAX_PARAMS_SHOWN)
            .filter(|&&c| !r[c].is_empty())
            .map(|&c| {
                let v = r[c].parse::<f64>().map(plain).unwrap_or_else(|_| r[c].to_string());
                format!("{} {v}", header[c])
            })
            .collect();
        if parts.is_empty() {
            format!("#{}", &r[c_id])
        } else {
            format!("#{} ({})", &r[c_id], parts.join(", "))
        }
    };

    let mut s = format!("# Sweep `{name}`: summary\n\n");
    s.push_str(&format!("**{n} instances**: {inside} inside the envelope throughout ({}), {left} left it ({}), {diverged} diverged ({}); {settled} of {n} settled (|e| within the settling tolerance at the horizon).\n\n", pct(inside), pct(left), pct(diverged)));
    s.push_str(&format!("Run: {context}.\n\n"));
    if !varying.is_empty() {
        s.push_str(&format!("Parameters that vary: {}.\n\n", varying.iter().map(|&c| format!("`{}`", header[c])).collect::<Vec<_>>().join(", ")));
    }

    // The instances that left, worst first.
    if left > 0 {
        let c_m = col("max_e_over_rho");
        let mut out: Vec<&csv::StringRecord> = rows.iter().filter(|r| !r[c_fv].is_empty() && !is_div(r)).collect();
        let m_of = |r: &csv::StringRecord| c_m.and_then(|c| r[c].parse::<f64>().ok()).unwrap_or(f64::NAN);
        out.sort_by(|a, b| m_of(b).total_cmp(&m_of(a)));
        s.push_str(&format!("## Instances that left the envelope ({left}{})\n\n", if left > MAX_LEFT_LISTED { format!(", the {MAX_LEFT_LISTED} worst") } else { String::new() }));
        s.push_str("| instance | max \\|e\\|/ρ | first violation, s | time outside, s |\n|---|---:|---:|---:|\n");
        for r in out.iter().take(MAX_LEFT_LISTED) {
            let g = |k: &str| col(k).and_then(|c| r[c].parse::<f64>().ok()).map(plain).unwrap_or_else(|| "-".into());
            s.push_str(&format!("| {} | {} | {} | {} |\n", describe(r), g("max_e_over_rho"), g("first_violation_s"), g("violation_time_s")));
        }
        s.push('\n');
    }

    // Best and worst, only where the metric tells instances apart.
    let c_law = col("law");
    let mut table = String::new();
    let mut same = Vec::new();
    for (m, label, unit, over) in RANKED {
        let Some(c) = col(m) else { continue };
        let vals: Vec<(&csv::StringRecord, f64)> = rows
            .iter()
            .filter(|r| !is_div(r))
            .filter(|r| over != Over::Settled || &r[c_set] == "1")
            .filter(|r| over != Over::Ppc || c_law.map(|cl| &r[cl] == "ppc").unwrap_or(true))
            .filter_map(|r| r[c].parse::<f64>().ok().map(|v| (r, v)))
            .collect();
        let best = vals.iter().min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let worst = vals.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let unit_txt = if unit.is_empty() { String::new() } else { format!(", {unit}") };
        match (best, worst) {
            (Some(b), Some(w)) if vals.len() >= 2 && b.1.abs() != w.1.abs() => {
                table.push_str(&format!("| {label}{unit_txt} | {} | {} | {} | {} |\n", plain(b.1), describe(b.0), plain(w.1), describe(w.0)));
            }
            (Some(b), Some(_)) => same.push(format!("{label} {}{}", plain(b.1), if unit.is_empty() { String::new() } else { format!(" {unit}") })),
            _ => {}
        }
    }
    if !table.is_empty() {
        s.push_str("## Best and worst instance by metric\n\nSmaller magnitude is better; diverged runs excluded.\n\n");
        s.push_str("| metric | best | instance | worst | instance |\n|---|---:|---|---:|---|\n");
        s.push_str(&table);
        s.push('\n');
    }
    if !same.is_empty() {
        s.push_str(&format!("The same for every instance it applies to: {}.\n\n", same.join("; ")));
    }
    s.push_str("All rows: `metrics.csv` (one per instance: its parameters, then the metrics; columns in `sweeps/README.md`).\n");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::{plain, render_summary};

    #[test]
    fn no_settling_row_when_nothing_settled() {
        let head = format!("instance,law,plant.l,{}", crate::metrics::Metrics::HEADER.join(","));
        // Two PID runs that leave and never settle: settling time = horizon (50 s) in both.
        let row = |id: u32, l: f64| format!("{id},pid,{l},2.5,10,40,50,0,0.1,0.6,-0.1,0.1,0.01,5,0,0,0,,100,0\n");
        let text = format!("{head}\n{}{}", row(0, 5.0), row(1, 6.0));
        let s = render_summary("t", &text, "test").unwrap();
        assert!(s.contains("**2 instances**: 0 inside the envelope throughout (0.0 %), 2 left it (100.0 %), 0 diverged (0.0 %); 0 of 2 settled"), "{s}");
        assert!(!s.contains("settling time"), "no run settled, so no settling time is ranked:\n{s}");
        assert!(s.contains("| #0 (plant.l 5) |"), "{s}");
    }

    #[test]
    fn plain_notation_where_it_reads_well() {
        assert_eq!(plain(34.58789), "34.59");
        assert_eq!(plain(0.9643664), "0.9644");
        assert_eq!(plain(200.0), "200");
        assert_eq!(plain(1.651544e-6), "1.652e-6");
        assert_eq!(plain(-0.2733), "-0.2733");
        assert_eq!(plain(8112.33), "8112");
        assert_eq!(plain(0.0), "0");
    }
}
