//! `flexsweep search` on a small set (CPU backend, short horizon): outputs, their consistency
//! (feasibility, best, Pareto front), best.toml usable as a sweep, verification, determinism, and
//! located errors.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
}

const SMALL: &str = r#"
[search]
name = "small"
seed = 3
generations = 2
population = 8
map = ["law.k1", "law.k3"]
map_cells = 3

[gains]
"law.k1" = [1.0, 40.0]
"law.k3" = [5.0, 600.0]

[base]
case = 1
law = "ppc"
"und.torque_delay_s" = 0.1

[uncertainty]
samples = 3
corners = true
verify_samples = 4
"plant.l" = { uniform = [4.5, 5.5] }

[constraints]
tau_max_nm = 40.0

[objective]
settling_time_s = 1.0

[numerics]
horizon_s = 30.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn rows(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    (
        h,
        r.records()
            .map(|x| x.unwrap().iter().map(String::from).collect())
            .collect(),
    )
}

#[test]
fn example_spec_loads() {
    let s = flexsweep::search::load_search(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/search_case1_robust.toml"),
    )
    .unwrap();
    assert_eq!(s.gains.len(), 4);
    assert_eq!(
        s.samples.len(),
        16 + 32,
        "16 Monte Carlo draws + 2^5 corners (plant, delay and noise ranges)"
    );
    assert_eq!(
        s.verify_samples,
        flexsweep::search::DEFAULT_VERIFY_SAMPLES,
        "the default fresh sample"
    );
}

