//! The GPU engine: adapter and device, kernel source assembly, pipelines, buffers, the time loop
//! chunked across dispatches, and readback. Nothing physical lives here: the kernel tables come
//! prepared from [`crate::scheme`], and this module moves their bytes.

mod buffers;
mod context;
mod runner;
mod source;

pub(crate) use buffers::largest_row_bytes;
pub use context::{list_adapters, AdapterSummary, GpuContext, GpuError, GpuSource};
pub use runner::{run_batch, StepUniforms, WORKGROUP_SIZE};
pub use source::{
    batch_kernel, kernel_source, modal_kernel_source, KERNEL_NAME, MODAL_KERNEL_NAME,
};
