//! Convergence of the kernel tier to the truth tier: prints the tables of `docs/convergence.md`.
//!
//!     cargo run --release --example convergence
//!
//! Everything is seeded (SplitMix64 seeds 42 and 77, the draws of `tests/modal.rs`), so the tables
//! are the same on every machine; only the wall times (table E and the section times on stderr)
//! depend on it. The truth runs go through rayon, the kernel runs through the CPU backend (f64),
//! which is rayon-parallel over the instances of a batch.
//!
//! Tables:
//! - the truth's floor on 20 random instances, 100 s: 16 against 24 elements, tol 1e-9 against 1e-10;
//! - A: modal kernel, elastic mode count m = 1, 2, 3, 4, 6, 8, 12 and automatic, each instance at its
//!   automatic step, against the truth tier (16 Hermite elements) on those instances;
//! - B: the same instances (those whose delay is zero or >= 0.08 s) as one batch, automatic modes,
//!   dt = 0.08 .. 0.005 s: deviations, observed orders against the truth floor, and the kernel's
//!   successive differences (its order without the truth);
//! - C: order in time where the law is smooth (paper Case 1 ppc, Case 2 pid, no UND, 40 s, 5 modes);
//! - D: 48 tight envelopes (proposed law, no noise or delay), 80 s: verdicts, clamps, peaks and
//!   deviations, truth at 8 / 16 elements and two clamps, kernel from its default step to 0.31 ms;
//! - E: wall time of the batch, modal vs fd (N = 16), 20 and 200 instances;
//! - F: the fd scheme against the truth tier on Case 1 ppc, 40 s, N = 8 .. 64, and its time error.
//!
//! About 4 minutes on 2 cores, almost all of it truth runs.

mod support;

use flexsweep::conform::random_instance;
use flexsweep::engine::{simulate_kernel, Backend, Precision};
use flexsweep::metrics::Metrics;
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::scheme::prepare_batch;
use flexsweep::truth::{simulate_truth, TruthOptions};
use std::time::Instant;
use support::*;

const RANDOM_COUNT: usize = 20;
const RANDOM_HORIZON: f64 = 100.0;
const TIGHT_COUNT: usize = 48;
const TIGHT_HORIZON: f64 = 80.0;

/// Each instance as its own batch (its own automatic step and mode count, as `simulate --tier
/// kernel` does); returns the metrics and the range of steps and of mode counts.
fn kernel_each(
    insts: &[Instance],
    ids: &[u32],
    num: &Numerics,
) -> (Vec<Metrics>, (f64, f64), (usize, usize)) {
    let runs: Vec<(Metrics, f64, usize)> = insts
        .iter()
        .zip(ids)
        .map(|(i, &id)| {
            let (m, dt, modes) = kernel_batch(std::slice::from_ref(i), &[id], num);
            (m[0], dt, modes)
        })
        .collect();
    let dts = runs.iter().map(|r| r.1);
    let ms = runs.iter().map(|r| r.2);
    let dt_range = (
        dts.clone().fold(f64::INFINITY, f64::min),
        dts.fold(0.0, f64::max),
    );
    let m_range = (ms.clone().min().unwrap(), ms.max().unwrap());
    (runs.into_iter().map(|r| r.0).collect(), dt_range, m_range)
}

/// `deviation(a, b)` with the tips masked where the truth `mask` is below the floor (for the
/// kernel against itself).
fn deviation_masked(a: &[Metrics], b: &[Metrics], mask: &[Metrics]) -> Dev {
    let a2: Vec<Metrics> = a
        .iter()
        .zip(mask)
        .map(|(x, t)| {
            let mut x = *x;
            if t.tip_min_m.abs() <= TIP_FLOOR {
                x.tip_min_m = 0.0;
            }
            if t.tip_max_m.abs() <= TIP_FLOOR {
                x.tip_max_m = 0.0;
            }
            x
        })
        .collect();
    deviation(&a2, b)
}

fn order_cell(e1: f64, e2: f64, floor: f64) -> String {
    if e1 <= 3.0 * floor || e2 <= 3.0 * floor {
        "floor".to_string()
    } else {
        format!("{:.2}", (e1 / e2).log2())
    }
}

fn section(name: &str, t0: Instant) {
    eprintln!("[{name} done at {:.0} s]", t0.elapsed().as_secs_f64());
}

