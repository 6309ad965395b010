//! The truth tier's digital controller (`control.sample_period_s`): its own event loop, written
//! apart from the modal kernel's (`kernels::sampled`).
//!
//! The law is evaluated at `t_k = k T` on the measured state there; its torque command (applied at
//! `t_k + d` under a torque delay) and its tip force are held until the next event. Between events
//! the FEM system has constant inputs and is integrated by fixed-step RK4, each event-to-event
//! interval cut into equal sub-steps of at most `h_max` (the tier's cap, `omega_max h <= 0.25`):
//! no sub-step straddles a jump of the inputs, so RK4 keeps its 4th order. The PID integral is
//! the sampled sum `I_k = T (e_m(t_0) + ... + e_m(t_{k-1}))`; the actuator saturates each
//! command and limits its change per sample to `R T`, starting from 0 N m.
//!
//! The torque and tip-force peaks are the largest held values: the accumulator's parabola would
//! overshoot a held input's flat top at its edges.

use super::envelope::rho;
use super::integrate::{grid, rhs, sample_grid, Loop, System, TruthRun, TruthSample};
use super::metrics::{TruthMetrics, TruthSampleMetrics};
use super::FemModel;
use crate::params::{Instance, Numerics, ParamError};
use std::collections::VecDeque;

/// The controller's side of a sampled run: what is held, what waits, the sums.
struct Held {
    /// Applied torque, N m, and whether a limit decided it.
    tau: f64,
    limited: bool,
    /// Tip force, N, and whether the thrusters' limit decided it.
    f: f64,
    f_limited: bool,
    /// Sampled integral of the measured error, rad s.
    integral: f64,
    /// The last command (the slew limit's reference), N m.
    last_cmd: f64,
    /// Commands waiting for their application time: (t, command, limited).
    pending: VecDeque<(f64, f64, bool)>,
    /// Index of the next sample.
    next_sample: u64,
    /// Whether a sample since the last grid point had its barrier clamped.
    clamped: bool,
    /// Largest held |torque| and |tip force| so far.
    peaks: (f64, f64),
}

impl Held {
    /// Time of the next event (sample or application), s.
    fn next_event(&self, period: f64) -> f64 {
        let ts = self.next_sample as f64 * period;
        self.pending.front().map_or(ts, |&(ta, _, _)| ta.min(ts))
    }

    /// Processes the event at the head: an application before a sample at the same time.
    fn process(&mut self, lp: &Loop, sys: &System, y: &[f64], period: f64, delay: f64) {
        let ts = self.next_sample as f64 * period;
        if let Some(&(ta, cmd, limited)) = self.pending.front() {
            if ta <= ts {
                self.pending.pop_front();
                self.apply(cmd, limited);
                return;
            }
        }
        let noise = lp.noise(ts);
        let e_m = y[0] - lp.inst.envelope.theta_d + noise;
        let (raw, clamped) = lp.command_of(y[0], y[sys.n], self.integral, ts);
        self.integral += period * e_m;
        let act = &lp.inst.act;
        let sat = raw.clamp(-act.tau_max_nm, act.tau_max_nm);
        let reach = act.tau_rate_max_nm_s * period;
        let cmd = if reach.is_finite() {
            sat.clamp(self.last_cmd - reach, self.last_cmd + reach)
        } else {
            sat
        };
        self.last_cmd = cmd;
        self.clamped |= clamped;
        (self.f, self.f_limited) = lp.thrust(lp.law.tip_force(lp.tip_velocity(sys, y)));
        self.peaks.1 = self.peaks.1.max(self.f.abs());
        if delay > 0.0 {
            self.pending.push_back((ts + delay, cmd, cmd != raw));
        } else {
            self.apply(cmd, cmd != raw);
        }
        self.next_sample += 1;
    }

    fn apply(&mut self, cmd: f64, limited: bool) {
        self.tau = cmd;
        self.limited = limited;
        self.peaks.0 = self.peaks.0.max(cmd.abs());
    }
}

