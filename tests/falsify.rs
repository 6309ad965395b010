//! `flexsweep falsify` on a small box with a worst corner known by brute force (CPU backend, short
//! horizon): the falsification finds a case at least as bad as the worst point of a fine grid over
//! the box, no better than a Monte Carlo run with ten times its budget would, and its witness is
//! reproduced by worst.toml and confirmed on the truth tier.

use flexsweep::engine::{Backend, Precision};
use flexsweep::falsify::{load_falsify, run_falsify, Objective};
use flexsweep::scheme::prepare_rows;
use std::path::{Path, PathBuf};
use std::process::Command;

// Case 1's gains on a 60 s horizon: max |e|/rho grows with the beam length and the torque delay
// (checked by the brute-force grid below), so the worst case of the box is its (l = 6,
// delay = 0.1) vertex.
const SMALL: &str = r#"
[falsify]
name = "small"
seed = 5
budget = 48
population = 8
mc_factor = 10

[base]
case = 1
law = "ppc"

[box]
"plant.l" = [4.0, 6.0]
"und.torque_delay_s" = [0.0, 0.1]

[numerics]
horizon_s = 60.0
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn falsification_finds_the_worst_corner_of_a_small_box() {
    let d = tempfile::tempdir().unwrap();
    let spec = load_falsify(&write(d.path(), "small.toml", SMALL)).unwrap();
    assert_eq!(spec.objective, Objective::MaxEOverRho);
    let setup = spec.setup().unwrap();
    // Brute force: a 9 x 6 grid over the box.
    let grid: Vec<Vec<f64>> = (0..9)
        .flat_map(|i| (0..6).map(move |j| vec![i as f64 / 8.0, j as f64 / 5.0]))
        .collect();
    let rows: Vec<(u32, flexsweep::params::Instance)> = grid
        .iter()
        .map(|u| (0, spec.instance(u).unwrap()))
        .collect();
    let batch = prepare_rows(&rows, &setup, &spec.numerics, &[]);
    let m = Backend::Cpu
        .run(&batch, Precision::F64, &|_| {})
        .unwrap()
        .metrics;
    let (gi, gmax) = m
        .iter()
        .enumerate()
        .map(|(i, x)| (i, x.max_e_over_rho))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert_eq!(
        grid[gi],
        vec![1.0, 1.0],
        "the worst grid point is the (l = 6, delay = 0.1) vertex: grid max {gmax} at {:?}",
        grid[gi]
    );

    let r = run_falsify(&spec, &Backend::Cpu, Precision::F64).unwrap();
    let w = &r.evaluations[r.worst];
    assert!(r.falsify_runs <= 48, "{} runs", r.falsify_runs);
    // At least as bad as the grid's worst (the same vertex, evaluated exactly: equal bits).
    assert!(
        w.objective >= gmax,
        "falsification {} < grid {gmax}",
        w.objective
    );
    assert_eq!(w.point, vec![6.0, 0.1]);
    // Monte Carlo with 10x the budget does not do better (it never lands exactly on the vertex).
    let mc = &r.evaluations[r.worst_mc.unwrap()];
    assert_eq!(r.mc_runs, 10 * r.falsify_runs);
    assert!(
        mc.objective <= w.objective,
        "Monte Carlo {} > falsification {}",
        mc.objective,
        w.objective
    );
    // The truth tier confirms the witness within the modal kernel's accuracy target (0.15 %).
    let t = r.truth.unwrap().max_e_over_rho;
    assert!(
        (t - w.objective).abs() <= 1.5e-3 * t,
        "truth {t} vs kernel {}",
        w.objective
    );
}

