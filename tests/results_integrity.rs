//! Results folders stay whole (issue 24, items 1-8, 21, 22): a part or shard proves which plan
//! and rows it holds, a folder reused by a command loses what that command wrote before (and
//! nothing of the user's), every writer takes the folder's lock, and a leftover of a kill in the
//! first milliseconds, or a zombie writer, does not block a folder. Each case ends in a correct
//! result or a clear error naming the file (exit status 1), never a panic.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs the binary: exit code, stdout, stderr.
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

/// Runs the binary and requires success: stdout and stderr together.
fn ok(args: &[&str]) -> String {
    let (code, out, err) = flexsweep(args);
    assert_eq!(code, Some(0), "{args:?}\n{out}\n{err}");
    out + &err
}

/// Runs the binary and requires exit status 1: stderr.
fn fails(args: &[&str]) -> String {
    let (code, out, err) = flexsweep(args);
    assert_eq!(code, Some(1), "{args:?}\n{out}\n{err}");
    err
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A 6-instance grid sweep over `k1` values, 1 s horizon, chunks of 2, trajectory of `traj`.
fn grid_sweep(dir: &Path, name: &str, k1: [f64; 3], traj: usize) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "[sweep]\nname = \"{name}\"\nbatch_size = 2\ntrajectories = [{traj}]\n[base]\nlaw = \"ppc\"\n[numerics]\nhorizon_s = 1.0\n[axes]\n\"law.k1\" = [{:?}, {:?}, {:?}]\n\"law.k3\" = [200.0, 300.0]\n",
            k1[0], k1[1], k1[2]
        ),
    )
    .unwrap();
    p
}

/// `run SWEEP --out DIR --backend cpu --quiet` plus `extra`.
fn run(sweep: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "run",
        s(sweep),
        "--out",
        s(out),
        "--backend",
        "cpu",
        "--quiet",
    ];
    args.extend(extra);
    ok(&args)
}

fn parts_of(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("parts"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    v.sort();
    v
}

#[test]
fn overwrite_after_a_lost_plan_runs_the_new_sweep_not_the_old_parts() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let b = grid_sweep(d.path(), "b", [15.0, 25.0, 35.0], 1);
    let (dir, fresh_b) = (d.path().join("r"), d.path().join("fresh-b"));
    run(&a, &dir, &[]);
    run(&b, &fresh_b, &[]);
    // The old plan lost (as a kill between its removal and the parts' once could): the parts
    // must not be taken for the new sweep's.
    std::fs::remove_file(dir.join("plan.txt")).unwrap();
    let said = run(&b, &dir, &["--overwrite"]);
    assert!(said.contains("3 chunks run, 0 already on disk"), "{said}");
    assert_eq!(
        read(&dir.join("metrics.csv")),
        read(&fresh_b.join("metrics.csv"))
    );
    // A part of another plan dropped into the folder is refused by its name, and run again.
    let a_dir = d.path().join("a");
    run(&a, &a_dir, &[]);
    let stray = parts_of(&a_dir)[0].clone();
    let theirs = dir.join("parts").join(stray.file_name().unwrap());
    for p in parts_of(&dir).iter().take(1) {
        std::fs::remove_file(p).unwrap();
    }
    std::fs::copy(&stray, &theirs).unwrap();
    let said = run(&b, &dir, &["--resume"]);
    assert!(
        said.contains("belongs to another plan; its instances run again")
            && said.contains("1 chunks run, 2 already on disk"),
        "{said}"
    );
    assert!(!theirs.exists());
    assert_eq!(
        read(&dir.join("metrics.csv")),
        read(&fresh_b.join("metrics.csv"))
    );
}

