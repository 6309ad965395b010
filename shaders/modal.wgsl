// The modal sweep kernel: one thread per instance, `dispatch.step_count` samples from
// `dispatch.step0`: the plant in mass-normalised modes, each propagated exactly over a step, the
// end-of-step torque solved implicitly (undelayed) or known history (delayed), metrics accumulated
// as it goes and decimated trajectory samples for the instances that have a trajectory slot.
//
// CPU mirror: src/kernels/modal.rs (src/kernels/shared/modal_time.rs for modal_time_*.wgsl). Same
// functions in the same order: grid_time_functions (modal_time_*.wgsl), sub_time_functions (modal_time_*.wgsl), measured_noise,
// rate_offset, measured_rate, law_predictions, outputs, propagate, finish,
// law_stiffness, limit_torque, affine_at, affine_sub, blend_inputs, force_limited, limit_force,
// solve_torque, solve_law, explicit_command, delayed_torque, step_knowns, advance_step,
// advance_step_from and its steps (start_pass, run_pass, explicit_sub_step, end_affine, solve_end,
// solved_sub_step, write_step_state), initial_sample, run_steps (which calls
// shaders/sampled.wgsl's step for a digital controller). GPU only: the pipeline constants below
// (path classes, stalling at stiff steps) and their helpers path_taken, is_delayed and
// stalled_step, which select code, never change a result.
// The host prepends the generated layout constants (src/scheme/modal/layout.rs), the precision
// prelude and the shared files (in the order of shaders/parts.rs; the shared functions take the
// tables they use as arguments), and unrolls every `for (var k = 0u; k < BOUND; k = k + 1u)` loop
// whose BOUND is a generated constant (MODE_SLOTS, P_MODE0, MODE_SLOTS * MC, ...;
// `unroll_constant_loops` in src/gpu/source.rs: constant indices keep the private arrays in
// registers; keep that header exactly as written).
//
// Buffers are struct-of-arrays: entry k of instance i lives at k * dispatch.n_instances + i.

struct Dispatch {
    n_instances: u32,
    step0: u32,
    step_count: u32,
    last_step: u32,
    residual_start: u32,
    decimate: u32,
    traj_samples: u32,
    ring_slots: u32,
    // 0, or this dispatch is one of a pair (STIFF_STEPS_STALL, then STIFF_STEPS_RUN): each
    // instance continues from `resume`, for up to step_count steps in the stalling pipeline and
    // up to pair_budget (possibly sub-stepped) steps, short of step0 + step_count, in the full one.
    pair_budget: u32,
}

@group(0) @binding(0) var<uniform> dispatch: Dispatch;
@group(0) @binding(1) var<storage, read> params: array<real>;
@group(0) @binding(2) var<storage, read> uparams: array<u32>;
@group(0) @binding(3) var<storage, read_write> state: array<real>;
@group(0) @binding(4) var<storage, read_write> metrics: array<real>;
@group(0) @binding(5) var<storage, read_write> ring: array<real>;
@group(0) @binding(6) var<storage, read_write> traj: array<real>;
// Per instance, in pairs: the next sample to fold (where the last dispatch of a pair stopped).
@group(0) @binding(7) var<storage, read_write> resume: array<u32>;

// Path classes: which optional paths the instances of a dispatch take, each PATH_NONE, PATH_ALL
// or PATH_EACH (decided per instance at run time, as the mirror does; the default). The host runs
// each class as its own dispatches and sets these per pipeline (`PathClass` in
// src/scheme/prepare.rs), so the driver drops the code a class never takes: a CPU adapter such as
// lavapipe runs both sides of every branch under a mask, and a GPU warp that mixes delayed and
// undelayed instances runs both sides too. Results are the same either way.
const PATH_NONE: u32 = 0u;
const PATH_ALL: u32 = 1u;
const PATH_EACH: u32 = 2u;
override DELAY_PATH: u32 = PATH_EACH;
override RANDOM_NOISE_PATH: u32 = PATH_EACH;
override BARRIER_PATH: u32 = PATH_EACH;
override LIMIT_PATH: u32 = PATH_EACH;
override RATE_PATH: u32 = PATH_EACH;
override SAMPLED_PATH: u32 = PATH_EACH;

// Stiff steps (redone in sub-steps, see advance_step): STIFF_STEPS_RUN (the default) runs them.
// STIFF_STEPS_STALL leaves their code out: an instance stops before its first stiff step of the
// dispatch and records where in `resume`; the host then dispatches the full pipeline over the same
// steps, which continues each instance from there. Most steps are not stiff, and a driver that runs
// untaken branches (lavapipe) or a warp that mixes stiff and smooth steps pays for the sub-step code
// only where an instance needs it. Every step is computed by the same operations either way.
const STIFF_STEPS_RUN: u32 = 0u;
const STIFF_STEPS_STALL: u32 = 1u;
override STIFF_STEPS: u32 = STIFF_STEPS_RUN;

fn path_taken(path: u32, this_instance: bool) -> bool {
    if (path == PATH_EACH) {
        return this_instance;
    }
    return path == PATH_ALL;
}

fn is_delayed() -> bool {
    return path_taken(DELAY_PATH, ur[U_DELAY_ON] != 0u);
}

// The scalars (always indexed by constants, so they can live in registers) apart from the
// per-mode coefficients (indexed by the mode loop).
// The instance's tables, as the shared parts' pointer arguments name them.
alias Params = array<real, P_MODE0>;
alias State = array<real, S_X0>;

