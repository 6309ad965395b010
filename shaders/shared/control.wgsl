// The control laws in affine form. Mirror: src/kernels/shared/control.rs (`torque_rest`).

struct TorqueRest {
    tau_rest: real,
    clamped: bool,
}

fn torque_rest(k_p: real, k_b: real, k_i: real, e_m: real, rho: real, integral_e: real, delta: real) -> TorqueRest {
    var tau = -(k_p * e_m) - k_i * integral_e;
    var clamped = false;
    if (k_b > real(0.0)) {
        let tr = transform(e_m, rho, delta);
        tau = tau - k_b * tr.barrier;
        clamped = tr.clamped;
    }
    return TorqueRest(tau, clamped);
}
