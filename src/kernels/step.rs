//! CPU mirror of `shaders/step.wgsl`: one instance, the same functions in the same order
//! (`time_functions` in `shared/prelude.rs`, `measured_noise`, `elastic_forces`, `evaluate`, `advance`, `run_steps`),
//! generic over the precision.
//!
//! The GPU kernel loads an instance's state from struct-of-arrays buffers into private memory,
//! runs `run_steps` for one chunk, and stores it back; the mirror keeps the same state in an
//! [`InstanceState`].

use super::shared::control::torque_rest;
use super::shared::metrics::{metrics_update, MetricConfig, Sample};
use super::shared::noise::random_noise;
pub use super::shared::prelude::{advance_time_functions, time_functions};
use crate::metrics::slot;
use crate::real::Real;
use crate::scheme::layout::{p, s, u, NO_TRAJECTORY, TRAJ_COLUMNS};
use crate::scheme::prepare::BatchSetup;

/// Largest N the kernels support (private arrays are sized by it).
pub const MAX_NODES: usize = 64;

pub use crate::scheme::batch::InstanceState;

/// What one evaluation at `t_n` produces: the sample and the accelerations for the kicks.
#[derive(Debug, Clone, Copy)]
pub struct Evaluated<R> {
    /// Sample time t_n = n dt, s.
    pub t: R,
    /// Envelope rho(t_n), rad.
    pub rho: R,
    /// Measured error (noise included), rad.
    pub e_m: R,
    /// e_t at t_n, rad/s.
    pub edot: R,
    /// Applied torque, N m (right limit at t_n); commanded torque (what enters the delay line),
    /// N m; tip force, N.
    pub tau: R,
    /// Applied torque seen by the half-kick arriving at t_n (differs from `tau` only at the
    /// delayed torque's switch-on), N m.
    pub tau_left: R,
    /// Commanded torque at t_n (what enters the delay line), N m.
    pub tau_cmd: R,
    /// Tip boundary force `-k_tip u_tip`, N.
    pub f: R,
    /// Whether the controller's barrier clamp was active at t_n.
    pub clamped: bool,
    /// theta_tt (right limit), rad/s^2.
    pub theta_dd: R,
    /// w_j_tt (right limit), j = 1..=N at index j - 1, m/s^2.
    pub w_dd: [R; MAX_NODES],
    /// w_j_t at t_n, m/s.
    pub v: [R; MAX_NODES],
}

/// Sensor noise on the angle at step n, rad.
#[inline]
pub fn measured_noise<R: Real>(pr: &[R], ur: &[u32], sine: R, n: u32) -> R {
    let mut noise = sine;
    if ur[u::RANDOM_ON] != 0 {
        let spk = ur[u::STEPS_PER_KNOT];
        let frac = R::from_f64((n % spk) as f64) * pr[p::INV_STEPS_PER_KNOT];
        noise = noise + random_noise(ur[u::NOISE_KEY], n / spk, frac, pr[p::RANDOM_SCALE]);
    }
    noise
}

/// Internal nodal forces `F_j = -dV/dw_j` (index j - 1), N, and the hub moment
/// `G = -sum_j (x_j + r) F_j`, N m.
#[inline]
pub fn elastic_forces<R: Real>(pr: &[R], w: &[R], nodes: usize, force: &mut [R; MAX_NODES]) -> R {
    let inv_h2 = pr[p::INV_H2];
    // kappa_i, i = 0..N-1; kappa_N = kappa_{N+1} = 0 (free end). kappa_0 uses the ghost w_{-1} = w_1.
    let mut kappa = [R::zero(); MAX_NODES + 2];
    kappa[0] = R::from_f64(2.0) * w[0] * inv_h2;
    for i in 1..nodes {
        let w_prev = if i == 1 { R::zero() } else { w[i - 2] };
        kappa[i] = (w[i] - R::from_f64(2.0) * w[i - 1] + w_prev) * inv_h2;
    }
    let scale = pr[p::EI2_OVER_H];
    let h = pr[p::H];
    let r = pr[p::R_HUB];
    let mut moment = R::zero();
    for j in 1..=nodes {
        let fj = -(scale * (kappa[j - 1] - R::from_f64(2.0) * kappa[j] + kappa[j + 1]));
        force[j - 1] = fj;
        let arm = R::from_f64(j as f64) * h + r;
        moment = moment - arm * fj;
    }
    moment
}

