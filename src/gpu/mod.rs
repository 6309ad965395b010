//! The GPU engine: adapter and device, kernel source assembly, pipelines, buffers, the time loop
//! chunked across dispatches, and readback. Nothing physical lives here: the kernel tables come
//! prepared from [`crate::scheme`], and this module moves their bytes.

mod context;
mod runner;

pub use context::{list_adapters, AdapterSummary, GpuContext, GpuError};
pub use runner::{batch_kernel, kernel_source, modal_kernel_source, run_batch, StepUniforms, KERNEL_NAME, MODAL_KERNEL_NAME, WORKGROUP_SIZE};
pub(crate) use runner::largest_row_bytes;
