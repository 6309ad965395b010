//! The truth tier's continuous-time run (the law evaluated at every RK4 stage): the adaptive
//! sub-step loop of [`super::integrate`]'s module doc, in its steps. [`Plan`] fixes the grid and
//! the rules that apply; [`Run`] carries the state from sample to sample. Each grid step is a
//! loop of sub-step tries: its size ([`Run::substep_size`]), an RK4 pass with the FSAL stage
//! ([`Run::rk4_pass`]), iterated to a fixed point under a vanishing delay ([`Run::trial`]), the
//! error norm and the barrier rule ([`Run::judge`]), then a rejection ([`Run::reject`]) or the
//! acceptance ([`Run::accept`]: the delay lines, the next sub-step size).

use super::envelope::rho;
use super::integrate::{
    grid, rhs, sample_grid, History, Loop, Node, RecentHistory, System, TruthRun, TruthSample,
    MAX_SUBSTEPS, SUBSTEP_FLOOR_REL, VANISHING_ITERATIONS, VANISHING_SETTLED,
};
use super::metrics::{TruthMetrics, TruthSampleMetrics};
use super::FemModel;
use crate::params::{Instance, Numerics, ParamError};
use std::collections::VecDeque;

/// The fixed facts of one continuous-time run: its grid and which delay and barrier rules apply.
pub(super) struct Plan {
    /// Grid step, s, and number of grid steps.
    dt: f64,
    steps: u32,
    /// The delay in grid steps (`m`, 0 for none or a vanishing delay).
    delay_steps: usize,
    /// Sub-step cap and floor, s.
    pub(super) h_max: f64,
    h_floor: f64,
    /// Local error tolerance (`numerics.truth_tol`).
    tol: f64,
    /// Torque delay, s; whether there is one; whether it is vanishing (shorter than the grid
    /// step) or on the grid.
    delay: f64,
    delayed: bool,
    vanishing: bool,
    on_grid: bool,
    /// Time a vanishing delay's torque switches on, s (infinite otherwise).
    switch_time: f64,
    /// Whether the barrier rule applies (no delay, a barrier, no actuator limit).
    rule: bool,
    /// Whether a slew-rate limit makes the applied torque a state (the last entry of y).
    pub(super) rated: bool,
    /// Length of the state vector `[q, q_t, I (, tau_a)]`.
    dim: usize,
}

impl Plan {
    /// The plan of instance `inst` with sub-step cap `h_cap`, s, for the system `sys`.
    pub(super) fn new(
        inst: &Instance,
        numerics: &Numerics,
        h_cap: f64,
        sys: &System,
        lp: &Loop,
    ) -> Result<Self, ParamError> {
        let (dt, steps, delay_steps, h_max) = grid(inst, numerics, h_cap)?;
        let delay = inst.und.torque_delay_s;
        let delayed = delay > 0.0;
        // A delay shorter than the grid step: its own delay line, and a sub-step cut at the
        // switch-on.
        let vanishing = delayed && delay_steps == 0;
        let rated = inst.act.tau_rate_max_nm_s.is_finite();
        Ok(Plan {
            dt,
            steps,
            delay_steps,
            h_max,
            h_floor: h_max * SUBSTEP_FLOOR_REL,
            tol: numerics.truth_tol,
            delay,
            delayed,
            vanishing,
            on_grid: delayed && !vanishing,
            switch_time: if vanishing { delay } else { f64::INFINITY },
            // An actuator limit can let the law out of the envelope: no barrier rule then either.
            rule: !delayed && lp.law.has_barrier() && !inst.act.tau_limited(),
            rated,
            dim: 2 * sys.n + 1 + rated as usize,
        })
    }
}

/// One evaluation of the right-hand side: the applied torque and tip force and their flags.
#[derive(Debug, Clone, Copy)]
struct Eval {
    /// Applied torque, N m, and tip force, N.
    tau: f64,
    f: f64,
    /// Whether the barrier's clamp decided the command (the law at the stage state only).
    clamped: bool,
    /// Whether an actuator limit decided the torque, the thrusters' limit the tip force.
    limited: bool,
    f_limited: bool,
}

