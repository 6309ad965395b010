// f32 kernels: the scalar type, and time functions evaluated afresh at every step (a recurrence
// would drift by n ulp over 1e5 steps) with the portable exp/sin of shared/portable.wgsl, so the
// GPU and the mirror do the same IEEE operations.
// Mirror: `time_functions` in src/scheme/step.rs, `Real::NATIVE_TIME_FUNCTIONS = true`.
alias real = f32;
const ONE_BELOW: real = 0.99999994f; // 1 - 2^-24, the largest f32 below 1

fn time_functions(n: u32) -> vec2<real> {
    let nn = real(n);
    let rho = pr[P_RHO_INF] + pr[P_RHO_SPAN] * exp_portable(pr[P_NEG_BETA_DT] * nn);
    var arg = pr[P_SINE_W_DT] * nn;
    // Reduce to [-pi, pi], the range of sin_portable.
    let turns = floor(arg * real(0.15915494309189535) + real(0.5));
    arg = arg - turns * real(6.283185307179586);
    return vec2<real>(rho, pr[P_SINE_AMP] * sin_portable(arg));
}

fn advance_time_functions() {}

// Not NaN and not infinite, from the exponent bits (robust even where a driver assumes no NaNs).
fn finite(x: real) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}
