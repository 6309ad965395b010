//! The truth tier's own metric accumulator, in plain f64, written apart from the kernels'
//! (`tests/truth_independent.rs` feeds both the same samples and checks that they agree).
//!
//! Metrics are folded in sample by sample on the grid `t_n = n dt`, `n = 0..=steps`. Their
//! definitions are the project's conventions, defined by the kernels' accumulator
//! (`kernels::shared::metrics`) and the slot docs of [`crate::metrics::slot`], reproduced here:
//!
//! - peaks (|e|/rho, theta, w(l), -w(l), |tau|, |f|, and |w(l)| over the last 20 %) are the
//!   largest sample, raised to the vertex of the parabola through samples `n-2, n-1, n` where the
//!   middle one is a strict-curvature interior maximum (`Peak`); the torque's parabola is not
//!   used when its oldest sample is exactly 0 N m (a delayed torque before its switch-on), the
//!   residual one only once all three samples lie in the window;
//! - the first violation is the first sample with `|e| >= rho`, its time interpolated linearly
//!   between that sample and the one before (0 when the first sample violates);
//! - the settling time is the last time `|e| > settle_tol`: the time of a sample above, or the
//!   interpolated downward crossing after one; 0 when never above;
//! - times (violation, saturation) and efforts are trapezoid sums over the samples, the torque
//!   effort taking the left limit of the torque for the half interval before each sample;
//! - a sample outside the finite range (|e| >= 100 rad, |w(l)| >= 100 l, an input not finite or
//!   beyond 2^50) marks the run diverged at its time and is not folded in;
//! - max |e|/rho is >= 1 exactly when a violation was recorded (raised to 1 then, kept half an ulp
//!   below 1 otherwise), so the peak's parabola cannot contradict the samples' verdict.

use crate::metrics::{Metrics, DIVERGED_E_RAD, DIVERGED_INPUT};

/// One sample of a run, as the truth tier takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSampleMetrics {
    /// Sample index n (t = n dt).
    pub n: u32,
    /// Time, s.
    pub t: f64,
    /// True attitude error `e = theta - theta_d`, rad.
    pub e: f64,
    /// Envelope `rho(t)`, rad.
    pub rho: f64,
    /// Tip deflection `w(l, t)`, m.
    pub w_tip: f64,
    /// Applied hub torque (right limit at t), N m.
    pub tau: f64,
    /// Applied hub torque's left limit at t, N m.
    pub tau_left: f64,
    /// Applied tip force, N.
    pub f: f64,
    /// Whether the barrier's clamp was active.
    pub clamped: bool,
    /// Whether an actuator limit decided the torque.
    pub limited: bool,
    /// Whether the thrusters' limit decided the tip force.
    pub f_limited: bool,
}

/// Constants of one run's grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricGrid {
    /// Sample spacing, s.
    pub dt: f64,
    /// Index of the last sample.
    pub last: u32,
    /// First sample of the residual window.
    pub residual_start: u32,
    /// Settling tolerance on |e|, rad.
    pub settle_tol: f64,
    /// theta_d, rad.
    pub theta_d: f64,
    /// Divergence bound on |w(l)|, m.
    pub tip_bound: f64,
}

/// A running maximum with parabolic refinement of interior peaks.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peak {
    /// The maximum so far (-inf before the first value).
    max: f64,
    /// The last two values, newest first (None before there are two).
    recent: Option<(f64, f64)>,
}

impl Peak {
    /// A peak before any sample (its first value sets it).
    fn empty() -> Self {
        Peak {
            max: f64::NEG_INFINITY,
            recent: None,
        }
    }

    /// Folds in the next value `x`; `refine` allows the parabola through the two before and `x`.
    fn push(&mut self, x: f64, refine: bool) {
        if let (true, Some((p1, p2))) = (refine, self.recent) {
            if let Some(vertex) = parabola_vertex(p2, p1, x) {
                self.max = self.max.max(vertex);
            }
        }
        self.max = self.max.max(x);
        let newest = self.recent.map_or(x, |(p1, _)| p1);
        self.recent = Some((x, newest));
    }

