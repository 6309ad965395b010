//! From instances to the modal kernel's tables: the batch-wide step and mode count, and one
//! parameter row per instance (modes, exact propagation coefficients, the affine end-of-step
//! relations), all computed on the host in f64 and cast to the kernel precision at upload.
//!
//! ## The step, chosen from accuracy
//! The modes are propagated exactly, so the beam sets no stability limit; the step only has to
//! resolve the inputs, which are held linear (torque, tip force) over it:
//! `h = min(DT_MAX, BANDWIDTH_DT / omega_c, interval/2 of the random noise (angle or rate), 0.2 / omega_noise)`
//! over the batch, with `omega_c = max(sqrt(k_p / J), k_rate / J, (k_i / J)^(1/3))` the rigid loop's
//! fastest rate (`J` the whole craft's inertia). The step never depends on how short a delay is:
//! a delay of at least one step makes the applied torque known history; a shorter one, `d = phi h`,
//! blends the commands at the step's two ends, `phi c_n + (1 - phi) c_{n+1}`, solved implicitly
//! (`crate::kernels::modal`), which is the undelayed step at `phi = 0` and the one-step-delayed one
//! at `phi = 1`. A common delay of at least one step is put on the grid. Where the barrier is
//! stiff the step is sub-divided (`substeps`), see `crate::kernels::modal`.

use super::layout::{p, u};
use super::modes::{modes, modes_for_target, Mode};
use crate::kernels::shared::control::AffineLaw;
use crate::kernels::shared::envelope::atanh;
use crate::kernels::shared::noise::{noise_key, rate_noise_key};
use crate::metrics::DIVERGED_TIP_PER_L;
use crate::params::{Envelope, Instance, Numerics, Plant};
use crate::scheme::layout::NO_TRAJECTORY;
use crate::scheme::prepare::{
    common_delay_grid, grid_derived, BatchSetup, GridDerived, KernelBatch, PlanFacts, SchemeError,
};
use crate::scheme::KernelScheme;

/// Largest automatic step, s (measured, docs/convergence.md: at 0.04 s the random instances' worst
/// deviations from the truth tier are within half of the accuracy targets; below 0.02 s the
/// deviation is set by the mode truncation, not by the step).
pub const DT_MAX: f64 = 0.04;
/// Step per unit of the loop's fastest rate, `h <= BANDWIDTH_DT / omega_c`.
pub const BANDWIDTH_DT: f64 = 0.1;
/// Default target of the modal truncation: the fraction of the elastic quasi-static tip compliance
/// carried by the dropped modes (see `modes::truncation_tail`). 1e-3 keeps 7 elastic modes of the
/// Table 1 plant; the tip peaks are what the mode count decides (docs/convergence.md: worst tip
/// deviation 3e-3 at 4 modes, 1.5e-3 at 5-6, 8e-4 at 8).
pub const MODE_TRUNCATION_TARGET: f64 = 1e-3;
/// Longest sub-step of a stiff grid step, s: `substeps = ceil(h / H_SUB_MAX)` (measured: the ZOH
/// sub-steps are first order, 0.16 h_s relative on the peak of |e|/rho of tight envelopes).
pub const H_SUB_MAX: f64 = 0.0025;
/// `K h^2 / J` above which the law is stiff for a (sub-)step (the FOH is unstable past 12; measured:
/// 0.25 / 0.05 / 0.01 leave 7e-4 / 2e-4 / 7e-5 on the peak of |e|/rho of tight envelopes at h = 0.04 s).
pub const Z_STIFF: f64 = 0.01;
/// Largest automatic step of a batch with a slew-rate limit (`act.tau_rate_max_nm_s`), s. Where
/// the command's rate chatters against the limit (noise, the elastic modes in `k3 e_t`) the
/// limiter switches inside steps, and the end-of-step clamp is first order there (measured,
/// docs/actuator.md: tips 0.54 %, theta_max 0.23 %, time in saturation 0.78 s off at 0.04 s;
/// 0.049 %, 0.048 %, 0.065 s at 0.0025 s, within the accuracy targets).
pub const RATE_LIMIT_DT: f64 = 0.0025;
/// Largest automatic step of a batch with a tip-force limit (`act.f_max_n`), s. The saturated
/// force switches inside steps, where its end-of-step clamp is first order (measured,
/// docs/actuator.md: tips 0.21 %, time in saturation 0.084 s off at 0.04 s; 0.057 %, 0.039 s at
/// 0.01 s, a fifth and two fifths of the accuracy targets).
pub const FORCE_LIMIT_DT: f64 = 0.01;
/// The kernel's stand-in for an absent actuator limit (N m, N m/s): finite in f32.
pub const NO_LIMIT: f64 = 1e30;
/// At most this many instances are sampled to choose the batch's mode count.
const MODE_COUNT_SAMPLES: usize = 256;

