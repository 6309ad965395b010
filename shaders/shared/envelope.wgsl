// The error transformation and the barrier rule. Mirror: src/envelope.rs.

// atanh from +, -, *, /, sqrt only (f64 log is unreliable in WGSL): half-argument reduction, then
// the odd Taylor series to x^23.
fn atanh_portable(x: real) -> real {
    let one = real(1.0);
    var y = x;
    var scale = one;
    for (var i = 0u; i < 12u; i = i + 1u) {
        if (abs(y) < real(0.125)) {
            break;
        }
        y = y / (one + sqrt((one - y) * (one + y)));
        scale = scale * real(2.0);
    }
    let y2 = y * y;
    // Horner form of y (1 + y2/3 + ... + y2^11/23). Each coefficient is `1.0 / k` in abstract
    // float (f64) converted to real, as the mirror's `R::from_f64(1.0 / k)`: the same rounding in
    // f32, and no division at run time.
    var s = real(1.0 / 23.0);
    s = s * y2 + real(1.0 / 21.0);
    s = s * y2 + real(1.0 / 19.0);
    s = s * y2 + real(1.0 / 17.0);
    s = s * y2 + real(1.0 / 15.0);
    s = s * y2 + real(1.0 / 13.0);
    s = s * y2 + real(1.0 / 11.0);
    s = s * y2 + real(1.0 / 9.0);
    s = s * y2 + real(1.0 / 7.0);
    s = s * y2 + real(1.0 / 5.0);
    s = s * y2 + real(1.0 / 3.0);
    s = s * y2 + real(1.0 / 1.0);
    return scale * y * s;
}

struct Transformed {
    eps: real,
    barrier: real,
    clamped: bool,
}

fn transform(e: real, rho: real, delta: real) -> Transformed {
    let one = real(1.0);
    let limit = one - delta;
    let u_raw = e / rho;
    let clamped = !(abs(u_raw) < limit);
    var u = u_raw;
    if (clamped) {
        u = select(limit, -limit, u_raw < real(0.0));
    }
    let eps = atanh_portable(u);
    let barrier = eps / (rho * ((one - u) * (one + u)));
    return Transformed(eps, barrier, clamped);
}
