//! One batch on the GPU: pipeline (built once per precision and node count), the
//! struct-of-arrays uploads, the time loop chunked over dispatches and submissions (see
//! [`DispatchPlan`]), readback of metrics and of the captured trajectories only.

use super::buffers::{largest_row_bytes, BatchBuffers, BufferSizes};
use super::context::{GpuContext, GpuError, GpuSource};
use super::source::batch_kernel;
use crate::metrics::slot;
use crate::metrics::Metrics;
use crate::real::{Precision, Real};
use crate::scheme::layout::TRAJ_COLUMNS;
use crate::scheme::mirror::BatchResult;
use crate::scheme::modal::layout::PathClass;
use crate::scheme::prepare::DeviceTables;
use crate::scheme::{BatchSetup, KernelBatch, KernelScheme};

/// Threads per workgroup (`@workgroup_size` in the shader).
pub const WORKGROUP_SIZE: u32 = 64;
/// How a batch's time loop is cut into dispatches and submissions on an adapter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DispatchPlan {
    /// Instance-steps per dispatch: enough to amortise the state's load and store per dispatch.
    pub instance_steps_per_dispatch: u64,
    /// Upper bound of steps per dispatch (each thread loops over them).
    pub max_steps_per_dispatch: u32,
    /// Steps per dispatch of the one retry of a batch that came back incomplete.
    pub retry_steps_per_dispatch: u32,
    /// Most dispatches recorded into one submission (one uniform slot and bind group each).
    pub max_dispatches_per_submit: u32,
    /// Target wall time of one submission, s: the host checks completion (and reports progress)
    /// once per submission, with the next one already queued, so the device never waits on it.
    pub submit_target_s: f64,
}

impl DispatchPlan {
    /// The plan for an adapter. lavapipe (Mesa's llvmpipe, matched by name) keeps the workaround
    /// it needs; a hardware adapter gets long dispatches and long submissions.
    ///
    /// lavapipe, seen with Mesa 22.3: dispatches of 12543-20001 steps per thread silently did not
    /// run (64 instances x 20001 steps of the nominal plant; one instance through a violently
    /// clamped barrier, beta = 0.2, rho_inf = 0.005), while the same runs in dispatches of 1024
    /// steps completed and matched the mirror bit for bit; 1,000,000 instances x 16 steps per
    /// dispatch ran fine. A batch that still comes back incomplete is retried once with
    /// `retry_steps_per_dispatch`. (A time-based dispatch controller was tried there and dropped:
    /// a dispatch's time is dominated by the state traffic when it has few steps, and the
    /// controller shrank to 1 step per dispatch.)
    pub fn for_adapter(name: &str, software: bool) -> Self {
        let lavapipe = name.to_lowercase().contains("llvmpipe");
        if lavapipe || software {
            Self {
                instance_steps_per_dispatch: 1 << 24,
                max_steps_per_dispatch: 1024,
                retry_steps_per_dispatch: 64,
                max_dispatches_per_submit: 16,
                submit_target_s: 0.25,
            }
        } else {
            // Sized from an estimate, not a measurement (no hardware GPU was available): at
            // 1e9-1e10 instance-steps/s, 2^28 per dispatch is 0.03-0.3 s, short of any watchdog;
            // the submission size adapts to the measured time anyway.
            Self {
                instance_steps_per_dispatch: 1 << 28,
                max_steps_per_dispatch: 8192,
                retry_steps_per_dispatch: 256,
                max_dispatches_per_submit: 64,
                submit_target_s: 0.25,
            }
        }
    }
}

/// The kernel's uniform block (`struct Dispatch` in `shaders/step.wgsl`); layout checked against
/// the WGSL by naga reflection in `tests/gpu_layout.rs`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StepUniforms {
    /// Instances in the batch: the stride of every struct-of-arrays buffer.
    pub n_instances: u32,
    /// First sample n this dispatch runs.
    pub step0: u32,
    /// Samples this dispatch runs from `step0` (cut at `last_step`).
    pub step_count: u32,
    /// The run's last sample, [`BatchSetup::steps`] (n = 0..=last_step).
    pub last_step: u32,
    /// First sample of the tip-residual window (the last 20 % of the horizon).
    pub residual_start: u32,
    /// Trajectory decimation: every `decimate`-th sample is captured.
    pub decimate: u32,
    /// Captured samples per trajectory (the stride of a slot in the trajectory buffer).
    pub traj_samples: u32,
    /// Slots of each instance's delayed-torque ring (0 when no instance is delayed).
    pub ring_slots: u32,
    /// Modal kernel: 0, or each dispatch is a pair, the stalling pipeline then the full one
    /// (`STIFF_STEPS` in `shaders/modal.wgsl`), both continuing each instance from `resume`, the
    /// stalling one for up to `step_count` steps, the full one for up to `pair_budget` short of
    /// the pair's frontier `step0 + step_count`.
    pub pair_budget: u32,
}

