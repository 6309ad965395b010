//! `summary.md` of a results folder, computed from its `metrics.csv` text (so a run and a merge
//! write the same kind of summary).

use crate::output::write_atomic;
use std::path::Path;

/// Metrics ranked in the summary: for each, a smaller magnitude is better.
const RANKED: [(&str, &str); 12] = [
    ("max_e_over_rho", "max \\|e\\|/rho"),
    ("violation_time_s", "time outside the envelope, s"),
    ("settling_time_s", "settling time, s"),
    ("e_final_rad", "\\|e\\| at the horizon, rad"),
    ("theta_max_rad", "max theta, rad"),
    ("tip_min_m", "min tip deflection, m"),
    ("tip_max_m", "max tip deflection, m"),
    ("tip_residual_m", "residual tip vibration, m"),
    ("tau_max_nm", "max \\|tau\\|, N m"),
    ("f_max_n", "max \\|f\\|, N"),
    ("clamped_steps", "clamped samples"),
    ("effort_tau_n2m2s", "int tau^2 dt, N^2 m^2 s"),
];

/// Writes `dir/summary.md` for the rows of `metrics_csv` (header included).
pub fn write_summary(dir: &Path, name: &str, metrics_csv: &str, context: &str) -> Result<(), String> {
    let mut rdr = csv::Reader::from_reader(metrics_csv.as_bytes());
    let header: Vec<String> = rdr.headers().map_err(|e| e.to_string())?.iter().map(String::from).collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(c_id), Some(c_fv), Some(c_div)) = (col("instance"), col("first_violation_s"), col("diverged")) else {
        return Err("metrics.csv lacks instance/first_violation_s/diverged columns".into());
    };
    let rows: Vec<csv::StringRecord> = rdr.records().collect::<Result<_, _>>().map_err(|e| e.to_string())?;
    let n = rows.len();
    let diverged = rows.iter().filter(|r| &r[c_div] == "1").count();
    let inside = rows.iter().filter(|r| r[c_fv].is_empty() && &r[c_div] != "1").count();
    let frac = |k: usize| if n == 0 { 0.0 } else { 100.0 * k as f64 / n as f64 };
    let mut s = format!("# Sweep `{name}`: summary\n\n");
    s.push_str(&format!("- instances: {n}\n"));
    s.push_str(&format!("- inside the envelope throughout (|e| < rho, not diverged): {inside} ({:.1} %)\n", frac(inside)));
    s.push_str(&format!("- left the envelope: {} ({:.1} %)\n", n - inside - diverged.min(n - inside), frac(n - inside - diverged.min(n - inside))));
    s.push_str(&format!("- diverged: {diverged} ({:.1} %)\n", frac(diverged)));
    s.push_str(&format!("- run: {context}\n\n"));
    s.push_str("Best and worst instance by each metric (smaller magnitude is better; diverged runs excluded):\n\n");
    s.push_str("| metric | best instance | value | worst instance | value |\n|---|---:|---:|---:|---:|\n");
    for (m, label) in RANKED {
        let Some(c) = col(m) else { continue };
        let vals: Vec<(String, f64)> = rows
            .iter()
            .filter(|r| &r[c_div] != "1")
            .filter_map(|r| r[c].parse::<f64>().ok().map(|v| (r[c_id].to_string(), v)))
            .collect();
        let best = vals.iter().min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let worst = vals.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        if let (Some(b), Some(w)) = (best, worst) {
            s.push_str(&format!("| {label} | {} | {:.6e} | {} | {:.6e} |\n", b.0, b.1, w.0, w.1));
        }
    }
    s.push_str("\nAll rows: `metrics.csv` (one per instance, parameters then metrics).\n");
    write_atomic(&dir.join("summary.md"), s.as_bytes()).map_err(|e| e.to_string())
}
