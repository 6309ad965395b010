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