fn main() {
    let t_all = Instant::now();
    println!("# flexsweep convergence tables");
    println!();
    println!(
        "rayon threads: {}; kernels: CPU backend (`Backend::Cpu`), f64.",
        rayon::current_num_threads()
    );
    println!();
    let t16 = TruthOptions {
        elements: 16,
        ..Default::default()
    };
    let (set, floor) = truth_floor(random_set(), &t16, t_all);
    mode_count_table(&set);
    section("A", t_all);
    step_tables(&set, &floor);
    section("B", t_all);
    smooth_order_table();
    section("C", t_all);
    tight_envelope_table(&t16, t_all);
    section("D", t_all);
    speed_table(&set);
    section("E", t_all);
    fd_table(&t16);
    section("F", t_all);
    println!("Total wall time: {:.0} s.", t_all.elapsed().as_secs_f64());
}

/// The random instances with their ids (noise keys) and numerics, and (once run) their truths
/// at 16 and 24 elements.
struct RandomSet {
    insts: Vec<Instance>,
    ids: Vec<u32>,
    num: Numerics,
    /// The reference: truth at 16 elements, tol 1e-9.
    truth: Vec<Metrics>,
    /// Truth at 24 elements.
    truth24: Vec<Metrics>,
}

/// The truth's floor: per metric the larger deviation of the two finer truths from the
/// reference (relative for the first four, s for the first violation and the settling time).
struct Floor {
    rel: Vec<f64>,
    first_violation: f64,
    settling: f64,
}

/// The random instances (seed 42: the first 14 are those of tests/modal.rs), printed as a
/// table; their truths are not run yet.
fn random_set() -> RandomSet {
    let mut rng = SplitMix64::new(42);
    let insts: Vec<Instance> = (0..RANDOM_COUNT)
        .map(|_| random_instance(&mut rng, false))
        .collect();
    let ids: Vec<u32> = (0..RANDOM_COUNT as u32).collect();
    let num = horizon(RANDOM_HORIZON);
    println!("Random instances: SplitMix64 seed 42, `flexsweep::conform::random_instance(rng, false)`, {RANDOM_HORIZON} s; instance id (noise key) = index.");
    println!();
    println!("| # | law | delay (s) | noise: sine amp, freq; random std | rho_inf | beta |");
    println!("|---|---|---|---|---|---|");
    for (k, i) in insts.iter().enumerate() {
        let nz = &i.und.noise;
        let noise = if nz.sine_amp == 0.0 && nz.random_std == 0.0 {
            "-".to_string()
        } else {
            format!(
                "{:.1e}, {:.2}; {:.1e}",
                nz.sine_amp, nz.sine_freq, nz.random_std
            )
        };
        println!(
            "| {k} | {} | {:.3} | {noise} | {:.4} | {:.4} |",
            i.law.name(),
            i.und.torque_delay_s,
            i.envelope.rho_inf,
            i.envelope.beta
        );
    }
    println!();
    RandomSet {
        insts,
        ids,
        num,
        truth: Vec::new(),
        truth24: Vec::new(),
    }
}

/// Runs the truths of `set` (16 and 24 elements, tol 1e-10) and prints the truth-floor table.
fn truth_floor(set: RandomSet, t16: &TruthOptions, t_all: Instant) -> (RandomSet, Floor) {
    let RandomSet {
        insts, ids, num, ..
    } = set;
    let truth = truth_runs(&insts, &ids, &num, t16);
    section("truth, 16 elements", t_all);
    let truth24 = truth_runs(
        &insts,
        &ids,
        &num,
        &TruthOptions {
            elements: 24,
            ..Default::default()
        },
    );
    section("truth, 24 elements", t_all);
    let truth_tol = truth_runs(
        &insts,
        &ids,
        &Numerics {
            truth_tol: 1e-10,
            ..num
        },
        t16,
    );
    section("truth, tol 1e-10", t_all);
    let f_el = deviation(&truth24, &truth);
    let f_tol = deviation(&truth_tol, &truth);
    let leaving = truth
        .iter()
        .filter(|m| m.first_violation_s.is_some())
        .count();

    println!("## Truth floor (all {RANDOM_COUNT} random instances)");
    println!();
    println!("Deviation of the reference (truth, 16 elements, tol 1e-9) from a finer truth. Truth (16 el.) reports {leaving} of {RANDOM_COUNT} leaving.");
    println!();
    println!("| finer truth | {DEV_HEADER} |");
    println!("|---|{DEV_RULE}|");
    println!("| 24 elements | {} |", dev_cells(&f_el));
    println!("| tol 1e-10 | {} |", dev_cells(&f_tol));
    println!();
    println!("{}", worst_line("16 vs 24 elements", &f_el, &ids));
    println!();
    let floor = Floor {
        rel: (0..4).map(|j| f_el.rel[j].max(f_tol.rel[j])).collect(),
        first_violation: f_el.first_violation.max(f_tol.first_violation).max(1e-6),
        settling: f_el.settling.max(f_tol.settling).max(1e-6),
    };
    let set = RandomSet {
        insts,
        ids,
        num,
        truth,
        truth24,
    };
    (set, floor)
}

