//! `flexsweep paper`: every figure, metrics.csv, the trajectories and fields, and a report whose
//! verdicts are recomputed here, independently, from metrics.csv and the trajectory files with the
//! criteria the report states. The CPU backend keeps it deterministic and fast (8 runs of 200 s:
//! well under a second).

mod figcheck;

use figcheck::{assert_png, assert_svg, read_csv};
use flexsweep::engine::Precision;
use flexsweep::paper::{evaluate_claims, simulate_paper, PaperCase, PaperOptions};
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

/// Size of a paper figure: two 760 x 500 panels side by side under a 44 px title.
const PAPER_FIGURE: (u32, u32) = (1520, 544);

fn run_paper(dir: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(["paper", "--out"])
        .arg(dir)
        .args(["--backend", "cpu"])
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert!(o.status.success(), "flexsweep paper failed:\n{out}\n{err}");
    assert!(
        err.contains("paper: 8 runs on the cpu backend"),
        "the backend is not said on screen: {err}"
    );
    out
}

/// metrics.csv rows keyed by (case, law, und).
fn metric_rows(dir: &Path) -> HashMap<(u32, String, bool), HashMap<String, String>> {
    let (h, rows) = read_csv(&dir.join("metrics.csv"));
    rows.into_iter()
        .map(|r| {
            let m: HashMap<String, String> = h.iter().cloned().zip(r).collect();
            (
                (
                    m["case"].parse().unwrap(),
                    m["law"].clone(),
                    m["und"].parse().unwrap(),
                ),
                m,
            )
        })
        .collect()
}

/// max |column c| over trajectory rows with t >= t0.
fn max_after(dir: &Path, slug: &str, c: usize, t0: f64) -> f64 {
    let (_, rows) = read_csv(&dir.join("trajectories").join(format!("{slug}.csv")));
    rows.iter()
        .map(|r| (r[0].parse::<f64>().unwrap(), r[c].parse::<f64>().unwrap()))
        .filter(|(t, _)| *t >= t0 - 1e-9)
        .map(|(_, v)| v.abs())
        .fold(f64::NAN, f64::max)
}

/// The four verdicts by the report's stated criteria, computed from the files alone.
fn recompute_verdicts(dir: &Path) -> [bool; 4] {
    let m = metric_rows(dir);
    let get = |case: u32, law: &str, und: bool, col: &str| -> String {
        m[&(case, law.to_string(), und)][col].clone()
    };
    let num = |case: u32, law: &str, und: bool, col: &str| -> f64 {
        get(case, law, und, col).parse().unwrap()
    };
    let slug = |case: u32, law: &str, und: bool| {
        format!("case{case}-{law}-{}", if und { "und" } else { "nominal" })
    };
    let (e, omega) = (3, 2); // trajectory columns t,theta,omega,e,...
                             // 1: proposed |e| <= 0.01 rad and |theta_t| <= 1e-3 rad/s from 160 s; PID |e| > 0.01 rad in the last 20 s.
    let c1 = [false, true].iter().all(|&und| {
        max_after(dir, &slug(1, "ppc", und), e, 160.0) <= 0.01
            && max_after(dir, &slug(1, "ppc", und), omega, 160.0) <= 1e-3
            && max_after(dir, &slug(1, "pid", und), e, 180.0) > 0.01
    });
    // 2: residual / peak tip deflection smaller under the proposed law, case 1.
    let ratio = |law: &str, und: bool| {
        num(1, law, und, "tip_residual_m")
            / num(1, law, und, "tip_min_m")
                .abs()
                .max(num(1, law, und, "tip_max_m").abs())
    };
    let c2 = [false, true]
        .iter()
        .all(|&und| ratio("ppc", und) < ratio("pid", und));
    // 3, 4: proposed inside (no violation, not diverged), PID leaves; case 2 settles sooner.
    let inside = |case: u32, law: &str, und: bool| {
        get(case, law, und, "first_violation_s").is_empty()
            && get(case, law, und, "diverged") == "0"
    };
    let leaves = |case: u32, und: bool| !get(case, "pid", und, "first_violation_s").is_empty();
    let envelope = |case: u32| {
        [false, true]
            .iter()
            .all(|&und| inside(case, "ppc", und) && leaves(case, und))
    };
    let sooner = [false, true].iter().all(|&und| {
        get(2, "ppc", und, "settled") == "1"
            && num(2, "ppc", und, "settling_time_s") < num(1, "ppc", und, "settling_time_s")
    });
    [c1, c2, envelope(1), envelope(2) && sooner]
}

