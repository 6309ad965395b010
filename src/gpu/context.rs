//! Adapter and device selection.
//!
//! The adapter is the best one present (discrete > integrated > virtual > software such as Mesa's
//! lavapipe), or the first whose name contains `FLEXSWEEP_ADAPTER` when that variable is set.
//! `SHADER_F64` is requested whenever the adapter has it; the device gets the adapter's own
//! limits (lavapipe's storage buffers stop at 128 MiB; the engine sizes batches to the limits).

use std::sync::{Arc, Mutex};
use thiserror::Error;

/// The wgpu error under a [`GpuError`], where wgpu gave a typed one (its `source()`).
pub type GpuSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Failures of GPU adapter selection, device creation and kernel runs. Where wgpu gave a typed
/// error it is the `source()`; the message quotes it too.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum GpuError {
    /// No adapter was enumerated at all (no Vulkan/Metal/DX12 device or driver).
    #[error("no GPU adapter found (no Vulkan/Metal/DX12 device; on Linux install a Vulkan driver, e.g. mesa-vulkan-drivers for the lavapipe software device)")]
    NoAdapter,
    /// `FLEXSWEEP_ADAPTER` is set but no adapter's name contains it (the value set).
    #[error("no adapter matches FLEXSWEEP_ADAPTER = `{0}`; `flexsweep devices` lists them")]
    NoMatchingAdapter(String),
    /// An f64 batch was run on an adapter (named) without SHADER_F64.
    #[error("adapter `{0}` has no SHADER_F64: run with --precision f32, or --backend cpu")]
    NoF64(String),
    /// f64 kernels asked for on `--backend gpu` (the adapter described) without SHADER_F64.
    #[error("{0} has no SHADER_F64: use --precision f32 or --backend cpu")]
    NoF64Asked(String),
    /// The adapter refused the device request.
    #[error("device request failed on `{adapter}`: {source}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// The error wgpu gave.
        #[source]
        source: wgpu::RequestDeviceError,
    },
    /// A kernel step failed: the batch exceeds the adapter's limits, or buffer allocation,
    /// pipeline creation, dispatch validation, a device poll or a readback failed.
    #[error("kernel `{kernel}`, batch {batch}: {why}")]
    Kernel {
        /// The kernel's entry point.
        kernel: String,
        /// The batch's index in the run.
        batch: usize,
        /// What failed.
        why: String,
        /// The wgpu error, where wgpu gave one (its text is in `why` too).
        #[source]
        source: Option<GpuSource>,
    },
    /// A batch's metrics came back with an instance that neither finished nor is flagged
    /// diverged (the kernel did not run to completion); `run_batch` retries it once with
    /// shorter dispatches.
    #[error("kernel `{kernel}`, batch {batch}: {why}")]
    Incomplete {
        /// The kernel's entry point.
        kernel: String,
        /// The batch's index in the run.
        batch: usize,
        /// Which instance fell short, and by how many samples.
        why: String,
    },
    /// The device-lost callback fired while the batch was waited on.
    #[error("kernel `{kernel}`, batch {batch}: GPU device lost ({why})")]
    DeviceLost {
        /// The kernel's entry point.
        kernel: String,
        /// The batch's index in the run.
        batch: usize,
        /// The loss reason and message from the callback.
        why: String,
    },
}

/// What `flexsweep devices` prints of an adapter.
#[derive(Debug, Clone)]
pub struct AdapterSummary {
    /// The adapter's name as the driver reports it (matched by `FLEXSWEEP_ADAPTER`).
    pub name: String,
    /// The graphics API backend (`Vulkan`, `Metal`, `Dx12`, ...).
    pub backend: String,
    /// The device type (`DiscreteGpu`, `IntegratedGpu`, `VirtualGpu`, `Cpu`, `Other`).
    pub device_type: String,
    /// The driver name and driver info.
    pub driver: String,
    /// Whether the adapter offers SHADER_F64 (f64 kernels).
    pub shader_f64: bool,
    /// The largest storage-buffer binding, bytes.
    pub max_storage_buffer_binding_size: u64,
    /// The largest buffer, bytes.
    pub max_buffer_size: u64,
    /// The most workgroups one dispatch may have in each dimension.
    pub max_compute_workgroups_per_dimension: u32,
    /// The most storage buffers one shader stage may bind.
    pub max_storage_buffers_per_shader_stage: u32,
}

fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::PRIMARY;
    wgpu::Instance::new(desc)
}

fn summary(a: &wgpu::Adapter) -> AdapterSummary {
    let info = a.get_info();
    let limits = a.limits();
    AdapterSummary {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string(),
        shader_f64: a.features().contains(wgpu::Features::SHADER_F64),
        max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
        max_buffer_size: limits.max_buffer_size,
        max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
        max_storage_buffers_per_shader_stage: limits.max_storage_buffers_per_shader_stage,
    }
}

fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// Every adapter the engine could use, best first.
pub fn list_adapters() -> Vec<AdapterSummary> {
    let mut adapters = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::PRIMARY));
    adapters.sort_by_key(|a| rank(a.get_info().device_type));
    adapters.iter().map(summary).collect()
}

/// An open device, ready for kernels.
pub struct GpuContext {
    /// The open device.
    pub device: wgpu::Device,
    /// The device's command queue.
    pub queue: wgpu::Queue,
    /// What the chosen adapter is (name, backend, limits).
    pub adapter: AdapterSummary,
    /// Whether f64 kernels can run.
    pub shader_f64: bool,
    /// The device's limits (the adapter's own; batches are sized to them).
    pub limits: wgpu::Limits,
    /// The adapter's device type (decides `auto` and the dispatch sizing).
    pub device_type: wgpu::DeviceType,
    /// How batches are cut into dispatches and submissions on this adapter.
    pub dispatch_budget: super::runner::DispatchBudget,
    /// Batches that came back incomplete and were run again with short dispatches (each is also
    /// warned about on screen). 0 is expected: a retry means a dispatch budget is wrong.
    pub retried_batches: std::sync::atomic::AtomicUsize,
    /// Set by the device-lost callback.
    pub(crate) lost: Arc<Mutex<Option<String>>>,
    /// The last batch's buffers and bind groups, reused by every later batch they are large enough for.
    pub(crate) buffers: Mutex<Option<super::buffers::BatchBuffers>>,
    /// The kernels' one bind-group layout and pipeline layout (both kernels, every path class), so
    /// that one set of bind groups serves every pipeline.
    pub(crate) bind_layout: wgpu::BindGroupLayout,
    pub(crate) pipeline_layout: wgpu::PipelineLayout,
    /// Compiled pipelines by (kernel, precision, node or mode-slot count; specialisation): built once
    /// per sweep.
    pub(crate) pipelines:
        Mutex<std::collections::HashMap<super::runner::PipelineKey, wgpu::ComputePipeline>>,
}

impl GpuContext {
    /// Opens the best adapter (or the one named by `FLEXSWEEP_ADAPTER`).
    pub fn new() -> Result<Self, GpuError> {
        let inst = instance();
        let mut adapters = pollster::block_on(inst.enumerate_adapters(wgpu::Backends::PRIMARY));
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter);
        }
        adapters.sort_by_key(|a| rank(a.get_info().device_type));
        let adapter = match std::env::var("FLEXSWEEP_ADAPTER") {
            Ok(want) if !want.is_empty() => {
                let w = want.to_lowercase();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&w))
                    .ok_or(GpuError::NoMatchingAdapter(want))?
            }
            _ => adapters.into_iter().next().unwrap(),
        };
        let summary = summary(&adapter);
        let device_type = adapter.get_info().device_type;
        let shader_f64 = summary.shader_f64;
        let features = if shader_f64 {
            wgpu::Features::SHADER_F64
        } else {
            wgpu::Features::empty()
        };
        let limits = adapter.limits();
        let desc = wgpu::DeviceDescriptor {
            label: Some("flexsweep"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&desc)).map_err(|e| GpuError::Device {
                adapter: summary.name.clone(),
                source: e,
            })?;
        let lost = Arc::new(Mutex::new(None));
        let lost_cb = lost.clone();
        device.set_device_lost_callback(move |reason, msg| {
            *lost_cb.lock().unwrap() = Some(format!("{reason:?}: {msg}"));
        });
        let dispatch_budget = super::runner::DispatchBudget::for_adapter(
            &summary.name,
            device_type == wgpu::DeviceType::Cpu,
        );
        let (bind_layout, pipeline_layout) = super::buffers::kernel_layouts(&device);
        Ok(Self {
            device,
            queue,
            adapter: summary,
            shader_f64,
            limits,
            device_type,
            dispatch_budget,
            buffers: Mutex::new(None),
            retried_batches: Default::default(),
            bind_layout,
            pipeline_layout,
            lost,
            pipelines: Mutex::new(Default::default()),
        })
    }

    /// Whether the adapter is a software renderer on the host's CPU (device type `Cpu`: Mesa's
    /// lavapipe/llvmpipe, SwiftShader, WARP).
    pub fn is_software(&self) -> bool {
        self.device_type == wgpu::DeviceType::Cpu
    }

    /// A one-line description for screens and reports.
    pub fn describe(&self) -> String {
        format!(
            "{} ({}, {})",
            self.adapter.name, self.adapter.backend, self.adapter.device_type
        )
    }
}