/// A: each instance at its own automatic step, over the elastic mode counts.
fn mode_count_table(set: &RandomSet) {
    let RandomSet {
        insts,
        ids,
        num,
        truth,
        truth24,
    } = set;
    let num = *num;
    println!("## A. Elastic mode count, automatic step (each instance its own batch), vs truth (16 elements)");
    println!();
    println!("| elastic modes | dt (s) | {DEV_HEADER} |");
    println!("|---|---|{DEV_RULE}|");
    let mut notes = Vec::new();
    for m in [
        Some(1),
        Some(2),
        Some(3),
        Some(4),
        Some(6),
        Some(8),
        Some(12),
        None,
    ] {
        let (k, dtr, mr) = kernel_each(insts, ids, &Numerics { modes: m, ..num });
        let d = deviation(truth, &k);
        let label = match m {
            Some(m) => m.to_string(),
            None => format!("auto ({}-{})", mr.0, mr.1),
        };
        println!(
            "| {label} | {:.4}-{:.4} | {} |",
            dtr.0,
            dtr.1,
            dev_cells(&d)
        );
        notes.push(worst_line(&label, &d, ids));
        if m.is_none() {
            let d24 = deviation(truth24, &k);
            println!(
                "| auto, vs truth 24 el. | {:.4}-{:.4} | {} |",
                dtr.0,
                dtr.1,
                dev_cells(&d24)
            );
            notes.push(worst_line("auto vs truth 24 el.", &d24, ids));
        }
    }
    // The whole set as one batch: one step and one mode count for all (as a sweep plans).
    let (kb, dtb, mb) = kernel_batch(insts, ids, &num);
    let d = deviation(truth, &kb);
    println!("| auto, one batch ({mb}) | {dtb:.4} | {} |", dev_cells(&d));
    notes.push(worst_line("one batch", &d, ids));
    println!();
    for n in notes {
        println!("{n}");
    }
    println!();
}