/// One specialisation of a kernel's pipeline: the modal path class, if any, and whether it is the
/// stalling half of a pair (`STIFF_STEPS` in `shaders/modal.wgsl`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Variant {
    class: Option<PathClass>,
    stall: bool,
}

impl Variant {
    /// The pipeline-overridable constants it sets.
    fn constants(&self) -> Vec<(&'static str, f64)> {
        let mut c: Vec<(&'static str, f64)> = self
            .class
            .map(|c| c.overrides().to_vec())
            .unwrap_or_default();
        if self.stall {
            c.push(("STIFF_STEPS", 1.0));
        }
        c
    }
}

/// The key a pipeline is cached under: scheme, precision and variant, and its node or mode-slot count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct PipelineKey {
    scheme: KernelScheme,
    precision: Precision,
    class: Option<PathClass>,
    stall: bool,
    size: usize,
}

impl PipelineKey {
    fn new(setup: &BatchSetup, precision: Precision, variant: Variant) -> Self {
        Self {
            scheme: setup.scheme,
            precision,
            class: variant.class,
            stall: variant.stall,
            size: setup.nodes.max(setup.slots),
        }
    }
}

fn pipeline(
    ctx: &GpuContext,
    setup: &BatchSetup,
    precision: Precision,
    variant: Variant,
    source: &str,
    entry: &'static str,
    batch: usize,
) -> Result<wgpu::ComputePipeline, GpuError> {
    let key = PipelineKey::new(setup, precision, variant);
    if let Some(p) = ctx.pipelines.lock().unwrap().get(&key) {
        return Ok(p.clone());
    }
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = ctx
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(entry),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
    let constants = variant.constants();
    let pipe = ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&ctx.pipeline_layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                ..Default::default()
            },
            cache: None,
        });
    if let Some(err) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Kernel {
            kernel: entry.into(),
            batch,
            why: format!("pipeline creation failed: {err}"),
            source: Some(Box::new(err)),
        });
    }
    ctx.pipelines.lock().unwrap().insert(key, pipe.clone());
    Ok(pipe)
}

fn read_back<T: bytemuck::Pod>(
    ctx: &GpuContext,
    src: &wgpu::Buffer,
    bytes: u64,
    kernel: &str,
    batch: usize,
) -> Result<Vec<T>, GpuError> {
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(src, 0, &staging, 0, bytes);
    ctx.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    wait(ctx, kernel, batch)?;
    let kernel_err = |what: &str, e: GpuSource| GpuError::Kernel {
        kernel: kernel.into(),
        batch,
        why: format!("{what}: {e}"),
        source: Some(e),
    };
    rx.recv()
        .map_err(|e| kernel_err("readback never completed", Box::new(e)))?
        .map_err(|e| kernel_err("readback failed", Box::new(e)))?;
    let view = staging
        .get_mapped_range(..)
        .map_err(|e| kernel_err("readback mapping failed", Box::new(e)))?;
    let out = bytemuck::cast_slice::<u8, T>(&view).to_vec();
    drop(view);
    staging.unmap();
    Ok(out)
}

fn wait(ctx: &GpuContext, kernel: &str, batch: usize) -> Result<(), GpuError> {
    wait_until(ctx, None, kernel, batch)
}

fn wait_for(
    ctx: &GpuContext,
    index: wgpu::SubmissionIndex,
    kernel: &str,
    batch: usize,
) -> Result<(), GpuError> {
    wait_until(ctx, Some(index), kernel, batch)
}

fn wait_until(
    ctx: &GpuContext,
    index: Option<wgpu::SubmissionIndex>,
    kernel: &str,
    batch: usize,
) -> Result<(), GpuError> {
    let r = ctx.device.poll(wgpu::PollType::Wait {
        submission_index: index,
        timeout: None,
    });
    if let Some(why) = ctx.lost.lock().unwrap().clone() {
        return Err(GpuError::DeviceLost {
            kernel: kernel.into(),
            batch,
            why,
        });
    }
    r.map_err(|e| GpuError::Kernel {
        kernel: kernel.into(),
        batch,
        why: format!("device poll failed: {e}"),
        source: Some(Box::new(e)),
    })?;
    Ok(())
}

