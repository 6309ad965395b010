//! The work check made before a falsification or a search runs: the instance-runs it would make,
//! times the steps of each, bounded so that no input silently runs for hours.

use crate::error::{Error, Result};

/// Most instance-steps (instance-runs x steps per run) one `falsify` or `search` may make:
/// 10^11. The CPU backend runs about 2.5e7 instance-steps/s on 2 cores (README, "What bounds
/// it"), so this is about 4000 s, an hour's legitimate large job on such a machine (a GPU is
/// faster); beyond it a typo in a budget would run for days or months without a word.
pub const MAX_INSTANCE_STEPS: u128 = 100_000_000_000;

/// Instance-steps per second the limit's time is reckoned at (the 2-core CPU backend).
const CPU_INSTANCE_STEPS_PER_S: f64 = 2.5e7;

/// Most instance-runs of `steps` steps each that fit in [`MAX_INSTANCE_STEPS`].
pub fn max_runs(steps: u64) -> u128 {
    MAX_INSTANCE_STEPS / steps.max(1) as u128
}

/// Refuses `runs` instance-runs of `steps` steps each when they exceed [`MAX_INSTANCE_STEPS`]:
/// the error names `what` (the keys and flags that set the count, with their values), the
/// estimate, the limit, and ends with `hint` (what would fit).
pub fn refuse_beyond_workload(what: &str, runs: u128, steps: u64, hint: &str) -> Result<()> {
    let total = runs.saturating_mul(steps as u128);
    if total <= MAX_INSTANCE_STEPS {
        return Ok(());
    }
    let hours = total as f64 / CPU_INSTANCE_STEPS_PER_S / 3600.0;
    Err(Error::Invalid(format!(
        "{what} would make ~{runs} instance-runs x {steps} steps = ~{:.2e} instance-steps (~{} on a 2-core CPU at {:.1e} instance-steps/s), more than the limit of {:.0e} (about an hour): {hint}",
        total as f64,
        if hours < 48.0 {
            format!("{hours:.0} h")
        } else {
            format!("{:.0} days", hours / 24.0)
        },
        CPU_INSTANCE_STEPS_PER_S,
        MAX_INSTANCE_STEPS as f64,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_beyond_the_limit_is_refused_with_the_estimate() {
        assert!(refuse_beyond_workload("x", 10_000_000, 10_000, "h").is_ok());
        let m = refuse_beyond_workload("`budget` 1", 10_000_001, 10_000, "at most 5")
            .unwrap_err()
            .to_string();
        assert!(
            m.starts_with("`budget` 1 would make ~10000001 instance-runs x 10000 steps = ~1.00e11"),
            "{m}"
        );
        assert!(m.ends_with("at most 5"), "{m}");
        assert_eq!(max_runs(10_000), 10_000_000);
    }
}
