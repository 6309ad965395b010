//! Inputs of the second hostile round (issue 24, items 9-13 and 23-26): each ends in a correct
//! result or a clear error naming what is at fault (exit status 1), never a panic (101), a silent
//! wrong value or a number that breaks a documented rule.

use std::path::Path;
use std::process::Command;

/// Runs flexsweep with `args`: (exit status, stdout, stderr).
fn flexsweep(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

/// The column `name` of every row of the CSV file `path`.
fn column(path: &Path, name: &str) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().to_string())
        .collect()
}

#[test]
fn max_e_over_rho_just_below_one_is_not_printed_as_one() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s");
    let (code, stdout, stderr) = flexsweep(&[
        "simulate",
        "--tier",
        "kernel",
        "--backend",
        "cpu",
        "--beta",
        "1",
        "--horizon",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let csv = out.join("metrics.csv");
    assert_eq!(column(&csv, "first_violation_s"), [""]);
    let printed = &column(&csv, "max_e_over_rho")[0];
    assert_eq!(
        printed, "9.9999999999e-1",
        "a value below 1 printed as {printed}"
    );
    assert!(stdout.contains("max |e|/rho = 0.9999 "), "{stdout}");
}

/// A sweep whose step makes f32(steps) * f32(dt) land one ulp past the 10 s horizon.
const F32_PAST_THE_HORIZON: &str = r#"
[sweep]
name = "f32_horizon"
[base]
case = 1
law = "pid"
[numerics]
horizon_s = 10.0
dt = 0.00945179584120983
[random]
samples = 4
"plant.l" = { uniform = [4.0, 6.0] }
"#;

#[test]
fn f32_settling_time_does_not_exceed_the_horizon() {
    let d = tempfile::tempdir().unwrap();
    let sweep = d.path().join("s.toml");
    std::fs::write(&sweep, F32_PAST_THE_HORIZON).unwrap();
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--precision",
        "f32",
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let csv = out.join("metrics.csv");
    assert_eq!(
        column(&csv, "settled"),
        ["0"; 4],
        "PID does not settle in 10 s"
    );
    for t in column(&csv, "settling_time_s") {
        assert_eq!(
            t, "1.0000000000e1",
            "an unsettled run's settling time is the horizon"
        );
    }
}

#[test]
fn conform_refuses_a_zero_negative_or_nan_horizon() {
    for (h, named) in [("0", "0"), ("-1", "-1"), ("nan", "NaN"), ("inf", "inf")] {
        let (code, stdout, stderr) = flexsweep(&["conform", "--instances", "1", "--horizon", h]);
        assert_eq!(code, Some(1), "--horizon {h}: {stdout}{stderr}");
        assert!(
            stderr.contains(&format!("--horizon {named}:")),
            "{h}: {stderr}"
        );
        assert!(
            stderr.contains("must be a finite number of seconds > 0"),
            "{stderr}"
        );
        assert!(
            !stdout.contains("conformance:"),
            "no verdict for {h}: {stdout}"
        );
    }
}

/// Writes `text` to `name` in `dir`; its path as a string.
fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// A tiny falsification over `box_` (8 instance-runs of a 1 s horizon, no Monte Carlo).
fn falsify_file(base: &str, box_: &str) -> String {
    format!(
        "[falsify]\nbudget = 8\npopulation = 4\nmc_factor = 0\n[base]\ncase = 1\n{base}\n\
         [box]\n{box_}\n[numerics]\nhorizon_s = 1.0\n"
    )
}

#[test]
fn falsify_seed_box_evaluates_only_seeds_inside_it() {
    let d = tempfile::tempdir().unwrap();
    let spec = falsify_file(
        "",
        "\"und.noise_seed\" = [0.5, 10.5]\n\"und.noise_random_std\" = [0.0, 0.001]",
    );
    let f = write(d.path(), "f.toml", &spec);
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&[
        "falsify",
        &f,
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let seeds = column(&out.join("evaluations.csv"), "und.noise_seed");
    assert!(!seeds.is_empty());
    for s in seeds {
        let s: u32 = s.parse().unwrap();
        assert!((1..=10).contains(&s), "seed {s} outside [0.5, 10.5]");
    }
    let none = write(
        d.path(),
        "g.toml",
        &falsify_file("", "\"und.noise_seed\" = [0.2, 0.8]"),
    );
    let (code, _, stderr) = flexsweep(&["falsify", &none, "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("g.toml:9: key `box.und.noise_seed`: [0.2, 0.8] holds no integer seed"),
        "{stderr}"
    );
}

#[test]
fn a_sample_interval_below_the_step_is_recorded_as_the_step() {
    let d = tempfile::tempdir().unwrap();
    let sweep = write(
        d.path(),
        "s.toml",
        "[sweep]\nname = \"dense\"\ntrajectories = [0]\n[base]\ncase = 1\n\
         [numerics]\nhorizon_s = 1.0\nsample_interval_s = 1e-9\n",
    );
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&[
        "run",
        &sweep,
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let run: toml::Table = std::fs::read_to_string(out.join("run.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let kernel = run["kernel"].as_table().unwrap();
    let (dt, steps) = (
        kernel["dt_s"].as_float().unwrap(),
        kernel["steps"].as_integer().unwrap(),
    );
    assert_eq!(
        kernel["sample_interval_s"].as_float(),
        Some(dt),
        "records what is used"
    );
    let rows = std::fs::read_to_string(out.join("trajectories/instance-0.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows as i64, steps + 2, "a header and every step's sample");
}

#[test]
fn falsify_rel_box_around_a_base_value_is_accepted() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "f.toml",
        &falsify_file("\"plant.l\" = 5.0", "\"plant.l\" = { rel = 0.2 }"),
    );
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&[
        "falsify",
        &f,
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    for l in column(&out.join("evaluations.csv"), "plant.l") {
        let l: f64 = l.parse().unwrap();
        assert!(
            (4.0 - 1e-12..=6.0 + 1e-12).contains(&l),
            "l = {l} outside 5 +- 20 %"
        );
    }
    let range = write(
        d.path(),
        "g.toml",
        &falsify_file("\"plant.l\" = 5.0", "\"plant.l\" = [4.0, 6.0]"),
    );
    let (code, _, stderr) = flexsweep(&["falsify", &range, "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("g.toml:9: key `box.plant.l`: already set in [base]"),
        "{stderr}"
    );
}

#[test]
fn falsify_vertex_error_names_its_location_once() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "f.toml",
        &falsify_file("", "\"envelope.theta_d\" = [0.1, 0.7]"),
    );
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&["falsify", &f, "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert_eq!(stderr.matches("f.toml").count(), 1, "{stderr}");
    assert!(
        stderr.contains("f.toml:9: key `box.envelope.theta_d`"),
        "{stderr}"
    );
}

#[test]
fn search_gain_range_with_log_yes_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "s.toml",
        "[search]\ngenerations = 1\n[gains]\n\"law.k1\" = { range = [1.0, 100.0], log = \"yes\" }\n",
    );
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&["search", &f, "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("s.toml:4: key `gains.law.k1`: expected [min, max] or { range = [min, max], log = true }"), "{stderr}");
    assert!(!out.exists(), "nothing written");
}

#[test]
fn an_instances_section_without_csv_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "s.toml",
        "[sweep]\nname = \"n\"\n[base]\ncase = 1\n[instances]\n",
    );
    let (code, _, stderr) = flexsweep(&["check", &f]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("s.toml:5: no csv: expected csv = \"file.csv\""),
        "{stderr}"
    );
}

#[test]
fn an_instance_csv_with_an_unclosed_quote_is_refused() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "q.csv", "plant.l\n5.0\n\"5.5\n");
    let f = write(
        d.path(),
        "s.toml",
        "[sweep]\nname = \"q\"\n[instances]\ncsv = \"q.csv\"\n",
    );
    let (code, _, stderr) = flexsweep(&["check", &f]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("q.csv:3: a quote (\") that is never closed"),
        "{stderr}"
    );
    // A closed quote is CSV, and stays accepted.
    write(d.path(), "q.csv", "plant.l\n5.0\n\"5.5\"\n");
    let (code, stdout, stderr) = flexsweep(&["check", &f]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
}

/// A tiny search (1 generation of 4 candidates over 2 plants, 2 gains, 1 s horizon) with `extra`
/// sections.
fn search_file(extra: &str) -> String {
    format!(
        "[search]\ngenerations = 1\npopulation = 4\nmap_cells = 2\n[gains]\n\"law.k1\" = [10.0, 30.0]\n\"law.k3\" = [200.0, 300.0]\n\
         [base]\ncase = 1\n[uncertainty]\nsamples = 2\nverify_samples = 1\n\
         \"plant.l\" = {{ uniform = [4.5, 5.5] }}\n[numerics]\nhorizon_s = 1.0\n{extra}"
    )
}

#[test]
fn search_objective_weight_of_1e308_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "s.toml",
        &search_file("[objective]\nsettling_time_s = 1e308\n"),
    );
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&["search", &f, "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr
            .contains("s.toml:17: key `objective.settling_time_s`: expected a weight in [0, 1e12]"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written");
}

#[test]
fn search_files_hold_no_inf_for_extreme_weights_and_limits() {
    let d = tempfile::tempdir().unwrap();
    let extra = "[objective]\nsettling_time_s = 1e12\neffort_tau_n2m2s = 1e12\n\
                 [constraints]\ntau_max_nm = 1e-308\n";
    let f = write(d.path(), "s.toml", &search_file(extra));
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&[
        "search",
        &f,
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    for csv in ["candidates.csv", "feasible_region.csv", "pareto.csv"] {
        let text = std::fs::read_to_string(out.join(csv)).unwrap();
        assert!(
            !text.to_lowercase().contains("inf") && !text.contains("NaN"),
            "{csv}:\n{text}"
        );
    }
    for v in column(&out.join("candidates.csv"), "violation") {
        assert!(v.parse::<f64>().unwrap().is_finite(), "violation {v}");
    }
}

#[cfg(target_os = "linux")]
#[test]
fn simulate_on_a_full_disk_names_the_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s");
    let o = out.to_str().unwrap();
    let args = [
        "simulate",
        "--tier",
        "kernel",
        "--backend",
        "cpu",
        "--horizon",
        "1",
        "--out",
        o,
    ];
    assert_eq!(flexsweep(&args).0, Some(0));
    // The temporary file simulate writes first, on a device that is always full.
    std::os::unix::fs::symlink("/dev/full", out.join("trajectory.csv.tmp")).unwrap();
    let (code, _, stderr) = flexsweep(&args);
    assert_eq!(code, Some(1), "{stderr}");
    let named = format!(
        "cannot write {}: No space left on device",
        out.join("trajectory.csv").display()
    );
    assert!(stderr.contains(&named), "{stderr}");
}

#[test]
fn a_sweep_name_with_escape_codes_is_refused_not_echoed() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "s.toml",
        "[sweep]\nname = \"red\\u001b[31m\\nheading\"\n[base]\ncase = 1\n",
    );
    let (code, stdout, stderr) = flexsweep(&["check", &f]);
    assert_eq!(code, Some(1), "{stdout}{stderr}");
    assert!(
        !stderr.contains('\u{1b}') && !stdout.contains('\u{1b}'),
        "raw escape echoed: {stderr:?}"
    );
    assert!(
        stderr.contains(
            "s.toml:2: key `sweep.name`: \"red\\u{1b}[31m\\nheading\" holds control characters"
        ),
        "{stderr}"
    );
    for (section, extra) in [
        ("search", "[gains]\n\"law.k1\" = [1.0, 2.0]\n"),
        ("falsify", "[box]\n\"plant.l\" = { rel = 0.2 }\n"),
    ] {
        let f = write(
            d.path(),
            "t.toml",
            &format!("[{section}]\nname = \"a\\tb\"\n{extra}"),
        );
        let out = d.path().join(section);
        let (code, _, stderr) = flexsweep(&[section, &f, "--out", out.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains(&format!(
                "t.toml:2: key `{section}.name`: \"a\\tb\" holds control characters"
            )),
            "{stderr}"
        );
    }
}

#[test]
fn a_step_count_error_names_the_key_that_sets_the_step_compactly() {
    let d = tempfile::tempdir().unwrap();
    // (A torque delay, however short, no longer sets the kernel's step: issue 23.)
    {
        let (key, value, extra) = (
            "und.noise_random_interval_s",
            "1e-300",
            "\"und.noise_random_std\" = 0.001\n",
        );
        let f = write(
            d.path(),
            "s.toml",
            &format!("[sweep]\nname = \"x\"\n[base]\ncase = 1\n{extra}\"{key}\" = {value}\n"),
        );
        let (code, _, stderr) = flexsweep(&["check", &f]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains(&format!("the step is set by {key}")),
            "{key}: {stderr}"
        );
        assert!(
            !stderr.contains("key `numerics.dt`"),
            "{key}: blames numerics.dt: {stderr}"
        );
        assert!(stderr.contains("steps of "), "{stderr}");
        assert!(
            !stderr.contains("0000000000"),
            "{key}: a 300-digit number: {stderr}"
        );
    }
    let out = d.path().join("o");
    let (code, _, stderr) = flexsweep(&[
        "simulate",
        "--tier",
        "kernel",
        "--torque-delay-s",
        "1e-300",
        "--horizon",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    // Both tiers run a 1e-300 s delay at the undelayed step (issue 23; the truth tier used to put
    // it on its grid and refuse it as 1e300 steps).
    assert_eq!(code, Some(0), "{stderr}");
    let (code, _, stderr) = flexsweep(&[
        "simulate",
        "--torque-delay-s",
        "1e-300",
        "--horizon",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn a_huge_uniform_range_is_refused_without_300_digit_numbers() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "u.toml",
        "[sweep]\nname = \"u\"\n[random]\nsamples = 2\n\"und.noise_sine_amp\" = { uniform = [-1e308, 1e308] }\n",
    );
    let (code, _, stderr) = flexsweep(&["check", &f]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("got min = -1e308, max = 1e308"), "{stderr}");
}
