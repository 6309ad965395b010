//! The dispatch plan of one kernel batch: what the GPU engine ([`crate::gpu`]) uploads, dispatches
//! and reads back, built by the scheme, which alone knows what the kernels need. A plan says
//! - which kernel runs and in which pipelines (the modal path class the pipeline is specialised to,
//!   and for an undelayed modal class the stalling/full pair, `STIFF_STEPS` in
//!   `shaders/modal.wgsl`), and over how many workgroups;
//! - the buffers to upload (struct-of-arrays, kernel precision, initial state);
//! - how the time loop is cut into dispatches ([`Schedule`]), with the pairs' catch-up rounds;
//! - which buffers are read back at the end, and how their words become a [`BatchResult`].
//!
//! Both schemes' plans live here: the FD kernel's is the modal one without path classes, pairs
//! or catch-up rounds.

use super::layout::PathClass;
use crate::metrics::{slot, Metrics};
use crate::real::Real;
use crate::scheme::batch::BatchResult;
use crate::scheme::layout::TRAJ_COLUMNS;
use crate::scheme::prepare::DeviceTables;
use crate::scheme::{BatchSetup, KernelBatch, KernelScheme};

/// The kernels' uniform block (`struct Dispatch` in `shaders/step.wgsl` and `shaders/modal.wgsl`),
/// one per dispatch; layout checked against the WGSL by naga reflection in `tests/gpu_layout.rs`.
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

/// The kernels' storage buffers, in binding order (bindings 1-7 of both kernels): indices into
/// [`Uploads::bytes`] and [`ReadBack::buffer`].
pub mod buffer {
    /// Parameter table (read-only).
    pub const PARAMS: usize = 0;
    /// u32 parameter table (read-only).
    pub const UPARAMS: usize = 1;
    /// State.
    pub const STATE: usize = 2;
    /// Metric accumulators.
    pub const METRICS: usize = 3;
    /// Delayed-torque ring.
    pub const RING: usize = 4;
    /// Captured trajectories.
    pub const TRAJ: usize = 5;
    /// Modal kernel: the sample each instance resumes at (unused by the FD kernel).
    pub const RESUME: usize = 6;
    /// Storage buffers per kernel.
    pub const COUNT: usize = 7;
}

/// Bytes per instance of the largest per-instance buffer, for batch sizing.
pub fn largest_row_bytes<R: Real>(setup: &BatchSetup) -> u64 {
    let b = R::BYTES as u64;
    [
        setup.param_count() as u64 * b,
        setup.uparam_count() as u64 * 4,
        setup.state_count() as u64 * b,
        slot::COUNT as u64 * b,
        setup.ring_slots as u64 * b,
    ]
    .into_iter()
    .max()
    .unwrap()
}

/// What the adapter allows one dispatch, from which a [`Schedule`] sizes its dispatches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepBudget {
    /// Instance-steps per dispatch: enough to amortise the state's load and store per dispatch.
    pub instance_steps_per_dispatch: u64,
    /// Upper bound of steps per dispatch (each thread loops over them).
    pub max_steps_per_dispatch: u32,
}

/// A buffer to read back: [`buffer`] index and bytes from its start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadBack {
    /// Which storage buffer ([`buffer`]).
    pub buffer: usize,
    /// Bytes to read from its start.
    pub bytes: u64,
}

/// One batch's buffer contents, ready to upload.
pub struct Uploads<R> {
    tables: DeviceTables<R>,
    traj: Vec<R>,
    resume: Vec<u32>,
}

impl<R: Real> Uploads<R> {
    /// Each storage buffer's bytes, in binding order ([`buffer`]).
    pub fn bytes(&self) -> [&[u8]; buffer::COUNT] {
        let t = &self.tables;
        [
            bytemuck::cast_slice(&t.params),
            bytemuck::cast_slice(&t.uparams),
            bytemuck::cast_slice(&t.state),
            bytemuck::cast_slice(&t.metrics),
            bytemuck::cast_slice(&t.ring),
            bytemuck::cast_slice(&self.traj),
            bytemuck::cast_slice(&self.resume),
        ]
    }
}

