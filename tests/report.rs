//! `flexsweep report DIR` (and `run --report`), checked in a real browser: headless Chromium
//! loads each page (run, search, falsify, margin and paper folders, generated small here), the dumped DOM
//! holds every figure of the folder as an inline `<svg>`, the instance table sorts (`#sort=COLUMN`
//! in the address sorts it on load), and a screenshot is kept at `target/report-screenshot.png`
//! for review.
//!
//! Without Chromium (`chromium`, `chromium-browser` or `google-chrome` on PATH; `scripts/test.sh`
//! installs Debian's `chromium`) the browser tests FAIL, loudly. Built with
//! `FLEXSWEEP_SKIP_BROWSER_TESTS=1` in the environment (`build.rs` then sets
//! `cfg(skip_browser_tests)`) they are ignored instead, and `cargo test` lists them as ignored; CI
//! never sets it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
}

/// Runs flexsweep, failing the test with its output when it fails.
fn ok(args: &[&str]) -> Output {
    let o = bin().args(args).output().expect("run flexsweep");
    assert!(
        o.status.success(),
        "flexsweep {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The browser: the first of chromium, chromium-browser, google-chrome that runs. Panics
/// without one: a browser test without a browser fails.
fn browser() -> &'static str {
    for b in ["chromium", "chromium-browser", "google-chrome"] {
        if Command::new(b)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return b;
        }
    }
    panic!(
        "the report tests need headless Chromium: install it (apt-get install chromium; scripts/test.sh does) or build the tests with FLEXSWEEP_SKIP_BROWSER_TESTS=1 to ignore them explicitly"
    );
}

/// Headless Chromium on `page` (a file) with `args` (`--dump-dom`, `--screenshot=...`) and the
/// address fragment `fragment` (e.g. `#sort=instance`): its stdout.
fn chromium(page: &Path, fragment: &str, args: &[&str]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let url = format!(
        "file://{}{fragment}",
        page.canonicalize().unwrap().display()
    );
    let o = Command::new(browser())
        .args(["--headless", "--disable-gpu", "--no-sandbox"])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .arg(&url)
        .output()
        .expect("run chromium");
    assert!(
        o.status.success(),
        "chromium on {url} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The SVG files under `dir` (as the report looks for them: three folders deep at most).
fn svg_files(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() && depth < 3 {
            svg_files(&p, depth + 1, out);
        } else if p.extension().is_some_and(|x| x == "svg") {
            out.push(p);
        }
    }
}

/// Checks what every report holds, in the browser's DOM: every SVG of the folder rendered as an
/// inline `<svg>` inside a `<figure>` naming its file, the verdict first, nothing fetched.
/// Returns the dumped DOM (sorted by `fragment`).
fn check_page(dir: &Path, fragment: &str) -> String {
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).expect("report.html written");
    let mut svgs = Vec::new();
    svg_files(dir, 0, &mut svgs);
    assert!(
        !svgs.is_empty(),
        "{} has no figures to check",
        dir.display()
    );
    let dom = chromium(&page, fragment, &["--dump-dom"]);
    assert!(
        dom.contains("id=\"verdict\""),
        "no verdict in the DOM:\n{dom}"
    );
    let verdict_at = dom.find("id=\"verdict\"").unwrap();
    assert!(
        verdict_at < dom.find("id=\"summary\"").unwrap(),
        "the verdict comes first"
    );
    let verdict = &dom[verdict_at..dom.find("</section>").unwrap()];
    assert!(
        verdict.contains("<p>") || verdict.contains("<table"),
        "empty verdict: {verdict}"
    );
    // Every figure: its own <figure> with the file named and an <svg> element inside.
    for svg in &svgs {
        let rel = svg
            .strip_prefix(dir)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let at = dom
            .find(&format!("data-file=\"{rel}\""))
            .unwrap_or_else(|| panic!("figure {rel} is not in the DOM"));
        let fig = &dom[at..at + dom[at..].find("</figure>").unwrap()];
        assert!(
            fig.contains("<svg"),
            "figure {rel} holds no <svg> in the DOM"
        );
    }
    assert_eq!(
        dom.matches("<figure").count(),
        svgs.len(),
        "one figure per SVG file"
    );
    // Self-contained: no external resource, one inline script.
    for bad in [
        "src=\"http",
        "href=\"http",
        "<link",
        "@import",
        "<script src",
    ] {
        assert!(!html.contains(bad), "report.html loads something: `{bad}`");
    }
    assert_eq!(html.matches("<script").count(), 1, "one inline script");
    dom
}