/// Where a stage's delayed torque comes from: the on-grid delay line, or a vanishing delay's (with
/// the current sub-step's provisional end, and whether its torque is still off).
#[derive(Clone, Copy)]
struct DelaySource<'h> {
    hist: &'h History,
    recent: &'h RecentHistory,
    end: Option<&'h Node>,
    pre_switch: bool,
}

/// The model a run integrates: the FEM system, the loop, the plan.
#[derive(Clone, Copy)]
struct Model<'a> {
    sys: &'a System,
    lp: &'a Loop,
    plan: &'a Plan,
}

impl Model<'_> {
    /// One stage at offset `off` of grid step `step` from state `yy`: the applied torque (the law
    /// at the stage state, or the delay line's), the tip force, and dy/dt into `out`.
    fn stage(&self, yy: &[f64], step: u32, off: f64, src: DelaySource, out: &mut [f64]) -> Eval {
        let (p, lp) = (self.plan, self.lp);
        let ts = step as f64 * p.dt + off;
        let (cmd, clamped) = if p.vanishing {
            if src.pre_switch {
                (0.0, false)
            } else {
                let q = (ts - p.delay).max(0.0);
                let x = src.recent.state_at(q, src.end);
                (lp.command_of(x[0], x[1], x[2], q).0, false)
            }
        } else if p.delayed {
            let past = step as i64 - p.delay_steps as i64;
            (src.hist.command(lp, past, off, p.dt), false)
        } else {
            lp.command(self.sys, yy, ts)
        };
        let (tau, limited, slew) = lp.actuate(cmd, yy);
        let (f, f_limited) = lp.thrust(lp.law.tip_force(lp.tip_velocity(self.sys, yy)));
        rhs(self.sys, lp, yy, ts, tau, f, out);
        if p.rated {
            out[p.dim - 1] = slew;
        }
        Eval {
            tau,
            f,
            clamped,
            limited,
            f_limited,
        }
    }
}

/// The size and kind of one sub-step try.
struct SubStep {
    /// Start offset in the grid step, length, and end offset, s.
    s: f64,
    hh: f64,
    end: f64,
    /// Whether it ends the grid step.
    last: bool,
    /// Whether a vanishing delay's torque is still off, and whether the sub-step is cut to end at
    /// its switch-on.
    pre: bool,
    cut: bool,
}

/// The outcome of one sub-step try.
struct Trial {
    /// The FSAL stage at its end.
    end: Eval,
    /// Whether any of the stages 2-4 was clamped, and whether all of them were.
    any234: bool,
    all234: bool,
    /// The error norm (infinite when a vanishing delay's fixed point did not settle, or NaN).
    err: f64,
}

/// Sub-step counts of a run.
struct Counts {
    substeps: u64,
    rejected: u64,
    rejected_clamp: u64,
    floor_accepts: u64,
    min_substep: f64,
}

/// The state of a continuous-time run between sub-steps.
struct Run<'a> {
    model: Model<'a>,
    /// State, next state, stage argument, and the five stages (`k[4]` the FSAL one).
    y: Vec<f64>,
    y_new: Vec<f64>,
    tmp: Vec<f64>,
    k: [Vec<f64>; 5],
    hist: History,
    recent: RecentHistory,
    /// The evaluation of the first stage `k[0]` (the last stage of the sub-step before).
    first: Eval,
    /// The applied torque's left limit at the current sample, N m.
    tau_left: f64,
    /// Whether an accepted sub-step of the current grid step had a clamped stage.
    clamped_in_step: bool,
    /// Whether a vanishing delay's torque has switched on.
    switched: bool,
    /// The next sub-step size, s.
    h: f64,
    counts: Counts,
    metrics: TruthMetrics,
    trajectory: Vec<[f64; 8]>,
    /// Trajectory decimation (every `decimate`-th sample).
    decimate: u32,
}

