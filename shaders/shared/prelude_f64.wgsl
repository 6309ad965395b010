// f64 kernels: the scalar type, and time functions by recurrence. WGSL's f64 exp/log/sin compile
// but return garbage on lavapipe (GLSL.std.450 defines them for 16/32-bit floats only), so
// rho(t) and the noise sine come from state carried step to step (DESIGN.md section 4).
// Mirror: `time_functions`, `advance_time_functions` in src/kernels/shared/prelude.rs, `Real::TIME_FUNCTIONS_AFRESH = false`.
alias real = f64;
const ONE_BELOW: real = 0.9999999999999999lf; // 1 - 2^-53, the largest f64 below 1

fn time_functions(pr: ptr<private, Params>, st: ptr<private, State>, n: u32) -> vec2<real> {
    let rho = (*pr)[P_RHO_INF] + (*pr)[P_RHO_SPAN] * (*st)[S_RHO_P];
    return vec2<real>(rho, (*pr)[P_SINE_AMP] * (*st)[S_SINE_S]);
}

fn advance_time_functions(pr: ptr<private, Params>, st: ptr<private, State>) {
    (*st)[S_RHO_P] = (*st)[S_RHO_P] * (*pr)[P_RHO_Q];
    let c = (*st)[S_SINE_C];
    let sn = (*st)[S_SINE_S];
    (*st)[S_SINE_S] = sn * (*pr)[P_SINE_CD] + c * (*pr)[P_SINE_SD];
    (*st)[S_SINE_C] = c * (*pr)[P_SINE_CD] - sn * (*pr)[P_SINE_SD];
}

// Not NaN and not infinite (NaN fails the comparison).
fn finite(x: real) -> bool {
    return abs(x) <= real(1.7976931348623157e308);
}
