//! `flexsweep report DIR`: one self-contained `DIR/report.html` for a results folder of `run`,
//! `search`, `falsify`, `margin` or `paper`.
//!
//! The page holds, in this order: the verdict (taken from the folder's own Markdown), the whole
//! Markdown summary rendered ([`markdown`]), the folder's figures as inline SVG (those the
//! Markdown shows in its place, the others in a section of their own), a sortable table of the
//! instances that left the envelope and of the worst ones ([`instances`]) with the command that
//! reproduces each where there is one, and the run record (the folder's record files and the
//! context columns of its metrics). Nothing is fetched: no network, no script beyond the few
//! inline lines that sort the table (a click on a heading, or `#sort=COLUMN` / `#sort=COLUMN-desc`
//! in the address on load).

pub mod instances;
pub mod markdown;

use crate::error::{Error, Result};
use markdown::escape;
use std::path::{Path, PathBuf};

/// The kind of results folder, recognised by its summary file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `flexsweep run`: summary.md, metrics.csv, plots/.
    Run,
    /// `flexsweep search`: search.md, candidates.csv, figures/.
    Search,
    /// `flexsweep falsify`: falsify.md, evaluations.csv, figures/, witness/.
    Falsify,
    /// `flexsweep margin`: margin.md.
    Margin,
    /// `flexsweep paper`: report.md, claims.csv, metrics.csv, figures/.
    Paper,
}

impl Kind {
    /// The summary file of each kind, in the order they are looked for.
    const FILES: [(&'static str, Kind); 5] = [
        ("summary.md", Kind::Run),
        ("search.md", Kind::Search),
        ("falsify.md", Kind::Falsify),
        ("margin.md", Kind::Margin),
        ("report.md", Kind::Paper),
    ];

    /// The kind of `dir` and its summary file, or an error naming the folder.
    pub fn of(dir: &Path) -> Result<(Kind, PathBuf)> {
        if !dir.is_dir() {
            return Err(Error::Content {
                path: dir.into(),
                line: None,
                message: "not a folder (expected a results folder of flexsweep run, search, falsify, margin or paper)".into(),
            });
        }
        Self::FILES
            .iter()
            .map(|&(f, k)| (k, dir.join(f)))
            .find(|(_, p)| p.is_file())
            .ok_or_else(|| Error::Content {
                path: dir.into(),
                line: None,
                message: "not a results folder of flexsweep: it holds none of summary.md (run), search.md, falsify.md, margin.md, report.md (paper)".into(),
            })
    }

    /// The command that writes this kind of folder.
    pub fn command(self) -> &'static str {
        match self {
            Kind::Run => "run",
            Kind::Search => "search",
            Kind::Falsify => "falsify",
            Kind::Margin => "margin",
            Kind::Paper => "paper",
        }
    }
}

/// The report's file name inside the results folder.
pub const REPORT_FILE: &str = "report.html";

/// Files that record how a folder's results were computed, shown under "Run record".
const RECORD_FILES: [&str; 8] = [
    "run.toml",
    "version.txt",
    "sweep.toml",
    "search.toml",
    "falsify.toml",
    "margin.toml",
    "worst.toml",
    "best.toml",
];

/// Context columns of a metrics.csv (how its rows were computed: the tier, the backend and
/// precision, the discretisation, the step), listed in the run record (their distinct values).
pub const CONTEXT_COLUMNS: [&str; 8] = [
    "tier",
    "backend",
    "precision",
    "scheme",
    "modes",
    "elements",
    "dt_s",
    "steps",
];

/// What [`write_report`] wrote.
pub struct Report {
    /// The folder's kind.
    pub kind: Kind,
    /// The page (`DIR/report.html`).
    pub path: PathBuf,
    /// Figures embedded.
    pub figures: usize,
    /// Rows of the instance table (0 when the folder has none).
    pub instances: usize,
}