/// B: the instances whose delay is zero or >= 0.08 s as one batch over the steps, their
/// observed orders against the truth floor, and the kernel's successive differences.
fn step_tables(set: &RandomSet, floor: &Floor) {
    let RandomSet {
        insts, ids, truth, ..
    } = set;
    let num = set.num;
    let sel: Vec<usize> = (0..RANDOM_COUNT)
        .filter(|&k| insts[k].und.torque_delay_s == 0.0 || insts[k].und.torque_delay_s >= 0.08)
        .collect();
    let si: Vec<Instance> = sel.iter().map(|&k| insts[k]).collect();
    let sid: Vec<u32> = sel.iter().map(|&k| ids[k]).collect();
    let st: Vec<Metrics> = sel.iter().map(|&k| truth[k]).collect();
    println!("## B. Step, automatic modes (one batch), vs truth (16 elements)");
    println!();
    let excluded: Vec<String> = (0..RANDOM_COUNT)
        .filter(|k| !sel.contains(k))
        .map(|k| format!("#{k}"))
        .collect();
    println!(
        "Instances with delay 0 or >= 0.08 s: {} of {RANDOM_COUNT} (left out: {}).",
        sel.len(),
        excluded.join(", ")
    );
    println!();
    println!("| dt asked (s) | dt used (s) | modes | {DEV_HEADER} |");
    println!("|---|---|---|{DEV_RULE}|");
    let mut devs = Vec::new();
    let mut runs = Vec::new();
    let mut notes = Vec::new();
    let dts = [0.08, 0.04, 0.02, 0.01, 0.005];
    for &dt in &dts {
        let (k, dtu, m) = kernel_batch(
            &si,
            &sid,
            &Numerics {
                dt: Some(dt),
                ..num
            },
        );
        let d = deviation(&st, &k);
        println!("| {dt} | {dtu:.5} | {m} | {} |", dev_cells(&d));
        notes.push(worst_line(&format!("dt {dt}"), &d, &sid));
        devs.push(d);
        runs.push(k);
    }
    let (k, dtu, m) = kernel_batch(&si, &sid, &num);
    let d = deviation(&st, &k);
    println!("| auto | {dtu:.5} | {m} | {} |", dev_cells(&d));
    notes.push(worst_line("auto", &d, &sid));
    // The step's limit with more modes: what is left is truncation and the truth's floor.
    let (k, dtu, m) = kernel_batch(
        &si,
        &sid,
        &Numerics {
            dt: Some(0.005),
            modes: Some(12),
            ..num
        },
    );
    let d = deviation(&st, &k);
    println!("| 0.005 | {dtu:.5} | {m} | {} |", dev_cells(&d));
    notes.push(worst_line("dt 0.005, 12 modes", &d, &sid));
    println!();
    for n in notes {
        println!("{n}");
    }
    println!();
    step_order_table(&dts, &devs, floor);
    step_self_table(&dts, &runs, &st);
}

/// B's observed orders: log2 of successive worst deviations from the truth.
fn step_order_table(dts: &[f64], devs: &[Dev], floor: &Floor) {
    let (floor_rel, floor_fv, floor_st) = (&floor.rel, floor.first_violation, floor.settling);
    println!("Observed order log2(err(dt) / err(dt/2)) of the worst deviations above; `floor` where either is below 3x the truth floor (the larger of the two rows of the truth-floor table):");
    println!();
    println!("| dt -> dt/2 | max_e_over_rho | tip_min_m | tip_max_m | theta_max_rad | first_violation_s | settling_time_s |");
    println!("|---|---|---|---|---|---|---|");
    for w in 0..dts.len() - 1 {
        let (a, b) = (&devs[w], &devs[w + 1]);
        let mut cells: Vec<String> = (0..4)
            .map(|j| order_cell(a.rel[j], b.rel[j], floor_rel[j]))
            .collect();
        cells.push(order_cell(a.first_violation, b.first_violation, floor_fv));
        cells.push(order_cell(a.settling, b.settling, floor_st));
        println!("| {} -> {} | {} |", dts[w], dts[w + 1], cells.join(" | "));
    }
    println!();
}

/// B's kernel against itself: successive differences over the steps and their ratios.
fn step_self_table(dts: &[f64], runs: &[Vec<Metrics>], st: &[Metrics]) {
    println!("The kernel against itself: worst over the instances of |k(dt) - k(dt/2)| (relative; absolute in s for the last two), no truth involved:");
    println!();
    println!("| dt -> dt/2 | {DEV_HEADER} |");
    println!("|---|{DEV_RULE}|");
    let selfd: Vec<Dev> = (0..dts.len() - 1)
        .map(|w| deviation_masked(&runs[w + 1], &runs[w], st))
        .collect();
    for w in 0..dts.len() - 1 {
        println!(
            "| {} -> {} | {} |",
            dts[w],
            dts[w + 1],
            dev_cells(&selfd[w])
        );
    }
    let ratio = |a: f64, b: f64| {
        if b > 0.0 {
            format!("{:.2}", a / b)
        } else {
            "-".to_string()
        }
    };
    for w in 0..dts.len() - 2 {
        let (a, b) = (&selfd[w], &selfd[w + 1]);
        let mut cells: Vec<String> = (0..4).map(|j| ratio(a.rel[j], b.rel[j])).collect();
        cells.push(ratio(a.first_violation, b.first_violation));
        cells.push(ratio(a.settling, b.settling));
        println!(
            "| ratio {} / {} | {} | - |",
            dts[w],
            dts[w + 1],
            cells.join(" | ")
        );
    }
    println!();
}