/// The cells of column `name` of the instance table in a dumped DOM, top to bottom.
fn column(dom: &str, name: &str) -> Vec<String> {
    let at = dom
        .find("id=\"instance-table\"")
        .expect("instance table in the DOM");
    let table = &dom[at..at + dom[at..].find("</table>").unwrap()];
    let head = &table[..table.find("</thead>").unwrap()];
    let names: Vec<&str> = head
        .split("<th>")
        .skip(1)
        .map(|h| &h[..h.find("</th>").unwrap()])
        .collect();
    let k = names
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name} in {names:?}"));
    let body = &table[table.find("<tbody>").unwrap()..];
    body.split("<tr>")
        .skip(1)
        .map(|row| {
            let cell = row.split("<td>").nth(k + 1).expect("cell");
            let cell = &cell[..cell.find("</td>").unwrap()];
            cell.replace("<code>", "").replace("</code>", "")
        })
        .collect()
}

/// The `data-sorted` attribute of the instance table (what the script sorted by).
fn sorted_by(dom: &str) -> Option<String> {
    let at = dom.find("id=\"instance-table\"")?;
    let tag = &dom[dom[..at].rfind('<').unwrap()..at + dom[at..].find('>').unwrap()];
    let s = tag.find("data-sorted=\"")? + "data-sorted=\"".len();
    Some(tag[s..s + tag[s..].find('"').unwrap()].to_string())
}

/// A tiny sweep (6 instances, 10 s, PID under torque delays) where some instances leave.
const SWEEP: &str = "[sweep]\nname = \"tiny\"\n[base]\ncase = 1\nlaw = \"pid\"\n[numerics]\nhorizon_s = 10.0\n[axes]\n\"und.torque_delay_s\" = [0.0, 0.5, 1.5]\n\"plant.l\" = [4.0, 6.0]\n";

#[test]
#[cfg_attr(skip_browser_tests, ignore)]
fn run_report_renders_sorts_and_reproduces() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("tiny.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let out = tmp.path().join("run");
    let o = ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
        "--plot",
        "--report",
    ]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("report of the run folder"),
        "run --report says where the report is"
    );

    // Unsorted: the order the report wrote, worst first (those that left before the others).
    let dom = check_page(&out, "");
    assert_eq!(sorted_by(&dom), None);
    let status = column(&dom, "status");
    assert_eq!(status.len(), 6, "every instance of a small sweep is listed");
    assert_eq!(
        &status[..2],
        ["left", "left"],
        "those that left come first: {status:?}"
    );
    let ids = column(&dom, "instance");
    assert_ne!(
        ids,
        ["0", "1", "2", "3", "4", "5"],
        "written worst first, not by id"
    );
    // Every varying parameter has its column, the axis values included.
    assert!(column(&dom, "und.torque_delay_s").contains(&"1.5".to_string()));
    assert!(column(&dom, "plant.l").contains(&"6".to_string()));

    // #sort=instance sorts by id, numerically, in the browser.
    let dom = check_page(&out, "#sort=instance");
    assert_eq!(sorted_by(&dom).as_deref(), Some("instance"));
    assert_eq!(column(&dom, "instance"), ["0", "1", "2", "3", "4", "5"]);
    // Descending by max |e|/rho.
    let dom = check_page(&out, "#sort=max_e_over_rho-desc");
    let m: Vec<f64> = column(&dom, "max_e_over_rho")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(m.windows(2).all(|w| w[0] >= w[1]), "not descending: {m:?}");

    // The reproducing command of the worst instance runs and reproduces its row.
    let cmd = &column(&dom, "reproduce")[0];
    let args: Vec<&str> = cmd.split_whitespace().collect();
    assert_eq!(args[..3], ["flexsweep", "simulate", "--from"], "{cmd}");
    let at = args
        .iter()
        .position(|a| *a == "--out")
        .expect("--out in the command");
    let again = tmp.path().join("again");
    let o = ok(&[&args[1..=at], &[again.to_str().unwrap()]].concat());
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        said.contains("reproduces the sweep's row exactly"),
        "{cmd}: {said}"
    );

    // A screenshot for review.
    let shot = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/report-screenshot.png");
    let _ = std::fs::remove_file(&shot);
    chromium(
        &out.join("report.html"),
        "",
        &[
            &format!("--screenshot={}", shot.display()),
            "--window-size=1200,2400",
        ],
    );
    let size = std::fs::metadata(&shot).map(|m| m.len()).unwrap_or(0);
    assert!(
        size > 10_000,
        "screenshot {} missing or blank ({size} bytes)",
        shot.display()
    );
}

