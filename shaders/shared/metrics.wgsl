// The per-instance metric accumulator. Mirror: src/kernels/shared/metrics.rs (`refine_peak`,
// `MetricConfig`, `sample_diverged`, `metrics_update`). As there, everything is an argument: `m`
// points to the instance's accumulator (the kernel's private array, loaded and stored by the
// kernel), `c` holds the run-wide constants.

fn rmax(a: real, b: real) -> real {
    return select(a, b, b > a);
}

fn rmin(a: real, b: real) -> real {
    return select(a, b, b < a);
}

fn refine_peak(m: ptr<private, array<real, M_COUNT>>, max_slot: u32, prev: u32, x: real, n: u32, refine: bool) {
    let p1 = (*m)[prev];
    let p2 = (*m)[prev + 1u];
    if (n >= 2u && refine && p1 >= p2 && p1 >= x) {
        let curv = real(2.0) * p1 - p2 - x;
        if (curv > real(0.0)) {
            let d = p2 - x;
            let peak = p1 + d * d / (real(8.0) * curv);
            (*m)[max_slot] = rmax((*m)[max_slot], peak);
        }
    }
    (*m)[max_slot] = rmax((*m)[max_slot], x);
    (*m)[prev + 1u] = p1;
    (*m)[prev] = x;
}

struct Sample {
    n: u32,
    t: real,
    e: real,
    rho: real,
    w_tip: real,
    tau: real,
    tau_left: real,
    f: real,
    clamped: bool,
    limited: bool,
    f_limited: bool,
}

// Run-wide constants the accumulator needs.
struct MetricConfig {
    dt: real,
    last_step: u32,
    residual_start: u32,
    settle_tol: real,
    theta_d: real,
    tip_bound: real,
}

fn sample_diverged(s: Sample, tip_bound: real) -> bool {
    let e_ok = abs(s.e) < real(DIVERGED_E_RAD);
    let w_ok = abs(s.w_tip) < tip_bound;
    let u_ok = finite(s.tau) && finite(s.f) && abs(s.tau) < real(DIVERGED_INPUT) && abs(s.f) < real(DIVERGED_INPUT);
    return !(e_ok && w_ok && u_ok);
}

// Returns false when the sample diverged (the accumulator then holds the flag and time).
fn metrics_update(m: ptr<private, array<real, M_COUNT>>, s: Sample, c: MetricConfig) -> bool {
    let zero = real(0.0);
    let dt = c.dt;
    if (sample_diverged(s, c.tip_bound)) {
        (*m)[M_DIVERGED] = real(1.0);
        (*m)[M_DIVERGED_AT] = s.t;
        return false;
    }
    let abs_e = abs(s.e);
    let violation_gap = abs_e - s.rho;
    let settle_gap = abs_e - c.settle_tol;
    let theta = s.e + c.theta_d;
    var weight = dt;
    if (s.n == 0u || s.n == c.last_step) {
        weight = dt * real(0.5);
    }
    var now = array<real, 6>(abs_e / s.rho, theta, s.w_tip, -s.w_tip, abs(s.tau), abs(s.f));
    let peaks = array<u32, 6>(M_MAX_E_OVER_RHO, M_THETA_MAX, M_TIP_MAX, M_TIP_MIN, M_TAU_MAX, M_F_MAX);
    if (s.n == 0u) {
        for (var k = 0u; k < 6u; k = k + 1u) {
            (*m)[peaks[k]] = now[k];
            (*m)[M_PEAK_PREV + 2u * k] = now[k];
            (*m)[M_PEAK_PREV + 2u * k + 1u] = now[k];
        }
        if (violation_gap >= zero) {
            (*m)[M_FIRST_VIOLATION] = zero;
        }
    } else {
        for (var k = 0u; k < 6u; k = k + 1u) {
            // The torque's parabola must not start before a delayed torque's switch-on.
            let refine = k != M_TAU_PEAK || (*m)[M_PEAK_PREV + 2u * k + 1u] != zero;
            refine_peak(m, peaks[k], M_PEAK_PREV + 2u * k, now[k], s.n, refine);
        }
        let prev_v = (*m)[M_PREV_VIOLATION_GAP];
        if ((*m)[M_FIRST_VIOLATION] < zero && violation_gap >= zero) {
            (*m)[M_FIRST_VIOLATION] = s.t - dt + dt * (-prev_v) / (violation_gap - prev_v);
        }
        let prev_s = (*m)[M_PREV_SETTLE_GAP];
        if (settle_gap > zero) {
            (*m)[M_SETTLING_TIME] = s.t;
        } else if (prev_s > zero) {
            (*m)[M_SETTLING_TIME] = s.t - dt + dt * prev_s / (prev_s - settle_gap);
        }
    }
    if (s.n >= c.residual_start) {
        refine_peak(m, M_TIP_RESIDUAL, M_PEAK_PREV + 12u, abs(s.w_tip), s.n, s.n >= c.residual_start + 2u);
    }
    if (s.n == 0u && settle_gap > zero) {
        (*m)[M_SETTLING_TIME] = zero;
    }
    if (violation_gap >= zero) {
        (*m)[M_VIOLATION_TIME] = (*m)[M_VIOLATION_TIME] + weight;
    }
    if (s.limited) {
        (*m)[M_TAU_SATURATED] = (*m)[M_TAU_SATURATED] + weight;
    }
    if (s.f_limited) {
        (*m)[M_F_SATURATED] = (*m)[M_F_SATURATED] + weight;
    }
    (*m)[M_E_FINAL] = s.e;
    if (s.clamped) {
        (*m)[M_CLAMPED] = (*m)[M_CLAMPED] + real(1.0);
    }
    let half = dt * real(0.5);
    var w_before = half;
    if (s.n == 0u) {
        w_before = zero;
    }
    var w_after = half;
    if (s.n == c.last_step) {
        w_after = zero;
    }
    (*m)[M_EFFORT_TAU] = (*m)[M_EFFORT_TAU] + (w_before * s.tau_left * s.tau_left + w_after * s.tau * s.tau);
    (*m)[M_EFFORT_F] = (*m)[M_EFFORT_F] + weight * s.f * s.f;
    // One verdict: max |e|/rho >= 1 exactly when a violation was recorded (see the mirror).
    if ((*m)[M_FIRST_VIOLATION] >= zero) {
        (*m)[M_MAX_E_OVER_RHO] = rmax((*m)[M_MAX_E_OVER_RHO], real(1.0));
    } else {
        (*m)[M_MAX_E_OVER_RHO] = rmin((*m)[M_MAX_E_OVER_RHO], ONE_BELOW);
    }
    (*m)[M_PREV_VIOLATION_GAP] = violation_gap;
    (*m)[M_PREV_SETTLE_GAP] = settle_gap;
    (*m)[M_SAMPLES] = (*m)[M_SAMPLES] + real(1.0);
    return true;
}
