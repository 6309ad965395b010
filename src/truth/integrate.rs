//! The truth tier's integrator: classical RK4 on the Hermite FEM model
//! `M q'' + K q = b_tau tau + b_f f`, with the PID integral `I' = e_m` as one more state.
//!
//! The control is evaluated at every stage from the stage state and the stage time (continuous-time
//! control, no sample-and-hold), so the scheme keeps its fourth order. A torque delay `d` is put on
//! the grid (`dt = d / m`): the delayed command is then needed at past step points and past
//! midpoints only; midpoint commands come from the cubic Hermite interpolant of the accepted states
//! (fourth-order accurate, like RK4 itself).
//!
//! The step is a small fraction of the FEM model's highest frequency ([`TRUTH_OMEGA_DT`]), so even
//! the stiff top of the FEM spectrum is resolved; `tests/truth.rs` shows that halving it changes
//! the metrics by less than 1e-6 relative.

use super::fem::FemModel;
use crate::control::{tip_force, torque_cmd, AffineLaw};
use crate::envelope::rho;
use crate::metrics::{metrics_init, metrics_update, MetricConfig, Metrics, Sample, DIVERGED_TIP_PER_L};
use crate::noise::{noise_key, random_noise_at};
use crate::params::{Instance, Numerics, ParamError};
use nalgebra::DMatrix;

/// Default `omega_max * dt` of the truth step. RK4's stability limit is 2.8; at 0.25 even the top
/// FEM modes, which carry the tip-force peaks, are resolved well enough that halving the step
/// changes every metric by < 1e-6 relative (at 0.5, `f_max_n` still moved by 5e-6).
pub const TRUTH_OMEGA_DT: f64 = 0.25;

/// Default number of Hermite elements of the truth tier (frequencies of the first five modes
/// converged to < 1e-7 relative; see `tests/frequencies.rs`).
pub const TRUTH_ELEMENTS: usize = 8;

/// One truth run.
#[derive(Debug, Clone)]
pub struct TruthRun {
    pub metrics: Metrics,
    /// Decimated samples: [`crate::scheme::layout::TRAJ_COLUMNS`].
    pub trajectory: Vec<[f64; 8]>,
    /// Step, s, and number of steps.
    pub dt: f64,
    pub steps: u32,
    pub elements: usize,
}

/// Settings of the truth integrator.
#[derive(Debug, Clone, Copy)]
pub struct TruthOptions {
    /// Hermite elements.
    pub elements: usize,
    /// `omega_max dt` target; the step is `TRUTH_OMEGA_DT / omega_max` unless `numerics.dt` is smaller.
    pub omega_dt: f64,
}

impl Default for TruthOptions {
    fn default() -> Self {
        Self { elements: TRUTH_ELEMENTS, omega_dt: TRUTH_OMEGA_DT }
    }
}

/// The dense first-order system, precomputed.
struct System {
    n: usize,
    /// -M^-1 K, row-major n x n.
    neg_minv_k: Vec<f64>,
    minv_btau: Vec<f64>,
    minv_bf: Vec<f64>,
    tip: usize,
    l_plus_r: f64,
}

impl System {
    fn new(fem: &FemModel) -> Self {
        let n = fem.dofs();
        let minv = fem.mass.clone().cholesky().expect("FEM mass matrix is SPD").inverse();
        let a: DMatrix<f64> = -(&minv * &fem.stiffness);
        let mut neg_minv_k = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                neg_minv_k[i * n + j] = a[(i, j)];
            }
        }
        Self {
            n,
            neg_minv_k,
            minv_btau: (&minv * &fem.b_tau).iter().copied().collect(),
            minv_bf: (&minv * &fem.b_f).iter().copied().collect(),
            tip: fem.tip_w_index(),
            l_plus_r: fem.plant.l + fem.plant.r,
        }
    }
}

/// Controller-side quantities of one instance.
struct Loop {
    law: AffineLaw,
    inst: Instance,
    delta: f64,
    key: u32,
}