/// Writes `dir/report.html`. `dir_label` is how the folder is named in the reproducing commands
/// (as the user gave it, so that they can be pasted where the report was asked for).
pub fn write_report(dir: &Path, dir_label: &str) -> Result<Report> {
    let (kind, summary) = Kind::of(dir)?;
    let md = std::fs::read_to_string(&summary).map_err(|e| Error::Io {
        action: "read",
        path: summary.clone(),
        source: e,
    })?;
    let svgs = find_svgs(dir)?;
    let mut used = vec![false; svgs.len()];

    // Markdown images become the figure's SVG where the folder has one beside the PNG.
    let mut image = |alt: &str, path: &str| {
        let svg = Path::new(path).with_extension("svg");
        match svgs.iter().position(|(rel, _)| *rel == svg) {
            Some(k) => {
                used[k] = true;
                figure(&svgs[k].0, &svgs[k].1, alt)
            }
            None => format!("<em>[figure {}: {}]</em>", escape(alt), escape(path)),
        }
    };
    let verdict = markdown::to_html(&verdict_md(kind, &md), &mut |alt, _| escape(alt));
    let body = markdown::to_html(&md, &mut image);
    let title = md
        .lines()
        .find_map(|l| l.strip_prefix("# "))
        .unwrap_or("flexsweep results")
        .replace('`', "");

    let mut page = page_head(&title, &verdict);
    let table = instance_table(kind, dir, dir_label)?;
    page.push_str(&format!(
        "<section id=\"summary\">\n<p class=\"kind\">flexsweep {} folder <code>{}</code></p>\n{body}</section>\n",
        kind.command(),
        escape(dir_label)
    ));
    if let Some(t) = &table {
        page.push_str(&instances_section(t));
    }
    page.push_str(&other_figures(&svgs, &used));
    page.push_str(&run_record(dir)?);
    page.push_str(&format!(
        "<footer>Written by flexsweep {} (<code>flexsweep report</code>) from the files of this folder; self-contained, no network.</footer>\n<script>{SCRIPT}</script>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION")
    ));
    let path = dir.join(REPORT_FILE);
    crate::output::write_atomic(&path, page.as_bytes()).map_err(|e| Error::Io {
        action: "write",
        path: path.clone(),
        source: e,
    })?;
    Ok(Report {
        kind,
        path,
        figures: svgs.len(),
        instances: table.as_ref().map_or(0, |t| t.rows.len()),
    })
}

/// The page up to its verdict: the head (title, style sheet) and the verdict's section.
fn page_head(title: &str, verdict: &str) -> String {
    let mut page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(title)
    );
    page.push_str(&format!(
        "<section id=\"verdict\" class=\"verdict\">\n<h2>Verdict</h2>\n{verdict}</section>\n"
    ));
    page
}

/// The instance table of a folder of `kind` (none for a margin folder).
fn instance_table(
    kind: Kind,
    dir: &Path,
    dir_label: &str,
) -> Result<Option<instances::InstanceTable>> {
    match kind {
        Kind::Run => instances_of(dir, "metrics.csv", instances::Source::Run(dir_label)),
        Kind::Paper => instances_of(dir, "metrics.csv", instances::Source::Paper),
        Kind::Falsify => instances_of(dir, "evaluations.csv", falsify_source(dir, dir_label)),
        Kind::Search => instances_of(
            dir,
            "candidates.csv",
            instances::Source::Plain(format!(
                "worst case over the uncertainty set per candidate; the chosen gains are in `{dir_label}/best.toml`"
            )),
        ),
        Kind::Margin => Ok(None),
    }
}

/// The section of the instance table: its note, then the sortable table (the reproducing
/// commands as code).
fn instances_section(t: &instances::InstanceTable) -> String {
    let mut page = String::from(
        "<section id=\"instances\">\n<h2>Instances that left the envelope, and the worst ones</h2>\n",
    );
    page.push_str(&format!(
        "<p>{}</p>\n",
        markdown::inline(&t.note, &mut |a, _| escape(a))
    ));
    page.push_str("<table class=\"sortable\" id=\"instance-table\">\n<thead><tr>");
    for h in &t.header {
        page.push_str(&format!("<th>{}</th>", escape(h)));
    }
    page.push_str("</tr></thead>\n<tbody>\n");
    for r in &t.rows {
        page.push_str("<tr>");
        for (k, c) in r.iter().enumerate() {
            if t.header[k] == "reproduce" {
                page.push_str(&format!("<td><code>{}</code></td>", escape(c)));
            } else {
                page.push_str(&format!("<td>{}</td>", escape(c)));
            }
        }
        page.push_str("</tr>\n");
    }
    page.push_str("</tbody></table>\n</section>\n");
    page
}

