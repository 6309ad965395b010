//! The `flexsweep` binary run as a user would: help, `modes`, `simulate`, and refusals of bad
//! input. Outputs go to temporary folders. Horizons are short (20-40 s) except where a property
//! needs more (PID leaves the envelope at 23.7 s: 30 s).

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "flexsweep {args:?} failed: {}\n{}",
        o.status,
        stderr(&o)
    );
    o
}

/// A CSV file as (header, rows) (no quoting in flexsweep's outputs).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// One metrics.csv row as name -> field.
fn metrics(dir: &Path) -> std::collections::HashMap<String, String> {
    let (h, rows) = read_csv(&dir.join("metrics.csv"));
    assert_eq!(rows.len(), 1, "metrics.csv has one data row");
    assert_eq!(rows[0].len(), h.len(), "row as wide as the header");
    h.into_iter().zip(rows[0].iter().cloned()).collect()
}

fn num(m: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    m.get(k)
        .unwrap_or_else(|| panic!("no column {k}"))
        .parse()
        .unwrap_or_else(|e| panic!("{k} = {:?}: {e}", m[k]))
}

// ---------------------------------------------------------------------------------------------
// help
// ---------------------------------------------------------------------------------------------

#[test]
fn help_exits_zero() {
    let top = ok(&["--help"]);
    let text = stdout(&top);
    assert!(
        text.contains("modes") && text.contains("simulate"),
        "{text}"
    );
    let modes = stdout(&ok(&["modes", "--help"]));
    assert!(
        modes.contains("--count") && modes.contains("--csv"),
        "{modes}"
    );
    let sim = stdout(&ok(&["simulate", "--help"]));
    assert!(
        sim.contains("--out") && sim.contains("--tier") && sim.contains("--horizon"),
        "{sim}"
    );
}

/// Issue 27, item 10: `simulate --help` called the kernel tier "FD + velocity Verlet" (it is
/// modal by default), `check` offered figure flags it does not use, and the figure flags sat among
/// the plant flags. The flags are grouped by topic.
#[test]
fn help_groups_the_flags_by_topic_and_offers_figure_flags_only_where_figures_are_drawn() {
    let sim = stdout(&ok(&["simulate", "--help"]));
    for heading in [
        "Instance preset:",
        "Plant:",
        "Envelope:",
        "Gains:",
        "Uncertainty: angle noise and torque delay:",
        "Numerics:",
        "Backend:",
        "Re-run an instance of a sweep:",
        "Output:",
        "Figures:",
    ] {
        assert!(sim.contains(heading), "no `{heading}` section:\n{sim}");
    }
    let section = |name: &str| -> String {
        let from = sim.find(name).unwrap();
        let rest = &sim[from + name.len()..];
        rest[..rest.find("\n\n").unwrap_or(rest.len())].to_string()
    };
    assert!(section("Plant:").contains("--ei") && !section("Plant:").contains("--figure-width"));
    assert!(
        section("Figures:").contains("--figure-width") && section("Figures:").contains("--plot")
    );
    assert!(section("Gains:").contains("--k1"));
    assert!(
        sim.contains("the default: exact modal propagation"),
        "the kernel tier's default scheme is modal:\n{sim}"
    );
    let check = stdout(&ok(&["check", "--help"]));
    assert!(!check.contains("--figure-width"), "{check}");
    for cmd in ["run", "plot", "paper", "search", "falsify"] {
        let h = stdout(&ok(&[cmd, "--help"]));
        assert!(h.contains("--figure-width"), "{cmd} draws figures:\n{h}");
    }
}

// ---------------------------------------------------------------------------------------------
// modes
// ---------------------------------------------------------------------------------------------