/// C: order in time where the law is smooth (paper cases, no UND, 40 s, 5 modes).
fn smooth_order_table() {
    println!("## C. Order in time where the law is smooth (no UND, 40 s, 5 elastic modes)");
    println!();
    let cdts = [0.08, 0.04, 0.02, 0.01, 0.005];
    println!(
        "Successive differences d(dt, dt/2) = |k(dt) - k(dt/2)|; a ratio of 4 is second order."
    );
    println!();
    println!("| run | metric | value at 0.005 s | d(0.08, 0.04) | d(0.04, 0.02) | d(0.02, 0.01) | d(0.01, 0.005) | ratios |");
    println!("|---|---|---|---|---|---|---|---|");
    for (case, law) in [(1, "ppc"), (2, "pid")] {
        let inst = Instance::paper(case, law, false).unwrap();
        let runs: Vec<Metrics> = cdts
            .iter()
            .map(|&dt| {
                simulate_kernel(
                    &inst,
                    &Numerics {
                        horizon_s: 40.0,
                        dt: Some(dt),
                        modes: Some(5),
                        ..Numerics::default()
                    },
                    "cpu",
                    "f64",
                )
                .unwrap()
                .0
            })
            .collect();
        for name in ["theta_max_rad", "e_final_rad", "effort_tau_n2m2s"] {
            let v: Vec<f64> = runs.iter().map(|m| m.value(name).unwrap()).collect();
            let d: Vec<f64> = v.windows(2).map(|w| (w[0] - w[1]).abs()).collect();
            let r: Vec<String> = d
                .windows(2)
                .map(|w| format!("{:.2}", w[0] / w[1]))
                .collect();
            println!(
                "| case {case} {law} | {name} | {:.7e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {} |",
                v[4],
                d[0],
                d[1],
                d[2],
                d[3],
                r.join(", ")
            );
        }
    }
    println!();
}

/// The truths of the tight set: at default options, tol 1e-10, 16 elements, and 16 elements
/// with clamp_delta 1e-9.
struct TightTruths {
    default: Vec<Metrics>,
    tol: Vec<Metrics>,
    elements16: Vec<Metrics>,
    elements16_clamp: Vec<Metrics>,
}

/// D's truth runs on `tight` (ids `tids`, numerics `tnum`).
fn tight_truths(
    tight: &[Instance],
    tids: &[u32],
    tnum: Numerics,
    t16: &TruthOptions,
) -> TightTruths {
    let tt = truth_runs(tight, tids, &tnum, &TruthOptions::default());
    let tt_tol = truth_runs(
        tight,
        tids,
        &Numerics {
            truth_tol: 1e-10,
            ..tnum
        },
        &TruthOptions::default(),
    );
    let tt16 = truth_runs(tight, tids, &tnum, t16);
    let tt16d = truth_runs(
        tight,
        tids,
        &Numerics {
            clamp_delta: 1e-9,
            ..tnum
        },
        t16,
    );
    TightTruths {
        default: tt,
        tol: tt_tol,
        elements16: tt16,
        elements16_clamp: tt16d,
    }
}

/// D's outcome cells of a run: the instances that leave (first violation), those with clamped
/// samples (count), how many come within 1 % of the envelope, and the largest max_e_over_rho.
fn outcome_cells(ms: &[Metrics]) -> String {
    let leave: Vec<String> = ms
        .iter()
        .enumerate()
        .filter(|(_, m)| !m.inside_envelope())
        .map(|(k, m)| format!("#{k} at {:.3} s", m.first_violation_s.unwrap_or(f64::NAN)))
        .collect();
    let clamped: Vec<String> = ms
        .iter()
        .enumerate()
        .filter(|(_, m)| m.clamped_steps > 0)
        .map(|(k, m)| format!("#{k}: {}", m.clamped_steps))
        .collect();
    let listed = |l: Vec<String>| {
        if l.is_empty() {
            "0".to_string()
        } else {
            format!("{} ({})", l.len(), l.join(", "))
        }
    };
    let close = ms.iter().filter(|m| m.max_e_over_rho > 0.99).count();
    let peak = ms.iter().map(|m| m.max_e_over_rho).fold(0.0, f64::max);
    format!(
        "{} | {} | {close} | {peak:.7}",
        listed(leave),
        listed(clamped)
    )
}

