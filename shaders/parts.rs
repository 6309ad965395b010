//! The WGSL parts of the kernels and the order they are joined in: the one place that names the
//! shader files (mounted as `flexsweep::kernels::parts`; [`crate::kernels`] prepends the generated
//! layout constants and joins these with newlines).
//!
//! Order, each part using only what comes before it or what the kernel file declares (WGSL itself
//! resolves module-scope names in any order; the order is for the reader, and keeps the source
//! stable):
//! 1. the precision prelude: `alias real`, `ONE_BELOW`, `finite`, the FD time functions
//!    (`prelude_f64.wgsl`, or `prelude_f32.wgsl` followed by `portable.wgsl`, the exp/sin its
//!    time functions call);
//! 2. modal kernel only: its time functions (`modal_time_f64.wgsl` / `modal_time_f32.wgsl`,
//!    which call the prelude's, and the portable exp/sin in f32);
//! 3. the shared functions: `noise.wgsl`, `envelope.wgsl`, `control.wgsl` (calls envelope's
//!    `transform`), `metrics.wgsl` (uses `finite`, `ONE_BELOW`);
//! 4. the kernel file: `step.wgsl` (FD) or `modal.wgsl`, which declares the buffers, the private
//!    tables (`pr`, `st`, `m`, ...) and the `Params` / `State` aliases the shared parts' pointer
//!    arguments name.

use crate::real::Precision;

pub const PRELUDE_F64: &str = include_str!("shared/prelude_f64.wgsl");
pub const PRELUDE_F32: &str = include_str!("shared/prelude_f32.wgsl");
pub const PORTABLE: &str = include_str!("shared/portable.wgsl");
pub const MODAL_TIME_F64: &str = include_str!("shared/modal_time_f64.wgsl");
pub const MODAL_TIME_F32: &str = include_str!("shared/modal_time_f32.wgsl");
pub const NOISE: &str = include_str!("shared/noise.wgsl");
pub const ENVELOPE: &str = include_str!("shared/envelope.wgsl");
pub const CONTROL: &str = include_str!("shared/control.wgsl");
pub const METRICS: &str = include_str!("shared/metrics.wgsl");
pub const STEP: &str = include_str!("step.wgsl");
pub const MODAL: &str = include_str!("modal.wgsl");

/// The precision prelude (step 1): f64, or f32 with the portable exp/sin.
pub fn prelude(precision: Precision) -> &'static [&'static str] {
    match precision {
        Precision::F64 => &[PRELUDE_F64],
        Precision::F32 => &[PRELUDE_F32, PORTABLE],
    }
}

/// The shared functions every kernel uses (step 3).
pub const SHARED: [&str; 4] = [NOISE, ENVELOPE, CONTROL, METRICS];

/// Every part of the FD kernel, in order.
pub fn fd_parts(precision: Precision) -> Vec<&'static str> {
    [prelude(precision), &SHARED, &[STEP]].concat()
}

/// Every part of the modal kernel, in order.
pub fn modal_parts(precision: Precision) -> Vec<&'static str> {
    let time = match precision {
        Precision::F64 => MODAL_TIME_F64,
        Precision::F32 => MODAL_TIME_F32,
    };
    [prelude(precision), &[time], &SHARED, &[MODAL]].concat()
}
