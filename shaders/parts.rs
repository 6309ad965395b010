//! The WGSL parts of the kernels and the order they are joined in: the one place that names the
//! shader files (mounted as `flexsweep::kernels::parts`; [`crate::kernels`] prepends the generated
//! layout constants and joins these with newlines).
//!
//! Order, each part using only what comes before it or what the kernel file declares (WGSL itself
//! resolves module-scope names in any order; the order is for the reader, and keeps the source
//! stable):
//! 1. the precision prelude: `alias real`, `ONE_BELOW`, `finite`, the FD time functions
//!    (`prelude_f64.wgsl` or `prelude_f32.wgsl`, then the precision's `pow2_f64.wgsl` or
//!    `pow2_f32.wgsl` and `portable.wgsl`, the exp/sin the f32 time functions and the sampled step
//!    call);
//! 2. modal kernel only: its time functions (`modal_time_f64.wgsl` / `modal_time_f32.wgsl`,
//!    which call the prelude's, and the portable exp/sin in f32);
//! 3. the shared functions: `noise.wgsl`, `envelope.wgsl`, `control.wgsl` (calls envelope's
//!    `transform`), `metrics.wgsl` (uses `finite`, `ONE_BELOW`, and the `struct Sample` and
//!    `peak_slots()` generated with the slot constants, `crate::scheme::layout`);
//! 4. the kernel file: `step.wgsl` (FD) or `modal.wgsl`, which declares the buffers, the private
//!    tables (`pr`, `st`, `m`, ...) and the `Params` / `State` aliases the shared parts' pointer
//!    arguments name; the modal kernel's digital-controller step, `sampled.wgsl`, follows it.

use crate::real::Precision;

/// f64 precision prelude: `alias real = f64`, `ONE_BELOW`, time functions by recurrence.
pub const PRELUDE_F64: &str = include_str!("shared/prelude_f64.wgsl");
/// f32 precision prelude: `alias real = f32`, `ONE_BELOW`, time functions afresh each step.
pub const PRELUDE_F32: &str = include_str!("shared/prelude_f32.wgsl");
/// Portable exp/sin from +, -, *, /, floor and `pow2i` (the f32 kernels' time functions, and
/// both precisions' digital-controller step).
pub const PORTABLE: &str = include_str!("shared/portable.wgsl");

/// Modal kernel's f64 time functions (rho(t), noise sine) by recurrences.
pub const MODAL_TIME_F64: &str = include_str!("shared/modal_time_f64.wgsl");
/// Modal kernel's f32 time functions: grid recurrences resynchronised afresh, sub-steps afresh.
pub const MODAL_TIME_F32: &str = include_str!("shared/modal_time_f32.wgsl");
/// Deterministic sensor noise: hashed random knots, linearly interpolated.
pub const NOISE: &str = include_str!("shared/noise.wgsl");
/// The error transformation and the barrier rule.
pub const ENVELOPE: &str = include_str!("shared/envelope.wgsl");
/// The control laws in affine form (`torque_rest`).
pub const CONTROL: &str = include_str!("shared/control.wgsl");
/// The per-instance metric accumulator.
pub const METRICS: &str = include_str!("shared/metrics.wgsl");
/// The FD kernel file: buffers, private tables and the FD + velocity Verlet step.
pub const STEP: &str = include_str!("step.wgsl");
/// `pow2i` and `MIN_EXP2` for f32 (exponent bits), before `PORTABLE`.
pub const POW2_F32: &str = include_str!("shared/pow2_f32.wgsl");
/// `pow2i` and `MIN_EXP2` for f64 (binary powering), before `PORTABLE`.
pub const POW2_F64: &str = include_str!("shared/pow2_f64.wgsl");
/// The modal kernel file: buffers, private tables and the exact modal step.
pub const MODAL: &str = include_str!("modal.wgsl");
/// The modal kernel's digital-controller step (after `modal.wgsl`, whose tables it uses).
pub const SAMPLED: &str = include_str!("sampled.wgsl");

/// The precision prelude (step 1): f64, or f32 with the portable exp/sin.
pub fn prelude(precision: Precision) -> &'static [&'static str] {
    match precision {
        Precision::F64 => &[PRELUDE_F64, POW2_F64, PORTABLE],
        Precision::F32 => &[PRELUDE_F32, POW2_F32, PORTABLE],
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
    [prelude(precision), &[time], &SHARED, &[MODAL, SAMPLED]].concat()
}
