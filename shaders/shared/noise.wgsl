// Deterministic sensor noise. Mirror: src/kernels/shared/noise.rs (same hash, same operation order).

fn hash_u32(x_in: u32) -> u32 {
    var x = x_in;
    x = x ^ (x >> 16u);
    x = x * 0x7feb352du;
    x = x ^ (x >> 15u);
    x = x * 0x846ca68bu;
    x = x ^ (x >> 16u);
    return x;
}

fn uniform24(h: u32) -> real {
    return real(h >> 8u) * real(5.960464477539063e-8); // 2^-24
}

fn knot_value(key: u32, k: u32, scale: real) -> real {
    let base = hash_u32(key ^ hash_u32(k));
    let u0 = uniform24(hash_u32(base));
    let u1 = uniform24(hash_u32(base + 1u));
    let u2 = uniform24(hash_u32(base + 2u));
    let u3 = uniform24(hash_u32(base + 3u));
    return ((u0 + u1) + (u2 + u3) - real(2.0)) * scale;
}

fn random_noise(key: u32, k: u32, frac: real, scale: real) -> real {
    let a = knot_value(key, k, scale);
    let b = knot_value(key, k + 1u, scale);
    return a + (b - a) * frac;
}