/// One RK4 step of `h` from `t` with the inputs held (the integral's slot is carried, unused).
fn rk4(sys: &System, lp: &Loop, y: &mut [f64], t: f64, h: f64, held: &Held, k: &mut [Vec<f64>; 5]) {
    let dim = y.len();
    let [k1, k2, k3, k4, tmp] = k;
    rhs(sys, lp, y, t, held.tau, held.f, k1);
    for i in 0..dim {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    rhs(sys, lp, tmp, t + 0.5 * h, held.tau, held.f, k2);
    for i in 0..dim {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    rhs(sys, lp, tmp, t + 0.5 * h, held.tau, held.f, k3);
    for i in 0..dim {
        tmp[i] = y[i] + h * k3[i];
    }
    rhs(sys, lp, tmp, t + h, held.tau, held.f, k4);
    for i in 0..dim {
        y[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
}

/// The state of a sampled run between grid points.
struct SampledRun<'a> {
    sys: System,
    lp: &'a Loop,
    /// Sample period and torque delay, s.
    period: f64,
    delay: f64,
    /// Grid step, s, and sub-step cap, s.
    dt: f64,
    h_max: f64,
    /// Events within this of a grid point belong to the step ending there, s.
    slack: f64,
    y: Vec<f64>,
    k: [Vec<f64>; 5],
    held: Held,
    metrics: TruthMetrics,
    trajectory: Vec<[f64; 8]>,
    decimate: u32,
    substeps: u64,
    min_substep: f64,
}

/// Runs a digital-controller instance on the truth tier (called by `simulate_truth_observed`).
pub(super) fn simulate_sampled(
    inst: &Instance,
    numerics: &Numerics,
    fem: &FemModel,
    lp: &Loop,
    h_cap: f64,
    elements: usize,
    observer: &mut dyn FnMut(&FemModel, &TruthSample),
) -> Result<TruthRun, ParamError> {
    // The delay is an event here, not a grid point: the grid is the undelayed one (the horizon a
    // whole number of steps exactly).
    let undelayed = Instance {
        und: crate::params::Und {
            torque_delay_s: 0.0,
            ..inst.und
        },
        ..*inst
    };
    let (dt, steps, _, h_max) = grid(&undelayed, numerics, h_cap)?;
    let mut run = SampledRun::start(fem, lp, numerics, dt, steps, h_max);
    for step in 0..=steps {
        if !run.sample(step, fem, observer) || step == steps {
            break;
        }
        run.advance(step as f64 * dt);
    }
    Ok(TruthRun {
        metrics: run.metrics.finish(),
        trajectory: run.trajectory,
        dt,
        steps,
        elements,
        tol: numerics.truth_tol,
        max_substep: h_max,
        substeps: run.substeps,
        rejected: 0,
        rejected_clamp: 0,
        min_substep: run.min_substep,
        floor_accepts: 0,
    })
}

impl<'a> SampledRun<'a> {
    /// The run at rest at t = 0, nothing held yet.
    fn start(
        fem: &FemModel,
        lp: &'a Loop,
        numerics: &Numerics,
        dt: f64,
        steps: u32,
        h_max: f64,
    ) -> Self {
        let sys = System::new(fem);
        let dim = 2 * sys.n + 1;
        let (metric_grid, decimate) = sample_grid(&lp.inst, numerics, dt, steps);
        SampledRun {
            sys,
            lp,
            period: lp.inst.control.sample_period_s,
            delay: lp.inst.und.torque_delay_s,
            dt,
            h_max,
            slack: 1e-12 * dt,
            y: vec![0.0; dim],
            k: std::array::from_fn(|_| vec![0.0; dim]),
            held: Held {
                tau: 0.0,
                limited: false,
                f: 0.0,
                f_limited: false,
                integral: 0.0,
                last_cmd: 0.0,
                pending: VecDeque::new(),
                next_sample: 0,
                clamped: false,
                peaks: (0.0, 0.0),
            },
            metrics: TruthMetrics::new(metric_grid),
            trajectory: Vec::with_capacity((steps / decimate + 1) as usize),
            decimate,
            substeps: 0,
            min_substep: f64::INFINITY,
        }
    }

    /// Processes every event up to time `t` (and within the slack after it).
    fn process_events(&mut self, t: f64) {
        while self.held.next_event(self.period) <= t + self.slack {
            self.held
                .process(self.lp, &self.sys, &self.y, self.period, self.delay);
        }
    }

    /// The sample at grid point `step` (after the events there): metrics, observer, trajectory.
    /// False when it diverged.
    fn sample(
        &mut self,
        step: u32,
        fem: &FemModel,
        observer: &mut dyn FnMut(&FemModel, &TruthSample),
    ) -> bool {
        let t = step as f64 * self.dt;
        self.process_events(t);
        let env = &self.lp.inst.envelope;
        let (y, held) = (&self.y, &self.held);
        let sample = TruthSampleMetrics {
            n: step,
            t,
            e: y[0] - env.theta_d,
            rho: rho(env, t),
            w_tip: y[self.sys.tip],
            tau: held.tau,
            tau_left: held.tau,
            f: held.f,
            clamped: held.clamped,
            limited: held.limited,
            f_limited: held.f_limited,
        };
        self.held.clamped = false;
        if !self.metrics.push(&sample) {
            return false;
        }
        let (tau, f) = (self.held.tau, self.held.f);
        self.metrics
            .set_input_peaks(self.held.peaks.0, self.held.peaks.1);
        let y = &self.y;
        observer(fem, &TruthSample { t, y, tau, f });
        if step.is_multiple_of(self.decimate) {
            let row = [
                t,
                y[0],
                y[self.sys.n],
                sample.e,
                sample.rho,
                sample.w_tip,
                tau,
                f,
            ];
            self.trajectory.push(row);
        }
        true
    }

    /// Grid step `[t, t + dt]`, cut at every event inside it (those at its end are the next
    /// sample's), each piece by equal RK4 sub-steps of at most `h_max`.
    fn advance(&mut self, t: f64) {
        let end = t + self.dt;
        let mut s = t;
        loop {
            let ev = self.held.next_event(self.period);
            let target = if ev < end - self.slack { ev } else { end };
            let pieces = ((target - s) / self.h_max * (1.0 - 1e-12)).ceil().max(1.0);
            let h = (target - s) / pieces;
            if h > 0.0 {
                for i in 0..pieces as u64 {
                    let ti = s + i as f64 * h;
                    rk4(
                        &self.sys,
                        self.lp,
                        &mut self.y,
                        ti,
                        h,
                        &self.held,
                        &mut self.k,
                    );
                }
                self.substeps += pieces as u64;
                self.min_substep = self.min_substep.min(h);
            }
            s = target;
            if target >= end {
                return;
            }
            self.process_events(s);
        }
    }
}
