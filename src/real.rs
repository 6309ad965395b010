//! The scalar type of the kernel scheme: `f64` or `f32`, chosen per run.
//!
//! The CPU mirror is generic over [`Real`] so that one Rust function mirrors the WGSL kernel in
//! both precisions. Only operations that WGSL has for both `f32` and `f64` with IEEE semantics are
//! used in the step itself (+, -, *, /, sqrt, abs, min, max, select). Transcendentals are confined
//! to [`crate::kernels::shared::portable`] (f32 time functions) and `envelope::atanh`, built from those operations.

use crate::error::{Error, Result};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// Kernel precision: which [`Real`] a run uses. Code branches on this, never on a type's name or
/// byte count (`engine` re-exports it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Precision {
    /// 64-bit floats (`f64`; on the GPU needs SHADER_F64).
    F64,
    /// 32-bit floats (`f32`).
    F32,
}

impl Precision {
    /// Parses `f64` or `f32`; any other name is an [`Error::Unknown`].
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "f64" => Ok(Self::F64),
            "f32" => Ok(Self::F32),
            _ => Err(Error::Unknown {
                what: "precision",
                value: s.into(),
                expected: "f64 or f32",
            }),
        }
    }
    /// `f64` or `f32`: the name on the command line, in run contexts and in WGSL.
    pub const fn name(self) -> &'static str {
        match self {
            Self::F64 => "f64",
            Self::F32 => "f32",
        }
    }
    /// Bytes per scalar.
    pub const fn bytes(self) -> usize {
        match self {
            Self::F64 => 8,
            Self::F32 => 4,
        }
    }
}

/// A kernel scalar, `f64` or `f32`: the arithmetic the CPU mirror shares with the WGSL kernels.
pub trait Real:
    Copy
    + Debug
    + PartialOrd
    + Default
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + bytemuck::Pod
    + 'static
{
    /// The precision this type is.
    const PRECISION: Precision;
    /// `f32` or `f64`: the WGSL scalar name of this precision (for emitted WGSL text only; branch
    /// on [`Real::PRECISION`]).
    const NAME: &'static str = Self::PRECISION.name();
    /// Bytes per scalar.
    const BYTES: usize = Self::PRECISION.bytes();
    /// Whether time functions (rho(t), the noise sine) are evaluated afresh at each step with the
    /// portable `exp`/`sin` of [`crate::kernels::shared::portable`] (f32: a recurrence would drift by n ulp over
    /// 1e5 steps) or carried by recurrences (f64, where that drift is negligible and WGSL's own
    /// transcendentals are unreliable: DESIGN.md §4).
    const TIME_FUNCTIONS_AFRESH: bool;
    /// Converts from f64 (rounding to nearest for f32).
    fn from_f64(x: f64) -> Self;
    /// Converts to f64 (exact).
    fn to_f64(self) -> f64;
    /// Square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Whether the value is neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// Largest integer not above the value.
    fn floor(self) -> Self;
    /// Machine epsilon of this precision (2^-52 or 2^-23).
    const EPSILON: f64;
    /// Smallest k with 2^k a normal number of this precision.
    const MIN_EXP2: i32;
    /// 2^k for k in [MIN_EXP2, max exponent], built from the exponent bits (exact).
    fn pow2i(k: i32) -> Self;
    /// 0.
    #[inline]
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    /// 1.
    #[inline]
    fn one() -> Self {
        Self::from_f64(1.0)
    }
    /// The larger of `self` and `o` (`self` where they do not compare, as with a NaN).
    #[inline]
    fn max(self, o: Self) -> Self {
        if o > self {
            o
        } else {
            self
        }
    }
    /// The smaller of `self` and `o` (`self` where they do not compare, as with a NaN).
    #[inline]
    fn min(self, o: Self) -> Self {
        if o < self {
            o
        } else {
            self
        }
    }
}

impl Real for f64 {
    const PRECISION: Precision = Precision::F64;
    const TIME_FUNCTIONS_AFRESH: bool = false;
    const EPSILON: f64 = f64::EPSILON;
    const MIN_EXP2: i32 = -1022;
    #[inline]
    fn pow2i(k: i32) -> Self {
        f64::from_bits(((k + 1023) as u64) << 52)
    }
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline]
    fn floor(self) -> Self {
        f64::floor(self)
    }
}

impl Real for f32 {
    const PRECISION: Precision = Precision::F32;
    const TIME_FUNCTIONS_AFRESH: bool = true;
    const EPSILON: f64 = f32::EPSILON as f64;
    const MIN_EXP2: i32 = -126;
    #[inline]
    fn pow2i(k: i32) -> Self {
        f32::from_bits(((k + 127) as u32) << 23)
    }
    #[inline]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline]
    fn floor(self) -> Self {
        f32::floor(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The byte count and WGSL name each type derives from its precision are its own.
    #[test]
    fn precision_matches_the_type() {
        assert_eq!(
            (<f64 as Real>::BYTES, <f64 as Real>::NAME),
            (std::mem::size_of::<f64>(), std::any::type_name::<f64>())
        );
        assert_eq!(
            (<f32 as Real>::BYTES, <f32 as Real>::NAME),
            (std::mem::size_of::<f32>(), std::any::type_name::<f32>())
        );
        for p in [Precision::F64, Precision::F32] {
            assert_eq!(Precision::parse(p.name()).unwrap(), p);
        }
    }
}
