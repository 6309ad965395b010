//! Transcendental functions from +, -, *, /, floor and exponent-bit construction only, so that a
//! WGSL kernel and its CPU mirror compute them with the same IEEE operations (mirrored line for
//! line in `shaders/shared/portable.wgsl`). The f32 kernel uses them for rho(t) and the noise sine;
//! native `exp`/`sin` differ between GPU drivers and Rust's libm by an ulp or more, which chaotic
//! instances amplify.

use super::pow2::{min_exp2, pow2i};
use crate::real::Real;

const LOG2E: f64 = std::f64::consts::LOG2_E;
/// ln 2 split for Cody-Waite reduction: the high part has 24 significant bits cleared at the
/// bottom so that `k * LN2_HI` is exact for |k| < 2^8 in f32 (and far beyond in f64).
const LN2_HI: f64 = 0.693_145_751_953_125;
const LN2_LO: f64 = 1.428_606_820_309_417_3e-6;
const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// pi/2 split likewise.
const PI_2_HI: f64 = 1.570_312_5;
const PI_2_LO: f64 = 4.838_267_948_966_192e-4;

/// exp(x) for x <= 88 (0 below the smallest normal): `2^k exp(r)`, `|r| <= ln2 / 2`, with a
/// degree-9 Taylor polynomial (truncation < 0.35^10 / 10! = 7e-12 relative).
pub fn exp_portable<R: Real>(x: R) -> R {
    let kf = (x * R::from_f64(LOG2E) + R::from_f64(0.5)).floor();
    let k = kf.to_f64() as i32;
    if k < min_exp2::<R>() {
        return R::zero();
    }
    let r = (x - kf * R::from_f64(LN2_HI)) - kf * R::from_f64(LN2_LO);
    let mut p = R::from_f64(1.0 / 362_880.0);
    for c in [
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + R::from_f64(c);
    }
    p * pow2i::<R>(k)
}

/// sin(x) for any x: reduced to [-pi, pi] by whole turns, then [`sin_portable`]. Mirror:
/// `sin_reduced` in `shaders/shared/portable.wgsl`.
#[inline]
pub fn sin_reduced<R: Real>(x: R) -> R {
    let turns = (x * R::from_f64(1.0 / std::f64::consts::TAU) + R::from_f64(0.5)).floor();
    sin_portable(x - turns * R::from_f64(std::f64::consts::TAU))
}

/// sin(x) for |x| <= pi (callers reduce first, e.g. [`sin_reduced`]): quadrant reduction to
/// |r| <= pi/4, then odd/even Taylor polynomials to r^11 / r^12 (truncation < 7e-12, far below f32
/// resolution). Mirror: `sin_portable` in
/// `shaders/shared/portable.wgsl`.
pub fn sin_portable<R: Real>(x: R) -> R {
    let qf = (x * R::from_f64(FRAC_2_PI) + R::from_f64(0.5)).floor();
    let r = (x - qf * R::from_f64(PI_2_HI)) - qf * R::from_f64(PI_2_LO);
    let r2 = r * r;
    let mut s = R::from_f64(-1.0 / 39_916_800.0);
    for c in [
        1.0 / 362_880.0,
        -1.0 / 5_040.0,
        1.0 / 120.0,
        -1.0 / 6.0,
        1.0,
    ] {
        s = s * r2 + R::from_f64(c);
    }
    s = s * r;
    let mut c = R::from_f64(1.0 / 479_001_600.0);
    for k in [
        -1.0 / 3_628_800.0,
        1.0 / 40_320.0,
        -1.0 / 720.0,
        1.0 / 24.0,
        -0.5,
        1.0,
    ] {
        c = c * r2 + R::from_f64(k);
    }
    // Quadrant q mod 4 (q in -2..=2): 0 sin, 1 cos, 2 -sin, 3 -cos.
    let q = ((qf.to_f64() as i32) % 4 + 4) % 4;
    match q {
        0 => s,
        1 => c,
        2 => -s,
        _ => -c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_std_over_the_envelope_range() {
        // rho(t) needs exp(-beta t) for beta t in [0, ~1e3].
        let mut x = -100.0f64;
        while x <= 1.0 {
            let want = x.exp();
            // f64: the degree-9 truncation, (ln2/2)^10/10! = 7.7e-12 relative, bounds the error
            // (the functions serve f32, where it is far below resolution).
            assert!((exp_portable(x) - want).abs() <= 1e-11 * want, "x={x}");
            // f32: a few ulp of f32, against exp of the f32-rounded argument; results below the
            // smallest normal f32 flush to zero (rho_inf dominates rho there anyway).
            let got = exp_portable(x as f32) as f64;
            let want32 = (x as f32 as f64).exp();
            let tol = 4.0 * f32::EPSILON as f64 * want32 + f32::MIN_POSITIVE as f64;
            assert!((got - want32).abs() <= tol, "x={x}: {got} vs {want32}");
            x += 0.0137;
        }
        assert_eq!(exp_portable(-2000.0f32), 0.0);
        assert_eq!(exp_portable(0.0f64), 1.0);
    }

    #[test]
    fn sin_matches_std_on_minus_pi_to_pi() {
        let mut x = -std::f64::consts::PI;
        while x <= std::f64::consts::PI {
            // f64: truncation after r^11 leaves (pi/4)^13/13! = 6.9e-12.
            assert!((sin_portable(x) - x.sin()).abs() <= 1e-11, "x={x}");
            // f32: a few ulp.
            let got = sin_portable(x as f32) as f64;
            assert!(
                (got - (x as f32 as f64).sin()).abs() <= 3.0 * f32::EPSILON as f64,
                "x={x}"
            );
            x += 0.000913;
        }
    }
}