impl Loop {
    fn noise(&self, t: f64) -> f64 {
        let nz = &self.inst.und.noise;
        nz.sine_amp * (nz.sine_freq * t).sin() + random_noise_at(self.key, t, nz.random_interval_s, nz.random_std)
    }
    /// Commanded torque at time t from the state y = [q, qd, I]; and whether it was clamped.
    fn command(&self, sys: &System, y: &[f64], t: f64) -> (f64, bool) {
        let e = y[0] - self.inst.envelope.theta_d;
        let e_m = e + self.noise(t);
        torque_cmd(&self.law, e_m, y[sys.n], rho(&self.inst.envelope, t), y[2 * sys.n], self.delta)
    }
    fn tip_velocity(&self, sys: &System, y: &[f64]) -> f64 {
        sys.l_plus_r * y[sys.n] + y[sys.n + sys.tip]
    }
}

/// dy/dt for applied torque `tau` and tip force `f`; writes into `out`.
fn rhs(sys: &System, lp: &Loop, y: &[f64], t: f64, tau: f64, f: f64, out: &mut [f64]) {
    let n = sys.n;
    out[..n].copy_from_slice(&y[n..2 * n]);
    for i in 0..n {
        let row = &sys.neg_minv_k[i * n..(i + 1) * n];
        let mut acc = sys.minv_btau[i] * tau + sys.minv_bf[i] * f;
        for j in 0..n {
            acc += row[j] * y[j];
        }
        out[n + i] = acc;
    }
    out[2 * n] = y[0] - lp.inst.envelope.theta_d + lp.noise(t);
}

/// One accepted sample of a truth run, for checks: time, the state `y = [q, q', I]`, the applied
/// torque and the tip force.
pub struct TruthSample<'a> {
    pub t: f64,
    pub y: &'a [f64],
    pub tau: f64,
    pub f: f64,
}

/// Runs one instance on the truth tier. `instance_id` seeds the random noise as on every backend.
pub fn simulate_truth(
    inst: &Instance,
    numerics: &Numerics,
    opts: &TruthOptions,
    instance_id: u32,
) -> Result<TruthRun, ParamError> {
    simulate_truth_observed(inst, numerics, opts, instance_id, &mut |_: &FemModel, _: &TruthSample| {})
}

