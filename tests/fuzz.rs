//! Fuzzing (issue 12): random sweep files, `[instances]` CSV lists and `simulate` command lines,
//! each run through the real binary. The property: a clear error (exit status 1, or 2 for a
//! command line that does not parse, with a message that starts with `error: `) or a valid run (exit status 0, every number in every CSV it wrote
//! finite); never a panic (101), an abort (134), a signal, or a run past its time limit.
//!
//! Brief in CI: `FLEXSWEEP_FUZZ_CASES` cases per property (default 12); `FLEXSWEEP_FUZZ_SHOW=1`
//! prints each run's exit status and first line of stderr (with `-- --nocapture`). Longer on demand, e.g.
//! `FLEXSWEEP_FUZZ_CASES=500 cargo test --release --test fuzz`. proptest shrinks a failing case to
//! a small one and prints it.
//!
//! The generators draw from the real vocabulary (every sweep key, every `simulate` flag) with
//! values that are plausible, extreme (1e±300, 0, negative), of the wrong type or not numbers at
//! all. Horizons stay at a few seconds and sample counts small, so that a valid run is short and a
//! slow one means a hang, not a long sweep.

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Wall-clock limit of one run, s: every valid run here takes well under a second of kernel time.
const RUN_LIMIT_S: u64 = 60;

