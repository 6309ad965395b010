//! Distribution::validate: accepted parameters and the messages of refused ones, one test per
//! family.

use super::*;

/// Asserts that `d` is refused with a message that names its `family` first and contains
/// `phrase` (what was expected of the parameters).
fn assert_refused(d: &Distribution, family: &str, phrase: &str) {
    let err = d
        .validate()
        .expect_err(&format!("{d:?} should be refused"))
        .0;
    assert!(
        err.contains(phrase),
        "{d:?}: message {err:?} lacks {phrase:?}"
    );
    assert!(
        err.starts_with(family),
        "{d:?}: {err:?} is not {family:?}'s"
    );
}

#[test]
fn validate_accepts_extreme_but_well_posed_parameters() {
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
}

#[test]
fn validate_refuses_empty_or_non_finite_uniform_ranges() {
    let bad = [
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
    ];
    for (d, phrase) in &bad {
        assert_refused(d, "uniform", phrase);
    }
}

#[test]
fn validate_refuses_normal_without_positive_std_or_finite_mean() {
    let bad = [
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
    ];
    for (d, phrase) in &bad {
        assert_refused(d, "normal", phrase);
    }
}

#[test]
fn validate_refuses_log_uniform_reaching_zero_or_empty() {
    let bad = [
        (Distribution::LogUniform { min: 0.0, max: 1.0 }, "min > 0"),
        (
            Distribution::LogUniform {
                min: -1.0,
                max: 1.0,
            },
            "min > 0",
        ),
        (Distribution::LogUniform { min: 3.0, max: 2.0 }, "min < max"),
    ];
    for (d, phrase) in &bad {
        assert_refused(d, "log-uniform", phrase);
    }
}

#[test]
fn validate_refuses_truncated_normal_without_probability_or_bad_parameters() {
    let bad = [
        (
            // Far in the tail: [10, 11] standard deviations from the mean.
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
    for (d, phrase) in &bad {
        assert_refused(d, "truncated normal", phrase);
    }
}
