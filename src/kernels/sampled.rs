//! CPU mirror of `shaders/sampled.wgsl`, the modal kernel's digital-controller step
//! (`control.sample_period_s`, issue 25): `is_sampled`, `held_response`, `hold`,
//! `sample_time_functions`, `sample_law`, `first_sampled_sample`, `sampling`, `held_step`,
//! `apply_held_command`, `fold_held_law`, `store_held_step`, `advance_sampled_step`, generic over
//! the precision, in the shader's order; `fold_held_peaks` is `shaders/modal.wgsl`'s `run_steps`
//! part.
//!
//! ## The sampled loop, exactly
//! A digital controller evaluates the law at the sample instants `t_k = k T` on the measured
//! signals there (angle noise, rate bias and noise at `t_k`) and holds both outputs, the torque
//! command and the tip force, until the next sample (zero-order hold). A torque delay `d` applies
//! command k at `t_k + d` (the tip force is not delayed, as in the paper). Between two events
//! (a sample, an application) every input is constant, and each mode `x'' + 2 zeta omega x' +
//! omega^2 x = u` is propagated exactly over the sub-interval ([`held_response`]): the grid step
//! is cut at every event inside it, so the result does not depend on the grid step (only the
//! metrics' samples do). The grid step `h` and the sample period are unrelated: a step may hold
//! several samples, or none.
//!
//! The PID's integral is the exact integral of the held measured error, the sampled sum
//! `I_k = T (e_m(t_0) + ... + e_m(t_{k-1}))`, read by the law at `t_k`. Actuator limits act on
//! each command: saturation `|c_k| <= tau_max`, and a slew-rate limit `|c_k - c_{k-1}| <= R T`
//! (a digital rate limiter, the held torque moving by at most `R T` per sample; `c_{-1} = 0`).
//!
//! Event positions are in grid steps from the step's start (`k T / h - n`), computed afresh from
//! the sample index each time, so that no error accumulates over the run.

use super::modal::{explicit_command, limit_torque, measured_noise, measured_rate, outputs};
use super::modal::{force_limited, limit_force, rate_offset, StepOut, MAX_SLOTS};
use super::shared::portable::{exp_portable, sin_reduced};
use crate::metrics::slot;
use crate::real::Real;
use crate::scheme::modal::layout::{p, s, u};

/// Terms of [`held_response`]'s series (`omega tau < 1`): its terms fall like `(1.5 omega tau)^k
/// / k!` at damping ratios up to 0.5, below f64 round-off from the 22nd on.
pub const HELD_SERIES_TERMS: u32 = 22;

/// Whether the instance runs the digital controller's step.
#[inline]
pub fn is_sampled(ur: &[u32]) -> bool {
    ur[u::SAMPLED] != 0
}

/// Response over `tau` seconds of a mode `x'' + 2 zeta omega x' + omega^2 x = u` with `u` held:
/// `[c, g, gd, xs]` with `x(tau) = c x0 + g v0 + xs u`, `v(tau) = -omega^2 g x0 + gd v0 + g u`
/// (`g` the impulse response, `gd` its derivative, `xs` its integral, `c = 1 - omega^2 xs`).
/// A Taylor series below `omega tau = 1` (no cancellation in `1 - c`; the rigid mode, omega = 0,
/// is `[1, tau, 1, tau^2 / 2]` exactly), the closed form above. The series runs on the scaled
/// coefficients `d_k = a_k tau^(k-1)` of `g = sum a_k t^k / k!` (`d_{k+2} = -2 s d_{k+1} - w d_k`
/// with `s = zeta omega tau`, `w = (omega tau)^2`), which stay of order one: the raw `a_k` grow
/// like `omega^k` and overflowed f32 for the upper modes (88 rad/s: NaN).
#[inline]
pub fn held_response<R: Real>(omega: R, zeta: R, tau: R) -> [R; 4] {
    let w2 = omega * omega;
    let sigma = zeta * omega;
    let two = R::from_f64(2.0);
    if omega * tau < R::one() {
        let s = sigma * tau;
        let w = (omega * tau) * (omega * tau);
        let (mut d0, mut d1) = (R::zero(), R::one());
        let mut fk = R::one();
        let (mut sg, mut sgd, mut sxs) = (R::zero(), R::zero(), R::zero());
        for k in 0..HELD_SERIES_TERMS {
            let fk1 = fk / R::from_f64((k + 1) as f64);
            sg = sg + d0 * fk;
            sgd = sgd + d1 * fk;
            sxs = sxs + d0 * fk1;
            let d2 = -(two * s * d1) - w * d0;
            d0 = d1;
            d1 = d2;
            fk = fk1;
        }
        return [R::one() - w * sxs, tau * sg, sgd, tau * tau * sxs];
    }
    let wd = omega * (R::one() - zeta * zeta).sqrt();
    let decay = exp_portable(-(sigma * tau));
    let sn = sin_reduced(wd * tau);
    let cs = sin_reduced(wd * tau + R::from_f64(std::f64::consts::FRAC_PI_2));
    let g = decay * sn / wd;
    let c = decay * (cs + sigma * sn / wd);
    [c, g, decay * (cs - sigma * sn / wd), (R::one() - c) / w2]
}

