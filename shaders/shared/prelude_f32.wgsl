// f32 kernels: the scalar type, and time functions evaluated afresh at every step (a recurrence
// would drift by n ulp over 1e5 steps) with the portable exp/sin of shared/portable.wgsl, so the
// GPU and the mirror do the same IEEE operations.
// Mirror: `time_functions`, `advance_time_functions` in src/kernels/shared/prelude.rs, `Real::TIME_FUNCTIONS_AFRESH = true`.
alias real = f32;
const ONE_BELOW: real = 0.99999994f; // 1 - 2^-24, the largest f32 below 1

fn time_functions(pr: ptr<private, Params>, st: ptr<private, State>, n: u32) -> vec2<real> {
    let nn = real(n);
    let rho = (*pr)[P_RHO_INF] + (*pr)[P_RHO_SPAN] * exp_portable((*pr)[P_NEG_BETA_DT] * nn);
    return vec2<real>(rho, (*pr)[P_SINE_AMP] * sin_reduced((*pr)[P_SINE_W_DT] * nn));
}

fn advance_time_functions(pr: ptr<private, Params>, st: ptr<private, State>) {}

// Not NaN and not infinite, from the exponent bits (robust even where a driver assumes no NaNs).
fn finite(x: real) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}
