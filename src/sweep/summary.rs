//! `summary.md` of a results folder, computed from its `metrics.csv` in one streaming pass (so a
//! run and a merge write the same kind of summary, and memory does not grow with the sweep): the
//! counts first, then the instances that left the envelope, then the best and worst instance of
//! each metric where that discriminates, each with the parameters that vary in the sweep beside
//! its id, values in plain notation with units.

use crate::error::{Error, Result};
use crate::output::write_atomic;
use std::path::Path;

use crate::metrics::Over;

/// Metrics ranked in the summary (for each, a smaller magnitude is better): column, label, unit,
/// which rows; the rows of the metric registry ([`crate::metrics::METRICS`]) with `ranked`, in
/// column order.
fn ranked_metrics() -> Vec<RankedDef> {
    crate::metrics::METRICS
        .iter()
        .filter_map(|d| d.ranked.map(|r| (d.key, r.label, r.unit, r.over)))
        .collect()
}

/// Most instances listed in the table of those that left the envelope.
const MAX_LEFT_LISTED: usize = 10;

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

/// Writes `dir/summary.md` for the rows of the `metrics.csv` file at `metrics_csv` (header
/// included), read in one streaming pass.
pub fn write_summary(dir: &Path, name: &str, metrics_csv: &Path, context: &str) -> Result<()> {
    let file = crate::input::open_regular(metrics_csv).map_err(Error::io("read", metrics_csv))?;
    let s = render_summary_from(
        name,
        std::io::BufReader::with_capacity(1 << 20, file),
        context,
    )
    .map_err(|e| match e {
        Error::CsvText(source) => Error::Csv {
            path: metrics_csv.into(),
            source,
        },
        other => other.context(metrics_csv.display().to_string()),
    })?;
    let p = dir.join("summary.md");
    write_atomic(&p, s.as_bytes()).map_err(Error::io("write", &p))
}

/// The text of `summary.md` for `metrics_csv` (header included).
pub fn render_summary(name: &str, metrics_csv: &str, context: &str) -> Result<String> {
    render_summary_from(name, metrics_csv.as_bytes(), context)
}

/// The best and the worst row of one ranked metric so far (by magnitude), and how many rows it
/// was judged over.
struct Extremes {
    count: usize,
    /// The first row of smallest magnitude (as `Iterator::min_by` picks).
    best: Option<(csv::StringRecord, f64)>,
    /// The last row of largest magnitude (as `Iterator::max_by` picks).
    worst: Option<(csv::StringRecord, f64)>,
}

/// The text of `summary.md`, from the rows read once, in order, from `metrics_csv`: memory holds
/// the counts and the few rows the summary shows, not the file (a sweep's file can be GBs).
pub fn render_summary_from(
    name: &str,
    metrics_csv: impl std::io::Read,
    context: &str,
) -> Result<String> {
    let mut rdr = csv::Reader::from_reader(metrics_csv);
    let header: Vec<String> = rdr
        .headers()
        .map_err(Error::CsvText)?
        .iter()
        .map(String::from)
        .collect();
    let cols = Columns::locate(header)?;
    let ranked_defs = ranked_metrics();
    let mut t = Tally::new(&cols, &ranked_defs);
    for rec in rdr.records() {
        let r = rec.map_err(Error::CsvText)?;
        t.add(&cols, &ranked_defs, r);
    }
    let varying: Vec<usize> = (cols.id + 1..cols.first_metric)
        .filter(|&c| t.differs[c])
        .collect();
    let describe = |r: &csv::StringRecord| describe_row(&cols, &varying, r);

    let mut s = counts_section(name, context, &t, &cols, &varying);
    s.push_str(&by_value_section(&t, &cols, &varying, &describe));
    s.push_str(&left_section(&t, &cols, &describe));
    s.push_str(&extremes_section(&ranked_defs, &t.extremes, &describe));
    s.push_str("All rows: `metrics.csv` (one per instance: its parameters, then the metrics; columns in `sweeps/README.md`).\n");
    Ok(s)
}

