//! Budgets found by a hostile tester (issue 24, second round): a `search` generation too large
//! for this machine's memory, and a `falsify` or `search` whose instance-runs x steps would take
//! days, are refused up front (exit status 1, within a fraction of a second) with the estimate
//! and the key or flag that set it: never an abort on allocation (134), never a silent run of
//! hours.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps")
        .join(name)
}

/// Runs flexsweep; its exit status, stderr and wall time.
fn flexsweep(args: &[&str]) -> (Option<i32>, String, Duration) {
    let start = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).to_string(),
        start.elapsed(),
    )
}

fn assert_refused_quickly(args: &[&str], names: &[&str]) -> String {
    let (code, err, took) = flexsweep(args);
    assert_eq!(code, Some(1), "{args:?}: {err}");
    for n in names {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(took < Duration::from_secs(5), "{args:?} took {took:?}");
    err
}

/// `MemAvailable` of /proc/meminfo in bytes (None where it cannot be read).
fn mem_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

#[test]
fn falsify_budget_of_ten_million_is_refused_with_the_estimate_not_run_for_months() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f");
    let spec = example("falsify_case1.toml");
    let err = assert_refused_quickly(
        &[
            "falsify",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--budget",
            "10000000",
        ],
        &[
            "--budget",
            "10000000",
            "mc_factor",
            "instance-steps",
            "limit of 1e11",
        ],
    );
    // 1e11 instance-steps / 5000 steps (200 s at 0.04 s) / (1 + mc_factor 10 x mc_seeds 3).
    assert!(err.contains("at most 645161"), "{err}");
    assert!(
        !out.exists(),
        "the output folder was claimed before the refusal"
    );
}

#[test]
fn falsify_mc_factor_of_a_thousand_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example("falsify_case1.toml"))
        .unwrap()
        .replace("budget = 600 ", "budget = 100000 ")
        .replace("mc_factor = 10 ", "mc_factor = 1000 ");
    assert!(text.contains("mc_factor = 1000 "));
    let spec = d.path().join("f.toml");
    std::fs::write(&spec, text).unwrap();
    let out = d.path().join("f");
    assert_refused_quickly(
        &[
            "falsify",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &["`mc_factor` 1000", "budget", "300100000 instance-runs"],
    );
}

#[test]
fn search_of_a_billion_instance_runs_is_refused_with_the_estimate() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("sb1");
    let spec = example("search_case1_robust.toml");
    let err = assert_refused_quickly(
        &[
            "search",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--generations",
            "100",
            "--population",
            "80000",
            "--samples",
            "90",
        ],
        &[
            "--generations",
            "--population",
            "--samples",
            "instance-steps",
            "limit of 1e11",
        ],
    );
    // 100 x 80000 candidates and the 100-cell map over 90 draws + 2^5 corners, and the final
    // falsification (4 x the default defend_budget 120).
    let runs = (100 * 80_000 + 100) * (90 + 32) + 4 * 120;
    assert!(err.contains(&format!("{runs} instance-runs")), "{err}");
    assert!(
        !out.exists(),
        "the output folder was claimed before the refusal"
    );
}

#[test]
fn search_generation_beyond_memory_is_refused_before_allocating_not_aborted() {
    // 9.8e6 instances (80000 x 122 samples) of one generation need tens of GiB; a short horizon keeps the work
    // within its limit, so the memory check is the one that must refuse.
    if mem_available().is_some_and(|b| b > 96 << 30) {
        eprintln!("skipped: this machine could hold the generation");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example("search_case1_robust.toml"))
        .unwrap()
        .replace("horizon_s = 200.0", "horizon_s = 0.2");
    assert!(text.contains("horizon_s = 0.2"));
    let spec = d.path().join("s.toml");
    std::fs::write(&spec, text).unwrap();
    let out = d.path().join("sb1");
    let err = assert_refused_quickly(
        &[
            "search",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--generations",
            "1",
            "--population",
            "80000",
            "--samples",
            "90",
        ],
        &[
            "--population",
            "80000 x 122 samples",
            "of memory",
            "at most ",
        ],
    );
    assert!(!err.contains("instance-steps"), "{err}");
    assert!(
        !out.exists(),
        "the output folder was claimed before the refusal"
    );
}

#[test]
fn the_examples_fit_well_within_the_work_limit() {
    use flexsweep::workload::MAX_INSTANCE_STEPS;
    let f = flexsweep::falsify::load_falsify(&example("falsify_case1.toml")).unwrap();
    let setup = f.setup().unwrap();
    f.refuse_beyond_limits(&setup).unwrap();
    let work = f.budget as u128 * (1 + (f.mc_factor * f.mc_seeds) as u128) * setup.steps as u128;
    assert!(work * 100 < MAX_INSTANCE_STEPS, "falsify_case1: {work}");
    let s = flexsweep::search::load_search(&example("search_case1_robust.toml")).unwrap();
    let setup = flexsweep::search::refuse_beyond_limits(&s).unwrap();
    let runs = (s.generations * s.population + s.map_cells * s.map_cells) * s.samples.len();
    let work = runs as u128 * setup.steps as u128;
    assert!(
        work * 100 < MAX_INSTANCE_STEPS,
        "search_case1_robust: {work}"
    );
}
