//! Distribution::validate: accepted parameters and the messages of refused ones.

use super::*;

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
        let err = d
            .validate()
            .expect_err(&format!("{d:?} should be refused"))
            .0;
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
        let err = d
            .validate()
            .expect_err(&format!("{d:?} should be refused"))
            .0;
        assert!(
            err.contains(phrase),
            "{d:?}: message {err:?} lacks {phrase:?}"
        );
        assert!(err.starts_with("truncated normal"), "{err}");
    }
}
