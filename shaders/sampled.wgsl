// The modal kernel's digital controller (control.sample_period_s): each grid step cut at the
// sample and application instants, every mode propagated exactly between them with the inputs
// held. Joined after shaders/modal.wgsl, whose buffers, private tables (pr, mc, st, x, v, ur) and
// functions (outputs, measured_noise, rate_offset, measured_rate, explicit_command, limit_torque,
// StepOut) it uses; modal.wgsl's run_steps calls it and folds the held peaks.
// CPU mirror: src/kernels/sampled.rs, the same functions in the same order: is_sampled,
// held_response, hold, sample_time_functions, sample_law, first_sampled_sample, sampling,
// held_step, apply_held_command, fold_held_law, store_held_step, advance_sampled_step.

fn is_sampled() -> bool {
    return path_taken(SAMPLED_PATH, ur[U_SAMPLED] != 0u);
}

// [c, g, gd, xs] of a mode held over tau seconds (see the mirror).
fn held_response(omega: real, zeta: real, tau: real) -> vec4<real> {
    let w2 = omega * omega;
    let sigma = zeta * omega;
    if (omega * tau < real(1.0)) {
        // The scaled series (see the mirror): d_k = a_k tau^(k-1) stays of order one.
        let s = sigma * tau;
        let w = (omega * tau) * (omega * tau);
        var d0 = real(0.0);
        var d1 = real(1.0);
        var fk = real(1.0);
        var sg = real(0.0);
        var sgd = real(0.0);
        var sxs = real(0.0);
        for (var k = 0u; k < HELD_SERIES_TERMS; k = k + 1u) {
            let fk1 = fk / real(k + 1u);
            sg = sg + d0 * fk;
            sgd = sgd + d1 * fk;
            sxs = sxs + d0 * fk1;
            let d2 = -(real(2.0) * s * d1) - w * d0;
            d0 = d1;
            d1 = d2;
            fk = fk1;
        }
        return vec4<real>(real(1.0) - w * sxs, tau * sg, sgd, tau * tau * sxs);
    }
    let wd = omega * sqrt(real(1.0) - zeta * zeta);
    let decay = exp_portable(-(sigma * tau));
    let sn = sin_reduced(wd * tau);
    let cs = sin_reduced(wd * tau + real(1.5707963267948966));
    let g = decay * sn / wd;
    let c = decay * (cs + sigma * sn / wd);
    return vec4<real>(c, g, decay * (cs - sigma * sn / wd), (real(1.0) - c) / w2);
}

fn hold(dur: real, tau: real, f: real) {
    if (dur <= real(0.0)) {
        return;
    }
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        let b = k * MC;
        let omega = mc[b + C_OMEGA];
        let r = held_response(omega, mc[b + C_ZETA], dur);
        let uk = mc[b + C_GT] * tau + mc[b + C_GF] * f;
        let x0 = x[k];
        let v0 = v[k];
        x[k] = r.x * x0 + r.y * v0 + r.w * uk;
        v[k] = r.z * v0 - omega * omega * r.y * x0 + r.y * uk;
    }
}

// (rho, angle noise, rate sensor error) at t_steps grid steps, frac into step n.
fn sample_time_functions(t_steps: real, n: u32, frac: real) -> vec3<real> {
    let rho = pr[P_RHO_INF] + pr[P_RHO_SPAN] * exp_portable(pr[P_NEG_BETA_DT] * t_steps);
    let sine = pr[P_SINE_AMP] * sin_reduced(pr[P_SINE_W_DT] * t_steps);
    return vec3<real>(rho, measured_noise(sine, n, frac), rate_offset(n, frac));
}

struct SampledLaw {
    cmd: real,
    f: real,
    f_limited: bool,
    clamped: bool,
    limited: bool,
    e_m: real,
    e_over_rho: real,
}

fn sample_law(t_steps: real, n: u32, frac: real, integral: real, prev: real) -> SampledLaw {
    let tf = sample_time_functions(t_steps, n, frac);
    let o = outputs();
    let e_m = o.x + tf.y;
    let c = explicit_command(e_m, tf.x, integral, measured_rate(o.y, tf.z));
    let period = pr[P_SAMPLE_STEPS] * pr[P_DT];
    let lc = limit_torque(c.cmd, prev, period);
    var fl = ForceLimited(-(pr[P_K_TIP] * o.z), false);
    if (force_limited()) {
        fl = limit_force(fl.f);
    }
    return SampledLaw(lc.tau, fl.f, fl.limited, c.clamped, lc.limited, e_m, abs(o.x) / tf.x);
}

fn ring_set(k: u32, value: real) {
    ring[k * dispatch.n_instances + inst] = value;
}

fn ring_get(k: u32) -> real {
    return ring[k * dispatch.n_instances + inst];
}

fn first_sampled_sample() -> StepOut {
    let law = sample_law(real(0.0), 0u, real(0.0), real(0.0), real(0.0));
    let delayed = pr[P_SAMPLE_DELAY_STEPS] > real(0.0);
    var tau = law.cmd;
    if (delayed) {
        tau = real(0.0);
        ring_set(0u, law.cmd);
        ring_set(dispatch.ring_slots / 2u, select(real(0.0), real(1.0), law.limited));
    }
    let limited = law.limited && !delayed;
    st[S_TAU] = tau;
    st[S_F] = law.f;
    st[S_INTEGRAL] = pr[P_SAMPLE_STEPS] * pr[P_DT] * law.e_m;
    st[S_SAMPLE_NEXT] = real(1.0);
    st[S_APPLY_NEXT] = real(0.0);
    st[S_HELD_LIMITED] = select(real(0.0), real(1.0), limited);
    st[S_HELD_F_LIMITED] = select(real(0.0), real(1.0), law.f_limited);
    return StepOut(false, real(0.0), tau, tau, law.f, law.clamped, limited, law.f_limited, pr[P_RHO_INF] + pr[P_RHO_SPAN], outputs());
}