/// Delayed-torque contribution of past commands, N m: `(1 - phi) cmd[n - m] + phi cmd[n - m - 1]`
/// for the part that lies strictly in the past (the current command enters through `c_cur`).
#[inline]
pub fn delayed_torque<R: Real>(pr: &[R], ur: &[u32], ring: &[R], n: u32) -> R {
    if ur[u::DELAY_ON] == 0 {
        return R::zero();
    }
    let slots = ring.len() as u32;
    let m = ur[u::DELAY_M];
    let phi = pr[p::DELAY_PHI];
    let mut tau = R::zero();
    if m >= 1 && n >= m {
        tau = tau + (R::one() - phi) * ring[((n - m) % slots) as usize];
    }
    if n > m {
        tau = tau + phi * ring[((n - m - 1) % slots) as usize];
    }
    tau
}

/// Evaluates the system at `t_n` from positions `q_n` and the stored velocities (v_0 at n = 0,
/// v_{n-1/2} after): the control with its rate terms solved implicitly, the accelerations, v_n.
pub fn evaluate<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut InstanceState<R>,
    setup: &BatchSetup,
    n: u32,
) -> Evaluated<R> {
    let nodes = setup.nodes;
    let half_dt = pr[p::HALF_DT];
    let x = &st.state;
    let t = R::from_f64(n as f64) * pr[p::DT];
    let (rho, sine) = time_functions(pr, x, n);
    let e_m = x[s::E] + measured_noise(pr, ur, sine, n);
    let mut integral = x[s::INTEGRAL];
    if n > 0 {
        integral = integral + half_dt * (x[s::EM_PREV] + e_m);
    }
    let w = &x[s::W0..s::W0 + nodes];
    let v_stored = &x[s::W0 + nodes..s::W0 + 2 * nodes];
    let mut force = [R::zero(); MAX_NODES];
    let moment = elastic_forces(pr, w, nodes, &mut force);
    let rest = torque_rest(
        pr[p::K_P],
        pr[p::K_B],
        pr[p::K_I],
        e_m,
        rho,
        integral,
        pr[p::CLAMP_DELTA],
    );
    let tau_past = delayed_torque(pr, ur, &st.ring, n);
    // The delayed torque jumps from 0 to cmd(0) at t = delay. When that falls on this sample
    // (integer m, phi = 0), the half-kick arriving here sees the left limit (0) and the one leaving
    // sees the right limit; one value for both would be an O(dt) impulse (first order).
    let switch_on = ur[u::DELAY_ON] != 0 && n == ur[u::DELAY_M] && pr[p::DELAY_PHI] == R::zero();
    let tau_past_left = if switch_on { R::zero() } else { tau_past };
    let c_cur = pr[p::DELAY_C_CUR];
    let inv_j0 = pr[p::INV_J0];
    let inv_tip_mass = pr[p::INV_TIP_MASS];
    let l_plus_r = pr[p::L_PLUS_R];
    let f_tip = force[nodes - 1];
    let (edot, u_tip) = if n == 0 {
        (x[s::EDOT], l_plus_r * x[s::EDOT] + v_stored[nodes - 1])
    } else {
        let edot = (x[s::EDOT]
            + half_dt * ((c_cur * rest.tau_rest + tau_past_left + moment) * inv_j0))
            * pr[p::HUB_IMPLICIT];
        let u_half = l_plus_r * x[s::EDOT] + v_stored[nodes - 1];
        let u_tip = (u_half + half_dt * f_tip * inv_tip_mass) * pr[p::TIP_IMPLICIT];
        (edot, u_tip)
    };
    let tau_cmd = rest.tau_rest - pr[p::K_RATE] * edot;
    let tau = c_cur * tau_cmd + tau_past;
    let tau_left = c_cur * tau_cmd + tau_past_left;
    let f = -(pr[p::K_TIP] * u_tip);
    let theta_dd = (tau + moment) * inv_j0;
    let theta_dd_left = (tau_left + moment) * inv_j0;
    let h = pr[p::H];
    let r = pr[p::R_HUB];
    let inv_node_mass = pr[p::INV_NODE_MASS];
    let mut w_dd = [R::zero(); MAX_NODES];
    let mut v = [R::zero(); MAX_NODES];
    for j in 1..=nodes {
        let arm = R::from_f64(j as f64) * h + r;
        let a_abs = if j == nodes {
            (force[j - 1] + R::from_f64(2.0) * f) * inv_tip_mass
        } else {
            force[j - 1] * inv_node_mass
        };
        w_dd[j - 1] = a_abs - arm * theta_dd;
        v[j - 1] = if n == 0 {
            v_stored[j - 1]
        } else {
            v_stored[j - 1] + half_dt * (a_abs - arm * theta_dd_left)
        };
    }
    st.state[s::INTEGRAL] = integral;
    Evaluated {
        t,
        rho,
        e_m,
        edot,
        tau,
        tau_left,
        tau_cmd,
        f,
        clamped: rest.clamped,
        theta_dd,
        w_dd,
        v,
    }
}