/// The whole craft's inertia about the hub axis, kg m^2.
pub fn total_inertia(inst: &Instance) -> f64 {
    let pl = &inst.plant;
    pl.ih + 2.0 * pl.rho_m * ((pl.l + pl.r).powi(3) - pl.r.powi(3)) / 3.0
}

/// The modal batch setup for a whole set of instances, from their facts ([`PlanFacts`]);
/// `plant_at(id)` gives instance `id`'s plant for the mode count's sample.
pub fn plan_modal(
    facts: &PlanFacts,
    numerics: &Numerics,
    plant_at: &(dyn Fn(usize) -> Plant + Sync),
) -> Result<BatchSetup, SchemeError> {
    let modes_count = match numerics.modes {
        Some(m) => m,
        None => {
            use rayon::prelude::*;
            let stride = facts.count.div_ceil(MODE_COUNT_SAMPLES).max(1);
            let sample: Vec<usize> = (0..facts.count).step_by(stride).collect();
            // In parallel (a maximum: the same whatever the order).
            sample
                .par_iter()
                .map(|&id| modes_for_target(&plant_at(id), MODE_TRUNCATION_TARGET))
                .max()
                .unwrap_or(1)
        }
    };
    let dt_target = numerics.dt.unwrap_or(DT_MAX.min(facts.dt_cap()));
    let horizon = numerics.horizon_s;
    let steps_f = (horizon / dt_target - 1e-9).ceil().max(1.0);
    if steps_f > crate::scheme::prepare::MAX_STEPS {
        return Err(SchemeError::TooManySteps {
            steps: steps_f,
            dt: dt_target,
            horizon,
            cause: facts.step_cause(numerics, dt_target),
        });
    }
    let mut steps = steps_f as u32;
    let mut dt = horizon / steps as f64;
    if let Some((d, n)) = common_delay_grid(facts, horizon, dt_target) {
        dt = d;
        steps = n;
    }
    let GridDerived {
        residual_start,
        decimate,
        traj_samples,
        ring_slots,
    } = grid_derived(facts, numerics, dt, steps);
    Ok(BatchSetup {
        scheme: KernelScheme::Modal,
        nodes: 0,
        slots: modes_count + 1,
        substeps: ((dt / H_SUB_MAX) * (1.0 - 1e-12)).ceil().max(1.0) as u32,
        dt,
        steps,
        residual_start,
        decimate,
        traj_samples,
        ring_slots,
        omega_max: 0.0,
        dt_stable: f64::INFINITY,
    })
}

/// Exact propagation of `x'' + omega^2 x = u` over `h`: `[cos, sin/omega, omega sin, P0, P1, V0, V1]`
/// (input linear from u_0 to u_1; see `layout::p`). Series where `omega h` is small (no cancellation).
pub fn oscillator_coefficients(omega: f64, h: f64) -> [f64; 7] {
    let x = omega * h;
    let (sn, cs) = x.sin_cos();
    let sw = if omega == 0.0 { h } else { sn / omega };
    let ws = omega * sn;
    let half = (0.5 * x).sin();
    let pz = if omega == 0.0 {
        0.5 * h * h
    } else {
        2.0 * half * half / (omega * omega)
    };
    let x2 = x * x;
    // P1 = (x - sin x) / (omega^3 h) = h^2 (1/6 - x^2/120 + x^4/5040 - x^6/362880 + ...).
    let p1 = if x < 0.1 {
        h * h * (1.0 / 6.0 - x2 / 120.0 + x2 * x2 / 5040.0 - x2 * x2 * x2 / 362880.0)
    } else {
        (x - sn) / (omega * omega * omega * h)
    };
    let v1 = pz / h;
    [cs, sw, ws, pz - p1, p1, sw - v1, v1]
}

