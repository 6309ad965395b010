//! Deterministic sensor noise, identical on every backend (mirrored in `shaders/shared/noise.wgsl`).
//!
//! `n(t) = sine_amp sin(sine_freq t) + random(t)`, see [`crate::params::Noise`]. The random part is
//! built from a counter-based integer hash, so any knot can be computed independently, in any
//! order, on the GPU or the CPU, with exactly the same bits.

use crate::real::Real;

/// A 32-bit integer mixer (the "lowbias32" finaliser: xorshift-multiply, two rounds). Only u32
/// wrapping multiply, xor and shifts: WGSL has exactly these.
#[inline]
pub fn hash_u32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// The per-instance noise key from the sweep seed and the instance id.
#[inline]
pub fn noise_key(seed: u32, instance: u32) -> u32 {
    hash_u32(hash_u32(seed) ^ instance.wrapping_mul(0x9e37_79b9))
}

/// The constant that sets the rate sensor's noise stream apart from the angle's ("RATE" in ASCII).
pub const RATE_STREAM: u32 = 0x5241_5445;

/// The per-instance key of the rate-sensor noise (`und.rate_noise_std`) from the angle noise's
/// key [`noise_key`]: that key xor [`RATE_STREAM`], hashed. Same seed and instance, an independent
/// stream (the knots of both are [`knot_value`] of their own key).
#[inline]
pub fn rate_noise_key(key: u32) -> u32 {
    hash_u32(key ^ RATE_STREAM)
}

/// Uniform in [0, 1) with 24 bits: exact in f32 and f64.
#[inline]
pub fn uniform24<R: Real>(h: u32) -> R {
    R::from_f64((h >> 8) as f64) * R::from_f64(1.0 / 16_777_216.0)
}

/// Value at knot `k` in units of the standard deviation: Irwin-Hall sum of four uniforms, centred
/// and scaled by sqrt(3) to unit variance (bounded by +-2 sqrt(3)). The caller multiplies by
/// `random_std`; `scale = random_std * sqrt(3)` is precomputed on the host.
#[inline]
pub fn knot_value<R: Real>(key: u32, k: u32, scale: R) -> R {
    let base = hash_u32(key ^ hash_u32(k));
    let u0: R = uniform24(hash_u32(base));
    let u1: R = uniform24(hash_u32(base.wrapping_add(1)));
    let u2: R = uniform24(hash_u32(base.wrapping_add(2)));
    let u3: R = uniform24(hash_u32(base.wrapping_add(3)));
    ((u0 + u1) + (u2 + u3) - R::from_f64(2.0)) * scale
}

/// Random noise at a time between knots `k` and `k + 1`, with `frac` in [0, 1) the position between
/// them: linear interpolation.
#[inline]
pub fn random_noise<R: Real>(key: u32, k: u32, frac: R, scale: R) -> R {
    let a = knot_value(key, k, scale);
    let b = knot_value(key, k + 1, scale);
    a + (b - a) * frac
}