var<private> pr: Params;
var<private> mc: array<real, MODE_SLOTS * MC>;
var<private> ur: array<u32, U_COUNT>;
var<private> st: State;
var<private> x: array<real, MODE_SLOTS>;
var<private> v: array<real, MODE_SLOTS>;
var<private> m: array<real, M_COUNT>;
var<private> inst: u32;

fn measured_noise(sine: real, n: u32, frac_steps: real) -> real {
    var noise = sine;
    if (path_taken(RANDOM_NOISE_PATH, ur[U_RANDOM_ON] != 0u)) {
        let xk = (real(n) + frac_steps) * pr[P_STEP_IN_KNOTS];
        let kf = floor(xk);
        noise = noise + random_noise(ur[U_NOISE_KEY], u32(kf), xk - kf, pr[P_RANDOM_SCALE]);
    }
    return noise;
}

// The rate sensor's error (bias + random rate noise) at n + frac_steps steps; 0 without one.
fn rate_offset(n: u32, frac_steps: real) -> real {
    if (!path_taken(RATE_PATH, ur[U_RATE_ON] != 0u)) {
        return real(0.0);
    }
    let xk = (real(n) + frac_steps) * pr[P_STEP_IN_KNOTS];
    let kf = floor(xk);
    return pr[P_RATE_BIAS] + random_noise(ur[U_RATE_KEY], u32(kf), xk - kf, pr[P_RATE_SCALE]);
}

// The rate the law reads: e_t plus the sensor's error where the rate is measured with one.
fn measured_rate(edot: real, offset: real) -> real {
    if (path_taken(RATE_PATH, ur[U_RATE_ON] != 0u)) {
        return edot + offset;
    }
    return edot;
}

// The predictions as the law reads them (the mirror's law_predictions): e_t* measured.
fn law_predictions(pred: vec3<real>, offset: real) -> vec3<real> {
    return vec3<real>(pred.x, measured_rate(pred.y, offset), pred.z);
}

// (e, e_t, z_t(l), w(l)) of the modal state.
fn outputs() -> vec4<real> {
    var e = real(0.0);
    var edot = real(0.0);
    var z = real(0.0);
    var w = real(0.0);
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        let b = k * MC;
        e = e + mc[b + C_OE] * x[k];
        edot = edot + mc[b + C_OE] * v[k];
        z = z + mc[b + C_OZ] * v[k];
        w = w + mc[b + C_OW] * x[k];
    }
    return vec4<real>(e, edot, z, w);
}

fn propagate(sub: bool, delayed: bool, tau_weight: real, tau_start: real, f_start: real, tau_end_known: real, tail0: real, tail1: real, hat: real) -> vec3<real> {
    // Constant indices chosen by select (a dynamic index would keep `pr` out of registers).
    var e = real(0.0);
    var edot = real(0.0);
    var z = real(0.0);
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        let b = k * MC;
        let c = select(mc[b + C_C], mc[b + C_CS], sub);
        // The velocity's own factor: C undamped, apart from it with damping.
        let cv = select(mc[b + C_CV], mc[b + C_CVS], sub);
        let sw = select(mc[b + C_SW], mc[b + C_SWS], sub);
        let ws = select(mc[b + C_WS], mc[b + C_WSS], sub);
        let p0 = select(mc[b + C_P0], mc[b + C_P0S], sub);
        let p1 = select(mc[b + C_P1], mc[b + C_P1S], sub);
        let v0 = select(mc[b + C_V0], mc[b + C_V0S], sub);
        let v1 = select(mc[b + C_V1], mc[b + C_V1S], sub);
        let u0 = tau_weight * mc[b + C_GT] * tau_start + mc[b + C_GF] * f_start;
        var xn = c * x[k] + sw * v[k] + p0 * u0;
        var vn = cv * v[k] - ws * x[k] + v0 * u0;
        // The known end torque and the switch-on tail exist only with a delay.
        if (delayed) {
            let u1 = mc[b + C_GT] * tau_end_known;
            let ut0 = mc[b + C_GT] * tail0;
            let ut1 = mc[b + C_GT] * tail1;
            let uh = mc[b + C_GT] * hat;
            xn = xn + p1 * u1 + (mc[b + C_PT0] * ut0 + mc[b + C_PT1] * ut1) + mc[b + C_PH] * uh;
            vn = vn + v1 * u1 + (mc[b + C_VT0] * ut0 + mc[b + C_VT1] * ut1) + mc[b + C_VH] * uh;
        }
        x[k] = xn;
        v[k] = vn;
        e = e + mc[b + C_OE] * xn;
        edot = edot + mc[b + C_OE] * vn;
        z = z + mc[b + C_OZ] * vn;
    }
    return vec3<real>(e, edot, z);
}

// Also returns outputs() of the new state, summed in the same loop (the same sums in the same
// order as outputs(), so the same values; one pass over the modes fewer per step).
fn finish(sub: bool, zoh: bool, tail: bool, hat_weight: real, tau_end: real, f_end: real) -> vec4<real> {
    var e = real(0.0);
    var edot = real(0.0);
    var z = real(0.0);
    var w = real(0.0);
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        let b = k * MC;
        let p1 = select(mc[b + C_P1], mc[b + C_P1S], sub);
        let v1 = select(mc[b + C_V1], mc[b + C_V1S], sub);
        let p0 = select(mc[b + C_P0], mc[b + C_P0S], sub);
        let v0 = select(mc[b + C_V0], mc[b + C_V0S], sub);
        // The hat of a delay shorter than the step (0 otherwise: p1 - 0 ph is p1 exactly); the
        // undelayed pipelines drop it.
        var p1k = p1;
        var v1k = v1;
        if (is_delayed()) {
            p1k = p1 - hat_weight * mc[b + C_PH];
            v1k = v1 - hat_weight * mc[b + C_VH];
        }
        let pt = select(select(p1k, mc[b + C_PT1], tail), p0 + p1, zoh);
        let vt = select(select(v1k, mc[b + C_VT1], tail), v0 + v1, zoh);
        let ut = mc[b + C_GT] * tau_end;
        let uf = mc[b + C_GF] * f_end;
        x[k] = x[k] + pt * ut + p1 * uf;
        v[k] = v[k] + vt * ut + v1 * uf;
        e = e + mc[b + C_OE] * x[k];
        edot = edot + mc[b + C_OE] * v[k];
        z = z + mc[b + C_OZ] * v[k];
        w = w + mc[b + C_OW] * x[k];
    }
    return vec4<real>(e, edot, z, w);
}