#[test]
fn resume_reruns_an_emptied_truncated_or_garbage_part_saying_so() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let dir = d.path().join("r");
    run(&a, &dir, &[]);
    let whole = read(&dir.join("metrics.csv"));
    let parts = parts_of(&dir);
    std::fs::write(&parts[0], "").unwrap();
    let text = read(&parts[1]);
    std::fs::write(&parts[1], &text[..text.len() / 2 - 5]).unwrap();
    std::fs::write(&parts[2], text.replace(',', ";")).unwrap();
    let said = run(&a, &dir, &["--resume"]);
    for (p, why) in [
        (&parts[0], "holds 0 rows of 2"),
        (&parts[1], "is cut short"),
        (&parts[2], "is not instance 4"),
    ] {
        let name = p.file_name().unwrap().to_str().unwrap();
        assert!(
            said.contains(&format!("{name}: its row"))
                || said.contains(&format!("{name}: it holds")),
            "{name}: {said}"
        );
        assert!(said.contains(why), "{why}: {said}");
    }
    assert!(said.contains("3 chunks run, 0 already on disk"), "{said}");
    assert_eq!(read(&dir.join("metrics.csv")), whole);
    // A part whose rows are right but whose bytes are not those its name sums is refused too.
    let p = &parts_of(&dir)[0];
    std::fs::write(p, read(p).replacen("e-", "e-0", 1)).unwrap();
    let said = run(&a, &dir, &["--resume"]);
    assert!(
        said.contains("its checksum does not match its name"),
        "{said}"
    );
    assert_eq!(read(&dir.join("metrics.csv")), whole);
}

/// Shards 1/2 and 2/2 of a sweep, and the unsharded run.
fn shards(d: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let a = grid_sweep(d, "a", [10.0, 20.0, 30.0], 1);
    let (s1, s2, all) = (d.join("s1"), d.join("s2"), d.join("all"));
    run(&a, &s1, &["--shard", "1/2"]);
    run(&a, &s2, &["--shard", "2/2"]);
    run(&a, &all, &[]);
    (s1, s2, all)
}

#[test]
fn merge_refuses_a_shard_cut_short_cut_mid_line_or_header_only() {
    let d = tempfile::tempdir().unwrap();
    let (s1, s2, all) = shards(d.path());
    let m = d.path().join("m");
    let text = read(&s1.join("metrics.csv"));
    let lines: Vec<&str> = text.lines().collect();
    for (cut, why) in [
        (
            lines[..3].join("\n") + "\n",
            "holds 2 rows, but its checksum.txt records 3",
        ),
        (text[..text.len() - 7].to_string(), "row 3 is cut short"),
        (lines[0].to_string() + "\n", "holds 0 rows"),
    ] {
        std::fs::write(s1.join("metrics.csv"), &cut).unwrap();
        let err = fails(&["merge", s(&s1), s(&s2), "--out", s(&m)]);
        assert!(
            err.contains(why) && err.contains(s(&s1.join("metrics.csv"))),
            "{why}: {err}"
        );
        assert!(!m.exists(), "a refused merge wrote into --out");
    }
    // The same count with other bytes: the checksum tells.
    std::fs::write(s1.join("metrics.csv"), text.replacen("e-", "e-0", 1)).unwrap();
    let err = fails(&["merge", s(&s1), s(&s2), "--out", s(&m)]);
    assert!(err.contains("its checksum differs"), "{err}");
    // A shard without its checksum is not a finished run.
    std::fs::write(s1.join("metrics.csv"), &text).unwrap();
    std::fs::rename(s1.join("checksum.txt"), d.path().join("kept")).unwrap();
    let err = fails(&["merge", s(&s1), s(&s2), "--out", s(&m)]);
    assert!(err.contains("is not a finished run"), "{err}");
    std::fs::rename(d.path().join("kept"), s1.join("checksum.txt")).unwrap();
    let said = ok(&["merge", s(&s1), s(&s2), "--out", s(&m)]);
    assert!(said.contains("merged 6 instances"), "{said}");
    for f in ["metrics.csv", "checksum.txt", "plan.txt"] {
        assert_eq!(read(&m.join(f)), read(&all.join(f)), "{f}");
    }
}

