//! Mirrors of `shaders/shared/`: the functions both kernels use (table in [`crate::kernels`]).
//! The hash, the portable functions and the atanh are written out here, not taken from a crate,
//! because they must match their WGSL files operation for operation.

pub mod control;
pub mod envelope;
pub mod metrics;
pub mod modal_time;
pub mod noise;
pub mod portable;
pub mod pow2;
pub mod prelude;
