//! Results and shard folders a hostile user tampers with (issue 24): a FIFO, a device or a
//! symbolic link to `/dev/zero` put in place of a file flexsweep reads there (`plan.txt`,
//! `checksum.txt`, `metrics.csv`, `sweep.toml`, `version.txt`, the marker, the lock, a
//! trajectory) is refused by name with exit status 1 and never blocks or grows the command; a
//! refused merge writes nothing; an `[instances]` CSV named like a result file is refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexsweep"))
}

/// Makes a FIFO at `path` with the system's `mkfifo`; false where there is none.
fn mkfifo(path: &Path) -> bool {
    Command::new("mkfifo")
        .arg(path)
        .status()
        .is_ok_and(|s| s.success())
}

/// Exit status and stderr of `args`, killed after 60 s (a read that blocks on a FIFO).
fn flexsweep(args: &[&str]) -> (Option<i32>, String) {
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
            let _ = child.wait();
            panic!("{args:?} blocked for a minute");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into())
}

/// A six-instance sweep of 1 s in `dir` that saves every trajectory, and its path.
fn tiny_sweep(dir: &Path) -> PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(
        &p,
        "[sweep]\nname = \"tiny\"\ntrajectories = [0, 1, 2, 3, 4, 5]\n[numerics]\nhorizon_s = 1.0\n[axes]\n\"law.k1\" = [10.0, 15.0, 20.0, 25.0, 30.0, 35.0]\n",
    )
    .unwrap();
    p
}

/// Runs `sweep` into `out` on the CPU (`extra`: `--shard K/N`, ...), expecting success.
fn run(sweep: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let (code, stderr) = flexsweep(&args);
    assert_eq!(code, Some(0), "{stderr}");
}

/// A copy of folder `from` at `to` (`cp -a`).
fn copy_dir(from: &Path, to: &Path) {
    let ok = Command::new("cp")
        .arg("-a")
        .arg(from)
        .arg(to)
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Replaces the file at `path` by a FIFO; false where there is no `mkfifo`.
fn fifo_in_place_of(path: &Path) -> bool {
    let _ = std::fs::remove_file(path);
    mkfifo(path)
}

/// Three shard folders of the tiny sweep in `d`.
fn three_shards(d: &Path) -> Vec<PathBuf> {
    let sweep = tiny_sweep(d);
    (1..=3)
        .map(|k| {
            let out = d.join(format!("sh{k}"));
            run(&sweep, &out, &["--shard", &format!("{k}/3")]);
            out
        })
        .collect()
}

fn merge(dirs: &[&Path], out: &Path) -> (Option<i32>, String) {
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", out.to_str().unwrap()]);
    flexsweep(&args)
}

#[test]
fn merge_with_a_fifo_for_a_shard_file_is_refused_by_name_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let sh = three_shards(d.path());
    for name in [
        "sweep.toml",
        "plan.txt",
        "checksum.txt",
        "metrics.csv",
        "version.txt",
    ] {
        let x = d.path().join(format!("x-{name}"));
        copy_dir(&sh[0], &x);
        if !fifo_in_place_of(&x.join(name)) {
            return;
        }
        let out = d.path().join(format!("out-{name}"));
        let (code, stderr) = merge(&[&x, &sh[1], &sh[2]], &out);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(name) && stderr.contains("not a regular file: a FIFO"),
            "{name}: {stderr}"
        );
        assert!(
            !out.exists(),
            "{name}: a refused merge wrote {}",
            out.display()
        );
    }
    // A symbolic link to a regular file is read as the file.
    let x = d.path().join("x-link");
    copy_dir(&sh[0], &x);
    std::fs::rename(x.join("version.txt"), d.path().join("v.txt")).unwrap();
    std::os::unix::fs::symlink(d.path().join("v.txt"), x.join("version.txt")).unwrap();
    let (code, stderr) = merge(&[&x, &sh[1], &sh[2]], &d.path().join("out-link"));
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn merge_with_a_fifo_trajectory_is_refused_before_the_output_folder_is_claimed() {
    let d = tempfile::tempdir().unwrap();
    let sh = three_shards(d.path());
    let trajs = sh[0].join("trajectories");
    let first = std::fs::read_dir(&trajs)
        .unwrap()
        .flatten()
        .next()
        .expect("shard 1 saved a trajectory")
        .path();
    if !fifo_in_place_of(&first) {
        return;
    }
    // A second one named as no shard saved, as the issue's `instance-9.csv`.
    assert!(mkfifo(&trajs.join("instance-9.csv")));
    let out = d.path().join("mf");
    let (code, stderr) = merge(&[&sh[0], &sh[1], &sh[2]], &out);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("trajectories") && stderr.contains("not a regular file: a FIFO"),
        "{stderr}"
    );
    assert!(!out.exists(), "a refused merge claimed {}", out.display());
}