/// [`simulate_truth`] with an observer called at every sample (balance-law tests use it).
pub fn simulate_truth_observed(
    inst: &Instance,
    numerics: &Numerics,
    opts: &TruthOptions,
    instance_id: u32,
    observer: &mut dyn FnMut(&FemModel, &TruthSample),
) -> Result<TruthRun, ParamError> {
    inst.validate()?;
    numerics.validate()?;
    let fem = FemModel::assemble(&inst.plant, opts.elements);
    let sys = System::new(&fem);
    let lp = Loop {
        law: AffineLaw::from(&inst.law),
        inst: *inst,
        delta: numerics.clamp_delta,
        key: noise_key(inst.und.noise.seed, instance_id),
    };
    // The step: resolve the top FEM mode; land on the delay grid and on the horizon.
    let mut dt_max = opts.omega_dt / fem.max_frequency();
    if let Some(dt) = numerics.dt {
        dt_max = dt_max.min(dt);
    }
    let horizon = numerics.horizon_s;
    let delay = inst.und.torque_delay_s;
    let (dt, steps, delay_steps) = if delay > 0.0 {
        let m = (delay / dt_max - 1e-9).ceil().max(1.0);
        let dt = delay / m;
        (dt, (horizon / dt).round().max(1.0) as u32, m as usize)
    } else {
        let steps = (horizon / dt_max - 1e-9).ceil().max(1.0);
        (horizon / steps, steps as u32, 0)
    };
    let n = sys.n;
    let dim = 2 * n + 1;
    let mut y = vec![0.0; dim];
    // theta = 0 at rest and undeformed: all zero.
    let cfg = MetricConfig {
        dt,
        last_step: steps,
        residual_start: (0.8 * steps as f64).ceil() as u32,
        settle_tol: numerics.settle_tol_rad,
        theta_d: inst.envelope.theta_d,
        tip_bound: DIVERGED_TIP_PER_L * inst.plant.l,
    };
    let decimate = ((numerics.sample_interval_s / dt).round() as u32).max(1);
    let mut metrics = metrics_init::<f64>();
    let mut trajectory = Vec::with_capacity((steps / decimate + 1) as usize);
    // Delay line on the half-step grid: hist[2k] = cmd(t_k), hist[2k + 1] = cmd(t_k + dt/2).
    let mut hist: Vec<f64> = Vec::new();
    let delayed = |hist: &Vec<f64>, idx: isize| if idx < 0 { 0.0 } else { hist[idx as usize] };
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
    let mut tmp = vec![0.0; dim];
    let mut y_prev = vec![0.0; dim];
    let mut k1_prev = vec![0.0; dim];
    let mut mid = vec![0.0; dim];
    for step in 0..=steps {
        let t = step as f64 * dt;
        // Stage 1 at t_n (also the sample of the metrics).
        let (cmd, clamped) = lp.command(&sys, &y, t);
        let tau = if delay > 0.0 { delayed(&hist, 2 * (step as isize - delay_steps as isize)) } else { cmd };
        let f = tip_force(&lp.law, lp.tip_velocity(&sys, &y));
        rhs(&sys, &lp, &y, t, tau, f, &mut k1);
        if delay > 0.0 {
            // Complete the delay line: the midpoint of the previous step from the Hermite interpolant.
            if step > 0 {
                // The interpolant of the step ending here needs the left-limit derivative: at the
                // switch-on (t = delay) the acceleration jumps, so it is recomputed with tau = 0.
                let f_end: &[f64] = if step as usize == delay_steps {
                    rhs(&sys, &lp, &y, t, 0.0, f, &mut tmp);
                    &tmp
                } else {
                    &k1
                };
                for i in 0..dim {
                    mid[i] = 0.5 * (y_prev[i] + y[i]) + dt / 8.0 * (k1_prev[i] - f_end[i]);
                }
                let (cmd_mid, _) = lp.command(&sys, &mid, t - 0.5 * dt);
                hist.push(cmd_mid);
            }
            hist.push(cmd);
        }
        let e = y[0] - inst.envelope.theta_d;
        let w_tip = y[sys.tip];
        // Left limit of the applied torque: 0 where the delayed torque switches on.
        let tau_left = if delay > 0.0 && step as usize == delay_steps { 0.0 } else { tau };
        let sample = Sample { n: step, t, e, rho: rho(&inst.envelope, t), w_tip, tau, tau_left, f, clamped };
        if !metrics_update(&mut metrics, &sample, &cfg) {
            break;
        }
        observer(&fem, &TruthSample { t, y: &y, tau, f });
        if step % decimate == 0 {
            trajectory.push([t, y[0], y[n], e, sample.rho, w_tip, tau, f]);
        }
        if step == steps {
            break;
        }
        // Stages 2-4.
        let stage = |yy: &[f64], ts: f64, half_index: isize, out: &mut [f64], hist: &Vec<f64>| {
            let tau_s = if delay > 0.0 { delayed(hist, half_index) } else { lp.command(&sys, yy, ts).0 };
            let f_s = tip_force(&lp.law, lp.tip_velocity(&sys, yy));
            rhs(&sys, &lp, yy, ts, tau_s, f_s, out);
        };
        let base = 2 * (step as isize - delay_steps as isize);
        for i in 0..dim {
            tmp[i] = y[i] + 0.5 * dt * k1[i];
        }
        stage(&tmp, t + 0.5 * dt, base + 1, &mut k2, &hist);
        for i in 0..dim {
            tmp[i] = y[i] + 0.5 * dt * k2[i];
        }
        stage(&tmp, t + 0.5 * dt, base + 1, &mut k3, &hist);
        for i in 0..dim {
            tmp[i] = y[i] + dt * k3[i];
        }
        // The delayed torque jumps from 0 to cmd(0) at t = delay, a step point: the step that ends
        // there must see the left limit (0) at its end, not cmd(0), or RK4 drops to first order.
        let end_index = if base + 2 <= 0 { -1 } else { base + 2 };
        stage(&tmp, t + dt, end_index, &mut k4, &hist);
        y_prev.copy_from_slice(&y);
        k1_prev.copy_from_slice(&k1);
        for i in 0..dim {
            y[i] += dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
    }
    Ok(TruthRun { metrics: Metrics::from_slots(&metrics), trajectory, dt, steps, elements: opts.elements })
}
