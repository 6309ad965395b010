//! One batch on the GPU, executing the [`DispatchPlan`] its scheme built: the pipelines it names
//! (compiled once per kernel, precision and specialisation, kept on the context), its uploads into
//! the context's buffers, its time loop chunked over dispatches and submissions (sized by the
//! adapter's [`DispatchBudget`]), and its read-backs. What the kernels need (which pipelines in
//! which order, which buffers, how many steps per dispatch, what the read-back words mean) is the
//! plan's: this module only uploads, dispatches and reads back.

use super::buffers::{BatchBuffers, BufferSizes};
use super::context::{GpuContext, GpuError, GpuSource};
use crate::real::{Precision, Real};
use crate::scheme::batch::BatchResult;
use crate::scheme::modal::plan::{DispatchPlan, Schedule, StepBudget, Uploads};
use std::time::Instant;

/// Threads per workgroup (`@workgroup_size` in the shader).
pub const WORKGROUP_SIZE: u32 = 64;

/// How a batch's time loop is cut into dispatches and submissions on an adapter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DispatchBudget {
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

impl DispatchBudget {
    /// The budget of an adapter. lavapipe (Mesa's llvmpipe, matched by name) keeps the workaround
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

    /// What one dispatch may take, with at most `max_steps_per_dispatch` steps: the plan's
    /// schedule sizes its dispatches to it.
    fn step_budget(&self, max_steps_per_dispatch: u32) -> StepBudget {
        StepBudget {
            instance_steps_per_dispatch: self.instance_steps_per_dispatch,
            max_steps_per_dispatch,
        }
    }
}

/// The key a pipeline is cached under: the kernel (entry point, precision, node or mode-slot
/// count) and the pipeline-overridable constants it is specialised by (values as bits).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct PipelineKey {
    entry: &'static str,
    precision: Precision,
    size: usize,
    constants: Vec<(&'static str, u64)>,
}

/// One batch's run on a context, by the names its errors give: the kernel's entry point and the
/// batch's index in the run.
struct Job<'a> {
    ctx: &'a GpuContext,
    kernel: &'static str,
    batch: usize,
}

impl Job<'_> {
    /// A [`GpuError::Kernel`] of this batch.
    fn error(&self, why: String, source: Option<GpuSource>) -> GpuError {
        GpuError::Kernel {
            kernel: self.kernel.into(),
            batch: self.batch,
            why,
            source,
        }
    }

    /// Fails when a buffer of the batch exceeds the adapter's binding limit, or its dispatches
    /// the workgroup limit.
    fn check_limits(&self, n: usize, bytes: &[&[u8]], groups: u32) -> Result<(), GpuError> {
        let limit = self.ctx.limits.max_storage_buffer_binding_size;
        let largest = bytes.iter().map(|b| b.len() as u64).max().unwrap_or(0);
        if largest > limit {
            return Err(self.error(
                format!("batch of {n} instances needs {largest} bytes in one binding, above the adapter's {limit}"),
                None,
            ));
        }
        if groups > self.ctx.limits.max_compute_workgroups_per_dimension {
            return Err(self.error(
                format!("{groups} workgroups exceed the adapter's per-dimension limit"),
                None,
            ));
        }
        Ok(())
    }

    /// Waits for submission `index` (every submission when `None`); fails when the device was
    /// lost or the poll failed.
    fn wait(&self, index: Option<wgpu::SubmissionIndex>) -> Result<(), GpuError> {
        let r = self.ctx.device.poll(wgpu::PollType::Wait {
            submission_index: index,
            timeout: None,
        });
        if let Some(why) = self.ctx.lost.lock().unwrap().clone() {
            return Err(GpuError::DeviceLost {
                kernel: self.kernel.into(),
                batch: self.batch,
                why,
            });
        }
        r.map_err(|e| self.error(format!("device poll failed: {e}"), Some(Box::new(e))))?;
        Ok(())
    }

    /// The first `bytes` bytes of `src`, through a staging buffer.
    fn read_back(&self, src: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        let (dev, queue) = (&self.ctx.device, &self.ctx.queue);
        let staging = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = dev.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(src, 0, &staging, 0, bytes);
        queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.wait(None)?;
        let failed = |what: &str, e: GpuSource| self.error(format!("{what}: {e}"), Some(e));
        rx.recv()
            .map_err(|e| failed("readback never completed", Box::new(e)))?
            .map_err(|e| failed("readback failed", Box::new(e)))?;
        let view = staging
            .get_mapped_range(..)
            .map_err(|e| failed("readback mapping failed", Box::new(e)))?;
        let out = view.to_vec();
        drop(view);
        staging.unmap();
        Ok(out)
    }

    /// The plan's pipeline with `constants`, from the context's cache or compiled (the source is
    /// generated only then).
    fn pipeline<R: Real>(
        &self,
        plan: &DispatchPlan<R>,
        constants: &[(&'static str, f64)],
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let key = PipelineKey {
            entry: plan.entry(),
            precision: R::PRECISION,
            size: plan.source_size(),
            constants: constants.iter().map(|&(k, v)| (k, v.to_bits())).collect(),
        };
        if let Some(p) = self.ctx.pipelines.lock().unwrap().get(&key) {
            return Ok(p.clone());
        }
        let dev = &self.ctx.device;
        let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(self.kernel),
            source: wgpu::ShaderSource::Wgsl(plan.source().into()),
        });
        let pipe = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(self.kernel),
            layout: Some(&self.ctx.pipeline_layout),
            module: &module,
            entry_point: Some(self.kernel),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            },
            cache: None,
        });
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(self.error(
                format!("pipeline creation failed: {err}"),
                Some(Box::new(err)),
            ));
        }
        self.ctx.pipelines.lock().unwrap().insert(key, pipe.clone());
        Ok(pipe)
    }

    /// Writes `uploads` into the context's buffers: the previous batch's when they are large
    /// enough (every batch of a sweep after its first, path classes included: only contents are
    /// written), else a new set.
    fn upload<'c, R: Real>(
        &self,
        cache: &'c mut Option<BatchBuffers>,
        uploads: &Uploads<R>,
    ) -> Result<&'c BatchBuffers, GpuError> {
        let bytes = uploads.bytes();
        let sizes = BufferSizes {
            bytes: bytes.map(|b| b.len() as u64),
            uniform_slots: self.ctx.dispatch_budget.max_dispatches_per_submit.max(1) as u64,
        };
        if !cache.as_ref().is_some_and(|b| b.sizes.holds(&sizes)) {
            *cache = None; // free the old set before allocating the new one
            *cache = Some(BatchBuffers::new(self.ctx, sizes, self.kernel, self.batch)?);
        }
        let bufs = cache.as_ref().expect("buffers were just made");
        for (buffer, b) in bufs.storage.iter().zip(bytes) {
            self.ctx.queue.write_buffer(buffer, 0, b);
        }
        Ok(bufs)
    }
}

