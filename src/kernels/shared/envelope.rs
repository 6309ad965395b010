//! The prescribed performance envelope `rho(t)`, the error transformation
//! `eps = atanh(e / rho)` and the barrier rule of DESIGN.md §2; the CPU mirror of
//! `shaders/shared/envelope.wgsl` (`atanh`, `atanh_series`, `anchor_step`, `atanh_anchored`,
//! `transform`).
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
/// then [`atanh_series`]. `(1 - x)(1 + x)` instead of `1 - x^2` keeps the reduction accurate near
/// `|x| = 1`.
pub fn atanh<R: Real>(x: R) -> R {
    let one = R::one();
    let mut y = x;
    let mut scale = one;
    // At most ~8 halvings for |x| <= 1 - 1e-7; 12 bounds the loop for the clamped range.
    for _ in 0..12 {
        if y.abs() < R::from_f64(SERIES_REACH) {
            break;
        }
        y = y / (one + ((one - y) * (one + y)).sqrt());
        scale = scale * R::from_f64(2.0);
    }
    scale * atanh_series(y)
}

/// Where [`atanh_series`] is exact to round-off: `|y| < 1/8`.
pub const SERIES_REACH: f64 = 0.125;

/// `atanh(y)` for `|y| < 1/8`: the odd Taylor series to `y^23` (truncation < (1/8)^24 / 25 < 1e-23
/// relative, below f64 round-off), in Horner form. Each coefficient is `1 / k` rounded once to the
/// precision (`R::from_f64(1.0 / k)`; the WGSL writes `real(1.0 / k.0)` in abstract float).
#[inline]
pub fn atanh_series<R: Real>(y: R) -> R {
    let y2 = y * y;
    // Horner form of y (1 + y2/3 + y2^2/5 + ... + y2^11/23).
    let mut s = R::from_f64(1.0 / 23.0);
    let mut k = 21.0;
    while k > 0.0 {
        s = s * y2 + R::from_f64(1.0 / k);
        k -= 2.0;
    }
    y * s
}

/// `w = tanh(atanh(u) - atanh(a)) = (u - a) / (1 - u a)` for `|u|, |a| < 1`, so that
/// `atanh(u) = atanh(a) + atanh(w)`: the step of a warm-started atanh from an anchor `a` whose atanh
/// is known. The denominator is written `(1 - a) + a (1 - u)` (a >= 0) or `(1 + a) - a (1 + u)`
/// (a < 0): both terms then have one sign and `1 -+ a`, `1 -+ u` are exact near the poles, so `w`
/// keeps a few ulp of relative accuracy even where `u a` is within 1e-6 of 1 (the barrier's clamp),
/// where `1 - u a` would lose half the digits in f64 and all of them in f32.
#[inline]
pub fn anchor_step<R: Real>(u: R, a: R) -> R {
    let one = R::one();
    let den = if a >= R::zero() {
        (one - a) + a * (one - u)
    } else {
        (one + a) - a * (one + u)
    };
    (u - a) / den
}

/// The anchor of a warm-started atanh: a ratio `u` and its [`atanh`] (both 0 at the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtanhAnchor<R> {
    /// The ratio the anchor was evaluated at.
    pub u: R,
    /// `atanh(u)`, from a full evaluation (0 at the origin).
    pub at: R,
}

impl<R: Real> AtanhAnchor<R> {
    /// The anchor at `u = 0`, `atanh(0) = 0`: a run's start.
    pub fn origin() -> Self {
        AtanhAnchor {
            u: R::zero(),
            at: R::zero(),
        }
    }
}

/// `atanh(u)` warm-started from `anchor`: `anchor.at + atanh_series(w)` with `w` the
/// [`anchor_step`] when `|w| < 1/8` (one division and the series instead of up to 12 square roots
/// and divisions); else the full [`atanh`], and `u` becomes the anchor. The anchor moves only on a
/// full evaluation, so every value is one full atanh plus one series away: no round-off
/// accumulates along a run (an error of a few ulp of `atanh(u)`, as the full evaluation).
#[inline]
pub fn atanh_anchored<R: Real>(u: R, anchor: &mut AtanhAnchor<R>) -> R {
    let w = anchor_step(u, anchor.u);
    if w.abs() < R::from_f64(SERIES_REACH) {
        anchor.at + atanh_series(w)
    } else {
        let at = atanh(u);
        *anchor = AtanhAnchor { u, at };
        at
    }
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
    Transformed {
        eps,
        barrier,
        clamped,
    }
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
        for &x in &[
            1.0f64 - 1e-6,
            -(1.0 - 1e-6),
            1.0 - 1e-9,
            1e-300,
            0.0,
            0.124,
            0.126,
        ] {
            let tol = 1e-14 * x.atanh().abs() + 4.0 * f64::EPSILON / (1.0 - x * x);
            assert!((atanh(x) - x.atanh()).abs() <= tol, "x={x}");
        }
        // f32 within 1e-6 relative away from the poles.
        for i in -99..100 {
            let x = i as f32 / 100.0;
            let want = (x as f64).atanh();
            assert!(
                ((atanh(x) as f64) - want).abs()
                    <= 2e-6 * want.abs() + 1e-7 / (1.0 - (x * x) as f64)
            );
        }
    }

    #[test]
    fn anchored_atanh_matches_the_full_one_and_moves_only_when_far() {
        // Walks u over (-1, 1) and back in steps of every size, as a solve does between steps, and
        // to the clamp 1 - 1e-6: each anchored value within a few ulp of atanh(u) (round-off of
        // the full evaluation plus the series' own, relative to atanh(u), plus the conditioning
        // 1/(1 - u^2) times an ulp of u).
        fn walk<R: Real>(eps: f64, steps: &[f64]) -> usize {
            let mut anchor = AtanhAnchor::<R>::origin();
            let mut full = 0;
            let mut u = 0.0f64;
            for (i, &du) in steps.iter().cycle().take(20000).enumerate() {
                let sign = if (i / 997) % 2 == 0 { 1.0 } else { -1.0 };
                u = (u + sign * du).clamp(-(1.0 - 1e-6), 1.0 - 1e-6);
                let ur = R::from_f64(u);
                let before = anchor;
                let got = atanh_anchored(ur, &mut anchor).to_f64();
                if anchor != before {
                    full += 1;
                    assert_eq!(anchor.u, ur, "a full evaluation anchors at u");
                }
                let x = ur.to_f64();
                let want = x.atanh();
                let tol = 8.0 * eps * want.abs() + 4.0 * eps / (1.0 - x * x);
                assert!((got - want).abs() <= tol, "u={x}: {got} vs {want}");
            }
            full
        }
        let steps = [1e-9, 3e-4, 0.01, 0.07, 1e-6, 0.2];
        let full64 = walk::<f64>(f64::EPSILON, &steps);
        let full32 = walk::<f32>(f32::EPSILON as f64, &steps);
        // Most evaluations are warm (steps mostly below the series' reach): the anchor moves on a
        // minority of them.
        assert!(
            full64 < 20000 / 3 && full32 < 20000 / 3,
            "full evaluations {full64} / {full32}"
        );
        // Across zero and at the poles, both denominators' forms.
        for (u, a) in [
            (0.3f64, -0.2),
            (-0.999999, -0.9999),
            (0.999999, 0.99995),
            (-0.5, 0.4),
        ] {
            let w = anchor_step(u, a);
            let want = (u.atanh() - a.atanh()).tanh();
            assert!(
                (w - want).abs() <= 1e-9 * want.abs(),
                "u={u} a={a}: {w} vs {want}"
            );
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
