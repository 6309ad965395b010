//! The report's table of instances: those that left the envelope (or diverged) and the worst
//! ones by max |e|/rho, each with the parameters that vary and, where the folder can re-run it,
//! the command that reproduces it.

use crate::error::{Error, Result};
use std::path::Path;

/// Most rows of the table.
pub const MAX_ROWS: usize = 50;

/// The rows of the table: header cells and body rows (all cells plain text), and a note.
pub struct InstanceTable {
    /// Column names.
    pub header: Vec<String>,
    /// One row per instance listed, the cells in `header`'s order.
    pub rows: Vec<Vec<String>>,
    /// What the table holds, in words.
    pub note: String,
}

/// How a folder's rows are named and re-run.
pub enum Source<'a> {
    /// A sweep's `metrics.csv` (`instance` column): `flexsweep simulate --from DIR --instance ID
    /// --tier kernel --out instance-ID` (reproduces the row bit for bit).
    Run(&'a str),
    /// The paper's `metrics.csv` (`case`, `law`, `und`): `flexsweep simulate --case C --law L
    /// [--und] --tier kernel --out ...` (the run on the kernel tier with the default numerics).
    Paper,
    /// A falsification's `evaluations.csv`: each row re-run by `flexsweep simulate` with the
    /// witness file's fixed values (`base`: key and TOML value, in the file's order), the row's
    /// own values of the keys it has a column of, and the run's numerics flags (`numerics`).
    Falsify {
        /// `[base]` of `worst.toml`: (key, TOML value).
        base: Vec<(String, String)>,
        /// `simulate` flags of `worst.toml`'s `[numerics]` (`--horizon 200`, `--dt 0.04`, ...).
        numerics: Vec<String>,
    },
    /// Evaluations without a command per row (search candidates: each is judged over a set).
    Plain(String),
}

/// The `simulate` flag that sets parameter `key` (a registry key) to the TOML value `value`:
/// `--l 5.2`, `--law pid`, `--und` (nothing for `und = false`); `None` for a key it has none for.
pub fn simulate_flag(key: &str, value: &str) -> Option<String> {
    let d = crate::sweep::registry::param(key)?;
    let v = value.trim_matches('"');
    Some(match (key, v) {
        ("und", "true") => "--und".into(),
        ("und", _) => String::new(),
        _ => format!("--{} {v}", d.flag),
    })
}

/// The `simulate` flag of a `[numerics]` key and its TOML value; `None` for a key it has none for.
pub fn numerics_flag(key: &str, value: &str) -> Option<String> {
    let flag = match key {
        "horizon_s" => "horizon",
        "dt" => "dt",
        "clamp_delta" => "clamp-delta",
        "settle_tol_rad" => "settle-tol",
        "sample_interval_s" => "sample-interval",
        "truth_tol" => "truth-tol",
        "elements" => "elements",
        "scheme" => "scheme",
        "modes" => "modes",
        _ => return None,
    };
    Some(format!("--{flag} {}", value.trim_matches('"')))
}

/// Whether a column holds an instance's parameters (not a metric or context).
fn is_parameter(name: &str) -> bool {
    name.contains('.') || matches!(name, "case" | "law" | "und" | "method")
}

/// The table of `csv` (a metrics.csv-like file with a `max_e_over_rho` column, or a search's
/// candidates with `worst_max_e_over_rho`), or `None` when it has neither.
pub fn table(csv: &Path, source: Source) -> Result<Option<InstanceTable>> {
    let (mut reader, header) = open_csv(csv)?;
    let col = |k: &str| header.iter().position(|h| h == k);
    let Some(obj) = col("max_e_over_rho").or_else(|| col("worst_max_e_over_rho")) else {
        return Ok(None);
    };
    let rows = Records {
        records: read_records(&mut reader, csv)?,
        header,
    };
    let (header, records) = (&rows.header, &rows.records);
    let id_col = rows.col("instance").or_else(|| rows.col("run"));
    // Parameters that vary over the rows (all of them when there is one row).
    let params: Vec<usize> = (0..header.len())
        .filter(|&c| is_parameter(&header[c]))
        .filter(|&c| records.len() < 2 || records.iter().any(|r| r[c] != records[0][c]))
        .collect();
    let order = rows.worst_first(obj);
    let n_left = records.iter().filter(|r| rows.left(r)).count();
    let shown = order.len().min(MAX_ROWS);
    let mut head = vec!["row".to_string()];
    if let Some(c) = id_col {
        head[0] = header[c].clone();
    }
    head.extend(params.iter().map(|&c| header[c].clone()));
    let metric_cols: Vec<usize> = METRICS.iter().filter_map(|m| rows.col(m)).collect();
    head.extend(metric_cols.iter().map(|&c| header[c].clone()));
    head.push("status".into());
    let with_command = !matches!(source, Source::Plain(_));
    if with_command {
        head.push("reproduce".into());
    }
    let short = |v: &str| match v.parse::<f64>() {
        Ok(x) if v.contains('e') || v.len() > 8 => crate::sweep::summary::plain(x),
        _ => v.to_string(),
    };
    let mut body = Vec::new();
    for &i in order.iter().take(shown) {
        let r = &records[i];
        let id = id_col.map_or_else(|| i.to_string(), |c| r[c].clone());
        let mut row = vec![id.clone()];
        row.extend(params.iter().map(|&c| short(&r[c])));
        row.extend(metric_cols.iter().map(|&c| short(&r[c])));
        let status = if rows.diverged(r) {
            "diverged"
        } else if rows.left(r) {
            "left"
        } else {
            "inside"
        };
        row.push(status.into());
        row.extend(rows.reproduce(&source, r, &id));
        body.push(row);
    }
    let what = match &source {
        Source::Plain(w) => format!("; {w}"),
        _ => String::new(),
    };
    let note = format!(
        "{n_left} of {} rows left the envelope or diverged; listed: {} ({}the worst by max |e|/ρ first{what}). Click a column's heading to sort by it.",
        records.len(),
        body.len(),
        if body.len() < records.len() { "" } else { "all, " },
    );
    Ok(Some(InstanceTable {
        header: head,
        rows: body,
        note,
    }))
}

