// The sweep kernel: one thread per instance, `dispatch.step_count` steps of the kernel scheme
// (FD beam + velocity Verlet with implicit control rate terms) from `dispatch.step0`, with the
// metrics accumulated as it goes and decimated trajectory samples for the instances that have a
// trajectory slot.
//
// CPU mirror: src/kernels/step.rs. Same functions in the same order: time_functions,
// measured_noise, elastic_forces, delayed_torque, evaluate, advance, run_steps.
// The host prepends the generated layout constants (src/scheme/layout.rs), `const NODES`, the
// precision prelude (shared/prelude_f64.wgsl or prelude_f32.wgsl) and the shared files, in the
// order of shaders/parts.rs; the shared functions take the tables they use as arguments.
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
    // Modal kernel only (pairs of dispatches); unused here.
    pair_budget: u32,
}

@group(0) @binding(0) var<uniform> dispatch: Dispatch;
@group(0) @binding(1) var<storage, read> params: array<real>;
@group(0) @binding(2) var<storage, read> uparams: array<u32>;
@group(0) @binding(3) var<storage, read_write> state: array<real>;
@group(0) @binding(4) var<storage, read_write> metrics: array<real>;
@group(0) @binding(5) var<storage, read_write> ring: array<real>;
@group(0) @binding(6) var<storage, read_write> traj: array<real>;

// The instance in private memory (the mirror's `InstanceState` and parameter row).
// The instance's tables, as the shared parts' pointer arguments name them.
alias Params = array<real, P_COUNT>;
alias State = array<real, S_W0>;

var<private> pr: Params;
var<private> ur: array<u32, U_COUNT>;
var<private> st: State;
var<private> w: array<real, NODES>;
var<private> v: array<real, NODES>;
var<private> m: array<real, M_COUNT>;
var<private> inst: u32;
// Outputs of `evaluate` (the mirror's `Evaluated`).
var<private> force: array<real, NODES>;
var<private> w_dd: array<real, NODES>;
var<private> v_n: array<real, NODES>;

struct Evaluated {
    t: real,
    rho: real,
    e_m: real,
    edot: real,
    tau: real,
    tau_left: real,
    tau_cmd: real,
    f: real,
    clamped: bool,
    theta_dd: real,
}

fn measured_noise(sine: real, n: u32) -> real {
    var noise = sine;
    if (ur[U_RANDOM_ON] != 0u) {
        let spk = ur[U_STEPS_PER_KNOT];
        let frac = real(n % spk) * pr[P_INV_STEPS_PER_KNOT];
        noise = noise + random_noise(ur[U_NOISE_KEY], n / spk, frac, pr[P_RANDOM_SCALE]);
    }
    return noise;
}

// Internal nodal forces into `force`; returns the hub moment G = -sum (x_j + r) F_j.
fn elastic_forces() -> real {
    let inv_h2 = pr[P_INV_H2];
    var kappa: array<real, NODES + 2u>;
    kappa[0] = real(2.0) * w[0] * inv_h2;
    for (var i = 1u; i < NODES; i = i + 1u) {
        var w_prev = real(0.0);
        if (i > 1u) {
            w_prev = w[i - 2u];
        }
        kappa[i] = (w[i] - real(2.0) * w[i - 1u] + w_prev) * inv_h2;
    }
    kappa[NODES] = real(0.0);
    kappa[NODES + 1u] = real(0.0);
    let scale = pr[P_EI2_OVER_H];
    let h = pr[P_H];
    let r = pr[P_R_HUB];
    var moment = real(0.0);
    for (var j = 1u; j <= NODES; j = j + 1u) {
        let fj = -(scale * (kappa[j - 1u] - real(2.0) * kappa[j] + kappa[j + 1u]));
        force[j - 1u] = fj;
        let arm = real(j) * h + r;
        moment = moment - arm * fj;
    }
    return moment;
}

