//! Running kernel batches on a backend: the GPU, the CPU backend (the modal scheme in SIMD lanes),
//! or the scalar CPU mirror. `auto` takes a hardware GPU when there is one and the CPU backend
//! otherwise (also over a software adapter such as lavapipe); an observer is told which one ran.

use crate::cpu::{run_cpu, run_mirror};
use crate::error::{Error, Result};
use crate::gpu::{self, GpuContext};
use crate::metrics::Metrics;
use crate::observe::{Observer, Silent};
use crate::params::{Instance, Numerics};
pub use crate::real::Precision;
use crate::real::Real;
use crate::scheme::batch::BatchResult;
use crate::scheme::modal::plan::{largest_row_bytes, DispatchPlan};
use crate::scheme::{prepare_batch, KernelBatch};

/// Where kernels run.
pub enum Backend {
    /// A GPU device (hardware or software adapter) running the WGSL kernels.
    Gpu(Box<GpuContext>),
    /// The CPU backend: the modal scheme in SIMD lane groups, FD on the scalar mirror.
    Cpu,
    /// The scalar CPU mirror, one instance per task (`bench --backends cpu-mirror`: the reference
    /// the lane engine and the GPU are checked against, timed for comparison).
    CpuMirror,
}

impl Backend {
    /// Opens the backend named `auto`, `gpu` or `cpu`. The second value says what `auto` chose
    /// and why.
    ///
    /// `auto` chooses by expected speed: a hardware adapter (discrete, integrated or virtual GPU)
    /// when there is one; otherwise the CPU backend. A software adapter (device type `Cpu`, such
    /// as Mesa's lavapipe) runs the kernel on the same cores as the CPU backend, through a shader
    /// compiler that executes every branch of the kernel under a mask: measured on 2-core
    /// machines, the CPU backend ran the benchmark's large modal sweep 2.4-2.6x faster on an AVX2
    /// one and 1.1-1.2x on an AVX-512 one (README, "Performance"), and 8 instances 10x faster (no
    /// pipeline compile). `--backend gpu` still runs on it.
    pub fn open(choice: &str) -> Result<(Backend, Option<String>)> {
        match choice {
            "cpu" => Ok((Backend::Cpu, None)),
            "cpu-mirror" => Ok((Backend::CpuMirror, None)),
            "gpu" => Ok((Backend::Gpu(Box::new(GpuContext::new()?)), None)),
            "auto" => match GpuContext::new() {
                Ok(c) if c.is_software() => Ok((
                    Backend::Cpu,
                    Some(format!("the only GPU adapter, {}, is a software renderer on the same CPU cores as the CPU backend, which needs no Vulkan driver, so auto uses the CPU backend (--backend gpu runs on the adapter; in the README benchmark the CPU backend ran large modal sweeps 2.4-2.6x faster on an AVX2 machine, 1.1-1.2x on an AVX-512 one)", c.describe())),
                )),
                Ok(c) => {
                    let why = format!("auto chose the hardware adapter {}", c.describe());
                    Ok((Backend::Gpu(Box::new(c)), Some(why)))
                }
                Err(e) => Ok((Backend::Cpu, Some(format!("{e}; using the CPU backend")))),
            },
            other => Err(Error::Unknown { what: "backend", value: other.into(), expected: "auto, gpu, cpu or cpu-mirror" }),
        }
    }

    /// Opens `choice` for kernels in `precision`, telling `obs` what runs where: a note with the
    /// reason when `auto` falls back to the CPU, and the fallback when the adapter has no
    /// SHADER_F64 (an error when the GPU was asked for explicitly). Unless `quiet`, a status line
    /// names the backend.
    pub fn open_for(
        choice: &str,
        precision: Precision,
        quiet: bool,
        obs: &dyn Observer,
    ) -> Result<Backend> {
        let (mut be, note) = Backend::open(choice)?;
        if let Some(n) = note {
            obs.note(&n);
        }
        if !be.supports(precision) {
            if choice == "gpu" {
                return Err(Error::Gpu(crate::gpu::GpuError::NoF64Asked(be.describe())));
            }
            obs.note(&format!(
                "{} has no SHADER_F64; running f64 on the CPU backend",
                be.describe()
            ));
            be = Backend::Cpu;
        }
        if !quiet {
            obs.status(&format!(
                "backend: {} ({}), precision {}",
                be.name(),
                be.describe(),
                precision.name()
            ));
        }
        Ok(be)
    }

