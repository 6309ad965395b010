// Modal kernel, f32: time functions at the end of sub-step j of step n, afresh with the portable
// exp/sin. Mirror: `sub_time_functions` in src/scheme/modal/step.rs, `Real::TIME_FUNCTIONS_AFRESH = true`.

fn sub_time_functions(rec: ptr<function, vec3<real>>, n: u32, j: u32) -> vec2<real> {
    let arg_b = pr[P_NEG_BETA_DT] * real(n) + pr[P_NEG_BETA_H_SUB] * real(j + 1u);
    let rho = pr[P_RHO_INF] + pr[P_RHO_SPAN] * exp_portable(arg_b);
    let arg_s = pr[P_SINE_W_DT] * real(n) + pr[P_SINE_W_H_SUB] * real(j + 1u);
    return vec2<real>(rho, pr[P_SINE_AMP] * sin_reduced(arg_s));
}