/// Exact propagation of the damped mode `x'' + 2 zeta omega x' + omega^2 x = u` over `h`:
/// `[C, SW, WS, P0, P1, V0, V1, CV]` with `x1 = C x0 + SW v0 + P0 u0 + P1 u1` and
/// `v1 = CV v0 - WS x0 + V0 u0 + V1 u1` (input linear from u_0 to u_1; see `layout::p`). At
/// `zeta = 0` it is [`oscillator_coefficients`] bit for bit, with `CV = C`.
///
/// All entries come from the impulse response `g` (`g(0) = 0`, `g'(0) = 1`): `SW = g(h)`,
/// `CV = g'(h)`, `C = 1 - omega^2 xs`, `WS = omega^2 g(h)`, with the step response
/// `xs = int_0^h g` and the ramp response `xr = int_0^h xs`: `P1 = xr / h`, `V1 = xs / h`,
/// `P0 = xs - P1`, `V0 = g(h) - V1`. Where `omega h < 1` they are summed as Taylor series of `g`
/// (no cancellation); above, in closed form with `xr = (h - g(h) - 2 zeta omega xs) / omega^2`
/// (the mode's equation integrated over the step).
pub fn damped_oscillator_coefficients(omega: f64, zeta: f64, h: f64) -> [f64; 8] {
    if zeta == 0.0 {
        let c = oscillator_coefficients(omega, h);
        return [c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[0]];
    }
    let sigma = zeta * omega;
    let w2 = omega * omega;
    let (g, dg, xs, xr) = if omega * h < 1.0 {
        damped_series(sigma, w2, h)
    } else {
        let wd = omega * (1.0 - zeta * zeta).sqrt();
        let decay = (-sigma * h).exp();
        let (sn, cs) = (wd * h).sin_cos();
        let g = decay * sn / wd;
        let c = decay * (cs + sigma * sn / wd);
        let xs = (1.0 - c) / w2;
        (
            g,
            decay * (cs - sigma * sn / wd),
            xs,
            (h - g - 2.0 * sigma * xs) / w2,
        )
    };
    let (p1, v1) = (xr / h, xs / h);
    [1.0 - w2 * xs, g, w2 * g, xs - p1, p1, g - v1, v1, dg]
}

/// `(g(h), g'(h), int_0^h g, int_0^h int_0^s g)` of the impulse response of
/// `x'' + 2 sigma x' + w2 x = 0` as Taylor series: `g = sum a_k t^k / k!` with `a_0 = 0`,
/// `a_1 = 1`, `a_{k+2} = -2 sigma a_{k+1} - w2 a_k`. For `omega h < 1` the terms fall like
/// `(omega h)^k / k!`: 40 of them reach f64 round-off with a wide margin.
fn damped_series(sigma: f64, w2: f64, h: f64) -> (f64, f64, f64, f64) {
    let (mut a0, mut a1) = (0.0f64, 1.0f64); // a_k, a_{k+1}
    let mut hk = 1.0; // h^k / k!
    let (mut g, mut dg, mut xs, mut xr) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..40 {
        let kf = k as f64;
        g += a0 * hk;
        dg += a1 * hk;
        xs += a0 * hk * h / (kf + 1.0);
        xr += a0 * hk * h * h / ((kf + 1.0) * (kf + 2.0));
        let a2 = -2.0 * sigma * a1 - w2 * a0;
        (a0, a1) = (a1, a2);
        hk *= h / (kf + 1.0);
    }
    (g, dg, xs, xr)
}