/// Kick to v_{n+1/2}, drift to q_{n+1}, and advance the f64 recurrences.
pub fn advance<R: Real>(
    pr: &[R],
    st: &mut InstanceState<R>,
    setup: &BatchSetup,
    ev: &Evaluated<R>,
    n: u32,
) {
    let nodes = setup.nodes;
    let dt = pr[p::DT];
    let half_dt = pr[p::HALF_DT];
    let x = &mut st.state;
    let edot_half = ev.edot + half_dt * ev.theta_dd;
    x[s::E] = x[s::E] + dt * edot_half;
    x[s::EDOT] = edot_half;
    for j in 0..nodes {
        let v_half = ev.v[j] + half_dt * ev.w_dd[j];
        x[s::W0 + j] = x[s::W0 + j] + dt * v_half;
        x[s::W0 + nodes + j] = v_half;
    }
    x[s::EM_PREV] = ev.e_m;
    advance_time_functions(pr, x);
    let _ = n;
}

/// Runs samples `n0..n1` (exclusive) of one instance: evaluate, accumulate metrics, record the
/// command for the delay line, capture the trajectory sample, advance. A diverged instance is
/// frozen. `traj` is the instance's trajectory (`traj_samples * 8` scalars) when it is captured.
pub fn run_steps<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut InstanceState<R>,
    setup: &BatchSetup,
    n0: u32,
    n1: u32,
    mut traj: Option<&mut [R]>,
) {
    let cfg = MetricConfig {
        dt: pr[p::DT],
        last_step: setup.steps,
        residual_start: setup.residual_start,
        settle_tol: pr[p::SETTLE_TOL],
        theta_d: pr[p::THETA_D],
        tip_bound: pr[p::TIP_BOUND],
    };
    let nodes = setup.nodes;
    for n in n0..n1 {
        if st.metrics[slot::DIVERGED] > R::zero() {
            return;
        }
        let ev = evaluate(pr, ur, st, setup, n);
        let e = st.state[s::E];
        let w_tip = st.state[s::W0 + nodes - 1];
        let sample = Sample {
            n,
            t: ev.t,
            e,
            rho: ev.rho,
            w_tip,
            tau: ev.tau,
            tau_left: ev.tau_left,
            f: ev.f,
            clamped: ev.clamped,
            // The fd scheme has no actuator limits (refused at planning).
            limited: false,
            f_limited: false,
        };
        if !metrics_update(&mut st.metrics, &sample, &cfg) {
            return;
        }
        if !st.ring.is_empty() {
            let slots = st.ring.len() as u32;
            st.ring[(n % slots) as usize] = ev.tau_cmd;
        }
        if ur[u::TRAJ_SLOT] != NO_TRAJECTORY && n % setup.decimate == 0 {
            if let Some(tr) = traj.as_deref_mut() {
                let base = (n / setup.decimate) as usize * TRAJ_COLUMNS.len();
                let row = [
                    ev.t,
                    e + pr[p::THETA_D],
                    ev.edot,
                    e,
                    ev.rho,
                    w_tip,
                    ev.tau,
                    ev.f,
                ];
                tr[base..base + TRAJ_COLUMNS.len()].copy_from_slice(&row);
            }
        }
        advance(pr, st, setup, &ev, n);
    }
}