/// Where the summary's columns are in metrics.csv's header.
struct Columns {
    /// The header.
    header: Vec<String>,
    /// `instance`.
    id: usize,
    /// `first_violation_s`.
    first_violation: usize,
    /// `diverged`.
    diverged: usize,
    /// `settled`.
    settled: usize,
    /// The first metric column (`max_e_over_rho`; the header's length without it): the
    /// parameters are the columns between `instance` and it.
    first_metric: usize,
    /// `max_e_over_rho`, when there.
    max_e: Option<usize>,
    /// `law`, when there.
    law: Option<usize>,
    /// `peaks_unresolved`, when there.
    peaks: Option<usize>,
}

impl Columns {
    /// Finds the columns in `header`; an error when a required one is missing.
    fn locate(header: Vec<String>) -> Result<Columns> {
        let col = |n: &str| header.iter().position(|h| h == n);
        let (Some(id), Some(first_violation), Some(diverged), Some(settled)) = (
            col("instance"),
            col("first_violation_s"),
            col("diverged"),
            col("settled"),
        ) else {
            return Err(Error::Invalid(
                "metrics.csv lacks instance/first_violation_s/diverged/settled columns".into(),
            ));
        };
        let first_metric = col("max_e_over_rho").unwrap_or(header.len());
        let (max_e, law, peaks) = (col("max_e_over_rho"), col("law"), col("peaks_unresolved"));
        Ok(Columns {
            header,
            id,
            first_violation,
            diverged,
            settled,
            first_metric,
            max_e,
            law,
            peaks,
        })
    }

    /// The index of column `n`, when there.
    fn col(&self, n: &str) -> Option<usize> {
        self.header.iter().position(|h| h == n)
    }
}

/// The counts and the few rows the summary shows, accumulated row by row.
struct Tally {
    /// Rows read.
    n: usize,
    /// Rows that diverged.
    diverged: usize,
    /// Rows inside the envelope throughout.
    inside: usize,
    /// Rows settled at the horizon.
    settled: usize,
    /// Runs inside the envelope whose torque and force peaks are not resolved (riders).
    riders: usize,
    /// The first row, and which parameter columns differ from it somewhere: what tells
    /// instances apart.
    first: Option<csv::StringRecord>,
    /// Per column: differs from the first row somewhere.
    differs: Vec<bool>,
    /// The worst instances that left, by max |e|/rho, worst first (ties: the earlier row first).
    left_rows: Vec<(f64, csv::StringRecord)>,
    /// The best and worst row of each ranked metric.
    extremes: Vec<Extremes>,
    /// The ranked metrics' columns, when there.
    ranked: Vec<Option<usize>>,
    /// Per parameter column, the tally of each of its values while it has at most
    /// [`MAX_BY_VALUE`] distinct ones (`None` beyond: a drawn parameter, not an axis).
    by_value: Vec<Option<Vec<ValueTally>>>,
}

/// Most distinct values of a parameter for the "by value" table (an axis beside the draws).
const MAX_BY_VALUE: usize = 24;

/// The rows with one value of a parameter: how many, how many inside, the worst of them.
struct ValueTally {
    /// The value as written in metrics.csv.
    value: String,
    /// Rows with it.
    n: usize,
    /// Of them, inside the envelope throughout.
    inside: usize,
    /// The largest max |e|/rho among them (diverged: infinite), and its row.
    worst: Option<(f64, csv::StringRecord)>,
}