/// The metric columns of the table, in this order, where the file has them.
const METRICS: [&str; 12] = [
    "max_e_over_rho",
    "first_violation_s",
    "violation_time_s",
    "settling_time_s",
    "tip_max_m",
    "tau_max_nm",
    "worst_max_e_over_rho",
    "worst_samples_violating",
    "worst_settling_time_s",
    "worst_tip_peak_m",
    "worst_tau_max_nm",
    "objective",
];

/// A reader of `csv` and its header (the records not read yet).
pub(super) fn open_csv(csv: &Path) -> Result<(csv::Reader<std::fs::File>, Vec<String>)> {
    let mut reader = csv::Reader::from_path(csv).map_err(|e| Error::CsvOpen {
        path: csv.into(),
        source: e,
    })?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| Error::Csv {
            path: csv.into(),
            source: e,
        })?
        .iter()
        .map(String::from)
        .collect();
    Ok((reader, header))
}

/// The records of `reader` (of file `csv`), all cells as text.
pub(super) fn read_records(
    reader: &mut csv::Reader<std::fs::File>,
    csv: &Path,
) -> Result<Vec<Vec<String>>> {
    let mut records = Vec::new();
    for r in reader.records() {
        let r = r.map_err(|e| Error::Csv {
            path: csv.into(),
            source: e,
        })?;
        records.push(r.iter().map(String::from).collect::<Vec<_>>());
    }
    Ok(records)
}

/// The rows of a csv file by the names of its columns.
struct Records {
    header: Vec<String>,
    records: Vec<Vec<String>>,
}

impl Records {
    /// The index of column `k`.
    fn col(&self, k: &str) -> Option<usize> {
        self.header.iter().position(|h| h == k)
    }

    /// Row `r`'s cell `k` is a positive number.
    fn positive(&self, r: &[String], k: &str) -> bool {
        self.col(k)
            .and_then(|c| r[c].parse::<f64>().ok())
            .is_some_and(|d| d > 0.0)
    }

    /// Row `r` diverged (or, for a search candidate, some of its samples did).
    fn diverged(&self, r: &[String]) -> bool {
        self.positive(r, "diverged") || self.positive(r, "worst_samples_diverged")
    }

    /// Row `r` left the envelope or diverged.
    fn left(&self, r: &[String]) -> bool {
        self.col("first_violation_s")
            .is_some_and(|c| !r[c].is_empty())
            || self.diverged(r)
            || self.positive(r, "worst_samples_violating")
    }

    /// The rows' indices worst first: diverged and left ones before the others, then by max
    /// |e|/rho (column `obj`; no number counts as the worst), then in file order.
    fn worst_first(&self, obj: usize) -> Vec<usize> {
        let records = &self.records;
        let mut order: Vec<usize> = (0..records.len()).collect();
        let key = |r: &[String]| r[obj].parse::<f64>().ok().unwrap_or(f64::INFINITY);
        order.sort_by(|&a, &b| {
            let (ra, rb) = (&records[a], &records[b]);
            self.left(rb)
                .cmp(&self.left(ra))
                .then(key(rb).total_cmp(&key(ra)))
                .then(a.cmp(&b))
        });
        order
    }

    /// The command that reproduces row `r` (named `id`) of a folder of `source`; `None` for
    /// [`Source::Plain`].
    fn reproduce(&self, source: &Source, r: &[String], id: &str) -> Option<String> {
        match source {
            Source::Run(dir) => Some(format!(
                "flexsweep simulate --from {dir} --instance {id} --tier kernel --out instance-{id}"
            )),
            Source::Paper => {
                let g = |k: &str| self.col(k).map(|c| r[c].as_str()).unwrap_or("");
                let und = g("und") == "true";
                Some(format!(
                    "flexsweep simulate --case {} --law {}{} --tier kernel --out case{}-{}{}",
                    g("case"),
                    g("law"),
                    if und { " --und" } else { "" },
                    g("case"),
                    g("law"),
                    if und { "-und" } else { "" }
                ))
            }
            Source::Falsify { base, numerics } => {
                let mut cmd = vec!["flexsweep simulate".to_string()];
                for (k, v) in base {
                    let v = self.col(k).map_or(v.as_str(), |c| r[c].as_str());
                    cmd.extend(simulate_flag(k, v).filter(|f| !f.is_empty()));
                }
                cmd.extend(numerics.iter().cloned());
                let method = self.col("method").map_or("evaluation", |c| r[c].as_str());
                cmd.push(format!("--tier kernel --out {method}-{id}"));
                Some(cmd.join(" "))
            }
            Source::Plain(_) => None,
        }
    }
}
