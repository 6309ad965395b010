//! The scalar type of the kernel scheme: `f64` or `f32`, chosen per run.
//!
//! The CPU mirror is generic over [`Real`] so that one Rust function mirrors the WGSL kernel in
//! both precisions. Only operations that WGSL has for both `f32` and `f64` with IEEE semantics are
//! used in the step itself (+, -, *, /, sqrt, abs, min, max, select). Transcendentals are confined
//! to [`Real::time_functions_native`], which only the f32 kernel uses (see `shaders/shared/`).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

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
    /// `f32` or `f64`: the WGSL scalar name of this precision.
    const NAME: &'static str;
    /// Bytes per scalar.
    const BYTES: usize;
    /// Whether time functions (rho(t), the noise sine) come from native `exp`/`sin` (f32) or from
    /// recurrences (f64, whose WGSL transcendentals are unreliable: DESIGN.md §4).
    const NATIVE_TIME_FUNCTIONS: bool;
    fn from_f64(x: f64) -> Self;
    fn to_f64(self) -> f64;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn is_finite(self) -> bool;
    /// exp(x); used by the f32 path only.
    fn exp(self) -> Self;
    /// sin(x); used by the f32 path only.
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn floor(self) -> Self;
    #[inline]
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    #[inline]
    fn one() -> Self {
        Self::from_f64(1.0)
    }
    #[inline]
    fn max(self, o: Self) -> Self {
        if o > self {
            o
        } else {
            self
        }
    }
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
    const NAME: &'static str = "f64";
    const BYTES: usize = 8;
    const NATIVE_TIME_FUNCTIONS: bool = false;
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
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn floor(self) -> Self {
        f64::floor(self)
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    const BYTES: usize = 4;
    const NATIVE_TIME_FUNCTIONS: bool = true;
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
    fn exp(self) -> Self {
        f32::exp(self)
    }
    #[inline]
    fn sin(self) -> Self {
        f32::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f32::cos(self)
    }
    #[inline]
    fn floor(self) -> Self {
        f32::floor(self)
    }
}