/// The plan of one batch in precision `R`, its pipelines specialised to `class` where every
/// instance is of that modal path class (see [`KernelBatch::path_classes`]; `None`: the kernel
/// decides per instance).
pub struct DispatchPlan<'a, R> {
    batch: &'a KernelBatch,
    class: Option<PathClass>,
    real: std::marker::PhantomData<R>,
}

impl<'a, R: Real> DispatchPlan<'a, R> {
    /// The plan of `batch` (already sized to the adapter's limits) for path class `class`.
    pub fn new(batch: &'a KernelBatch, class: Option<PathClass>) -> Self {
        Self {
            batch,
            class,
            real: std::marker::PhantomData,
        }
    }

    /// Instances in the batch.
    pub fn instances(&self) -> usize {
        self.batch.len()
    }

    /// The kernel's entry point (it names the kernel in errors and warnings).
    pub fn entry(&self) -> &'static str {
        crate::gpu::entry_point(self.batch.setup.scheme)
    }

    /// The kernel's complete WGSL source, as the GPU compiles it.
    pub fn source(&self) -> String {
        crate::gpu::batch_kernel::<R>(&self.batch.setup).0
    }

    /// What, with the entry point and the precision, decides the source: the FD node count or the
    /// modal mode-slot count (a pipeline cache key).
    pub fn source_size(&self) -> usize {
        self.batch.setup.nodes.max(self.batch.setup.slots)
    }

    /// Undelayed modal classes run each dispatch as a pair: the stalling pipeline without the
    /// stiff sub-step code, then the full one for the instances it stopped (see `STIFF_STEPS`).
    /// Delayed steps are never sub-stepped, so their pipeline has no such code to leave out.
    fn paired(&self) -> bool {
        self.batch.setup.scheme == KernelScheme::Modal
            && self.class.is_some_and(|c| !c.delayed && !c.sampled)
    }

    /// The pipelines every dispatch runs, in order, as the pipeline-overridable constants each
    /// sets: the class's path constants, and for a pair first the stalling half, then the full one.
    pub fn pipelines(&self) -> Vec<Vec<(&'static str, f64)>> {
        let full: Vec<(&'static str, f64)> = self
            .class
            .map(|c| c.overrides().to_vec())
            .unwrap_or_default();
        if self.paired() {
            let mut stall = full.clone();
            stall.push(("STIFF_STEPS", 1.0));
            vec![stall, full]
        } else {
            vec![full]
        }
    }

    /// Workgroups of each dispatch: one thread per instance.
    pub fn workgroups(&self) -> u32 {
        (self.batch.len() as u32).div_ceil(crate::gpu::WORKGROUP_SIZE)
    }

    /// Elements of the trajectory buffer (one slot's worth when nothing is captured: a binding
    /// cannot be empty).
    fn traj_len(&self) -> usize {
        self.batch.traj_count.max(1) * self.batch.setup.traj_samples as usize * TRAJ_COLUMNS.len()
    }

    /// The buffers' initial contents: the scheme's tables, zero trajectories, every instance
    /// resuming at sample 0.
    pub fn uploads(&self) -> Uploads<R> {
        Uploads {
            tables: self.batch.device_tables::<R>(),
            traj: vec![R::zero(); self.traj_len()],
            resume: vec![0u32; self.batch.len()],
        }
    }

    /// The time loop cut into dispatches within `budget`.
    pub fn schedule(&self, budget: StepBudget) -> Schedule {
        Schedule::new(
            self.batch.len(),
            &self.batch.setup,
            self.class,
            self.paired(),
            budget,
        )
    }

    /// The buffers read back once the time loop is done: the metric accumulators, then the
    /// captured trajectories, if any (the words [`DispatchPlan::interpret`] takes).
    pub fn read_backs(&self) -> Vec<ReadBack> {
        let n = self.batch.len();
        let mut reads = vec![ReadBack {
            buffer: buffer::METRICS,
            bytes: (slot::COUNT * n * R::BYTES) as u64,
        }];
        if self.batch.traj_count > 0 {
            reads.push(ReadBack {
                buffer: buffer::TRAJ,
                bytes: (self.traj_len() * R::BYTES) as u64,
            });
        }
        reads
    }

    /// The batch's results from the words of [`DispatchPlan::read_backs`], in that order; `Err`
    /// says which instance did not run to completion (a failure of the engine, not a result).
    pub fn interpret(&self, words: &[Vec<u8>]) -> Result<BatchResult, String> {
        let setup = &self.batch.setup;
        let raw_metrics = self.raw_metrics(&words[0])?;
        let trajectories = words
            .get(1)
            .map(|t| self.trajectories(t))
            .unwrap_or_default();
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

    /// Each instance's metric slots, checked for completion.
    fn raw_metrics(&self, bytes: &[u8]) -> Result<Vec<Vec<f64>>, String> {
        let raw: Vec<R> = pod_words(bytes);
        let n = self.batch.len();
        let total = self.batch.setup.steps as u64 + 1; // samples n = 0..=steps
        let mut raw_metrics = Vec::with_capacity(n);
        for i in 0..n {
            let m: Vec<f64> = (0..slot::COUNT).map(|k| raw[k * n + i].to_f64()).collect();
            // A finished instance has folded steps + 1 samples; a diverged one stopped early.
            // Anything else (zeros read back, a dispatch that never ran) is an engine failure.
            let samples = m[slot::SAMPLES];
            let diverged = m[slot::DIVERGED] > 0.5;
            if !(samples == total as f64 || (diverged && samples < total as f64)) {
                return Err(format!("instance {i} of the batch folded {samples} of {total} samples and is not flagged diverged: the kernel did not run to completion"));
            }
            raw_metrics.push(m);
        }
        Ok(raw_metrics)
    }

    /// The captured trajectories, in capture-slot order.
    fn trajectories(&self, bytes: &[u8]) -> Vec<Vec<[f64; 8]>> {
        let t: Vec<R> = pod_words(bytes);
        let per = self.batch.setup.traj_samples as usize * TRAJ_COLUMNS.len();
        (0..self.batch.traj_count)
            .map(|slot_i| {
                t[slot_i * per..(slot_i + 1) * per]
                    .chunks_exact(TRAJ_COLUMNS.len())
                    .map(|c| std::array::from_fn(|k| c[k].to_f64()))
                    .collect()
            })
            .collect()
    }
}

/// Read-back bytes as words of `T` (copied: a byte vector need not be aligned for `T`).
fn pod_words<T: bytemuck::Pod>(bytes: &[u8]) -> Vec<T> {
    let mut out = vec![T::zeroed(); bytes.len() / std::mem::size_of::<T>()];
    bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(bytes);
    out
}

/// The time loop of one batch cut into dispatches, each one uniform block
/// ([`Schedule::next_dispatch`]), run in rounds: the first covers every sample; a paired batch then
/// gets catch-up rounds for the instances a stiff stretch held back ([`Schedule::next_round`]).
#[derive(Debug, Clone)]
pub struct Schedule {
    /// The uniform block every dispatch shares, but for `step0` and `step_count`.
    uniforms: StepUniforms,
    /// Samples of the run, n = 0..=steps.
    total: u64,
    /// Steps per dispatch.
    chunk: u32,
    /// Whether dispatches are stalling/full pairs (see [`DispatchPlan::pipelines`]).
    paired: bool,
    /// The next dispatch's first sample: the frontier of the dispatches so far.
    step0: u32,
    /// Catch-up rounds so far.
    catch_up_rounds: u64,
}

impl Schedule {
    fn new(
        n: usize,
        setup: &BatchSetup,
        class: Option<PathClass>,
        paired: bool,
        budget: StepBudget,
    ) -> Self {
        let max_steps = budget.max_steps_per_dispatch;
        let total = setup.steps as u64 + 1; // samples n = 0..=steps
                                            // A modal step may run `substeps` sub-steps where the barrier is stiff: a pipeline that
                                            // runs them gets a budget for them (seen on lavapipe: 512 instances x 1024 modal steps of
                                            // 3 sub-steps came back incomplete). A class's pipelines do not: delayed steps are never
                                            // sub-stepped, and an undelayed class runs as pairs, whose full pipeline has its own
                                            // budget (`pair_budget`). On lavapipe, 1024 steps per dispatch instead of 64 made the
                                            // modal kernel ~1.2x faster: each dispatch reloads every instance's tables.
        let per_step = if class.is_some() {
            1
        } else {
            setup.substeps.max(1)
        };
        let cap = (max_steps / per_step).max(16).min(max_steps);
        let chunk = ((budget.instance_steps_per_dispatch / (n as u64 * per_step as u64))
            .clamp(1, total) as u32)
            .min(cap);
        // A pair's full pipeline runs at most this many steps per dispatch, each possibly
        // sub-stepped: the budget of the pipelines without classes. Instances a stiff stretch left
        // behind the pairs' frontier then advance at their own pace (`resume`) and are caught up
        // at the end (pairs whose frontier is the last sample).
        let pair_budget = if paired {
            (max_steps / setup.substeps.max(1)).clamp(1, chunk)
        } else {
            0
        };
        let uniforms = StepUniforms {
            n_instances: n as u32,
            step0: 0,
            step_count: 0,
            last_step: setup.steps,
            residual_start: setup.residual_start,
            decimate: setup.decimate,
            traj_samples: setup.traj_samples,
            ring_slots: setup.ring_slots,
            pair_budget,
        };
        Self {
            uniforms,
            total,
            chunk,
            paired,
            step0: 0,
            catch_up_rounds: 0,
        }
    }

    /// Dispatches of the first round: every sample of the run.
    pub fn first_round(&self) -> u64 {
        self.total.div_ceil(self.chunk as u64)
    }

    /// The first sample of the next dispatch (for messages).
    pub fn frontier(&self) -> u32 {
        self.step0
    }

    /// Fraction of the samples the dispatches so far cover.
    pub fn done_fraction(&self) -> f64 {
        self.step0 as f64 / self.total as f64
    }

    /// The next dispatch's uniform block; advances the frontier.
    pub fn next_dispatch(&mut self) -> StepUniforms {
        // A pair's step count is each instance's budget from its own resume point.
        let count = if self.paired {
            self.chunk
        } else {
            self.chunk.min((self.total - self.step0 as u64) as u32)
        };
        let uni = StepUniforms {
            step0: self.step0,
            step_count: count,
            ..self.uniforms
        };
        self.step0 = (self.step0 as u64 + count as u64).min(self.total) as u32;
        uni
    }

    /// What to read back after a round to decide on another: the resume points, for pairs only.
    pub fn catch_up_read(&self) -> Option<ReadBack> {
        self.paired.then_some(ReadBack {
            buffer: buffer::RESUME,
            bytes: self.uniforms.n_instances as u64 * 4,
        })
    }

    /// The dispatches of the next catch-up round from the resume points read back (the words of
    /// [`Schedule::catch_up_read`]), or `None` when the batch is done. The instances a stiff
    /// stretch held back get as many pairs at once as the slowest needs if every step left were
    /// stiff (done instances run zero steps); every round advances each instance not done by at
    /// least one step, so past `total` rounds the batch stops here and its completion check
    /// reports it.
    pub fn next_round(&mut self, resume_words: &[u8]) -> Option<u64> {
        let resume: Vec<u32> = pod_words(resume_words);
        let slowest = resume.iter().map(|&r| r as u64).min().unwrap_or(self.total);
        let behind = self.total - slowest.min(self.total);
        if behind == 0 {
            return None;
        }
        self.catch_up_rounds += 1;
        if self.catch_up_rounds > self.total {
            return None;
        }
        Some(behind.div_ceil(self.uniforms.pair_budget as u64))
    }
}