fn law_stiffness(d_barrier: real, rho: real) -> real {
    return pr[P_K_P] + pr[P_K_B] * d_barrier / (rho * rho);
}

struct Solved {
    tau: real,
    f: real,
    e_m: real,
    clamped: bool,
    k_law: real,
    anchor_u: real,
    anchor_at: real,
    limited: bool,
    f_limited: bool,
}

struct Limited {
    tau: real,
    limited: bool,
}

// The actuator's limits on `tau` following `prev` after `hh` s (see the mirror).
fn limit_torque(tau: real, prev: real, hh: real) -> Limited {
    if (!path_taken(LIMIT_PATH, pr[P_TAU_LIMITED] != real(0.0))) {
        return Limited(tau, false);
    }
    let rate = pr[P_TAU_RATE_MAX];
    var reach = real(NO_LIMIT);
    if (rate > real(0.0)) {
        reach = rate * hh;
    }
    let t_max = pr[P_TAU_MAX];
    let hi = min(t_max, prev + reach);
    let lo = max(-t_max, prev - reach);
    if (tau > hi) {
        return Limited(hi, true);
    } else if (tau < lo) {
        return Limited(lo, true);
    }
    return Limited(tau, false);
}

// One affine set (see src/scheme/modal/layout.rs), loaded with constant indices.
struct Affine {
    e1: real,
    d1: real,
    kappa: real,
    kappa_aef: real,
    kappa_adf: real,
    kappa_azt: real,
    et: real,
    ef: real,
    dt: real,
    df: real,
    zt: real,
}

fn affine_at(a0: u32) -> Affine {
    return Affine(pr[a0 + A_E1], pr[a0 + A_D1], pr[a0 + A_KAPPA], pr[a0 + A_KAPPA_AEF], pr[a0 + A_KAPPA_ADF], pr[a0 + A_KAPPA_AZT],
                  pr[a0 + A_ET], pr[a0 + A_EF], pr[a0 + A_DT], pr[a0 + A_DF], pr[a0 + A_ZT]);
}

// The sub-step set: ZOH of the torque where `zoh`, else FOH.
fn affine_sub(zoh: bool) -> Affine {
    let f = affine_at(P_SET_FOH_SUB);
    let z = affine_at(P_SET_ZOH_SUB);
    return Affine(select(f.e1, z.e1, zoh), select(f.d1, z.d1, zoh), select(f.kappa, z.kappa, zoh),
                  select(f.kappa_aef, z.kappa_aef, zoh), select(f.kappa_adf, z.kappa_adf, zoh), select(f.kappa_azt, z.kappa_azt, zoh),
                  select(f.et, z.et, zoh), select(f.ef, z.ef, zoh), select(f.dt, z.dt, zoh), select(f.df, z.df, zoh), select(f.zt, z.zt, zoh));
}

// The solve's inputs for a delay shorter than the (sub-)step: the set with the end torque's
// responses scaled by 1 - blend, and the predictions shifted by blend c_prev times them (see the
// mirror). The solve's tau is then the command.
struct Blended {
    aff: Affine,
    pred: vec3<real>,
}

fn blend_inputs(aff: Affine, pred: vec3<real>, blend: real, c_prev: real, raw: bool) -> Blended {
    let keep = real(1.0) - blend;
    let known = blend * c_prev;
    if (raw) {
        let scaled = Affine(keep * aff.e1, keep * aff.d1, aff.kappa, aff.kappa_aef, aff.kappa_adf, keep * aff.kappa_azt,
                            keep * aff.et, aff.ef, keep * aff.dt, aff.df, keep * aff.zt);
        return Blended(scaled, vec3<real>(pred.x + aff.et * known, pred.y + aff.dt * known, pred.z + aff.zt * known));
    }
    let scaled = Affine(keep * aff.e1, keep * aff.d1, aff.kappa, aff.kappa_aef, aff.kappa_adf, aff.kappa_azt,
                        aff.et, aff.ef, aff.dt, aff.df, aff.zt);
    return Blended(scaled, vec3<real>(pred.x + aff.e1 * known, pred.y + aff.d1 * known, pred.z));
}

// Whether the tip force is limited (see the mirror: half the stand-in for none).
fn force_limited() -> bool {
    return path_taken(LIMIT_PATH, pr[P_TAU_LIMITED] != real(0.0)) && pr[P_F_MAX] < real(0.5) * real(NO_LIMIT);
}

struct ForceLimited {
    f: real,
    limited: bool,
}

// The thrusters' limit on a tip force (see the mirror).
fn limit_force(f: real) -> ForceLimited {
    let f_max = pr[P_F_MAX];
    if (f > f_max) {
        return ForceLimited(f_max, true);
    } else if (f < -f_max) {
        return ForceLimited(-f_max, true);
    }
    return ForceLimited(f, false);
}