/// Propagates every mode over `dur` seconds with the torque `tau` and the tip force `f` held
/// (nothing to do over an empty interval).
#[inline]
pub fn hold<R: Real>(pr: &[R], x: &mut [R], v: &mut [R], slots: usize, dur: R, tau: R, f: R) {
    if dur <= R::zero() {
        return;
    }
    for k in 0..slots {
        let b = p::MODE0 + k * p::MC;
        let omega = pr[b + p::OMEGA];
        let [c, g, gd, xs] = held_response(omega, pr[b + p::ZETA], dur);
        let uk = pr[b + p::GT] * tau + pr[b + p::GF] * f;
        let (x0, v0) = (x[k], v[k]);
        x[k] = c * x0 + g * v0 + xs * uk;
        v[k] = gd * v0 - omega * omega * g * x0 + g * uk;
    }
}

/// At `t_steps` grid steps from the start, the fraction `frac` into step n: (rho, the angle noise,
/// the rate sensor's error), from the time itself (the sample instants are off the grid's
/// recurrences).
#[inline]
pub fn sample_time_functions<R: Real>(
    pr: &[R],
    ur: &[u32],
    t_steps: R,
    n: u32,
    frac: R,
) -> (R, R, R) {
    let rho = pr[p::RHO_INF] + pr[p::RHO_SPAN] * exp_portable(pr[p::NEG_BETA_DT] * t_steps);
    let sine = pr[p::SINE_AMP] * sin_reduced(pr[p::SINE_W_DT] * t_steps);
    (
        rho,
        measured_noise(pr, ur, sine, n, frac),
        rate_offset(pr, ur, n, frac),
    )
}

/// One sample of the digital controller.
#[derive(Debug, Clone, Copy)]
pub struct SampledLaw<R> {
    /// The (limited) torque command, N m.
    pub cmd: R,
    /// The tip force, held from this sample on (limited where `act.f_max_n` is set), N.
    pub f: R,
    /// Whether the thrusters' limit decided it.
    pub f_limited: bool,
    /// Whether the barrier clamp decided the command.
    pub clamped: bool,
    /// Whether the actuator limited it.
    pub limited: bool,
    /// The measured error, rad (its period times it joins the integral after the sample).
    pub e_m: R,
    /// |e| / rho of the true error at the sample.
    pub e_over_rho: R,
}

/// The law at sample k, `frac` into step n (`t_steps = k T / h`), on the state (x, v), with the
/// integral `integral` of the held measured error and the previous command `prev` (the slew
/// limit's reference).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn sample_law<R: Real>(
    pr: &[R],
    ur: &[u32],
    x: &[R],
    v: &[R],
    slots: usize,
    t_steps: R,
    n: u32,
    frac: R,
    integral: R,
    prev: R,
) -> SampledLaw<R> {
    let (rho, nu, rate) = sample_time_functions(pr, ur, t_steps, n, frac);
    let (e, edot, z, _) = outputs(pr, x, v, slots);
    let e_m = e + nu;
    let (cmd, clamped) = explicit_command(pr, e_m, rho, integral, measured_rate(ur, edot, rate));
    let period = pr[p::SAMPLE_STEPS] * pr[p::DT];
    let (cmd, limited) = limit_torque(pr, cmd, prev, period);
    let (f, f_limited) = if force_limited(pr) {
        limit_force(pr, -(pr[p::K_TIP] * z))
    } else {
        (-(pr[p::K_TIP] * z), false)
    };
    SampledLaw {
        cmd,
        f,
        f_limited,
        clamped,
        limited,
        e_m,
        e_over_rho: e.abs() / rho,
    }
}