    /// The value two samples back (None before two samples).
    fn oldest(&self) -> Option<f64> {
        self.recent.map(|(_, p2)| p2)
    }
}

/// The vertex of the parabola through equally spaced `(a, b, c)` when `b` is an interior maximum
/// with positive curvature: `b + (a - c)^2 / (8 (2b - a - c))`.
fn parabola_vertex(a: f64, b: f64, c: f64) -> Option<f64> {
    if b < a || b < c {
        return None;
    }
    let curvature = 2.0 * b - a - c;
    (curvature > 0.0).then(|| b + (a - c) * (a - c) / (8.0 * curvature))
}

/// The accumulator of one truth run.
#[derive(Debug, Clone)]
pub struct TruthMetrics {
    grid: MetricGrid,
    /// |e|/rho, theta, w(l), -w(l).
    e_over_rho: Peak,
    theta: Peak,
    tip_max: Peak,
    tip_neg: Peak,
    /// |tau| and |f| applied (the integrators also cap or replace these maxima: see
    /// [`TruthMetrics::cap_input_peaks`], [`TruthMetrics::raise_torque_peak`],
    /// [`TruthMetrics::set_input_peaks`]).
    tau: Peak,
    f: Peak,
    residual: Peak,
    first_violation: Option<f64>,
    violation_time: f64,
    settling_time: f64,
    /// |e| - rho and |e| - settle_tol at the last sample folded in.
    last_gaps: Option<(f64, f64)>,
    e_final: f64,
    clamped: u64,
    diverged_at: Option<f64>,
    effort_tau: f64,
    effort_f: f64,
    tau_saturated: f64,
    f_saturated: f64,
}

impl TruthMetrics {
    /// An accumulator before the first sample.
    pub fn new(grid: MetricGrid) -> Self {
        TruthMetrics {
            grid,
            e_over_rho: Peak::empty(),
            theta: Peak::empty(),
            tip_max: Peak::empty(),
            tip_neg: Peak::empty(),
            tau: Peak::empty(),
            f: Peak::empty(),
            residual: Peak::empty(),
            first_violation: None,
            violation_time: 0.0,
            settling_time: 0.0,
            last_gaps: None,
            e_final: 0.0,
            clamped: 0,
            diverged_at: None,
            effort_tau: 0.0,
            effort_f: 0.0,
            tau_saturated: 0.0,
            f_saturated: 0.0,
        }
    }

    /// Whether a sample lies outside the finite range.
    fn diverged(&self, s: &TruthSampleMetrics) -> bool {
        let inputs_ok = [s.tau, s.f]
            .iter()
            .all(|u| u.is_finite() && u.abs() < DIVERGED_INPUT);
        let state_ok = s.e.abs() < DIVERGED_E_RAD && s.w_tip.abs() < self.grid.tip_bound;
        !(inputs_ok && state_ok)
    }

    /// Folds in sample `s`; false when it diverged (the run stops there).
    pub fn push(&mut self, s: &TruthSampleMetrics) -> bool {
        if self.diverged(s) {
            self.diverged_at = Some(s.t);
            return false;
        }
        self.push_peaks(s);
        self.push_crossings(s);
        self.push_integrals(s);
        self.e_final = s.e;
        self.clamped += u64::from(s.clamped);
        true
    }

    /// The running maxima.
    fn push_peaks(&mut self, s: &TruthSampleMetrics) {
        let refine = s.n >= 2;
        self.e_over_rho.push(s.e.abs() / s.rho, refine);
        self.theta.push(s.e + self.grid.theta_d, refine);
        self.tip_max.push(s.w_tip, refine);
        self.tip_neg.push(-s.w_tip, refine);
        let tau_refine = refine && self.tau.oldest() != Some(0.0);
        self.tau.push(s.tau.abs(), tau_refine);
        self.f.push(s.f.abs(), refine);
        if s.n >= self.grid.residual_start {
            let inside = s.n >= self.grid.residual_start + 2;
            self.residual.push(s.w_tip.abs(), inside);
        }
    }

