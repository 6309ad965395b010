//! Seeded, deterministic draws for sweep definitions: one-dimensional distributions of swept
//! parameters ([`Distribution`]), Monte Carlo and Latin-hypercube blocks of draws ([`draw`]),
//! evenly and geometrically spaced grids ([`linspace`], [`logspace`]), and the standard normal
//! CDF and quantile they rest on ([`normal_cdf`], [`normal_quantile`]).
//!
//! Every random number comes from [`SplitMix64`]; nothing here
//! depends on the platform, the thread count or any global state, so a sweep definition plus a
//! seed names exactly one set of instances.
//!
//! All values are in the swept parameter's own units: a `Distribution::Normal { mean, std }`
//! of a stiffness holds its mean and standard deviation in the stiffness's units, and the draws
//! come back in them.

use crate::sampling::SplitMix64;

/// Smallest probability the untruncated normal may give the interval `[min, max]` of a
/// [`Distribution::TruncatedNormal`] for [`Distribution::validate`] to accept it.
///
/// Below this the bounds sit so far out in a tail (or so close together) that the truncation,
/// not the normal, decides every draw — almost always a mistake in the sweep definition — and
/// the inverse-CDF sampler would resolve the interval in fewer than ~1e4 distinct steps.
pub const MIN_TRUNCATED_MASS: f64 = 1e-12;

/// A one-dimensional distribution of a swept parameter. Every field is in the parameter's own
/// units. Check a value with [`Distribution::validate`] before drawing from it.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform on `[min, max]` (`min < max`, both finite).
    Uniform {
        /// Lower end of the range.
        min: f64,
        /// Upper end of the range.
        max: f64,
    },
    /// Normal (Gaussian) with mean `mean` and standard deviation `std > 0`; unbounded.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (not the variance).
        std: f64,
    },
    /// Log-uniform on `[min, max]` (`0 < min < max`): `ln(x)` is uniform on
    /// `[ln(min), ln(max)]`, so every decade gets the same share of draws.
    LogUniform {
        /// Lower end of the range (`> 0`).
        min: f64,
        /// Upper end of the range.
        max: f64,
    },
    /// A normal with mean `mean` and standard deviation `std`, conditioned on `[min, max]`
    /// (`min < max`, all finite). `mean` and `std` are those of the untruncated normal, not of the
    /// result; the interval must carry at least [`MIN_TRUNCATED_MASS`] of its probability.
    TruncatedNormal {
        /// Mean of the untruncated normal.
        mean: f64,
        /// Standard deviation of the untruncated normal.
        std: f64,
        /// Lower bound of the draws.
        min: f64,
        /// Upper bound of the draws.
        max: f64,
    },
}

impl Distribution {
    /// Checks the parameters: all finite; `min < max` with `max - min` finite (uniform,
    /// log-uniform, truncated normal); `std > 0` (normal, truncated normal); `min > 0`
    /// (log-uniform); and for the truncated normal that `[min, max]` carries at least
    /// [`MIN_TRUNCATED_MASS`] of the untruncated normal's probability.
    ///
    /// `Err` holds a message that names the distribution, says what is expected and shows the
    /// offending values.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Distribution::Uniform { min, max } => check_range("uniform", min, max),
            Distribution::Normal { mean, std } => {
                check_finite("normal", &[("mean", mean), ("std", std)])?;
                check_std("normal", std)
            }
            Distribution::LogUniform { min, max } => {
                check_range("log-uniform", min, max)?;
                if min > 0.0 {
                    Ok(())
                } else {
                    Err(format!(
                        "log-uniform: expected min > 0 (the range is uniform in ln(x)), got min = {min}"
                    ))
                }
            }
            Distribution::TruncatedNormal {
                mean,
                std,
                min,
                max,
            } => {
                check_finite("truncated normal", &[("mean", mean), ("std", std)])?;
                check_std("truncated normal", std)?;
                check_range("truncated normal", min, max)?;
                let t = Truncation::new(mean, std, min, max);
                let mass = t.p_hi - t.p_lo;
                if mass.is_nan() || mass < MIN_TRUNCATED_MASS {
                    return Err(format!(
                        "truncated normal: [min, max] = [{min}, {max}] carries probability {mass:e} \
                         under the untruncated normal (mean = {mean}, std = {std}); expected at \
                         least {MIN_TRUNCATED_MASS:e} (move the bounds toward the mean or apart)"
                    ));
                }
                Ok(())
            }
        }
    }

    /// The value at probability `u` (the inverse CDF), in the parameter's units.
    ///
    /// Meant for `u` in (0, 1), where the value is finite. `u <= 0` and `u >= 1` give the ends of
    /// the support (`min`/`max`, or ±infinity for [`Distribution::Normal`]); NaN gives NaN.
    /// Monotone non-decreasing in `u` (up to the last-bit rounding of `exp` and of
    /// [`normal_quantile`]); bounded results always lie in `[min, max]`.
    /// The parameters are assumed to have passed [`Distribution::validate`]; otherwise the
    /// result is meaningless (it may be NaN) but this never panics.
    pub fn quantile(&self, u: f64) -> f64 {
        if u.is_nan() {
            return f64::NAN;
        }
        match *self {
            Distribution::Uniform { min, max } => {
                if u <= 0.0 {
                    min
                } else if u >= 1.0 {
                    max
                } else {
                    clamp(min + (max - min) * u, min, max)
                }
            }
            Distribution::Normal { mean, std } => mean + std * normal_quantile(u),
            Distribution::LogUniform { min, max } => {
                if u <= 0.0 {
                    min
                } else if u >= 1.0 {
                    max
                } else {
                    let (lo, hi) = (min.ln(), max.ln());
                    clamp((lo + (hi - lo) * u).exp(), min, max)
                }
            }
            Distribution::TruncatedNormal {
                mean,
                std,
                min,
                max,
            } => {
                if u <= 0.0 {
                    min
                } else if u >= 1.0 {
                    max
                } else {
                    Truncation::new(mean, std, min, max).quantile(u)
                }
            }
        }
    }
}