/// The section of the figures the Markdown did not show (`used[k]` false for `svgs[k]`); empty
/// when it showed them all.
fn other_figures(svgs: &[(PathBuf, String)], used: &[bool]) -> String {
    let rest: Vec<usize> = (0..svgs.len()).filter(|&k| !used[k]).collect();
    if rest.is_empty() {
        return String::new();
    }
    let mut page = String::from("<section id=\"figures\">\n<h2>Figures</h2>\n");
    for k in rest {
        page.push_str(&figure(&svgs[k].0, &svgs[k].1, ""));
    }
    page.push_str("</section>\n");
    page
}

/// The instance table of `dir/file`, `None` when the folder has no such file.
fn instances_of(
    dir: &Path,
    file: &str,
    source: instances::Source,
) -> Result<Option<instances::InstanceTable>> {
    let p = dir.join(file);
    if !p.is_file() {
        return Ok(None);
    }
    instances::table(&p, source)
}

/// How a falsification folder's rows re-run: by `simulate` flags from its `worst.toml` (the fixed
/// values and the step and modes of the run), or, where that file has a key no flag sets (or is
/// missing), by the witness file alone.
fn falsify_source(dir: &Path, dir_label: &str) -> instances::Source<'static> {
    let plain = || {
        instances::Source::Plain(format!(
            "the witness re-runs with `flexsweep run {dir_label}/worst.toml --out DIR`"
        ))
    };
    let Some(doc) = std::fs::read_to_string(dir.join("worst.toml"))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
    else {
        return plain();
    };
    let entries = |section: &str| -> Vec<(String, String)> {
        doc.get(section)
            .and_then(|v| v.as_table())
            .map(|t| t.iter().map(|(k, v)| (k.clone(), v.to_string())).collect())
            .unwrap_or_default()
    };
    let base = entries("base");
    let numerics: Option<Vec<String>> = entries("numerics")
        .iter()
        .map(|(k, v)| instances::numerics_flag(k, v))
        .collect();
    match numerics {
        Some(numerics)
            if base
                .iter()
                .all(|(k, v)| instances::simulate_flag(k, v).is_some()) =>
        {
            instances::Source::Falsify { base, numerics }
        }
        _ => plain(),
    }
}

/// The verdict of a summary: the paragraphs and tables that decide, by kind (the first bold
/// paragraph when the kind's own marks are missing).
fn verdict_md(kind: Kind, md: &str) -> String {
    let blocks: Vec<&str> = md.split("\n\n").map(str::trim).collect();
    let starting = |marks: &[&str]| -> Vec<&str> {
        blocks
            .iter()
            .copied()
            .filter(|b| marks.iter().any(|m| b.starts_with(m)))
            .collect()
    };
    let picked: Vec<&str> = match kind {
        Kind::Run => starting(&["**"]).into_iter().take(1).collect(),
        Kind::Search => {
            // The paragraphs under "## Result", up to the next heading.
            let at = blocks.iter().position(|b| b.starts_with("## Result"));
            at.map(|a| {
                blocks[a + 1..]
                    .iter()
                    .copied()
                    .take_while(|b| !b.starts_with('#'))
                    .take(3)
                    .collect()
            })
            .unwrap_or_default()
        }
        Kind::Falsify => starting(&["**Worst case found**", "**On the truth tier**"]),
        Kind::Paper => {
            let at = blocks.iter().position(|b| b.starts_with("## Verdicts"));
            at.and_then(|a| blocks.get(a + 1).copied())
                .into_iter()
                .collect()
        }
        Kind::Margin => starting(&["**"]).into_iter().take(2).collect(),
    };
    let picked = if picked.is_empty() {
        starting(&["**"]).into_iter().take(1).collect()
    } else {
        picked
    };
    picked.join("\n\n")
}

