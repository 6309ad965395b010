//! Sweeps as a user runs them: the example files, broken files and their messages, results,
//! determinism across batch sizes, shards and threads, and a real run killed and resumed.
//! CPU backend throughout (same numbers on every machine); GPU runs of sweeps are covered by the
//! engine's conformance tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn run_ok(args: &[&str]) -> String {
    let out = bin().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "flexsweep {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

fn run_err(args: &[&str]) -> String {
    let out = bin().args(args).output().unwrap();
    assert!(
        !out.status.success(),
        "flexsweep {args:?} should have failed"
    );
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn example_sweeps_expand_to_the_documented_sizes() {
    for (file, n) in [
        ("paper.toml", 8),
        ("gains_k1_k3.toml", 48),
        ("envelope_beta_rhoinf.toml", 30),
        ("robust_mc.toml", 10_000),
    ] {
        let spec = flexsweep::sweep::load(&repo(&format!("sweeps/{file}"))).unwrap();
        assert_eq!(spec.len(), n, "{file}");
    }
    // paper.toml: ids in expansion order, last axis (und) fastest.
    let spec = flexsweep::sweep::load(&repo("sweeps/paper.toml")).unwrap();
    let p = &spec.instances();
    assert_eq!(
        p[0],
        flexsweep::params::Instance {
            und: Default::default(),
            ..flexsweep::params::Instance::paper(1, "ppc", false).unwrap()
        }
    );
    assert_eq!(p[1].plant, flexsweep::params::Plant::und());
    assert_eq!(p[2].law.name(), "pid");
    assert_eq!(p[7], {
        let mut i = flexsweep::params::Instance::paper(2, "pid", true).unwrap();
        i.und.noise.seed = 1;
        i
    });
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn broken_files_say_file_line_key_and_what_was_expected() {
    let d = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &[&str]); 9] = [
        (
            "[sweep]\nname = \"x\"\n[axes]\n\"law.k1\" = { linspac = [1.0, 2.0, 3] }\n",
            "bad.toml:4",
            &["axes.law.k1", "linspace"],
        ),
        (
            "[axes]\n\"plant.lenght\" = [1.0]\n",
            "bad.toml:2",
            &["plant.lenght", "unknown parameter", "plant.l"],
        ),
        (
            "[base]\n\"plant.l\" = -5.0\n",
            "bad.toml:2",
            &["plant.l", "> 0"],
        ),
        (
            "[base]\n\"plant.l\" = 5.0\n[axes]\n\"plant.l\" = [1.0, 2.0]\n",
            "bad.toml:4",
            &["already set in [base]"],
        ),
        (
            "[axes]\n\"envelope.rho_inf\" = [0.01, 0.7]\n",
            "bad.toml:2",
            &["instance 1", "envelope.rho_inf", "rho_0"],
        ),
        (
            "[random]\n\"plant.l\" = { uniform = [5.0, 4.0] }\nsamples = 3\n",
            "bad.toml:2",
            &["random.plant.l"],
        ),
        (
            "[sweep]\ncombine = \"zip\"\n[axes]\n\"law.k1\" = [1.0, 2.0]\n\"law.k3\" = [1.0]\n",
            "bad.toml:5",
            &["zip", "one length"],
        ),
        (
            "[numerics]\nhorizon_s = \"long\"\n",
            "bad.toml:2",
            &["numerics.horizon_s", "expected a number"],
        ),
        (
            "[axes]\nlaw = [\"pid\"]\n\"law.k1\" = [1.0]\n",
            "bad.toml:3",
            &["law.k1", "pid"],
        ),
    ];
    for (text, at, wants) in cases {
        let p = write(d.path(), "bad.toml", text);
        let err = run_err(&[
            "run",
            p.to_str().unwrap(),
            "--out",
            d.path().join("o").to_str().unwrap(),
            "--backend",
            "cpu",
        ]);
        assert!(err.contains(at), "for\n{text}\nexpected `{at}` in: {err}");
        for w in wants {
            assert!(err.contains(w), "for\n{text}\nexpected `{w}` in: {err}");
        }
        assert!(
            !d.path().join("o").exists(),
            "nothing may be written for a refused file"
        );
    }
    // TOML syntax errors carry a line too.
    let p = write(d.path(), "syntax.toml", "[axes]\n\"law.k1\" = [1.0, \n");
    let err = run_err(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        d.path().join("o").to_str().unwrap(),
    ]);
    assert!(
        err.contains("syntax.toml:") && err.contains("not valid TOML"),
        "{err}"
    );
    // CSV instance lists: file, line, column.
    write(
        d.path(),
        "plants.csv",
        "plant.l,plant.ei\n5.0,120\n4.0,abc\n",
    );
    let p = write(d.path(), "csv.toml", "[instances]\ncsv = \"plants.csv\"\n");
    let err = run_err(&[
        "run",
        p.to_str().unwrap(),
        "--out",
        d.path().join("o").to_str().unwrap(),
    ]);
    assert!(
        err.contains("plants.csv:3")
            && err.contains("plant.ei")
            && err.contains("expected a number"),
        "{err}"
    );
}