/// D: tight envelopes, the truth at finer options and the kernel down to 0.31 ms.
fn tight_envelope_table(t16: &TruthOptions, t_all: Instant) {
    let mut rng = SplitMix64::new(77);
    let tight: Vec<Instance> = (0..TIGHT_COUNT)
        .map(|_| random_instance(&mut rng, true))
        .collect();
    let tids: Vec<u32> = (0..TIGHT_COUNT as u32).collect();
    let tnum = horizon(TIGHT_HORIZON);
    let truths = tight_truths(&tight, &tids, tnum, t16);
    let tt = &truths.default;
    section("truth, tight", t_all);
    println!("## D. Tight envelopes ({TIGHT_COUNT} instances, seed 77, `flexsweep::conform::random_instance(rng, true)`, {TIGHT_HORIZON} s)");
    println!();
    println!("Deviations against the truth at default options (8 elements, tol 1e-9, clamp_delta 1e-6); its own rows: the finer truths against it.");
    println!();
    println!("| run | dt (s) | modes | leave (first violation) | with clamped samples (count) | max_e_over_rho > 0.99 | largest max_e_over_rho | {DEV_HEADER} |");
    println!("|---|---|---|---|---|---|---|{DEV_RULE}|");
    println!(
        "| truth, default | - | - | {} | - | - | - | - | - | - | - |",
        outcome_cells(tt)
    );
    let mut notes = Vec::new();
    for (label, ms) in [
        ("truth, tol 1e-10", &truths.tol),
        ("truth, 16 el.", &truths.elements16),
        ("truth, 16 el., clamp_delta 1e-9", &truths.elements16_clamp),
    ] {
        let d = deviation(tt, ms);
        println!(
            "| {label} | - | - | {} | {} |",
            outcome_cells(ms),
            dev_cells(&d)
        );
        notes.push(worst_line(label, &d, &tids));
    }
    for dt in [
        None,
        Some(0.0025),
        Some(0.00125),
        Some(0.000625),
        Some(0.0003125),
    ] {
        let (k, dtu, m) = kernel_batch(&tight, &tids, &Numerics { dt, ..tnum });
        let d = deviation(tt, &k);
        let label = if dt.is_none() {
            "kernel, default"
        } else {
            "kernel"
        };
        println!(
            "| {label} | {dtu:.4e} | {m} | {} | {} |",
            outcome_cells(&k),
            dev_cells(&d)
        );
        notes.push(worst_line(&format!("kernel dt {dtu:.4e}"), &d, &tids));
    }
    println!();
    for n in notes {
        println!("{n}");
    }
    println!();
}

/// E: wall time of the batch, modal against fd, 20 and 200 instances.
fn speed_table(set: &RandomSet) {
    let (insts, ids, num) = (&set.insts, &set.ids, set.num);
    println!("## E. Wall time of the batch, {RANDOM_HORIZON} s, CPU backend, f64 (prepare + run, best of 5)");
    println!();
    println!("| scheme | instances | dt (s) | steps | wall (s) |");
    println!("|---|---|---|---|---|");
    let rows: Vec<(u32, Instance)> = ids.iter().zip(insts).map(|(&id, i)| (id, *i)).collect();
    let rows10: Vec<(u32, Instance)> = (0..10u32)
        .flat_map(|r| {
            rows.iter()
                .map(move |(id, i)| (id + r * RANDOM_COUNT as u32, *i))
        })
        .collect();
    for rs in [&rows, &rows10] {
        let mut walls = Vec::new();
        for (label, n) in [
            ("modal, default", num),
            (
                "fd, N = 16",
                Numerics {
                    scheme: KernelScheme::Fd,
                    elements: 16,
                    ..num
                },
            ),
        ] {
            let mut best = f64::INFINITY;
            let mut setup = None;
            for _ in 0..5 {
                let t0 = Instant::now();
                let batch = prepare_batch(rs, &n, &[]).expect("batch");
                Backend::Cpu
                    .run(&batch, Precision::F64, &|_| {})
                    .expect("run");
                best = best.min(t0.elapsed().as_secs_f64());
                setup = Some(batch.setup);
            }
            let s = setup.unwrap();
            println!(
                "| {label} | {} | {:.4e} | {} | {best:.4} |",
                rs.len(),
                s.dt,
                s.steps
            );
            walls.push(best);
        }
        println!(
            "| fd / modal | {} | | | {:.1}x |",
            rs.len(),
            walls[1] / walls[0]
        );
    }
    println!();
}