/// Runs a continuous-time instance on the truth tier (called by `simulate_truth_observed`).
pub(super) fn simulate_continuous(
    fem: &FemModel,
    sys: &System,
    lp: &Loop,
    plan: &Plan,
    numerics: &Numerics,
    elements: usize,
    observer: &mut dyn FnMut(&FemModel, &TruthSample),
) -> TruthRunResult {
    let mut run = Run::start(Model { sys, lp, plan }, numerics);
    for step in 0..=plan.steps {
        if !run.sample(step, fem, observer) || step == plan.steps {
            break;
        }
        run.grid_step(step)?;
    }
    Ok(run.finish(elements))
}

/// A truth run or the parameter that refused it.
type TruthRunResult = Result<TruthRun, ParamError>;

impl<'a> Run<'a> {
    /// The run at rest at t = 0 (`theta = 0`, undeformed: all zero), with its first stage.
    fn start(model: Model<'a>, numerics: &Numerics) -> Self {
        let p = model.plan;
        let (metric_grid, decimate) = sample_grid(&model.lp.inst, numerics, p.dt, p.steps);
        let zeros = || vec![0.0; p.dim];
        let mut run = Run {
            model,
            y: zeros(),
            y_new: zeros(),
            tmp: zeros(),
            k: std::array::from_fn(|_| zeros()),
            hist: History {
                nodes: VecDeque::new(),
            },
            recent: RecentHistory {
                nodes: VecDeque::new(),
            },
            first: Eval {
                tau: 0.0,
                f: 0.0,
                clamped: false,
                limited: false,
                f_limited: false,
            },
            tau_left: 0.0,
            clamped_in_step: false,
            switched: false,
            h: p.h_max,
            counts: Counts {
                substeps: 0,
                rejected: 0,
                rejected_clamp: 0,
                floor_accepts: 0,
                min_substep: f64::INFINITY,
            },
            metrics: TruthMetrics::new(metric_grid),
            trajectory: Vec::with_capacity((p.steps / decimate + 1) as usize),
            decimate,
        };
        // Later first stages are the last stage of the sub-step before (FSAL).
        run.first = run.stage_at_y(0, 0.0, true);
        if p.vanishing {
            let k1 = &run.k[0];
            run.recent.push(model.sys, 0.0, &run.y, k1, k1);
        }
        run.tau_left = run.first.tau;
        run
    }

    /// Evaluates the first stage `k[0]` at the current state, offset `off` of grid step `step`.
    fn stage_at_y(&mut self, step: u32, off: f64, pre_switch: bool) -> Eval {
        let src = DelaySource {
            hist: &self.hist,
            recent: &self.recent,
            end: None,
            pre_switch,
        };
        self.model.stage(&self.y, step, off, src, &mut self.k[0])
    }

    /// The sample at grid point `step`: metrics, observer, trajectory. False when it diverged.
    fn sample(
        &mut self,
        step: u32,
        fem: &FemModel,
        observer: &mut dyn FnMut(&FemModel, &TruthSample),
    ) -> bool {
        let Model { sys, lp, plan: p } = self.model;
        let t = step as f64 * p.dt;
        if p.on_grid && step as usize == p.delay_steps && step > 0 {
            // The delayed torque switches on here: the first stage takes its right limit cmd(0).
            let e = self.stage_at_y(step, 0.0, false);
            self.first = Eval {
                clamped: self.first.clamped,
                ..e
            };
        }
        // Without delay the command of the first stage is the law at this state; with a delay
        // the clamp flag is the law's at this state (the command entering the delay line).
        let clamped = if p.delayed {
            lp.command(sys, &self.y, t).1
        } else {
            self.first.clamped || self.clamped_in_step
        };
        let inst = &lp.inst;
        let sample = TruthSampleMetrics {
            n: step,
            t,
            e: self.y[0] - inst.envelope.theta_d,
            rho: rho(&inst.envelope, t),
            w_tip: self.y[sys.tip],
            tau: self.first.tau,
            tau_left: self.tau_left,
            f: self.first.f,
            clamped,
            limited: self.first.limited,
            f_limited: self.first.f_limited,
        };
        if !self.metrics.push(&sample) {
            return false;
        }
        // A saturated torque peaks at the limit (the peak's parabola may overshoot a flat top).
        self.metrics
            .cap_input_peaks(inst.act.tau_max_nm, inst.act.f_max_n);
        let (tau, f) = (self.first.tau, self.first.f);
        let y = &self.y;
        observer(fem, &TruthSample { t, y, tau, f });
        if step.is_multiple_of(self.decimate) {
            let (e, r, w) = (sample.e, sample.rho, sample.w_tip);
            self.trajectory.push([t, y[0], y[sys.n], e, r, w, tau, f]);
        }
        true
    }