/// The first sample (k = 0, t = 0): the law at rest. Undelayed its command is applied at once;
/// delayed it waits in the ring (slot 0) and the torque is 0 until `d`.
pub fn first_sampled_sample<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut [R],
    ring: &mut [R],
    slots: usize,
) -> StepOut<R> {
    let (x, rest) = st[s::X0..].split_at(slots);
    let law = sample_law(
        pr,
        ur,
        x,
        &rest[..slots],
        slots,
        R::zero(),
        0,
        R::zero(),
        R::zero(),
        R::zero(),
    );
    let delayed = pr[p::SAMPLE_DELAY_STEPS] > R::zero();
    let tau = if delayed { R::zero() } else { law.cmd };
    if delayed {
        ring[0] = law.cmd;
        ring[ring.len() / 2] = if law.limited { R::one() } else { R::zero() };
    }
    let limited = law.limited && !delayed;
    st[s::TAU] = tau;
    st[s::F] = law.f;
    st[s::INTEGRAL] = pr[p::SAMPLE_STEPS] * pr[p::DT] * law.e_m;
    st[s::SAMPLE_NEXT] = R::one();
    st[s::APPLY_NEXT] = R::zero();
    st[s::HELD_LIMITED] = if limited { R::one() } else { R::zero() };
    st[s::HELD_F_LIMITED] = if law.f_limited { R::one() } else { R::zero() };
    StepOut {
        sub_peak: R::zero(),
        tau,
        tau_left: tau,
        f: law.f,
        clamped: law.clamped,
        limited,
        f_limited: law.f_limited,
        rho: pr[p::RHO_INF] + pr[p::RHO_SPAN],
    }
}

/// A sampled step's clock and ring: the sample period and the torque delay in grid steps, whether
/// the torque is delayed, the grid step (s), and the ring's half (commands in its first half, their
/// limit flags in the second).
#[derive(Debug, Clone, Copy)]
struct Sampling<R> {
    /// Sample period, grid steps.
    period: R,
    /// Torque delay, grid steps.
    lag: R,
    /// Whether the torque is delayed (`lag` > 0).
    delayed: bool,
    /// Grid step, s.
    dt: R,
    /// Slots of the ring's first half (at least 1).
    half: u32,
}

/// The instance's [`Sampling`].
#[inline]
fn sampling<R: Real>(pr: &[R], ring: &[R]) -> Sampling<R> {
    let lag = pr[p::SAMPLE_DELAY_STEPS];
    Sampling {
        period: pr[p::SAMPLE_STEPS],
        lag,
        delayed: lag > R::zero(),
        dt: pr[p::DT],
        half: (ring.len() / 2).max(1) as u32,
    }
}

/// The held inputs and the controller's counters through a sampled step.
#[derive(Debug, Clone, Copy)]
struct HeldStep<R> {
    /// The held (applied) torque, N m.
    tau: R,
    /// The held tip force, N.
    f: R,
    /// The next sample's index.
    k: R,
    /// The next delayed command's index to apply.
    j: R,
    /// The sampled integral of the measured error, rad s.
    integral: R,
    /// Whether the actuator limited the held torque.
    limited: bool,
    /// Whether the thrusters' limit decided the held tip force.
    f_limited: bool,
    /// The largest |torque| and |tip force| held in the step.
    peak: (R, R),
    /// The largest |e| / rho at the step's samples.
    sub_peak: R,
    /// Whether the barrier clamp decided a command of the step.
    clamped: bool,
    /// Where the step stands, grid steps from its start.
    pos: R,
}

/// The held inputs and counters at the step's start, from the state row.
#[inline]
fn held_step<R: Real>(st: &[R]) -> HeldStep<R> {
    let (tau, f) = (st[s::TAU], st[s::F]);
    HeldStep {
        tau,
        f,
        k: st[s::SAMPLE_NEXT],
        j: st[s::APPLY_NEXT],
        integral: st[s::INTEGRAL],
        limited: st[s::HELD_LIMITED] != R::zero(),
        f_limited: st[s::HELD_F_LIMITED] != R::zero(),
        peak: (tau.abs(), f.abs()),
        sub_peak: R::zero(),
        clamped: false,
        pos: R::zero(),
    }
}

