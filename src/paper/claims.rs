//! The paper's four claims (DESIGN.md §3): their thresholds, their statements, and their
//! verdicts decided from the runs' metrics and trajectories.

use super::runs::PaperCase;
use crate::metrics::Metrics;
use crate::plot::trajectory::{col, max_abs_after, Trajectory};

/// Claim 1: the time from which the proposed law must hold theta at theta_d and theta_t at zero, s
/// (the paper: "within 160 seconds").
pub const SETTLED_FROM_S: f64 = 160.0;
/// Claim 1: tolerance on |e| = |theta - theta_d|, rad: the settling tolerance (2 % of theta_d).
pub const E_TOL_RAD: f64 = 0.01;
/// Claim 1: tolerance on |theta_t|, rad/s (2 % of the about 0.05 rad/s peak of the paper's Fig. 4).
pub const OMEGA_TOL_RAD_S: f64 = 1e-3;
/// Claim 1: PID's error is "still significant at 200 s" when max |e| over the last this many
/// seconds exceeds [`E_TOL_RAD`].
pub const PID_WINDOW_S: f64 = 20.0;

/// The paper's claims (DESIGN.md §3), as stated there.
pub const CLAIMS: [&str; 4] = [
    "Case 1, proposed: theta reaches theta_d and theta_t decays to zero within 160 s; under PID the angle error is still significant at 200 s.",
    "Tip vibration w(l,t) decays faster under the proposed law than under PID.",
    "Under the proposed law |e| < rho(t) throughout, with and without UND; under PID e leaves the bounds.",
    "Case 2 (larger gains) does better still; PID still leaves the bounds, the proposed law does not.",
];

/// One check of a claim: the number that decides it, the rule, the verdict.
#[derive(Debug, Clone)]
pub struct Check {
    /// What is measured, e.g. `max |e| for t >= 160 s`.
    pub what: String,
    /// The run(s) it is measured on.
    pub run: String,
    /// The deciding number, in `unit`.
    pub value: f64,
    /// Unit of `value` (`rad`, `rad/s`, `s`; empty for a ratio).
    pub unit: &'static str,
    /// The rule the number must satisfy, e.g. `<= 0.01 rad`.
    pub rule: String,
    /// Whether `value` satisfies the rule.
    pub pass: bool,
}

/// A claim and its verdict: PASS when every check passes.
#[derive(Debug, Clone)]
pub struct Claim {
    /// The claim's number, 1..=4 (DESIGN.md §3).
    pub number: usize,
    /// The claim as stated (one of [`CLAIMS`]).
    pub statement: &'static str,
    /// How the claim is decided, in words.
    pub criterion: String,
    /// The checks that decide it.
    pub checks: Vec<Check>,
    /// PASS: whether every check passes.
    pub pass: bool,
}

pub(super) fn verdict(pass: bool) -> &'static str {
    if pass {
        "PASS"
    } else {
        "FAIL"
    }
}

/// Peak-normalised residual tip vibration: max |w(l)| over the last 20 % of the horizon divided by
/// max |w(l)| over the run.
pub fn tip_decay_ratio(m: &Metrics) -> f64 {
    m.tip_residual_m / m.tip_min_m.abs().max(m.tip_max_m.abs())
}

/// The eight runs the claims are decided on: `cases[k]` <-> `metrics[k]`, `trajectories[k]`.
struct Runs<'a> {
    cases: &'a [PaperCase],
    metrics: &'a [Metrics],
    trajectories: &'a [Trajectory],
}

impl Runs<'_> {
    /// The run of `case` under law `law`, without or with UND.
    fn at(&self, case: u32, law: &str, und: bool) -> (PaperCase, &Metrics, &Trajectory) {
        let k = self
            .cases
            .iter()
            .position(|c| c.case == case && c.law == law && c.und == und)
            .expect("all eight runs");
        (self.cases[k], &self.metrics[k], &self.trajectories[k])
    }
}

impl Claim {
    /// Claim `number` (1..=4) decided by `checks`: PASS when every one passes.
    fn decided(number: usize, criterion: String, checks: Vec<Check>) -> Self {
        Claim {
            number,
            statement: CLAIMS[number - 1],
            criterion,
            pass: checks.iter().all(|c| c.pass),
            checks,
        }
    }
}

/// Decides the four claims from the runs' metrics and trajectories (`cases[k]` <-> `metrics[k]`,
/// `trajectories[k]`), over a run of `horizon_s`.
pub fn evaluate_claims(
    cases: &[PaperCase],
    metrics: &[Metrics],
    trajectories: &[Trajectory],
    horizon_s: f64,
) -> Vec<Claim> {
    let runs = Runs {
        cases,
        metrics,
        trajectories,
    };
    vec![
        settling_claim(&runs, horizon_s),
        tip_decay_claim(&runs),
        envelope_claim(&runs),
        case2_claim(&runs),
    ]
}

/// Check that `|column|` of trajectory `tr` (run `c`) stays at most `tol` `unit` from
/// [`SETTLED_FROM_S`] on (`symbol` names the column).
fn settled_check(
    c: PaperCase,
    tr: &Trajectory,
    (column, symbol): (usize, &str),
    tol: f64,
    unit: &'static str,
) -> Check {
    let v = max_abs_after(tr, column, SETTLED_FROM_S).unwrap_or(f64::INFINITY);
    Check {
        what: format!("max |{symbol}| for t ≥ {SETTLED_FROM_S} s"),
        run: c.describe(),
        value: v,
        unit,
        rule: format!("≤ {tol} {unit}"),
        pass: v <= tol,
    }
}

