// 2^k, f64, by binary powering (WGSL has no 64-bit integers to build the exponent bits): every
// product is a power of two, so the result is exact. Mirror: src/kernels/shared/pow2.rs.
const MIN_EXP2: i32 = -1022;

fn pow2i(k: i32) -> real {
    var b = real(2.0);
    if (k < 0) {
        b = real(0.5);
    }
    var e = u32(abs(k));
    var r = real(1.0);
    loop {
        if (e == 0u) {
            break;
        }
        if ((e & 1u) != 0u) {
            r = r * b;
        }
        b = b * b;
        e = e >> 1u;
    }
    return r;
}