/// An application instant: the next delayed command (and its limit flag) from the ring is held.
#[inline]
fn apply_held_command<R: Real>(hs: &mut HeldStep<R>, ring: &[R], sc: &Sampling<R>) {
    let slot = (hs.j.to_f64() as u32 % sc.half) as usize;
    hs.tau = ring[slot];
    hs.limited = ring[sc.half as usize + slot] != R::zero();
    hs.j = hs.j + R::one();
    hs.peak.0 = hs.peak.0.max(hs.tau.abs());
}

/// A sample instant: sample `ki`'s law joins the integral, its tip force is held, and its command
/// is held (undelayed) or waits in the ring (delayed).
#[inline]
fn fold_held_law<R: Real>(
    hs: &mut HeldStep<R>,
    ring: &mut [R],
    sc: &Sampling<R>,
    ki: u32,
    law: SampledLaw<R>,
) {
    hs.integral = hs.integral + sc.period * sc.dt * law.e_m;
    hs.f = law.f;
    hs.f_limited = law.f_limited;
    hs.peak.1 = hs.peak.1.max(hs.f.abs());
    hs.clamped = hs.clamped || law.clamped;
    hs.sub_peak = hs.sub_peak.max(law.e_over_rho);
    if sc.delayed {
        let slot = (ki % sc.half) as usize;
        ring[slot] = law.cmd;
        ring[sc.half as usize + slot] = if law.limited { R::one() } else { R::zero() };
    } else {
        hs.tau = law.cmd;
        hs.limited = law.limited;
        hs.peak.0 = hs.peak.0.max(hs.tau.abs());
    }
    hs.k = hs.k + R::one();
}

/// The held inputs and counters at the step's end into the state row.
#[inline]
fn store_held_step<R: Real>(st: &mut [R], hs: &HeldStep<R>) {
    st[s::TAU] = hs.tau;
    st[s::F] = hs.f;
    st[s::INTEGRAL] = hs.integral;
    st[s::SAMPLE_NEXT] = hs.k;
    st[s::APPLY_NEXT] = hs.j;
    st[s::HELD_LIMITED] = if hs.limited { R::one() } else { R::zero() };
    st[s::HELD_F_LIMITED] = if hs.f_limited { R::one() } else { R::zero() };
}

/// One grid step n -> n+1 of a digital controller: the step cut at every event in (t_n, t_{n+1}]
/// (an application before a sample at the same instant), exact propagation between them. Returns
/// the sample at t_{n+1} and the largest |torque| and |tip force| held inside the step (the
/// metrics' peaks: a held input has flat tops that no parabola may refine, [`fold_held_peaks`]).
pub fn advance_sampled_step<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut [R],
    ring: &mut [R],
    slots: usize,
    n: u32,
) -> (StepOut<R>, (R, R)) {
    super::modal::advance_grid_time_functions(pr, st, n);
    let (rho1, _) = super::modal::grid_time_functions(pr, st, n + 1);
    let mut x = [R::zero(); MAX_SLOTS];
    let mut v = [R::zero(); MAX_SLOTS];
    x[..slots].copy_from_slice(&st[s::X0..s::X0 + slots]);
    v[..slots].copy_from_slice(&st[s::X0 + slots..s::X0 + 2 * slots]);
    let sc = sampling(pr, ring);
    let nf = R::from_f64(n as f64);
    let mut hs = held_step(st);
    let far = R::from_f64(4.0);
    loop {
        let at_sample = hs.k * sc.period - nf;
        let at_apply = if sc.delayed && hs.j < hs.k {
            hs.j * sc.period + sc.lag - nf
        } else {
            far
        };
        let next = at_sample.min(at_apply);
        if next > R::one() {
            break;
        }
        let next = next.max(hs.pos);
        let dur = (next - hs.pos) * sc.dt;
        hold(
            pr,
            &mut x[..slots],
            &mut v[..slots],
            slots,
            dur,
            hs.tau,
            hs.f,
        );
        hs.pos = next;
        let ki = hs.k.to_f64() as u32;
        if at_apply <= at_sample {
            apply_held_command(&mut hs, ring, &sc);
            continue;
        }
        // The slew limit's reference: the last command (k >= 1 here: sample 0 is the first).
        let prev = if sc.delayed {
            ring[((ki - 1) % sc.half) as usize]
        } else {
            hs.tau
        };
        let (xs, vs) = (&x[..slots], &v[..slots]);
        let t_steps = hs.k * sc.period;
        let law = sample_law(pr, ur, xs, vs, slots, t_steps, n, hs.pos, hs.integral, prev);
        fold_held_law(&mut hs, ring, &sc, ki, law);
    }
    let dur = (R::one() - hs.pos) * sc.dt;
    hold(
        pr,
        &mut x[..slots],
        &mut v[..slots],
        slots,
        dur,
        hs.tau,
        hs.f,
    );
    st[s::X0..s::X0 + slots].copy_from_slice(&x[..slots]);
    st[s::X0 + slots..s::X0 + 2 * slots].copy_from_slice(&v[..slots]);
    store_held_step(st, &hs);
    let out = StepOut {
        sub_peak: hs.sub_peak,
        tau: hs.tau,
        tau_left: hs.tau,
        f: hs.f,
        clamped: hs.clamped,
        limited: hs.limited,
        f_limited: hs.f_limited,
        rho: rho1,
    };
    (out, hs.peak)
}