/// Response (position, velocity) at the step's end of `x'' + 2 zeta omega x' + omega^2 x = g(t)`
/// from rest, `g` the
/// unit hat: linear from 0 to 1 over the first `rise` seconds, then back to 0 over the tail, whose
/// coefficients `tail` are [`damped_oscillator_coefficients`] over it. The rise's end state (its end-value
/// coefficients P1, V1) propagates freely over the tail, and the fall adds the tail's start-value
/// response (P0, V0).
fn hat_response(omega: f64, zeta: f64, rise: f64, tail: &[f64; 8]) -> (f64, f64) {
    let [c, sw, ws, p0, _, v0, _, cv] = *tail;
    let r = damped_oscillator_coefficients(omega, zeta, rise);
    let (x_rise, v_rise) = (r[4], r[6]);
    (
        c * x_rise + sw * v_rise + p0,
        cv * v_rise - ws * x_rise + v0,
    )
}

/// Per-mode gains: (GT, GF, OE, OZ, OW). The rigid mode's coordinate is in units of e.
fn mode_gains(mode: &Mode, k: usize, j_total: f64, l_plus_r: f64) -> [f64; 5] {
    if k == 0 {
        [1.0 / j_total, 2.0 * l_plus_r / j_total, 1.0, l_plus_r, 0.0]
    } else {
        [
            mode.theta,
            2.0 * mode.z_tip,
            mode.theta,
            mode.z_tip,
            mode.w_tip,
        ]
    }
}

/// Fills one affine set from the rows' mode coefficients: `base` selects h (C..V1) or h_s (CS..V1S),
/// `zoh` the torque's hold.
fn affine_set(row: &mut [f64], slots: usize, set: usize, base: usize, zoh: bool, k_tip: f64) {
    affine_set_with(row, slots, set, base, Hold::of(zoh), k_tip);
}

/// How the end torque acts over the step in an affine set.
#[derive(Clone, Copy, PartialEq)]
enum Hold {
    /// Linear from the start value to the end value (FOH): P1, V1.
    First,
    /// The end value held over the step (ZOH): P0 + P1, V0 + V1.
    Zero,
    /// Linear over the step's tail after a switch-on (PT1, VT1).
    Tail,
    /// The end value of a torque with a kink at the fraction `DELAY_PHI` of the step (a delay
    /// shorter than the step): FOH less phi times the hat (P1 - phi PH, V1 - phi VH).
    Blend,
}

impl Hold {
    fn of(zoh: bool) -> Self {
        if zoh {
            Hold::Zero
        } else {
            Hold::First
        }
    }
}

/// [`affine_set`] with the end torque's hold `hold`; the tip force is FOH over the whole step.
fn affine_set_with(row: &mut [f64], slots: usize, set: usize, base: usize, hold: Hold, k_tip: f64) {
    let (mut aet, mut aef, mut adt, mut adf, mut azt, mut azf) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..slots {
        let b = p::MODE0 + k * p::MC;
        let (p0, p1, v0, v1) = (
            row[b + base + 3],
            row[b + base + 4],
            row[b + base + 5],
            row[b + base + 6],
        );
        let (pt, vt) = match hold {
            Hold::First => (p1, v1),
            Hold::Zero => (p0 + p1, v0 + v1),
            Hold::Tail => (row[b + p::PT1], row[b + p::VT1]),
            Hold::Blend => {
                let phi = row[p::DELAY_PHI];
                (p1 - phi * row[b + p::PH], v1 - phi * row[b + p::VH])
            }
        };
        let (gt, gf, oe, oz) = (
            row[b + p::GT],
            row[b + p::GF],
            row[b + p::OE],
            row[b + p::OZ],
        );
        aet += oe * pt * gt;
        aef += oe * p1 * gf;
        adt += oe * vt * gt;
        adf += oe * v1 * gf;
        azt += oz * vt * gt;
        azf += oz * v1 * gf;
    }
    let kappa = k_tip / (1.0 + k_tip * azf);
    row[set + p::A_E1] = aet - aef * kappa * azt;
    row[set + p::A_D1] = adt - adf * kappa * azt;
    row[set + p::A_KAPPA] = kappa;
    row[set + p::A_KAPPA_AEF] = kappa * aef;
    row[set + p::A_KAPPA_ADF] = kappa * adf;
    row[set + p::A_KAPPA_AZT] = kappa * azt;
    row[set + p::A_ET] = aet;
    row[set + p::A_EF] = aef;
    row[set + p::A_DT] = adt;
    row[set + p::A_DF] = adf;
    row[set + p::A_ZT] = azt;
}