struct SampledStep {
    out: StepOut,
    peaks: vec2<real>,
}

// The step's clock and ring (the mirror's Sampling): the sample period and the torque delay in grid
// steps, whether delayed, the grid step, the ring's half (commands, then their limit flags).
struct Sampling {
    period: real,
    lag: real,
    delayed: bool,
    dt: real,
    half: u32,
}

fn sampling() -> Sampling {
    let lag = pr[P_SAMPLE_DELAY_STEPS];
    return Sampling(pr[P_SAMPLE_STEPS], lag, lag > real(0.0), pr[P_DT], max(dispatch.ring_slots / 2u, 1u));
}

// The held inputs and the controller's counters through a step (the mirror's HeldStep): torque,
// tip force, next sample, next application, integral, limit flags, held peaks (|tau|, |f|), the
// samples' peak |e| / rho, clamped, and where the step stands (grid steps from its start).
struct HeldStep {
    tau: real,
    f: real,
    k: real,
    j: real,
    integral: real,
    limited: bool,
    f_limited: bool,
    peaks: vec2<real>,
    sub_peak: real,
    clamped: bool,
    pos: real,
}

fn held_step() -> HeldStep {
    let tau = st[S_TAU];
    let f = st[S_F];
    return HeldStep(tau, f, st[S_SAMPLE_NEXT], st[S_APPLY_NEXT], st[S_INTEGRAL], st[S_HELD_LIMITED] != real(0.0),
                    st[S_HELD_F_LIMITED] != real(0.0), vec2<real>(abs(tau), abs(f)), real(0.0), false, real(0.0));
}

// An application instant: the next delayed command and its limit flag are held.
fn apply_held_command(hs0: HeldStep, sc: Sampling) -> HeldStep {
    var hs = hs0;
    let slot = u32(hs.j) % sc.half;
    hs.tau = ring_get(slot);
    hs.limited = ring_get(sc.half + slot) != real(0.0);
    hs.j = hs.j + real(1.0);
    hs.peaks.x = max(hs.peaks.x, abs(hs.tau));
    return hs;
}

// A sample instant: the law of sample ki joins the integral; its tip force is held, its command
// held (undelayed) or stored in the ring (delayed).
fn fold_held_law(hs0: HeldStep, sc: Sampling, ki: u32, law: SampledLaw) -> HeldStep {
    var hs = hs0;
    hs.integral = hs.integral + sc.period * sc.dt * law.e_m;
    hs.f = law.f;
    hs.f_limited = law.f_limited;
    hs.peaks.y = max(hs.peaks.y, abs(hs.f));
    hs.clamped = hs.clamped || law.clamped;
    hs.sub_peak = max(hs.sub_peak, law.e_over_rho);
    if (sc.delayed) {
        let slot = ki % sc.half;
        ring_set(slot, law.cmd);
        ring_set(sc.half + slot, select(real(0.0), real(1.0), law.limited));
    } else {
        hs.tau = law.cmd;
        hs.limited = law.limited;
        hs.peaks.x = max(hs.peaks.x, abs(hs.tau));
    }
    hs.k = hs.k + real(1.0);
    return hs;
}

fn store_held_step(hs: HeldStep) {
    st[S_TAU] = hs.tau;
    st[S_F] = hs.f;
    st[S_INTEGRAL] = hs.integral;
    st[S_SAMPLE_NEXT] = hs.k;
    st[S_APPLY_NEXT] = hs.j;
    st[S_HELD_LIMITED] = select(real(0.0), real(1.0), hs.limited);
    st[S_HELD_F_LIMITED] = select(real(0.0), real(1.0), hs.f_limited);
}

fn advance_sampled_step(n: u32) -> SampledStep {
    advance_grid_time_functions(&pr, &st, n);
    let rho1 = grid_time_functions(&pr, &st, n + 1u).x;
    let sc = sampling();
    let nf = real(n);
    var hs = held_step();
    loop {
        let at_sample = hs.k * sc.period - nf;
        var at_apply = real(4.0);
        if (sc.delayed && hs.j < hs.k) {
            at_apply = hs.j * sc.period + sc.lag - nf;
        }
        let next0 = min(at_sample, at_apply);
        if (next0 > real(1.0)) {
            break;
        }
        let next = max(next0, hs.pos);
        hold((next - hs.pos) * sc.dt, hs.tau, hs.f);
        hs.pos = next;
        let ki = u32(hs.k);
        if (at_apply <= at_sample) {
            hs = apply_held_command(hs, sc);
            continue;
        }
        var prev = hs.tau;
        if (sc.delayed) {
            prev = ring_get((ki - 1u) % sc.half);
        }
        let law = sample_law(hs.k * sc.period, n, hs.pos, hs.integral, prev);
        hs = fold_held_law(hs, sc, ki, law);
    }
    hold((real(1.0) - hs.pos) * sc.dt, hs.tau, hs.f);
    store_held_step(hs);
    let out = StepOut(false, hs.sub_peak, hs.tau, hs.tau, hs.f, hs.clamped, hs.limited, hs.f_limited, rho1, outputs());
    return SampledStep(out, hs.peaks);
}