/// A small sweep (48 instances, 20 s) for the determinism checks.
fn small_sweep(dir: &Path, batch_size: usize) -> PathBuf {
    write(
        dir,
        &format!("small-{batch_size}.toml"),
        &format!(
            "[sweep]\nname = \"small\"\nbatch_size = {batch_size}\ntrajectories = [3, 40]\n[base]\nlaw = \"ppc\"\n\"und.noise_random_std\" = 0.001\n[numerics]\nhorizon_s = 20.0\n[axes]\n\"law.k1\" = {{ linspace = [5.0, 40.0, 8] }}\n\"law.k3\" = {{ linspace = [100.0, 600.0, 3] }}\n[random]\nsamples = 2\n\"plant.l\" = {{ uniform = [4.5, 5.5] }}\n"
        ),
    )
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn run_writes_rows_summary_trajectories_and_copies() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("paper");
    run_ok(&[
        "run",
        repo("sweeps/paper.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    let m = read(&out.join("metrics.csv"));
    let mut lines = m.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "instance");
    for col in [
        "law",
        "plant.l",
        "envelope.rho_inf",
        "law.k1",
        "law.kp",
        "und.torque_delay_s",
        "max_e_over_rho",
        "first_violation_s",
        "settling_time_s",
        "tip_residual_m",
        "diverged",
    ] {
        assert!(header.contains(&col), "missing column {col}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 8);
    let c = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i.to_string());
        assert_eq!(r.len(), header.len());
    }
    // run.toml says how, machine-readably, with the unit of every column.
    let run: toml::Table = read(&out.join("run.toml")).parse().unwrap();
    assert_eq!(run["run"]["backend"].as_str(), Some("cpu"));
    assert_eq!(run["kernel"]["scheme"].as_str(), Some("modal"));
    assert_eq!(run["kernel"]["steps"].as_integer(), Some(6000));
    let units = run["units"].as_table().unwrap();
    for col in header.iter().filter(|h| **h != "instance") {
        assert!(units.contains_key(*col), "no unit for column {col}");
    }
    for col in ["t", "theta", "omega", "e", "rho", "w_tip", "tau", "f"] {
        assert!(
            units.contains_key(&format!("trajectory.{col}")),
            "no unit for trajectory column {col}"
        );
    }
    // Its axes are columns: case and und (expansion order: case slowest, und fastest).
    assert_eq!(&header[1..4], &["case", "und", "law"], "{header:?}");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[c("case")], if i < 4 { "1" } else { "2" }, "row {i}");
        assert_eq!(
            r[c("und")],
            if i % 2 == 1 { "true" } else { "false" },
            "row {i}"
        );
    }
    // The paper's claim 3, read off the sweep: ppc rows stay inside, pid rows leave.
    for r in &rows {
        let left = !r[c("first_violation_s")].is_empty();
        assert_eq!(left, r[c("law")] == "pid", "row {:?}", r[0]);
    }
    let s = read(&out.join("summary.md"));
    assert!(s.contains("**8 instances**: 4 inside the envelope throughout (50.0 %), 4 left it (50.0 %), 0 diverged (0.0 %); 6 of 8 settled"), "{s}");
    // The instances that left are listed with the parameters that tell them apart, in plain numbers.
    assert!(
        s.contains("| #3 (case 1, und true, law pid,") && s.contains("| 16.14 |"),
        "{s}"
    );
    // Rows that do not discriminate are not ranked (no clamped sample anywhere), and max |f| is
    // judged over the proposed law only (PID applies none: its 0 is no "best").
    assert!(
        s.contains("The same for every instance it applies to: clamped samples 0."),
        "{s}"
    );
    let f_row = s
        .lines()
        .find(|l| l.starts_with("| max \\|f\\| (proposed law)"))
        .expect("max |f| row");
    assert!(!f_row.contains("law pid"), "{f_row}");
    assert!(s.contains("backend cpu") && s.contains("wall time"));
    assert_eq!(
        read(&out.join("sweep.toml")),
        read(&repo("sweeps/paper.toml"))
    );
    assert!(read(&out.join("version.txt")).contains(env!("CARGO_PKG_VERSION")));
    for i in 0..8 {
        let t = read(&out.join("trajectories").join(format!("instance-{i}.csv")));
        assert!(t.starts_with("t,theta,omega,e,rho,w_tip,tau,f\n"));
        assert_eq!(
            t.lines().count(),
            2002,
            "200 s at 0.1 s: 2001 samples + header"
        );
    }
    // One instance pulled out of the sweep reproduces its row, with its trajectory and figure.
    let one = d.path().join("one");
    let said = run_ok(&[
        "simulate",
        "--from",
        out.to_str().unwrap(),
        "--instance",
        "3",
        "--tier",
        "kernel",
        "--out",
        one.to_str().unwrap(),
    ]);
    assert!(
        said.contains("reproduces the sweep's row exactly"),
        "{said}"
    );
    let single = read(&one.join("metrics.csv"));
    let (sh, sr) = {
        let mut l = single.lines();
        (
            l.next().unwrap().split(',').collect::<Vec<_>>(),
            l.next().unwrap().split(',').collect::<Vec<_>>(),
        )
    };
    for col in [
        "max_e_over_rho",
        "tip_min_m",
        "settling_time_s",
        "effort_tau_n2m2s",
    ] {
        let k = sh.iter().position(|h| *h == col).unwrap();
        assert_eq!(sr[k], rows[3][c(col)], "{col}");
    }
    assert_eq!(sr[sh.iter().position(|h| *h == "law").unwrap()], "pid");
    assert_eq!(
        read(&one.join("trajectory.csv")),
        read(&out.join("trajectories").join("instance-3.csv"))
    );
    assert!(one.join("plots").join("trajectory.png").exists());
    // A second run into the same folder is refused without --resume.
    let err = run_err(&[
        "run",
        repo("sweeps/paper.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(err.contains("--resume"), "{err}");
    // Resuming a finished run changes nothing.
    let before = read(&out.join("metrics.csv"));
    run_ok(&[
        "run",
        repo("sweeps/paper.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
        "--quiet",
    ]);
    assert_eq!(read(&out.join("metrics.csv")), before);
    // A sweep that sets neither preset has no such columns.
    let other = small_sweep(d.path(), 7);
    let spec = flexsweep::sweep::load(&other).unwrap();
    assert!(spec.preset_columns.is_empty());
    // Resuming with another file is refused.
    let err = run_err(&[
        "run",
        other.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
    ]);
    assert!(err.contains("cannot resume"), "{err}");
}

#[test]
fn same_metrics_whatever_the_batch_size_shards_or_threads() {
    let d = tempfile::tempdir().unwrap();
    let run = |sweep: &Path, out: &str, extra: &[&str], threads: &str| {
        let o = d.path().join(out);
        let mut args = vec![
            "run",
            sweep.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ];
        args.extend_from_slice(extra);
        let st = bin()
            .args(&args)
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        o
    };
    // The batch size is part of the file; the metric rows must not depend on it. (The copied
    // sweep file differs, so compare metrics.csv only.)
    let a = run(&small_sweep(d.path(), 48), "a", &[], "2");
    let b = run(&small_sweep(d.path(), 5), "b", &[], "1");
    let ma = read(&a.join("metrics.csv"));
    assert_eq!(ma.lines().count(), 49);
    assert_eq!(
        ma,
        read(&b.join("metrics.csv")),
        "batch size 48/2 threads vs 5/1 thread"
    );
    assert_eq!(
        read(&a.join("trajectories/instance-40.csv")),
        read(&b.join("trajectories/instance-40.csv"))
    );
    // Shards, then merge: byte-identical to the unsharded file.
    let sweep = small_sweep(d.path(), 48);
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            run(
                &sweep,
                &format!("s{k}"),
                &["--shard", &format!("{k}/3")],
                "2",
            )
        })
        .collect();
    let sizes: Vec<usize> = shards
        .iter()
        .map(|s| read(&s.join("metrics.csv")).lines().count() - 1)
        .collect();
    assert_eq!(sizes, [16, 16, 16]);
    let merged = d.path().join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().rev().map(|s| s.display().to_string()));
    args.extend(["--out".to_string(), merged.display().to_string()]);
    let st = bin().args(&args).output().unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert_eq!(
        read(&merged.join("metrics.csv")),
        ma,
        "merged shards vs unsharded run"
    );
    assert!(
        merged.join("trajectories/instance-3.csv").exists() && merged.join("summary.md").exists()
    );
    // A shard given twice is refused, naming the shard and the folder given twice, and no merged
    // result is written. Shard 1/3 twice (and 2/3, 3/3 absent): the duplicate is reported, not
    // the missing shards.
    let m2 = d.path().join("m2");
    let err = run_err(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[0].to_str().unwrap(),
        "--out",
        m2.to_str().unwrap(),
    ]);
    assert!(
        err.contains(&format!("shard 1/3 given twice ({})", shards[0].display())),
        "{err}"
    );
    // Nothing at all in --out: every shard is checked before --out is claimed or anything copied
    // (before, the first copy's trajectories and the folder marker were already written).
    assert!(
        !m2.exists(),
        "a refused merge wrote into --out: {:?}",
        std::fs::read_dir(&m2).map(|r| r.flatten().map(|e| e.file_name()).collect::<Vec<_>>())
    );
}

