//! Helpers of the truth-tier tests (`tests/truth.rs`, `tests/truth_envelope.rs`).

use flexsweep::metrics::Metrics;
use flexsweep::params::{Instance, Numerics};
use flexsweep::truth::{simulate_truth, TruthOptions, TruthRun};

pub const EPS: f64 = f64::EPSILON;

pub fn paper(case: u32, law: &str, und: bool) -> Instance {
    Instance::paper(case, law, und).expect("paper preset")
}

pub fn truth(inst: &Instance, num: &Numerics) -> TruthRun {
    simulate_truth(inst, num, &TruthOptions::default(), 0).expect("valid instance")
}

/// The twelve metrics of the step-convergence check, by name.
pub fn metric_list(m: &Metrics) -> [(&'static str, f64); 12] {
    [
        ("max_e_over_rho", m.max_e_over_rho),
        ("violation_time_s", m.violation_time_s),
        ("settling_time_s", m.settling_time_s),
        ("e_final_rad", m.e_final_rad),
        ("theta_max_rad", m.theta_max_rad),
        ("tip_min_m", m.tip_min_m),
        ("tip_max_m", m.tip_max_m),
        ("tip_residual_m", m.tip_residual_m),
        ("tau_max_nm", m.tau_max_nm),
        ("f_max_n", m.f_max_n),
        ("effort_tau", m.effort_tau),
        ("effort_f", m.effort_f),
    ]
}
