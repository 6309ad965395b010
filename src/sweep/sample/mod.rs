//! Seeded, deterministic draws for sweep definitions: one-dimensional distributions of swept
//! parameters ([`Distribution`]), Monte Carlo and Latin-hypercube blocks of draws ([`draw`]),
//! evenly and geometrically spaced grids ([`linspace`], [`logspace`]), and the standard normal
//! CDF and quantile they rest on ([`normal_cdf`], [`normal_quantile`], in the `normal`
//! submodule).
//!
//! Every random number comes from [`SplitMix64`]; nothing here
//! depends on the platform, the thread count or any global state, so a sweep definition plus a
//! seed names exactly one set of instances.
//!
//! All values are in the swept parameter's own units: a `Distribution::Normal { mean, std }`
//! of a stiffness holds its mean and standard deviation in the stiffness's units, and the draws
//! come back in them.

mod normal;

pub use normal::{normal_cdf, normal_quantile};

use crate::error::InvalidValue;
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
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.check().map_err(InvalidValue)
    }

    fn check(&self) -> Result<(), String> {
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
            "{name}: expected a finite width max - min, got min = {min:e}, max = {max:e}"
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

impl Distribution {
    /// As the TOML value a sweep file writes it (`{ uniform = [min, max] }`, ...): the one form
    /// `flexsweep` writes distributions in (`best.toml`, `search.md`).
    pub fn to_toml(&self) -> toml::Value {
        let (name, args): (&str, &[f64]) = match self {
            Distribution::Uniform { min, max } => ("uniform", &[*min, *max]),
            Distribution::Normal { mean, std } => ("normal", &[*mean, *std]),
            Distribution::LogUniform { min, max } => ("log_uniform", &[*min, *max]),
            Distribution::TruncatedNormal {
                mean,
                std,
                min,
                max,
            } => ("truncated_normal", &[*mean, *std, *min, *max]),
        };
        let args = toml::Value::Array(args.iter().map(|x| toml::Value::Float(*x)).collect());
        toml::Value::Table(toml::Table::from_iter([(name.to_string(), args)]))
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
    let d = Draws::new(dists, samples, method, seed);
    (0..samples).map(|k| d.row(k)).collect()
}

/// The rows of [`draw`] by random access: row `k` without the rows before it, so that a sweep of
/// 10^8 samples never holds its draws. Monte Carlo holds nothing per sample (SplitMix64 skips
/// ahead in O(1): [`SplitMix64::skipped`]); Latin hypercube holds each dimension's permutation,
/// 4 bytes per sample and dimension.
#[derive(Debug, Clone)]
pub struct Draws {
    dists: Vec<Distribution>,
    samples: usize,
    /// Per dimension: the generator just before the first sample's uniform (after the
    /// permutation's draws, for Latin hypercube).
    starts: Vec<SplitMix64>,
    /// Per dimension, Latin hypercube only: `perm_d`.
    perms: Vec<Vec<u32>>,
}

impl Draws {
    /// The draws of [`draw`]`(dists, samples, method, seed)`; `samples` at most `u32::MAX`.
    pub fn new(dists: &[Distribution], samples: usize, method: Method, seed: u64) -> Self {
        let mut starts = Vec::with_capacity(dists.len());
        let mut perms = Vec::new();
        for d in 0..dists.len() {
            let mut g = dimension_generator(seed, d);
            if method == Method::LatinHypercube {
                perms.push(permutation(samples, &mut g));
            }
            starts.push(g);
        }
        Self {
            dists: dists.to_vec(),
            samples,
            starts,
            perms,
        }
    }

    /// Sample `k < samples`: one value per distribution.
    pub fn row(&self, k: usize) -> Vec<f64> {
        (0..self.dists.len())
            .map(|d| {
                let v = open_unit(&mut self.starts[d].skipped(k as u64));
                let u = match self.perms.get(d) {
                    None => v,
                    Some(perm) => stratum_point(perm[k] as usize, v, self.samples),
                };
                self.dists[d].quantile(u)
            })
            .collect()
    }

    /// Bytes held per sample (the Latin-hypercube permutations).
    pub fn bytes_per_sample(&self) -> usize {
        4 * self.perms.len()
    }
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

/// A uniformly random permutation of `0..n` by Fisher-Yates, `i` from `n - 1` down to 1
/// (`n <= u32::MAX`: 4 bytes an entry).
fn permutation(n: usize, g: &mut SplitMix64) -> Vec<u32> {
    let mut perm: Vec<u32> = (0..n as u32).collect();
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
    let (width, last) = (stop - start, count.saturating_sub(1).max(1) as f64);
    spaced(start, stop, count, |i| start + width * i as f64 / last)
}

/// `count` values from `start` to `stop`: `[]`, `[start]`, or `interior(i)` for each i, kept
/// between the ends, with the first exactly `start` and the last exactly `stop`.
fn spaced(start: f64, stop: f64, count: usize, interior: impl Fn(usize) -> f64) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![start],
        _ => {
            let (lo, hi) = if start <= stop {
                (start, stop)
            } else {
                (stop, start)
            };
            let mut v: Vec<f64> = (0..count).map(|i| clamp(interior(i), lo, hi)).collect();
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
    let exponents = linspace(start.ln(), stop.ln(), count);
    spaced(start, stop, count, |i| exponents[i].exp())
}

#[cfg(test)]
#[allow(clippy::excessive_precision)] // reference values are quoted to 17 digits
mod tests;
