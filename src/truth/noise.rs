//! The truth tier's own sensor-noise generator, in plain f64, written apart from the kernels'
//! (`tests/truth_independent.rs` checks that the two agree).
//!
//! `n(t) = sine_amp sin(sine_freq t) + r(t)` ([`crate::params::Noise`]). The random part `r` must
//! be the *same realisation* on every tier, so its stream is a convention, defined by the kernels'
//! noise module (`kernels::shared::noise`, mirrored in `shaders/shared/noise.wgsl`) and reproduced
//! here:
//!
//! - the 32-bit mixer is the "lowbias32" finaliser (xor-shift 16, multiply `0x7feb352d`, xor-shift
//!   15, multiply `0x846ca68b`, xor-shift 16);
//! - an instance's key is `mix(mix(seed) ^ instance * 0x9e3779b9)`; the rate sensor's key is
//!   `mix(key ^ 0x52415445)` ("RATE");
//! - knot `k` has base `mix(key ^ mix(k))` and the four 24-bit integers `mix(base + i) >> 8`,
//!   `i = 0..4`; its value is their Irwin-Hall sum, centred and scaled to unit variance,
//!   `(sum - 2^25) 2^-24 sqrt(3)`, times `random_std` (exact in f64 up to the last product);
//! - knots lie `random_interval_s` apart from t = 0, and `r` interpolates them linearly.

/// The "lowbias32" integer mixer.
fn mix(x: u32) -> u32 {
    let x = (x ^ (x >> 16)).wrapping_mul(0x7feb_352d);
    let x = (x ^ (x >> 15)).wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// The noise key of instance `instance` of a sweep seeded `seed`.
pub fn instance_key(seed: u32, instance: u32) -> u32 {
    mix(mix(seed) ^ instance.wrapping_mul(0x9e37_79b9))
}

/// The rate sensor's key, an independent stream from the angle's key `key`.
pub fn rate_key(key: u32) -> u32 {
    const RATE: u32 = u32::from_be_bytes(*b"RATE");
    mix(key ^ RATE)
}

/// Knot `k` of stream `key` before scaling: the centred Irwin-Hall sum `(sum - 2^25) 2^-24`, in
/// `[-2, 2]` (an integer below 2^26 over a power of two: exact).
fn centred_knot(key: u32, k: u32) -> f64 {
    let base = mix(key ^ mix(k));
    let sum: u64 = (0..4u32)
        .map(|i| u64::from(mix(base.wrapping_add(i)) >> 8))
        .sum();
    (sum as f64 - 33_554_432.0) / 16_777_216.0
}

/// Knot `k` of stream `key` for a standard deviation `std`, rad (or rad/s).
pub fn knot(key: u32, k: u32, std: f64) -> f64 {
    centred_knot(key, k) * (std * 3f64.sqrt())
}

/// The random noise of stream `key` at time `t` >= 0, s: knots `interval` s apart with standard
/// deviation `std`, linearly interpolated; exactly 0 when `std` is 0.
pub fn random(key: u32, t: f64, interval: f64, std: f64) -> f64 {
    if std == 0.0 {
        return 0.0;
    }
    let x = t / interval;
    let k = x.floor();
    let (a, b) = (knot(key, k as u32, std), knot(key, k as u32 + 1, std));
    a + (b - a) * (x - k)
}
