//! Issue 23, item 5: torque and force peaks that mean something. A run that comes within
//! `PEAK_RESOLVED_MARGIN` (5e-3) of the envelope has its `tau_max_nm` and `f_max_n` flagged
//! `peaks_unresolved`: there the unsaturated barrier law's spike is set by the closest approach,
//! which neither tier resolves. Elsewhere the kernel's peaks match the truth tier's.

use flexsweep::metrics::{peaks_unresolved as unresolved, Metrics, PEAK_RESOLVED_MARGIN};
use flexsweep::params::{Instance, Numerics};
use flexsweep::truth::{simulate_truth, TruthOptions};
use std::path::Path;

/// A tight envelope of the proposed law (Case 1 gains), 80 s: one instance of a sweep file.
fn tight(l: f64, ei: f64, rho_inf: f64, beta: f64) -> (Instance, Numerics) {
    let text = format!(
        "[sweep]\nname = \"peak\"\n[base]\ncase = 1\nlaw = \"ppc\"\n\"plant.l\" = {l}\n\"plant.ei\" = {ei}\n\"envelope.rho_inf\" = {rho_inf}\n\"envelope.beta\" = {beta}\n[numerics]\nhorizon_s = 80.0\n"
    );
    let spec = flexsweep::sweep::spec::parse(&text, Path::new("peak.toml")).unwrap();
    (spec.instance(0), spec.numerics)
}

fn both_tiers(inst: &Instance, numerics: &Numerics) -> (Metrics, Metrics) {
    let (kernel, _, _) = flexsweep::engine::simulate_kernel(inst, numerics, "cpu", "f64").unwrap();
    let truth = simulate_truth(inst, numerics, &TruthOptions::default(), 0)
        .unwrap()
        .metrics;
    (kernel, truth)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// 1.2e-2 from the envelope: resolved. The tolerances are the measured agreement on 40 tight
/// envelopes at or above the margin (kernel vs 16-element truth: torque within 1.0 %, force
/// within 0.04 %; this instance: 2.4e-3 and 8e-5), with the 8-element truth's own 0.2 % added.
#[test]
fn peaks_of_a_run_clear_of_the_envelope_are_resolved_and_match_the_truth() {
    let (inst, numerics) = tight(
        5.278659470857904,
        113.59580142176614,
        0.012164941880605523,
        0.09081256454138698,
    );
    let (k, t) = both_tiers(&inst, &numerics);
    assert!(
        1.0 - t.max_e_over_rho > PEAK_RESOLVED_MARGIN,
        "{}",
        t.max_e_over_rho
    );
    assert!(!k.peaks_unresolved && !t.peaks_unresolved);
    assert!(
        rel(k.tau_max_nm, t.tau_max_nm) < 1.2e-2,
        "tau {} vs {}",
        k.tau_max_nm,
        t.tau_max_nm
    );
    assert!(
        rel(k.f_max_n, t.f_max_n) < 2.5e-3,
        "f {} vs {}",
        k.f_max_n,
        t.f_max_n
    );
}

/// 7e-5 from the envelope: a barrier rider. Both tiers flag it, and rightly: the kernel's torque
/// peak is an order of magnitude below the truth's (2.0e3 against 2.8e4 N m, and the truth's own
/// moves to 4.5e4 at 16 elements), so an unflagged `tau_max_nm` would mislead.
#[test]
fn barrier_rider_torque_peak_is_flagged_unresolved_in_both_tiers() {
    let (inst, numerics) = tight(
        5.157425416123275,
        106.25632659046246,
        0.012614224257136156,
        0.21706606538996626,
    );
    let (k, t) = both_tiers(&inst, &numerics);
    assert!(k.inside_envelope() && t.inside_envelope());
    assert!(1.0 - t.max_e_over_rho < PEAK_RESOLVED_MARGIN);
    assert!(k.peaks_unresolved && t.peaks_unresolved);
    assert!(
        t.tau_max_nm > 2.0 * k.tau_max_nm,
        "tau {} vs {}",
        k.tau_max_nm,
        t.tau_max_nm
    );
    // The column: 1 in metrics.csv's field for the flag.
    let d = flexsweep::metrics::metric("peaks_unresolved").unwrap();
    assert_eq!(d.field(&k), "1");
}

/// The flag's rule at its edges: a run that left the envelope or diverged is flagged (its law
/// was singular), one exactly at the margin is not.
#[test]
fn peaks_unresolved_rule_at_the_margin_and_for_left_or_diverged_runs() {
    let (inst, numerics) = tight(5.0, 120.0, 0.02, 0.05);
    let m = flexsweep::engine::simulate_kernel(&inst, &numerics, "cpu", "f64")
        .unwrap()
        .0;
    assert_eq!(
        m.peaks_unresolved,
        unresolved(m.max_e_over_rho, m.diverged),
        "the column is the rule"
    );
    assert!(!unresolved(1.0 - PEAK_RESOLVED_MARGIN, false));
    assert!(unresolved(1.0 - 0.99 * PEAK_RESOLVED_MARGIN, false));
    assert!(unresolved(1.2, false));
    assert!(unresolved(f64::NAN, false));
    assert!(unresolved(0.5, true));
    assert!(!unresolved(0.5, false));
}