/// F: the fd scheme against the truth over N, and its time error at N = 8.
fn fd_table(t16: &TruthOptions) {
    println!("## F. fd scheme vs truth (16 elements), paper Case 1 ppc, 40 s, automatic step");
    println!();
    let inst = Instance::paper(1, "ppc", false).unwrap();
    let n40 = horizon(40.0);
    let tr16 = simulate_truth(&inst, &n40, t16, 0).unwrap().metrics;
    let tr8 = simulate_truth(&inst, &n40, &TruthOptions::default(), 0)
        .unwrap()
        .metrics;
    let ns = [8usize, 16, 32, 64];
    let ctx_of = |ctx: &[(&'static str, String)], key: &str| {
        ctx.iter()
            .find(|c| c.0 == key)
            .map(|c| c.1.clone())
            .unwrap_or_default()
    };
    let fd: Vec<(Metrics, String)> = ns
        .iter()
        .map(|&n| {
            let (m, _, ctx) = simulate_kernel(
                &inst,
                &Numerics {
                    scheme: KernelScheme::Fd,
                    elements: n,
                    ..n40
                },
                "cpu",
                "f64",
            )
            .unwrap();
            (m, ctx_of(&ctx, "dt_s"))
        })
        .collect();
    let modal = simulate_kernel(&inst, &n40, "cpu", "f64").unwrap();
    println!(
        "Step per N: {}; modal default: dt {} s, {} elastic modes.",
        ns.iter()
            .zip(&fd)
            .map(|(n, f)| format!("N={n}: {:.4e} s", f.1.parse::<f64>().unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
            .join(", "),
        ctx_of(&modal.2, "dt_s"),
        ctx_of(&modal.2, "modes")
    );
    println!();
    println!("| metric | truth (16 el.) | truth 8 vs 16 | err N=8 | err N=16 | err N=32 | err N=64 | order 8->16 | order 16->32 | order 32->64 | modal default |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for name in [
        "tip_min_m",
        "theta_max_rad",
        "effort_tau_n2m2s",
        "effort_f_n2s",
        "max_e_over_rho",
        "tip_max_m",
        "f_max_n",
        "e_final_rad",
    ] {
        let a = tr16.value(name).unwrap();
        let e: Vec<f64> = fd
            .iter()
            .map(|(m, _)| (m.value(name).unwrap() - a) / a.abs())
            .collect();
        let o: Vec<String> = e
            .windows(2)
            .map(|w| format!("{:.2}", (w[0].abs() / w[1].abs()).log2()))
            .collect();
        let em = (modal.0.value(name).unwrap() - a) / a.abs();
        println!(
            "| {name} | {a:.6e} | {:.1e} | {:+.3e} | {:+.3e} | {:+.3e} | {:+.3e} | {} | {:+.2e} |",
            ((tr8.value(name).unwrap() - a) / a).abs(),
            e[0],
            e[1],
            e[2],
            e[3],
            o.join(" | "),
            em
        );
    }
    println!();
    fd_time_error(&inst, n40, &fd[0]);
}

/// F's time error of the fd scheme at N = 8: the automatic step (`fd8`, with its step in
/// words) against a quarter of it.
fn fd_time_error(inst: &Instance, n40: Numerics, fd8: &(Metrics, String)) {
    let dt8: f64 = fd8.1.parse().unwrap();
    let q = simulate_kernel(
        inst,
        &Numerics {
            scheme: KernelScheme::Fd,
            elements: 8,
            dt: Some(dt8 / 4.0),
            ..n40
        },
        "cpu",
        "f64",
    )
    .unwrap()
    .0;
    let cells: Vec<String> = [
        "max_e_over_rho",
        "tip_min_m",
        "theta_max_rad",
        "effort_tau_n2m2s",
        "effort_f_n2s",
    ]
    .iter()
    .map(|n| {
        let a = q.value(n).unwrap();
        format!("{n} {:.1e}", ((fd8.0.value(n).unwrap() - a) / a).abs())
    })
    .collect();
    println!(
        "fd time error at N = 8 (automatic step vs a quarter of it, relative): {}.",
        cells.join(", ")
    );
    println!();
}
