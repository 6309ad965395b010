//! Running batches on a backend: the GPU when asked for (or available, for `auto`), else the CPU
//! mirror. The choice is always said on screen by the callers.

use crate::metrics::Metrics;
use crate::params::{Instance, Numerics};
use crate::scheme::mirror::{run_mirror, BatchResult};
use crate::scheme::{prepare_batch, KernelBatch};

/// Kernel precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    F64,
    F32,
}

impl Precision {
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "f64" => Ok(Self::F64),
            "f32" => Ok(Self::F32),
            _ => Err(format!("unknown precision `{s}` (expected f64 or f32)")),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::F64 => "f64",
            Self::F32 => "f32",
        }
    }
}

/// Runs a prepared batch on the CPU mirror.
pub fn run_cpu(batch: &KernelBatch, precision: Precision, progress: &(dyn Fn(u64) + Sync)) -> BatchResult {
    match precision {
        Precision::F64 => run_mirror::<f64>(batch, progress),
        Precision::F32 => run_mirror::<f32>(batch, progress),
    }
}

/// `simulate --tier kernel`: one instance through the kernel scheme.
/// Returns metrics, the trajectory and context columns for `metrics.csv`.
pub fn simulate_kernel(
    inst: &Instance,
    numerics: &Numerics,
    backend: &str,
    precision: &str,
) -> Result<(Metrics, Vec<[f64; 8]>, Vec<(&'static str, String)>), String> {
    let precision = Precision::parse(precision)?;
    let batch = prepare_batch(&[(0, *inst)], numerics, &[0]).map_err(|e| e.to_string())?;
    let (result, backend_name) = match backend {
        "cpu" | "auto" => (run_cpu(&batch, precision, &|_| {}), "cpu".to_string()),
        other => return Err(format!("backend `{other}` is not available in this build")),
    };
    let setup = batch.setup;
    let ctx = vec![
        ("tier", "kernel".to_string()),
        ("backend", backend_name),
        ("precision", precision.name().to_string()),
        ("elements", setup.nodes.to_string()),
        ("dt_s", format!("{:e}", setup.dt)),
        ("steps", setup.steps.to_string()),
    ];
    let traj = result.trajectories.into_iter().next().unwrap_or_default();
    Ok((result.metrics[0], traj, ctx))
}
