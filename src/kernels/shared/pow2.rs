//! CPU mirror of `shaders/shared/pow2_f64.wgsl` and `shaders/shared/pow2_f32.wgsl`: `pow2i(k)`
//! = 2^k exactly and `MIN_EXP2`, the smallest k with a normal 2^k, the portable exp's scaling
//! (`portable.rs`). The WGSL builds f32's from the exponent bits and f64's by binary powering
//! (WGSL has no 64-bit integers); every product of that powering is a power of two, so both give
//! the bits of [`Real::pow2i`].

use crate::real::Real;

/// 2^k for k in [`min_exp2`, the largest exponent], exact.
#[inline]
pub fn pow2i<R: Real>(k: i32) -> R {
    R::pow2i(k)
}

/// The smallest k with a normal 2^k in precision `R` (-126 in f32, -1022 in f64).
#[inline]
pub fn min_exp2<R: Real>() -> i32 {
    R::MIN_EXP2
}
