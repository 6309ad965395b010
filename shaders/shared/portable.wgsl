// exp and sin from +, -, *, /, floor and exponent bits (pow2i and MIN_EXP2 come from the
// precision prelude). Mirror: src/kernels/shared/portable.rs.

fn exp_portable(x: real) -> real {
    let kf = floor(x * real(1.4426950408889634) + real(0.5));
    let k = i32(kf);
    if (k < MIN_EXP2) {
        return real(0.0);
    }
    let r = (x - kf * real(0.693145751953125)) - kf * real(1.4286068203094173e-6);
    var p = real(1.0 / 362880.0);
    let c = array<real, 9>(real(1.0 / 40320.0), real(1.0 / 5040.0), real(1.0 / 720.0), real(1.0 / 120.0),
                           real(1.0 / 24.0), real(1.0 / 6.0), real(0.5), real(1.0), real(1.0));
    for (var i = 0u; i < 9u; i = i + 1u) {
        p = p * r + c[i];
    }
    return p * pow2i(k);
}

fn sin_portable(x: real) -> real {
    let qf = floor(x * real(0.6366197723675814) + real(0.5));
    let r = (x - qf * real(1.5703125)) - qf * real(4.838267948966192e-4);
    let r2 = r * r;
    var s = real(-1.0 / 39916800.0);
    let cs = array<real, 5>(real(1.0 / 362880.0), real(-1.0 / 5040.0), real(1.0 / 120.0), real(-1.0 / 6.0), real(1.0));
    for (var i = 0u; i < 5u; i = i + 1u) {
        s = s * r2 + cs[i];
    }
    s = s * r;
    var c = real(1.0 / 479001600.0);
    let cc = array<real, 6>(real(-1.0 / 3628800.0), real(1.0 / 40320.0), real(-1.0 / 720.0), real(1.0 / 24.0), real(-0.5), real(1.0));
    for (var i = 0u; i < 6u; i = i + 1u) {
        c = c * r2 + cc[i];
    }
    let q = ((i32(qf) % 4) + 4) % 4;
    if (q == 0) {
        return s;
    } else if (q == 1) {
        return c;
    } else if (q == 2) {
        return -s;
    }
    return -c;
}

// sin(x) for any x: reduced to [-pi, pi] by whole turns. Mirror: `sin_reduced` in src/kernels/shared/portable.rs.
fn sin_reduced(x: real) -> real {
    let turns = floor(x * real(0.15915494309189535) + real(0.5));
    return sin_portable(x - turns * real(6.283185307179586));
}