#[test]
fn falsify_command_writes_its_report_and_a_reproducing_sweep() {
    let d = tempfile::tempdir().unwrap();
    let f = write(d.path(), "small.toml", SMALL);
    let out = d.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args([
            "falsify",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("falsify.md")).unwrap();
    assert!(
        md.contains("**Worst case found**")
            && md.contains("**Against Monte Carlo at the same budget**")
            && md.contains("**Against Monte Carlo**")
            && md.contains("**On the truth tier**")
            && md.contains("the verdict is confirmed"),
        "{md}"
    );
    assert!(
        out.join("figures/convergence.png").exists()
            && out.join("witness/trajectory.csv").exists()
            && out.join("witness/plots/trajectory.png").exists()
    );
    let ev = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
    assert!(
        ev.starts_with(
            "method,run,plant.l,und.torque_delay_s,objective_max_e_over_rho,max_e_over_rho"
        ),
        "{}",
        ev.lines().next().unwrap()
    );
    assert_eq!(
        ev.lines().filter(|l| l.starts_with("monte_carlo,")).count(),
        10 * ev.lines().filter(|l| l.starts_with("falsify,")).count()
    );
    // worst.toml reproduces the witness on the kernel tier, bit for bit.
    let worst_line = ev
        .lines()
        .filter(|l| l.starts_with("falsify,"))
        .max_by(|a, b| {
            let v = |l: &str| l.split(',').nth(4).unwrap().parse::<f64>().unwrap();
            v(a).total_cmp(&v(b))
        });
    let worst_value = worst_line.unwrap().split(',').nth(5).unwrap().to_string();
    let sweep = flexsweep::sweep::load(&out.join("worst.toml")).unwrap();
    let setup = sweep.setup;
    let batch = prepare_rows(&[(0, sweep.instance(0))], &setup, &sweep.numerics, &[]);
    let m = Backend::Cpu
        .run(&batch, Precision::F64, &|_| {})
        .unwrap()
        .metrics[0];
    assert_eq!(m.fields()[0], worst_value);
    // A bad box key is located.
    let bad = write(d.path(), "bad.toml", "[box]\n\"law.k1\" = [1.0, 2.0]\n");
    let e = load_falsify(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml:2") && e.contains("expected one of plant.l"),
        "{e}"
    );
}

/// With `stop_at_violation`, the search stops at the first violation it finds (a PID loop behind
/// a long delay leaves the envelope over most of this box).
#[test]
fn stops_at_the_first_violation_when_asked() {
    let d = tempfile::tempdir().unwrap();
    let text = "[falsify]\nbudget = 400\npopulation = 8\nmc_factor = 0\nstop_at_violation = true\n[base]\ncase = 1\nlaw = \"pid\"\n[box]\n\"plant.l\" = [4.0, 6.0]\n\"und.torque_delay_s\" = [0.0, 0.3]\n[numerics]\nhorizon_s = 40.0\n";
    let spec = load_falsify(&write(d.path(), "v.toml", text)).unwrap();
    let r = run_falsify(&spec, &Backend::Cpu, Precision::F64).unwrap();
    let w = &r.evaluations[r.worst];
    assert!(w.objective >= 1.0, "a violation: {}", w.objective);
    assert!(
        r.falsify_runs <= 16,
        "stopped after the generation that found it, not at the budget: {} runs",
        r.falsify_runs
    );
    assert_eq!(r.mc_runs, 0);
}

/// Issue 23: box delays used to be snapped to the kernel's 0.02 s grid, so a box [0, 0.15] never
/// tried 0.15 (its corner gave max |e|/rho 0.9869, worse than the reported worst, 0.9866). A delay
/// is drawn continuously now: the box's ends and any point between are evaluated as they are.
#[test]
fn falsify_reaches_the_ends_of_a_delay_box() {
    let d = tempfile::tempdir().unwrap();
    let text = "[falsify]\nbudget = 40\n[base]\ncase = 1\n[box]\n\"und.torque_delay_s\" = [0.0, 0.15]\n[numerics]\nhorizon_s = 10.0\n";
    let spec = load_falsify(&write(d.path(), "delay.toml", text)).unwrap();
    for (u, want) in [(1.0, 0.15), (0.0, 0.0), (0.3, 0.045), (0.0071, 0.001065)] {
        let inst = spec.instance(&[u]).unwrap();
        assert!(
            (inst.und.torque_delay_s - want).abs() <= 1e-15,
            "u = {u}: delay {} against {want}",
            inst.und.torque_delay_s
        );
    }
}

/// Issue 26: a box whose long delays diverge. The convergence figure keeps the diverged runs (on
/// its `diverged` row above the axis break, not dropped), and falsify.md states the vertices
/// tried and Monte Carlo's worst at equal and at mc_factor x the budget over its 3 seeds.
#[test]
fn diverged_runs_stay_on_the_convergence_figure_and_the_report_gives_vertices_and_seed_spread() {
    let d = tempfile::tempdir().unwrap();
    let text = "[falsify]\nbudget = 16\npopulation = 8\nmc_factor = 2\n[base]\ncase = 1\nlaw = \"ppc\"\n[box]\n\"und.torque_delay_s\" = [0.9, 1.2]\n[numerics]\nhorizon_s = 40.0\n";
    let f = write(d.path(), "long_delay.toml", text);
    let out = d.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args([
            "falsify",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--backend", "cpu"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ev = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
    let diverged = ev
        .lines()
        .filter(|l| l.starts_with("falsify,") && l.contains(",inf,"))
        .count();
    assert!(diverged > 0, "the box diverges: {ev}");
    let svg = std::fs::read_to_string(out.join("figures/convergence.svg")).unwrap();
    // The row's label (no legend entry or tick of the figure says "diverged" otherwise).
    assert!(
        svg.contains("\ndiverged\n"),
        "no diverged row on the convergence figure"
    );
    let md = std::fs::read_to_string(out.join("falsify.md")).unwrap();
    assert!(
        md.contains("**Vertices of the box**: 2 of its 2^1 = 2 vertices evaluated, all of them in generation 0; the worst of them: max_e_over_rho = diverged"),
        "{md}"
    );
    assert!(md.contains("**Monte Carlo over 3 seeds**"), "{md}");
    // One row per budget, each with the three seeds' worst.
    let runs = ev.lines().filter(|l| l.starts_with("falsify,")).count();
    for row in ["| the same as the falsification | ", "| 2x | "] {
        let line = md
            .lines()
            .find(|l| l.starts_with(row))
            .unwrap_or_else(|| panic!("{row}: {md}"));
        let cells: Vec<&str> = line[row.len()..].split(" | ").collect();
        let per_seed = if row.contains("2x") { 2 * runs } else { runs };
        assert_eq!(cells[0], per_seed.to_string(), "{line}");
        assert_eq!(cells[1].split(", ").count(), 3, "{line}");
    }
    // Each seed's draws are in evaluations.csv under its own method name.
    for m in ["monte_carlo,", "monte_carlo_2,", "monte_carlo_3,"] {
        assert_eq!(
            ev.lines().filter(|l| l.starts_with(m)).count(),
            2 * runs,
            "{m}"
        );
    }
}