    /// Grid step `[t_n, t_n + dt]` by adaptive sub-steps.
    fn grid_step(&mut self, step: u32) -> Result<(), ParamError> {
        let Model { sys, plan: p, .. } = self.model;
        if p.on_grid {
            self.hist.prune(step as i64 - p.delay_steps as i64);
            let k1 = &self.k[0];
            self.hist.push(sys, step as i64, 0.0, &self.y, k1, k1);
        }
        self.clamped_in_step = false;
        let mut s = 0.0;
        loop {
            self.switch_on_early(step, s);
            let sub = self.substep_size(step, s);
            let trial = self.trial(step, &sub);
            let (ok, clamp_hit) = self.judge(&trial);
            if !ok && sub.hh > p.h_floor {
                self.reject(&sub, &trial, clamp_hit, step as f64 * p.dt + s)?;
                continue;
            }
            self.accept(step, &sub, &trial, ok);
            if sub.last || !trial.err.is_finite() {
                // (A non-finite state, accepted at the floor, ends the grid step: its sample
                // flags the divergence.)
                return Ok(());
            }
            s = sub.end;
        }
    }

    /// A vanishing delay's switch-on closer than the floor sub-step is taken where this sub-step
    /// starts (its error, the torque over less than the floor, is far below the tolerance).
    fn switch_on_early(&mut self, step: u32, s: f64) {
        let Model { sys, plan: p, .. } = self.model;
        let t = step as f64 * p.dt + s;
        if !(p.vanishing && !self.switched && p.switch_time - t <= p.h_floor) {
            return;
        }
        self.switched = true;
        let e = self.stage_at_y(step, s, false);
        self.first = Eval {
            tau: e.tau,
            clamped: e.clamped,
            ..self.first
        };
        self.metrics.raise_torque_peak(self.first.tau.abs());
        let node = self
            .recent
            .nodes
            .back_mut()
            .expect("the delay line starts with t = 0");
        node.d_right = History::pick(sys, &self.k[0]);
    }

    /// The next sub-step from offset `s`: `h`, the rest of the grid step when `h` reaches it, half
    /// the rest when less than `2 h` is left (no sliver), cut at a vanishing delay's switch-on.
    fn substep_size(&self, step: u32, s: f64) -> SubStep {
        let p = self.model.plan;
        let (t, h) = (step as f64 * p.dt, self.h);
        let rem = p.dt - s;
        let (mut hh, mut last) = if h >= rem * (1.0 - 1e-12) {
            (rem, true)
        } else if 2.0 * h > rem {
            (0.5 * rem, false)
        } else {
            (h, false)
        };
        let pre = p.vanishing && !self.switched;
        let cut = pre && t + s + hh >= p.switch_time - 1e-12 * p.dt;
        if cut {
            hh = (p.switch_time - (t + s)).max(0.0);
            last = hh >= rem * (1.0 - 1e-12);
        }
        let end = if last { p.dt } else { s + hh };
        SubStep {
            s,
            hh,
            end,
            last,
            pre,
            cut,
        }
    }

