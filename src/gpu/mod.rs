//! The GPU engine: adapter and device, kernel source assembly, pipelines, buffers, and the
//! execution of a batch's dispatch plan (upload, dispatch, read back). Nothing physical lives
//! here: the plan ([`crate::scheme::modal::plan::DispatchPlan`]) comes from the scheme, with the
//! pipelines, buffers, dispatches and read-backs it needs, and this module moves their bytes.

mod buffers;
mod context;
mod runner;
mod source;

/// The kernels' uniform block, which the runner writes once per dispatch (defined with the plan).
pub use crate::scheme::modal::plan::StepUniforms;
pub use context::{list_adapters, AdapterSummary, GpuContext, GpuError, GpuSource};
pub use runner::{run_batch, DispatchBudget, WORKGROUP_SIZE};
pub use source::{
    batch_kernel, entry_point, kernel_source, modal_kernel_source, KERNEL_NAME, MODAL_KERNEL_NAME,
};