/// The step sizes a parameter row is built for: the batch step and its substep, s, and the
/// batch's mode slots (rigid + elastic).
#[derive(Debug, Clone, Copy)]
struct RowSteps {
    /// The batch step, s.
    dt: f64,
    /// The substep `dt / substeps`, s.
    hs: f64,
    /// Mode slots of the batch (the rigid mode and the elastic ones).
    slots: usize,
}

/// How the torque delay enters the row: a digital controller (`sampled`) holds its delayed
/// outputs itself; otherwise `delay` is the continuous delay, s, and `tail` the part of the last
/// step the delayed input covers, s (0 without a delay).
#[derive(Debug, Clone, Copy)]
struct RowDelay {
    sampled: bool,
    delay: f64,
    tail: f64,
}

/// One instance's parameter row (f64) for `setup`.
pub fn modal_row(inst: &Instance, setup: &BatchSetup, numerics: &Numerics) -> Vec<f64> {
    let slots = setup.slots;
    let dt = setup.dt;
    let hs = dt / setup.substeps as f64;
    let steps = RowSteps { dt, hs, slots };
    let mut row = vec![0.0; p::count(slots)];
    let j_total = total_inertia(inst);
    let law = AffineLaw::from(&inst.law);
    row_steps_and_envelope(&mut row, steps, &inst.envelope);
    row_law_and_barrier(&mut row, &law, numerics.clamp_delta);
    row_sensors(&mut row, steps, inst);
    row_bounds_and_limits(&mut row, steps, inst, setup, numerics, j_total);
    let delay = row_delay(&mut row, steps, inst);
    row_mode_coefficients(&mut row, steps, inst, j_total, delay);
    affine_set(&mut row, slots, p::SET_FOH, p::C, false, law.k_tip);
    affine_set(&mut row, slots, p::SET_FOH_SUB, p::CS, false, law.k_tip);
    affine_set(&mut row, slots, p::SET_ZOH_SUB, p::CS, true, law.k_tip);
    if delay.delay > 0.0 && delay.delay < dt {
        affine_set_with(&mut row, slots, p::SET_TAIL, p::C, Hold::Tail, law.k_tip);
        affine_set_with(&mut row, slots, p::SET_BLEND, p::C, Hold::Blend, law.k_tip);
    }
    row
}

/// The step, the substep and the envelope's per-step decay.
fn row_steps_and_envelope(row: &mut [f64], steps: RowSteps, env: &Envelope) {
    let RowSteps { dt, hs, .. } = steps;
    row[p::DT] = dt;
    row[p::HALF_DT] = 0.5 * dt;
    row[p::H_SUB] = hs;
    row[p::HALF_H_SUB] = 0.5 * hs;
    row[p::THETA_D] = env.theta_d;
    row[p::RHO_INF] = env.rho_inf;
    row[p::RHO_SPAN] = env.rho_0 - env.rho_inf;
    row[p::RHO_Q] = (-env.beta * dt).exp();
    row[p::NEG_BETA_DT] = -env.beta * dt;
    row[p::RHO_Q_SUB] = (-env.beta * hs).exp();
    row[p::NEG_BETA_H_SUB] = -env.beta * hs;
}

/// The law's gains and the barrier's clamp `1 - delta` with its value and slope there.
fn row_law_and_barrier(row: &mut [f64], law: &AffineLaw, delta: f64) {
    let ul = 1.0 - delta;
    row[p::K_P] = law.k_p;
    row[p::K_B] = law.k_b;
    row[p::K_RATE] = law.k_rate;
    row[p::K_I] = law.k_i;
    row[p::K_TIP] = law.k_tip;
    row[p::CLAMP_DELTA] = delta;
    row[p::U_CLAMP] = ul;
    let at = atanh(ul);
    let q = delta * (2.0 - delta);
    row[p::BARRIER_AT_CLAMP] = at / q;
    row[p::DBARRIER_AT_CLAMP] = (1.0 + 2.0 * ul * at) / (q * q);
}