    /// The first violation and the settling time, interpolated between samples.
    fn push_crossings(&mut self, s: &TruthSampleMetrics) {
        let violation = s.e.abs() - s.rho;
        let unsettled = s.e.abs() - self.grid.settle_tol;
        let dt = self.grid.dt;
        match self.last_gaps {
            None => {
                if violation >= 0.0 {
                    self.first_violation = Some(0.0);
                }
                if unsettled > 0.0 {
                    self.settling_time = 0.0;
                }
            }
            Some((prev_violation, prev_unsettled)) => {
                if self.first_violation.is_none() && violation >= 0.0 {
                    let frac = -prev_violation / (violation - prev_violation);
                    self.first_violation = Some(s.t - dt + dt * frac);
                }
                if unsettled > 0.0 {
                    self.settling_time = s.t;
                } else if prev_unsettled > 0.0 {
                    let frac = prev_unsettled / (prev_unsettled - unsettled);
                    self.settling_time = s.t - dt + dt * frac;
                }
            }
        }
        self.last_gaps = Some((violation, unsettled));
    }

    /// The trapezoid sums: times in violation and saturated, efforts.
    fn push_integrals(&mut self, s: &TruthSampleMetrics) {
        let half = 0.5 * self.grid.dt;
        let before = if s.n == 0 { 0.0 } else { half };
        let after = if s.n == self.grid.last { 0.0 } else { half };
        let weight = before + after;
        if s.e.abs() >= s.rho {
            self.violation_time += weight;
        }
        if s.limited {
            self.tau_saturated += weight;
        }
        if s.f_limited {
            self.f_saturated += weight;
        }
        self.effort_tau += before * (s.tau_left * s.tau_left) + after * (s.tau * s.tau);
        self.effort_f += weight * (s.f * s.f);
    }

    /// Caps the torque and tip-force peaks at the actuators' limits, N m and N: a saturated
    /// input's flat top is the limit itself, which the parabola through three samples may overshoot.
    pub fn cap_input_peaks(&mut self, tau_limit: f64, f_limit: f64) {
        self.tau.max = self.tau.max.min(tau_limit);
        self.f.max = self.f.max.min(f_limit);
    }

    /// Raises the torque peak to `tau_abs`, N m: a value between samples (a delayed torque's
    /// switch-on) that no sample holds.
    pub fn raise_torque_peak(&mut self, tau_abs: f64) {
        self.tau.max = self.tau.max.max(tau_abs);
    }

    /// Replaces the torque and tip-force peaks, N m and N (a sampled controller's held inputs: their
    /// largest held values are the peaks).
    pub fn set_input_peaks(&mut self, tau_abs: f64, f_abs: f64) {
        self.tau.max = tau_abs;
        self.f.max = f_abs;
    }

    /// The finished metrics.
    pub fn finish(&self) -> Metrics {
        let zero_if_none = |p: &Peak| if p.max.is_finite() { p.max } else { 0.0 };
        let max_e_over_rho = if self.first_violation.is_some() {
            zero_if_none(&self.e_over_rho).max(1.0)
        } else {
            zero_if_none(&self.e_over_rho).min(1.0 - 0.5 * f64::EPSILON)
        };
        let diverged = self.diverged_at.is_some();
        Metrics {
            max_e_over_rho,
            first_violation_s: self.first_violation,
            violation_time_s: self.violation_time,
            settling_time_s: self.settling_time,
            settled: !diverged && self.last_gaps.is_none_or(|(_, unsettled)| unsettled <= 0.0),
            e_final_rad: self.e_final,
            theta_max_rad: zero_if_none(&self.theta),
            tip_min_m: -zero_if_none(&self.tip_neg),
            tip_max_m: zero_if_none(&self.tip_max),
            tip_residual_m: zero_if_none(&self.residual),
            tau_max_nm: zero_if_none(&self.tau),
            f_max_n: zero_if_none(&self.f),
            clamped_steps: self.clamped,
            diverged,
            diverged_at_s: self.diverged_at,
            effort_tau: self.effort_tau,
            effort_f: self.effort_f,
            peaks_unresolved: crate::metrics::peaks_unresolved(max_e_over_rho, diverged),
            tau_saturated_s: self.tau_saturated,
            f_saturated_s: self.f_saturated,
        }
    }
}