#[test]
fn paper_writes_every_figure_and_a_report_whose_verdicts_follow_from_its_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("paper");
    let stdout = run_paper(&dir);

    // metrics.csv: one row per case, the simulate columns plus case, law, und.
    let (h, rows) = read_csv(&dir.join("metrics.csv"));
    let mut expected: Vec<String> = ["case", "law", "und"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    expected.extend(
        flexsweep::metrics::Metrics::HEADER
            .iter()
            .map(|s| s.to_string()),
    );
    expected.extend(
        [
            "tier",
            "backend",
            "precision",
            "scheme",
            "modes",
            "elements",
            "dt_s",
            "steps",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    assert_eq!(h, expected);
    assert_eq!(rows.len(), 8);
    let m = metric_rows(&dir);
    assert_eq!(m.len(), 8, "eight distinct (case, law, und)");
    for r in m.values() {
        assert_eq!(r["backend"], "cpu");
        assert_eq!(r["diverged"], "0");
        let x: f64 = r["max_e_over_rho"].parse().unwrap();
        assert!(x.is_finite() && x > 0.0);
    }

    // Trajectories: 200 s every 0.1 s, finite, theta starting at 0 and moving.
    for c in PaperCase::all() {
        let (h, rows) = read_csv(&dir.join("trajectories").join(format!("{}.csv", c.slug())));
        assert_eq!(h, ["t", "theta", "omega", "e", "rho", "w_tip", "tau", "f"]);
        assert_eq!(rows.len(), 2001, "{}", c.slug());
        let col = |k: usize| {
            rows.iter()
                .map(|r| r[k].parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        };
        assert!((col(0)[2000] - 200.0).abs() < 1e-6);
        assert!(
            col(1)[0] == 0.0 && col(1).iter().any(|&th| th > 0.3),
            "{}: theta does not move",
            c.slug()
        );
        assert!(
            col(5).iter().any(|w| w.abs() > 1e-3),
            "{}: the tip never moves",
            c.slug()
        );
    }
    // Fields: the runs without UND, 17 nodes, 401 samples, clamped root.
    for f in ["case1-ppc", "case1-pid", "case2-ppc", "case2-pid"] {
        let (h, rows) = read_csv(&dir.join("fields").join(format!("{f}.csv")));
        assert_eq!(h.len(), 1 + 17, "{f}");
        assert_eq!(rows.len(), 401, "{f}");
        assert!(
            rows.iter().all(|r| r[1].parse::<f64>().unwrap() == 0.0),
            "{f}: w(0, t) = 0"
        );
        assert!(
            rows.iter()
                .any(|r| r[17].parse::<f64>().unwrap().abs() > 1e-2),
            "{f}: the tip never moves"
        );
    }

    // Figures 3-12, PNG and SVG.
    let figs = flexsweep::paper::figure_list();
    assert_eq!(
        figs.iter().map(|f| f.0).collect::<Vec<_>>(),
        (3..=12).collect::<Vec<_>>()
    );
    for (n, stem, _) in &figs {
        let png = dir.join("figures").join(format!("{stem}.png"));
        assert_png(&png, PAPER_FIGURE);
        let svg = dir.join("figures").join(format!("{stem}.svg"));
        let fig_n = format!("Fig. {n} ");
        let mut texts = vec!["time t (s)", fig_n.as_str()];
        if stem.ends_with("deformation") {
            texts.extend([
                "position along the beam x (m)",
                "deflection w(x, t) (m)",
                "(a) PID",
                "(b) proposed law",
            ]);
            assert!(
                assert_svg(&svg, PAPER_FIGURE, 50_000, &texts)
                    .matches("<rect")
                    .count()
                    > 2 * 17 * 400
            );
        } else {
            texts.extend(["(a) without UND", "(b) with UND", "(proposed)", "(PID)"]);
            let s = assert_svg(&svg, PAPER_FIGURE, 20_000, &texts);
            assert!(
                s.matches("<polyline").count() >= 4,
                "{stem}: fewer than 4 lines"
            );
            if stem.ends_with("tracking-error") {
                assert!(s.contains("±ρ(t)"), "{stem}: no envelope in the legend");
            }
        }
    }

    // The report: four claims, each verdict as recomputed here; figures embedded; the field's source said.
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let verdicts = recompute_verdicts(&dir);
    let (_, claim_rows) = read_csv(&dir.join("claims.csv"));
    for (k, &pass) in verdicts.iter().enumerate() {
        let word = if pass { "PASS" } else { "FAIL" };
        let line = format!("## Claim {}: {word}", k + 1);
        assert!(
            report.lines().any(|l| l == line),
            "report lacks `{line}` (recomputed from metrics.csv and the trajectories)"
        );
        assert!(
            stdout.contains(&format!("claim {}: {word}", k + 1)),
            "stdout disagrees on claim {}",
            k + 1
        );
        let rows: Vec<&Vec<String>> = claim_rows
            .iter()
            .filter(|r| r[0] == (k + 1).to_string())
            .collect();
        assert!(
            !rows.is_empty() && rows.iter().all(|r| r[1] == word),
            "claims.csv disagrees on claim {}",
            k + 1
        );
        assert_eq!(
            rows.iter().all(|r| r[7] == "PASS"),
            pass,
            "claim {}: the verdict is not the conjunction of its checks",
            k + 1
        );
    }
    assert_eq!(report.matches("## Claim ").count(), 4);
    for (_, stem, _) in &figs {
        assert!(
            report.contains(&format!("](figures/{stem}.png)")),
            "report does not embed {stem}"
        );
    }
    assert!(report.contains("CPU mirror of the kernel scheme"));
    assert!(report.contains("**cpu backend**"));
    // The deciding numbers appear next to their verdicts: e.g. claim 3's max |e|/rho of case 1 proposed.
    let x: f64 = m[&(1, "ppc".to_string(), false)]["max_e_over_rho"]
        .parse()
        .unwrap();
    assert!(
        report.contains(&format!("{x:.5}")),
        "report lacks the deciding number {x:.5}"
    );
    // And the sanity checks pass (tau(0) as DESIGN.md states it; the field's tip = the batch's).
    let sanity = report
        .split("## Sanity checks")
        .nth(1)
        .unwrap()
        .split("## The eight runs")
        .next()
        .unwrap();
    assert_eq!(sanity.matches("| PASS |").count(), 6, "{sanity}");
}

#[test]
fn claims_fail_when_the_numbers_do_not_support_them() {
    let tmp = tempfile::tempdir().unwrap();
    let mut o = PaperOptions::new(tmp.path());
    o.backend = "cpu".into();
    o.precision = Precision::F64;
    let run = simulate_paper(&o, &flexsweep::observe::Silent).unwrap();
    let h = run.numerics.horizon_s;
    let verdicts = |m: &[flexsweep::metrics::Metrics], t: &[Vec<[f64; 8]>]| {
        evaluate_claims(&run.cases, m, t, h)
            .iter()
            .map(|c| c.pass)
            .collect::<Vec<_>>()
    };
    let base = verdicts(&run.metrics, &run.trajectories);
    assert_eq!(base.len(), 4);

    // A violation by the proposed law in case 1 fails claim 3 (and only the envelope claims).
    let mut m = run.metrics.clone();
    m[PaperCase::index(1, "ppc", true)].first_violation_s = Some(12.0);
    let v = verdicts(&m, &run.trajectories);
    assert!(!v[2]);
    assert_eq!((v[0], v[1], v[3]), (base[0], base[1], base[3]));
    // PID inside the envelope in case 2 fails claim 4.
    let mut m = run.metrics.clone();
    m[PaperCase::index(2, "pid", false)].first_violation_s = None;
    assert!(!verdicts(&m, &run.trajectories)[3]);
    // Case 2 settling later than case 1 fails claim 4.
    let mut m = run.metrics.clone();
    m[PaperCase::index(2, "ppc", true)].settling_time_s =
        1.0 + m[PaperCase::index(1, "ppc", true)].settling_time_s;
    assert!(!verdicts(&m, &run.trajectories)[3]);
    // A late wobble of theta_t under the proposed law fails claim 1.
    let mut t = run.trajectories.clone();
    let k = PaperCase::index(1, "ppc", false);
    let last = t[k].len() - 1;
    t[k][last][2] = 2e-3;
    assert!(!verdicts(&run.metrics, &t)[0]);
    // PID's tip vibration decaying as fast as the proposed law's fails claim 2.
    let mut m = run.metrics.clone();
    let (p, q) = (
        PaperCase::index(1, "ppc", false),
        PaperCase::index(1, "pid", false),
    );
    m[q].tip_residual_m = 0.5
        * flexsweep::paper::tip_decay_ratio(&m[p])
        * m[q].tip_min_m.abs().max(m[q].tip_max_m.abs());
    assert!(!verdicts(&m, &run.trajectories)[1]);
}

#[test]
fn the_deformation_field_is_the_kernel_scheme_on_every_node() {
    use flexsweep::scheme::field::capture_field;
    use flexsweep::scheme::prepare_batch;
    let inst = PaperCase {
        case: 1,
        law: "pid",
        und: false,
    }
    .instance();
    let numerics = flexsweep::params::Numerics {
        horizon_s: 30.0,
        ..Default::default()
    };
    let batch = prepare_batch(&[(0, inst)], &numerics, &[0]).unwrap();
    let r = flexsweep::engine::Backend::Cpu
        .run(&batch, Precision::F64, &|_| {})
        .unwrap();
    let f = capture_field(&batch, 0, &inst.plant, batch.setup.decimate);
    // Sampled with the trajectory: the same times, the tip column equal to w_tip, the same metrics.
    assert_eq!(f.t.len(), r.trajectories[0].len());
    for (k, row) in r.trajectories[0].iter().enumerate() {
        assert!((f.t[k] - row[0]).abs() < 1e-12);
        assert_eq!(f.w[k][16], row[5], "sample {k}");
        assert_eq!(f.w[k][0], 0.0);
    }
    assert_eq!(f.metrics, r.metrics[0]);
    assert_eq!(f.x.len(), 17);
    assert!((f.x[16] - inst.plant.l).abs() < 1e-12);
    // A bent beam: the deflection grows from the root to the tip at the largest excursion.
    let k = (0..f.t.len())
        .max_by(|&a, &b| f.w[a][16].abs().total_cmp(&f.w[b][16].abs()))
        .unwrap();
    assert!(
        f.w[k].windows(2).all(|p| p[1].abs() >= p[0].abs()),
        "{:?}",
        f.w[k]
    );
}

#[test]
fn paper_refuses_to_write_into_a_sweep_folder() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("plan.txt"), "flexsweep\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(["paper", "--backend", "cpu", "--out"])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("is not empty and was not written by flexsweep paper"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!tmp.path().join("report.md").exists());
}

/// The paper's runs are those of `sweeps/paper.toml`, read through the sweep loader: the same
/// eight, in the file's order, each the paper preset of its (case, law, UND).
#[test]
fn the_paper_runs_are_the_paper_sweep() {
    use flexsweep::paper::PaperCase;
    let spec = flexsweep::sweep::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/paper.toml"),
    )
    .unwrap();
    let cases = PaperCase::all();
    assert_eq!(cases.len(), 8);
    for (id, c) in cases.iter().enumerate() {
        let mut from_sweep = spec.instance(id);
        from_sweep.und.noise.seed = c.instance().und.noise.seed; // the sweep seeds the noise with its seed
        assert_eq!(from_sweep, c.instance(), "run {id}: {}", c.describe());
    }
    let slugs: std::collections::BTreeSet<String> = cases.iter().map(|c| c.slug()).collect();
    assert_eq!(slugs.len(), 8, "eight distinct runs: {slugs:?}");
    assert_eq!(
        (cases[0].case, cases[0].law, cases[0].und),
        (1, "ppc", false)
    );
    assert_eq!(
        (cases[7].case, cases[7].law, cases[7].und),
        (2, "pid", true)
    );
}