/// 1. Case 1: proposed settled from 160 s on; PID not settled in the last 20 s.
fn settling_claim(runs: &Runs, horizon_s: f64) -> Claim {
    let mut checks = Vec::new();
    for und in [false, true] {
        let (c, _, tr) = runs.at(1, "ppc", und);
        checks.push(settled_check(c, tr, (col::E, "e"), E_TOL_RAD, "rad"));
        checks.push(settled_check(
            c,
            tr,
            (col::OMEGA, "θ_t"),
            OMEGA_TOL_RAD_S,
            "rad/s",
        ));
    }
    for und in [false, true] {
        let (c, _, tr) = runs.at(1, "pid", und);
        let from = horizon_s - PID_WINDOW_S;
        let e = max_abs_after(tr, col::E, from).unwrap_or(0.0);
        checks.push(Check {
            what: format!("max |e| for t ≥ {from} s"),
            run: c.describe(),
            value: e,
            unit: "rad",
            rule: format!("> {E_TOL_RAD} rad"),
            pass: e > E_TOL_RAD,
        });
    }
    let sample_s = runs
        .trajectories
        .first()
        .and_then(|t| (t.len() > 1).then(|| t[1][col::T] - t[0][col::T]))
        .map(crate::plot::fmt_tick)
        .unwrap_or_else(|| "?".into());
    Claim::decided(
        1,
        format!(
            "from the trajectories (samples every {} s), without and with UND: under the proposed law |e| ≤ {E_TOL_RAD} rad (the settling tolerance, 2 % of θ_d) and |θ_t| ≤ {OMEGA_TOL_RAD_S} rad/s (2 % of the ≈ 0.05 rad/s peak in the paper's Fig. 4) at every sample from {SETTLED_FROM_S} s on; under PID, \"significant\" means |e| > {E_TOL_RAD} rad at some sample of the last {PID_WINDOW_S} s",
            sample_s
        ),
        checks,
    )
}

/// 2. Tip vibration decays faster: peak-normalised residual, case 1 (the paper's Fig. 5).
fn tip_decay_claim(runs: &Runs) -> Claim {
    let mut checks = Vec::new();
    for und in [false, true] {
        let (cp, mp, _) = runs.at(1, "ppc", und);
        let (ci, mi, _) = runs.at(1, "pid", und);
        let (rp, ri) = (tip_decay_ratio(mp), tip_decay_ratio(mi));
        checks.push(Check {
            what: "residual/peak |w(l)| (residual: max over the last 20 %)".into(),
            run: cp.describe(),
            value: rp,
            unit: "",
            rule: format!("< PID's {} ({})", crate::plot::fmt_tick(ri), ci.describe()),
            pass: rp < ri,
        });
    }
    Claim::decided(
        2,
        "case 1 (the paper's Fig. 5), without and with UND: the decay ratio tip_residual_m / max(|tip_min_m|, |tip_max_m|) — the largest |w(l,t)| over the last 20 % of the horizon relative to the largest over the run — is smaller under the proposed law than under PID".into(),
        checks,
    )
}

/// The envelope checks of claims 3 and 4 for `case`: the proposed law stays inside, PID leaves.
fn envelope_checks(runs: &Runs, case: u32) -> Vec<Check> {
    let mut checks = Vec::new();
    for und in [false, true] {
        let (c, m, _) = runs.at(case, "ppc", und);
        checks.push(Check {
            what: "max |e|/ρ (no violation recorded, not diverged)".into(),
            run: c.describe(),
            value: m.max_e_over_rho,
            unit: "",
            rule: "inside: first_violation_s empty, diverged = 0".into(),
            pass: m.inside_envelope(),
        });
    }
    for und in [false, true] {
        let (c, m, _) = runs.at(case, "pid", und);
        checks.push(Check {
            what: format!(
                "max |e|/ρ (first violation at {})",
                m.first_violation_s
                    .map(|t| format!("{t:.2} s"))
                    .unwrap_or_else(|| "none".into())
            ),
            run: c.describe(),
            value: m.max_e_over_rho,
            unit: "",
            rule: "leaves: first_violation_s recorded".into(),
            pass: m.first_violation_s.is_some(),
        });
    }
    checks
}

/// 3. The envelope, case 1.
fn envelope_claim(runs: &Runs) -> Claim {
    Claim::decided(
        3,
        "case 1 (the paper's Fig. 6), from the in-kernel envelope metric on every time step: the proposed law never reaches |e| ≥ ρ(t) (first_violation_s empty) and does not diverge, without and with UND; PID reaches it (first_violation_s recorded), without and with UND".into(),
        envelope_checks(runs, 1),
    )
}

/// 4. Case 2: the envelope as in claim 3, and the proposed law settles sooner than in case 1.
fn case2_claim(runs: &Runs) -> Claim {
    let mut checks = envelope_checks(runs, 2);
    for und in [false, true] {
        let (c2, m2, _) = runs.at(2, "ppc", und);
        let (_, m1, _) = runs.at(1, "ppc", und);
        checks.push(Check {
            what: format!("settling time (last time |e| > {E_TOL_RAD} rad)"),
            run: c2.describe(),
            value: m2.settling_time_s,
            unit: "s",
            rule: format!("< case 1's {:.2} s", m1.settling_time_s),
            pass: m2.settled && m2.settling_time_s < m1.settling_time_s,
        });
    }
    Claim::decided(
        4,
        format!("case 2 (the paper's Figs. 8-11), without and with UND: as claim 3 for the envelope; \"does better still\" means the proposed law settles (|e| ≤ {E_TOL_RAD} rad for good, settling_time_s) sooner than in case 1 and stays settled to the horizon"),
        checks,
    )
}