#[test]
fn reused_folders_lose_what_their_command_wrote_there_before() {
    let d = tempfile::tempdir().unwrap();
    // merge P --out M; merge Q --out M: none of P's trajectories or figures stay.
    let (p1, p2, _) = shards(d.path());
    let q = grid_sweep(d.path(), "q", [15.0, 25.0, 35.0], 4);
    let (q1, q2) = (d.path().join("q1"), d.path().join("q2"));
    run(&q, &q1, &["--shard", "1/2"]);
    run(&q, &q2, &["--shard", "2/2"]);
    let m = d.path().join("m");
    ok(&["merge", s(&p1), s(&p2), "--out", s(&m)]);
    ok(&["plot", s(&m)]);
    assert!(m.join("trajectories/instance-1.csv").exists());
    assert!(m.join("plots/trajectory-instance-1.png").exists());
    std::fs::write(m.join("plots/mine.txt"), "my notes\n").unwrap();
    ok(&["merge", s(&q1), s(&q2), "--out", s(&m)]);
    assert!(!m.join("trajectories/instance-1.csv").exists());
    assert!(m.join("trajectories/instance-4.csv").exists());
    assert!(!m.join("plots/trajectory-instance-1.png").exists());
    assert_eq!(
        read(&m.join("plots/mine.txt")),
        "my notes\n",
        "a user's file stays"
    );

    // run --overwrite --plot: the old figures go with the old run.
    let dir = d.path().join("r");
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    run(&a, &dir, &["--plot"]);
    assert!(dir.join("plots/trajectory-instance-1.png").exists());
    run(&q, &dir, &["--overwrite", "--plot"]);
    assert!(!dir.join("plots/trajectory-instance-1.png").exists());
    assert!(!dir.join("trajectories/instance-1.csv").exists());
    assert!(dir.join("plots/trajectory-instance-4.png").exists());

    // simulate --out S: no figure of an earlier simulate stays beside the new trajectory.
    let one = d.path().join("one");
    let args = [
        "simulate",
        "--from",
        s(&dir),
        "--instance",
        "4",
        "--tier",
        "kernel",
    ];
    ok(&[&args[..], &["--out", s(&one)]].concat());
    assert!(one.join("plots/trajectory.png").exists());
    ok(&["simulate", "--horizon", "1", "--out", s(&one)]);
    assert!(!one.join("plots/trajectory.png").exists());
    assert!(one.join("trajectory.csv").exists());
}

#[test]
fn merge_simulate_and_plot_take_the_folder_lock() {
    let d = tempfile::tempdir().unwrap();
    let (s1, s2, all) = shards(d.path());
    let (m, one) = (d.path().join("m"), d.path().join("one"));
    ok(&["merge", s(&s1), s(&s2), "--out", s(&m)]);
    ok(&["simulate", "--horizon", "1", "--out", s(&one)]);
    ok(&["plot", s(&all)]);
    let me = format!("{}\n", std::process::id()); // this live process holds each lock
    for (folder, args) in [
        (&m, vec!["merge", s(&s1), s(&s2), "--out", s(&m)]),
        (&one, vec!["simulate", "--horizon", "1", "--out", s(&one)]),
        (&all.join("plots"), vec!["plot", s(&all)]),
    ] {
        std::fs::write(folder.join(".lock"), &me).unwrap();
        let err = fails(&args);
        assert!(
            err.contains("is being written by another flexsweep run") && err.contains(s(folder)),
            "{err}"
        );
        std::fs::remove_file(folder.join(".lock")).unwrap();
        ok(&args);
        assert!(!folder.join(".lock").exists(), "the lock is released");
    }
}