fn ring_at(k: u32) -> real {
    return ring[(k % dispatch.ring_slots) * dispatch.n_instances + inst];
}

fn delayed_torque(n: u32) -> real {
    if (ur[U_DELAY_ON] == 0u) {
        return real(0.0);
    }
    let dm = ur[U_DELAY_M];
    let phi = pr[P_DELAY_PHI];
    var tau = real(0.0);
    if (dm >= 1u && n >= dm) {
        tau = tau + (real(1.0) - phi) * ring_at(n - dm);
    }
    if (n > dm) {
        tau = tau + phi * ring_at(n - dm - 1u);
    }
    return tau;
}

fn evaluate(n: u32) -> Evaluated {
    let half_dt = pr[P_HALF_DT];
    let t = real(n) * pr[P_DT];
    let tf = time_functions(&pr, &st, n);
    let rho = tf.x;
    let e_m = st[S_E] + measured_noise(tf.y, n);
    var integral = st[S_INTEGRAL];
    if (n > 0u) {
        integral = integral + half_dt * (st[S_EM_PREV] + e_m);
    }
    let moment = elastic_forces();
    let rest = torque_rest(pr[P_K_P], pr[P_K_B], pr[P_K_I], e_m, rho, integral, pr[P_CLAMP_DELTA]);
    let tau_past = delayed_torque(n);
    // Left limit 0 for the half-kick arriving at the delayed torque's switch-on (see the mirror).
    let switch_on = ur[U_DELAY_ON] != 0u && n == ur[U_DELAY_M] && pr[P_DELAY_PHI] == real(0.0);
    var tau_past_left = tau_past;
    if (switch_on) {
        tau_past_left = real(0.0);
    }
    let c_cur = pr[P_DELAY_C_CUR];
    let inv_j0 = pr[P_INV_J0];
    let inv_tip_mass = pr[P_INV_TIP_MASS];
    let l_plus_r = pr[P_L_PLUS_R];
    let f_tip = force[NODES - 1u];
    var edot: real;
    var u_tip: real;
    if (n == 0u) {
        edot = st[S_EDOT];
        u_tip = l_plus_r * st[S_EDOT] + v[NODES - 1u];
    } else {
        edot = (st[S_EDOT] + half_dt * ((c_cur * rest.tau_rest + tau_past_left + moment) * inv_j0)) * pr[P_HUB_IMPLICIT];
        let u_half = l_plus_r * st[S_EDOT] + v[NODES - 1u];
        u_tip = (u_half + half_dt * f_tip * inv_tip_mass) * pr[P_TIP_IMPLICIT];
    }
    let tau_cmd = rest.tau_rest - pr[P_K_RATE] * edot;
    let tau = c_cur * tau_cmd + tau_past;
    let tau_left = c_cur * tau_cmd + tau_past_left;
    let f = -(pr[P_K_TIP] * u_tip);
    let theta_dd = (tau + moment) * inv_j0;
    let theta_dd_left = (tau_left + moment) * inv_j0;
    let h = pr[P_H];
    let r = pr[P_R_HUB];
    let inv_node_mass = pr[P_INV_NODE_MASS];
    for (var j = 1u; j <= NODES; j = j + 1u) {
        let arm = real(j) * h + r;
        var a_abs: real;
        if (j == NODES) {
            a_abs = (force[j - 1u] + real(2.0) * f) * inv_tip_mass;
        } else {
            a_abs = force[j - 1u] * inv_node_mass;
        }
        w_dd[j - 1u] = a_abs - arm * theta_dd;
        if (n == 0u) {
            v_n[j - 1u] = v[j - 1u];
        } else {
            v_n[j - 1u] = v[j - 1u] + half_dt * (a_abs - arm * theta_dd_left);
        }
    }
    st[S_INTEGRAL] = integral;
    return Evaluated(t, rho, e_m, edot, tau, tau_left, tau_cmd, f, rest.clamped, theta_dd);
}

