//! `flexsweep bench`: the same sweep with each kernel scheme on each backend and precision, timed
//! in one run, as a table, with each scheme's accuracy against the truth tier beside its time.
//!
//! The sweep: the paper's Case 1 proposed-law gains over random plants (each of l, EI, rho_m, Ih
//! drawn uniformly within +-20 % of Table 1), with the paper's noise and delay on every other
//! instance. GPU timings include upload, every dispatch and readback of the metrics; the pipeline
//! is compiled by a warm-up run first (compile time is reported separately).

use crate::engine::{Backend, Precision};
use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::params::{Instance, KernelScheme, Numerics, Plant, Und};
use crate::sampling::SplitMix64;
use crate::scheme::{prepare_batch, KernelBatch};
use crate::truth::{simulate_truth, TruthOptions};
use std::time::Instant;

pub mod flops;
use flops::{count_flops, f64_peak_gflops, FlopCount};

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
                zeta: 0.0,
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
    /// The kernel scheme timed.
    pub scheme: KernelScheme,
    /// The discretisation in words (`modal, rigid + 5 elastic modes`, `fd, N = 16`).
    pub discretisation: String,
    /// The backend's name (`gpu`, `cpu`, `cpu-mirror`).
    pub backend: String,
    /// The adapter (GPU) or the CPU's thread count, in words.
    pub adapter: String,
    /// The arithmetic precision of the run.
    pub precision: Precision,
    /// Instances in the batch.
    pub instances: usize,
    /// Time steps per instance (samples at n = 0..=steps).
    pub steps: u32,
    /// Time step, s.
    pub dt: f64,
    /// Kernel run, s (upload, dispatches, readback on the GPU).
    pub wall_s: f64,
    /// Host-side preparation of the tables (the modal setup: roots, shapes, coefficients), s.
    pub setup_s: f64,
    /// Whether `wall_s` was extrapolated from a smaller measured CPU run.
    pub extrapolated: bool,
    /// Counted operations per instance-step of this scheme and precision (`flops.rs`).
    pub flops: FlopCount,
    /// Whether the backend computes on this machine's CPU cores (the CPU backend, a software
    /// adapter), so that the CPU's f64 peak is the right yardstick.
    pub on_host_cpu: bool,
    /// Worst relative deviation from the truth tier over the accuracy sample: max |e|/rho, tips.
    pub err_e_over_rho: f64,
    /// The same for the tip deflection extremes (those over 1 mm only).
    pub err_tip: f64,
}

impl BenchRow {
    /// Instance-steps per wall second (kernel run).
    pub fn rate(&self) -> f64 {
        self.instances as f64 * (self.steps as f64 + 1.0) / self.wall_s
    }
    /// Counted floating-point operations per wall second of the kernel run, GFLOP/s.
    pub fn gflops(&self) -> f64 {
        self.rate() * self.flops.flops_per_step * 1e-9
    }
    /// Simulated instance-seconds per wall second (setup included).
    pub fn sim_rate(&self) -> f64 {
        self.instances as f64 * self.steps as f64 * self.dt / (self.wall_s + self.setup_s)
    }
}

/// The fastest of `repeat` runs of `batch`, s, and the metrics (the same on every run).
fn time_run(
    be: &Backend,
    batch: &KernelBatch,
    p: Precision,
    repeat: usize,
    obs: &dyn Observer,
) -> Result<(f64, Vec<Metrics>)> {
    let mut best = f64::INFINITY;
    let mut metrics = Vec::new();
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let r = be.run_observed(batch, p, &|_| {}, obs)?;
        best = best.min(t.elapsed().as_secs_f64());
        // Keep the optimiser and a broken run honest: every instance must have produced metrics.
        if r.metrics.len() != batch.len() {
            return Err(Error::Invalid(
                "a backend returned fewer metric rows than instances".into(),
            ));
        }
        metrics = r.metrics;
    }
    Ok((best, metrics))
}

/// Instances whose operations are counted for the flops/step column.
pub const FLOP_COUNT_INSTANCES: usize = 32;

/// Instances of the accuracy sample (the first of the set), compared with the truth tier.
pub const ACCURACY_SAMPLE: usize = 4;

