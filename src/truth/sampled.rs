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

use super::integrate::{grid, rhs, sample_grid, Loop, System, TruthRun, TruthSample};
use super::FemModel;
use crate::kernels::shared::control::tip_force;
use crate::kernels::shared::envelope::rho;
use crate::kernels::shared::metrics::{metrics_init, metrics_update, Sample};
use crate::metrics::{slot, Metrics};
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
        (self.f, self.f_limited) = lp.thrust(tip_force(&lp.law, lp.tip_velocity(sys, y)));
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
    let sys = System::new(fem);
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
    let period = inst.control.sample_period_s;
    let delay = inst.und.torque_delay_s;
    let n = sys.n;
    let mut y = vec![0.0; 2 * n + 1];
    let mut k = std::array::from_fn(|_| vec![0.0; y.len()]);
    let (cfg, decimate) = sample_grid(inst, numerics, dt, steps);
    let mut metrics = metrics_init::<f64>();
    let mut trajectory = Vec::with_capacity((steps / decimate + 1) as usize);
    let mut held = Held {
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
    };
    // Events within this fraction of the grid step of a grid point belong to the step ending there.
    let slack = 1e-12 * dt;
    let mut substeps = 0u64;
    let mut min_substep = f64::INFINITY;
    for step in 0..=steps {
        let t = step as f64 * dt;
        while held.next_event(period) <= t + slack {
            held.process(lp, &sys, &y, period, delay);
        }
        let e = y[0] - inst.envelope.theta_d;
        let sample = Sample {
            n: step,
            t,
            e,
            rho: rho(&inst.envelope, t),
            w_tip: y[sys.tip],
            tau: held.tau,
            tau_left: held.tau,
            f: held.f,
            clamped: held.clamped,
            limited: held.limited,
            f_limited: held.f_limited,
        };
        held.clamped = false;
        if !metrics_update(&mut metrics, &sample, &cfg) {
            break;
        }
        metrics[slot::TAU_MAX] = held.peaks.0;
        metrics[slot::F_MAX] = held.peaks.1;
        observer(
            fem,
            &TruthSample {
                t,
                y: &y,
                tau: held.tau,
                f: held.f,
            },
        );
        if step % decimate == 0 {
            let row = [t, y[0], y[n], e, sample.rho, sample.w_tip, held.tau, held.f];
            trajectory.push(row);
        }
        if step == steps {
            break;
        }
        // [t, t + dt], cut at every event inside it (those at its end are the next sample's).
        let end = t + dt;
        let mut s = t;
        loop {
            let ev = held.next_event(period);
            let target = if ev < end - slack { ev } else { end };
            let pieces = ((target - s) / h_max * (1.0 - 1e-12)).ceil().max(1.0);
            let h = (target - s) / pieces;
            if h > 0.0 {
                for i in 0..pieces as u64 {
                    rk4(&sys, lp, &mut y, s + i as f64 * h, h, &held, &mut k);
                }
                substeps += pieces as u64;
                min_substep = min_substep.min(h);
            }
            s = target;
            if target >= end {
                break;
            }
            while held.next_event(period) <= s + slack {
                held.process(lp, &sys, &y, period, delay);
            }
        }
    }
    Ok(TruthRun {
        metrics: Metrics::from_slots(&metrics),
        trajectory,
        dt,
        steps,
        elements,
        tol: numerics.truth_tol,
        max_substep: h_max,
        substeps,
        rejected: 0,
        rejected_clamp: 0,
        min_substep,
        floor_accepts: 0,
    })
}