    /// `gpu` or `cpu`.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Gpu(_) => "gpu",
            Backend::Cpu => "cpu",
            Backend::CpuMirror => "cpu-mirror",
        }
    }

    /// The adapter (GPU) or the CPU's thread count.
    pub fn describe(&self) -> String {
        match self {
            Backend::Gpu(c) => c.describe(),
            Backend::Cpu => format!(
                "CPU, {} threads, modal kernel in {} lanes, FD scalar",
                rayon::current_num_threads(),
                crate::cpu::lanes::lane_isa()
            ),
            Backend::CpuMirror => format!(
                "CPU mirror (scalar), {} threads",
                rayon::current_num_threads()
            ),
        }
    }

    /// Whether the backend computes on this machine's CPU cores (the CPU backend, or a software
    /// adapter such as lavapipe).
    pub fn on_host_cpu(&self) -> bool {
        match self {
            Backend::Gpu(c) => c.is_software(),
            Backend::Cpu | Backend::CpuMirror => true,
        }
    }

    /// Whether this backend can run `precision`.
    pub fn supports(&self, precision: Precision) -> bool {
        match self {
            Backend::Gpu(c) => precision == Precision::F32 || c.shader_f64,
            Backend::Cpu | Backend::CpuMirror => true,
        }
    }

    /// Runs a prepared batch, splitting it to the adapter's limits on the GPU. `progress` gets the
    /// fraction done. Warnings (a GPU batch retried) are dropped: [`Backend::run_observed`]
    /// reports them.
    pub fn run(
        &self,
        batch: &KernelBatch,
        precision: Precision,
        progress: &(dyn Fn(f64) + Sync),
    ) -> Result<BatchResult> {
        self.run_observed(batch, precision, progress, &Silent)
    }

    /// [`Backend::run`], with warnings (a GPU batch retried with shorter dispatches) told to `obs`.
    pub fn run_observed(
        &self,
        batch: &KernelBatch,
        precision: Precision,
        progress: &(dyn Fn(f64) + Sync),
        obs: &dyn Observer,
    ) -> Result<BatchResult> {
        match self {
            Backend::Cpu | Backend::CpuMirror => {
                let n = batch.len().max(1) as f64;
                let cb = |d: u64| progress(d as f64 / n);
                let scalar = matches!(self, Backend::CpuMirror);
                Ok(match (precision, scalar) {
                    (Precision::F64, false) => run_cpu::<f64>(batch, &cb),
                    (Precision::F32, false) => run_cpu::<f32>(batch, &cb),
                    (Precision::F64, true) => run_mirror::<f64>(batch, &cb),
                    (Precision::F32, true) => run_mirror::<f32>(batch, &cb),
                })
            }
            Backend::Gpu(ctx) => match precision {
                Precision::F64 => run_gpu::<f64>(ctx, batch, progress, obs),
                Precision::F32 => run_gpu::<f32>(ctx, batch, progress, obs),
            },
        }
    }
}

/// Largest number of instances per GPU batch on `ctx` for this setup.
pub fn gpu_batch_capacity<R: Real>(ctx: &GpuContext, batch: &KernelBatch) -> usize {
    let row = largest_row_bytes::<R>(&batch.setup);
    let by_binding = ctx.limits.max_storage_buffer_binding_size / row;
    let by_dispatch =
        ctx.limits.max_compute_workgroups_per_dimension as u64 * gpu::WORKGROUP_SIZE as u64;
    // Keep one batch's buffers under 1 GiB in all, whatever the adapter allows.
    let by_memory = (1u64 << 30) / (row * 5);
    by_binding.min(by_dispatch).min(by_memory).max(1) as usize
}