    /// One RK4 pass over the sub-step with its FSAL stage `k[4]` at the end (the delayed torque
    /// from `src`): the end stage and whether stages 2-4 were clamped (any, all).
    fn rk4_pass(
        &mut self,
        step: u32,
        sub: &SubStep,
        end_node: Option<&Node>,
    ) -> (Eval, bool, bool) {
        let Run {
            model,
            y,
            y_new,
            tmp,
            k,
            hist,
            recent,
            ..
        } = self;
        let src = DelaySource {
            hist,
            recent,
            end: end_node,
            pre_switch: sub.pre,
        };
        let (s, hh, end) = (sub.s, sub.hh, sub.end);
        let [k1, k2, k3, k4, k5] = k;
        for i in 0..y.len() {
            tmp[i] = y[i] + 0.5 * hh * k1[i];
        }
        let c2 = model.stage(tmp, step, s + 0.5 * hh, src, k2).clamped;
        for i in 0..y.len() {
            tmp[i] = y[i] + 0.5 * hh * k2[i];
        }
        let c3 = model.stage(tmp, step, s + 0.5 * hh, src, k3).clamped;
        for i in 0..y.len() {
            tmp[i] = y[i] + hh * k3[i];
        }
        let c4 = model.stage(tmp, step, end, src, k4).clamped;
        for i in 0..y.len() {
            y_new[i] = y[i] + hh / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        let e5 = model.stage(y_new, step, end, src, k5);
        (e5, c2 || c3 || c4, c2 && c3 && c4)
    }

    /// The sub-step try: one RK4 pass, or under a vanishing delay shorter than the sub-step (the
    /// stages read its own interior) passes iterated from the explicit Euler guess of its end to a
    /// fixed point; then the error norm.
    fn trial(&mut self, step: u32, sub: &SubStep) -> Trial {
        let Model { sys, plan: p, .. } = self.model;
        let hh = sub.hh;
        let iterate = p.vanishing && !sub.pre && hh > p.delay;
        if !iterate {
            let (end, any234, all234) = self.rk4_pass(step, sub, None);
            let err = self.error_norm(hh, true);
            return Trial {
                end,
                any234,
                all234,
                err,
            };
        }
        for i in 0..p.dim {
            self.y_new[i] = self.y[i] + hh * self.k[0][i];
        }
        let d0 = History::pick(sys, &self.k[0]);
        let mut prov = Node {
            k: 0,
            off: step as f64 * p.dt + sub.end,
            v: History::pick(sys, &self.y_new),
            d_left: d0,
            d_right: d0,
        };
        let mut fixed_point = false;
        let mut pass = (self.first, false, false);
        for _ in 0..VANISHING_ITERATIONS {
            pass = self.rk4_pass(step, sub, Some(&prov));
            let (v, d) = (
                History::pick(sys, &self.y_new),
                History::pick(sys, &self.k[4]),
            );
            let moved = (0..3)
                .map(|i| {
                    let scale = p.tol * (1.0 + v[i].abs());
                    ((v[i] - prov.v[i]).abs() + hh * (d[i] - prov.d_left[i]).abs()) / scale
                })
                .fold(0.0, f64::max);
            (prov.v, prov.d_left, prov.d_right) = (v, d, d);
            if moved <= VANISHING_SETTLED {
                fixed_point = true;
                break;
            }
        }
        let (end, any234, all234) = pass;
        Trial {
            end,
            any234,
            all234,
            err: self.error_norm(hh, fixed_point),
        }
    }

    /// The error norm of the module doc, `max_i |h/6 (k4 - k5)_i| / (tol (1 + max |y_i|))`
    /// (infinite when a fixed point did not settle or a component is NaN).
    fn error_norm(&self, hh: f64, fixed_point: bool) -> f64 {
        let tol = self.model.plan.tol;
        let (k4, k5) = (&self.k[3], &self.k[4]);
        let mut err: f64 = if fixed_point { 0.0 } else { f64::INFINITY };
        for i in 0..self.y.len() {
            let sc = tol * (1.0 + self.y[i].abs().max(self.y_new[i].abs()));
            let ei = (hh / 6.0 * (k4[i] - k5[i])).abs() / sc;
            err = if ei.is_nan() {
                f64::INFINITY
            } else {
                err.max(ei)
            };
        }
        err
    }

    /// Whether the try is accepted on its error and the barrier rule (all five evaluations on the
    /// same side of the clamp), and whether the barrier rule refused it.
    fn judge(&self, trial: &Trial) -> (bool, bool) {
        let rule = self.model.plan.rule;
        let clamped1 = self.first.clamped;
        let stage_clamped = trial.any234 || trial.end.clamped;
        let clamp_hit =
            rule && (clamped1 || stage_clamped) && !(clamped1 && trial.all234 && trial.end.clamped);
        (!clamp_hit && trial.err <= 1.0, clamp_hit)
    }

    /// A rejected try at offset time `t`, s: the next, smaller, sub-step size (halved by the
    /// barrier rule); an error once the run needs more sub-steps than [`MAX_SUBSTEPS`].
    fn reject(
        &mut self,
        sub: &SubStep,
        trial: &Trial,
        clamp_hit: bool,
        t: f64,
    ) -> Result<(), ParamError> {
        let p = self.model.plan;
        let c = &mut self.counts;
        c.rejected += 1;
        let h = if clamp_hit {
            c.rejected_clamp += 1;
            0.5 * sub.hh
        } else {
            sub.hh * (0.9 * trial.err.powf(-0.25)).max(0.2)
        };
        self.h = h.max(p.h_floor);
        if (c.substeps + c.rejected) as f64 > MAX_SUBSTEPS {
            return Err(ParamError {
                field: "numerics.truth_tol".to_string(),
                value: p.tol,
                why: format!(
                    "the truth run needed more than {MAX_SUBSTEPS:e} sub-steps (stopped at t = {t:.6} s)"
                ),
            });
        }
        Ok(())
    }

    /// Accepts the try (`ok`: on its merits, else at the floor): the state moves on, the delay
    /// lines grow, the next sub-step size follows the error.
    fn accept(&mut self, step: u32, sub: &SubStep, trial: &Trial, ok: bool) {
        let c = &mut self.counts;
        if !ok {
            c.floor_accepts += 1;
        }
        c.substeps += 1;
        c.min_substep = c.min_substep.min(sub.hh);
        self.clamped_in_step |= trial.any234 || trial.end.clamped;
        std::mem::swap(&mut self.y, &mut self.y_new);
        self.k.swap(0, 4);
        self.tau_left = trial.end.tau;
        self.first = trial.end;
        self.extend_delay_lines(step, sub);
        self.next_size(sub.hh, trial.err, ok);
    }

    /// The accepted sub-step end joins the delay line; at a vanishing delay's switch-on the next
    /// first stage takes the right limit, the law at t = 0.
    fn extend_delay_lines(&mut self, step: u32, sub: &SubStep) {
        let Model { sys, plan: p, .. } = self.model;
        if p.on_grid {
            let k1 = &self.k[0];
            self.hist.push(sys, step as i64, sub.end, &self.y, k1, k1);
        }
        if !p.vanishing {
            return;
        }
        let t_end = step as f64 * p.dt + sub.end;
        if sub.cut {
            let k_left = self.k[0].clone();
            self.switched = true;
            self.first = self.stage_at_y(step, sub.end, false);
            // The torque peak counts the switch-on value, which no sample holds.
            self.metrics.raise_torque_peak(self.first.tau.abs());
            self.recent.push(sys, t_end, &self.y, &k_left, &self.k[0]);
        } else {
            let k1 = &self.k[0];
            self.recent.push(sys, t_end, &self.y, k1, k1);
        }
        self.recent.prune(t_end - p.delay);
    }

    /// The next sub-step size after an accepted one of `hh` with error `err`: `hh` times
    /// `min(4, 0.9 err^(-1/4))` (`hh` itself after a floor acceptance); a cut last sub-step does
    /// not shrink it.
    fn next_size(&mut self, hh: f64, err: f64, ok: bool) {
        let p = self.model.plan;
        let fac = if err > 0.0 {
            (0.9 * err.powf(-0.25)).min(4.0)
        } else {
            4.0
        };
        let proposed = if ok { hh * fac } else { hh };
        self.h = if hh < self.h && fac >= 1.0 {
            self.h.max(proposed)
        } else {
            proposed
        }
        .clamp(p.h_floor, p.h_max);
    }

    /// The finished run.
    fn finish(self, elements: usize) -> TruthRun {
        let p = self.model.plan;
        let c = self.counts;
        TruthRun {
            metrics: self.metrics.finish(),
            trajectory: self.trajectory,
            dt: p.dt,
            steps: p.steps,
            elements,
            tol: p.tol,
            max_substep: p.h_max,
            substeps: c.substeps,
            rejected: c.rejected,
            rejected_clamp: c.rejected_clamp,
            min_substep: c.min_substep,
            floor_accepts: c.floor_accepts,
        }
    }
}