/// Random noise at continuous time `t` (s) with knot spacing `interval` (s), in f64: the truth
/// tier's form of the same function.
pub fn random_noise_at(key: u32, t: f64, interval: f64, std: f64) -> f64 {
    if std == 0.0 {
        return 0.0;
    }
    let x = t / interval;
    let k = x.floor();
    random_noise::<f64>(key, k as u32, x - k, std * 3f64.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knots_have_unit_variance_and_zero_mean() {
        let key = noise_key(7, 3);
        let n = 200_000u32;
        let (mut s1, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let v: f64 = knot_value(key, k, 3f64.sqrt());
            s1 += v;
            s2 += v * v;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // Standard error of the mean 1/sqrt(n) = 0.0022; of the variance ~ sqrt(2/n) = 0.0032 (a bit
        // less for the lighter-tailed Irwin-Hall law): 5 standard errors.
        assert!(mean.abs() < 0.011, "mean {mean}");
        assert!((var - 1.0).abs() < 0.016, "var {var}");
    }

    /// The rate stream is another stream: its key differs from the angle key, and over 200,000
    /// knots the two are uncorrelated (standard error of the correlation 1/sqrt(n) = 0.0022: 5 of
    /// them) while each keeps unit variance.
    #[test]
    fn the_rate_stream_is_independent_of_the_angle_stream() {
        let key = noise_key(7, 3);
        let rate = rate_noise_key(key);
        assert_ne!(rate, key);
        assert_ne!(rate_noise_key(noise_key(7, 4)), rate);
        let n = 200_000u32;
        let (mut sab, mut sbb) = (0.0, 0.0);
        for k in 0..n {
            let a: f64 = knot_value(key, k, 3f64.sqrt());
            let b: f64 = knot_value(rate, k, 3f64.sqrt());
            sab += a * b;
            sbb += b * b;
        }
        let corr = sab / n as f64;
        assert!(corr.abs() < 0.011, "correlation {corr}");
        assert!(
            (sbb / n as f64 - 1.0).abs() < 0.016,
            "var {}",
            sbb / n as f64
        );
    }

    /// The exact value of a knot (scale 1), from the integer parts of the four uniforms:
    /// (sum of four 24-bit integers - 2^25) 2^-24.
    fn exact_knot(key: u32, k: u32) -> f64 {
        let base = hash_u32(key ^ hash_u32(k));
        let m: i64 = (0..4u32)
            .map(|i| (hash_u32(base.wrapping_add(i)) >> 8) as i64)
            .sum();
        (m - (1 << 25)) as f64 / 16_777_216.0
    }

    /// The f64 knot is exact (every partial sum is a multiple of 2^-24 below 4: 26 bits), so it
    /// equals the integer formula bit for bit; the f32 knot equals, bit for bit, the WGSL formula
    /// of `shaders/shared/noise.wgsl` transcribed here in f32 (same operation order). These are
    /// the "same bits on every backend" of the module doc, in each precision.
    #[test]
    #[allow(clippy::excessive_precision)] // the WGSL literal for 2^-24, verbatim
    fn f64_knots_are_exact_and_f32_knots_follow_the_wgsl_order_bitwise() {
        let key = noise_key(1, 42);
        for k in 0..1000 {
            let b: f64 = knot_value(key, k, 1.0);
            assert_eq!(
                b.to_bits(),
                exact_knot(key, k).to_bits(),
                "f64 knot {k}: {b} vs {}",
                exact_knot(key, k)
            );
            let base = hash_u32(key ^ hash_u32(k));
            let u = |i: u32| (hash_u32(base.wrapping_add(i)) >> 8) as f32 * 5.960464477539063e-8f32;
            let wgsl: f32 = ((u(0) + u(1)) + (u(2) + u(3)) - 2.0f32) * 1.0f32;
            let a: f32 = knot_value(key, k, 1.0);
            assert_eq!(
                a.to_bits(),
                wgsl.to_bits(),
                "f32 knot {k}: {a} vs WGSL order {wgsl}"
            );
        }
        assert_ne!(noise_key(1, 0), noise_key(1, 1));
        assert_ne!(noise_key(1, 0), noise_key(2, 0));
    }

    /// f32 and f64 knots are not bitwise equal (about 2/3 of them differ in the last bit): f32
    /// rounds the sums. Bound, with a = u0 + u1, b = u2 + u3 exact multiples of 2^-24 in [0, 2):
    /// fl(a), fl(b) err by at most 2^-24 each (half the spacing 2^-23 of [1, 2)); their sum, below
    /// 4, by at most 2^-23 (half of 2^-22); subtracting 2 is exact when the sum is >= 1 (Sterbenz)
    /// and otherwise errs by at most 2^-24 with everything before exact. Total <= 4 x 2^-24 (scale
    /// 1 is exact). Measured 3 x 2^-24 over these 1000 knots.
    #[test]
    fn f32_knots_are_the_f64_knots_to_f32_rounding() {
        let key = noise_key(1, 42);
        let tol = 4.0 / 16_777_216.0;
        let mut differ = 0;
        for k in 0..1000 {
            let a: f32 = knot_value(key, k, 1.0);
            let b: f64 = knot_value(key, k, 1.0);
            assert!((a as f64 - b).abs() <= tol, "knot {k}: f32 {a} vs f64 {b}");
            differ += (a as f64 != b) as u32;
        }
        // The f32 path does round (else this test would be the bitwise one).
        assert!(differ > 0);
    }
}
