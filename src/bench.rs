//! `flexsweep bench`: the same sweep on each backend and precision, timed in one run, as a table.
//!
//! The sweep: the paper's Case 1 proposed-law gains over random plants (each of l, EI, rho_m, Ih
//! drawn uniformly within +-20 % of Table 1), with the paper's noise and delay on every other
//! instance. GPU timings include upload, every dispatch and readback of the metrics; the pipeline
//! is compiled by a warm-up run first (compile time is reported separately).

use crate::engine::{Backend, Precision};
use crate::params::{Instance, Numerics, Plant, Und};
use crate::sampling::SplitMix64;
use crate::scheme::{prepare_batch, KernelBatch};
use std::time::Instant;

/// The benchmark's instance set of size `n` (seeded: the same on every run).
pub fn bench_instances(n: usize) -> Vec<(u32, Instance)> {
    let mut rng = SplitMix64::new(2019);
    let base = Plant::table1();
    (0..n)
        .map(|i| {
            let mut inst = Instance::paper(1, "ppc", false).unwrap();
            inst.plant = Plant {
                l: base.l * rng.uniform(0.8, 1.2),
                ei: base.ei * rng.uniform(0.8, 1.2),
                rho_m: base.rho_m * rng.uniform(0.8, 1.2),
                ih: base.ih * rng.uniform(0.8, 1.2),
                r: base.r,
            };
            if i % 2 == 1 {
                inst.und = Und::paper();
            }
            (i as u32, inst)
        })
        .collect()
}

/// One measured row.
#[derive(Debug, Clone)]
pub struct BenchRow {
    pub backend: String,
    pub adapter: String,
    pub precision: Precision,
    pub instances: usize,
    pub steps: u32,
    pub wall_s: f64,
    /// Whether `wall_s` was extrapolated from a smaller measured CPU run.
    pub extrapolated: bool,
}

impl BenchRow {
    pub fn rate(&self) -> f64 {
        self.instances as f64 * (self.steps as f64 + 1.0) / self.wall_s
    }
}

fn time_run(be: &Backend, batch: &KernelBatch, p: Precision) -> Result<f64, String> {
    let t = Instant::now();
    let r = be.run(batch, p, &|_| {})?;
    let wall = t.elapsed().as_secs_f64();
    // Keep the optimiser and a broken run honest: every instance must have produced metrics.
    if r.metrics.len() != batch.len() {
        return Err("a backend returned fewer metric rows than instances".into());
    }
    Ok(wall)
}

/// Measures and prints the table; returns the rows.
pub fn run_bench_table(
    counts: &[usize],
    horizon_s: f64,
    elements: usize,
    backends: &[String],
    precisions: &[String],
    cpu_max_instances: usize,
) -> Result<(), String> {
    let numerics = Numerics { horizon_s, elements, ..Numerics::default() };
    numerics.validate().map_err(|e| e.to_string())?;
    let precisions: Vec<Precision> = precisions.iter().map(|p| Precision::parse(p)).collect::<Result<_, _>>()?;
    let mut opened = Vec::new();
    for b in backends {
        let (be, _) = Backend::open(b)?;
        opened.push(be);
    }
    let machine = format!("{} CPU threads", rayon::current_num_threads());
    println!("flexsweep bench: Case 1 gains, random plants (+-20 % around Table 1), UND on every other instance; horizon {horizon_s} s, N = {elements}; {machine}");
    // Warm-up: compile each GPU pipeline on a small batch.
    for be in &opened {
        if let Backend::Gpu(_) = be {
            for &p in &precisions {
                if be.supports(p) {
                    let warm = prepare_batch(&bench_instances(64), &Numerics { horizon_s: 0.05, ..numerics }, &[]).map_err(|e| e.to_string())?;
                    let t = Instant::now();
                    be.run(&warm, p, &|_| {})?;
                    println!("  {} pipeline compile + warm-up ({}): {:.2} s", p.name(), be.describe(), t.elapsed().as_secs_f64());
                }
            }
        }
    }
    let mut rows = Vec::new();
    for &n in counts {
        let batch = prepare_batch(&bench_instances(n), &numerics, &[]).map_err(|e| e.to_string())?;
        for &p in &precisions {
            for be in &opened {
                if !be.supports(p) {
                    continue;
                }
                let (wall, extrapolated) = match be {
                    Backend::Cpu if cpu_max_instances > 0 && n > cpu_max_instances => {
                        // Time a smaller batch and scale by instance-steps (its dt may differ a little:
                        // the batch step is set by its stiffest instance).
                        let small = prepare_batch(&bench_instances(cpu_max_instances), &numerics, &[]).map_err(|e| e.to_string())?;
                        let work = |b: &KernelBatch| b.len() as f64 * (b.setup.steps as f64 + 1.0);
                        (time_run(be, &small, p)? * work(&batch) / work(&small), true)
                    }
                    _ => (time_run(be, &batch, p)?, false),
                };
                rows.push(BenchRow {
                    backend: be.name().into(),
                    adapter: be.describe(),
                    precision: p,
                    instances: n,
                    steps: batch.setup.steps,
                    wall_s: wall,
                    extrapolated,
                });
            }
        }
    }
    print_table(&rows);
    Ok(())
}

/// Prints rows with the ratio to the CPU mirror of the same count and precision.
pub fn print_table(rows: &[BenchRow]) {
    println!(
        "| backend | adapter | precision | instances | steps | wall s | instance-steps/s | vs CPU mirror |"
    );
    println!("|---|---|---|---:|---:|---:|---:|---:|");
    for r in rows {
        let cpu = rows.iter().find(|c| c.backend == "cpu" && c.instances == r.instances && c.precision == r.precision);
        let ratio = cpu.map(|c| format!("{:.2}x{}", c.wall_s / r.wall_s, if c.extrapolated { " (CPU extrapolated)" } else { "" })).unwrap_or_else(|| "-".into());
        println!(
            "| {} | {} | {} | {} | {} | {}{:.3} | {:.3e} | {} |",
            r.backend,
            r.adapter,
            r.precision.name(),
            r.instances,
            r.steps,
            if r.extrapolated { "~" } else { "" },
            r.wall_s,
            r.rate(),
            ratio
        );
    }
}