fn check_finite(name: &str, values: &[(&str, f64)]) -> Result<(), String> {
    for &(field, v) in values {
        if !v.is_finite() {
            return Err(format!(
                "{name}: expected a finite {field}, got {field} = {v}"
            ));
        }
    }
    Ok(())
}

fn check_std(name: &str, std: f64) -> Result<(), String> {
    if std > 0.0 {
        Ok(())
    } else {
        Err(format!("{name}: expected std > 0, got std = {std}"))
    }
}

fn check_range(name: &str, min: f64, max: f64) -> Result<(), String> {
    check_finite(name, &[("min", min), ("max", max)])?;
    if min >= max {
        return Err(format!(
            "{name}: expected min < max, got min = {min}, max = {max}"
        ));
    }
    if !(max - min).is_finite() {
        return Err(format!(
            "{name}: expected a finite width max - min, got min = {min}, max = {max}"
        ));
    }
    Ok(())
}

/// `x` limited to `[lo, hi]` without `f64::clamp`'s panics (NaN passes through).
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// A truncated normal in standardized working coordinates. When the interval lies mostly above
/// the mean it is mirrored (`reflect`) so that both CDF values are lower-tail probabilities,
/// which `normal_cdf` gives to full relative precision (an upper tail would be `1 - tiny`).
struct Truncation {
    mean: f64,
    std: f64,
    min: f64,
    max: f64,
    reflect: bool,
    /// Phi of the lower end of the working interval.
    p_lo: f64,
    /// Phi of the upper end of the working interval.
    p_hi: f64,
}

impl Truncation {
    fn new(mean: f64, std: f64, min: f64, max: f64) -> Self {
        let a = (min - mean) / std;
        let b = (max - mean) / std;
        let reflect = a + b > 0.0;
        let (lo, hi) = if reflect { (-b, -a) } else { (a, b) };
        Truncation {
            mean,
            std,
            min,
            max,
            reflect,
            p_lo: normal_cdf(lo),
            p_hi: normal_cdf(hi),
        }
    }

    /// Inverse CDF for `u` in (0, 1): Phi^-1(Phi(a) + u (Phi(b) - Phi(a))), or its mirror
    /// -Phi^-1(Phi(-a) - u (Phi(-a) - Phi(-b))), which is the same value computed from
    /// lower-tail probabilities. Both are non-decreasing in `u`.
    fn quantile(&self, u: f64) -> f64 {
        let mass = self.p_hi - self.p_lo;
        let x = if self.reflect {
            let p = clamp(self.p_hi - u * mass, self.p_lo, self.p_hi);
            self.mean - self.std * normal_quantile(p)
        } else {
            let p = clamp(self.p_lo + u * mass, self.p_lo, self.p_hi);
            self.mean + self.std * normal_quantile(p)
        };
        clamp(x, self.min, self.max)
    }
}

/// How the samples of a random block are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Independent draws: every sample of every dimension is its own uniform.
    MonteCarlo,
    /// Latin hypercube: with `n` samples, each dimension's `n` values fall one in each of its
    /// `n` equal-probability strata, the strata paired across dimensions at random.
    LatinHypercube,
}

/// `samples` draws of each of the distributions `dists` (dimension `d` = index in `dists`),
/// seeded by `seed`. Returns `samples` rows, each with one value per distribution, in `dists`
/// order and in each distribution's own units; value `[k][d] = dists[d].quantile(u[k][d])`.
///
/// **Stream order (dimension-major).** Dimension `d` has its own generator
/// `g_d = SplitMix64::new(s_d)`, with `s_d = SplitMix64::new(h ^ d).next_u64()` and
/// `h = SplitMix64::new(seed).next_u64()`. So a dimension's draws depend only on
/// `(seed, d, samples, method)`: adding, removing or changing *other* dimensions (after it) never
/// changes them. Each uniform takes one `next_u64()` as `((g_d.next_u64() >> 12) + 0.5) / 2^52`,
/// strictly inside (0, 1) (from 2^-53 to 1 - 2^-53), so every quantile is finite.
///
/// - [`Method::MonteCarlo`]: `u[k][d]` is the `k`-th uniform of `g_d`, `k = 0..samples`. Hence
///   the first `m` rows of a block of `n > m` samples equal the block of `m` samples.
/// - [`Method::LatinHypercube`]: `g_d` first shuffles `perm_d = [0, 1, .., n-1]` by Fisher-Yates
///   (for `i = n-1` down to `1`, swap `i` with `j` uniform in `0..=i`, drawn by Lemire's
///   unbiased multiply-and-reject, one `next_u64()` per try); then, for `k = 0..n`, it draws a
///   uniform `v_k` and `u[k][d] = (perm_d[k] + v_k) / n`, kept inside the stratum
///   `[perm_d[k] / n, (perm_d[k] + 1) / n)` against rounding. Sample `k` of dimension `d` thus lies
///   in stratum `perm_d[k]`, each stratum holding exactly one sample.
///
/// The result depends only on `(dists, samples, method, seed)` — it is computed on the calling
/// thread, so never on a thread count. `samples = 0` gives no rows; an empty `dists` gives
/// `samples` empty rows. The distributions should have passed [`Distribution::validate`]; an
/// invalid one gives meaningless values (possibly NaN) but no panic.
pub fn draw(dists: &[Distribution], samples: usize, method: Method, seed: u64) -> Vec<Vec<f64>> {
    let mut rows: Vec<Vec<f64>> = (0..samples)
        .map(|_| Vec::with_capacity(dists.len()))
        .collect();
    for (d, dist) in dists.iter().enumerate() {
        let mut g = dimension_generator(seed, d);
        match method {
            Method::MonteCarlo => {
                for row in rows.iter_mut() {
                    row.push(dist.quantile(open_unit(&mut g)));
                }
            }
            Method::LatinHypercube => {
                let perm = permutation(samples, &mut g);
                for (row, &stratum) in rows.iter_mut().zip(&perm) {
                    let v = open_unit(&mut g);
                    row.push(dist.quantile(stratum_point(stratum, v, samples)));
                }
            }
        }
    }
    rows
}

