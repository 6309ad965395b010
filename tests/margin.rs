//! `flexsweep margin` on boxes whose margins a brute force decides (CPU backend, short horizons):
//! a 1-D torque-delay box against a scan at 0.005 s, a 2-D box (beam length x delay) against a
//! grid; the command's files and first sentence; a bad margin file named by file, line and key.

use flexsweep::engine::{Backend, Precision};
use flexsweep::falsify::{evaluate, FalsifySpec};
use flexsweep::margin::{load_margin, run_margin, scale, MarginSpec};
use flexsweep::observe::Silent;
use std::path::{Path, PathBuf};
use std::process::Command;

// Case 1's gains on a 40 s horizon: a torque delay long enough destabilises the loop (max |e|/rho
// jumps past 1); the box [0, 0.15] s is scaled up to s_max = 8 (1.2 s).
const DELAY_1D: &str = r#"
[falsify]
name = "delay_1d"
budget = 16
population = 8

[margin]
tolerance = 0.01
s_max = 8.0
per_parameter = "none"
monte_carlo = false

[base]
case = 1
law = "ppc"

[box]
"und.torque_delay_s" = [0.0, 0.15]

[numerics]
horizon_s = 40.0
"#;

// The same gains and horizon over beam length (+-20 %) x torque delay [0, 0.15] s.
const BOX_2D: &str = r#"
[falsify]
name = "box_2d"
budget = 24
population = 12

[margin]
tolerance = 0.02
s_max = 4.0
per_parameter = "none"
monte_carlo = false

[base]
case = 1
law = "ppc"

[box]
"plant.l" = { rel = 0.2 }
"und.torque_delay_s" = [0.0, 0.15]

[numerics]
horizon_s = 40.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Whether each normalised point of `f`'s box violates the margin's condition, in one batch.
fn fails_at(spec: &MarginSpec, f: &FalsifySpec, us: &[Vec<f64>]) -> Vec<bool> {
    let setup = f.setup().unwrap();
    evaluate(f, &Backend::Cpu, Precision::F64, &setup, us, &Silent)
        .unwrap()
        .iter()
        .map(|(_, m)| spec.condition.fails(spec.condition.objective.of(m)))
        .collect()
}

/// Runs the margin of a 1-D delay box [0, 0.15] s (s_max 8) and checks it against a scan of
/// every delay 0, 0.005, ..., 1.2 s on the s_max box's grid (the step every scale runs on:
/// delays that differ cap it at the same 0.02 s).
fn delay_margin_against_a_5ms_scan(text: &str) {
    let d = tempfile::tempdir().unwrap();
    let spec = load_margin(&write(d.path(), "delay.toml", text)).unwrap();
    let big = scale::joint(&spec, 8.0);
    let delays: Vec<f64> = (0..=240).map(|k| 0.005 * k as f64).collect();
    let us: Vec<Vec<f64>> = delays.iter().map(|x| vec![x / 1.2]).collect();
    let fails = fails_at(&spec, &big, &us);
    let first = fails
        .iter()
        .position(|f| *f)
        .expect("some delay up to 1.2 s fails");
    assert!(first > 0, "the nominal (no delay) passes");
    // The brute-force bracket: the last passing and the first failing delay of the scan.
    let (pass, fail) = (delays[first - 1], delays[first]);

    let r = run_margin(&spec, &Backend::Cpu, Precision::F64, &Silent).unwrap();
    let b = &r.joint.bracket;
    let hi = b.s_hi.expect("a violation found below s_max");
    let (lo_s, hi_s) = (0.15 * b.s_lo, 0.15 * hi);
    eprintln!("scan: passes at {pass}, fails at {fail}; margin: [{lo_s}, {hi_s}] s");
    // Inside the scan's bracket: the margin's passing delay below the first failing one, its
    // failing delay above the last passing one (1e-12: rounding of 0.15 s).
    assert!(
        lo_s < fail + 1e-12,
        "margin passes at {lo_s} s, the scan fails at {fail} s"
    );
    assert!(
        hi_s > pass - 1e-12,
        "margin fails at {hi_s} s, the scan passes at {pass} s"
    );
    assert!(
        hi - b.s_lo <= 0.01 * hi,
        "bracket [{}, {hi}] wider than the tolerance",
        b.s_lo
    );
    // The witness fails on the truth tier too.
    assert_eq!(r.joint.confirmed(&spec.condition), Some(true));
}

#[test]
fn delay_margin_lies_in_the_bracket_of_a_brute_force_scan_at_5_ms() {
    delay_margin_against_a_5ms_scan(DELAY_1D);
}

// Another condition than the envelope: the tip peak |w(l, t)| grows with the delay (0.273 m
// without, 0.294 m at 0.6 s on this horizon), so `tip_peak_m <= 0.29` fails from some delay.
#[test]
fn tip_peak_condition_margin_lies_in_the_bracket_of_a_brute_force_scan_at_5_ms() {
    let text = DELAY_1D
        .replace(
            "name = \"delay_1d\"",
            "name = \"tip_1d\"\nobjective = \"tip_peak_m\"",
        )
        .replace("tolerance = 0.01", "tolerance = 0.01\nlimit = 0.29");
    delay_margin_against_a_5ms_scan(&text);
}