/// Parses `modes --csv` output: (mode, analytic, fem) per row, after checking the header.
fn modes_csv(args: &[&str]) -> Vec<(usize, f64, f64)> {
    let o = ok(args);
    let text = stdout(&o);
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with("mode,analytic_rad_s,fem_rad_s"),
        "header {header}"
    );
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn modes_csv_rows_and_count() {
    let rows = modes_csv(&["modes", "--plant", "table1", "--csv"]);
    assert_eq!(rows.len(), 5, "5 modes by default");
    assert_eq!(
        rows.iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![1, 2, 3, 4, 5]
    );
    assert!(
        rows.windows(2).all(|w| w[1].1 > w[0].1 && w[0].1 > 0.0),
        "ascending, positive"
    );
    let three = modes_csv(&["modes", "--plant", "table1", "--csv", "--count", "3"]);
    assert_eq!(three.len(), 3);
    // The analytic roots do not depend on the count.
    for k in 0..3 {
        assert_eq!(three[k].1, rows[k].1);
    }
    // The UND plant through explicit overrides.
    let und = modes_csv(&["modes", "--l", "6", "--ei", "144", "--ih", "320", "--csv"]);
    assert_eq!(und.len(), 5);
    let und_preset = modes_csv(&["modes", "--plant", "und", "--csv"]);
    assert_eq!(und, und_preset, "--l 6 --ei 144 --ih 320 is the UND plant");
    // A human-readable table without --csv.
    assert!(stdout(&ok(&["modes"])).contains("analytic"));
}

/// With enough elements (80 Hermite elements: mode 5's FEM error is then ~7e-7,
/// tests/frequencies.rs) the analytic and FEM columns agree to 1e-6.
#[test]
fn modes_analytic_and_fem_agree_with_enough_elements() {
    for args in [
        vec!["modes", "--plant", "table1", "--csv", "--elements", "80"],
        vec![
            "modes",
            "--l",
            "6",
            "--ei",
            "144",
            "--ih",
            "320",
            "--csv",
            "--elements",
            "80",
        ],
    ] {
        for (k, a, f) in modes_csv(&args) {
            assert!(
                ((f - a) / a).abs() < 1e-6,
                "{args:?} mode {k}: analytic {a} fem {f}"
            );
        }
    }
}