/// The generator of dimension `d` (see [`draw`]): `SplitMix64::new(s_d)` with
/// `s_d = SplitMix64::new(SplitMix64::new(seed).next_u64() ^ d).next_u64()`.
fn dimension_generator(seed: u64, d: usize) -> SplitMix64 {
    let h = SplitMix64::new(seed).next_u64();
    SplitMix64::new(SplitMix64::new(h ^ d as u64).next_u64())
}

/// A uniform strictly inside (0, 1): the midpoint `(k + 0.5) / 2^52` of one of 2^52 equal cells,
/// `k` the top 52 bits of one draw. (52, not 53, bits: `k + 0.5` must be exact in an f64.)
fn open_unit(g: &mut SplitMix64) -> f64 {
    ((g.next_u64() >> 12) as f64 + 0.5) * (1.0 / (1u64 << 52) as f64)
}

/// Uniform integer in `0..bound` (`bound >= 1`), without bias: Lemire's multiply-and-reject
/// (D. Lemire, "Fast random integer generation in an interval", ACM TOMACS 29, 2019).
fn below(g: &mut SplitMix64, bound: u64) -> u64 {
    let mut m = g.next_u64() as u128 * bound as u128;
    if (m as u64) < bound {
        let threshold = bound.wrapping_neg() % bound;
        while (m as u64) < threshold {
            m = g.next_u64() as u128 * bound as u128;
        }
    }
    (m >> 64) as u64
}

/// A uniformly random permutation of `0..n` by Fisher-Yates, `i` from `n - 1` down to 1.
fn permutation(n: usize, g: &mut SplitMix64) -> Vec<usize> {
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = below(g, i as u64 + 1) as usize;
        perm.swap(i, j);
    }
    perm
}

/// The point at relative position `v` in (0, 1) inside stratum `j` of `n`, i.e.
/// `(j + v) / n`, kept in `[j / n, (j + 1) / n)` (so also in (0, 1)) whatever the rounding.
fn stratum_point(j: usize, v: f64, n: usize) -> f64 {
    let nf = n as f64;
    let lo = j as f64 / nf;
    let hi = (j + 1) as f64 / nf; // > 0, so the next float below is one bit pattern down
    let below_hi = f64::from_bits(hi.to_bits() - 1);
    let u = clamp((j as f64 + v) / nf, lo, below_hi);
    if u > 0.0 {
        u
    } else {
        // j = 0 and v / n underflowed (absurdly large n): the smallest positive value.
        f64::from_bits(1)
    }
}

/// `count` evenly spaced values from `start` to `stop` inclusive, in their own units:
/// `start + (stop - start) * i / (count - 1)`, with the first exactly `start` and the last
/// exactly `stop`. `count = 1` gives `[start]`, `count = 0` an empty vector. Monotone
/// (non-decreasing for `start <= stop`, non-increasing otherwise); interior values are kept
/// between `start` and `stop`. Needs `stop - start` finite.
pub fn linspace(start: f64, stop: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![start],
        _ => {
            let (lo, hi) = if start <= stop {
                (start, stop)
            } else {
                (stop, start)
            };
            let width = stop - start;
            let last = (count - 1) as f64;
            let mut v: Vec<f64> = (0..count)
                .map(|i| clamp(start + width * i as f64 / last, lo, hi))
                .collect();
            v[0] = start;
            v[count - 1] = stop;
            v
        }
    }
}

/// `count` geometrically spaced values from `start` to `stop` inclusive (`start, stop > 0`,
/// both in the parameter's own units): the values themselves, not their exponents, each
/// `exp(ln(start) + (ln(stop) - ln(start)) * i / (count - 1))`, so consecutive values have a
/// constant ratio. The first is exactly `start`, the last exactly `stop`; `count = 1` gives
/// `[start]`, `count = 0` an empty vector. Monotone as [`linspace`]. With a non-positive end
/// the interior values are NaN.
pub fn logspace(start: f64, stop: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![start],
        _ => {
            let (lo, hi) = if start <= stop {
                (start, stop)
            } else {
                (stop, start)
            };
            let mut v: Vec<f64> = linspace(start.ln(), stop.ln(), count)
                .into_iter()
                .map(|e| clamp(e.exp(), lo, hi))
                .collect();
            v[0] = start;
            v[count - 1] = stop;
            v
        }
    }
}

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

#[cfg(test)]
#[allow(clippy::excessive_precision)] // reference values are quoted to 17 digits
mod tests {
    use super::*;

    const N: usize = 100_000;

    /// Mean, variance (divisor n - 1) and fourth central moment of `xs`.
    fn moments(xs: &[f64]) -> (f64, f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let m2 = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
        let m4 = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n;
        (mean, m2 / (n - 1.0), m4)
    }

