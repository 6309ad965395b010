//! CPU mirror of `shaders/shared/prelude_f64.wgsl` and `shaders/shared/prelude_f32.wgsl` (one Rust file for
//! both: the precision is the type parameter): the FD kernel's time functions rho(t) and the
//! noise sine. f64 carries them by recurrences in the state (`Real::TIME_FUNCTIONS_AFRESH =
//! false`), f32 evaluates them afresh at every step with the portable exp/sin (`true`).
//!
//! The rest of each prelude, the scalar type `real`, `ONE_BELOW` and `finite`, is the precision
//! itself: [`crate::real::Real`] (`R`, `1 - EPSILON / 2`, `is_finite`), which the whole crate uses
//! and so stays in `src/real.rs`.

use super::portable::{exp_portable, sin_reduced};
use crate::real::Real;
use crate::scheme::layout::{p, s};

/// `rho(t_n)` and the noise sine at `t_n`: from recurrences carried in the state (f64), or afresh
/// from the portable `exp`/`sin` (f32, where a recurrence would drift by n ulp).
#[inline]
pub fn time_functions<R: Real>(pr: &[R], st: &[R], n: u32) -> (R, R) {
    if R::TIME_FUNCTIONS_AFRESH {
        let nn = R::from_f64(n as f64);
        let rho = pr[p::RHO_INF] + pr[p::RHO_SPAN] * exp_portable(pr[p::NEG_BETA_DT] * nn);
        (rho, pr[p::SINE_AMP] * sin_reduced(pr[p::SINE_W_DT] * nn))
    } else {
        (
            pr[p::RHO_INF] + pr[p::RHO_SPAN] * st[s::RHO_P],
            pr[p::SINE_AMP] * st[s::SINE_S],
        )
    }
}

/// Advances the state's recurrences exp(-beta t), cos and sin of omega_n t from t_n to t_{n+1}
/// (f64; f32 keeps nothing in the state).
#[inline]
pub fn advance_time_functions<R: Real>(pr: &[R], st: &mut [R]) {
    if !R::TIME_FUNCTIONS_AFRESH {
        st[s::RHO_P] = st[s::RHO_P] * pr[p::RHO_Q];
        let c = st[s::SINE_C];
        let sn = st[s::SINE_S];
        st[s::SINE_S] = sn * pr[p::SINE_CD] + c * pr[p::SINE_SD];
        st[s::SINE_C] = c * pr[p::SINE_CD] - sn * pr[p::SINE_SD];
    }
}
