//! CPU mirror of `shaders/shared/modal_time_f64.wgsl` and `shaders/shared/modal_time_f32.wgsl` (one
//! mirror for both: the precision is the type parameter): the modal
//! kernel's time functions rho(t) and the noise sine, on the grid and at sub-steps, the same
//! operations in the same order. f64 carries recurrences; f32 carries them on the grid too,
//! resynchronised afresh every [`TIME_RESYNC_STEPS`] steps, and evaluates sub-steps afresh with the
//! portable exp/sin (`Real::TIME_FUNCTIONS_AFRESH` tells the two apart).

use super::portable::{exp_portable, sin_reduced};
use crate::real::Real;
use crate::scheme::modal::layout::{p, s};

/// Steps between the f32 grid recurrences' resynchronisations (afresh from the portable exp/sin):
/// a recurrence drifts by about an ulp a step, so the time functions stay within ~64 ulp
/// (4e-6 relative) of the afresh values, as the afresh arguments `omega n dt` themselves do
/// after ~10^2 s. f64 never resynchronises (its drift over 10^7 steps is ~1e-9).
pub const TIME_RESYNC_STEPS: u32 = 64;

/// `rho(t_n)` and the noise sine at t_n, from the state's recurrences.
#[inline]
pub fn grid_time_functions<R: Real>(pr: &[R], st: &[R], _n: u32) -> (R, R) {
    (
        pr[p::RHO_INF] + pr[p::RHO_SPAN] * st[s::RHO_P],
        pr[p::SINE_AMP] * st[s::SINE_S],
    )
}

/// Advances the state's exp(-beta t), cos and sin of omega_n t from t_n to t_{n+1}; f32 recomputes
/// them afresh every [`TIME_RESYNC_STEPS`] steps.
#[inline]
pub fn advance_grid_time_functions<R: Real>(pr: &[R], st: &mut [R], n: u32) {
    let m = n + 1;
    if R::TIME_FUNCTIONS_AFRESH && m % TIME_RESYNC_STEPS == 0 {
        let mf = R::from_f64(m as f64);
        let arg = pr[p::SINE_W_DT] * mf;
        st[s::RHO_P] = exp_portable(pr[p::NEG_BETA_DT] * mf);
        st[s::SINE_S] = sin_reduced(arg);
        st[s::SINE_C] = sin_reduced(arg + R::from_f64(std::f64::consts::FRAC_PI_2));
    } else {
        st[s::RHO_P] = st[s::RHO_P] * pr[p::RHO_Q];
        let c = st[s::SINE_C];
        let sn = st[s::SINE_S];
        st[s::SINE_S] = sn * pr[p::SINE_CD] + c * pr[p::SINE_SD];
        st[s::SINE_C] = c * pr[p::SINE_CD] - sn * pr[p::SINE_SD];
    }
}

/// Local time functions for sub-steps: `rec` = (exp(-beta t), cos, sin of omega_n t) at the current
/// sub-step (f64), advanced here by one sub-step; f32 evaluates afresh at `t_n + j h_s`.
/// Returns (rho, sine) at the end of sub-step `j` (0-based).
#[inline]
pub fn sub_time_functions<R: Real>(pr: &[R], rec: &mut [R; 3], n: u32, j: u32) -> (R, R) {
    if R::TIME_FUNCTIONS_AFRESH {
        let arg_b = pr[p::NEG_BETA_DT] * R::from_f64(n as f64)
            + pr[p::NEG_BETA_H_SUB] * R::from_f64((j + 1) as f64);
        let rho = pr[p::RHO_INF] + pr[p::RHO_SPAN] * exp_portable(arg_b);
        let arg_s = pr[p::SINE_W_DT] * R::from_f64(n as f64)
            + pr[p::SINE_W_H_SUB] * R::from_f64((j + 1) as f64);
        (rho, pr[p::SINE_AMP] * sin_reduced(arg_s))
    } else {
        rec[0] = rec[0] * pr[p::RHO_Q_SUB];
        let c = rec[1];
        let sn = rec[2];
        rec[2] = sn * pr[p::SINE_CD_SUB] + c * pr[p::SINE_SD_SUB];
        rec[1] = c * pr[p::SINE_CD_SUB] - sn * pr[p::SINE_SD_SUB];
        (
            pr[p::RHO_INF] + pr[p::RHO_SPAN] * rec[0],
            pr[p::SINE_AMP] * rec[2],
        )
    }
}
