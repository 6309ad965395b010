//! flexsweep: lockstep sweeps of a flexible spacecraft (rigid hub + two Euler-Bernoulli beams)
//! under prescribed-performance boundary control, on the GPU or on its CPU mirror.
//!
//! Data flows one way: parameters -> instances -> (GPU buffers | mirror inputs) -> kernels that step
//! and accumulate metrics -> rows. Physics lives in [`truth`] and [`scheme`] only; [`gpu`] moves
//! bytes and never knows what a beam is.

pub mod bench;
pub mod conform;
pub mod cpu;
pub mod engine;
pub mod error;
pub mod falsify;
pub mod gpu;
pub mod input;
pub mod interrupt;
pub mod kernels;
pub mod margin;
pub mod memory;
pub mod metrics;
pub mod observe;
pub mod output;
pub mod paper;
pub mod params;
pub mod plot;
pub mod real;
pub mod report;
pub mod sampling;
pub mod scheme;
pub mod search;
pub mod sweep;
pub mod truth;
pub mod workload;

pub use error::{Error, Result};
