//! The standard normal CDF and quantile the distributions rest on ([`normal_cdf`],
//! [`normal_quantile`]). Both are hand-written, so they are deterministic across platforms, as
//! the sweep's seeded draws require.

/// Standard normal CDF Phi(x) = P(Z <= x), computed as `erfc(-x / sqrt(2)) / 2` with W. J. Cody's
/// rational Chebyshev approximations of erf/erfc ("Rational Chebyshev approximations for the
/// error function", Math. Comp. 23 (1969) 631-637; the SPECFUN `CALERF` coefficients).
///
/// Relative error ~1e-16 near the centre; in the lower tail it grows as ~`x^2 * 2e-16` (the
/// rounding of `x / sqrt(2)`, amplified by the tail's steepness): ~1e-14 at `x = -8`, ~3e-13 at
/// `x = -37` (checked against 50-digit mpmath). Results stay normal f64 down to
/// Phi(-37.5) ~ 5e-308; beyond that (Cody's cut-off) it returns 0. The upper tail is
/// `1 - Phi(-x)` in absolute terms (~1e-16). Phi(-inf) = 0, Phi(inf) = 1, Phi(NaN) = NaN.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Standard normal quantile Phi^-1(p): P. J. Acklam's rational approximation (relative error
/// < 1.15e-9) refined by one Halley step on `normal_cdf(x) - p` (Acklam's own refinement), which
/// brings it to ~1e-15 relative or better. `p > 0.5` is computed as `-Phi^-1(1 - p)` (1 - p is
/// exact there), so the result is antisymmetric and the refinement always works on a
/// full-precision lower-tail probability.
///
/// `p = 0` gives -infinity, `p = 1` +infinity, `p` outside [0, 1] or NaN gives NaN. For
/// subnormal `p` (< 2.2e-308) the Halley step is skipped and the error is Acklam's 1.15e-9.
pub fn normal_quantile(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN; // also NaN itself
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    if p > 0.5 {
        -lower_quantile(1.0 - p)
    } else {
        lower_quantile(p)
    }
}

/// Phi^-1(p) for `p` in (0, 0.5].
fn lower_quantile(p: f64) -> f64 {
    let x = acklam(p);
    if p < f64::MIN_POSITIVE {
        return x;
    }
    // Halley step: with e = Phi(x) - p and phi(x) = exp(-x^2/2) / sqrt(2 pi),
    // u = e / phi(x), x <- x - u / (1 + x u / 2). u is formed as (e / p) * sqrt(2 pi) *
    // exp(x^2/2 + ln p) so that nothing overflows deep in the tail.
    let rel = (normal_cdf(x) - p) / p;
    let u = rel * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x + p.ln()).exp();
    x - u / (1.0 + 0.5 * x * u)
}

/// Acklam's rational approximation of Phi^-1(p) for `p` in (0, 0.5].
#[allow(clippy::excessive_precision)]
fn acklam(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.383577518672690e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    const P_LOW: f64 = 0.02425;
    if p < P_LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Complementary error function, W. J. Cody's SPECFUN `CALERF` (1969/1990): rational
/// Chebyshev approximations on |x| <= 0.46875 (erf), 0.46875 < |x| <= 4 and |x| > 4 (erfc),
/// with exp(-x^2) evaluated in two parts to keep its relative accuracy; erfc(-x) = 2 - erfc(x).
/// Returns 0 beyond x = 26.543, where erfc underflows to subnormals.
#[allow(clippy::excessive_precision)]
fn erfc(x: f64) -> f64 {
    const A: [f64; 5] = [
        3.16112374387056560e00,
        1.13864154151050156e02,
        3.77485237685302021e02,
        3.20937758913846947e03,
        1.85777706184603153e-1,
    ];
    const B: [f64; 4] = [
        2.36012909523441209e01,
        2.44024637934444173e02,
        1.28261652607737228e03,
        2.84423683343917062e03,
    ];
    const C: [f64; 9] = [
        5.64188496988670089e-1,
        8.88314979438837594e00,
        6.61191906371416295e01,
        2.98635138197400131e02,
        8.81952221241769090e02,
        1.71204761263407058e03,
        2.05107837782607147e03,
        1.23033935479799725e03,
        2.15311535474403846e-8,
    ];
    const D: [f64; 8] = [
        1.57449261107098347e01,
        1.17693950891312499e02,
        5.37181101862009858e02,
        1.62138957456669019e03,
        3.29079923573345963e03,
        4.36261909014324716e03,
        3.43936767414372164e03,
        1.23033935480374942e03,
    ];
    const P: [f64; 6] = [
        3.05326634961232344e-1,
        3.60344899949804439e-1,
        1.25781726111229246e-1,
        1.60837851487422766e-2,
        6.58749161529837803e-4,
        1.63153871373020978e-2,
    ];
    const Q: [f64; 5] = [
        2.56852019228982242e00,
        1.87295284992346047e00,
        5.27905102951428412e-1,
        6.05183413124413191e-2,
        2.33520497626869185e-3,
    ];
    const ONE_OVER_SQRT_PI: f64 = 5.6418958354775628695e-1;
    const X_SMALL: f64 = 1.11e-16;
    const X_BIG: f64 = 26.543;

    if x.is_nan() {
        return f64::NAN;
    }
    let y = x.abs();
    if y <= 0.46875 {
        let ysq = if y > X_SMALL { y * y } else { 0.0 };
        let mut num = A[4] * ysq;
        let mut den = ysq;
        for (a, b) in A[..3].iter().zip(&B[..3]) {
            num = (num + a) * ysq;
            den = (den + b) * ysq;
        }
        return 1.0 - x * (num + A[3]) / (den + B[3]);
    }
    let r = if y <= 4.0 {
        let mut num = C[8] * y;
        let mut den = y;
        for (c, d) in C[..7].iter().zip(&D[..7]) {
            num = (num + c) * y;
            den = (den + d) * y;
        }
        (num + C[7]) / (den + D[7]) * exp_neg_square(y)
    } else if y < X_BIG {
        let ysq = 1.0 / (y * y);
        let mut num = P[5] * ysq;
        let mut den = ysq;
        for (p, q) in P[..4].iter().zip(&Q[..4]) {
            num = (num + p) * ysq;
            den = (den + q) * ysq;
        }
        let r = ysq * (num + P[4]) / (den + Q[4]);
        (ONE_OVER_SQRT_PI - r) / y * exp_neg_square(y)
    } else {
        0.0
    };
    if x < 0.0 {
        2.0 - r
    } else {
        r
    }
}

/// exp(-y^2) for finite y >= 0, as exp(-s^2) exp(-(y - s)(y + s)) with s = y rounded down to a
/// multiple of 1/16 (s^2 is exact), as in Cody's CALERF.
fn exp_neg_square(y: f64) -> f64 {
    let s = (y * 16.0).trunc() / 16.0;
    let del = (y - s) * (y + s);
    (-s * s).exp() * (-del).exp()
}
