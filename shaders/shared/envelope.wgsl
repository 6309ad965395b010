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
    var s = real(1.0) / real(23.0);
    for (var k = 21; k > 0; k = k - 2) {
        s = s * y2 + real(1.0) / real(k);
    }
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