#[test]
fn a_killed_run_resumes_to_the_same_metrics() {
    let d = tempfile::tempdir().unwrap();
    // 6000 instances in batches of 25 (240 batches, a few seconds on 2 cores).
    let sweep = write(
        d.path(),
        "long.toml",
        "[sweep]\nbatch_size = 25\n[base]\nlaw = \"ppc\"\n[numerics]\nhorizon_s = 20.0\n[random]\nsamples = 6000\n\"plant.l\" = { uniform = [4.0, 6.0] }\n\"plant.ih\" = { uniform = [300.0, 500.0] }\n",
    );
    let full = d.path().join("full");
    run_ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    let cut = d.path().join("cut");
    let mut child = bin()
        .args([
            "run",
            sweep.to_str().unwrap(),
            "--out",
            cut.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let parts = cut.join("parts");
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_dir(&parts)
            .map(|r| {
                r.filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".csv"))
                })
                .count()
            })
            .unwrap_or(0);
        if n >= 3 {
            break;
        }
        assert!(t0.elapsed().as_secs() < 60, "the run wrote no batches");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    assert!(
        !cut.join("metrics.csv").exists(),
        "the run finished before it could be killed: make it longer"
    );
    let done = std::fs::read_dir(&parts).unwrap().count();
    assert!(done < 240, "killed after {done} of 240 batches");
    let out = run_ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        cut.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
        "--quiet",
    ]);
    assert!(out.contains("already on disk"), "{out}");
    assert_eq!(
        read(&cut.join("metrics.csv")),
        read(&full.join("metrics.csv"))
    );
}