/// After a sampled step's sample is folded: the torque and tip-force peaks are the largest held
/// values (`held`, from [`advance_sampled_step`]) and the peaks before the sample (`before`), not
/// the accumulator's parabolic refinement, which would overshoot a held input's flat top.
#[inline]
pub fn fold_held_peaks<R: Real>(metrics: &mut [R; slot::COUNT], before: (R, R), held: (R, R)) {
    metrics[slot::TAU_MAX] = before.0.max(held.0);
    metrics[slot::F_MAX] = before.1.max(held.1);
}

#[cfg(test)]
mod tests {
    use super::held_response;
    use crate::scheme::modal::prepare::damped_oscillator_coefficients;

    /// [`held_response`] against the host's own coefficients (`damped_oscillator_coefficients`,
    /// written apart: a held input is the FOH with equal ends, `xs = P0 + P1`) over omega tau from
    /// 1e-4 to 30, both sides of the series switch, damping 0-0.5: 5e-11 relative in f64 (the
    /// portable exp and sin truncate at 7e-12), in f32 2e-5 (a few ulp times the conditioning of
    /// `1 - c` near the switch) plus twice the phase's own round-off, `eps omega tau`.
    /// Regression: the unscaled series overflowed f32 at 88 rad/s over 2.5 ms (NaN).
    #[test]
    fn held_response_matches_the_host_coefficients_in_both_precisions() {
        for &omega in &[0.0, 0.3, 1.05, 9.9, 88.15, 400.0, 2500.0] {
            for &zeta in &[0.0, 0.02, 0.5] {
                for &tau in &[1e-6, 2.5e-3, 0.01, 0.04, 0.1] {
                    let host = damped_oscillator_coefficients(omega, zeta, tau);
                    let want = [host[0], host[1], host[7], host[3] + host[4]];
                    let g64 = held_response::<f64>(omega, zeta, tau);
                    let g32 = held_response::<f32>(omega as f32, zeta as f32, tau as f32);
                    for i in 0..4 {
                        let scale =
                            want[i]
                                .abs()
                                .max(if i == 3 { tau * tau } else { tau.min(1.0) });
                        let e64 = (g64[i] - want[i]).abs() / scale;
                        let e32 = (g32[i] as f64 - want[i]).abs() / scale;
                        assert!(
                            e64 < 5e-11,
                            "f64 [{i}] omega {omega} zeta {zeta} tau {tau}: {} vs {}",
                            g64[i],
                            want[i]
                        );
                        let phase = f32::EPSILON as f64 * omega * tau;
                        assert!(
                            e32 < 2e-5 + 2.0 * phase,
                            "f32 [{i}] omega {omega} zeta {zeta} tau {tau}: {} vs {}",
                            g32[i],
                            want[i]
                        );
                    }
                }
            }
        }
    }
}