fn cases() -> u32 {
    std::env::var("FLEXSWEEP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12)
}

/// Runs the binary with `args`; Err if it ran past [`RUN_LIMIT_S`] (it is then killed).
fn run(args: &[String]) -> Result<(Option<i32>, String), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let started = Instant::now();
    loop {
        if let Some(_status) = child.try_wait().map_err(|e| e.to_string())? {
            let out = child.wait_with_output().map_err(|e| e.to_string())?;
            return Ok((
                out.status.code(),
                String::from_utf8_lossy(&out.stderr).to_string(),
            ));
        }
        if started.elapsed() > Duration::from_secs(RUN_LIMIT_S) {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("still running after {RUN_LIMIT_S} s: {args:?}"));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Every CSV under `dir`: each cell that is not text must be a finite number.
fn csv_cells_finite(dir: &Path) -> Result<(), String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let path = e.path();
        if path.is_dir() {
            csv_cells_finite(&path)?;
        } else if path.extension().is_some_and(|x| x == "csv") {
            let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
            for (i, line) in text.lines().enumerate().skip(1) {
                for cell in line.split(',') {
                    let c = cell.trim().to_ascii_lowercase();
                    if c.contains("nan") || c.contains("inf") {
                        return Err(format!(
                            "{}: line {}: non-finite cell `{cell}`",
                            path.display(),
                            i + 1
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Runs `property` on `cases()` draws of `strategy` (no failure file: a failing case is printed).
fn check<S: Strategy>(strategy: S, property: impl Fn(S::Value) -> Result<(), TestCaseError>) {
    let mut runner = proptest::test_runner::TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    runner.run(&strategy, property).unwrap();
}

/// `flexsweep run FILE --out DIR --backend cpu` as arguments.
fn run_args(file: &Path, out: &Path) -> Vec<String> {
    [
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]
    .map(String::from)
    .to_vec()
}

/// The property itself, for one run.
fn clear_error_or_valid_run(args: &[String], out: &Path) -> Result<(), TestCaseError> {
    let (code, err) = run(args).map_err(TestCaseError::fail)?;
    if std::env::var("FLEXSWEEP_FUZZ_SHOW").is_ok() {
        eprintln!("exit {code:?}: {}", err.lines().next().unwrap_or(""));
    }
    match code {
        Some(0) => csv_cells_finite(out).map_err(|e| TestCaseError::fail(format!("{args:?}: {e}"))),
        // 1: refused input; 2: a command line clap could not parse (its usage error).
        Some(1) | Some(2) => {
            prop_assert!(
                err.starts_with("error: "),
                "{args:?}: exit {code:?} without a clear message: {err}"
            );
            Ok(())
        }
        other => Err(TestCaseError::fail(format!(
            "{args:?}: exit {other:?} (panic, abort or signal): {err}"
        ))),
    }
}

/// What a parameter holds, for drawing values that are mostly plausible.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// A real of this typical size (its default or the paper's value).
    Real(f64),
    /// An integer in this range.
    Int(i64, i64),
    /// One of these words.
    Choice(&'static [&'static str]),
}

/// Sweep keys with their `simulate` flag (None where there is none) and kind.
const PARAMS: &[(&str, Option<&str>, Kind)] = &[
    ("plant.l", Some("--l"), Kind::Real(5.0)),
    ("plant.r", Some("--r"), Kind::Real(0.5)),
    ("plant.ei", Some("--ei"), Kind::Real(120.0)),
    ("plant.rho_m", Some("--rho-m"), Kind::Real(20.0)),
    ("plant.ih", Some("--ih"), Kind::Real(400.0)),
    ("envelope.rho_0", Some("--rho-0"), Kind::Real(1.0)),
    ("envelope.rho_inf", Some("--rho-inf"), Kind::Real(0.02)),
    ("envelope.beta", Some("--beta"), Kind::Real(0.05)),
    ("envelope.theta_d", Some("--theta-d"), Kind::Real(0.5)),
    ("law.k1", Some("--k1"), Kind::Real(20.0)),
    ("law.k2", Some("--k2"), Kind::Real(0.1)),
    ("law.k3", Some("--k3"), Kind::Real(250.0)),
    ("law.k4", Some("--k4"), Kind::Real(1.0)),
    ("law.kp", Some("--kp"), Kind::Real(25.0)),
    ("law.kd", Some("--kd"), Kind::Real(115.0)),
    ("law.ki", Some("--ki"), Kind::Real(0.5)),
    (
        "und.noise_sine_amp",
        Some("--noise-sine-amp"),
        Kind::Real(0.001),
    ),
    (
        "und.noise_sine_freq",
        Some("--noise-sine-freq"),
        Kind::Real(0.1),
    ),
    (
        "und.noise_random_std",
        Some("--noise-random-std"),
        Kind::Real(0.0005),
    ),
    (
        "und.noise_random_interval_s",
        Some("--noise-random-interval-s"),
        Kind::Real(0.1),
    ),
    ("und.noise_seed", Some("--seed"), Kind::Int(0, 1 << 33)),
    (
        "und.torque_delay_s",
        Some("--torque-delay-s"),
        Kind::Real(0.1),
    ),
    ("und.rate_bias", Some("--rate-bias"), Kind::Real(1e-4)),
    (
        "und.rate_noise_std",
        Some("--rate-noise-std"),
        Kind::Real(1e-4),
    ),
    ("case", Some("--case"), Kind::Int(0, 3)),
    ("law", Some("--law"), Kind::Choice(&["ppc", "pid", "lqr"])),
    ("und", None, Kind::Choice(&["true", "false"])),
    ("plant.nonsense", None, Kind::Real(1.0)),
    ("numerics.dt", Some("--dt"), Kind::Real(0.02)),
    ("numerics.modes", Some("--modes"), Kind::Int(0, 40)),
    (
        "numerics.scheme",
        Some("--scheme"),
        Kind::Choice(&["modal", "fd", "spectral"]),
    ),
    ("numerics.elements", Some("--elements"), Kind::Int(0, 64)),
    (
        "numerics.clamp_delta",
        Some("--clamp-delta"),
        Kind::Real(1e-6),
    ),
    (
        "numerics.settle_tol_rad",
        Some("--settle-tol"),
        Kind::Real(0.01),
    ),
];

/// A value of `kind` as plain text: mostly plausible, sometimes extreme (1e+-300, 0, negative) or
/// not of the kind at all.
fn value(kind: Kind) -> BoxedStrategy<String> {
    let plausible: BoxedStrategy<String> = match kind {
        Kind::Real(typical) => (0.2f64..3.0)
            .prop_map(move |f| format!("{:?}", typical * f))
            .boxed(),
        Kind::Int(lo, hi) => (lo..=hi).prop_map(|i| i.to_string()).boxed(),
        Kind::Choice(words) => prop::sample::select(words).prop_map(String::from).boxed(),
    };
    prop_oneof![
        6 => plausible,
        1 => (-300i32..300).prop_map(|e| format!("1e{e}")),
        1 => (-1e3f64..0.0).prop_map(|x| format!("{x:?}")),
        1 => prop::sample::select(vec!["0", "-0", "nan", "inf", "-inf", "1e999", "abc", "", "5.0.1", "4294967297", "2.5"]).prop_map(String::from),
    ]
    .boxed()
}

/// A value as a TOML literal (quoted where it is not a TOML number or word), sometimes a
/// distribution, a bad distribution or a wrong type.
fn toml_value(kind: Kind) -> BoxedStrategy<String> {
    let as_toml = |v: String| {
        let word = matches!(v.as_str(), "true" | "false" | "nan" | "inf" | "-inf");
        if word
            || (!v.is_empty()
                && v.parse::<f64>().is_ok()
                && !v.contains("inf")
                && !v.contains("nan"))
        {
            v
        } else {
            format!("{v:?}")
        }
    };
    let typical = match kind {
        Kind::Real(t) => t,
        _ => 1.0,
    };
    prop_oneof![
        6 => value(kind).prop_map(as_toml),
        1 => prop::sample::select(vec!["[1, 2]", "{ uniform = [1.0] }", "{ normal = [1.0, -1.0] }", "{ rel_uniform = 0.1 }", "{ rel_uniform = 2.0 }", "{ linspace = [1, 2, 0] }", "{ uniform = [2.0, 1.0] }"]).prop_map(String::from),
        1 => ((0.2f64..1.0), (0.0f64..1.0)).prop_map(move |(a, b)| format!("{{ uniform = [{:?}, {:?}] }}", typical * a, typical * (a + b))),
    ]
    .boxed()
}

fn params(numerics: bool) -> Vec<(&'static str, Option<&'static str>, Kind)> {
    PARAMS
        .iter()
        .filter(|p| p.0.starts_with("numerics.") == numerics)
        .copied()
        .collect()
}

/// A (key, TOML value) pair of `[base]` or `[random]`.
fn entry() -> impl Strategy<Value = (&'static str, String)> {
    prop::sample::select(params(false))
        .prop_flat_map(|(key, _, kind)| (Just(key), toml_value(kind)))
}

/// A `[numerics]` line (the horizon is drawn apart).
fn numerics_entry() -> impl Strategy<Value = String> {
    prop::sample::select(params(true)).prop_flat_map(|(key, _, kind)| {
        toml_value(kind).prop_map(move |v| format!("{} = {v}", key.trim_start_matches("numerics.")))
    })
}

/// A sweep file: a `[base]` of random keys, `[numerics]` with a short horizon, maybe a small
/// `[random]` section, sometimes junk.
fn sweep_file() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(entry(), 0..5),
        prop::collection::vec(entry(), 0..3),
        prop::collection::vec(numerics_entry(), 0..2),
        1u32..12,
        prop::sample::select(vec!["1.0", "1.0", "1.0", "2.5", "0", "-1", "\"x\""]),
        prop::sample::select(vec![
            "",
            "",
            "",
            "junk line",
            "[unknown]\nx = 1",
            "[sweep]\nbatch_size = 0",
        ]),
    )
        .prop_map(|(base, random, numerics, samples, horizon, junk)| {
            let mut s = String::from("[sweep]\nname = \"fuzz\"\nseed = 3\n\n[base]\ncase = 1\n");
            for (k, v) in &base {
                s.push_str(&format!("\"{k}\" = {v}\n"));
            }
            s.push_str(&format!("\n[numerics]\nhorizon_s = {horizon}\n"));
            for line in &numerics {
                s.push_str(&format!("{line}\n"));
            }
            if !random.is_empty() {
                s.push_str(&format!("\n[random]\nsamples = {samples}\n"));
                for (k, v) in &random {
                    s.push_str(&format!("\"{k}\" = {v}\n"));
                }
            }
            s.push_str(&format!("\n{junk}\n"));
            s
        })
}

/// An `[instances]` CSV: a header of known (and sometimes unknown) keys, rows of mostly plausible
/// values with extremes, text and short rows among them.
fn instances_csv() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(prop::sample::select(params(false)), 1..4),
        1usize..6,
        prop::sample::select(vec!["", "\n", "\n\n"]),
    )
        .prop_flat_map(|(cols, rows, tail)| {
            let header = cols.iter().map(|c| c.0).collect::<Vec<_>>().join(",");
            let row: Vec<BoxedStrategy<String>> = cols.iter().map(|c| value(c.2)).collect();
            (
                Just(header),
                prop::collection::vec((row, prop::bool::weighted(0.1)), rows),
                Just(tail),
            )
        })
        .prop_map(|(header, rows, tail)| {
            let mut s = header;
            for (mut cells, short) in rows {
                if short {
                    cells.pop();
                }
                s.push('\n');
                s.push_str(&cells.join(","));
            }
            s.push_str(tail);
            s
        })
}

/// `simulate` flags with values, as `--flag=value` so that a negative value is not read as a flag.
fn simulate_flags() -> impl Strategy<Value = Vec<String>> {
    let flagged: Vec<(&str, Kind)> = PARAMS
        .iter()
        .filter_map(|p| p.1.map(|f| (f, p.2)))
        .collect();
    prop::collection::vec(
        prop::sample::select(flagged)
            .prop_flat_map(|(flag, kind)| value(kind).prop_map(move |v| format!("{flag}={v}"))),
        1..5,
    )
}

#[test]
fn fuzzed_sweep_files_give_a_clear_error_or_a_valid_run() {
    check(sweep_file(), |text| {
        let d = tempfile::tempdir().unwrap();
        let file = d.path().join("fuzz.toml");
        std::fs::write(&file, &text).unwrap();
        let out = d.path().join("out");
        clear_error_or_valid_run(&run_args(&file, &out), &out)
            .map_err(|e| TestCaseError::fail(format!("{e}\n--- sweep file ---\n{text}")))
    });
}

#[test]
fn fuzzed_instance_lists_give_a_clear_error_or_a_valid_run() {
    check(instances_csv(), |csv| {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("list.csv"), &csv).unwrap();
        let file = d.path().join("fuzz.toml");
        std::fs::write(&file, "[sweep]\nname = \"fuzz-csv\"\n\n[base]\ncase = 1\n\n[numerics]\nhorizon_s = 1.0\n\n[instances]\ncsv = \"list.csv\"\n").unwrap();
        let out = d.path().join("out");
        clear_error_or_valid_run(&run_args(&file, &out), &out)
            .map_err(|e| TestCaseError::fail(format!("{e}\n--- list.csv ---\n{csv}")))
    });
}

#[test]
fn fuzzed_simulate_command_lines_give_a_clear_error_or_a_valid_run() {
    check(
        (
            simulate_flags(),
            prop::sample::select(vec!["0.5", "2", "2", "0", "-1", "x"]),
        ),
        |(flags, horizon)| {
            let d = tempfile::tempdir().unwrap();
            let out = d.path().join("out");
            let mut args: Vec<String> = [
                "simulate",
                "--tier",
                "kernel",
                "--backend",
                "cpu",
                "--out",
                out.to_str().unwrap(),
            ]
            .map(String::from)
            .to_vec();
            args.push(format!("--horizon={horizon}"));
            args.extend(flags);
            clear_error_or_valid_run(&args, &out)
        },
    );
}

/// The output check flags what it looks for (a negative control of the property).
#[test]
fn the_output_check_catches_non_finite_cells() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("ok.csv"), "id,x\n0,1.5\n1,-2e-300\n").unwrap();
    assert!(csv_cells_finite(d.path()).is_ok());
    std::fs::create_dir(d.path().join("sub")).unwrap();
    std::fs::write(d.path().join("sub/metrics.csv"), "id,x\n0,1.5\n1,NaN\n").unwrap();
    let err = csv_cells_finite(d.path()).unwrap_err();
    assert!(err.contains("metrics.csv: line 3"), "{err}");
    std::fs::write(d.path().join("sub/metrics.csv"), "id,x\n0,inf\n").unwrap();
    assert!(csv_cells_finite(d.path()).is_err());
}