fn run_gpu<R: Real>(
    ctx: &GpuContext,
    batch: &KernelBatch,
    progress: &(dyn Fn(f64) + Sync),
    obs: &dyn Observer,
) -> Result<BatchResult> {
    let cap = gpu_batch_capacity::<R>(ctx, batch);
    let n = batch.len();
    let mut metrics = vec![None; n];
    let mut raw_metrics = vec![Vec::new(); n];
    let mut trajectories = vec![Vec::new(); batch.traj_count];
    let mut done = 0;
    let mut index = 0;
    // Each modal path class runs as its own batches (a pipeline specialised to it), in chunks of at
    // most `cap` instances; results go back to their positions in `batch`.
    for (class, rows) in batch.path_classes() {
        for chunk in rows.chunks(cap) {
            // A chunk that is the whole batch (one class, within the limits) runs as it is.
            let selected;
            let (sub, slots) = if chunk.len() == n {
                (batch, (0..batch.traj_count).collect::<Vec<_>>())
            } else {
                selected = batch.select(chunk);
                (&selected.0, selected.1.clone())
            };
            let done_before = done as f64 / n as f64;
            let frac = chunk.len() as f64 / n as f64;
            let r = gpu::run_batch(
                ctx,
                &DispatchPlan::<R>::new(sub, class),
                index,
                &|f| progress(done_before + f * frac),
                obs,
            )?;
            for ((&i, m), raw) in chunk.iter().zip(r.metrics).zip(r.raw_metrics) {
                metrics[i] = Some(m);
                raw_metrics[i] = raw;
            }
            for (k, t) in r.trajectories.into_iter().enumerate() {
                trajectories[slots[k]] = t;
            }
            done += chunk.len();
            index += 1;
        }
    }
    let metrics = metrics
        .into_iter()
        .map(|m| m.expect("every position belongs to one path class"))
        .collect();
    Ok(BatchResult {
        metrics,
        raw_metrics,
        trajectories,
    })
}

/// What [`simulate_kernel`] returns: the metrics, the decimated trajectory (rows of
/// [`crate::output::trajectory_csv`]) and the context columns for `metrics.csv`.
pub type KernelSimulation = (Metrics, Vec<[f64; 8]>, Vec<(&'static str, String)>);

/// `simulate --tier kernel`: one instance through the kernel scheme.
/// Returns metrics, the trajectory and context columns for `metrics.csv`. Nothing is reported;
/// [`simulate_kernel_observed`] tells an observer which backend runs.
pub fn simulate_kernel(
    inst: &Instance,
    numerics: &Numerics,
    backend: &str,
    precision: &str,
) -> Result<KernelSimulation> {
    simulate_kernel_observed(inst, numerics, backend, precision, &Silent)
}

/// [`simulate_kernel`], telling `obs` which backend runs (and why, for `auto`).
pub fn simulate_kernel_observed(
    inst: &Instance,
    numerics: &Numerics,
    backend: &str,
    precision: &str,
    obs: &dyn Observer,
) -> Result<KernelSimulation> {
    let precision = Precision::parse(precision)?;
    let batch = prepare_batch(&[(0, *inst)], numerics, &[0])?;
    let be = Backend::open_for(backend, precision, false, obs)?;
    let result = be.run_observed(&batch, precision, &|_| {}, obs)?;
    let setup = batch.setup;
    let mut ctx = vec![
        ("tier", "kernel".to_string()),
        ("backend", be.name().to_string()),
        ("precision", precision.name().to_string()),
    ];
    ctx.extend(setup.discretisation_columns());
    ctx.extend([
        ("dt_s", format!("{:e}", setup.dt)),
        ("steps", setup.steps.to_string()),
    ]);
    let traj = result.trajectories.into_iter().next().unwrap_or_default();
    Ok((result.metrics[0], traj, ctx))
}