fn advance(ev: Evaluated) {
    let dt = pr[P_DT];
    let half_dt = pr[P_HALF_DT];
    let edot_half = ev.edot + half_dt * ev.theta_dd;
    st[S_E] = st[S_E] + dt * edot_half;
    st[S_EDOT] = edot_half;
    for (var j = 0u; j < NODES; j = j + 1u) {
        let v_half = v_n[j] + half_dt * w_dd[j];
        w[j] = w[j] + dt * v_half;
        v[j] = v_half;
    }
    st[S_EM_PREV] = ev.e_m;
    advance_time_functions(&pr, &st);
}

fn run_steps(n0: u32, n1: u32) {
    let cfg = MetricConfig(pr[P_DT], dispatch.last_step, dispatch.residual_start, pr[P_SETTLE_TOL], pr[P_THETA_D], pr[P_TIP_BOUND]);
    for (var n = n0; n < n1; n = n + 1u) {
        if (m[M_DIVERGED] > real(0.0)) {
            return;
        }
        let ev = evaluate(n);
        let e = st[S_E];
        let w_tip = w[NODES - 1u];
        // Named, field by field (the struct is generated from src/metrics/sample.rs; a field
        // left out would read 0: tests/sample_layout.rs checks that every one is set).
        var sample: Sample;
        sample.n = n;
        sample.t = ev.t;
        sample.e = e;
        sample.rho = ev.rho;
        sample.w_tip = w_tip;
        sample.tau = ev.tau;
        sample.tau_left = ev.tau_left;
        sample.f = ev.f;
        sample.clamped = ev.clamped;
        sample.limited = false;
        sample.f_limited = false;
        if (!metrics_update(&m, sample, cfg)) {
            return;
        }
        if (dispatch.ring_slots > 0u) {
            ring[(n % dispatch.ring_slots) * dispatch.n_instances + inst] = ev.tau_cmd;
        }
        let slot = ur[U_TRAJ_SLOT];
        if (slot != NO_TRAJECTORY && n % dispatch.decimate == 0u) {
            let base = (slot * dispatch.traj_samples + n / dispatch.decimate) * TRAJ_COLS;
            traj[base + 0u] = ev.t;
            traj[base + 1u] = e + pr[P_THETA_D];
            traj[base + 2u] = ev.edot;
            traj[base + 3u] = e;
            traj[base + 4u] = ev.rho;
            traj[base + 5u] = w_tip;
            traj[base + 6u] = ev.tau;
            traj[base + 7u] = ev.f;
        }
        advance(ev);
    }
}

@compute @workgroup_size(64)
fn step_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let count = dispatch.n_instances;
    if (i >= count) {
        return;
    }
    inst = i;
    for (var k = 0u; k < P_COUNT; k = k + 1u) {
        pr[k] = params[k * count + i];
    }
    for (var k = 0u; k < U_COUNT; k = k + 1u) {
        ur[k] = uparams[k * count + i];
    }
    for (var k = 0u; k < S_W0; k = k + 1u) {
        st[k] = state[k * count + i];
    }
    for (var j = 0u; j < NODES; j = j + 1u) {
        w[j] = state[(S_W0 + j) * count + i];
        v[j] = state[(S_W0 + NODES + j) * count + i];
    }
    for (var k = 0u; k < M_COUNT; k = k + 1u) {
        m[k] = metrics[k * count + i];
    }
    let n1 = min(dispatch.step0 + dispatch.step_count, dispatch.last_step + 1u);
    run_steps(dispatch.step0, n1);
    for (var k = 0u; k < S_W0; k = k + 1u) {
        state[k * count + i] = st[k];
    }
    for (var j = 0u; j < NODES; j = j + 1u) {
        state[(S_W0 + j) * count + i] = w[j];
        state[(S_W0 + NODES + j) * count + i] = v[j];
    }
    for (var k = 0u; k < M_COUNT; k = k + 1u) {
        metrics[k * count + i] = m[k];
    }
}