#[test]
fn simulate_from_refuses_an_edited_sweep_copy_or_instance_csv() {
    let d = tempfile::tempdir().unwrap();
    let data = d.path().join("data");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::write(data.join("plants.csv"), "plant.l,law.k1\n5.0,10\n5.5,20\n").unwrap();
    let sweep = data.join("csv.toml");
    std::fs::write(
        &sweep,
        "[base]\nlaw = \"ppc\"\n[numerics]\nhorizon_s = 1.0\n[instances]\ncsv = \"plants.csv\"\n",
    )
    .unwrap();
    let dir = d.path().join("r");
    run(&sweep, &dir, &[]);
    assert_eq!(
        read(&dir.join("plants.csv")),
        read(&data.join("plants.csv"))
    );
    // Moved elsewhere, without the original CSV: --from still reproduces the row.
    let moved = d.path().join("moved");
    std::fs::rename(&dir, &moved).unwrap();
    std::fs::remove_dir_all(&data).unwrap();
    let one = d.path().join("one");
    let args = |out: &Path| {
        [
            "simulate",
            "--from",
            s(&moved),
            "--instance",
            "1",
            "--tier",
            "kernel",
            "--out",
        ]
        .iter()
        .map(|a| a.to_string())
        .chain([s(out).to_string()])
        .collect::<Vec<_>>()
    };
    let said = ok(&args(&one).iter().map(|a| a.as_str()).collect::<Vec<_>>());
    assert!(
        said.contains("reproduces the sweep's row exactly"),
        "{said}"
    );
    // An edited CSV copy, or sweep file copy, is refused, naming the plan.
    let csv = moved.join("plants.csv");
    std::fs::write(&csv, "plant.l,law.k1\n5.0,10\n5.5,21\n").unwrap();
    let two = d.path().join("two");
    let err = fails(&args(&two).iter().map(|a| a.as_str()).collect::<Vec<_>>());
    assert!(
        err.contains("instances-csv-hash") && err.contains("plan.txt") && err.contains("edited"),
        "{err}"
    );
    std::fs::write(&csv, "plant.l,law.k1\n5.0,10\n5.5,20\n").unwrap();
    let copy = moved.join("sweep.toml");
    std::fs::write(
        &copy,
        read(&copy).replace("horizon_s = 1.0", "horizon_s = 1.5"),
    )
    .unwrap();
    let err = fails(&args(&two).iter().map(|a| a.as_str()).collect::<Vec<_>>());
    assert!(err.contains("`sweep-hash` was"), "{err}");
    assert!(!two.exists(), "a refused --from wrote its --out");
}

#[test]
fn plot_out_refuses_a_users_folder_unless_overwrite() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let dir = d.path().join("r");
    run(&a, &dir, &[]);
    let mine = d.path().join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("index.md"), "my index\n").unwrap();
    let err = fails(&["plot", s(&dir), "--out", s(&mine)]);
    assert!(
        err.contains("is not empty and was not written by flexsweep plot")
            && err.contains(s(&mine)),
        "{err}"
    );
    assert_eq!(read(&mine.join("index.md")), "my index\n");
    ok(&["plot", s(&dir), "--out", s(&mine), "--overwrite"]);
    assert!(read(&mine.join("index.md")).starts_with("# Figures"));
    ok(&["plot", s(&dir), "--out", s(&mine)]); // now plot's own folder
}

#[test]
fn overwrite_of_a_users_folder_keeps_their_files_under_parts_and_trajectories() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let mine = d.path().join("mine");
    for sub in ["parts", "trajectories"] {
        std::fs::create_dir_all(mine.join(sub)).unwrap();
        std::fs::write(mine.join(sub).join("notes.csv"), "mine\n").unwrap();
    }
    std::fs::write(mine.join("trajectories/instance-1.csv"), "my own table\n").unwrap();
    std::fs::write(mine.join("plan.txt"), "my plan\n").unwrap();
    run(&a, &mine, &["--overwrite"]);
    for f in ["parts/notes.csv", "trajectories/notes.csv"] {
        assert_eq!(read(&mine.join(f)), "mine\n", "{f}");
    }
    // Replaced by the run's own file of that name, as --overwrite says; never deleted.
    assert!(read(&mine.join("trajectories/instance-1.csv")).starts_with("t,theta"));
    // A second --overwrite (the folder is run's now) deletes only what run wrote.
    run(&a, &mine, &["--overwrite"]);
    assert_eq!(read(&mine.join("parts/notes.csv")), "mine\n");
    assert_eq!(parts_of(&mine).len(), 4, "3 parts and the user's file");
}