    /// Asserts that the sample mean and variance of `xs` agree with `mean` and `var` within
    /// 5 standard errors. SE(mean) = sqrt(var / n) from the theoretical variance; SE(variance)
    /// = sqrt((m4 - s^4) / n), the large-sample standard error of the sample variance, with the
    /// fourth central moment m4 and s^2 taken from the sample. A correct sampler fails one of
    /// these with probability ~1e-6 (and the seeds are fixed, so the outcome is reproducible).
    fn assert_moments(label: &str, xs: &[f64], mean: f64, var: f64) {
        let n = xs.len() as f64;
        let (m, s2, m4) = moments(xs);
        let se_mean = (var / n).sqrt();
        assert!(
            (m - mean).abs() < 5.0 * se_mean,
            "{label}: sample mean {m} vs theory {mean} (5 SE = {})",
            5.0 * se_mean
        );
        let se_var = ((m4 - s2 * s2) / n).sqrt();
        assert!(
            (s2 - var).abs() < 5.0 * se_var,
            "{label}: sample variance {s2} vs theory {var} (5 SE = {})",
            5.0 * se_var
        );
    }

    /// Kolmogorov-Smirnov statistic sqrt(n) D of `xs` against `cdf`; under a correct sampler it
    /// exceeds 1.95 with probability 0.001 (the asymptotic Kolmogorov critical value).
    fn ks_statistic(xs: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
        let mut v = xs.to_vec();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let n = v.len() as f64;
        let mut d: f64 = 0.0;
        for (i, &x) in v.iter().enumerate() {
            let f = cdf(x);
            d = d.max((i as f64 + 1.0) / n - f).max(f - i as f64 / n);
        }
        d * n.sqrt()
    }

    fn column(rows: &[Vec<f64>], d: usize) -> Vec<f64> {
        rows.iter().map(|r| r[d]).collect()
    }

    fn pdf(z: f64) -> f64 {
        (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
    }

    /// Mean and variance of N(mu, sigma^2) truncated to [lo, hi] (standard formulas).
    fn truncated_moments(mu: f64, sigma: f64, lo: f64, hi: f64) -> (f64, f64) {
        let (a, b) = ((lo - mu) / sigma, (hi - mu) / sigma);
        let z = normal_cdf(b) - normal_cdf(a);
        let mean = mu + sigma * (pdf(a) - pdf(b)) / z;
        let r = (pdf(a) - pdf(b)) / z;
        let var = sigma * sigma * (1.0 + (a * pdf(a) - b * pdf(b)) / z - r * r);
        (mean, var)
    }

    fn cdf_of(dist: &Distribution) -> impl Fn(f64) -> f64 + '_ {
        move |x| match *dist {
            Distribution::Uniform { min, max } => (x - min) / (max - min),
            Distribution::Normal { mean, std } => normal_cdf((x - mean) / std),
            Distribution::LogUniform { min, max } => (x / min).ln() / (max / min).ln(),
            Distribution::TruncatedNormal {
                mean,
                std,
                min,
                max,
            } => {
                let pa = normal_cdf((min - mean) / std);
                let pb = normal_cdf((max - mean) / std);
                (normal_cdf((x - mean) / std) - pa) / (pb - pa)
            }
        }
    }

    #[test]
    fn normal_cdf_known_values() {
        // Reference values to 16-17 digits (mpmath at 40 digits). Tolerances: a few ulps of the
        // value, absolute near the centre and relative in the lower tail (where Phi is tiny and
        // computed to full relative precision).
        let abs_cases = [
            (0.0, 0.5),
            (1.0, 0.8413447460685429),
            (5.0, 0.9999997133484281),
            (2.5, 0.9937903346742239),
            (-0.3, 0.38208857781104737),
        ];
        for (x, want) in abs_cases {
            let got = normal_cdf(x);
            assert!((got - want).abs() <= 4e-16, "Phi({x}) = {got}, want {want}");
        }
        assert_eq!(normal_cdf(0.0), 0.5);
        let rel_cases = [
            (-3.0, 0.0013498980316300945),
            (-10.0, 7.619853024160526e-24),
            (-20.0, 2.7536241186062337e-89),
            (-37.0, 5.725571222524577e-300),
        ];
        for (x, want) in rel_cases {
            let got = normal_cdf(x);
            // The argument x / sqrt(2) carries up to ~2.2e-16 relative rounding (constant and
            // product), which erfc's steep tail amplifies by ~x^2; allow 1.5 times that plus a
            // few ulps (measured against mpmath: 2.8e-13 at x = -36).
            let tol = 1e-15 + x * x * 3.3e-16;
            assert!(
                ((got - want) / want).abs() <= tol,
                "Phi({x}) = {got}, want {want}"
            );
        }
        assert_eq!(normal_cdf(f64::NEG_INFINITY), 0.0);
        assert_eq!(normal_cdf(f64::INFINITY), 1.0);
        assert!(normal_cdf(f64::NAN).is_nan());
        // Symmetry and monotonicity on a grid.
        let mut prev = 0.0;
        for i in -4000..=4000 {
            let x = i as f64 * 0.002;
            let (lo, hi) = (normal_cdf(-x), normal_cdf(x));
            assert!(
                (lo + hi - 1.0).abs() <= 3e-16,
                "Phi({x}) + Phi(-{x}) = {}",
                lo + hi
            );
            assert!(hi >= prev, "Phi not monotone at {x}");
            prev = hi;
        }
    }