/// Runs one prepared batch (already sized to the adapter's limits) in precision `R`, with the
/// pipeline specialised to `class` where every instance of the batch is of that modal path class
/// (see [`KernelBatch::path_classes`]; `None`: the kernel decides per instance).
/// `batch_index` names the batch in errors; `progress` gets the fraction of steps done; `obs` is
/// warned when the batch is retried with shorter dispatches.
pub fn run_batch<R: Real>(
    ctx: &GpuContext,
    batch: &KernelBatch,
    class: Option<PathClass>,
    batch_index: usize,
    progress: &dyn Fn(f64),
    obs: &dyn crate::observe::Observer,
) -> Result<BatchResult, GpuError> {
    let plan = ctx.dispatch_plan;
    match run_batch_with::<R>(
        ctx,
        batch,
        class,
        batch_index,
        progress,
        plan.max_steps_per_dispatch,
    ) {
        Err(GpuError::Incomplete { why, .. }) => {
            ctx.retried_batches
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            obs.warn(&format!(
                "kernel `{}`, batch {batch_index}: {why}; retrying with {} steps per dispatch",
                batch_kernel::<R>(&batch.setup).1,
                plan.retry_steps_per_dispatch
            ));
            run_batch_with::<R>(
                ctx,
                batch,
                class,
                batch_index,
                progress,
                plan.retry_steps_per_dispatch,
            )
        }
        other => other,
    }
}