#[test]
fn a_folder_left_with_only_the_marker_temporary_is_taken_as_empty() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let dir = d.path().join("r");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(".flexsweep..tmp"), "").unwrap(); // a kill while claiming
    run(&a, &dir, &[]);
    assert!(!dir.join(".flexsweep..tmp").exists() || read(&dir.join(".flexsweep")) == "run\n");
    // The same for a stale lock of a writer killed before its marker.
    let other = d.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join(".lock"), "999999999\n").unwrap();
    std::fs::write(other.join(".flexsweep..tmp"), "ru").unwrap();
    run(&a, &other, &[]);
}

#[test]
fn a_zombie_writer_does_not_keep_the_lock() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let dir = d.path().join("r");
    run(&a, &dir, &[]);
    // A child that exits and is not reaped: a zombie, whose /proc entry stays.
    let mut child = Command::new("true").spawn().unwrap();
    let stat = format!("/proc/{}/stat", child.id());
    let t0 = std::time::Instant::now();
    while !std::fs::read_to_string(&stat).is_ok_and(|t| t.contains(") Z")) {
        assert!(
            t0.elapsed().as_secs() < 10,
            "the child did not become a zombie"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::fs::write(dir.join(".lock"), format!("{}\nrun\n", child.id())).unwrap();
    let said = run(&a, &dir, &["--resume"]);
    assert!(said.contains("0 chunks run, 3 already on disk"), "{said}");
    child.wait().unwrap();
}

/// Hostile re-pass: a kill during `--overwrite`'s cleanup (after the trajectories went, before the
/// parts did) left parts whose trajectories were gone, and `--resume` trusted them: exit 0 with
/// `trajectories/` empty. The cleanup now removes parts first, and a part counts as done only
/// with its trajectories on disk. The state is made by hand, as the kill left it.
#[test]
fn resume_reruns_a_part_whose_trajectory_is_missing() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 3);
    let whole_dir = d.path().join("whole");
    run(&a, &whole_dir, &[]);
    let dir = d.path().join("cut");
    run(&a, &dir, &[]);
    for f in ["metrics.csv", "checksum.txt", "summary.md", "run.toml"] {
        std::fs::remove_file(dir.join(f)).unwrap();
    }
    std::fs::remove_file(dir.join("trajectories/instance-3.csv")).unwrap();
    let said = run(&a, &dir, &["--resume"]);
    assert!(
        said.contains("its trajectory instance-3.csv is missing; its instances run again"),
        "{said}"
    );
    assert!(said.contains("1 chunks run, 2 already on disk"), "{said}");
    for f in ["metrics.csv", "trajectories/instance-3.csv"] {
        assert_eq!(read(&dir.join(f)), read(&whole_dir.join(f)), "{f}");
    }
}

/// Hostile re-pass: `simulate --from R --out R --overwrite` replaced R's metrics.csv by its own
/// one-row file, and `plot R --out R --overwrite` re-marked R as plot's, so R could not resume.
/// Both refuse an `--out` that is the folder they read, as `merge` does.
#[test]
fn simulate_from_and_plot_refuse_to_write_into_the_folder_they_read() {
    let d = tempfile::tempdir().unwrap();
    let a = grid_sweep(d.path(), "a", [10.0, 20.0, 30.0], 1);
    let dir = d.path().join("r");
    run(&a, &dir, &[]);
    let whole = read(&dir.join("metrics.csv"));
    let r = s(&dir);
    let simulate = [
        "simulate",
        "--from",
        r,
        "--instance",
        "3",
        "--tier",
        "kernel",
        "--out",
        r,
        "--overwrite",
    ];
    let err = fails(&simulate);
    assert!(err.contains("is the --from results folder"), "{err}");
    let err = fails(&["plot", r, "--out", r, "--overwrite"]);
    assert!(err.contains("is the results folder being plotted"), "{err}");
    assert_eq!(read(&dir.join("metrics.csv")), whole);
    run(&a, &dir, &["--resume"]);
}
