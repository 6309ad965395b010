//! Draws and grids: LHS strata, bounded draws, shuffles, seeds, streams, linspace, logspace.

use super::*;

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
