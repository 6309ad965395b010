//! Floating-point operations per instance-step, counted (not estimated): the CPU mirror runs a
//! small batch in [`Counted`], a scalar that forwards every operation to `f64` or `f32` and counts
//! it. Counted as one flop each: `+ - * /`, negation and `sqrt` (the operations that occupy a
//! floating-point pipe; a division or square root costs far more cycles than one add, which is
//! why the table also names the division count). Comparisons, `abs`, `min`/`max`, `floor` and the
//! integer hash of the noise are not counted.
//!
//! The mirror performs the same operations in the same order as the WGSL kernels (that is what
//! makes f64 conformance exact), so these counts hold for every backend.

use crate::cpu::run_mirror;
use crate::real::{Precision, Real};
use crate::scheme::KernelBatch;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

static FLOPS: AtomicU64 = AtomicU64::new(0);
static DIVS: AtomicU64 = AtomicU64::new(0);

/// A scalar that counts its floating-point operations (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, PartialOrd)]
#[repr(transparent)]
pub struct Counted<R>(pub R);

// SAFETY: `Counted<R>` is `repr(transparent)` over a `Pod` scalar.
unsafe impl<R: Real> bytemuck::Zeroable for Counted<R> {}
// SAFETY: as above; every bit pattern of the inner scalar is a valid `Counted<R>`.
unsafe impl<R: Real> bytemuck::Pod for Counted<R> {}

#[inline]
fn tick() {
    FLOPS.fetch_add(1, Relaxed);
}

macro_rules! counted_op {
    ($tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt, $div:expr) => {
        impl<R: Real> $tr for Counted<R> {
            type Output = Self;
            #[inline]
            fn $f(self, o: Self) -> Self {
                tick();
                if $div {
                    DIVS.fetch_add(1, Relaxed);
                }
                Counted(self.0 $op o.0)
            }
        }
        impl<R: Real> $tra for Counted<R> {
            #[inline]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
counted_op!(Add, add, AddAssign, add_assign, +, false);
counted_op!(Sub, sub, SubAssign, sub_assign, -, false);
counted_op!(Mul, mul, MulAssign, mul_assign, *, false);

impl<R: Real> Div for Counted<R> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        tick();
        DIVS.fetch_add(1, Relaxed);
        Counted(self.0 / o.0)
    }
}

impl<R: Real> Neg for Counted<R> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        tick();
        Counted(-self.0)
    }
}

impl<R: Real> Real for Counted<R> {
    const PRECISION: Precision = R::PRECISION;
    const TIME_FUNCTIONS_AFRESH: bool = R::TIME_FUNCTIONS_AFRESH;
    const EPSILON: f64 = R::EPSILON;
    const MIN_EXP2: i32 = R::MIN_EXP2;
    #[inline]
    fn from_f64(x: f64) -> Self {
        Counted(R::from_f64(x))
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self.0.to_f64()
    }
    #[inline]
    fn sqrt(self) -> Self {
        tick();
        DIVS.fetch_add(1, Relaxed);
        Counted(self.0.sqrt())
    }
    #[inline]
    fn abs(self) -> Self {
        Counted(self.0.abs())
    }
    #[inline]
    fn is_finite(self) -> bool {
        self.0.is_finite()
    }
    #[inline]
    fn floor(self) -> Self {
        Counted(self.0.floor())
    }
    #[inline]
    fn pow2i(k: i32) -> Self {
        Counted(R::pow2i(k))
    }
}

/// Counted operations per instance-step of a batch.
#[derive(Debug, Clone, Copy)]
pub struct FlopCount {
    /// Floating-point operations per instance-step (sample), divisions and square roots included.
    pub flops_per_step: f64,
    /// Of which divisions and square roots.
    pub divs_per_step: f64,
}

/// Runs `batch` on the CPU mirror in `Counted<R>` and returns the operations per instance-step
/// (samples 0..=steps; a diverged instance's frozen samples count as steps done, so pass a batch
/// that does not diverge). The counters are process-wide: do not count two batches at once.
pub fn count_flops<R: Real>(batch: &KernelBatch) -> FlopCount {
    FLOPS.store(0, Relaxed);
    DIVS.store(0, Relaxed);
    let _ = run_mirror::<Counted<R>>(batch, &|_| {});
    let steps = batch.len() as f64 * (batch.setup.steps as f64 + 1.0);
    FlopCount {
        flops_per_step: FLOPS.load(Relaxed) as f64 / steps,
        divs_per_step: DIVS.load(Relaxed) as f64 / steps,
    }
}

/// This machine's nominal f64 peak, GFLOP/s: threads x clock x f64 lanes x 2 (FMA) x 2 FMA pipes,
/// the lanes from the CPU flags (AVX-512: 8, AVX2 + FMA: 4, otherwise 2 without FMA). The clock
/// is the first `cpu MHz` of `/proc/cpuinfo` (Linux; `None` elsewhere). Two FMA pipes per core is
/// an assumption (server cores since Skylake-SP have two 512-bit FMA pipes on most SKUs).
pub fn f64_peak_gflops(threads: usize) -> Option<(f64, String)> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let mhz: f64 = info
        .lines()
        .find(|l| l.starts_with("cpu MHz"))?
        .split(':')
        .nth(1)?
        .trim()
        .parse()
        .ok()?;
    let flags = info.lines().find(|l| l.starts_with("flags"))?.to_string();
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    let (lanes, fma, isa) = if has("avx512f") {
        (8.0, 2.0, "AVX-512")
    } else if has("avx2") && has("fma") {
        (4.0, 2.0, "AVX2+FMA")
    } else {
        (2.0, 1.0, "SSE2")
    };
    let peak = threads as f64 * mhz * 1e-3 * lanes * fma * 2.0;
    Some((
        peak,
        format!(
            "{threads} threads x {:.2} GHz x {lanes} f64 lanes ({isa}) x {} flops/cycle/lane",
            mhz * 1e-3,
            fma * 2.0
        ),
    ))
}