/// The sensor noise (sine rotation per step and substep, random knots) and the rate sensor.
fn row_sensors(row: &mut [f64], steps: RowSteps, inst: &Instance) {
    let RowSteps { dt, hs, .. } = steps;
    let noise = &inst.und.noise;
    row[p::SINE_AMP] = noise.sine_amp;
    row[p::SINE_CD] = (noise.sine_freq * dt).cos();
    row[p::SINE_SD] = (noise.sine_freq * dt).sin();
    row[p::SINE_W_DT] = noise.sine_freq * dt;
    row[p::SINE_CD_SUB] = (noise.sine_freq * hs).cos();
    row[p::SINE_SD_SUB] = (noise.sine_freq * hs).sin();
    row[p::SINE_W_H_SUB] = noise.sine_freq * hs;
    row[p::RANDOM_SCALE] = noise.random_std * 3f64.sqrt();
    row[p::STEP_IN_KNOTS] = dt / noise.random_interval_s;
    row[p::RATE_BIAS] = inst.und.rate_bias;
    row[p::RATE_SCALE] = inst.und.rate_noise_std * 3f64.sqrt();
}

/// The settling and divergence bounds, the clamped-state stiffness and the actuator limits.
fn row_bounds_and_limits(
    row: &mut [f64],
    steps: RowSteps,
    inst: &Instance,
    setup: &BatchSetup,
    numerics: &Numerics,
    j_total: f64,
) {
    let RowSteps { dt, hs, .. } = steps;
    row[p::INV_SUBSTEPS] = 1.0 / setup.substeps as f64;
    row[p::SETTLE_TOL] = numerics.settle_tol_rad;
    row[p::TIP_BOUND] = DIVERGED_TIP_PER_L * inst.plant.l;
    row[p::K_STIFF] = Z_STIFF * j_total / (dt * dt);
    row[p::K_STIFF_SUB] = Z_STIFF * j_total / (hs * hs);
    if inst.act.limited() {
        // Finite stand-ins for an absent limit (every precision holds 1e30; WGSL may assume
        // finite values).
        row[p::TAU_LIMITED] = 1.0;
        row[p::TAU_MAX] = inst.act.tau_max_nm.min(NO_LIMIT);
        // 0: no slew-rate limit (`kernels::modal::limit_torque`).
        let rate = inst.act.tau_rate_max_nm_s;
        row[p::TAU_RATE_MAX] = if rate.is_finite() { rate } else { 0.0 };
    }
    row[p::F_MAX] = inst.act.f_max_n.min(NO_LIMIT);
}

/// The controller's sample timing or the continuous delay's split of the step; returns how the
/// delay enters the mode coefficients.
fn row_delay(row: &mut [f64], steps: RowSteps, inst: &Instance) -> RowDelay {
    let RowSteps { dt, hs, .. } = steps;
    // A digital controller holds its outputs between samples: its delay shifts the held command,
    // and none of the continuous delay's coefficients (tail, hat, blend) apply.
    let sampled = inst.control.sampled();
    if sampled {
        row[p::SAMPLE_STEPS] = inst.control.sample_period_s / dt;
        row[p::SAMPLE_DELAY_STEPS] = inst.und.torque_delay_s / dt;
    }
    let delay = if sampled {
        0.0
    } else {
        inst.und.torque_delay_s
    };
    let mut tail = 0.0;
    if delay > 0.0 {
        let (_, phi) = delay_split(delay, dt);
        row[p::DELAY_PHI] = phi;
        tail = (1.0 - phi) * dt;
        if delay < hs {
            row[p::BLEND_SUB] = delay / hs;
        }
    }
    RowDelay {
        sampled,
        delay,
        tail,
    }
}