#[test]
fn small_search_outputs_are_consistent_and_deterministic() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "small.toml", SMALL);
    let run = |out: &str| {
        let o = d.path().join(out);
        let st = bin()
            .args([
                "search",
                spec.to_str().unwrap(),
                "--out",
                o.to_str().unwrap(),
                "--backend",
                "cpu",
                "--quiet",
            ])
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        o
    };
    let o = run("a");
    let (h, cands) = rows(&o.join("candidates.csv"));
    assert_eq!(cands.len(), 16, "2 generations x 8 candidates");
    let c = |n: &str| {
        h.iter()
            .position(|x| x == n)
            .unwrap_or_else(|| panic!("column {n}"))
    };
    let f = |r: &Vec<String>, n: &str| r[c(n)].parse::<f64>().unwrap();
    // Feasible means: no sample left the envelope or diverged, and the torque limit held.
    for r in &cands {
        let feasible = r[c("feasible")] == "1";
        let ok = f(r, "worst_samples_violating") == 0.0
            && f(r, "worst_samples_diverged") == 0.0
            && f(r, "worst_tau_max_nm") <= 40.0
            && f(r, "worst_max_e_over_rho") < 1.0;
        assert_eq!(feasible, ok, "candidate {}", r[0]);
    }
    // The box includes hopeless corners (k1 = 1, k3 = 5 cannot follow the envelope) and good ones.
    let nf = cands.iter().filter(|r| r[c("feasible")] == "1").count();
    assert!(
        nf > 0 && nf < cands.len(),
        "{nf} feasible of {}",
        cands.len()
    );
    // best.toml holds the feasible candidate of least objective, and is a sweep file.
    let best = cands
        .iter()
        .filter(|r| r[c("feasible")] == "1")
        .min_by(|a, b| f(a, "objective").total_cmp(&f(b, "objective")))
        .unwrap();
    let sweep = flexsweep::sweep::load(&o.join("best.toml")).unwrap();
    assert_eq!(
        sweep.len(),
        4,
        "the verification's fresh plants (verify_samples = 4)"
    );
    // Fresh: none of its plants is one the search ran on.
    let searched = flexsweep::search::load_search(&spec).unwrap();
    for inst in &sweep.instances() {
        assert!(
            searched.samples.iter().all(|smp| smp[0] != inst.plant.l),
            "plant.l = {} was a search sample",
            inst.plant.l
        );
    }
    assert!(std::fs::read_to_string(o.join("best.toml"))
        .unwrap()
        .contains("a seed the\n# search never used"));
    match sweep.instance(0).law {
        flexsweep::params::Law::Ppc(g) => {
            assert_eq!(g.k1, f(best, "law.k1"));
            assert_eq!(g.k3, f(best, "law.k3"));
        }
        _ => panic!("law"),
    }
    // The Pareto front: feasible, mutually non-dominated in (settling, effort).
    let (_, front) = rows(&o.join("pareto.csv"));
    assert!(!front.is_empty());
    for a in &front {
        assert_eq!(a[c("feasible")], "1");
        for b in &front {
            let dom = f(b, "worst_settling_time_s") <= f(a, "worst_settling_time_s")
                && f(b, "worst_effort_tau_n2m2s") <= f(a, "worst_effort_tau_n2m2s")
                && (f(b, "worst_settling_time_s") < f(a, "worst_settling_time_s")
                    || f(b, "worst_effort_tau_n2m2s") < f(a, "worst_effort_tau_n2m2s"));
            assert!(!dom, "front point {} dominated by {}", a[0], b[0]);
        }
    }
    let (_, map) = rows(&o.join("feasible_region.csv"));
    assert_eq!(map.len(), 9);
    let md = std::fs::read_to_string(o.join("search.md")).unwrap();
    assert!(
        md.contains("instance-runs")
            && md.contains("Verification on the truth tier")
            && md.contains("fresh samples"),
        "{md}"
    );
    // 2 x 8 candidates and 9 map cells, each over 3 + 2 corners samples, then the final
    // falsification of the chosen gains.
    assert!(
        md.contains(&format!("{} for the 16 candidates", 16 * 5))
            && md.contains(&format!("{} for the 9-cell feasibility map", 9 * 5))
            && md
                .contains("for the falsifications (none during the search, then the chosen gains'"),
        "{md}"
    );
    // The Pareto and feasible-region figures, PNG and SVG.
    for f in ["pareto", "feasible_region"] {
        let png = std::fs::read(o.join("figures").join(format!("{f}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png is a PNG");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        assert!(w >= 700, "{f}.png is {w} px wide");
        let svg = std::fs::read_to_string(o.join("figures").join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.len() > 2000);
    }
    assert!(md.contains("figures/pareto.png"));
    // Same file, same seed: same candidates.
    let o2 = run("b");
    assert_eq!(
        std::fs::read_to_string(o.join("candidates.csv")).unwrap(),
        std::fs::read_to_string(o2.join("candidates.csv")).unwrap()
    );
}

#[test]
fn bad_search_files_are_located() {
    let d = tempfile::tempdir().unwrap();
    for (from, to, want) in [
        (
            "\"law.k3\" = [5.0, 600.0]",
            "\"law.k9\" = [5.0, 600.0]",
            "law.k9",
        ),
        (
            "\"law.k1\" = [1.0, 40.0]",
            "\"law.k1\" = [40.0, 1.0]",
            "min < max",
        ),
        ("settling_time_s = 1.0", "speed = 1.0", "settling_time_s"),
        (
            "map = [\"law.k1\", \"law.k3\"]",
            "map = [\"law.k1\", \"law.k2\"]",
            "not a searched gain",
        ),
    ] {
        let bad = SMALL.replace(from, to);
        // The line of the edited key, counted here independently of the program.
        let at = bad.lines().position(|l| l.trim() == to).unwrap() + 1;
        let p = write(d.path(), "bad.toml", &bad);
        let st = bin()
            .args([
                "search",
                p.to_str().unwrap(),
                "--out",
                d.path().join("o").to_str().unwrap(),
                "--backend",
                "cpu",
            ])
            .output()
            .unwrap();
        assert!(!st.status.success());
        let err = String::from_utf8_lossy(&st.stderr);
        assert!(
            err.contains(&format!("bad.toml:{at}")) && err.contains(want),
            "expected line {at} and `{want}` in: {err}"
        );
    }
}

/// The budget can be overridden on the command line; the per-generation lines are labelled.
#[test]
fn budget_overrides_and_labelled_progress() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "small.toml", SMALL);
    let o = d.path().join("o");
    let st = bin()
        .args([
            "search",
            spec.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--backend",
            "cpu",
            "--generations",
            "1",
            "--population",
            "4",
            "--samples",
            "1",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(st.status.success(), "{err}");
    let (_, cands) = rows(&o.join("candidates.csv"));
    assert_eq!(cands.len(), 4, "1 generation x 4 candidates");
    assert!(
        err.contains("generation 1/1: ") && err.contains("of 4 candidates feasible; best so far: "),
        "{err}"
    );
    let md = std::fs::read_to_string(o.join("search.md")).unwrap();
    // 4 candidates and 9 map cells, each over 1 + 2 corners samples.
    assert!(
        md.contains(&format!("{} for the 4 candidates", 4 * 3))
            && md.contains(&format!("{} for the 9-cell feasibility map", 9 * 3)),
        "{md}"
    );
    let bad = bin()
        .args([
            "search",
            spec.to_str().unwrap(),
            "--out",
            d.path().join("p").to_str().unwrap(),
            "--population",
            "2",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

/// A best gain on an end of its box is reported with a wider box to try.
#[test]
fn best_on_a_bound_is_warned_about() {
    let d = tempfile::tempdir().unwrap();
    let spec = flexsweep::search::load_search(&write(d.path(), "small.toml", SMALL)).unwrap();
    let cand = |u: Vec<f64>| flexsweep::search::Candidate {
        id: 0,
        generation: 0,
        gains: spec.gains.iter().zip(&u).map(|(g, x)| g.at(*x)).collect(),
        u,
        worst: Default::default(),
        feasible: true,
        objective: 1.0,
        violation: 0.0,
        samples: spec.samples.len(),
    };
    assert!(flexsweep::search::on_bounds(&spec, &cand(vec![0.5, 0.3])).is_empty());
    let w = flexsweep::search::on_bounds(&spec, &cand(vec![1.0, 0.3]));
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("`law.k1` = 40 sits on the upper end of its box [1, 40]")
            && w[0].contains("[1, 79]"),
        "{w:?}"
    );
    let w = flexsweep::search::on_bounds(&spec, &cand(vec![0.5, 0.0]));
    assert!(
        w[0].contains("`law.k3` = 5 sits on the lower end of its box [5, 600]")
            && w[0].contains("[0, 600]"),
        "{w:?}"
    );
}

/// Counterexample-guided search: the elite's falsified worst plants join the set, and search.md
/// reports the falsified worst case of the chosen gains with the truth tier's verdict.
#[test]
fn defended_search_adds_witnesses_and_reports_the_falsified_worst_case() {
    let d = tempfile::tempdir().unwrap();
    let text = SMALL.replace("corners = true", "corners = false").replace(
        "generations = 2",
        "generations = 3\ndefend = 1\ndefend_budget = 16",
    );
    let spec_path = write(d.path(), "defend.toml", &text);
    let spec = flexsweep::search::load_search(&spec_path).unwrap();
    assert_eq!((spec.defend, spec.defend_budget), (1, 16));
    let o = d.path().join("o");
    let r = flexsweep::search::run_search(
        &spec,
        &o,
        "cpu",
        flexsweep::engine::Precision::F64,
        true,
        &flexsweep::observe::Silent,
    )
    .unwrap();
    // Three Monte Carlo plants leave the box's worst corners out: falsification finds new plants.
    assert!(!r.witnesses.is_empty(), "no witness joined the set");
    let last = r.candidates.iter().map(|c| c.samples).max().unwrap();
    assert_eq!(
        last,
        spec.samples.len() + r.witnesses.len(),
        "the set grows by the witnesses"
    );
    // The chosen gains were judged on the grown set.
    assert_eq!(r.best.as_ref().unwrap().samples, last);
    let w = r
        .falsified_worst
        .as_ref()
        .expect("the chosen gains are falsified");
    let t = w.truth.expect("on the truth tier");
    assert!(
        (t.max_e_over_rho - w.max_e_over_rho).abs() <= 1.5e-3 * t.max_e_over_rho,
        "truth {} vs kernel {}",
        t.max_e_over_rho,
        w.max_e_over_rho
    );
    let md = std::fs::read_to_string(o.join("search.md")).unwrap();
    assert!(
        md.contains("## Defended against falsified plants")
            && md.contains("**Falsified worst case of the chosen gains**")
            && md.contains("on the truth tier"),
        "{md}"
    );
    // Issue 27, item 14: generations count from 1 as on screen ("generation 1/3"); the
    // instance-runs add up, the falsifications included; the titles follow the grown set.
    assert!(
        md.contains("\n| 1 | ") && md.contains("\n| 3 | ") && !md.contains("\n| 0 | "),
        "{md}"
    );
    assert!(!md.contains("after generation 0,"), "{md}");
    let line = md
        .lines()
        .find(|l| l.contains("instance-runs in all: "))
        .expect("the instance-runs line");
    // The count just before `marker` in the line.
    let before = |marker: &str| -> usize {
        let i = line
            .find(marker)
            .unwrap_or_else(|| panic!("{line}: no `{marker}`"));
        line[..i].rsplit(' ').next().unwrap().parse().unwrap()
    };
    let total = before(" instance-runs in all");
    let gens = before(&format!(" for the {} candidates", r.candidates.len()));
    let map = before(" for the 9-cell feasibility map");
    let fals = before(" for the falsifications");
    assert_eq!(total, r.instance_runs, "{line}");
    assert_eq!(
        gens,
        r.candidates.iter().map(|c| c.samples).sum::<usize>(),
        "{line}"
    );
    assert_eq!(map, 9 * last, "{line}");
    assert!(fals > 0 && total == gens + map + fals, "{line}");
    assert!(
        md.contains(&format!("grown to {last} by the falsified plants")),
        "{md}"
    );
}

/// Issue 27, item 13: the truth verification draws the whole uncertainty set, delay and noise
/// ranges included, 60 fresh samples by default (a 95 % bound of 4.9 % when all are inside), and a
/// plain (not counterexample-guided) search falsifies the chosen gains and reports the worst case.
#[test]
fn plain_search_verifies_over_delay_and_noise_ranges_and_falsifies_the_chosen_gains() {
    let d = tempfile::tempdir().unwrap();
    let text = SMALL
        .replace("\"und.torque_delay_s\" = 0.1\n", "")
        .replace(
            "verify_samples = 4\n",
            "\"und.torque_delay_s\" = { uniform = [0.0, 0.15] }\n\"und.noise_sine_amp\" = { uniform = [0.0, 0.002] }\n",
        );
    assert!(!text.contains("verify_samples") && text.contains("[0.0, 0.15]"));
    let spec_path = write(d.path(), "whole.toml", &text);
    let spec = flexsweep::search::load_search(&spec_path).unwrap();
    assert_eq!(
        spec.verify_samples,
        flexsweep::search::DEFAULT_VERIFY_SAMPLES
    );
    assert_eq!(spec.defend, 0, "a plain search");
    let o = d.path().join("o");
    let r = flexsweep::search::run_search(
        &spec,
        &o,
        "cpu",
        flexsweep::engine::Precision::F64,
        true,
        &flexsweep::observe::Silent,
    )
    .unwrap();
    let v = r.verification.as_ref().expect("verified on fresh samples");
    assert_eq!(v.samples, 60);
    // best.toml is the verification's fresh set: its delays and noise amplitudes are drawn over
    // their ranges (60 uniform draws leave no end gap wider than ~10 % of the range, except
    // with probability ~2 x 0.9^60 = 4e-3 per end, for this fixed seed either always or never).
    let fresh = flexsweep::sweep::load(&o.join("best.toml"))
        .unwrap()
        .instances();
    assert_eq!(fresh.len(), 60);
    let delays: Vec<f64> = fresh.iter().map(|i| i.und.torque_delay_s).collect();
    let amps: Vec<f64> = fresh.iter().map(|i| i.und.noise.sine_amp).collect();
    let spread = |x: &[f64], hi: f64| {
        let (lo_x, hi_x) = x
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        x.iter().all(|v| (0.0..=hi).contains(v)) && lo_x < 0.1 * hi && hi_x > 0.9 * hi
    };
    assert!(spread(&delays, 0.15), "delays {delays:?}");
    assert!(spread(&amps, 0.002), "noise amplitudes {amps:?}");
    // The chosen gains falsified over the box, the witness re-run on the truth tier (the modal
    // kernel's accuracy target on max |e|/rho is 0.15 %).
    let w = r
        .falsified_worst
        .as_ref()
        .expect("a plain search falsifies the chosen gains");
    assert!(
        r.witnesses.is_empty(),
        "no witness joins a plain search's set"
    );
    let t = w.truth.expect("on the truth tier");
    assert!(
        (t.max_e_over_rho - w.max_e_over_rho).abs() <= 1.5e-3 * t.max_e_over_rho,
        "truth {} vs kernel {}",
        t.max_e_over_rho,
        w.max_e_over_rho
    );
    for ((_, dist), x) in spec.uncertain.iter().zip(&w.point) {
        let (lo, hi) = match dist {
            flexsweep::sweep::sample::Distribution::Uniform { min, max } => (*min, *max),
            other => panic!("{other:?}"),
        };
        assert!((lo..=hi).contains(x), "{x} outside [{lo}, {hi}]");
    }
    let md = std::fs::read_to_string(o.join("search.md")).unwrap();
    assert!(
        md.contains("## Falsified worst case of the chosen gains")
            && md.contains("on the truth tier: max |e|/ρ")
            && !md.contains("## Defended"),
        "{md}"
    );
    let drawn = md
        .lines()
        .find(|l| l.contains("fresh samples of the uncertainty set (each drawing "))
        .expect("the verification names the keys it draws");
    for k in ["`plant.l`", "`und.torque_delay_s`", "`und.noise_sine_amp`"] {
        assert!(drawn.contains(k), "{k} not drawn: {drawn}");
    }
    let gens: usize = r.candidates.iter().map(|c| c.samples).sum();
    assert_eq!(r.instance_runs, gens + 9 * spec.samples.len() + w.runs);
    assert!(
        md.contains(&format!(
            ", {} for the falsifications (none during the search",
            w.runs
        )),
        "{md}"
    );
}

/// Issue 27, item 12: a limit on the tip peak beside the objective (settling time alone chose
/// gains that doubled it), and the margins to every limit in search.md and the Pareto plot. A
/// limit no plant can meet leaves no candidate feasible: the limit is enforced, not only shown.
#[test]
fn search_constraints_include_the_tip_peak_and_report_their_margins() {
    let d = tempfile::tempdir().unwrap();
    let search = |name: &str, tip: &str| {
        let text = SMALL.replace(
            "tau_max_nm = 40.0",
            &format!("tau_max_nm = 40.0\ntip_max_m = {tip}\nsettling_time_s = 60.0"),
        );
        let spec_path = write(d.path(), &format!("{name}.toml"), &text);
        let spec = flexsweep::search::load_search(&spec_path).unwrap();
        let o = d.path().join(name);
        let r = flexsweep::search::run_search(
            &spec,
            &o,
            "cpu",
            flexsweep::engine::Precision::F64,
            true,
            &flexsweep::observe::Silent,
        )
        .unwrap();
        (r, std::fs::read_to_string(o.join("search.md")).unwrap(), o)
    };
    let (r, md, o) = search("tip", "0.6");
    let b = r
        .best
        .as_ref()
        .expect("a feasible best under a 0.6 m tip limit");
    assert!(b.worst.tip_peak_m <= 0.6 && b.worst.metric("settling_time_s") <= 60.0);
    assert!(
        md.contains("max |w(l)| <= 0.6 m, max |τ| <= 40 N m, settling time <= 60 s"),
        "{md}"
    );
    let margins = md
        .lines()
        .find(|l| l.starts_with("Constraint margins of the chosen gains"))
        .expect(&md);
    let tip = format!(
        "max |w(l)| {} m of 0.6 m (margin {} m",
        flexsweep::sweep::summary::plain(b.worst.tip_peak_m),
        flexsweep::sweep::summary::plain(0.6 - b.worst.tip_peak_m)
    );
    assert!(
        margins.contains(&tip) && margins.contains("envelope max |e|/ρ"),
        "{margins}"
    );
    let svg = std::fs::read_to_string(o.join("figures").join("pareto.svg")).unwrap();
    assert!(
        svg.contains("tightest margin on the front: "),
        "no margin on the Pareto plot"
    );
    // Issue 27, item 13 (the statement part): 4 clean fresh plants bound the leaving share by
    // 1 - 0.05^(1/4) = 0.5271 at 95 %; 299 would bound it by 1 % (ln 0.05 / ln 0.99 = 298.1).
    let v = r.verification.as_ref().expect("verified on fresh plants");
    if v.inside == v.samples {
        assert!(
            md.contains("With all 4 fresh plants inside, the share of the uncertainty set that leaves the envelope is below 0.5271 at 95 % confidence")
                && md.contains("299 fresh plants"),
            "{md}"
        );
    } else {
        assert!(!md.contains("at 95 % confidence"), "{md}");
    }
    let (r, md, _) = search("tight", "0.000001");
    assert!(
        r.best.is_none() && md.contains("No candidate is robustly feasible"),
        "{md}"
    );
}

/// The backticked names of the `meaning` cell of `sweeps/README.md`'s table row for `key`, up to
/// the cell's first `;` (after it the README explains, naming no objectives).
fn readme_row_names(key: &str) -> Vec<String> {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/README.md"))
            .unwrap();
    let rows: Vec<&str> = readme
        .lines()
        .filter(|l| l.starts_with(&format!("| `{key}` |")))
        .collect();
    assert_eq!(
        rows.len(),
        1,
        "sweeps/README.md has {} rows for `{key}`",
        rows.len()
    );
    // Cells are split at `|`, but not at the escaped `\|` of |w(l)|.
    let row = rows[0].replace("\\|", "");
    let meaning = row
        .split('|')
        .nth(3)
        .unwrap_or_else(|| panic!("row `{key}` has no meaning cell"));
    let listed = meaning.split(';').next().unwrap();
    listed
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort_unstable();
    v
}

/// The objectives `sweeps/README.md` lists are exactly those the programs accept: the `[objective]`
/// row names the metric registry's objective metrics (`OBJECTIVE_METRICS`), the `[falsify]
/// objective` row the falsifier's objectives, each once (a name twice makes the sorted lists differ).
#[test]
fn the_sweeps_readme_lists_the_accepted_objectives() {
    let search = readme_row_names("[objective]");
    let accepted: Vec<String> = flexsweep::search::OBJECTIVE_METRICS
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(
        sorted(search),
        sorted(accepted),
        "sweeps/README.md `[objective]` vs the metric registry"
    );
    let falsify = readme_row_names("[falsify] objective");
    let accepted: Vec<String> = flexsweep::falsify::Objective::ALL
        .iter()
        .map(|o| o.name().to_string())
        .collect();
    assert_eq!(
        sorted(falsify),
        sorted(accepted),
        "sweeps/README.md `[falsify] objective` vs falsify::Objective"
    );
}