#[test]
#[cfg_attr(skip_browser_tests, ignore)]
fn search_falsify_and_paper_reports_render() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let path = |n: &str| t.join(n).to_str().unwrap().to_string();

    std::fs::write(t.join("search.toml"), "[search]\nname = \"small\"\nseed = 3\ngenerations = 2\npopulation = 8\nmap = [\"law.k1\", \"law.k3\"]\nmap_cells = 3\n[gains]\n\"law.k1\" = [1.0, 40.0]\n\"law.k3\" = [5.0, 600.0]\n[base]\ncase = 1\nlaw = \"ppc\"\n[uncertainty]\nsamples = 3\nverify_samples = 2\n\"plant.l\" = { uniform = [4.5, 5.5] }\n[numerics]\nhorizon_s = 5.0\n").unwrap();
    ok(&[
        "search",
        &path("search.toml"),
        "--out",
        &path("search"),
        "--backend",
        "cpu",
    ]);
    std::fs::write(t.join("falsify.toml"), "[falsify]\nbudget = 40\npopulation = 8\nmc_factor = 1\n[base]\ncase = 1\nlaw = \"pid\"\n[box]\n\"plant.l\" = [4.0, 6.0]\n\"und.torque_delay_s\" = [0.0, 0.3]\n[numerics]\nhorizon_s = 10.0\n").unwrap();
    ok(&[
        "falsify",
        &path("falsify.toml"),
        "--out",
        &path("falsify"),
        "--backend",
        "cpu",
    ]);
    ok(&["paper", "--out", &path("paper"), "--backend", "cpu"]);
    std::fs::write(t.join("margin.toml"), "[falsify]\nbudget = 16\npopulation = 8\n[margin]\ns_max = 2.0\ntolerance = 0.2\nper_parameter = \"none\"\nmonte_carlo = false\n[base]\ncase = 1\nlaw = \"pid\"\n[box]\n\"plant.l\" = { rel = 0.1 }\n\"und.torque_delay_s\" = [0.0, 0.1]\n[numerics]\nhorizon_s = 10.0\n").unwrap();
    ok(&[
        "margin",
        &path("margin.toml"),
        "--out",
        &path("margin"),
        "--backend",
        "cpu",
    ]);

    for (name, verdict, column_name) in [
        ("search", "robustly feasible", Some("law.k1")),
        ("falsify", "Worst case found", Some("plant.l")),
        ("paper", "PASS", Some("law")),
        ("margin", "No violation", None),
    ] {
        let dir = t.join(name);
        let o = ok(&["report", dir.to_str().unwrap()]);
        assert!(
            String::from_utf8_lossy(&o.stdout).contains(&format!("report of the {name} folder")),
            "{name}"
        );
        let dom = check_page(&dir, "");
        let v = &dom[dom.find("id=\"verdict\"").unwrap()..dom.find("id=\"summary\"").unwrap()];
        assert!(
            v.contains(verdict),
            "{name}: verdict without `{verdict}`: {v}"
        );
        assert!(dom.contains("id=\"record\""), "{name}: run record");
        let Some(column_name) = column_name else {
            continue;
        };
        assert!(
            !column(&dom, column_name).is_empty(),
            "{name}: instance table"
        );
        // Sorting works on every kind's table.
        let dom = check_page(&dir, &format!("#sort={column_name}"));
        assert_eq!(sorted_by(&dom).as_deref(), Some(column_name), "{name}");
    }
    // The paper's rows carry the command that re-runs each of them.
    let dom = check_page(&t.join("paper"), "");
    assert!(
        column(&dom, "reproduce")
            .iter()
            .any(|c| c
                .starts_with("flexsweep simulate --case 1 --law pid --und --tier kernel --out "))
    );
}