// The law's root for end relations (E1, D1, E0, D0) (see the mirror's solve_law).
struct LawRoot {
    tau: real,
    clamped: bool,
    k_law: real,
    anchor_u: real,
    anchor_at: real,
}

fn solve_torque(aff: Affine, pred: vec3<real>, rho: real, nu: real, integral: real, em_prev: real, hh: real, tau_start: real, anchor_u0: real, anchor_at0: real) -> Solved {
    let es = pred.x;
    let eds = pred.y;
    let zs = pred.z;
    let e0 = es - aff.kappa_aef * zs;
    let d0 = eds - aff.kappa_adf * zs;
    var root = solve_law(aff.e1, aff.d1, e0, d0, rho, nu, integral, em_prev, hh, tau_start, anchor_u0, anchor_at0);
    let limit_f = force_limited();
    if (limit_f) {
        let f_lin = -(aff.kappa * zs) - aff.kappa_azt * root.tau;
        if (abs(f_lin) > pr[P_F_MAX]) {
            let fs = limit_force(f_lin).f;
            root = solve_law(aff.et, aff.dt, es + aff.ef * fs, eds + aff.df * fs, rho, nu, integral, em_prev, hh, tau_start, root.anchor_u, root.anchor_at);
        }
    }
    let lim = limit_torque(root.tau, tau_start, hh);
    let tau = lim.tau;
    var k_law = root.k_law;
    if (lim.limited) {
        k_law = real(0.0);
    }
    if (limit_f) {
        let fl = limit_force(-(aff.kappa * zs) - aff.kappa_azt * tau);
        let e_m = es + nu + aff.et * tau + aff.ef * fl.f;
        return Solved(tau, fl.f, e_m, root.clamped, k_law, root.anchor_u, root.anchor_at, lim.limited, fl.limited);
    }
    let e_m = e0 + nu + aff.e1 * tau;
    let f = -(aff.kappa * zs) - aff.kappa_azt * tau;
    return Solved(tau, f, e_m, root.clamped, k_law, root.anchor_u, root.anchor_at, lim.limited, false);
}

fn solve_law(e1: real, d1: real, e0: real, d0: real, rho: real, nu: real, integral: real, em_prev: real, hh: real, tau_start: real, anchor_u0: real, anchor_at0: real) -> LawRoot {
    let one = real(1.0);
    let half = real(0.5);
    let kp = pr[P_K_P];
    let kb = pr[P_K_B];
    let kr = pr[P_K_RATE];
    let ki = pr[P_K_I];
    let g = one + kr * d1;
    let k1 = kp + ki * hh * half;
    let c0 = kr * d0 + ki * (integral + hh * half * em_prev);
    let em_free = e0 + nu;
    let slope = g + k1 * e1;
    let offset = k1 * em_free + c0;
    var clamped = false;
    var k_law = kp;
    var anchor_u = anchor_u0;
    var anchor_at = anchor_at0;
    var tau: real;
    if (path_taken(BARRIER_PATH, kb > real(0.0))) {
        let gamma = kb / rho;
        let ul = pr[P_U_CLAMP];
        let bc = pr[P_BARRIER_AT_CLAMP];
        let tau_hi = (ul * rho - em_free) / e1;
        let tau_lo = (-(ul * rho) - em_free) / e1;
        let r_hi = slope * tau_hi + offset + gamma * bc;
        let r_lo = slope * tau_lo + offset - gamma * bc;
        if (r_hi < real(0.0)) {
            tau = -(offset + gamma * bc) / slope;
            clamped = true;
            k_law = law_stiffness(pr[P_DBARRIER_AT_CLAMP], rho);
        } else if (r_lo > real(0.0)) {
            tau = (gamma * bc - offset) / slope;
            clamped = true;
            k_law = law_stiffness(pr[P_DBARRIER_AT_CLAMP], rho);
        } else {
            var lo = tau_lo;
            var hi = tau_hi;
            var t = min(max(tau_start, lo), hi);
            var d_barrier = real(0.0);
            let two = real(2.0);
            let three = real(3.0);
            let six = real(6.0);
            for (var it = 0u; it < NEWTON_MAX_ITER; it = it + 1u) {
                let uu = (em_free + e1 * t) / rho;
                let an = atanh_anchored(uu, anchor_u, anchor_at);
                let at = an.at;
                anchor_u = an.anchor_u;
                anchor_at = an.anchor_at;
                let inv_q = one / ((one - uu) * (one + uu));
                d_barrier = (one + real(2.0) * uu * at) * inv_q * inv_q;
                let r = slope * t + offset + gamma * at * inv_q;
                if (r == real(0.0)) {
                    break;
                }
                if (r > real(0.0)) {
                    hi = t;
                } else {
                    lo = t;
                }
                // Halley's step, Newton's where its correction is large (see the mirror).
                let du_dt = e1 / rho;
                let rp = slope + gamma * d_barrier * du_dt;
                let g2 = ((at + at) * (one + three * uu * uu) + six * uu) * inv_q * inv_q * inv_q;
                let rpp = gamma * g2 * du_dt * du_dt;
                let newton_den = two * rp * rp;
                let halley_den = newton_den - r * rpp;
                var cubic = halley_den > rp * rp;
                let den = select(newton_den, halley_den, cubic);
                var tn = t - two * r * rp / den;
                if (!(tn >= lo && tn <= hi)) {
                    tn = half * (lo + hi);
                    cubic = false;
                }
                let step = abs(tn - t);
                t = tn;
                let du = step * du_dt;
                let tol = select(NEWTON_REL, HALLEY_REL, cubic);
                if (du <= tol * (one - abs((em_free + e1 * t) / rho)) || step <= NEWTON_ABS * abs(t)) {
                    break;
                }
            }
            tau = t;
            k_law = law_stiffness(d_barrier, rho);
        }
    } else {
        tau = -offset / slope;
    }
    return LawRoot(tau, clamped, k_law, anchor_u, anchor_at);
}

