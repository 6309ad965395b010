// The error transformation and the barrier rule. Mirror: src/kernels/shared/envelope.rs.

// atanh from +, -, *, /, sqrt only (f64 log is unreliable in WGSL): half-argument reduction until
// |y| < 1/8, then the series.
fn atanh_portable(x: real) -> real {
    let one = real(1.0);
    var y = x;
    var scale = one;
    for (var i = 0u; i < 12u; i = i + 1u) {
        if (abs(y) < SERIES_REACH) {
            break;
        }
        y = y / (one + sqrt((one - y) * (one + y)));
        scale = scale * real(2.0);
    }
    return scale * atanh_series(y);
}

const SERIES_REACH: real = real(0.125);

// atanh(y) for |y| < 1/8: the odd Taylor series to y^23 in Horner form. Each coefficient is
// `1.0 / k` in abstract float (f64) converted to real, as the mirror's `R::from_f64(1.0 / k)`: the
// same rounding in f32, and no division at run time.
fn atanh_series(y: real) -> real {
    let y2 = y * y;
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
    return y * s;
}

// (u - a) / (1 - u a), the denominator in the form without cancellation near the poles.
fn anchor_step(u: real, a: real) -> real {
    let one = real(1.0);
    var den: real;
    if (a >= real(0.0)) {
        den = (one - a) + a * (one - u);
    } else {
        den = (one + a) - a * (one + u);
    }
    return (u - a) / den;
}

// atanh(u) warm-started from the anchor (anchor_u, atanh(anchor_u)); a full evaluation where the
// step is beyond the series' reach, which becomes the anchor.
struct Anchored {
    at: real,
    anchor_u: real,
    anchor_at: real,
}

fn atanh_anchored(u: real, anchor_u: real, anchor_at: real) -> Anchored {
    let w = anchor_step(u, anchor_u);
    if (abs(w) < SERIES_REACH) {
        return Anchored(anchor_at + atanh_series(w), anchor_u, anchor_at);
    }
    let at = atanh_portable(u);
    return Anchored(at, u, at);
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