fn run_batch_with<R: Real>(
    ctx: &GpuContext,
    batch: &KernelBatch,
    class: Option<PathClass>,
    batch_index: usize,
    progress: &dyn Fn(f64),
    max_steps_per_dispatch: u32,
) -> Result<BatchResult, GpuError> {
    if R::PRECISION == Precision::F64 && !ctx.shader_f64 {
        return Err(GpuError::NoF64(ctx.adapter.name.clone()));
    }
    let setup = batch.setup;
    let n = batch.len();
    let (source, entry) = batch_kernel::<R>(&setup);
    let limit = ctx.limits.max_storage_buffer_binding_size;
    let row = largest_row_bytes::<R>(&setup);
    let traj_len =
        (batch.traj_count.max(1) * setup.traj_samples as usize * TRAJ_COLUMNS.len()) as u64;
    if row * n as u64 > limit || traj_len * R::BYTES as u64 > limit {
        return Err(GpuError::Kernel {
            kernel: entry.into(),
            batch: batch_index,
            why: format!(
                "batch of {n} instances needs {} bytes in one binding, above the adapter's {limit}",
                (row * n as u64).max(traj_len * R::BYTES as u64)
            ),
            source: None,
        });
    }
    let groups = (n as u32).div_ceil(WORKGROUP_SIZE);
    if groups > ctx.limits.max_compute_workgroups_per_dimension {
        return Err(GpuError::Kernel {
            kernel: entry.into(),
            batch: batch_index,
            why: format!("{groups} workgroups exceed the adapter's per-dimension limit"),
            source: None,
        });
    }
    let pipe = pipeline(
        ctx,
        &setup,
        R::PRECISION,
        Variant {
            class,
            stall: false,
        },
        &source,
        entry,
        batch_index,
    )?;
    // Undelayed modal classes run each dispatch as a pair: the stalling pipeline without the
    // stiff sub-step code, then the full one for the instances it stopped (see `STIFF_STEPS`).
    // Delayed steps are never sub-stepped, so their pipeline has no such code to leave out.
    let paired =
        setup.scheme == KernelScheme::Modal && class.is_some_and(|c| !c.delayed && !c.sampled);
    let stall_pipe = if paired {
        Some(pipeline(
            ctx,
            &setup,
            R::PRECISION,
            Variant { class, stall: true },
            &source,
            entry,
            batch_index,
        )?)
    } else {
        None
    };

    // The scheme's tables, ready to upload (struct-of-arrays, kernel precision, initial state).
    let DeviceTables {
        params,
        uparams,
        state,
        metrics,
        ring,
    } = batch.device_tables::<R>();
    let resume = vec![0u32; n];
    let traj = vec![R::zero(); traj_len as usize];

    let dev = &ctx.device;
    let plan = ctx.dispatch_plan;
    let sizes = BufferSizes {
        bytes: [
            params.len() * R::BYTES,
            uparams.len() * 4,
            state.len() * R::BYTES,
            metrics.len() * R::BYTES,
            ring.len() * R::BYTES,
            traj.len() * R::BYTES,
            resume.len() * 4,
        ]
        .map(|b| b as u64),
        uniform_slots: plan.max_dispatches_per_submit.max(1) as u64,
    };
    // The buffers and bind groups of the previous batch are reused when they are large enough
    // (every batch of a sweep after its first, path classes included): only contents are written.
    let mut cache = ctx.buffers.lock().unwrap();
    let reuse = cache.as_ref().is_some_and(|b| b.sizes.holds(&sizes));
    if !reuse {
        *cache = None; // free the old set before allocating the new one
        *cache = Some(BatchBuffers::new(ctx, sizes, entry, batch_index)?);
    }
    let bufs = cache.as_ref().expect("buffers were just made");
    for (buffer, bytes) in bufs.storage.iter().zip([
        bytemuck::cast_slice::<R, u8>(&params),
        bytemuck::cast_slice(&uparams),
        bytemuck::cast_slice(&state),
        bytemuck::cast_slice(&metrics),
        bytemuck::cast_slice(&ring),
        bytemuck::cast_slice(&traj),
        bytemuck::cast_slice(&resume),
    ]) {
        ctx.queue.write_buffer(buffer, 0, bytes);
    }
    drop((params, uparams, state, metrics, ring, traj, resume));
    let [_, _, _, b_metrics, _, b_traj, b_resume] = &bufs.storage;
    let (b_uniform, binds, align) = (&bufs.uniform, &bufs.binds, bufs.align);

    let total = setup.steps as u64 + 1; // samples n = 0..=steps
                                        // A modal step may run `substeps` sub-steps where the barrier is stiff: a pipeline that runs
                                        // them gets a budget for them (seen on lavapipe: 512 instances x 1024 modal steps of 3
                                        // sub-steps came back incomplete). A class's pipelines do not: delayed steps are never
                                        // sub-stepped, and an undelayed class runs as pairs, whose full pipeline has its own budget
                                        // (`pair_budget`). On lavapipe, 1024 steps per dispatch instead of 64 made the modal kernel
                                        // ~1.2x faster: each dispatch reloads every instance's tables.
    let per_step = if class.is_some() {
        1
    } else {
        setup.substeps.max(1)
    };
    let cap = (max_steps_per_dispatch / per_step)
        .max(16)
        .min(max_steps_per_dispatch);
    let chunk = ((plan.instance_steps_per_dispatch / (n as u64 * per_step as u64)).clamp(1, total)
        as u32)
        .min(cap);
    // A pair's full pipeline runs at most this many steps per dispatch, each possibly sub-stepped:
    // the budget of the pipelines without classes. Instances a stiff stretch left behind the
    // pairs' frontier then advance at their own pace (`resume`) and are caught up at the end
    // (pairs whose frontier is the last sample).
    let pair_budget = if paired {
        (max_steps_per_dispatch / setup.substeps.max(1)).clamp(1, chunk)
    } else {
        0
    };
    let mut step0 = 0u32;
    let mut dispatches_left = total.div_ceil(chunk as u64);
    // Catch-up rounds so far, and the most there can be: every round advances each instance not
    // done by at least one step (an incomplete batch is reported, and retried, past that).
    let mut catch_up_rounds = 0u64;
    // Dispatches per submission: starts at 1 and grows toward `submit_target_s` from the measured
    // time of the submissions so far; at most two submissions are in flight.
    let mut per_submit = 1u32;
    let mut in_flight: Option<(wgpu::SubmissionIndex, u32, std::time::Instant)> = None;
    loop {
        let mut next = None;
        if dispatches_left > 0 {
            let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
            let first = step0;
            let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("step chunks"),
            });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(entry),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipe);
                for (k, bind) in binds.iter().enumerate().take(per_submit as usize) {
                    if dispatches_left == 0 {
                        break;
                    }
                    // A pair's step count is each instance's budget from its own resume point.
                    let count = if paired {
                        chunk
                    } else {
                        chunk.min((total - step0 as u64) as u32)
                    };
                    let uni = StepUniforms {
                        n_instances: n as u32,
                        step0,
                        step_count: count,
                        last_step: setup.steps,
                        residual_start: setup.residual_start,
                        decimate: setup.decimate,
                        traj_samples: setup.traj_samples,
                        ring_slots: setup.ring_slots,
                        pair_budget,
                    };
                    ctx.queue
                        .write_buffer(b_uniform, k as u64 * align, bytemuck::bytes_of(&uni));
                    pass.set_bind_group(0, bind, &[]);
                    if let Some(stall) = &stall_pipe {
                        pass.set_pipeline(stall);
                        pass.dispatch_workgroups(groups, 1, 1);
                        pass.set_pipeline(&pipe);
                    }
                    pass.dispatch_workgroups(groups, 1, 1);
                    step0 = (step0 as u64 + count as u64).min(total) as u32;
                    dispatches_left -= 1;
                }
            }
            let index = ctx.queue.submit([enc.finish()]);
            if let Some(err) = pollster::block_on(scope.pop()) {
                return Err(GpuError::Kernel {
                    kernel: entry.into(),
                    batch: batch_index,
                    why: format!("dispatches from step {first} failed validation: {err}"),
                    source: Some(Box::new(err)),
                });
            }
            next = Some((index, step0, std::time::Instant::now()));
        }
        // Wait for the older submission (the new one keeps the device busy meanwhile).
        if let Some((index, done, started)) = in_flight.take() {
            wait_for(ctx, index, entry, batch_index)?;
            let took = started.elapsed().as_secs_f64();
            progress(done as f64 / total as f64);
            if took < plan.submit_target_s / 2.0 {
                per_submit = (per_submit * 2).min(plan.max_dispatches_per_submit);
            }
        }
        in_flight = next;
        if dispatches_left == 0 {
            // The last submission: wait for it here.
            if let Some((index, done, _)) = in_flight.take() {
                wait_for(ctx, index, entry, batch_index)?;
                progress(done as f64 / total as f64);
            }
            if !paired {
                break;
            }
            // Pairs: the instances a stiff stretch held back get more pairs, as many at once as
            // the slowest needs if every step left were stiff (done instances run zero steps).
            let resume: Vec<u32> = read_back(ctx, b_resume, (n * 4) as u64, entry, batch_index)?;
            let behind = total
                - resume
                    .iter()
                    .map(|&r| r as u64)
                    .min()
                    .unwrap_or(total)
                    .min(total);
            if behind == 0 {
                break;
            }
            catch_up_rounds += 1;
            if catch_up_rounds > total {
                break; // the completion check below reports it
            }
            dispatches_left = behind
                .div_ceil(pair_budget as u64)
                .min(plan.max_dispatches_per_submit as u64);
            per_submit = plan.max_dispatches_per_submit;
        }
    }

    let raw: Vec<R> = read_back(
        ctx,
        b_metrics,
        (slot::COUNT * n * R::BYTES) as u64,
        entry,
        batch_index,
    )?;
    let mut raw_metrics = Vec::with_capacity(n);
    for i in 0..n {
        let m: Vec<f64> = (0..slot::COUNT).map(|k| raw[k * n + i].to_f64()).collect();
        // A finished instance has folded steps + 1 samples; a diverged one stopped early. Anything
        // else (zeros read back, a dispatch that never ran) is an engine failure, not a result.
        let samples = m[slot::SAMPLES];
        let diverged = m[slot::DIVERGED] > 0.5;
        if !(samples == total as f64 || (diverged && samples < total as f64)) {
            return Err(GpuError::Incomplete {
                kernel: entry.into(),
                batch: batch_index,
                why: format!("instance {i} of the batch folded {samples} of {total} samples and is not flagged diverged: the kernel did not run to completion"),
            });
        }
        raw_metrics.push(m);
    }
    let mut trajectories = Vec::new();
    if batch.traj_count > 0 {
        let t: Vec<R> = read_back(ctx, b_traj, traj_len * R::BYTES as u64, entry, batch_index)?;
        let per = setup.traj_samples as usize * TRAJ_COLUMNS.len();
        for slot_i in 0..batch.traj_count {
            trajectories.push(
                t[slot_i * per..(slot_i + 1) * per]
                    .chunks_exact(TRAJ_COLUMNS.len())
                    .map(|c| std::array::from_fn(|k| c[k].to_f64()))
                    .collect(),
            );
        }
    }
    let horizon_s = setup.steps as f64 * setup.dt;
    let metrics = raw_metrics
        .iter()
        .map(|m| Metrics::from_kernel_slots(m, horizon_s))
        .collect();
    Ok(BatchResult {
        metrics,
        raw_metrics,
        trajectories,
    })
}