/// Issue 23: `check` of a sweep of 28.5 M steps per instance (then set by a 7e-6 s delay) timed
/// its 64 calibration instances over the whole horizon (558 s). It times their first
/// `CALIBRATION_STEPS` (2,000) steps and extrapolates; the report says over how many.
#[test]
fn check_times_a_bounded_number_of_steps_of_a_long_horizon() {
    let d = tempfile::tempdir().unwrap();
    let long = write(
        d.path(),
        "long.toml",
        "[numerics]\nhorizon_s = 200.0\ndt = 0.000007\n[random]\nsamples = 64\n\"plant.l\" = { rel_uniform = 0.2 }\n",
    );
    let out = run_ok(&["check", long.to_str().unwrap(), "--backend", "cpu"]);
    assert!(
        out.contains("on its first 64 instances over their first 2000 steps"),
        "{out}"
    );
    // 200 s at 7e-6 s: 28.6 M steps per instance.
    let steps: u64 = out
        .split(" steps (horizon 200 s)")
        .next()
        .and_then(|l| l.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no step count in {out}"));
    assert!(steps > 20_000_000, "{out}");
}

/// `check` says what `run` would do without running it, and fails on a broken file.
#[test]
fn check_reports_count_step_and_an_estimate_and_fails_on_errors() {
    let out = run_ok(&[
        "check",
        repo("sweeps/robust_mc.toml").to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(out.contains("instances        10000"), "{out}");
    assert!(out.contains("kernel           modal"), "{out}");
    assert!(out.contains("x 6000 steps (horizon 200 s)"), "{out}");
    assert!(
        out.contains("estimated time") && out.contains("instance-steps/s"),
        "{out}"
    );
    let d = tempfile::tempdir().unwrap();
    // Issue 23: delays drawn down to 1e-7 s no longer set the step: it is the step the batch has
    // without delays, 0.04 s (25 steps over 1 s), not the shortest delay (nor the 0.02 s cap for
    // delays that differ that came after it).
    let short = write(d.path(), "short.toml", "[numerics]\nhorizon_s = 1.0\n[random]\nsamples = 8\n\"und.torque_delay_s\" = { uniform = [0.0000001, 0.05] }\n");
    let out = run_ok(&["check", short.to_str().unwrap(), "--backend", "cpu"]);
    assert!(out.contains("x 25 steps (horizon 1 s)"), "{out}");
    // ... and `run` takes that step.
    let out = bin()
        .args([
            "run",
            short.to_str().unwrap(),
            "--out",
            d.path().join("short-run").to_str().unwrap(),
            "--backend",
            "cpu",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let bad = write(
        d.path(),
        "bad.toml",
        "[sweep]\nname = \"x\"\n[axes]\n\"law.k1\" = { linspace = [5.0, 40.0, 0] }\n",
    );
    let err = run_err(&["check", bad.to_str().unwrap(), "--backend", "cpu"]);
    assert!(
        err.contains("bad.toml:4") && err.contains("count must be an integer in 2..=10000000"),
        "{err}"
    );
}

/// Ctrl-C (SIGINT) in a long CPU run: it stops at the chunk in flight, says what is saved and that
/// --resume continues, and the resumed run ends with the metrics of an uninterrupted one. The
/// batch size is large (the default 4096), so it is the run's own chunking (about 5 s of work)
/// that keeps the loss small.
#[test]
fn ctrl_c_keeps_the_work_done_and_resume_completes_it() {
    let d = tempfile::tempdir().unwrap();
    let sweep = write(
        d.path(),
        "long.toml",
        "[base]\nlaw = \"ppc\"\n[numerics]\nhorizon_s = 100.0\n[random]\nsamples = 40000\n\"plant.l\" = { uniform = [4.0, 6.0] }\n",
    );
    let cut = d.path().join("cut");
    let child = bin()
        .args([
            "run",
            sweep.to_str().unwrap(),
            "--out",
            cut.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first chunk on disk, then interrupt.
    let t0 = std::time::Instant::now();
    while std::fs::read_dir(cut.join("parts"))
        .map(|r| r.count())
        .unwrap_or(0)
        == 0
    {
        assert!(t0.elapsed().as_secs() < 60, "no chunk written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let parts_at_signal = std::fs::read_dir(cut.join("parts")).unwrap().count();
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    // Chunks run one after another and the interrupt is seen between them: at most the chunk in
    // flight when the parts were counted and one started before the signal arrived are finished.
    let parts_at_stop = std::fs::read_dir(cut.join("parts")).unwrap().count();
    assert!(
        parts_at_stop <= parts_at_signal + 2,
        "{parts_at_signal} chunks on disk at the interrupt, {parts_at_stop} when it stopped"
    );
    assert!(
        err.contains("instances are saved") && err.contains("--resume"),
        "{err}"
    );
    assert!(!cut.join("metrics.csv").exists());
    let saved: usize = std::fs::read_dir(cut.join("parts"))
        .unwrap()
        .flatten()
        .map(|e| read(&e.path()).lines().count())
        .sum();
    assert!(saved > 0 && saved < 40000, "saved {saved}");
    assert!(err.contains(&format!("{saved} of 40000")), "{err}");
    run_ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        cut.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
        "--quiet",
    ]);
    let full = d.path().join("full");
    run_ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert_eq!(
        read(&cut.join("metrics.csv")),
        read(&full.join("metrics.csv"))
    );
}

/// One rule for every command that writes a folder: a folder holding files flexsweep did not
/// write is refused (naming it) unless --overwrite; a folder the same command wrote is accepted;
/// one writer per run folder; merge checks one complete plan and never writes into an input.
#[test]
fn output_folders_are_never_overwritten_by_accident() {
    let d = tempfile::tempdir().unwrap();
    let mine = d.path().join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("summary.md"), "my notes\n").unwrap();
    std::fs::write(mine.join("metrics.csv"), "a,b\n1,2\n").unwrap();
    let paper = repo("sweeps/paper.toml");
    let err = run_err(&[
        "run",
        paper.to_str().unwrap(),
        "--out",
        mine.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(
        err.contains("is not empty and was not written by flexsweep run")
            && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(read(&mine.join("summary.md")), "my notes\n");
    let err = run_err(&[
        "simulate",
        "--horizon",
        "1",
        "--out",
        mine.to_str().unwrap(),
    ]);
    assert!(err.contains("not written by flexsweep simulate"), "{err}");
    assert_eq!(read(&mine.join("metrics.csv")), "a,b\n1,2\n");
    run_ok(&[
        "simulate",
        "--horizon",
        "1",
        "--out",
        mine.to_str().unwrap(),
        "--overwrite",
    ]);
    // A folder simulate wrote is simulate's: writing it again is fine; run still refuses it.
    run_ok(&[
        "simulate",
        "--horizon",
        "1",
        "--out",
        mine.to_str().unwrap(),
    ]);
    let err = run_err(&[
        "run",
        paper.to_str().unwrap(),
        "--out",
        mine.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(err.contains("(written by flexsweep simulate)"), "{err}");

    // A second writer on one run folder fails at once, naming the folder.
    let out = d.path().join("run");
    run_ok(&[
        "run",
        paper.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    std::fs::write(out.join(".lock"), format!("{}\n", std::process::id())).unwrap(); // this live process
    let err = run_err(&[
        "run",
        paper.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
    ]);
    assert!(
        err.contains("is being written by another flexsweep run")
            && err.contains(&out.display().to_string()),
        "{err}"
    );
    std::fs::write(out.join(".lock"), "999999999\n").unwrap(); // a process that is gone: taken over
    run_ok(&[
        "run",
        paper.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
        "--quiet",
    ]);
    // --overwrite starts afresh.
    run_ok(&[
        "run",
        paper.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--overwrite",
        "--quiet",
    ]);

    // Merge: every shard, one plan, never into an input.
    let shard = |k: usize, extra: &[&str]| {
        let o = d.path().join(format!("s{k}{}", extra.join("")));
        let mut args = vec![
            "run",
            paper.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ];
        let sh = format!("{k}/3");
        args.extend(["--shard", &sh]);
        args.extend(extra);
        run_ok(&args);
        o
    };
    let (s1, s2, s3) = (shard(1, &[]), shard(2, &[]), shard(3, &[]));
    let m = d.path().join("m");
    let err = run_err(&[
        "merge",
        s1.to_str().unwrap(),
        s3.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    assert!(err.contains("missing 2/3"), "{err}");
    let s2f = shard(2, &["--precision", "f32"]);
    let err = run_err(&[
        "merge",
        s1.to_str().unwrap(),
        s2f.to_str().unwrap(),
        s3.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    assert!(err.contains("different plans"), "{err}");
    let err = run_err(&[
        "merge",
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        s3.to_str().unwrap(),
        "--out",
        s1.to_str().unwrap(),
    ]);
    assert!(err.contains("is one of the shard folders"), "{err}");
    // The merge streams each shard's rows in id order: a shard edited out of order, or with an
    // instance that is also in another shard, is refused before anything is written.
    let s2x = d.path().join("s2x");
    copy_dir(&s2, &s2x);
    let text = read(&s2x.join("metrics.csv"));
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(1, 2);
    std::fs::write(s2x.join("metrics.csv"), lines.join("\n") + "\n").unwrap();
    let err = run_err(&[
        "merge",
        s1.to_str().unwrap(),
        s2x.to_str().unwrap(),
        s3.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    assert!(
        err.contains("rows are not in instance order") && err.contains("s2x"),
        "{err}"
    );
    let first_of_s1 = read(&s1.join("metrics.csv"))
        .lines()
        .nth(1)
        .unwrap()
        .to_string();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(1, &first_of_s1); // instance 0 (shard 1) before shard 2's first row, 1
    std::fs::write(s2x.join("metrics.csv"), lines.join("\n") + "\n").unwrap();
    let err = run_err(&[
        "merge",
        s1.to_str().unwrap(),
        s2x.to_str().unwrap(),
        s3.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    assert!(err.contains("instance 0 appears in two shards"), "{err}");
    assert!(!m.exists(), "a refused merge wrote into --out");
    run_ok(&[
        "merge",
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        s3.to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    assert_eq!(read(&m.join("metrics.csv")), read(&out.join("metrics.csv")));
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// `{ rel_uniform = r }` draws within +-r of the value the instance has without the draw (its
/// preset, [base] or axis value), so "+-20 % around the paper's plant" needs no hand-made bounds.
#[test]
fn relative_draws_are_around_the_base_value() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "rel.toml",
        "[base]\ncase = 2\n\"plant.ih\" = 300.0\n[axes]\nund = [false, true]\n[random]\nsamples = 400\n\"plant.l\" = { rel_uniform = 0.2 }\n\"plant.ih\" = 1.0\n",
    );
    // plant.ih is set twice (base and random): refused, naming the place.
    let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
    assert!(err.contains("already set in [base]"), "{err}");
    let f = write(d.path(), "rel.toml", "[base]\ncase = 2\n[axes]\nund = [false, true]\n[random]\nsamples = 400\n\"plant.l\" = { rel_uniform = 0.2 }\n\"law.k1\" = { rel_uniform = 0.1 }\n");
    let spec = flexsweep::sweep::load(&f).unwrap();
    for (i, inst) in spec.instances().iter().enumerate() {
        // und = false: l = 5 m (Table 1); und = true: the UND plant's 6 m. Case 2's k1 = 25.
        let base_l = if spec.preset(i).und { 6.0 } else { 5.0 };
        assert!(
            (inst.plant.l / base_l - 1.0).abs() <= 0.2,
            "instance {i}: l = {}",
            inst.plant.l
        );
        let flexsweep::params::Law::Ppc(g) = inst.law else {
            panic!()
        };
        assert!(
            (g.k1 / 25.0 - 1.0).abs() <= 0.1,
            "instance {i}: k1 = {}",
            g.k1
        );
    }
    let mean = |und: bool| {
        let v: Vec<f64> = spec
            .instances()
            .into_iter()
            .zip((0..spec.len()).map(|i| spec.preset(i)))
            .filter(|(_, p)| p.und == und)
            .map(|(x, _)| x.plant.l)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    // 400 uniform draws of +-20 %: the mean is within 4 standard errors (0.2 / sqrt(3 * 400) = 0.58 %) of the base.
    assert!(
        (mean(false) / 5.0 - 1.0).abs() < 4.0 * 0.2 / (3.0f64 * 400.0).sqrt(),
        "{}",
        mean(false)
    );
    assert!(
        (mean(true) / 6.0 - 1.0).abs() < 4.0 * 0.2 / (3.0f64 * 400.0).sqrt(),
        "{}",
        mean(true)
    );
    // A gain of the other law has nothing to draw around; a fraction outside (0, 1) is refused.
    let f = write(
        d.path(),
        "bad.toml",
        "[base]\nlaw = \"pid\"\n[random]\nsamples = 4\n\"law.k1\" = { rel_uniform = 0.1 }\n",
    );
    let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
    assert!(
        err.contains("bad.toml:5") && err.contains("no value on a `pid` instance"),
        "{err}"
    );
    let f = write(
        d.path(),
        "bad2.toml",
        "[random]\nsamples = 4\n\"plant.l\" = { rel_uniform = 20 }\n",
    );
    let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
    assert!(
        err.contains("bad2.toml:3") && err.contains("fraction in (0, 1)"),
        "{err}"
    );
}

/// A dotted key written without quotes (TOML reads it as a table) is named as such, on its own
/// line, in every section.
#[test]
fn unquoted_dotted_keys_are_explained_on_their_line() {
    let d = tempfile::tempdir().unwrap();
    for (section, body, key) in [
        ("base", "plant.l = 5.5", "plant.l"),
        ("base", "law.kp = 5.0", "law.kp"),
        ("axes", "law.k1 = [5.0, 6.0]", "law.k1"),
        (
            "random",
            "samples = 3\nplant.l = { uniform = [4.0, 5.0] }",
            "plant.l",
        ),
    ] {
        let text = format!("# a comment\n[{section}]\n{body}\n");
        let line = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        let f = write(d.path(), "q.toml", &text);
        let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
        assert!(
            err.contains(&format!("q.toml:{line}:")) && err.contains(&format!("write \"{key}\" =")),
            "[{section}] {body}: {err}"
        );
    }
}

/// A TOML syntax error is reported on its own line, also when it starts in column 0.
#[test]
fn toml_errors_name_their_own_line() {
    let d = tempfile::tempdir().unwrap();
    for (text, line) in [
        ("[base]\ncase = 1\ncase = 2\n", 3),
        ("[base]\n\"plant.l\" = 5.0\n[axes\n", 3),
        ("x = \n", 1),
    ] {
        let f = write(d.path(), "t.toml", text);
        let err = flexsweep::sweep::load(&f).unwrap_err().to_string();
        assert!(err.contains(&format!("t.toml:{line}:")), "{text:?}: {err}");
    }
}

/// The plan identifies the instance list too: after the `[instances]` CSV was edited, `--resume`
/// is refused instead of mixing old rows with new ones.
#[test]
fn resume_after_editing_the_instance_csv_is_refused() {
    let d = tempfile::tempdir().unwrap();
    write(
        d.path(),
        "plants.csv",
        "plant.l,plant.ei\n5.0,120\n5.5,130\n",
    );
    let sweep = write(
        d.path(),
        "csv.toml",
        "[base]\nlaw = \"ppc\"\n[numerics]\nhorizon_s = 5.0\n[instances]\ncsv = \"plants.csv\"\n",
    );
    let out = d.path().join("out");
    run_ok(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    write(
        d.path(),
        "plants.csv",
        "plant.l,plant.ei\n5.0,120\n5.5,131\n",
    );
    let err = run_err(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--resume",
    ]);
    assert!(
        err.contains("cannot resume") && err.contains("instances-csv-hash"),
        "{err}"
    );
}

/// Instances are built per id on demand (no table is held): id = (axis point x samples + sample)
/// x rows + CSV row, the last axis fastest, for product and zip axes alike; checked here against
/// the nested loops of the format's definition, with the draws of `sample::draw`.
#[test]
fn instances_by_id_follow_the_nesting_of_the_format() {
    use flexsweep::sweep::sample::{draw, Distribution, Method};
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("rows.csv"),
        "law.k3,und.noise_sine_amp\n200,0.001\n300,0.002\n",
    )
    .unwrap();
    let (k1, beta, rho) = ([10.0, 20.0], [0.05, 0.1, 0.2], [0.01, 0.02]);
    for (combine, method) in [
        ("product", "monte_carlo"),
        ("product", "latin_hypercube"),
        ("zip", "monte_carlo"),
    ] {
        let axes = if combine == "product" {
            "\"law.k1\" = [10.0, 20.0]\n\"envelope.beta\" = [0.05, 0.1, 0.2]\n\"envelope.rho_inf\" = [0.01, 0.02]\n"
        } else {
            "\"law.k1\" = [10.0, 20.0]\n\"envelope.rho_inf\" = [0.01, 0.02]\n"
        };
        let text = format!("[sweep]\ncombine = \"{combine}\"\nseed = 5\n[axes]\n{axes}[random]\nsamples = 3\nmethod = \"{method}\"\n\"plant.ei\" = {{ uniform = [100.0, 140.0] }}\n[instances]\ncsv = \"rows.csv\"\n");
        let f = write(d.path(), "t.toml", &text);
        let spec = flexsweep::sweep::load(&f).unwrap();
        let m = if method == "monte_carlo" {
            Method::MonteCarlo
        } else {
            Method::LatinHypercube
        };
        let ei = draw(
            &[Distribution::Uniform {
                min: 100.0,
                max: 140.0,
            }],
            3,
            m,
            5,
        );
        let mut points: Vec<(f64, f64, f64)> = Vec::new();
        if combine == "product" {
            for a in k1 {
                for b in beta {
                    for r in rho {
                        points.push((a, b, r));
                    }
                }
            }
        } else {
            points = (0..2)
                .map(|j| {
                    (
                        k1[j],
                        flexsweep::params::Instance::paper(1, "ppc", false)
                            .unwrap()
                            .envelope
                            .beta,
                        rho[j],
                    )
                })
                .collect();
        }
        let mut id = 0;
        for &(a, b, r) in &points {
            for ei_row in &ei {
                for (k3, amp) in [(200.0, 0.001), (300.0, 0.002)] {
                    let inst = spec.instance(id);
                    let flexsweep::params::Law::Ppc(g) = inst.law else {
                        panic!("ppc expected")
                    };
                    assert_eq!(
                        (
                            g.k1,
                            g.k3,
                            inst.envelope.beta,
                            inst.envelope.rho_inf,
                            inst.plant.ei,
                            inst.und.noise.sine_amp
                        ),
                        (a, k3, b, r, ei_row[0], amp),
                        "{combine} {method}: instance {id}"
                    );
                    id += 1;
                }
            }
        }
        assert_eq!(spec.len(), id, "{combine}: every instance visited");
    }
}