/// The device side of a batch's time loop: its compiled pipelines (in dispatch order), its
/// buffers, and the workgroups of each dispatch.
struct Dispatcher<'a> {
    job: &'a Job<'a>,
    bufs: &'a BatchBuffers,
    pipelines: &'a [wgpu::ComputePipeline],
    groups: u32,
}

impl Dispatcher<'_> {
    /// Runs every round of `sched`: submissions of dispatches, the next recorded while the one
    /// before runs; `progress` gets the fraction of samples each finished submission covered.
    fn run(&self, sched: &mut Schedule, progress: &dyn Fn(f64)) -> Result<(), GpuError> {
        let budget = self.job.ctx.dispatch_budget;
        let mut dispatches_left = sched.first_round();
        // Dispatches per submission: starts at 1 and grows toward `submit_target_s` from the
        // measured time of the submissions so far; at most two submissions are in flight.
        let mut per_submit = 1u32;
        let mut in_flight: Option<(wgpu::SubmissionIndex, f64, Instant)> = None;
        loop {
            let mut next = None;
            if dispatches_left > 0 {
                let (index, recorded) =
                    self.submit(sched, dispatches_left.min(per_submit as u64))?;
                dispatches_left -= recorded;
                next = Some((index, sched.done_fraction(), Instant::now()));
            }
            // Wait for the older submission (the new one keeps the device busy meanwhile).
            if let Some((index, done, started)) = in_flight.take() {
                self.job.wait(Some(index))?;
                let took = started.elapsed().as_secs_f64();
                progress(done);
                if took < budget.submit_target_s / 2.0 {
                    per_submit = (per_submit * 2).min(budget.max_dispatches_per_submit);
                }
            }
            in_flight = next;
            if dispatches_left == 0 {
                // The round's last submission: wait for it here.
                if let Some((index, done, _)) = in_flight.take() {
                    self.job.wait(Some(index))?;
                    progress(done);
                }
                // A catch-up round, if the plan asks for one, runs as one submission.
                let Some(round) = self.catch_up(sched)? else {
                    break;
                };
                dispatches_left = round.min(budget.max_dispatches_per_submit as u64);
                per_submit = budget.max_dispatches_per_submit;
            }
        }
        Ok(())
    }

    /// Records and submits up to `count` dispatches of `sched` (at most one per uniform slot),
    /// each running the pipelines in order; returns the submission and the dispatches recorded.
    fn submit(
        &self,
        sched: &mut Schedule,
        count: u64,
    ) -> Result<(wgpu::SubmissionIndex, u64), GpuError> {
        let (ctx, bufs) = (self.job.ctx, self.bufs);
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let first = sched.frontier();
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("step chunks"),
            });
        let mut recorded = 0;
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(self.job.kernel),
                timestamp_writes: None,
            });
            for (k, bind) in bufs.binds.iter().enumerate().take(count as usize) {
                let uni = sched.next_dispatch();
                ctx.queue.write_buffer(
                    &bufs.uniform,
                    k as u64 * bufs.align,
                    bytemuck::bytes_of(&uni),
                );
                pass.set_bind_group(0, bind, &[]);
                for pipe in self.pipelines {
                    pass.set_pipeline(pipe);
                    pass.dispatch_workgroups(self.groups, 1, 1);
                }
                recorded += 1;
            }
        }
        let index = ctx.queue.submit([enc.finish()]);
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(self.job.error(
                format!("dispatches from step {first} failed validation: {err}"),
                Some(Box::new(err)),
            ));
        }
        Ok((index, recorded))
    }

    /// After a round: the dispatches of the next one, from the buffer the schedule reads back to
    /// decide (none when it needs none).
    fn catch_up(&self, sched: &mut Schedule) -> Result<Option<u64>, GpuError> {
        let Some(read) = sched.catch_up_read() else {
            return Ok(None);
        };
        let words = self
            .job
            .read_back(&self.bufs.storage[read.buffer], read.bytes)?;
        Ok(sched.next_round(&words))
    }
}