    #[test]
    fn normal_quantile_values_and_round_trip() {
        let q = normal_quantile(0.975);
        assert!(
            (q - 1.959963984540054).abs() <= 1e-14,
            "Phi^-1(0.975) = {q}"
        );
        let q = normal_quantile(0.025);
        assert!(
            (q + 1.959963984540054).abs() <= 1e-14,
            "Phi^-1(0.025) = {q}"
        );
        assert_eq!(normal_quantile(0.5), 0.0);
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(normal_quantile(1.0), f64::INFINITY);
        assert!(normal_quantile(-0.1).is_nan());
        assert!(normal_quantile(1.1).is_nan());
        assert!(normal_quantile(f64::NAN).is_nan());

        // x -> Phi(x) -> Phi^-1 over [-8, 8]. The round trip can only be as good as p = Phi(x)
        // is represented: near p = 1 an f64 has spacing 1.1e-16, which moves x by
        // ulp(p) / phi(x) (0.02 at x = 8). So the tolerance is 1e-9 or that conditioning
        // limit (2 ulp / phi), whichever is larger; it is 1e-9 for all x <= 5.3, and the lower
        // tail is checked to 1e-9 all the way below.
        for i in -1600..=1600 {
            let x = i as f64 * 0.005;
            let p = normal_cdf(x);
            let ulp = f64::from_bits(p.to_bits() + 1) - p;
            let tol = 1e-9_f64.max(2.0 * ulp / pdf(x));
            let back = normal_quantile(p);
            assert!(
                (back - x).abs() <= tol,
                "Phi^-1(Phi({x})) = {back} (tol {tol})"
            );
            if x <= 0.0 {
                assert!(
                    (back - x).abs() <= 1e-9,
                    "lower tail: Phi^-1(Phi({x})) = {back}"
                );
            }
        }
        // p -> Phi^-1 -> Phi in relative terms, deep into the tail: Phi relative error there
        // is ~x^2 * 1.1e-16 (< 2e-13 for |x| < 38), which bounds the round trip.
        for k in 1..=300 {
            let p = 10f64.powi(-k);
            let x = normal_quantile(p);
            let back = normal_cdf(x);
            // 1e-12: rounding x to an f64 alone moves Phi by |x| ulp(x) / 2 relative
            // (1.3e-13 at x = -37), plus Phi's own ~x^2 * 1.1e-16.
            assert!(
                ((back - p) / p).abs() < 1e-12,
                "Phi(Phi^-1(1e-{k})) = {back}"
            );
            // Antisymmetry: q in [0.5, 1) and 1 - q exact.
            let q = 1.0 - p;
            assert_eq!(normal_quantile(q), -normal_quantile(1.0 - q));
        }
        // Monotone, including across Acklam's region boundary at 0.02425 (fine steps there).
        let mut grid: Vec<f64> = (1..100_000).map(|i| i as f64 / 100_000.0).collect();
        grid.extend((-1000..1000).map(|i| 0.02425 + i as f64 * 1e-12));
        grid.extend((-1000..1000).map(|i| 0.97575 + i as f64 * 1e-12));
        grid.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for w in grid.windows(2) {
            assert!(
                normal_quantile(w[0]) <= normal_quantile(w[1]),
                "not monotone at {}",
                w[0]
            );
        }
    }

    #[test]
    fn distribution_moments_monte_carlo() {
        let dists = [
            Distribution::Uniform {
                min: -2.0,
                max: 3.0,
            },
            Distribution::Normal {
                mean: 1.5,
                std: 0.3,
            },
            Distribution::LogUniform {
                min: 0.01,
                max: 100.0,
            },
            Distribution::TruncatedNormal {
                mean: 1.0,
                std: 2.0,
                min: 0.0,
                max: 3.0,
            },
            // Entirely in the upper tail: exercises the mirrored (reflect) branch.
            Distribution::TruncatedNormal {
                mean: 0.0,
                std: 1.0,
                min: 2.0,
                max: 4.0,
            },
        ];
        for dist in &dists {
            dist.validate().unwrap();
        }
        let rows = draw(&dists, N, Method::MonteCarlo, 20240611);
        assert_eq!(rows.len(), N);
        assert!(rows.iter().all(|r| r.len() == dists.len()));

        let u = column(&rows, 0);
        assert!(u.iter().all(|&x| (-2.0..=3.0).contains(&x)));
        assert_moments("uniform", &u, 0.5, 25.0 / 12.0);

        let g = column(&rows, 1);
        assert_moments("normal", &g, 1.5, 0.09);

        let l = column(&rows, 2);
        assert!(l.iter().all(|&x| (0.01..=100.0).contains(&x)));
        let span = (100.0f64 / 0.01).ln();
        let ln: Vec<f64> = l.iter().map(|x| x.ln()).collect();
        // ln(x) uniform on [ln 0.01, ln 100]: mean 0, variance span^2 / 12.
        assert_moments("log-uniform ln(x)", &ln, 0.0, span * span / 12.0);
        let ks = ks_statistic(&ln, |y| (y - 0.01f64.ln()) / span);
        assert!(
            ks < 1.95,
            "log-uniform: ln(x) not uniform, sqrt(n) D = {ks}"
        );
        // And x itself: E[x] = (max - min) / ln(max/min), E[x^2] = (max^2 - min^2) / (2 ln(max/min)).
        let ex = (100.0 - 0.01) / span;
        let ex2 = (100.0f64.powi(2) - 0.01f64.powi(2)) / (2.0 * span);
        assert_moments("log-uniform x", &l, ex, ex2 - ex * ex);

        for (d, (mu, sigma, lo, hi)) in [(3, (1.0, 2.0, 0.0, 3.0)), (4, (0.0, 1.0, 2.0, 4.0))] {
            let t = column(&rows, d);
            assert!(
                t.iter().all(|&x| (lo..=hi).contains(&x)),
                "truncated normal out of bounds"
            );
            let (mean, var) = truncated_moments(mu, sigma, lo, hi);
            assert_moments(&format!("truncated normal {d}"), &t, mean, var);
        }

        // Whole-distribution check of every quantile: KS against each CDF.
        for (d, dist) in dists.iter().enumerate() {
            let ks = ks_statistic(&column(&rows, d), cdf_of(dist));
            assert!(ks < 1.95, "{dist:?}: sqrt(n) D = {ks}");
        }
    }

