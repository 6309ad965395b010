//! Limits a hostile user hits (issue 24, items 14-20): output that cannot be written, sizes
//! that would exhaust memory or time, thread counts, and files that are not regular files. Each
//! ends in a correct result or a clear error naming what is at fault (exit status 1), never a
//! panic (101), an abort (134) or a run that does not end.

use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
}

/// Exit status and stderr of a run of the binary with `args`.
fn flexsweep(args: &[&str]) -> (Option<i32>, String) {
    let o = bin().args(args).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into())
}

/// A two-instance sweep of 1 s in `dir`, and its path.
fn tiny_sweep(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("tiny.toml");
    std::fs::write(
        &p,
        "[sweep]\nname = \"tiny\"\n[numerics]\nhorizon_s = 1.0\n[axes]\n\"law.k1\" = [10.0, 20.0]\n",
    )
    .unwrap();
    p
}

/// `/dev/full` opened for writing: every write fails with "No space left on device".
fn dev_full() -> Option<std::fs::File> {
    std::fs::File::options().write(true).open("/dev/full").ok()
}

#[test]
fn modes_into_a_closed_pipe_exits_quietly() {
    let mut child = bin()
        .args(["modes", "--csv"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader leaves before the first line, as `head -c0` would
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.is_empty(), "a closed pipe is not an error: {stderr}");
}

#[test]
fn devices_into_a_closed_pipe_exits_quietly() {
    let mut child = bin()
        .arg("devices")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn check_and_modes_into_a_full_stdout_exit_1_naming_stdout() {
    let Some(_) = dev_full() else { return };
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let cases = [
        vec!["modes", "--csv"],
        vec!["check", sweep.to_str().unwrap(), "--backend", "cpu"],
    ];
    for args in cases {
        let o = bin()
            .args(&args)
            .stdout(dev_full().unwrap())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("error: cannot write to stdout: No space left on device"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn run_with_a_full_stderr_keeps_its_results_and_exits_1() {
    let Some(full) = dev_full() else { return };
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let out = d.path().join("o");
    let o = bin()
        .args([
            "run",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--backend", "cpu"])
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("2 instances (1 chunks run"), "{stdout}");
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 3, "{metrics}");
}

#[test]
fn bench_and_conform_refuse_more_instances_than_memory_holds() {
    for args in [
        vec!["bench", "--instances", "100000000000", "--backends", "cpu"],
        vec!["conform", "--instances", "100000000000"],
    ] {
        let (code, stderr) = flexsweep(&args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("error: --instances 100000000000 needs ~"),
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains("at most "), "{args:?}: {stderr}");
    }
}

#[test]
fn run_refuses_a_billion_shards() {
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let out = d.path().join("o");
    let (code, stderr) = flexsweep(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "5/1000000000",
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("--shard `5/1000000000`: N must be at most 10000 shards"),
        "{stderr}"
    );
    assert!(!out.join("parts").exists());
}

#[test]
fn merge_of_a_plan_with_a_billion_shards_is_refused_without_listing_them() {
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let shard = d.path().join("s1");
    let (code, stderr) = flexsweep(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        shard.to_str().unwrap(),
        "--shard",
        "1/3",
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let merged = d.path().join("m");
    let m = merged.to_str().unwrap();
    let (code, stderr) = flexsweep(&["merge", shard.to_str().unwrap(), "--out", m]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("missing 2/3, 3/3 (given 1/3)"), "{stderr}");
    // A plan.txt edited (or written by an older version) to name 10^9 shards.
    let plan_path = shard.join("plan.txt");
    let plan = std::fs::read_to_string(&plan_path).unwrap();
    std::fs::write(&plan_path, plan.replace("shard 1/3", "shard 1/1000000000")).unwrap();
    let (code, stderr) = flexsweep(&["merge", shard.to_str().unwrap(), "--out", m]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("shard 1/1000000000: a run has at most 10000 shards"),
        "{stderr}"
    );
}

/// A sweep over an `[instances]` CSV of `rows` rows, the last with `last_ei` as its EI.
fn csv_sweep(dir: &std::path::Path, rows: usize, last_ei: &str) -> std::path::PathBuf {
    let mut csv = String::from("plant.l,plant.ei\n");
    for i in 0..rows - 1 {
        csv.push_str(&format!("{},{}\n", 4.5 + (i % 1000) as f64 * 1e-3, 120));
    }
    csv.push_str(&format!("5.0,{last_ei}\n"));
    std::fs::write(dir.join("plants.csv"), csv).unwrap();
    let p = dir.join("big.toml");
    std::fs::write(
        &p,
        "[numerics]\nhorizon_s = 1.0\n[instances]\ncsv = \"plants.csv\"\n",
    )
    .unwrap();
    p
}

#[test]
fn an_instances_csv_of_100000_rows_is_read_in_linear_time() {
    let d = tempfile::tempdir().unwrap();
    let sweep = csv_sweep(d.path(), 100_000, "abc");
    let t = std::time::Instant::now();
    let (code, stderr) = flexsweep(&["check", sweep.to_str().unwrap(), "--backend", "cpu"]);
    let took = t.elapsed().as_secs_f64();
    assert_eq!(code, Some(1), "{stderr}");
    // The last row's line: header + 100,000 rows.
    assert!(
        stderr.contains("plants.csv:100001: key `plant.ei`: expected a number, found `abc`"),
        "{stderr}"
    );
    // Linear: ~0.1 s in release, a few s in debug; the quadratic count took 105 s in release,
    // so this bound only catches that.
    assert!(took < 60.0, "{took} s");
}

/// Makes a FIFO at `path` with the system's `mkfifo`; false where there is none.
fn mkfifo(path: &std::path::Path) -> bool {
    Command::new("mkfifo")
        .arg(path)
        .status()
        .is_ok_and(|s| s.success())
}

/// Exit status and stderr of `args`, killed after 60 s (a read that blocks on a FIFO).
fn flexsweep_within_a_minute(args: &[&str]) -> (Option<i32>, String) {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() > 60 {
            child.kill().unwrap();
            panic!("{args:?} blocked for a minute");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into())
}

#[test]
fn a_fifo_or_a_device_as_sweep_file_or_csv_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("sweep.toml");
    if !mkfifo(&fifo) {
        return;
    }
    let f = fifo.to_str().unwrap();
    let (code, stderr) = flexsweep_within_a_minute(&["check", f]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{f}: cannot read: not a regular file: a FIFO")),
        "{stderr}"
    );
    if std::path::Path::new("/dev/zero").exists() {
        let (code, stderr) = flexsweep_within_a_minute(&["check", "/dev/zero"]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains("not a regular file: a character device"),
            "{stderr}"
        );
    }
    let csv = d.path().join("plants.csv");
    assert!(mkfifo(&csv));
    let sweep = d.path().join("s.toml");
    std::fs::write(&sweep, "[instances]\ncsv = \"plants.csv\"\n").unwrap();
    let (code, stderr) = flexsweep_within_a_minute(&["check", sweep.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("plants.csv: cannot read: not a regular file: a FIFO"),
        "{stderr}"
    );
}

#[test]
fn a_fifo_as_a_trajectory_file_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let sweep = d.path().join("t.toml");
    std::fs::write(
        &sweep,
        "[sweep]\ntrajectories = [0]\n[numerics]\nhorizon_s = 1.0\n",
    )
    .unwrap();
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    let (code, stderr) = flexsweep(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        o,
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let traj = out.join("trajectories").join("instance-0.csv");
    std::fs::remove_file(&traj).unwrap();
    if !mkfifo(&traj) {
        return;
    }
    let (code, stderr) = flexsweep_within_a_minute(&["plot", o]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("instance-0.csv: not a regular file: a FIFO"),
        "{stderr}"
    );
}

#[test]
fn rayon_num_threads_of_100000_is_capped_at_a_multiple_of_the_cores() {
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let o = bin()
        .args(["check", sweep.to_str().unwrap(), "--backend", "cpu"])
        .env("RAYON_NUM_THREADS", "100000")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("note: RAYON_NUM_THREADS=100000 capped at "),
        "{stderr}"
    );
    assert!(!stdout.contains("100000 threads"), "{stdout}");
}

#[test]
fn a_truth_tolerance_of_1e_300_is_refused_by_name_in_simulate_falsify_and_search() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    let (code, stderr) = flexsweep(&[
        "simulate",
        "--horizon",
        "1",
        "--truth-tol",
        "1e-300",
        "--out",
        o,
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("numerics.truth_tol"), "{stderr}");
    assert!(stderr.contains("must be in [1e-13, 1e-2]"), "{stderr}");
    let numerics = "[numerics]\nhorizon_s = 1.0\ntruth_tol = 1e-300\n";
    for (command, body) in [
        (
            "falsify",
            "[base]\ncase = 1\n[box]\n\"plant.l\" = [4.5, 5.5]\n",
        ),
        ("search", "[gains]\n\"law.k1\" = [10.0, 30.0]\n"),
    ] {
        let spec = d.path().join(format!("{command}.toml"));
        std::fs::write(&spec, format!("{body}{numerics}")).unwrap();
        let (code, stderr) = flexsweep(&[command, spec.to_str().unwrap(), "--out", o]);
        assert_eq!(code, Some(1), "{command}: {stderr}");
        assert!(stderr.contains("truth_tol"), "{command}: {stderr}");
        assert!(
            stderr.contains("must be in [1e-13, 1e-2]"),
            "{command}: {stderr}"
        );
    }
}

/// Item 18: `simulate --tier kernel --dt 1e-9 --horizon 2` (2e9 steps) was accepted and ran for
/// hours; a kernel run is limited to `MAX_STEPS` = 1e8 steps per instance, refused up front naming
/// the key that sets the step.
#[test]
fn a_kernel_run_of_2e9_steps_is_refused_naming_the_step() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let (code, stderr) = flexsweep_within_a_minute(&[
        "simulate",
        "--tier",
        "kernel",
        "--dt",
        "1e-9",
        "--horizon",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("2.000e9 steps"), "{stderr}");
    assert!(stderr.contains("1e8 steps per instance"), "{stderr}");
    assert!(stderr.contains("set by numerics.dt"), "{stderr}");
}

/// Item 18: a search over EI in [1e-6, 1e12] verified its best gains on the truth tier, whose RK4
/// sub-step follows the beam's stiffest mode: hours of sub-steps. The truth run is refused up front
/// (at most 1e8 sub-steps), naming `plant.ei`.
#[test]
fn a_search_over_a_stiff_beam_is_refused_naming_plant_ei() {
    let d = tempfile::tempdir().unwrap();
    let spec = d.path().join("stiff.toml");
    std::fs::write(
        &spec,
        "[search]\ngenerations = 1\npopulation = 8\n[gains]\n\"law.k1\" = [10.0, 30.0]\n[uncertainty]\nsamples = 4\n\"plant.ei\" = { uniform = [1e-6, 1e12] }\n[numerics]\nhorizon_s = 20.0\n",
    )
    .unwrap();
    let out = d.path().join("o");
    let (code, stderr) = flexsweep_within_a_minute(&[
        "search",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("`plant.ei`"), "{stderr}");
    assert!(stderr.contains("stiffest mode"), "{stderr}");
}

/// Hostile re-pass: a 2e5 s horizon on the truth tier (3e8 sub-steps of an ordinary beam) blamed
/// `plant.ei`; it names the horizon, and only a beam far stiffer than usual is blamed.
#[test]
fn a_long_truth_horizon_is_refused_naming_the_horizon_not_the_beam() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let (code, stderr) = flexsweep_within_a_minute(&[
        "simulate",
        "--horizon",
        "200000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("`numerics.horizon_s` = 200000"), "{stderr}");
}
