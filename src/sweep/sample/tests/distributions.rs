//! Distribution quantiles: Monte Carlo moments and KS fits, truncated normal, monotonicity.

use super::*;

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