    #[test]
    fn truncated_normal_mirror_and_theory() {
        // The mirrored branch ([2, 4]) and the direct one ([-4, -2]) describe mirror images:
        // Q_[2,4](u) = -Q_[-4,-2](1 - u), to rounding (1e-12: both are ~1e-15 accurate, and
        // 1 - u itself rounds).
        let up = Distribution::TruncatedNormal {
            mean: 0.0,
            std: 1.0,
            min: 2.0,
            max: 4.0,
        };
        let down = Distribution::TruncatedNormal {
            mean: 0.0,
            std: 1.0,
            min: -4.0,
            max: -2.0,
        };
        for i in 1..1000 {
            let u = i as f64 / 1000.0;
            let (a, b) = (up.quantile(u), -down.quantile(1.0 - u));
            assert!((a - b).abs() < 1e-12, "u = {u}: {a} vs {b}");
        }
        // Ends and limits.
        assert_eq!(up.quantile(0.0), 2.0);
        assert_eq!(up.quantile(1.0), 4.0);
        // Median of N(0,1) truncated to [-1, 1] is 0; of [0, inf-like] is Phi^-1(0.75).
        let sym = Distribution::TruncatedNormal {
            mean: 0.0,
            std: 1.0,
            min: -1.0,
            max: 1.0,
        };
        assert!(sym.quantile(0.5).abs() < 1e-15);
        let half = Distribution::TruncatedNormal {
            mean: 0.0,
            std: 1.0,
            min: 0.0,
            max: 40.0,
        };
        assert!((half.quantile(0.5) - normal_quantile(0.75)).abs() < 1e-14);
        // Far tail, still valid (mass 2.9e-7): draws stay in bounds and have the right mean.
        let tail = Distribution::TruncatedNormal {
            mean: 10.0,
            std: 2.0,
            min: 20.0,
            max: 30.0,
        };
        tail.validate().unwrap();
        let rows = draw(std::slice::from_ref(&tail), N, Method::MonteCarlo, 7);
        let xs = column(&rows, 0);
        assert!(xs.iter().all(|&x| (20.0..=30.0).contains(&x)));
        let (mean, var) = truncated_moments(10.0, 2.0, 20.0, 30.0);
        assert_moments("far-tail truncated normal", &xs, mean, var);
    }

    #[test]
    fn quantiles_monotone_and_finite() {
        let dists = [
            Distribution::Uniform {
                min: -1e3,
                max: 1e-3,
            },
            Distribution::Normal {
                mean: -4.0,
                std: 1e-2,
            },
            Distribution::LogUniform {
                min: 1e-6,
                max: 1e6,
            },
            Distribution::TruncatedNormal {
                mean: 0.0,
                std: 1.0,
                min: -0.5,
                max: 6.0,
            },
            Distribution::TruncatedNormal {
                mean: 5.0,
                std: 1.0,
                min: 5.5,
                max: 5.5001,
            },
        ];
        let extremes = [2f64.powi(-53), 1.0 - 2f64.powi(-53)];
        for dist in &dists {
            dist.validate().unwrap();
            let mut grid = vec![extremes[0]];
            grid.extend((1..20_000).map(|i| i as f64 / 20_000.0));
            grid.push(extremes[1]);
            let values: Vec<f64> = grid.iter().map(|&u| dist.quantile(u)).collect();
            assert!(
                values.iter().all(|v| v.is_finite()),
                "{dist:?}: non-finite quantile"
            );
            for w in values.windows(2) {
                assert!(
                    w[0] <= w[1],
                    "{dist:?}: quantile not monotone ({} > {})",
                    w[0],
                    w[1]
                );
            }
        }
    }

    /// Stratum index floor(u * n) of each sample of a column of Uniform{0, 1} draws, whose
    /// values are exactly the u's.
    fn strata(col: &[f64]) -> Vec<usize> {
        let n = col.len();
        col.iter()
            .map(|&x| (x * n as f64).floor() as usize)
            .collect()
    }

    fn is_permutation(idx: &[usize]) -> bool {
        let mut seen = vec![false; idx.len()];
        for &i in idx {
            if i >= idx.len() || seen[i] {
                return false;
            }
            seen[i] = true;
        }
        true
    }

    #[test]
    fn latin_hypercube_one_sample_per_stratum() {
        let unit = Distribution::Uniform { min: 0.0, max: 1.0 };
        let normal = Distribution::Normal {
            mean: 3.0,
            std: 0.5,
        };
        for &n in &[1usize, 2, 7, 1000, 4096] {
            let dists = [unit.clone(), unit.clone(), normal.clone(), unit.clone()];
            let rows = draw(&dists, n, Method::LatinHypercube, 99 + n as u64);
            assert_eq!(rows.len(), n);
            let mut columns = Vec::new();
            for d in [0, 1, 3] {
                let col = column(&rows, d);
                assert!(col.iter().all(|&x| x > 0.0 && x < 1.0));
                let s = strata(&col);
                assert!(
                    is_permutation(&s),
                    "n = {n}, dim {d}: strata {s:?} not a permutation"
                );
                columns.push(s);
            }
            // The normal dimension, mapped back through its CDF, fills its strata too.
            let back: Vec<f64> = column(&rows, 2)
                .iter()
                .map(|&x| normal_cdf((x - 3.0) / 0.5))
                .collect();
            assert!(is_permutation(&strata(&back)), "n = {n}: normal dim strata");
            // Independent permutations per dimension (for n large enough to tell).
            if n >= 7 {
                assert_ne!(columns[0], columns[1], "n = {n}: dims share a permutation");
                assert_ne!(columns[0], columns[2]);
            }
        }
        assert!(draw(std::slice::from_ref(&unit), 0, Method::LatinHypercube, 1).is_empty());
        // LHS means are much tighter than Monte Carlo ones, but must be at least as good.
        let rows = draw(std::slice::from_ref(&normal), N, Method::LatinHypercube, 5);
        let col = column(&rows, 0);
        assert_moments("LHS normal", &col, 3.0, 0.25);
        let (m, _, _) = moments(&col);
        assert!((m - 3.0).abs() < 1e-4, "LHS mean {m} not stratified-tight");
    }

