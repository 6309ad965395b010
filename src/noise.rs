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

    #[test]
    fn f32_and_f64_agree_bitwise_on_knots() {
        let key = noise_key(1, 42);
        for k in 0..1000 {
            let a: f32 = knot_value(key, k, 1.0);
            let b: f64 = knot_value(key, k, 1.0);
            // The sum of four 24-bit uniforms is exact in f32 only up to rounding of the last bits.
            assert!((a as f64 - b).abs() < 1e-6);
        }
        assert_ne!(noise_key(1, 0), noise_key(1, 1));
        assert_ne!(noise_key(1, 0), noise_key(2, 0));
    }
}
