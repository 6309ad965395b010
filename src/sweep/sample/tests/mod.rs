//! Unit tests of the sampling module, by topic; shared moment and column helpers.

use super::*;

mod distributions;
mod draws;
mod normal;
mod validate;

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

fn column(rows: &[Vec<f64>], d: usize) -> Vec<f64> {
    rows.iter().map(|r| r[d]).collect()
}

fn pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}
