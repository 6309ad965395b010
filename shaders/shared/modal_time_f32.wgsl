// Modal kernel, f32: the time functions rho(t) and the noise sine. On the grid: recurrences in the
// state, resynchronised afresh every TIME_RESYNC_STEPS steps (a recurrence alone would drift by
// n ulp over 1e5 steps; afresh at every step costs the portable exp and sin twice per step: the
// CPU backend's f32 modal run is 1.24x faster this way). On lavapipe it is no faster: llvmpipe
// runs the resync branch's exp/sin under a mask at every step, taken or not. Sub-steps: afresh
// with the portable exp/sin.
// Mirror: `grid_time_functions`, `advance_grid_time_functions`, `sub_time_functions` in
// src/kernels/shared/modal_time.rs, `Real::TIME_FUNCTIONS_AFRESH = true`.

fn grid_time_functions(pr: ptr<private, Params>, st: ptr<private, State>, n: u32) -> vec2<real> {
    return vec2<real>((*pr)[P_RHO_INF] + (*pr)[P_RHO_SPAN] * (*st)[S_RHO_P], (*pr)[P_SINE_AMP] * (*st)[S_SINE_S]);
}

// The state's exp(-beta t), cos and sin of omega_n t from step n to n + 1.
fn advance_grid_time_functions(pr: ptr<private, Params>, st: ptr<private, State>, n: u32) {
    let m = n + 1u;
    if (m % TIME_RESYNC_STEPS == 0u) {
        let mf = real(m);
        let arg = (*pr)[P_SINE_W_DT] * mf;
        (*st)[S_RHO_P] = exp_portable((*pr)[P_NEG_BETA_DT] * mf);
        (*st)[S_SINE_S] = sin_reduced(arg);
        (*st)[S_SINE_C] = sin_reduced(arg + real(1.5707963267948966));
    } else {
        (*st)[S_RHO_P] = (*st)[S_RHO_P] * (*pr)[P_RHO_Q];
        let c = (*st)[S_SINE_C];
        let sn = (*st)[S_SINE_S];
        (*st)[S_SINE_S] = sn * (*pr)[P_SINE_CD] + c * (*pr)[P_SINE_SD];
        (*st)[S_SINE_C] = c * (*pr)[P_SINE_CD] - sn * (*pr)[P_SINE_SD];
    }
}

fn sub_time_functions(pr: ptr<private, Params>, rec: ptr<function, vec3<real>>, n: u32, j: u32) -> vec2<real> {
    let arg_b = (*pr)[P_NEG_BETA_DT] * real(n) + (*pr)[P_NEG_BETA_H_SUB] * real(j + 1u);
    let rho = (*pr)[P_RHO_INF] + (*pr)[P_RHO_SPAN] * exp_portable(arg_b);
    let arg_s = (*pr)[P_SINE_W_DT] * real(n) + (*pr)[P_SINE_W_H_SUB] * real(j + 1u);
    return vec2<real>(rho, (*pr)[P_SINE_AMP] * sin_reduced(arg_s));
}