/// Truth-tier metrics of the accuracy sample (16 Hermite elements, error-controlled steps).
fn truth_sample(numerics: &Numerics) -> Vec<Metrics> {
    use rayon::prelude::*;
    let opts = TruthOptions {
        elements: 16,
        ..Default::default()
    };
    bench_instances(ACCURACY_SAMPLE)
        .par_iter()
        .map(|(id, inst)| {
            simulate_truth(inst, numerics, &opts, *id)
                .map(|r| r.metrics)
                .unwrap_or_else(|_| metrics_nan())
        })
        .collect()
}

fn metrics_nan() -> Metrics {
    Metrics::from_slots(&vec![f64::NAN; crate::metrics::slot::COUNT])
}

/// Worst relative deviation of `got` from `truth` on max |e|/rho and on the tips (those over 1 mm).
fn deviation(got: &[Metrics], truth: &[Metrics]) -> (f64, f64) {
    let rel = |a: f64, b: f64| ((b - a) / a).abs();
    let mut e = 0.0f64;
    let mut tip = 0.0f64;
    for (t, g) in truth.iter().zip(got) {
        e = e.max(rel(t.max_e_over_rho, g.max_e_over_rho));
        for (a, b) in [(t.tip_min_m, g.tip_min_m), (t.tip_max_m, g.tip_max_m)] {
            if a.abs() > 1e-3 {
                tip = tip.max(rel(a, b));
            }
        }
    }
    (e, tip)
}

/// Refuses, before anything runs, an instance count whose batch this machine cannot hold: the
/// instances, two prepared batches (a setup repeat builds the next before the last is dropped),
/// the device's copy and the metrics of a run, in f64.
fn refuse_counts_beyond_memory(
    counts: &[usize],
    schemes: &[KernelScheme],
    base: &Numerics,
) -> Result<()> {
    let largest = counts.iter().copied().max().unwrap_or(0);
    for &scheme in schemes {
        let probe = prepare_batch(&bench_instances(1), &Numerics { scheme, ..*base }, &[])?;
        let per_instance = std::mem::size_of::<(u32, Instance)>() as u64
            + 3 * probe.setup.instance_bytes(8)
            + 2 * std::mem::size_of::<Metrics>() as u64;
        crate::memory::refuse_beyond_memory("--instances", largest, per_instance)?;
    }
    Ok(())
}

/// Measures every scheme on every backend and precision, the same instances, and reports the
/// table to `obs` line by line (as result lines, with the warm-up times before it).
#[allow(clippy::too_many_arguments)]
pub fn run_bench_table(
    counts: &[usize],
    horizon_s: f64,
    elements: usize,
    modes: Option<usize>,
    schemes: &[KernelScheme],
    backends: &[String],
    precisions: &[String],
    cpu_max_instances: usize,
    repeat: usize,
    obs: &dyn Observer,
) -> Result<()> {
    let base = Numerics {
        horizon_s,
        elements,
        modes,
        ..Numerics::default()
    };
    base.validate()?;
    refuse_counts_beyond_memory(counts, schemes, &base)?;
    let precisions: Vec<Precision> = precisions
        .iter()
        .map(|p| Precision::parse(p))
        .collect::<Result<_, _>>()?;
    let mut opened = Vec::new();
    for b in backends {
        let (be, _) = Backend::open(b)?;
        opened.push(be);
    }
    let machine = format!("{} CPU threads", rayon::current_num_threads());
    obs.result(&format!("flexsweep bench: Case 1 gains, random plants (+-20 % around Table 1), UND on every other instance; horizon {horizon_s} s; {machine}; setup s and run s: the fastest of {repeat}"));
    let t = Instant::now();
    let truth = truth_sample(&base);
    obs.result(&format!("  accuracy: the first {ACCURACY_SAMPLE} instances against the truth tier (16 Hermite elements, {:.1} s)", t.elapsed().as_secs_f64()));
    let bench = Bench {
        backends: &opened,
        precisions: &precisions,
        cpu_max_instances,
        repeat,
        truth: &truth,
        obs,
    };
    let mut rows = Vec::new();
    for &scheme in schemes {
        let numerics = Numerics { scheme, ..base };
        bench.warm_up(scheme, &numerics)?;
        let flops = bench.count_flops(&numerics)?;
        for &n in counts {
            rows.extend(bench.measure_count(scheme, &numerics, &flops, n)?);
        }
    }
    report_table(&rows, obs);
    report_flop_notes(obs);
    Ok(())
}