/// The `.svg` files under `dir` (three folders deep at most), by path: (path relative to `dir`,
/// text).
fn find_svgs(dir: &Path) -> Result<Vec<(PathBuf, String)>> {
    fn walk(root: &Path, at: &Path, depth: usize, out: &mut Vec<(PathBuf, String)>) -> Result<()> {
        let entries = std::fs::read_dir(at).map_err(|e| Error::Io {
            action: "read",
            path: at.into(),
            source: e,
        })?;
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            if p.is_dir() && depth < 3 {
                walk(root, &p, depth + 1, out)?;
            } else if p.extension().is_some_and(|e| e == "svg") && p.is_file() {
                let text = std::fs::read_to_string(&p).map_err(|e| Error::Io {
                    action: "read",
                    path: p.clone(),
                    source: e,
                })?;
                let rel = p.strip_prefix(root).unwrap_or(&p).to_path_buf();
                out.push((rel, text));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, 0, &mut out)?;
    Ok(out)
}

/// One figure: the SVG text inline (its XML prolog and doctype dropped), captioned with its path.
fn figure(rel: &Path, svg: &str, alt: &str) -> String {
    let start = svg.find("<svg").unwrap_or(0);
    let name = rel.to_string_lossy();
    let caption = if alt.is_empty() {
        format!("<code>{}</code>", escape(&name))
    } else {
        format!("{} (<code>{}</code>)", escape(alt), escape(&name))
    };
    format!(
        "<figure data-file=\"{}\">\n{}\n<figcaption>{caption}</figcaption>\n</figure>\n",
        escape(&name),
        svg[start..].trim_end()
    )
}

/// The run record: the context columns of metrics.csv (their distinct values) and the folder's
/// record files as they are.
fn run_record(dir: &Path) -> Result<String> {
    let mut s = String::from("<section id=\"record\">\n<h2>Run record</h2>\n");
    let metrics = dir.join("metrics.csv");
    if metrics.is_file() {
        let (mut reader, header) = instances::open_csv(&metrics)?;
        let cols: Vec<(usize, &str)> = CONTEXT_COLUMNS
            .iter()
            .filter_map(|&c| header.iter().position(|h| h == c).map(|i| (i, c)))
            .collect();
        if !cols.is_empty() {
            let mut values: Vec<Vec<String>> = vec![Vec::new(); cols.len()];
            for r in instances::read_records(&mut reader, &metrics)? {
                for (k, &(i, _)) in cols.iter().enumerate() {
                    let v = r.get(i).map_or("", String::as_str).to_string();
                    if !v.is_empty() && !values[k].contains(&v) {
                        values[k].push(v);
                    }
                }
            }
            s.push_str("<table class=\"md\"><thead><tr><th>metrics.csv column</th><th>values</th></tr></thead><tbody>\n");
            for (k, &(_, name)) in cols.iter().enumerate() {
                s.push_str(&format!(
                    "<tr><td><code>{name}</code></td><td>{}</td></tr>\n",
                    escape(&values[k].join(", "))
                ));
            }
            s.push_str("</tbody></table>\n");
        }
    }
    for f in RECORD_FILES {
        let p = dir.join(f);
        if let Ok(text) = std::fs::read_to_string(&p) {
            s.push_str(&format!(
                "<details open><summary><code>{f}</code></summary>\n<pre>{}</pre>\n</details>\n",
                escape(&text)
            ));
        }
    }
    s.push_str("</section>\n");
    Ok(s)
}

/// The page's style sheet.
const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
.verdict{border:2px solid #2a6;background:#f3fbf6;padding:.2em 1em;margin-bottom:1.5em}\
table{border-collapse:collapse;margin:1em 0;font-size:90%}th,td{border:1px solid #ccc;padding:.2em .5em}\
th{background:#eee}table.sortable th{cursor:pointer}figure{margin:1em 0}figure svg{max-width:100%;height:auto}\
figcaption{font-size:85%;color:#555}pre{background:#f6f6f6;padding:.5em;overflow-x:auto}\
footer{margin-top:2em;font-size:80%;color:#666}.kind{color:#666}td code{white-space:nowrap}#instances{overflow-x:auto}";

/// The table sort: a click on a heading sorts by that column (again: descending); `#sort=COLUMN`
/// or `#sort=COLUMN-desc` in the address sorts on load. Numbers compare as numbers. The sorted
/// table's `data-sorted` says by what.
const SCRIPT: &str = r#"
function sortBy(t,k,desc){const b=t.tBodies[0],rows=[...b.rows],v=r=>r.cells[k].textContent,num=s=>s!==''&&!isNaN(s);
rows.sort((x,y)=>{const a=v(x),c=v(y),d=num(a)&&num(c)?a-c:a.localeCompare(c);return desc?-d:d;});
rows.forEach(r=>b.appendChild(r));t.dataset.sorted=t.tHead.rows[0].cells[k].textContent+(desc?'-desc':'');}
document.querySelectorAll('table.sortable').forEach(t=>{const hs=[...t.tHead.rows[0].cells];
hs.forEach((h,k)=>h.onclick=()=>sortBy(t,k,t.dataset.sorted===h.textContent));
const m=decodeURIComponent(location.hash).match(/^#sort=(.+?)(-desc)?$/);
if(m){const k=hs.findIndex(h=>h.textContent===m[1]);if(k>=0)sortBy(t,k,!!m[2]);}});
"#;
