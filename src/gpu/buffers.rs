//! The kernels' device buffers: the bind-group layout both kernels share, the per-instance
//! buffer sizes, and one batch's buffers and bind groups, kept on the context for reuse.

use super::context::{GpuContext, GpuError};
use crate::scheme::modal::plan::StepUniforms;

/// What decides whether a batch can reuse the previous batch's buffers: they must be at least
/// this large (the kernel indexes them with the batch's own instance count, so a larger buffer
/// serves a smaller batch).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BufferSizes {
    /// Bytes of params, uparams, state, metrics, ring, traj, resume.
    pub(super) bytes: [u64; 7],
    pub(super) uniform_slots: u64,
}

impl BufferSizes {
    pub(super) fn holds(&self, need: &BufferSizes) -> bool {
        self.uniform_slots >= need.uniform_slots
            && self
                .bytes
                .iter()
                .zip(need.bytes)
                .all(|(&have, want)| have >= want)
    }
}

/// The bindings of both kernels (`shaders/step.wgsl`, `shaders/modal.wgsl`): the dispatch uniform,
/// then params, uparams (read-only), state, metrics, ring, traj, resume (read-write; resume is the
/// modal kernel's only and unused by the FD kernel).
pub(crate) fn kernel_layouts(dev: &wgpu::Device) -> (wgpu::BindGroupLayout, wgpu::PipelineLayout) {
    let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let storage = |binding: u32, read_only: bool| {
        entry(binding, wgpu::BufferBindingType::Storage { read_only })
    };
    let entries = [
        entry(0, wgpu::BufferBindingType::Uniform),
        storage(1, true),
        storage(2, true),
        storage(3, false),
        storage(4, false),
        storage(5, false),
        storage(6, false),
        storage(7, false),
    ];
    let bind = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("kernel bindings"),
        entries: &entries,
    });
    let pipe = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("kernel"),
        bind_group_layouts: &[Some(&bind)],
        immediate_size: 0,
    });
    (bind, pipe)
}

/// One batch's device buffers and bind groups, owned by the [`GpuContext`] and kept for later
/// batches they are large enough for.
pub(crate) struct BatchBuffers {
    pub(super) sizes: BufferSizes,
    /// params, uparams, state, metrics, ring, traj, resume (bindings 1-7).
    pub(super) storage: [wgpu::Buffer; 7],
    /// One uniform slot per dispatch of a submission, `align` bytes apart (binding 0).
    pub(super) uniform: wgpu::Buffer,
    pub(super) align: u64,
    /// One bind group per uniform slot.
    pub(super) binds: Vec<wgpu::BindGroup>,
}

impl BatchBuffers {
    pub(super) fn new(
        ctx: &GpuContext,
        sizes: BufferSizes,
        entry: &str,
        batch: usize,
    ) -> Result<Self, GpuError> {
        let dev = &ctx.device;
        let scope = dev.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let labels = [
            "params", "uparams", "state", "metrics", "ring", "traj", "resume",
        ];
        let storage = std::array::from_fn(|k| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(labels[k]),
                // wgpu needs a size that is a multiple of 4 and not 0.
                size: sizes.bytes[k].max(4).next_multiple_of(4),
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        // One uniform slot per dispatch of a submission, each with its own bind group (the
        // pipeline's layout is derived from the shader, so per-dispatch offsets are static
        // bindings). A slot is rewritten only for a later submission: `write_buffer` is ordered on
        // the queue after the submissions already made, so the one in flight keeps its values.
        let align = (std::mem::size_of::<StepUniforms>() as u64)
            .next_multiple_of(ctx.limits.min_uniform_buffer_offset_alignment as u64);
        let uniform = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("dispatch"),
            size: align * sizes.uniform_slots,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Kernel {
                kernel: entry.into(),
                batch,
                why: format!("buffer allocation failed: {err}"),
                source: Some(Box::new(err)),
            });
        }
        let layout = &ctx.bind_layout;
        let binds = (0..sizes.uniform_slots)
            .map(|k| {
                let slot = wgpu::BufferBinding {
                    buffer: &uniform,
                    offset: k * align,
                    size: wgpu::BufferSize::new(std::mem::size_of::<StepUniforms>() as u64),
                };
                let mut entries = vec![wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(slot),
                }];
                for (i, b) in storage.iter().enumerate() {
                    entries.push(wgpu::BindGroupEntry {
                        binding: i as u32 + 1,
                        resource: b.as_entire_binding(),
                    });
                }
                dev.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("step"),
                    layout,
                    entries: &entries,
                })
            })
            .collect();
        Ok(Self {
            sizes,
            storage,
            uniform,
            align,
            binds,
        })
    }
}