#[test]
fn resume_with_a_fifo_plan_marker_or_lock_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let done = d.path().join("done");
    run(&sweep, &done, &[]);
    for name in ["plan.txt", ".flexsweep", ".lock"] {
        let x = d.path().join(format!("x{name}"));
        copy_dir(&done, &x);
        if !fifo_in_place_of(&x.join(name)) {
            return;
        }
        let (code, stderr) = flexsweep(&[
            "run",
            sweep.to_str().unwrap(),
            "--out",
            x.to_str().unwrap(),
            "--backend",
            "cpu",
            "--resume",
        ]);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(name) && stderr.contains("not a regular file: a FIFO"),
            "{name}: {stderr}"
        );
        assert!(x.join(name).exists(), "{name}: the FIFO was removed");
    }
    // A symbolic link to /dev/zero is a device, and refused as one (never read without end).
    if Path::new("/dev/zero").exists() {
        let x = d.path().join("xzero");
        copy_dir(&done, &x);
        std::fs::remove_file(x.join("plan.txt")).unwrap();
        std::os::unix::fs::symlink("/dev/zero", x.join("plan.txt")).unwrap();
        let (code, stderr) = flexsweep(&[
            "run",
            sweep.to_str().unwrap(),
            "--out",
            x.to_str().unwrap(),
            "--backend",
            "cpu",
            "--resume",
        ]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains("plan.txt")
                && stderr.contains("not a regular file: a character device"),
            "{stderr}"
        );
    }
}

#[test]
fn simulate_from_a_folder_with_a_fifo_plan_or_metrics_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let done = d.path().join("done");
    run(&sweep, &done, &[]);
    for name in ["plan.txt", "metrics.csv"] {
        let x = d.path().join(format!("x-{name}"));
        copy_dir(&done, &x);
        if !fifo_in_place_of(&x.join(name)) {
            return;
        }
        let out = d.path().join(format!("one-{name}"));
        let (code, stderr) = flexsweep(&[
            "simulate",
            "--from",
            x.to_str().unwrap(),
            "--instance",
            "1",
            "--tier",
            "kernel",
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(name) && stderr.contains("not a regular file: a FIFO"),
            "{name}: {stderr}"
        );
        assert!(!out.exists(), "{name}: the refused simulate claimed --out");
    }
}

#[test]
fn plot_of_a_folder_with_a_fifo_sweep_toml_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let sweep = tiny_sweep(d.path());
    let x = d.path().join("x");
    run(&sweep, &x, &[]);
    if !fifo_in_place_of(&x.join("sweep.toml")) {
        return;
    }
    let out = d.path().join("figs");
    let (code, stderr) = flexsweep(&["plot", x.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("sweep.toml") && stderr.contains("not a regular file: a FIFO"),
        "{stderr}"
    );
}

#[test]
fn an_instances_csv_named_like_a_result_file_is_refused_naming_line_and_key() {
    let d = tempfile::tempdir().unwrap();
    for name in [
        "metrics.csv",
        "plan.txt",
        "summary.md",
        "checksum.txt",
        "run.toml",
        "sweep.toml",
        "Metrics.csv",
        "trajectories/instance-0.csv",
    ] {
        let csv = d.path().join(name);
        std::fs::create_dir_all(csv.parent().unwrap()).unwrap();
        std::fs::write(&csv, "law.k1\n10\n20\n").unwrap();
        let sweep = d.path().join("i.toml");
        std::fs::write(
            &sweep,
            format!("[numerics]\nhorizon_s = 1.0\n[instances]\ncsv = \"{name}\"\n"),
        )
        .unwrap();
        let (code, stderr) = flexsweep(&["check", sweep.to_str().unwrap(), "--backend", "cpu"]);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains("i.toml:4")
                && stderr.contains("instances.csv")
                && stderr.contains(name),
            "{name}: {stderr}"
        );
        std::fs::remove_file(&csv).unwrap();
    }
    // Any other name runs, and `simulate --from` reads the copy.
    std::fs::write(d.path().join("plants.csv"), "law.k1\n10\n20\n").unwrap();
    let sweep = d.path().join("ok.toml");
    std::fs::write(
        &sweep,
        "[numerics]\nhorizon_s = 1.0\n[instances]\ncsv = \"plants.csv\"\n",
    )
    .unwrap();
    let out = d.path().join("ok");
    run(&sweep, &out, &[]);
    let (code, stderr) = flexsweep(&[
        "simulate",
        "--from",
        out.to_str().unwrap(),
        "--instance",
        "1",
        "--tier",
        "kernel",
        "--backend",
        "cpu",
        "--out",
        d.path().join("one").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
}