struct Command {
    cmd: real,
    clamped: bool,
}

fn explicit_command(e_m: real, rho: real, integral: real, edot: real) -> Command {
    let rest = torque_rest(pr[P_K_P], pr[P_K_B], pr[P_K_I], e_m, rho, integral, pr[P_CLAMP_DELTA]);
    return Command(rest.tau_rest - pr[P_K_RATE] * edot, rest.clamped);
}

fn ring_at(k: u32) -> real {
    return ring[(k & (dispatch.ring_slots - 1u)) * dispatch.n_instances + inst];
}

// (left limit, right limit) of the delayed torque at sample j.
fn delayed_torque(j: u32) -> vec2<real> {
    let dm = ur[U_DELAY_M];
    let phi = pr[P_DELAY_PHI];
    if (phi == real(0.0)) {
        if (j < dm) {
            return vec2<real>(real(0.0), real(0.0));
        } else if (j == dm) {
            return vec2<real>(real(0.0), ring_at(0u));
        }
        let val = ring_at(j - dm);
        return vec2<real>(val, val);
    } else if (j <= dm) {
        return vec2<real>(real(0.0), real(0.0));
    }
    let val = (real(1.0) - phi) * ring_at(j - dm) + phi * ring_at(j - dm - 1u);
    return vec2<real>(val, val);
}

// The height of the hat at the delayed torque's kink inside step n (see the mirror's
// `delayed_kink`): 0 on the grid, at the switch-on and before it.
fn delayed_kink(n: u32, tau_start: real, tau_end: real) -> real {
    let dm = ur[U_DELAY_M];
    let phi = pr[P_DELAY_PHI];
    if (phi == real(0.0) || n <= dm) {
        return real(0.0);
    }
    return ring_at(n - dm) - ((real(1.0) - phi) * tau_start + phi * tau_end);
}

struct StepOut {
    // The step was not taken (STIFF_STEPS_STALL met a stiff step): state unchanged.
    stalled: bool,
    sub_peak: real,
    tau: real,
    tau_left: real,
    f: real,
    clamped: bool,
    limited: bool,
    f_limited: bool,
    rho: real,
    // outputs() at the sample: (e, e_t, z_t(l), w(l)).
    o: vec4<real>,
}

// What a step knows before it propagates (the mirror's Knowns): the time functions and noise at
// its end, the known torques, whether it runs as sub-steps. GPU only: torque_at_end.
struct Knowns {
    rec0: vec3<real>,
    rho1: real,
    nu1: real,
    rate1: real,
    delayed: bool,
    // A delay shorter than the step is solved for, blended; a longer one is explicit.
    short_delay: bool,
    tau_start: real,
    tau_end_known: real,
    tail0: real,
    tail1: real,
    hat: real,
    // The delayed torque at t_{n+1} (left and right limits): history only (the delay spans at
    // least one step), so the command this step writes is not among it and it is read once.
    torque_at_end: vec2<real>,
    // Stiff at the start: sub-steps (STIFF_STEPS_STALL stops there instead).
    sub: bool,
    sub_ok: bool,
}

fn step_knowns(n: u32) -> Knowns {
    let rec0 = vec3<real>(st[S_RHO_P], st[S_SINE_C], st[S_SINE_S]);
    advance_grid_time_functions(&pr, &st, n);
    let tf1 = grid_time_functions(&pr, &st, n + 1u);
    let rho1 = tf1.x;
    let sine1 = tf1.y;
    let nu1 = measured_noise(sine1, n + 1u, real(0.0));
    let rate1 = rate_offset(n + 1u, real(0.0));
    let delayed = is_delayed();
    let short_delay = delayed && ur[U_DELAY_M] == 0u;
    let explicit_delay = delayed && !short_delay;
    let switch_on = delayed && n == ur[U_SWITCH_STEP];
    var tau_start = st[S_TAU];
    var tau_end_known = real(0.0);
    var tail0 = real(0.0);
    var tail1 = real(0.0);
    var hat = real(0.0);
    var torque_at_end = vec2<real>(real(0.0), real(0.0));
    if (explicit_delay) {
        torque_at_end = delayed_torque(n + 1u);
        let end = torque_at_end.x;
        if (switch_on) {
            tau_start = real(0.0);
            tail0 = ring_at(0u);
            tail1 = end;
        } else {
            tau_end_known = end;
            hat = delayed_kink(n, tau_start, end);
        }
    } else if (switch_on) {
        tau_start = real(0.0);
        tail0 = ring_at(0u);
    } else if (short_delay) {
        hat = delayed_kink(n, tau_start, real(0.0));
    }
    let sub_ok = !delayed || (short_delay && pr[P_BLEND_SUB] > real(0.0) && !switch_on);
    let stiff_at_start = sub_ok && st[S_K_LAW] > pr[P_K_STIFF];
    return Knowns(rec0, rho1, nu1, rate1, delayed, short_delay, tau_start, tau_end_known, tail0, tail1, hat, torque_at_end, stiff_at_start, sub_ok);
}

// One grid step n -> n+1, every kind in one loop (one copy of the propagation and the solve keeps
// the kernel small): a first pass over the whole step, redone in sub-steps where stiff.
fn advance_step(n: u32) -> StepOut {
    let kn = step_knowns(n);
    if (STIFF_STEPS == STIFF_STEPS_STALL && kn.sub) {
        return stalled_step(kn);
    }
    return advance_step_from(n, kn);
}

