//! The standard normal CDF and quantile: reference values, round trips, symmetry and monotonicity.

use super::*;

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