/// The default output: analytic and FEM agree to 1e-6 relative, as `modes --help` promises
/// ("default: enough for 1e-6 relative on the listed modes").
///
/// Regression check: this failed on the skeleton (commit b1f46ef), whose default element count
/// `6 * count + 8` (38 for 5 modes, 26 for 3) was far too small for the cubic element's O(h^4)
/// error: measured rel errors for table1 at that default were 1.3e-6 (mode 3), 4.8e-6 (mode 4),
/// 1.3e-5 (mode 5), and 5.8e-6 on UND mode 3 with --count 3 (tests/frequencies.rs: 73 elements
/// are needed for mode 5). The default is now `max(15 * count, 16)` in src/main.rs.
#[test]
fn modes_default_elements_give_1e6_agreement() {
    let mut bad = Vec::new();
    for args in [
        vec!["modes", "--plant", "table1", "--csv"],
        vec!["modes", "--plant", "table1", "--csv", "--count", "3"],
        vec!["modes", "--l", "6", "--ei", "144", "--ih", "320", "--csv"],
        vec![
            "modes", "--l", "6", "--ei", "144", "--ih", "320", "--csv", "--count", "3",
        ],
    ] {
        for (k, a, f) in modes_csv(&args) {
            let rel = ((f - a) / a).abs();
            if !(rel < 1e-6) {
                bad.push(format!("{} mode {k}: rel {rel:.2e}", args[1..].join(" ")));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "default FEM elements miss 1e-6: {}",
        bad.join("; ")
    );
}

/// Limits of DESIGN.md §1 through the CLI, against literature values (independent of the code):
/// Ih -> inf gives the clamped-free beam, b l = 1.87510, 4.69409, 7.85476; Ih = 0, r = 0 the
/// pinned-free beam, b l = 3.9266, 7.0686, 10.2102; omega = (b l)^2 sqrt(EI / (rho_m l^4)).
#[test]
fn modes_limits_match_literature() {
    let c = (120.0f64 / (20.0 * 5f64.powi(4))).sqrt();
    // Literature values to 5 (4) decimals: half a unit in the last place on b l is 2.7e-6 (1.3e-5)
    // relative, twice that on (b l)^2; the hub at 1e12 kg m^2 shifts frequencies by < 3e-9.
    let cases: [(&[&str], [f64; 3], f64); 2] = [
        (&["--ih", "1e12"], [1.87510, 4.69409, 7.85476], 1e-5),
        (&["--ih", "0", "--r", "0"], [3.9266, 7.0686, 10.2102], 3e-5),
    ];
    for (extra, bl, tol) in cases {
        let mut args = vec!["modes", "--plant", "table1", "--csv", "--count", "3"];
        args.extend_from_slice(extra);
        let rows = modes_csv(&args);
        for (k, &b) in bl.iter().enumerate() {
            let want = b * b * c;
            let got = rows[k].1;
            assert!(
                ((got - want) / want).abs() < tol,
                "{extra:?} mode {}: {got} vs {want}",
                k + 1
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// simulate
// ---------------------------------------------------------------------------------------------

const METRIC_COLUMNS: [&str; 13] = [
    "max_e_over_rho",
    "first_violation_s",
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
    "diverged",
];

fn simulate(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["simulate", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    ok(&args)
}

#[test]
fn simulate_writes_trajectory_and_metrics() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ppc"); // created by simulate
    simulate(&dir, &["--case", "1", "--law", "ppc", "--horizon", "20"]);
    let (h, rows) = read_csv(&dir.join("trajectory.csv"));
    assert_eq!(
        h.join(","),
        "t,theta,omega,e,rho,w_tip,tau,f",
        "trajectory header"
    );
    let m = metrics(&dir);
    let (mh, _) = read_csv(&dir.join("metrics.csv"));
    for c in METRIC_COLUMNS {
        assert!(
            mh.iter().any(|x| x == c),
            "metrics.csv lacks column {c}: {mh:?}"
        );
    }
    assert_eq!(
        m["first_violation_s"], "",
        "ppc stays inside: first_violation_s empty"
    );
    assert_eq!(m["diverged"], "0");
    assert_eq!(m["clamped_steps"], "0");
    assert!(num(&m, "max_e_over_rho") < 1.0);

    // Sample rate: rows spaced by the default 0.1 s (the step is put on the decimated grid,
    // round(0.1 / dt) steps per row: within dt/2 of 0.1), first row at t = 0, at rest, e = -0.5.
    let dt = num(&m, "dt_s");
    assert!(dt > 0.0 && dt < 0.01);
    let t: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(t[0], 0.0);
    let first: Vec<f64> = rows[0].iter().map(|x| x.parse().unwrap()).collect();
    assert_eq!(first[1], 0.0, "theta(0) = 0");
    assert_eq!(first[3], -0.5, "e(0) = -theta_d");
    for w in t.windows(2) {
        // The CSV writes 10 significant digits: its rounding (1e-9 relative of t <= 20) is added.
        assert!(
            (w[1] - w[0] - 0.1).abs() <= 0.5 * dt + 1e-8,
            "row spacing {}",
            w[1] - w[0]
        );
    }
    assert!(
        *t.last().unwrap() <= 20.0 + 1e-8 && *t.last().unwrap() > 20.0 - 0.1 - dt,
        "last row {}",
        t.last().unwrap()
    );
    // Every field parses as a finite number.
    for r in &rows {
        assert_eq!(r.len(), 8);
        assert!(
            r.iter()
                .all(|x| x.parse::<f64>().map(f64::is_finite).unwrap_or(false)),
            "{r:?}"
        );
    }
}

#[test]
fn simulate_pid_reports_the_violation() {
    // PID under case 1 leaves the envelope at ~23.7 s (truth tier; tests/truth.rs); 30 s suffices.
    let tmp = tempfile::tempdir().unwrap();
    simulate(
        tmp.path(),
        &["--case", "1", "--law", "pid", "--horizon", "30"],
    );
    let m = metrics(tmp.path());
    assert!(
        !m["first_violation_s"].is_empty(),
        "pid leaves the envelope"
    );
    let fv = num(&m, "first_violation_s");
    assert!((20.0..30.0).contains(&fv), "first violation {fv}");
    assert!(num(&m, "violation_time_s") > 0.0);
    assert!(num(&m, "max_e_over_rho") >= 1.0);
}

/// Issue 27, item 1: `simulate --plot` draws the run's figure (before, only `--from` drew): the
/// first violation (PID, case 1: 23.7 s, as `simulate_pid_reports_the_violation`) marked, the
/// e/ρ panel, the tier and the gains with units in the title.
#[test]
fn simulate_plot_draws_the_trajectory_figure_with_the_first_violation_marked() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pid");
    simulate(
        &dir,
        &["--case", "1", "--law", "pid", "--horizon", "30", "--plot"],
    );
    let fv = num(&metrics(&dir), "first_violation_s");
    let svg = std::fs::read_to_string(dir.join("plots").join("trajectory.svg")).unwrap();
    // The figure's label rounds to 4 significant digits (`plot::fmt_tick`).
    let tv = format!("{:.2}", fv);
    for text in [
        format!("leaves the envelope at t = {tv} s"),
        format!("first violation, t = {tv} s"),
        "truth tier (Hermite FEM + RK4, cpu, f64)".to_string(),
        "e(t)/ρ(t)".to_string(),
        "kp = 25 N m/rad".to_string(),
        "no torque delay; no angle noise".to_string(),
    ] {
        assert!(svg.contains(&text), "trajectory.svg lacks `{text}`");
    }
    assert!(dir.join("plots").join("trajectory.png").exists());
    // Without --plot, no figure.
    let plain = tmp.path().join("plain");
    simulate(&plain, &["--horizon", "5"]);
    assert!(!plain.join("plots").exists());
}

/// A two-instance sweep (k1 = 20, 25; case 1 gains, 5 s) run on the CPU backend into `dir`.
fn small_sweep(dir: &Path) {
    let file = dir.with_extension("toml");
    std::fs::write(
        &file,
        "[sweep]\nname = \"two\"\n[base]\ncase = 1\nlaw = \"ppc\"\n[numerics]\nhorizon_s = 5.0\n[axes]\n\"law.k1\" = [20.0, 25.0]\n",
    )
    .unwrap();
    ok(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
}

/// Issue 27, item 8: `simulate --from DIR --instance ID --torque-delay-s 0.3` ignored the override
/// and said "reproduces the sweep's row exactly". It is a what-if: applied, the changed values
/// listed (on screen, in metrics.csv, in the figure's title), no claim of reproduction.
#[test]
fn simulate_from_with_overrides_is_a_what_if_naming_what_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep");
    small_sweep(&sweep);
    let out = tmp.path().join("whatif");
    let o = ok(&[
        "simulate",
        "--from",
        sweep.to_str().unwrap(),
        "--instance",
        "1",
        "--tier",
        "kernel",
        "--backend",
        "cpu",
        "--torque-delay-s",
        "0.3",
        "--k1",
        "25",
        "--horizon",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    let said = stdout(&o);
    assert!(!said.contains("reproduces"), "{said}");
    // k1 = 25 is instance 1's own value: not a change.
    assert!(
        said.contains("what-if: 2 values changed from the sweep's instance: und.torque_delay_s 0 -> 0.3; numerics.horizon_s 5 -> 4"),
        "{said}"
    );
    let m = metrics(&out);
    assert_eq!(num(&m, "und.torque_delay_s"), 0.3);
    assert_eq!(num(&m, "law.k1"), 25.0);
    assert!(
        m["what_if"].contains("und.torque_delay_s 0 -> 0.3"),
        "{m:?}"
    );
    // The horizon is 4 s: the last sample within one sample interval of it (with the delay the
    // step, 0.04 s, puts samples every 0.12 s).
    let (_, rows) = read_csv(&out.join("trajectory.csv"));
    let t_end: f64 = rows.last().unwrap()[0].parse().unwrap();
    assert!(
        (3.8..=4.0 + 1e-9).contains(&t_end),
        "last sample at {t_end} s"
    );
    let svg = std::fs::read_to_string(out.join("plots").join("trajectory.svg")).unwrap();
    assert!(
        svg.contains("instance 1, what-if: und.torque_delay_s 0 -"),
        "no what-if in the title"
    );
    assert!(svg.contains("torque delay 0.3 s"));
    // The same run without overrides is a reproduction, and says so.
    let same = tmp.path().join("same");
    let said = stdout(&ok(&[
        "simulate",
        "--from",
        sweep.to_str().unwrap(),
        "--instance",
        "1",
        "--tier",
        "kernel",
        "--out",
        same.to_str().unwrap(),
    ]));
    assert!(
        said.contains("reproduces the sweep's row exactly"),
        "{said}"
    );
    assert_eq!(metrics(&same)["what_if"], "");
    // A preset flag would replace the sweep's instance: refused, naming it.
    let o = run(&[
        "simulate",
        "--from",
        sweep.to_str().unwrap(),
        "--instance",
        "1",
        "--law",
        "pid",
        "--out",
        tmp.path().join("pid").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--law with --from"), "{}", stderr(&o));

    // Issue 27, item 9: on the truth tier, the context columns of a plain `simulate`.
    let truth = tmp.path().join("truth");
    ok(&[
        "simulate",
        "--from",
        sweep.to_str().unwrap(),
        "--instance",
        "0",
        "--tier",
        "truth",
        "--out",
        truth.to_str().unwrap(),
    ]);
    let plain = tmp.path().join("plain");
    simulate(&plain, &["--horizon", "5"]);
    let (from_cols, _) = read_csv(&truth.join("metrics.csv"));
    let (plain_cols, _) = read_csv(&plain.join("metrics.csv"));
    for c in &plain_cols {
        assert!(from_cols.contains(c), "--from --tier truth lacks `{c}`");
    }
    for c in ["truth_tol", "substeps", "min_substep_s", "steps"] {
        assert!(num(&metrics(&truth), c) > 0.0, "{c}");
    }
}

#[test]
fn simulate_kernel_cpu_agrees_with_truth() {
    // 40 s: tip_min_m (first big swing) and max |e|/rho occur well before (same values at 200 s).
    let tmp = tempfile::tempdir().unwrap();
    let (tdir, kdir) = (tmp.path().join("truth"), tmp.path().join("kernel"));
    simulate(&tdir, &["--case", "1", "--horizon", "40"]);
    simulate(
        &kdir,
        &[
            "--case",
            "1",
            "--horizon",
            "40",
            "--tier",
            "kernel",
            "--backend",
            "cpu",
        ],
    );
    let (mt, mk) = (metrics(&tdir), metrics(&kdir));
    assert_eq!(mk["tier"], "kernel");
    assert_eq!(mk["backend"], "cpu");
    for c in ["tip_min_m", "max_e_over_rho"] {
        let (a, b) = (num(&mt, c), num(&mk, c));
        // "A few percent": the kernel's O(h^2) error at the default 16 nodes is 0.5% on tip_min_m
        // and 0.02% on max_e_over_rho (docs/convergence.md); 3% bound.
        assert!(((b - a) / a).abs() < 0.03, "{c}: truth {a} kernel {b}");
    }
    let (_, rows) = read_csv(&kdir.join("trajectory.csv"));
    assert!(rows.len() > 300, "kernel trajectory written");
}

// ---------------------------------------------------------------------------------------------
// refusals
// ---------------------------------------------------------------------------------------------

fn refused(extra: &[&str]) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let mut args = vec![
        "simulate",
        "--out",
        tmp.path().to_str().unwrap(),
        "--horizon",
        "1",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(!o.status.success(), "flexsweep {args:?} must be refused");
    assert!(
        !tmp.path().join("metrics.csv").exists(),
        "{extra:?}: nothing written"
    );
    stderr(&o)
}

#[test]
fn bad_values_are_refused_naming_the_field() {
    for (args, field) in [
        (vec!["--l=-1"], "plant.l"),
        (vec!["--rho-inf", "0.7"], "envelope.rho_inf"),
        (vec!["--theta-d", "0.7"], "envelope.theta_d"),
        (vec!["--dt", "0"], "numerics.dt"),
        (vec!["--dt=-1"], "numerics.dt"),
        (vec!["--elements", "1"], "numerics.elements"),
    ] {
        let err = refused(&args);
        assert!(
            err.contains(field),
            "{args:?}: stderr does not name {field}: {err}"
        );
    }
    // The FD scheme has a stability limit (the modal one propagates every mode exactly: none).
    let err = refused(&["--tier", "kernel", "--scheme", "fd", "--dt", "1"]);
    assert!(
        err.contains("dt") && err.contains("stable"),
        "unstable step: {err}"
    );
}

/// The brief's spelling `--l -1` / `--dt -1` (a space, not `=`): the value must reach validation
/// and be refused naming the field.
///
/// Regression: clap used to take `-1` for an unknown short flag ("unexpected argument '-1'"), so
/// the message never named the field and `--theta-d -0.3` could not be given at all; the numeric
/// options now allow negative numbers.
#[test]
fn negative_values_with_a_space_reach_validation() {
    let mut bad = Vec::new();
    for (args, field) in [
        (vec!["--l", "-1"], "plant.l"),
        (vec!["--dt", "-1"], "numerics.dt"),
    ] {
        let err = refused(&args);
        if !err.contains(field) {
            bad.push(format!("{args:?}: {}", err.lines().next().unwrap_or("")));
        }
    }
    // A valid negative set point must be accepted.
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&[
        "simulate",
        "--out",
        tmp.path().to_str().unwrap(),
        "--horizon",
        "1",
        "--theta-d",
        "-0.3",
    ]);
    if !o.status.success() {
        bad.push(format!(
            "--theta-d -0.3 refused: {}",
            stderr(&o).lines().next().unwrap_or("")
        ));
    }
    assert!(
        bad.is_empty(),
        "negative numbers are not parsed as values: {}",
        bad.join("; ")
    );
}

/// `auto` chooses by expected speed: a software adapter (device type `Cpu`, e.g. lavapipe) is not
/// preferred over the CPU backend, and what was chosen and why is said on screen.
#[test]
fn auto_does_not_prefer_a_software_adapter() {
    let devices = stdout(&ok(&["devices"]));
    let adapters: Vec<&str> = devices.lines().filter(|l| l.starts_with('[')).collect();
    let only_software = adapters.iter().all(|l| l.trim_end().ends_with(", Cpu)"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("k");
    let o = ok(&[
        "simulate",
        "--tier",
        "kernel",
        "--horizon",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    if only_software {
        assert!(
            err.contains("backend: cpu"),
            "auto with only a software adapter (or none) must run on the CPU backend:\n{err}"
        );
        if !adapters.is_empty() {
            assert!(
                err.contains("software renderer"),
                "auto must say why it did not take the software adapter:\n{err}"
            );
        }
    } else {
        assert!(
            err.contains("backend: gpu") && err.contains("hardware adapter"),
            "auto with a hardware adapter must take it and say so:\n{err}"
        );
    }
    // Asked for explicitly, the software adapter still runs.
    if !adapters.is_empty() && only_software {
        let o = ok(&[
            "simulate",
            "--tier",
            "kernel",
            "--horizon",
            "2",
            "--backend",
            "gpu",
            "--out",
            dir.path().join("g").to_str().unwrap(),
        ]);
        assert!(stderr(&o).contains("backend: gpu"), "{}", stderr(&o));
    }
}
