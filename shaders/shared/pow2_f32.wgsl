// 2^k from the exponent bits, f32 (exact). Mirror: src/kernels/shared/pow2.rs.
const MIN_EXP2: i32 = -126;

fn pow2i(k: i32) -> real {
    return bitcast<f32>(u32(k + 127) << 23u);
}
