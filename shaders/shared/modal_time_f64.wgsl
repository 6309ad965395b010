// Modal kernel, f64: the time functions rho(t) and the noise sine by recurrences: on the grid in the
// state (the prelude's), at the end of sub-step j of step n in local ones (rec = exp(-beta t), cos
// and sin of omega_n t). Mirror: `grid_time_functions`, `advance_grid_time_functions`,
// `sub_time_functions` in src/kernels/shared/modal_time.rs, `Real::TIME_FUNCTIONS_AFRESH = false`.

fn grid_time_functions(pr: ptr<private, Params>, st: ptr<private, State>, n: u32) -> vec2<real> {
    return time_functions(pr, st, n);
}

fn advance_grid_time_functions(pr: ptr<private, Params>, st: ptr<private, State>, n: u32) {
    advance_time_functions(pr, st);
}

fn sub_time_functions(pr: ptr<private, Params>, rec: ptr<function, vec3<real>>, n: u32, j: u32) -> vec2<real> {
    (*rec).x = (*rec).x * (*pr)[P_RHO_Q_SUB];
    let c = (*rec).y;
    let sn = (*rec).z;
    (*rec).z = sn * (*pr)[P_SINE_CD_SUB] + c * (*pr)[P_SINE_SD_SUB];
    (*rec).y = c * (*pr)[P_SINE_CD_SUB] - sn * (*pr)[P_SINE_SD_SUB];
    return vec2<real>((*pr)[P_RHO_INF] + (*pr)[P_RHO_SPAN] * (*rec).x, (*pr)[P_SINE_AMP] * (*rec).z);
}
