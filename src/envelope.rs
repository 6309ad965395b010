//! The prescribed performance envelope `rho(t)`, the error transformation
//! `eps = atanh(e / rho)` and the barrier rule of DESIGN.md §2.
//!
//! When `|e| >= rho` the transformation is undefined. The rule everywhere in flexsweep: the ratio
//! `u = e / rho` is clamped to `+-(1 - delta)` (`Numerics::clamp_delta`, default 1e-6) before the
//! transformation, the step is counted as clamped, and the metrics record the first violation time.
//! A violation is a result, never a NaN.

use crate::params::Envelope;
use crate::real::Real;

/// `rho(t) = (rho_0 - rho_inf) exp(-beta t) + rho_inf`, rad; `t` in s.
pub fn rho(env: &Envelope, t: f64) -> f64 {
    (env.rho_0 - env.rho_inf) * (-env.beta * t).exp() + env.rho_inf
}

/// `atanh(x)` for `|x| < 1` from +, -, *, / and sqrt only, so that the f64 WGSL kernel (whose
/// `log` is unreliable, DESIGN.md §4) and this mirror compute it the same way.
///
/// Half-argument reduction `atanh(x) = 2 atanh(x / (1 + sqrt((1 - x)(1 + x))))` until `|x| < 1/8`,
/// then the odd Taylor series to `x^23` (truncation < (1/8)^25 / 25 < 1e-23, below f64 round-off).
/// `(1 - x)(1 + x)` instead of `1 - x^2` keeps the reduction accurate near `|x| = 1`.
pub fn atanh<R: Real>(x: R) -> R {
    let one = R::one();
    let mut y = x;
    let mut scale = one;
    // At most ~8 halvings for |x| <= 1 - 1e-7; 12 bounds the loop for the clamped range.
    for _ in 0..12 {
        if y.abs() < R::from_f64(0.125) {
            break;
        }
        y = y / (one + ((one - y) * (one + y)).sqrt());
        scale = scale * R::from_f64(2.0);
    }
    let y2 = y * y;
    // Horner form of y (1 + y2/3 + y2^2/5 + ... + y2^11/23).
    let mut s = R::from_f64(1.0 / 23.0);
    let mut k = 21.0;
    while k > 0.0 {
        s = s * y2 + R::from_f64(1.0 / k);
        k -= 2.0;
    }
    scale * y * s
}

/// The transformed error and the barrier factor of the proposed law, from the measured error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transformed<R> {
    /// `eps = atanh(u)`, with `u = e / rho` clamped to `+-(1 - delta)`.
    pub eps: R,
    /// `rho eps / (rho^2 - e^2)` evaluated with the clamped ratio: `eps / (rho (1 - u^2))`, 1/rad.
    pub barrier: R,
    /// Whether the clamp was active (the measured error was on or outside the envelope).
    pub clamped: bool,
}

/// Applies the barrier rule: clamp `e / rho` to `+-(1 - delta)`, then transform.
/// `rho` must be > 0 (it is: `rho >= rho_inf > 0`).
pub fn transform<R: Real>(e: R, rho: R, delta: R) -> Transformed<R> {
    let one = R::one();
    let limit = one - delta;
    let u_raw = e / rho;
    let clamped = !(u_raw.abs() < limit); // also catches a NaN ratio
    let u = if clamped {
        if u_raw < R::zero() {
            -limit
        } else {
            limit
        }
    } else {
        u_raw
    };
    let eps = atanh(u);
    let barrier = eps / (rho * ((one - u) * (one + u)));
    Transformed { eps, barrier, clamped }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atanh_matches_std_over_its_range() {
        // f64: within a few ulp of the conditioning of atanh, |x| up to 1 - 1e-12.
        let mut x = -1.0 + 1e-12;
        while x < 1.0 - 1e-12 {
            let want = f64::atanh(x);
            let got = atanh(x);
            // Relative 1e-14, plus the inherent conditioning 1/(1 - x^2) times an ulp of x.
            let tol = 1e-14 * want.abs() + 4.0 * f64::EPSILON / (1.0 - x * x);
            assert!((got - want).abs() <= tol, "x={x}: {got} vs {want}");
            x += 0.000713;
        }
        for &x in &[1.0f64 - 1e-6, -(1.0 - 1e-6), 1.0 - 1e-9, 1e-300, 0.0, 0.124, 0.126] {
            let tol = 1e-14 * x.atanh().abs() + 4.0 * f64::EPSILON / (1.0 - x * x);
            assert!((atanh(x) - x.atanh()).abs() <= tol, "x={x}");
        }
        // f32 within 1e-6 relative away from the poles.
        for i in -99..100 {
            let x = i as f32 / 100.0;
            let want = (x as f64).atanh();
            assert!(((atanh(x) as f64) - want).abs() <= 2e-6 * want.abs() + 1e-7 / (1.0 - (x * x) as f64));
        }
    }

    #[test]
    fn transform_clamps_outside_and_never_nan() {
        let t = transform(0.7_f64, 0.6, 1e-6);
        assert!(t.clamped && t.eps.is_finite() && t.barrier.is_finite());
        assert!((t.eps - (1.0f64 - 1e-6).atanh()).abs() < 1e-9);
        let t = transform(-5.0_f64, 0.6, 1e-6);
        assert!(t.clamped && t.eps < 0.0);
        let t = transform(f64::NAN, 0.6, 1e-6);
        assert!(t.clamped && t.eps.is_finite());
        let t = transform(0.3_f64, 0.6, 1e-6);
        assert!(!t.clamped);
        assert!((t.barrier - 0.6 * 0.5f64.atanh() / (0.36 - 0.09)).abs() < 1e-14);
    }
}