// GPU only: STIFF_STEPS_STALL met a stiff step: the grid recurrences back at the step's start, the
// state otherwise untouched.
fn stalled_step(kn: Knowns) -> StepOut {
    st[S_RHO_P] = kn.rec0.x;
    st[S_SINE_C] = kn.rec0.y;
    st[S_SINE_S] = kn.rec0.z;
    return StepOut(true, real(0.0), kn.tau_start, kn.tau_start, st[S_F], false, false, false, kn.rho1, vec4<real>());
}

// The passes over the step (run_pass, each from the state at the step's start), then the state
// written back (write_step_state).
fn advance_step_from(n: u32, kn: Knowns) -> StepOut {
    var x_save: array<real, MODE_SLOTS>;
    var v_save: array<real, MODE_SLOTS>;
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        x_save[k] = x[k];
        v_save[k] = v[k];
    }
    var sub = kn.sub && STIFF_STEPS == STIFF_STEPS_RUN;
    var run: StepRun;
    for (var attempt = 0u; attempt < 2u; attempt = attempt + 1u) {
        for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
            x[k] = x_save[k];
            v[k] = v_save[k];
        }
        let done = run_pass(n, kn, sub, start_pass(n, kn));
        run = done.run;
        if (!done.redo) {
            break;
        }
        if (STIFF_STEPS == STIFF_STEPS_STALL) {
            for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
                x[k] = x_save[k];
                v[k] = v_save[k];
            }
            return stalled_step(kn);
        }
        sub = true;
    }
    write_step_state(n, kn, run);
    return run.out;
}

// The running values of a pass over the step at the end of its last (sub-)step (the mirror's
// StepRun): the sample so far, the measured error, the law's stiffness, the integral, the atanh
// anchor and the last command (a delay shorter than the step blends it into the end torque).
struct StepRun {
    out: StepOut,
    em: real,
    k_law: real,
    integral: real,
    anchor_u: real,
    anchor_at: real,
    cmd: real,
}

// One (sub-)step of a pass (the mirror's SubStep): sub-stepped, ZOH of the end torque, its length,
// the blend's share, and rho, the noise and the rate sensor's error at its end.
struct SubStep {
    sub: bool,
    zoh: bool,
    hh: real,
    blend: real,
    rho: real,
    nu: real,
    rate: real,
}

// A pass and whether it must be redone in sub-steps.
struct PassOut {
    run: StepRun,
    redo: bool,
}

fn start_pass(n: u32, kn: Knowns) -> StepRun {
    var cmd = real(0.0);
    if (kn.short_delay) {
        cmd = ring_at(n);
    }
    let out = StepOut(false, real(0.0), kn.tau_start, kn.tau_start, st[S_F], false, false, false, kn.rho1, vec4<real>());
    return StepRun(out, st[S_EM_PREV], st[S_K_LAW], st[S_INTEGRAL], st[S_ATANH_U], st[S_ATANH_AT], cmd);
}

fn run_pass(n: u32, kn: Knowns, sub: bool, run0: StepRun) -> PassOut {
    var run = run0;
    let explicit_delay = kn.delayed && !kn.short_delay;
    var nsub = 1u;
    var hh = pr[P_DT];
    if (sub) {
        nsub = ur[U_SUBSTEPS];
        hh = pr[P_H_SUB];
    }
    let blend = select(pr[P_DELAY_PHI], pr[P_BLEND_SUB], sub);
    var rec = kn.rec0;
    for (var j = 0u; j < nsub; j = j + 1u) {
        var rho_j = kn.rho1;
        var nu_j = kn.nu1;
        var rate_j = kn.rate1;
        if (j + 1u < nsub) {
            let tfj = sub_time_functions(&pr, &rec, n, j);
            let frac = real(j + 1u) * pr[P_INV_SUBSTEPS];
            rho_j = tfj.x;
            nu_j = measured_noise(tfj.y, n, frac);
            rate_j = rate_offset(n, frac);
        }
        let zoh = sub && run.k_law > pr[P_K_STIFF_SUB];
        let w = select(real(1.0), real(0.0), zoh);
        let pred = propagate(sub, kn.delayed, w, run.out.tau, run.out.f, kn.tau_end_known, kn.tail0, kn.tail1, select(kn.hat, real(0.0), sub));
        let ss = SubStep(sub, zoh, hh, blend, rho_j, nu_j, rate_j);
        if (explicit_delay) {
            run = explicit_sub_step(n, kn, run, ss, pred);
        } else {
            let solved = solved_sub_step(n, kn, run, ss, pred);
            if (solved.redo) {
                return solved;
            }
            run = solved.run;
        }
    }
    return PassOut(run, false);
}

fn explicit_sub_step(n: u32, kn: Knowns, run0: StepRun, ss: SubStep, pred: vec3<real>) -> StepRun {
    let half = real(0.5);
    var run = run0;
    // The end torque is known: the eliminated tip force, clamped where limited.
    var fl1 = ForceLimited(-(pr[P_SET_FOH + A_KAPPA] * pred.z), false);
    if (force_limited()) {
        fl1 = limit_force(fl1.f);
    }
    let f1 = fl1.f;
    let o = finish(false, false, false, real(0.0), real(0.0), f1);
    let em1 = o.x + kn.nu1;
    run.integral = run.integral + ss.hh * half * (run.em + em1);
    let c = explicit_command(em1, kn.rho1, run.integral, measured_rate(o.y, kn.rate1));
    // The actuator limits the delayed command: limits commute with a delay.
    let prev = ring[(n & (dispatch.ring_slots - 1u)) * dispatch.n_instances + inst];
    let lc = limit_torque(c.cmd, prev, ss.hh);
    ring[((n + 1u) & (dispatch.ring_slots - 1u)) * dispatch.n_instances + inst] = lc.tau;
    let lr = kn.torque_at_end;
    run.out = StepOut(false, real(0.0), lr.y, lr.x, f1, c.clamped, lc.limited, fl1.limited, kn.rho1, o);
    run.em = em1;
    return run;
}