    #[test]
    fn permutation_and_bounded_draws_are_uniform() {
        // below(3) frequencies: 30k draws, each count ~ Binomial(30k, 1/3): sd ~ 82, allow 5 sd.
        let mut g = SplitMix64::new(11);
        let mut counts = [0usize; 3];
        for _ in 0..30_000 {
            counts[below(&mut g, 3) as usize] += 1;
        }
        for c in counts {
            assert!(
                (c as f64 - 10_000.0).abs() < 5.0 * 81.65,
                "below(3) counts {counts:?}"
            );
        }
        assert_eq!(below(&mut g, 1), 0);
        // Position of element 0 after shuffling 5: uniform over 5 places (20k tries, sd ~ 57).
        let mut pos = [0usize; 5];
        for _ in 0..20_000 {
            let p = permutation(5, &mut g);
            pos[p.iter().position(|&x| x == 0).unwrap()] += 1;
        }
        for c in pos {
            assert!(
                (c as f64 - 4000.0).abs() < 5.0 * 56.57,
                "Fisher-Yates positions {pos:?}"
            );
        }
    }

    fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
        rows.iter()
            .map(|r| r.iter().map(|x| x.to_bits()).collect())
            .collect()
    }

    #[test]
    fn draws_are_deterministic_and_dimension_independent() {
        let a = Distribution::Normal {
            mean: 2.0,
            std: 0.7,
        };
        let b = Distribution::LogUniform { min: 1.0, max: 8.0 };
        for method in [Method::MonteCarlo, Method::LatinHypercube] {
            let one = draw(std::slice::from_ref(&a), 500, method, 42);
            let again = draw(std::slice::from_ref(&a), 500, method, 42);
            assert_eq!(
                bits(&one),
                bits(&again),
                "{method:?}: same seed, different rows"
            );
            let other = draw(std::slice::from_ref(&a), 500, method, 43);
            assert_ne!(
                bits(&one),
                bits(&other),
                "{method:?}: seeds 42 and 43 agree"
            );
            let other_col = column(&other, 0);
            let same = column(&one, 0)
                .iter()
                .zip(&other_col)
                .filter(|(x, y)| x == y)
                .count();
            assert_eq!(same, 0, "{method:?}: seeds 42 and 43 share values");

            let two = draw(&[a.clone(), b.clone()], 500, method, 42);
            assert_eq!(
                bits(&one),
                bits(&two.iter().map(|r| vec![r[0]]).collect::<Vec<_>>()),
                "{method:?}: adding a dimension changed the first"
            );
            // And the second dimension depends on its index, not on what is in front of it:
            // replacing the first distribution leaves it alone.
            let two_b = draw(&[b.clone(), b.clone()], 500, method, 42);
            assert_eq!(column(&two, 1), column(&two_b, 1));
            // Dimensions 0 and 1 have different streams even for the same distribution.
            assert_ne!(column(&two_b, 0), column(&two_b, 1));
        }
        // Monte Carlo blocks are prefixes of larger ones.
        let small = draw(&[a.clone(), b.clone()], 100, Method::MonteCarlo, 9);
        let large = draw(&[a.clone(), b.clone()], 300, Method::MonteCarlo, 9);
        assert_eq!(bits(&small), bits(&large[..100]));
        assert_eq!(
            draw(&[], 3, Method::MonteCarlo, 1),
            vec![Vec::<f64>::new(); 3]
        );
    }

    #[test]
    fn monte_carlo_follows_the_documented_stream() {
        // Rebuilt from SplitMix64 exactly as `draw` documents it.
        let seed = 0xDEAD_BEEF_u64;
        let dist = Distribution::Uniform { min: 0.0, max: 1.0 };
        let rows = draw(
            &[dist.clone(), dist.clone(), dist],
            50,
            Method::MonteCarlo,
            seed,
        );
        let h = SplitMix64::new(seed).next_u64();
        for d in 0..3 {
            let mut g = SplitMix64::new(SplitMix64::new(h ^ d as u64).next_u64());
            for (k, row) in rows.iter().enumerate() {
                let k52 = g.next_u64() >> 12;
                let u = (k52 as f64 + 0.5) / 4_503_599_627_370_496.0; // 2^52
                assert_eq!(row[d], u, "dim {d}, sample {k}");
            }
        }
    }

    #[test]
    fn open_unit_and_strata_stay_inside() {
        // The extreme cells map strictly inside (0, 1).
        let lowest = (0.0 + 0.5) / 2f64.powi(52);
        let highest = ((1u64 << 52) - 1) as f64 + 0.5;
        assert!(lowest > 0.0 && highest / 2f64.powi(52) < 1.0);
        // v at its extremes stays in the stratum, including the top one.
        let v_hi = highest / 2f64.powi(52);
        for &n in &[1usize, 3, 10, 1000, 12345] {
            for j in [0, n / 2, n - 1] {
                for v in [lowest, 0.5, v_hi] {
                    let u = stratum_point(j, v, n);
                    assert!(u > 0.0 && u < 1.0, "n = {n}, j = {j}, v = {v}: u = {u}");
                    assert!(u >= j as f64 / n as f64 && u < (j + 1) as f64 / n as f64);
                }
            }
        }
    }

    #[test]
    fn linspace_and_logspace() {
        let v = linspace(0.1, 0.7, 7);
        assert_eq!(v.len(), 7);
        assert_eq!(v[0], 0.1);
        assert_eq!(v[6], 0.7);
        for (i, x) in v.iter().enumerate() {
            // 1e-15: a couple of ulps of values < 1.
            assert!(
                (x - (0.1 + 0.1 * i as f64)).abs() < 1e-15,
                "linspace[{i}] = {x}"
            );
        }
        assert!(v.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(linspace(3.0, 5.0, 1), vec![3.0]);
        assert!(linspace(3.0, 5.0, 0).is_empty());
        let down = linspace(1.0, -1.0, 5);
        assert_eq!(down, vec![1.0, 0.5, 0.0, -0.5, -1.0]);
        let long = linspace(-1.3, 2.9, 1001);
        assert_eq!((long[0], long[1000]), (-1.3, 2.9));
        assert!(long.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(linspace(2.0, 2.0, 3), vec![2.0; 3]);

        let g = logspace(1e-3, 1e3, 7);
        assert_eq!(g.len(), 7);
        assert_eq!(g[0], 1e-3);
        assert_eq!(g[6], 1e3);
        for (i, x) in g.iter().enumerate() {
            let want = 10f64.powi(i as i32 - 3);
            // Relative 1e-14: exp of an exponent of size ~7 carries ~7 ulps of relative error.
            assert!(
                ((x - want) / want).abs() < 1e-14,
                "logspace[{i}] = {x}, want {want}"
            );
        }
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(logspace(0.3, 7.0, 1), vec![0.3]);
        assert!(logspace(0.3, 7.0, 0).is_empty());
        let gd = logspace(7.0, 0.3, 50);
        assert_eq!((gd[0], gd[49]), (7.0, 0.3));
        assert!(gd.windows(2).all(|w| w[0] > w[1]));
        let ratios: Vec<f64> = gd.windows(2).map(|w| w[1] / w[0]).collect();
        let r = (0.3f64 / 7.0).powf(1.0 / 49.0);
        assert!(
            ratios.iter().all(|q| (q - r).abs() < 1e-13),
            "constant ratio"
        );
        assert_eq!(logspace(2.0, 2.0, 4), vec![2.0; 4]);
    }

    #[test]
    fn validate_accepts_good_and_refuses_bad() {
        let good = [
            Distribution::Uniform {
                min: -1.0,
                max: 1.0,
            },
            Distribution::Normal {
                mean: 0.0,
                std: 1e-9,
            },
            Distribution::LogUniform {
                min: 1e-12,
                max: 1e12,
            },
            Distribution::TruncatedNormal {
                mean: 0.0,
                std: 1.0,
                min: 6.0,
                max: 7.0,
            },
        ];
        for d in &good {
            assert_eq!(d.validate(), Ok(()), "{d:?}");
        }
        let bad: [(Distribution, &str); 13] = [
            (Distribution::Uniform { min: 1.0, max: 1.0 }, "min < max"),
            (Distribution::Uniform { min: 2.0, max: 1.0 }, "min < max"),
            (
                Distribution::Uniform {
                    min: f64::NAN,
                    max: 1.0,
                },
                "finite min",
            ),
            (
                Distribution::Uniform {
                    min: 0.0,
                    max: f64::INFINITY,
                },
                "finite max",
            ),
            (
                Distribution::Uniform {
                    min: -1e308,
                    max: 1e308,
                },
                "finite width",
            ),
            (
                Distribution::Normal {
                    mean: 0.0,
                    std: 0.0,
                },
                "std > 0",
            ),
            (
                Distribution::Normal {
                    mean: 0.0,
                    std: -1.0,
                },
                "std > 0",
            ),
            (
                Distribution::Normal {
                    mean: f64::NAN,
                    std: 1.0,
                },
                "finite mean",
            ),
            (Distribution::LogUniform { min: 0.0, max: 1.0 }, "min > 0"),
            (
                Distribution::LogUniform {
                    min: -1.0,
                    max: 1.0,
                },
                "min > 0",
            ),
            (Distribution::LogUniform { min: 3.0, max: 2.0 }, "min < max"),
            (
                Distribution::TruncatedNormal {
                    mean: 0.0,
                    std: 1.0,
                    min: 10.0,
                    max: 11.0,
                },
                "probability",
            ),
            (
                Distribution::TruncatedNormal {
                    mean: 0.0,
                    std: f64::INFINITY,
                    min: 0.0,
                    max: 1.0,
                },
                "finite std",
            ),
        ];
        for (d, phrase) in &bad {
            let err = d.validate().expect_err(&format!("{d:?} should be refused"));
            assert!(
                err.contains(phrase),
                "{d:?}: message {err:?} lacks {phrase:?}"
            );
        }
        let more_bad = [
            (
                Distribution::TruncatedNormal {
                    mean: 0.0,
                    std: 0.0,
                    min: 0.0,
                    max: 1.0,
                },
                "std > 0",
            ),
            (
                Distribution::TruncatedNormal {
                    mean: 0.0,
                    std: 1.0,
                    min: 1.0,
                    max: 0.0,
                },
                "min < max",
            ),
            (
                // Too narrow: mass ~4e-14 even at the mode.
                Distribution::TruncatedNormal {
                    mean: 0.0,
                    std: 1.0,
                    min: 0.0,
                    max: 1e-13,
                },
                "probability",
            ),
        ];
        for (d, phrase) in &more_bad {
            let err = d.validate().expect_err(&format!("{d:?} should be refused"));
            assert!(
                err.contains(phrase),
                "{d:?}: message {err:?} lacks {phrase:?}"
            );
            assert!(err.starts_with("truncated normal"), "{err}");
        }
    }
}