/// Discrete angular momentum `L = J0 e_t + sum M_j (x_j + r) z_j_t` at t_n from an evaluation, and the
/// applied moment `Q = tau + 2 (l + r) f` as right and left limits (they differ only at a delayed
/// torque's switch-on): `L_{n+1} - L_n = dt/2 (Q_n^right + Q_{n+1}^left)` (f64, for balance checks).
pub fn momentum_and_moment(pr: &[f64], setup: &BatchSetup, ev: &Evaluated<f64>) -> (f64, f64, f64) {
    let nodes = setup.nodes;
    let j0 = 1.0 / pr[p::INV_J0];
    let mut l = j0 * ev.edot;
    for j in 1..=nodes {
        let arm = j as f64 * pr[p::H] + pr[p::R_HUB];
        let mass = if j == nodes {
            1.0 / pr[p::INV_TIP_MASS]
        } else {
            1.0 / pr[p::INV_NODE_MASS]
        };
        l += mass * arm * (arm * ev.edot + ev.v[j - 1]);
    }
    let tip = 2.0 * pr[p::L_PLUS_R] * ev.f;
    (l, ev.tau + tip, ev.tau_left + tip)
}

/// Discrete energy `H = 1/2 J0 e_t^2 + sum 1/2 M_j z_j_t^2 + V` at t_n, and the power input
/// `P = tau e_t + 2 f z_t(l)` (f64, for balance checks).
pub fn energy_and_power(
    pr: &[f64],
    st: &InstanceState<f64>,
    setup: &BatchSetup,
    ev: &Evaluated<f64>,
) -> (f64, f64) {
    let nodes = setup.nodes;
    let j0 = 1.0 / pr[p::INV_J0];
    let w = &st.state[s::W0..s::W0 + nodes];
    let mut kinetic = 0.5 * j0 * ev.edot * ev.edot;
    let mut z_tip_t = 0.0;
    for j in 1..=nodes {
        let arm = j as f64 * pr[p::H] + pr[p::R_HUB];
        let mass = if j == nodes {
            1.0 / pr[p::INV_TIP_MASS]
        } else {
            1.0 / pr[p::INV_NODE_MASS]
        };
        let zt = arm * ev.edot + ev.v[j - 1];
        kinetic += 0.5 * mass * zt * zt;
        z_tip_t = zt;
    }
    // V = EI h (kappa_0^2 / 2 + sum kappa_i^2) with EI h = EI2_OVER_H h^2 / 2.
    let ei_h = 0.5 * pr[p::EI2_OVER_H] * pr[p::H] * pr[p::H];
    let inv_h2 = pr[p::INV_H2];
    let mut v = 0.0;
    for i in 0..nodes {
        let wp = if i == 0 {
            w[0]
        } else if i == 1 {
            0.0
        } else {
            w[i - 2]
        };
        let k = (w[i] - 2.0 * if i == 0 { 0.0 } else { w[i - 1] } + wp) * inv_h2;
        v += if i == 0 { 0.5 * k * k } else { k * k };
    }
    (kinetic + ei_h * v, ev.tau * ev.edot + 2.0 * ev.f * z_tip_t)
}