/// The page itself, without a browser: the run record and a refused folder.
#[test]
fn report_records_the_run_and_refuses_other_folders() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("tiny.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let out = tmp.path().join("run");
    ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    ok(&["report", out.to_str().unwrap()]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let record = &html[html.find("id=\"record\"").expect("run record")..];
    for k in [
        "backend = &quot;cpu&quot;",
        "scheme = &quot;modal&quot;",
        "dt_s = ",
        "program = &quot;flexsweep",
    ] {
        assert!(record.contains(k), "run record without {k}");
    }
    // No figures drawn: no figures section, and the page still reads.
    assert!(!html.contains("<figure"));

    // A folder that is not a results folder is refused by name, and nothing is written.
    let other = tmp.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("notes.md"), "# notes\n").unwrap();
    let o = bin()
        .args(["report", other.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(other.to_str().unwrap()) && err.contains("not a results folder"),
        "{err}"
    );
    assert!(!other.join("report.html").exists());
    let o = bin()
        .args(["report", tmp.path().join("missing").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
}

/// The falsification's rows carry the `simulate` command that re-runs each of them (issue 27,
/// item 15: "each with its parameters and the command that reproduces it"): the worst row's
/// command, run, gives the row's max |e|/rho digit for digit (same kernel, step and modes).
#[test]
fn falsify_report_rows_rerun_by_their_command() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let path = |n: &str| t.join(n).to_str().unwrap().to_string();
    std::fs::write(t.join("falsify.toml"), "[falsify]\nbudget = 24\npopulation = 8\nmc_factor = 1\n[base]\ncase = 1\nlaw = \"ppc\"\n\"und.noise_sine_freq\" = 0.1\n[box]\n\"plant.l\" = [4.0, 6.0]\n\"und.torque_delay_s\" = [0.0, 0.3]\n\"und.noise_sine_amp\" = [0.0, 0.002]\n[numerics]\nhorizon_s = 20.0\n").unwrap();
    ok(&[
        "falsify",
        &path("falsify.toml"),
        "--out",
        &path("f"),
        "--backend",
        "cpu",
    ]);
    ok(&["report", &path("f")]);
    let html = std::fs::read_to_string(t.join("f").join("report.html")).unwrap();
    let commands = column(&html, "reproduce");
    let values = column(&html, "max_e_over_rho");
    assert!(!commands.is_empty());
    // The first row is the worst; its command names every box key and the fixed ones.
    let cmd = &commands[0];
    for flag in [
        "--case 1",
        "--law ppc",
        "--noise-sine-freq 0.1",
        "--l ",
        "--torque-delay-s ",
        "--noise-sine-amp ",
        "--horizon 20",
        "--dt ",
        "--modes ",
        "--tier kernel",
    ] {
        assert!(cmd.contains(flag), "{flag} not in {cmd}");
    }
    let args: Vec<&str> = cmd.split_whitespace().collect();
    assert_eq!(&args[..2], ["flexsweep", "simulate"], "{cmd}");
    let at = args.iter().position(|a| *a == "--out").unwrap();
    let rerun = t.join(args[at + 1]);
    let mut rest: Vec<String> = args[1..at].iter().map(|s| s.to_string()).collect();
    rest.extend(["--backend", "cpu", "--out"].map(String::from));
    rest.push(rerun.to_str().unwrap().into());
    ok(&rest.iter().map(String::as_str).collect::<Vec<_>>()[..]);
    let mut r = csv::Reader::from_path(rerun.join("metrics.csv")).unwrap();
    let k = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "max_e_over_rho")
        .unwrap();
    let got: f64 = r.records().next().unwrap().unwrap()[k].parse().unwrap();
    let row = flexsweep::sweep::summary::plain(got);
    assert_eq!(row, values[0], "re-run {got} vs the row's {}", values[0]);
}

/// A re-run into its own folder removes the earlier run's report.html, which described the
/// results being replaced (it came back stale after `run --overwrite`).
#[test]
fn rerun_removes_the_stale_report() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("tiny.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let out = tmp.path().join("run");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "run",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ];
        a.extend_from_slice(extra);
        ok(&a);
    };
    run(&["--report"]);
    assert!(out.join("report.html").is_file());
    run(&["--overwrite"]);
    assert!(
        !out.join("report.html").exists(),
        "the earlier run's report outlived its results"
    );
}