/// Runs one batch's plan in precision `R`. `batch_index` names the batch in errors; `progress`
/// gets the fraction of steps done; `obs` is warned when the batch came back incomplete and is
/// retried once with shorter dispatches ([`DispatchBudget::retry_steps_per_dispatch`]).
pub fn run_batch<R: Real>(
    ctx: &GpuContext,
    plan: &DispatchPlan<R>,
    batch_index: usize,
    progress: &dyn Fn(f64),
    obs: &dyn crate::observe::Observer,
) -> Result<BatchResult, GpuError> {
    let budget = ctx.dispatch_budget;
    match run_attempt(
        ctx,
        plan,
        batch_index,
        progress,
        budget.max_steps_per_dispatch,
    ) {
        Err(GpuError::Incomplete { why, .. }) => {
            ctx.retried_batches
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            obs.warn(&format!(
                "kernel `{}`, batch {batch_index}: {why}; retrying with {} steps per dispatch",
                plan.entry(),
                budget.retry_steps_per_dispatch
            ));
            run_attempt(
                ctx,
                plan,
                batch_index,
                progress,
                budget.retry_steps_per_dispatch,
            )
        }
        other => other,
    }
}

/// One run of `plan` with at most `max_steps_per_dispatch` steps per dispatch: upload, dispatch
/// every round of its schedule, read back, and the plan's interpretation of the words.
fn run_attempt<R: Real>(
    ctx: &GpuContext,
    plan: &DispatchPlan<R>,
    batch_index: usize,
    progress: &dyn Fn(f64),
    max_steps_per_dispatch: u32,
) -> Result<BatchResult, GpuError> {
    if R::PRECISION == Precision::F64 && !ctx.shader_f64 {
        return Err(GpuError::NoF64(ctx.adapter.name.clone()));
    }
    let job = Job {
        ctx,
        kernel: plan.entry(),
        batch: batch_index,
    };
    let groups = plan.workgroups();
    let uploads = plan.uploads();
    job.check_limits(plan.instances(), &uploads.bytes(), groups)?;
    let pipelines = plan
        .pipelines()
        .iter()
        .map(|constants| job.pipeline(plan, constants))
        .collect::<Result<Vec<_>, _>>()?;
    let mut cache = ctx.buffers.lock().unwrap();
    let bufs = job.upload(&mut cache, &uploads)?;
    drop(uploads);
    let mut sched = plan.schedule(ctx.dispatch_budget.step_budget(max_steps_per_dispatch));
    let dispatcher = Dispatcher {
        job: &job,
        bufs,
        pipelines: &pipelines,
        groups,
    };
    dispatcher.run(&mut sched, progress)?;
    let words = plan
        .read_backs()
        .iter()
        .map(|r| job.read_back(&bufs.storage[r.buffer], r.bytes))
        .collect::<Result<Vec<_>, _>>()?;
    plan.interpret(&words).map_err(|why| GpuError::Incomplete {
        kernel: job.kernel.into(),
        batch: batch_index,
        why,
    })
}