/// A ranked metric's definition: column, label, unit, which rows.
type RankedDef = (&'static str, &'static str, &'static str, Over);

impl Tally {
    /// An empty tally for the columns `cols` and the metrics `defs`.
    fn new(cols: &Columns, defs: &[RankedDef]) -> Tally {
        Tally {
            n: 0,
            diverged: 0,
            inside: 0,
            settled: 0,
            riders: 0,
            first: None,
            differs: vec![false; cols.first_metric],
            left_rows: Vec::new(),
            extremes: defs
                .iter()
                .map(|_| Extremes {
                    count: 0,
                    best: None,
                    worst: None,
                })
                .collect(),
            ranked: defs.iter().map(|(m, ..)| cols.col(m)).collect(),
            by_value: (0..cols.first_metric).map(|_| Some(Vec::new())).collect(),
        }
    }

    /// Counts row `r` (inside: `inside`) under its value of every parameter still tallied.
    fn add_by_value(&mut self, cols: &Columns, r: &csv::StringRecord, inside: bool, div: bool) {
        let m = if div {
            f64::INFINITY
        } else {
            cols.max_e
                .and_then(|c| r[c].parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        for c in cols.id + 1..cols.first_metric {
            let Some(list) = &mut self.by_value[c] else {
                continue;
            };
            let at = match list.iter().position(|v| v.value == r[c]) {
                Some(at) => at,
                None if list.len() >= MAX_BY_VALUE => {
                    self.by_value[c] = None;
                    continue;
                }
                None => {
                    list.push(ValueTally {
                        value: r[c].to_string(),
                        n: 0,
                        inside: 0,
                        worst: None,
                    });
                    list.len() - 1
                }
            };
            let v = &mut list[at];
            v.n += 1;
            v.inside += inside as usize;
            if v.worst.as_ref().is_none_or(|(w, _)| m > *w) {
                v.worst = Some((m, r.clone()));
            }
        }
    }

    /// Counts row `r`, and keeps it where it is among the worst that left or a metric's extreme.
    fn add(&mut self, cols: &Columns, defs: &[RankedDef], r: csv::StringRecord) {
        let (c_fv, c_div, c_set) = (cols.first_violation, cols.diverged, cols.settled);
        self.n += 1;
        let div = &r[c_div] == "1";
        self.diverged += div as usize;
        self.inside += (r[c_fv].is_empty() && !div) as usize;
        self.settled += (&r[c_set] == "1") as usize;
        self.riders +=
            (r[c_fv].is_empty() && !div && cols.peaks.is_some_and(|c| &r[c] == "1")) as usize;
        self.add_by_value(cols, &r, r[c_fv].is_empty() && !div, div);
        match &self.first {
            None => self.first = Some(r.clone()),
            Some(f0) => {
                for c in cols.id + 1..cols.first_metric {
                    self.differs[c] = self.differs[c] || r[c] != f0[c];
                }
            }
        }
        if !r[c_fv].is_empty() && !div {
            let m = cols
                .max_e
                .and_then(|c| r[c].parse::<f64>().ok())
                .unwrap_or(f64::NAN);
            // Insert after every row at least as bad: a stable descending order, as a full sort gives.
            let at = self
                .left_rows
                .partition_point(|(x, _)| m.total_cmp(x).is_le());
            if at < MAX_LEFT_LISTED {
                self.left_rows.insert(at, (m, r.clone()));
                self.left_rows.truncate(MAX_LEFT_LISTED);
            }
        }
        if div {
            return;
        }
        self.add_extremes(cols, defs, &r);
    }

    /// Updates each ranked metric's best and worst row with (not diverged) row `r`, where the
    /// metric applies to it.
    fn add_extremes(&mut self, cols: &Columns, defs: &[RankedDef], r: &csv::StringRecord) {
        let c_set = cols.settled;
        for (k, (_, _, _, over)) in defs.iter().enumerate() {
            let Some(c) = self.ranked[k] else { continue };
            if (*over == Over::Settled && &r[c_set] != "1")
                || matches!(over, Over::Law(law) if cols.law.is_some_and(|cl| &r[cl] != law.name()))
            {
                continue;
            }
            let Ok(v) = r[c].parse::<f64>() else { continue };
            let x = &mut self.extremes[k];
            x.count += 1;
            if x.best
                .as_ref()
                .is_none_or(|(_, b)| v.abs().total_cmp(&b.abs()).is_lt())
            {
                x.best = Some((r.clone(), v));
            }
            if x.worst
                .as_ref()
                .is_none_or(|(_, w)| v.abs().total_cmp(&w.abs()).is_ge())
            {
                x.worst = Some((r.clone(), v));
            }
        }
    }
}

/// Row `r` named by its id and every parameter that varies (axes and random draws alike): an
/// instance is only reproduced, or understood, with all of them.
fn describe_row(cols: &Columns, varying: &[usize], r: &csv::StringRecord) -> String {
    let parts: Vec<String> = varying
        .iter()
        .filter(|&&c| !r[c].is_empty())
        .map(|&c| {
            let v = r[c]
                .parse::<f64>()
                .map(plain)
                .unwrap_or_else(|_| r[c].to_string());
            format!("{} {v}", cols.header[c])
        })
        .collect();
    if parts.is_empty() {
        format!("#{}", &r[cols.id])
    } else {
        format!("#{} ({})", &r[cols.id], parts.join(", "))
    }
}

/// The summary's title, counts, riders, run context and the parameters that vary.
fn counts_section(
    name: &str,
    context: &str,
    t: &Tally,
    cols: &Columns,
    varying: &[usize],
) -> String {
    let (n, inside, diverged, settled, riders) = (t.n, t.inside, t.diverged, t.settled, t.riders);
    let left = n - inside - diverged;
    let pct = |k: usize| share_percent(k, n);
    let mut s = format!("# Sweep `{name}`: summary\n\n");
    s.push_str(&format!("**{n} instances**: {inside} inside the envelope throughout ({}), {left} left it ({}), {diverged} diverged ({}); {settled} of {n} settled (|e| within the settling tolerance at the horizon).\n\n", pct(inside), pct(left), pct(diverged)));
    if riders > 0 {
        s.push_str(&format!(
            "{riders} of the {inside} inside came within {} of the envelope (`peaks_unresolved` = 1): their `tau_max_nm` and `f_max_n` are the unsaturated barrier law's spike, which neither tier resolves; do not size an actuator on them (`docs/convergence.md`, section D).\n\n",
            plain(crate::metrics::PEAK_RESOLVED_MARGIN)
        ));
    }
    s.push_str(&format!("Run: {context}.\n\n"));
    if !varying.is_empty() {
        s.push_str(&format!(
            "Parameters that vary: {}.\n\n",
            varying
                .iter()
                .map(|&c| format!("`{}`", cols.header[c]))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    s
}

/// Per value of a parameter that takes few values while others vary too (an axis beside random
/// draws, e.g. an actuator limit over random plants): how many of its instances stay inside, the
/// worst, and the values at which every one does.
fn by_value_section(
    t: &Tally,
    cols: &Columns,
    varying: &[usize],
    describe: &dyn Fn(&csv::StringRecord) -> String,
) -> String {
    let mut s = String::new();
    if varying.len() < 2 {
        return s;
    }
    for &c in varying {
        let Some(list) = &t.by_value[c] else { continue };
        if list.len() < 2 || list.iter().all(|v| v.n == 1) {
            continue;
        }
        let key = &cols.header[c];
        let mut rows: Vec<&ValueTally> = list.iter().collect();
        rows.sort_by(
            |a, b| match (a.value.parse::<f64>(), b.value.parse::<f64>()) {
                (Ok(x), Ok(y)) => x.total_cmp(&y),
                _ => a.value.cmp(&b.value),
            },
        );
        s.push_str(&format!(
            "## By `{key}`

| `{key}` | instances | inside | worst max \\|e\\|/ρ | instance |
|---:|---:|---:|---:|---|
"
        ));
        for v in &rows {
            let (m, row) = v.worst.as_ref().expect("a value has a row");
            let shown = if m.is_infinite() {
                "diverged".to_string()
            } else {
                plain(*m)
            };
            s.push_str(&format!(
                "| {} | {} | {} | {shown} | {} |
",
                v.value,
                v.n,
                v.inside,
                describe(row)
            ));
        }
        let all: Vec<&str> = rows
            .iter()
            .filter(|v| v.inside == v.n)
            .map(|v| v.value.as_str())
            .collect();
        if all.is_empty() {
            s.push_str(&format!(
                "\nAt no value of `{key}` do all its instances stay inside.\n\n"
            ));
        } else {
            s.push_str(&format!("\nEvery instance stays inside at `{key}` = {}; the first such value in the table: **{}**.\n\n", all.join(", "), all[0]));
        }
    }
    s
}

/// The table of the instances that left the envelope, worst first (empty when none left).
fn left_section(
    t: &Tally,
    cols: &Columns,
    describe: &dyn Fn(&csv::StringRecord) -> String,
) -> String {
    let left = t.n - t.inside - t.diverged;
    let mut s = String::new();
    if left > 0 {
        s.push_str(&format!(
            "## Instances that left the envelope ({left}{})\n\n",
            if left > MAX_LEFT_LISTED {
                format!(", the {MAX_LEFT_LISTED} worst")
            } else {
                String::new()
            }
        ));
        s.push_str("| instance | max \\|e\\|/ρ | first violation, s | time outside, s |\n|---|---:|---:|---:|\n");
        for (_, r) in &t.left_rows {
            let g = |k: &str| {
                cols.col(k)
                    .and_then(|c| r[c].parse::<f64>().ok())
                    .map(plain)
                    .unwrap_or_else(|| "-".into())
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} |\n",
                describe(r),
                g("max_e_over_rho"),
                g("first_violation_s"),
                g("violation_time_s")
            ));
        }
        s.push('\n');
    }
    s
}

/// The best and worst instance of each metric, only where the metric tells instances apart,
/// then the metrics that are the same for every instance.
fn extremes_section(
    defs: &[RankedDef],
    extremes: &[Extremes],
    describe: &dyn Fn(&csv::StringRecord) -> String,
) -> String {
    let mut s = String::new();
    let mut table = String::new();
    let mut same = Vec::new();
    for ((_, label, unit, _), x) in defs.iter().zip(extremes) {
        // A metric labelled as a magnitude (`|e| at the horizon`) shows magnitudes; the others
        // (min tip deflection) keep their sign.
        let shown = |v: f64| {
            if label.contains("\\|") {
                plain(v.abs())
            } else {
                plain(v)
            }
        };
        let unit_txt = if unit.is_empty() {
            String::new()
        } else {
            format!(", {unit}")
        };
        match (&x.best, &x.worst) {
            (Some(b), Some(w)) if x.count >= 2 && b.1.abs() != w.1.abs() => {
                table.push_str(&format!(
                    "| {label}{unit_txt} | {} | {} | {} | {} |\n",
                    shown(b.1),
                    describe(&b.0),
                    shown(w.1),
                    describe(&w.0)
                ));
            }
            (Some(b), Some(_)) => same.push(format!(
                "{label} {}{}",
                shown(b.1),
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                }
            )),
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
        s.push_str(&format!(
            "The same for every instance it applies to: {}.\n\n",
            same.join("; ")
        ));
    }
    s
}

/// `k` of `n` as a percentage with one decimal that never rounds to the ends: 100.0 % and 0.0 %
/// only for all and none (2999 of 3000 printed "100.0 %" beside "1 left it (0.0 %)"), else at most
/// ">99.9 %" and at least "<0.1 %".
fn share_percent(k: usize, n: usize) -> String {
    if n == 0 {
        return "0 %".to_string();
    }
    let p = 100.0 * k as f64 / n as f64;
    if k == 0 {
        "0.0 %".to_string()
    } else if k == n {
        "100.0 %".to_string()
    } else if p >= 99.95 {
        ">99.9 %".to_string()
    } else if p < 0.05 {
        "<0.1 %".to_string()
    } else {
        format!("{p:.1} %")
    }
}

#[cfg(test)]
mod tests {
    /// Hostile re-pass: 2999 of 3000 inside printed "100.0 %" and the one that left "0.0 %".
    #[test]
    fn a_share_never_rounds_to_all_or_none() {
        assert_eq!(super::share_percent(2999, 3000), ">99.9 %");
        assert_eq!(super::share_percent(1, 3000), "<0.1 %");
        assert_eq!(super::share_percent(3000, 3000), "100.0 %");
        assert_eq!(super::share_percent(0, 3000), "0.0 %");
        assert_eq!(super::share_percent(1, 3), "33.3 %");
        assert_eq!(super::share_percent(0, 0), "0 %");
    }

    use super::{plain, render_summary};

    #[test]
    fn no_settling_row_when_nothing_settled() {
        let head = format!(
            "instance,law,plant.l,{}",
            crate::metrics::Metrics::HEADER.join(",")
        );
        // Two PID runs that leave and never settle: settling time = horizon (50 s) in both.
        let row = |id: u32, l: f64| {
            format!("{id},pid,{l},2.5,10,40,50,0,0.1,0.6,-0.1,0.1,0.01,5,0,0,0,,100,0,1,0,0\n")
        };
        let text = format!("{head}\n{}{}", row(0, 5.0), row(1, 6.0));
        let s = render_summary("t", &text, "test").unwrap();
        assert!(s.contains("**2 instances**: 0 inside the envelope throughout (0.0 %), 2 left it (100.0 %), 0 diverged (0.0 %); 0 of 2 settled"), "{s}");
        assert!(
            !s.contains("settling time"),
            "no run settled, so no settling time is ranked:\n{s}"
        );
        assert!(s.contains("| #0 (plant.l 5) |"), "{s}");
    }

    /// Issue 25 (actuator sizing): an axis beside random draws gets a table per value, and the
    /// values at which every instance stays inside; a drawn parameter (all values distinct) none.
    #[test]
    fn an_axis_beside_draws_is_tallied_per_value() {
        let head = format!(
            "instance,act.tau_max_nm,plant.l,{}",
            crate::metrics::Metrics::HEADER.join(",")
        );
        // max |e|/rho, first violation: inside when `fv` is empty.
        let row = |id: u32, t: f64, l: f64, m: f64, fv: &str| {
            format!("{id},{t},{l},{m},{fv},0,40,1,0.01,0.6,-0.1,0.1,0.01,5,0,0,0,,100,0,1,0,0\n")
        };
        let text = format!(
            "{head}\n{}{}{}{}{}{}",
            row(0, 5.0, 5.1, 1.2, "3"),
            row(1, 5.0, 5.2, 0.9, ""),
            row(2, 10.0, 5.3, 0.95, ""),
            row(3, 10.0, 5.4, 0.97, ""),
            row(4, 20.0, 5.5, 0.9, ""),
            row(5, 20.0, 5.6, 0.91, ""),
        );
        let s = render_summary("t", &text, "test").unwrap();
        assert!(s.contains("## By `act.tau_max_nm`"), "{s}");
        assert!(!s.contains("## By `plant.l`"), "{s}");
        assert!(s.contains("| 5 | 2 | 1 | 1.2 | #0 "), "{s}");
        assert!(s.contains("| 10 | 2 | 2 | 0.97 | #3 "), "{s}");
        assert!(
            s.contains("at `act.tau_max_nm` = 10, 20; the first such value in the table: **10**"),
            "{s}"
        );
    }

    /// The streamed summary picks the rows a whole-table sort would: the 10 worst leavers by
    /// max |e|/rho, ties in row order, and per metric the first smallest and the last largest
    /// magnitude (checked here against a sort of all rows, written independently).
    #[test]
    fn streamed_ranking_matches_a_full_sort() {
        let head = format!(
            "instance,law,plant.l,{}",
            crate::metrics::Metrics::HEADER.join(",")
        );
        // 25 rows that leave, with repeated max |e|/rho values (ties) and tip maxima of both signs.
        let m_of = |id: u32| 1.0 + ((id * 7) % 5) as f64 * 0.25;
        let tip_of = |id: u32| {
            if id.is_multiple_of(3) {
                -0.5
            } else {
                0.1 * ((id % 4) as f64)
            }
        };
        let row = |id: u32| {
            format!(
                "{id},pid,{},{},10,40,50,0,0.1,0.6,-0.1,{},0.01,5,0,0,0,,100,0,1,0,0\n",
                5.0 + id as f64 * 0.01,
                m_of(id),
                tip_of(id)
            )
        };
        let text = format!("{head}\n{}", (0..25).map(row).collect::<String>());
        let s = render_summary("t", &text, "test").unwrap();
        let mut order: Vec<u32> = (0..25).collect();
        order.sort_by(|a, b| m_of(*b).total_cmp(&m_of(*a))); // stable: ties stay in row order
        let listed: Vec<u32> = s
            .lines()
            .filter_map(|l| l.strip_prefix("| #"))
            .map(|l| l.split(' ').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(listed, order[..super::MAX_LEFT_LISTED].to_vec(), "{s}");
        // Tip max: |-0.5| is the largest magnitude (rows 0, 3, ..., 24: the last, 24, is shown);
        // 0 is the smallest (rows 4, 8, ...: the first, 4).
        let tip = s
            .lines()
            .find(|l| l.starts_with("| max tip deflection"))
            .expect(&s);
        assert!(
            tip.contains("| 0 | #4 (plant.l 5.04) | -0.5 | #24 (plant.l 5.24) |"),
            "{tip}"
        );
    }

    /// Issue 27: "|e| at the horizon" showed signed values (-0.3 beside a label of magnitudes).
    #[test]
    fn e_at_the_horizon_is_shown_as_a_magnitude() {
        let head = format!(
            "instance,law,plant.l,{}",
            crate::metrics::Metrics::HEADER.join(",")
        );
        // Columns as in `no_settling_row_when_nothing_settled`; the sixth metric is e_final_rad.
        let row = |id: u32, l: f64, e: f64| {
            format!("{id},pid,{l},2.5,10,40,50,0,{e},0.6,-0.1,0.1,0.01,5,0,0,0,,100,0,1,0,0\n")
        };
        let text = format!("{head}\n{}{}", row(0, 5.0, -0.3), row(1, 6.0, 0.05));
        let s = render_summary("t", &text, "test").unwrap();
        let line = s
            .lines()
            .find(|l| l.starts_with("| \\|e\\| at the horizon"))
            .expect(&s);
        assert!(
            line.contains("| 0.05 | #1 (plant.l 6) | 0.3 | #0 (plant.l 5) |"),
            "{line}"
        );
        // The signed metrics keep their sign: the min tip deflection is -0.1 in both rows.
        assert!(s.contains("min tip deflection -0.1 m"), "{s}");
    }

    /// Issue 27, item 7: an axis x random sweep (5 plant draws x a delay axis) listed its worst
    /// instance without its 0.15 s delay: only the first 5 varying parameters were shown.
    #[test]
    fn an_instance_is_listed_with_every_varying_parameter() {
        let keys = [
            "plant.l",
            "plant.r",
            "plant.ei",
            "plant.rho_m",
            "plant.ih",
            "und.torque_delay_s",
        ];
        let head = format!(
            "instance,law,{},{}",
            keys.join(","),
            crate::metrics::Metrics::HEADER.join(",")
        );
        // Columns as in `no_settling_row_when_nothing_settled`: both rows leave the envelope.
        let row = |id: u32, d: f64| {
            let k = id as f64;
            format!(
                "{id},pid,{},{},{},{},{},{d},2.5,10,40,50,0,0.1,0.6,-0.1,0.1,0.01,5,0,0,0,,100,0,1,0,0\n",
                5.0 + k,
                0.5 + k,
                120.0 + k,
                20.0 + k,
                400.0 + k
            )
        };
        let text = format!("{head}\n{}{}", row(0, 0.0), row(1, 0.15));
        let s = render_summary("t", &text, "test").unwrap();
        assert!(
            s.contains("#1 (plant.l 6, plant.r 1.5, plant.ei 121, plant.rho_m 21, plant.ih 401, und.torque_delay_s 0.15)"),
            "{s}"
        );
    }

    /// The ranked rows come from the metric registry in this order (pinned: the summary's table).
    #[test]
    fn ranked_rows_from_the_registry() {
        let keys: Vec<&str> = super::ranked_metrics().iter().map(|r| r.0).collect();
        let pinned = [
            "max_e_over_rho",
            "violation_time_s",
            "settling_time_s",
            "e_final_rad",
            "theta_max_rad",
            "tip_min_m",
            "tip_max_m",
            "tip_residual_m",
            "tau_max_nm",
            "f_max_n",
            "clamped_steps",
            "effort_tau_n2m2s",
        ];
        assert_eq!(keys, pinned);
        assert!(
            keys.iter()
                .all(|k| crate::metrics::Metrics::HEADER.contains(k)),
            "every ranked metric is a column"
        );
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