/// Per mode: its gains, its propagation over a step and a substep, and (with a delay) its
/// response over the delayed tail of the step.
fn row_mode_coefficients(
    row: &mut [f64],
    steps: RowSteps,
    inst: &Instance,
    j_total: f64,
    delay: RowDelay,
) {
    let RowSteps { dt, hs, slots } = steps;
    let pl = &inst.plant;
    let RowDelay {
        sampled,
        delay,
        tail,
    } = delay;
    let ms = modes(pl, slots - 1);
    for (k, mode) in ms.iter().enumerate() {
        let b = p::MODE0 + k * p::MC;
        let g = mode_gains(mode, k, j_total, pl.l + pl.r);
        row[b..b + 5].copy_from_slice(&g);
        // The rigid mode (k = 0) is undamped.
        let zeta = if k == 0 { 0.0 } else { pl.zeta };
        let ch = damped_oscillator_coefficients(mode.omega, zeta, dt);
        let chs = damped_oscillator_coefficients(mode.omega, zeta, hs);
        row[b + p::C..b + p::C + 7].copy_from_slice(&ch[..7]);
        row[b + p::CS..b + p::CS + 7].copy_from_slice(&chs[..7]);
        row[b + p::CV] = ch[7];
        row[b + p::CVS] = chs[7];
        if sampled {
            row[b + p::OMEGA] = mode.omega;
            row[b + p::ZETA] = zeta;
        }
        if delay > 0.0 && tail > 0.0 {
            // The tail is an input linear over the last `tail` seconds: the FOH response over it.
            let c = damped_oscillator_coefficients(mode.omega, zeta, tail);
            row[b + p::PT0] = c[3];
            row[b + p::PT1] = c[4];
            row[b + p::VT0] = c[5];
            row[b + p::VT1] = c[6];
            if tail < dt {
                let (ph, vh) = hat_response(mode.omega, zeta, dt - tail, &c);
                row[b + p::PH] = ph;
                row[b + p::VH] = vh;
            }
        }
    }
}

/// A delay `d = (m + phi) h` split into its whole steps m and the fraction phi of a step (0 when
/// within 1e-9 of the grid). A delay shorter than the step has m = 0: a tiny one is a tiny phi, never
/// a rounded-away zero, so that the result tends to the undelayed one continuously.
pub fn delay_split(delay: f64, dt: f64) -> (u32, f64) {
    let xq = delay / dt;
    let m = (xq + 1e-9).floor();
    let phi = (xq - m).max(0.0);
    if m >= 1.0 && phi < 1e-9 {
        (m as u32, 0.0)
    } else if m >= 1.0 {
        (m as u32, phi)
    } else {
        (0, xq)
    }
}