#[test]
fn joint_margin_of_a_2d_box_lies_in_the_bracket_of_a_brute_force_grid() {
    let d = tempfile::tempdir().unwrap();
    let spec = load_margin(&write(d.path(), "box.toml", BOX_2D)).unwrap();
    // Brute force: a 65 x 65 grid over the s_max box; a point's scale is the smallest s whose box
    // holds it (max over the axes of its distance from the nominal in the box's half-widths).
    let big = scale::joint(&spec, 4.0);
    let n = 64;
    let us: Vec<Vec<f64>> = (0..=n)
        .flat_map(|i| (0..=n).map(move |j| vec![i as f64 / n as f64, j as f64 / n as f64]))
        .collect();
    let fails = fails_at(&spec, &big, &us);
    let sigma = |u: &[f64]| {
        let p = big.point(u);
        spec.falsify
            .axes
            .iter()
            .zip(&spec.nominal)
            .zip(&p)
            .map(|((a, nom), x)| {
                let half = if x >= nom { a.hi - nom } else { nom - a.lo };
                if half > 0.0 {
                    (x - nom).abs() / half
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max)
    };
    let brute_hi = us
        .iter()
        .zip(&fails)
        .filter(|(_, f)| **f)
        .map(|(u, _)| sigma(u))
        .fold(f64::INFINITY, f64::min);
    assert!(
        brute_hi.is_finite(),
        "some grid point of the s = 4 box fails"
    );
    // The grid's spacing in s, the coarser axis's: l spans 8 half-widths (s = 4 each side) in
    // 64 cells, 0.125 each; the one-sided delay 4 in 64, 0.0625. Between grid points the true
    // margin may sit up to one spacing below the grid's first failing scale.
    let h = 8.0 / n as f64;
    let r = run_margin(&spec, &Backend::Cpu, Precision::F64, &Silent).unwrap();
    let b = &r.joint.bracket;
    let hi = b.s_hi.expect("a violation found below s_max");
    eprintln!(
        "grid: fails from s = {brute_hi} (spacing {h}); margin [{}, {hi}]",
        b.s_lo
    );
    assert!(
        b.s_lo < brute_hi,
        "margin passes at s = {} where the grid fails at {brute_hi}",
        b.s_lo
    );
    assert!(
        hi > brute_hi - h,
        "margin fails at s = {hi}, the grid passes up to {}",
        brute_hi - h
    );
    assert!(hi - b.s_lo <= 0.02 * hi);
    assert_eq!(r.joint.confirmed(&spec.condition), Some(true));
}

#[test]
fn margin_command_writes_its_report_files_and_answers_in_its_first_sentence() {
    let d = tempfile::tempdir().unwrap();
    let text = BOX_2D
        .replace(
            "per_parameter = \"none\"",
            "per_parameter = \"nominal\"\nparameter_budget = 8",
        )
        .replace("monte_carlo = false", "monte_carlo = true");
    let spec = write(d.path(), "box.toml", &text);
    let out = d.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args([
            "margin",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--backend", "cpu"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("joint margin (falsification): s in ["),
        "{stdout}"
    );
    for f in [
        "margin.md",
        "margins.csv",
        "levels.csv",
        "margin.toml",
        "witnesses/joint.toml",
        "witnesses/joint/trajectory.csv",
        "figures/margins.png",
        "figures/bisection.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // margins.csv: joint by falsification and by Monte Carlo, then one row per parameter.
    let csv = std::fs::read_to_string(out.join("margins.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 1 + 2 + 2, "{csv}");
    assert_eq!(&rows[1][..4], ["joint", "all", "", "falsify"]);
    assert_eq!(&rows[2][..4], ["joint", "all", "", "monte_carlo"]);
    assert_eq!(&rows[3][..3], ["parameter", "plant.l", "nominal"]);
    let (s_lo, s_hi) = (rows[1][4], rows[1][5]);
    // The report opens with the answer: the joint bracket of margins.csv, in one sentence.
    let md = std::fs::read_to_string(out.join("margin.md")).unwrap();
    let first = md.lines().nth(2).unwrap();
    let want = format!("**Joint margin s = {s_lo} (bracket [{s_lo}, {s_hi}])**: ");
    assert!(first.starts_with(&want), "{first}");
    assert_eq!(first.matches(". ").count(), 0, "one sentence: {first}");
    assert!(
        first.ends_with("(confirmed))."),
        "the witness confirmed: {first}"
    );
    // The witness is a sweep file that loads.
    flexsweep::sweep::load(&out.join("witnesses/joint.toml")).unwrap();
}

#[test]
fn a_bad_margin_file_is_refused_naming_file_line_and_key() {
    let d = tempfile::tempdir().unwrap();
    let cases = [
        (
            "tolerance = 0.01",
            "tolerance = \"tight\"",
            "margin.tolerance",
            "expected a number",
        ),
        (
            "per_parameter = \"none\"",
            "per_parameter = \"all\"",
            "margin.per_parameter",
            "expected \"nominal\"",
        ),
        (
            "s_max = 8.0",
            "s_max = 8.0\nnominal = { \"plant.r\" = 1.0 }",
            "margin.nominal.plant.r",
            "not a key of [box]",
        ),
        (
            "s_max = 8.0",
            "s_max = 8.0\nnominal = { \"und.torque_delay_s\" = 0.3 }",
            "margin.nominal.und.torque_delay_s",
            "inside the box",
        ),
        (
            "monte_carlo = false",
            "monte_carlo = false\nbudgets = 3",
            "margin.budgets",
            "unknown key",
        ),
        (
            "name = \"delay_1d\"",
            "name = \"delay_1d\"\nobjective = \"tip_peak_m\"",
            "margin.limit",
            "needs `[margin] limit`",
        ),
    ];
    for (from, to, key, msg) in cases {
        let text = DELAY_1D.replace(from, to);
        let path = write(d.path(), "bad.toml", &text);
        let e = load_margin(&path)
            .err()
            .unwrap_or_else(|| panic!("{to}: accepted"))
            .to_string();
        // The line: the bad key's own, or for a missing limit the [margin] table's.
        let needle = to.lines().last().unwrap();
        let line = if key == "margin.limit" {
            text.lines().position(|l| l == "[margin]").unwrap() + 1
        } else {
            text.lines().position(|l| l == needle).unwrap() + 1
        };
        let at = format!("{}:{line}: key `{key}`: ", path.display());
        assert!(e.starts_with(&at), "{to}: {e}\nexpected {at}");
        assert!(e.contains(msg), "{to}: {e}");
    }
    // On the command line: exit status 1 and the same message.
    let text = DELAY_1D.replace("tolerance = 0.01", "tolerance = 2");
    let line = text.lines().position(|l| l == "tolerance = 2").unwrap() + 1;
    let path = write(d.path(), "bad.toml", &text);
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(["margin", path.to_str().unwrap(), "--out"])
        .arg(d.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    let want = format!("bad.toml:{line}: key `margin.tolerance`: expected a number in (0, 0.5]");
    assert!(err.contains(&want), "{err}");
    assert!(
        !d.path().join("out").exists(),
        "nothing written for a bad file"
    );
}

// The issue's acceptance run (about 15 s on 2 cores, so opt-in: `cargo test --release --test
// margin -- --ignored`): sweeps/margin_case1.toml's joint bracket is at most 2 % of s wide, and
// its delay margin (the others at nominal) lies in the bracket of a scan at 0.005 s spacing on
// the full 200 s horizon.
#[test]
#[ignore]
fn case1_example_joint_bracket_within_2_percent_and_delay_margin_confirmed_by_a_5ms_scan() {
    use flexsweep::margin::{find, Others, Scope};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/margin_case1.toml");
    let spec = load_margin(&path).unwrap();
    let (be, p) = (Backend::Cpu, Precision::F64);
    let joint = find(&spec, Scope::Joint, "falsify", &be, p, &Silent).unwrap();
    let hi = joint.bracket.s_hi.unwrap();
    assert!(hi - joint.bracket.s_lo <= 0.02 * hi);
    assert_eq!(joint.confirmed(&spec.condition), Some(true));

    let axis = spec
        .falsify
        .axes
        .iter()
        .position(|a| a.key == "und.torque_delay_s")
        .unwrap();
    let scope = Scope::Parameter {
        axis,
        others: Others::Nominal,
    };
    let m = find(&spec, scope, "falsify", &be, p, &Silent).unwrap();
    let (lo_s, hi_s) = (0.15 * m.bracket.s_lo, 0.15 * m.bracket.s_hi.unwrap());
    // The scan: 0.5 to 1.2 s on the largest 1-D box's grid (every scale's step: 0.02 s).
    let big = scale::alone(&spec, axis, scale::s_max(&spec, scope));
    let top = big.axes[0].hi;
    let delays: Vec<f64> = (100..=240).map(|k| 0.005 * k as f64).collect();
    let us: Vec<Vec<f64>> = delays.iter().map(|x| vec![x / top]).collect();
    let fails = fails_at(&spec, &big, &us);
    let first = fails.iter().position(|f| *f).unwrap();
    assert!(first > 0 && !fails[..first].iter().any(|f| *f));
    let (pass, fail) = (delays[first - 1], delays[first]);
    eprintln!("scan: passes at {pass} s, fails at {fail} s; delay margin [{lo_s}, {hi_s}] s");
    assert!(lo_s < fail + 1e-12 && hi_s > pass - 1e-12);
    assert_eq!(m.confirmed(&spec.condition), Some(true));
}
