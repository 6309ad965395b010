// The per-instance metric accumulator. Mirror: src/kernels/shared/metrics.rs (`refine_peak`,
// `MetricConfig`, `sample_diverged`, `peak_values`, `peak_window_start`, `fold_peaks`,
// `metric_crossings`, `metric_totals`, `envelope_verdict`, `metrics_update`). As there,
// everything is an argument: `m` points to the instance's accumulator (the kernel's private
// array, loaded and stored by the kernel), `c` holds the run-wide constants. `peak_slots()` (the
// mirror's `PEAKS`) is generated with the slot constants from src/metrics.rs.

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

// `struct Sample` is generated from src/metrics/sample.rs and prepended with the slot constants.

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

// The peak-tracked quantities, in peak order (`M_PEAK_*`, the registry's column order): one line
// per peak. The loop over them counts with `q`, which the modal source's unroller leaves rolled.
fn peak_values(s: Sample, c: MetricConfig) -> array<real, M_PEAK_COUNT> {
    return array<real, M_PEAK_COUNT>(
        abs(s.e) / s.rho, // MAX_E_OVER_RHO
        s.e + c.theta_d, // THETA_MAX
        -s.w_tip, // TIP_MIN
        s.w_tip, // TIP_MAX
        abs(s.w_tip), // TIP_RESIDUAL
        abs(s.tau), // TAU_MAX
        abs(s.f), // F_MAX
    );
}

fn peak_window_start(q: u32, c: MetricConfig) -> u32 {
    if (peak_in_residual()[q]) {
        return c.residual_start;
    }
    return 0u;
}

fn fold_peaks(m: ptr<private, array<real, M_COUNT>>, now: array<real, M_PEAK_COUNT>, c: MetricConfig, n: u32) {
    let peaks = peak_slots();
    for (var q = 0u; q < M_PEAK_COUNT; q = q + 1u) {
        let start = peak_window_start(q, c);
        let prev = M_PEAK_PREV + 2u * q;
        if (n == start) {
            (*m)[peaks[q]] = now[q];
            (*m)[prev] = now[q];
            (*m)[prev + 1u] = now[q];
        } else if (n > start) {
            // The torque's parabola must not start before a delayed torque's switch-on.
            let tau_on = q != M_PEAK_TAU_MAX || (*m)[prev + 1u] != real(0.0);
            refine_peak(m, peaks[q], prev, now[q], n, n >= start + 2u && tau_on);
        }
    }
}

fn metric_crossings(m: ptr<private, array<real, M_COUNT>>, s: Sample, c: MetricConfig, violation_gap: real, settle_gap: real) {
    let zero = real(0.0);
    let dt = c.dt;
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

fn metric_totals(m: ptr<private, array<real, M_COUNT>>, s: Sample, c: MetricConfig, violation_gap: real) {
    let zero = real(0.0);
    let dt = c.dt;
    var weight = dt;
    if (s.n == 0u || s.n == c.last_step) {
        weight = dt * real(0.5);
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
}

// One verdict: max |e|/rho >= 1 exactly when a violation was recorded (see the mirror).
fn envelope_verdict(m: ptr<private, array<real, M_COUNT>>) {
    if ((*m)[M_FIRST_VIOLATION] >= real(0.0)) {
        (*m)[M_MAX_E_OVER_RHO] = rmax((*m)[M_MAX_E_OVER_RHO], real(1.0));
    } else {
        (*m)[M_MAX_E_OVER_RHO] = rmin((*m)[M_MAX_E_OVER_RHO], ONE_BELOW);
    }
}

// Returns false when the sample diverged (the accumulator then holds the flag and time).
fn metrics_update(m: ptr<private, array<real, M_COUNT>>, s: Sample, c: MetricConfig) -> bool {
    let zero = real(0.0);
    if (sample_diverged(s, c.tip_bound)) {
        (*m)[M_DIVERGED] = real(1.0);
        (*m)[M_DIVERGED_AT] = s.t;
        return false;
    }
    let abs_e = abs(s.e);
    let violation_gap = abs_e - s.rho;
    let settle_gap = abs_e - c.settle_tol;
    fold_peaks(m, peak_values(s, c), c, s.n);
    if (s.n == 0u) {
        if (violation_gap >= zero) {
            (*m)[M_FIRST_VIOLATION] = zero;
        }
    } else {
        metric_crossings(m, s, c, violation_gap, settle_gap);
    }
    if (s.n == 0u && settle_gap > zero) {
        (*m)[M_SETTLING_TIME] = zero;
    }
    metric_totals(m, s, c, violation_gap);
    envelope_verdict(m);
    (*m)[M_PREV_VIOLATION_GAP] = violation_gap;
    (*m)[M_PREV_SETTLE_GAP] = settle_gap;
    (*m)[M_SAMPLES] = (*m)[M_SAMPLES] + real(1.0);
    return true;
}