/// Parameter rows of `instances` for a planned modal `setup`.
pub fn modal_rows(
    instances: &[(u32, Instance)],
    setup: &BatchSetup,
    numerics: &Numerics,
    capture: &[usize],
) -> KernelBatch {
    use rayon::prelude::*;
    let width = p::count(setup.slots);
    let rows: Vec<Vec<f64>> = instances
        .par_iter()
        .map(|(_, inst)| modal_row(inst, setup, numerics))
        .collect();
    let mut params = Vec::with_capacity(instances.len() * width);
    for r in rows {
        params.extend_from_slice(&r);
    }
    let mut uparams = vec![0u32; instances.len() * u::COUNT];
    let mut theta_d = Vec::with_capacity(instances.len());
    for (k, (id, inst)) in instances.iter().enumerate() {
        let noise = &inst.und.noise;
        let delay = inst.und.torque_delay_s;
        let urow = &mut uparams[k * u::COUNT..(k + 1) * u::COUNT];
        urow[u::NOISE_KEY] = noise_key(noise.seed, *id);
        urow[u::RANDOM_ON] = (noise.random_std > 0.0) as u32;
        urow[u::RATE_KEY] = rate_noise_key(urow[u::NOISE_KEY]);
        urow[u::RATE_ON] = inst.und.rate_sensing() as u32;
        urow[u::SUBSTEPS] = setup.substeps;
        urow[u::SWITCH_STEP] = u32::MAX;
        urow[u::SAMPLED] = inst.control.sampled() as u32;
        if delay > 0.0 && !inst.control.sampled() {
            let (m, _) = delay_split(delay, setup.dt);
            urow[u::DELAY_M] = m;
            urow[u::DELAY_ON] = 1;
            if params[k * width + p::DELAY_PHI] > 0.0 {
                urow[u::SWITCH_STEP] = m;
            }
        }
        urow[u::TRAJ_SLOT] = NO_TRAJECTORY;
        theta_d.push(inst.envelope.theta_d);
    }
    for (slot, &k) in capture.iter().enumerate() {
        uparams[k * u::COUNT + u::TRAJ_SLOT] = slot as u32;
    }
    KernelBatch {
        setup: *setup,
        params,
        uparams,
        theta_d,
        traj_count: capture.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(x, v)` at `h` of `x'' + 2 zeta omega x' + omega^2 x = u(t)`, by RK4 with `n` steps.
    fn rk4(omega: f64, zeta: f64, h: f64, x0: f64, v0: f64, u: impl Fn(f64) -> f64) -> (f64, f64) {
        let n = 20_000;
        let dt = h / n as f64;
        let f = |t: f64, x: f64, v: f64| (v, u(t) - 2.0 * zeta * omega * v - omega * omega * x);
        let (mut x, mut v) = (x0, v0);
        for i in 0..n {
            let t = i as f64 * dt;
            let (a1, b1) = f(t, x, v);
            let (a2, b2) = f(t + 0.5 * dt, x + 0.5 * dt * a1, v + 0.5 * dt * b1);
            let (a3, b3) = f(t + 0.5 * dt, x + 0.5 * dt * a2, v + 0.5 * dt * b2);
            let (a4, b4) = f(t + dt, x + dt * a3, v + dt * b3);
            x += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            v += dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        }
        (x, v)
    }

    /// The damped coefficients against a fine RK4 of the mode's equation (an independent
    /// solution), on both sides of the series/closed-form switch at `omega h = 1` and far from
    /// it. Tolerance 1e-9 relative: RK4 at 20,000 steps of `omega h / 20000 <= 2e-3` has a
    /// truncation error ~1e-13 and a round-off ~1e-12; a wrong sign or factor is O(zeta).
    #[test]
    fn damped_coefficients_match_the_modes_equation() {
        for &(omega, zeta, h) in &[
            (3.0, 0.02, 0.0025),
            (3.0, 0.02, 0.04),
            (24.9, 0.01, 0.04),
            (25.1, 0.01, 0.04),
            (400.0, 0.02, 0.04),
            (2.0, 0.3, 0.4),
        ] {
            let [c, sw, ws, p0, p1, v0, v1, cv] = damped_oscillator_coefficients(omega, zeta, h);
            let checks = [
                ("C, WS", rk4(omega, zeta, h, 1.0, 0.0, |_| 0.0), (c, -ws)),
                ("SW, CV", rk4(omega, zeta, h, 0.0, 1.0, |_| 0.0), (sw, cv)),
                (
                    "P0, V0",
                    rk4(omega, zeta, h, 0.0, 0.0, |t| 1.0 - t / h),
                    (p0, v0),
                ),
                ("P1, V1", rk4(omega, zeta, h, 0.0, 0.0, |t| t / h), (p1, v1)),
            ];
            for (name, (x, v), (cx, cv_)) in checks {
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()) + 1e-300;
                assert!(
                    close(x, cx) && close(v, cv_),
                    "omega {omega} zeta {zeta} h {h} {name}: rk4 ({x:e}, {v:e}) vs ({cx:e}, {cv_:e})"
                );
            }
        }
    }

    /// Undamped, the damped form is the undamped one bit for bit (the paper's sweeps unchanged),
    /// and across the switch at `omega h = 1` the two forms agree to round-off.
    #[test]
    fn damped_coefficients_reduce_to_the_undamped_and_are_continuous() {
        for &(omega, h) in &[(0.0, 0.04), (3.0, 0.0025), (300.0, 0.04)] {
            let u = oscillator_coefficients(omega, h);
            let d = damped_oscillator_coefficients(omega, 0.0, h);
            assert_eq!(d[..7], u[..]);
            assert_eq!(d[7], u[0]);
        }
        let h = 0.04;
        let below = damped_oscillator_coefficients((1.0 - 1e-12) / h, 0.02, h);
        let above = damped_oscillator_coefficients((1.0 + 1e-12) / h, 0.02, h);
        for (a, b) in below.iter().zip(&above) {
            assert!(
                (a - b).abs() <= 1e-11 * a.abs().max(b.abs()),
                "{below:?} vs {above:?}"
            );
        }
    }
}