fn end_affine(tail_step: bool, ss: SubStep, kinked: bool) -> Affine {
    var aff = affine_at(P_SET_FOH);
    if (tail_step) {
        aff = affine_at(P_SET_TAIL);
    } else if (ss.sub) {
        aff = affine_sub(ss.zoh);
    } else if (kinked) {
        aff = affine_at(P_SET_BLEND);
    }
    return aff;
}

fn solve_end(run: StepRun, kn: Knowns, ss: SubStep, aff: Affine, pred: vec3<real>) -> Solved {
    if (kn.short_delay) {
        let bl = blend_inputs(aff, pred, ss.blend, run.cmd, force_limited());
        return solve_torque(bl.aff, law_predictions(bl.pred, ss.rate), ss.rho, ss.nu, run.integral, run.em, ss.hh, run.cmd, run.anchor_u, run.anchor_at);
    }
    return solve_torque(aff, law_predictions(pred, ss.rate), ss.rho, ss.nu, run.integral, run.em, ss.hh, run.out.tau, run.anchor_u, run.anchor_at);
}

fn solved_sub_step(n: u32, kn: Knowns, run0: StepRun, ss: SubStep, pred: vec3<real>) -> PassOut {
    let half = real(0.5);
    var run = run0;
    let tail_step = kn.short_delay && n == ur[U_SWITCH_STEP];
    // A delay shorter than the step has its kink inside the full step (the blend set).
    let kinked = kn.short_delay && !ss.sub && !tail_step;
    let aff = end_affine(tail_step, ss, kinked);
    let sv = solve_end(run, kn, ss, aff, pred);
    if (!ss.sub && kn.sub_ok && sv.k_law > pr[P_K_STIFF]) {
        return PassOut(run, true);
    }
    // The applied end torque and the tip force: the solved ones, or from the blend.
    var tau_end = sv.tau;
    var f_end = sv.f;
    if (kn.short_delay) {
        tau_end = ss.blend * run.cmd + (real(1.0) - ss.blend) * sv.tau;
        // (A limited tip force's solve has the blend's relations: its force is the end's.)
        if (!force_limited()) {
            f_end = -(aff.kappa * pred.z) - aff.kappa_azt * tau_end;
        }
    }
    let o = finish(ss.sub, ss.zoh, tail_step, select(real(0.0), ss.blend, kinked), tau_end, f_end);
    run.integral = run.integral + ss.hh * half * (run.em + sv.e_m);
    var peak = run.out.sub_peak;
    if (ss.sub) {
        peak = rmax(run.out.sub_peak, abs(sv.e_m - ss.nu) / ss.rho);
    }
    run.out = StepOut(false, peak, tau_end, tau_end, f_end, run.out.clamped || sv.clamped, sv.limited, sv.f_limited, kn.rho1, o);
    run.cmd = sv.tau;
    run.em = sv.e_m;
    run.k_law = sv.k_law;
    run.anchor_u = sv.anchor_u;
    run.anchor_at = sv.anchor_at;
    return PassOut(run, false);
}

fn write_step_state(n: u32, kn: Knowns, run: StepRun) {
    if (kn.short_delay) {
        ring[((n + 1u) & (dispatch.ring_slots - 1u)) * dispatch.n_instances + inst] = run.cmd;
    }
    st[S_TAU] = run.out.tau;
    st[S_F] = run.out.f;
    st[S_K_LAW] = run.k_law;
    st[S_INTEGRAL] = run.integral;
    st[S_EM_PREV] = run.em;
    st[S_ATANH_U] = run.anchor_u;
    st[S_ATANH_AT] = run.anchor_at;
}

fn initial_sample() -> StepOut {
    let tf0 = grid_time_functions(&pr, &st, 0u);
    let nu0 = measured_noise(tf0.y, 0u, real(0.0));
    let o = outputs();
    let em0 = o.x + nu0;
    let c0 = explicit_command(em0, tf0.x, real(0.0), measured_rate(o.y, rate_offset(0u, real(0.0))));
    // The actuator starts from rest: under a slew limit the first torque is 0.
    let lc = limit_torque(c0.cmd, real(0.0), real(0.0));
    let c = Command(lc.tau, c0.clamped);
    let f0 = -(pr[P_K_TIP] * o.z);
    var tau = c.cmd;
    if (is_delayed()) {
        ring[inst] = c.cmd;
        tau = real(0.0);
    }
    st[S_TAU] = tau;
    st[S_F] = f0;
    // The law's stiffness at the start: its proportional part (see the mirror).
    st[S_K_LAW] = pr[P_K_P];
    st[S_EM_PREV] = em0;
    return StepOut(false, real(0.0), tau, tau, f0, c.clamped, lc.limited, false, tf0.x, o);
}