/// What every measurement of a bench run shares: the opened backends, the precisions, the CPU
/// extrapolation bound, the repeat count, the truth's accuracy sample and the observer.
struct Bench<'a> {
    backends: &'a [Backend],
    precisions: &'a [Precision],
    /// Larger CPU batches are timed on this many instances and scaled (0: never).
    cpu_max_instances: usize,
    /// Runs per timing (the fastest counts).
    repeat: usize,
    /// Truth-tier metrics of the accuracy sample ([`truth_sample`]).
    truth: &'a [Metrics],
    obs: &'a dyn Observer,
}

impl Bench<'_> {
    /// Compiles each GPU pipeline of `scheme` on a small batch, reporting the time it took.
    fn warm_up(&self, scheme: KernelScheme, numerics: &Numerics) -> Result<()> {
        for be in self.backends {
            if let Backend::Gpu(_) = be {
                for &p in self.precisions {
                    if be.supports(p) {
                        let warm = prepare_batch(
                            &bench_instances(64),
                            &Numerics {
                                horizon_s: 0.05,
                                ..*numerics
                            },
                            &[],
                        )?;
                        let t = Instant::now();
                        be.run_observed(&warm, p, &|_| {}, self.obs)?;
                        self.obs.result(&format!(
                            "  {} {} pipeline compile + warm-up ({}): {:.2} s",
                            scheme.name(),
                            p.name(),
                            be.describe(),
                            t.elapsed().as_secs_f64()
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Operations per step of each precision, counted on the CPU mirror (the same operations on
    /// every backend).
    fn count_flops(&self, numerics: &Numerics) -> Result<Vec<FlopCount>> {
        let mut counted = Vec::new();
        for &p in self.precisions {
            let probe = prepare_batch(&bench_instances(FLOP_COUNT_INSTANCES), numerics, &[])?;
            counted.push(match p {
                Precision::F64 => count_flops::<f64>(&probe),
                Precision::F32 => count_flops::<f32>(&probe),
            });
        }
        Ok(counted)
    }

    /// The rows of `n` instances: the setup timed once, then every precision on every backend
    /// that supports it.
    fn measure_count(
        &self,
        scheme: KernelScheme,
        numerics: &Numerics,
        flops: &[FlopCount],
        n: usize,
    ) -> Result<Vec<BenchRow>> {
        // The setup (plan and tables of every plant), timed as the runs are: the fastest of `repeat`.
        let instances = bench_instances(n);
        let mut setup_s = f64::INFINITY;
        let mut prepared = None;
        for _ in 0..self.repeat.max(1) {
            let t = Instant::now();
            let batch = prepare_batch(&instances, numerics, &[])?;
            setup_s = setup_s.min(t.elapsed().as_secs_f64());
            prepared = Some(batch);
        }
        let batch = prepared.expect("at least one setup run");
        let mut rows = Vec::new();
        for (pi, &p) in self.precisions.iter().enumerate() {
            for be in self.backends {
                if !be.supports(p) {
                    continue;
                }
                let timed = self.time_backend(be, p, numerics, (&batch, n), setup_s)?;
                let (err_e_over_rho, err_tip) = deviation(
                    &timed.metrics[..ACCURACY_SAMPLE.min(timed.metrics.len())],
                    self.truth,
                );
                rows.push(BenchRow {
                    scheme,
                    discretisation: batch.setup.describe(),
                    backend: be.name().into(),
                    adapter: be.describe(),
                    precision: p,
                    instances: n,
                    steps: batch.setup.steps,
                    dt: batch.setup.dt,
                    wall_s: timed.wall_s,
                    setup_s: timed.setup_s,
                    extrapolated: timed.extrapolated,
                    flops: flops[pi],
                    on_host_cpu: be.on_host_cpu(),
                    err_e_over_rho,
                    err_tip,
                });
            }
        }
        Ok(rows)
    }

    /// Times `batch` (of `n` instances, prepared in `setup_s`) on `be` in `p`; a CPU batch over
    /// `cpu_max_instances` is timed on that many instances and scaled by instance-steps.
    fn time_backend(
        &self,
        be: &Backend,
        p: Precision,
        numerics: &Numerics,
        (batch, n): (&KernelBatch, usize),
        setup_s: f64,
    ) -> Result<Timed> {
        Ok(match be {
            Backend::Cpu | Backend::CpuMirror
                if self.cpu_max_instances > 0 && n > self.cpu_max_instances =>
            {
                // Time a smaller batch and scale by instance-steps.
                let t = Instant::now();
                let small = prepare_batch(&bench_instances(self.cpu_max_instances), numerics, &[])?;
                let small_setup = t.elapsed().as_secs_f64();
                let work = |b: &KernelBatch| b.len() as f64 * (b.setup.steps as f64 + 1.0);
                let (w, m) = time_run(be, &small, p, self.repeat, self.obs)?;
                let scale = work(batch) / work(&small);
                Timed {
                    wall_s: w * scale,
                    setup_s: small_setup * scale,
                    extrapolated: true,
                    metrics: m,
                }
            }
            _ => {
                let (w, m) = time_run(be, batch, p, self.repeat, self.obs)?;
                Timed {
                    wall_s: w,
                    setup_s,
                    extrapolated: false,
                    metrics: m,
                }
            }
        })
    }
}

/// One backend's timing of a batch: run and setup, s, whether scaled from a smaller batch, and
/// the metrics of the run.
struct Timed {
    wall_s: f64,
    setup_s: f64,
    extrapolated: bool,
    metrics: Vec<Metrics>,
}

/// The notes under the table: how flops/step were counted and what % peak is of.
fn report_flop_notes(obs: &dyn Observer) {
    let threads = rayon::current_num_threads();
    match f64_peak_gflops(threads) {
        Some((peak, how)) => {
            obs.result("");
            obs.result(&format!("flops/step: counted on the CPU mirror over {FLOP_COUNT_INSTANCES} instances (+ - * / neg sqrt; of which divisions and square roots in brackets)."));
            obs.result(&format!("% peak: of this machine's nominal f64 peak, {peak:.0} GFLOP/s ({how}); only for backends computing on these cores."));
        }
        None => obs.result("flops/step: counted on the CPU mirror; this machine's f64 peak is unknown (no /proc/cpuinfo)."),
    }
}

/// Reports rows to `obs` (result lines) with the speed-up over the FD scheme on the same backend,
/// count and precision.
pub fn report_table(rows: &[BenchRow], obs: &dyn Observer) {
    let peak = f64_peak_gflops(rayon::current_num_threads()).map(|p| p.0);
    obs.result("| scheme | backend | adapter | precision | instances | steps x dt | setup s | run s | instance-steps/s | sim s / wall s | flops/step | GFLOP/s | % peak | vs fd | max e/rho err | tip err |");
    obs.result("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let fd = rows.iter().find(|c| {
            c.scheme == KernelScheme::Fd
                && c.backend == r.backend
                && c.instances == r.instances
                && c.precision == r.precision
        });
        let ratio = fd
            .map(|c| format!("{:.2}x", (c.wall_s + c.setup_s) / (r.wall_s + r.setup_s)))
            .unwrap_or_else(|| "-".into());
        let approx = if r.extrapolated { "~" } else { "" };
        obs.result(&format!(
            "| {} | {} | {} | {} | {} | {} x {:.3e} | {approx}{:.3} | {approx}{:.3} | {:.3e} | {:.3e} | {:.0} ({:.1}) | {:.2} | {} | {} | {:.1e} | {:.1e} |",
            r.discretisation,
            r.backend,
            r.adapter,
            r.precision.name(),
            r.instances,
            r.steps,
            r.dt,
            r.setup_s,
            r.wall_s,
            r.rate(),
            r.sim_rate(),
            r.flops.flops_per_step,
            r.flops.divs_per_step,
            r.gflops(),
            match peak {
                Some(pk) if r.on_host_cpu => format!("{:.1} %", 100.0 * r.gflops() / pk),
                _ => "-".into(),
            },
            ratio,
            r.err_e_over_rho,
            r.err_tip
        ));
    }
}