// Samples n0..n1; returns the next sample to fold: n1, a stalled step's end, or past the last
// sample once the instance has diverged (it has nothing left to do).
fn run_steps(n0: u32, n1: u32) -> u32 {
    let cfg = MetricConfig(pr[P_DT], dispatch.last_step, dispatch.residual_start, pr[P_SETTLE_TOL], pr[P_THETA_D], pr[P_TIP_BOUND]);
    for (var n = n0; n < n1; n = n + 1u) {
        if (m[M_DIVERGED] > real(0.0)) {
            return dispatch.last_step + 1u;
        }
        var out: StepOut;
        let sampled = is_sampled();
        let peaks_before = vec2<real>(m[M_TAU_MAX], m[M_F_MAX]);
        var held = vec2<real>(real(0.0), real(0.0));
        if (n == 0u) {
            if (sampled) {
                out = first_sampled_sample();
            } else {
                out = initial_sample();
            }
        } else if (sampled) {
            let ss = advance_sampled_step(n - 1u);
            out = ss.out;
            held = ss.peaks;
        } else {
            out = advance_step(n - 1u);
            if (out.stalled) {
                return n;
            }
        }
        let o = out.o;
        let e = o.x;
        let w_tip = o.w;
        let t = real(n) * pr[P_DT];
        // Named, field by field (the struct is generated from src/metrics/sample.rs; a field
        // left out would read 0: tests/sample_layout.rs checks that every one is set).
        var sample: Sample;
        sample.n = n;
        sample.t = t;
        sample.e = e;
        sample.rho = out.rho;
        sample.w_tip = w_tip;
        sample.tau = out.tau;
        sample.tau_left = out.tau_left;
        sample.f = out.f;
        sample.clamped = out.clamped;
        sample.limited = out.limited;
        sample.f_limited = out.f_limited;
        // Peaks between samples (stiff sub-steps) count too; metrics_update keeps the verdict rule.
        if (n > 0u) {
            m[M_MAX_E_OVER_RHO] = rmax(m[M_MAX_E_OVER_RHO], out.sub_peak);
        }
        if (!metrics_update(&m, sample, cfg)) {
            return dispatch.last_step + 1u;
        }
        // A held input's peaks: the largest held values (the mirror's `fold_held_peaks`).
        if (sampled && n > 0u) {
            m[M_TAU_MAX] = max(peaks_before.x, held.x);
            m[M_F_MAX] = max(peaks_before.y, held.y);
        }
        // A saturated torque peaks at the limit (the mirror's `cap_torque_peak`).
        if (path_taken(LIMIT_PATH, pr[P_TAU_LIMITED] != real(0.0))) {
            m[M_TAU_MAX] = rmin(m[M_TAU_MAX], pr[P_TAU_MAX]);
            m[M_F_MAX] = rmin(m[M_F_MAX], pr[P_F_MAX]);
        }
        // A delayed torque's switch-on value (the mirror's `fold_switch_on_peak`).
        if (n == 0u && is_delayed() && ur[U_DELAY_M] < dispatch.last_step) {
            m[M_TAU_MAX] = rmax(m[M_TAU_MAX], abs(ring_at(0u)));
        }
        let slot = ur[U_TRAJ_SLOT];
        if (slot != NO_TRAJECTORY && n % dispatch.decimate == 0u) {
            let base = (slot * dispatch.traj_samples + n / dispatch.decimate) * TRAJ_COLS;
            traj[base + 0u] = t;
            traj[base + 1u] = e + pr[P_THETA_D];
            traj[base + 2u] = o.y;
            traj[base + 3u] = e;
            traj[base + 4u] = out.rho;
            traj[base + 5u] = w_tip;
            traj[base + 6u] = out.tau;
            traj[base + 7u] = out.f;
        }
    }
    return n1;
}

@compute @workgroup_size(64)
fn modal_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let count = dispatch.n_instances;
    if (i >= count) {
        return;
    }
    inst = i;
    for (var k = 0u; k < P_MODE0; k = k + 1u) {
        pr[k] = params[k * count + i];
    }
    for (var k = 0u; k < MODE_SLOTS * MC; k = k + 1u) {
        mc[k] = params[(P_MODE0 + k) * count + i];
    }
    for (var k = 0u; k < U_COUNT; k = k + 1u) {
        ur[k] = uparams[k * count + i];
    }
    for (var k = 0u; k < S_X0; k = k + 1u) {
        st[k] = state[k * count + i];
    }
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        x[k] = state[(S_X0 + k) * count + i];
        v[k] = state[(S_X0 + MODE_SLOTS + k) * count + i];
    }
    for (var k = 0u; k < M_COUNT; k = k + 1u) {
        m[k] = metrics[k * count + i];
    }
    var n0 = dispatch.step0;
    var n1 = min(dispatch.step0 + dispatch.step_count, dispatch.last_step + 1u);
    if (dispatch.pair_budget != 0u) {
        // A pair: each instance continues from its own sample, each pipeline within its budget
        // (long dispatches do not complete on some adapters). The full one runs the steps the
        // stalling one left, up to the pair's frontier (catch-up pairs: the last sample), and
        // at most pair_budget of them: they may be sub-stepped.
        n0 = resume[i];
        if (STIFF_STEPS == STIFF_STEPS_RUN) {
            n1 = min(n0 + dispatch.pair_budget, n1);
        } else {
            n1 = min(n0 + dispatch.step_count, dispatch.last_step + 1u);
        }
    }
    resume[i] = run_steps(n0, n1);
    for (var k = 0u; k < S_X0; k = k + 1u) {
        state[k * count + i] = st[k];
    }
    for (var k = 0u; k < MODE_SLOTS; k = k + 1u) {
        state[(S_X0 + k) * count + i] = x[k];
        state[(S_X0 + MODE_SLOTS + k) * count + i] = v[k];
    }
    for (var k = 0u; k < M_COUNT; k = k + 1u) {
        metrics[k * count + i] = m[k];
    }
}
