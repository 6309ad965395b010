//! CPU mirror of `shaders/modal.wgsl`: one instance, the same functions in the same order
//! (`grid_time_functions`, `advance_grid_time_functions`, `sub_time_functions` in
//! `shared/modal_time.rs`, the mirror of `shaders/shared/modal_time_f*.wgsl`, `measured_noise`,
//! `rate_offset`, `measured_rate`, `law_predictions`, `outputs`, `propagate`, `finish`,
//! `law_stiffness`, `limit_torque`, `affine_at`, `affine_sub`, `blend_inputs`, `force_limited`,
//! `limit_force`, `solve_torque`, `solve_law`, `explicit_command`, `delayed_torque`,
//! `step_knowns`, `advance_step`, `advance_step_from` and its steps (`start_pass`, `run_pass`,
//! `explicit_sub_step`, `end_affine`, `solve_end`, `solved_sub_step`, `write_step_state`),
//! `initial_sample`, `run_steps`), generic over the precision. A digital controller's instances
//! take the sampled step instead (`kernels::sampled`, `shaders/sampled.wgsl`).
//!
//! The GPU specialises its pipelines without changing a result: per path class (delayed, random
//! noise, barrier: `PathClass` in `layout.rs`), and for undelayed classes a pair per dispatch, a
//! pipeline without the stiff sub-step code that stops an instance before its first stiff step and
//! the full one that continues it (`STIFF_STEPS` in the shader). This mirror is the full pipeline:
//! it decides every path per instance and runs every step.
//!
//! ## The measured rate
//! The law's rate term reads `e_t + b + r(t)` where the instance has a rate sensor (`u::RATE_ON`:
//! bias `p::RATE_BIAS`, noise [`rate_offset`] on the angle noise's knots from its own key): the
//! sensor's error at the (sub-)step's end is added to the predicted `e_t*` before the implicit
//! solve ([`law_predictions`]), whose affine relations are in `e_t` itself, and to the rate of the
//! explicit laws ([`measured_rate`]). Without a sensor nothing is added: the same bits as before.
//!
//! ## One grid step, t_n -> t_{n+1}
//! Every mode is propagated exactly over the step for inputs that are linear in time over it (a
//! first-order hold, FOH) or held at their end value (ZOH): `x_{n+1} = C x + SW v + P0 u_n + P1 u_{n+1}`,
//! `v_{n+1} = -WS x + C v + V0 u_n + V1 u_{n+1}` with the modal input `u = GT tau + GF f`. The beam
//! sets no stability limit. The outputs at t_{n+1} (e, e_t, z_t(l)) are then affine in the end
//! values (tau_{n+1}, f_{n+1}); the tip force `f = -k_tip z_t(l)` is eliminated linearly (the
//! trapezoidal rule for the velocity feedback), which leaves e and e_t affine in tau_{n+1}.
//!
//! **Without delay** the end torque is the law at the end state: with `u = e_m / rho` the unknown,
//! `R(u) = alpha u + gamma atanh(u) / (1 - u^2) + beta0` is strictly increasing on (-1, 1) (every
//! gain >= 0), so it has one root, found by Halley's method (Newton's where Halley's correction is
//! large) safeguarded by bisection ([`solve_torque`]); the root
//! keeps |u| < 1 by construction. Where the law is stiff (its stiffness `d tau / d e` above
//! `Z_STIFF J / h^2`, where an FOH of the torque is no longer accurate and beyond 12 J / h^2 not even
//! stable for the double integrator), the step is redone as `substeps` sub-steps, each FOH while it
//! is smooth at the sub-step and ZOH of the end torque (backward-Euler-like: L-stable, first order)
//! where even the sub-step is stiff.
//!
//! **With a delay** `d = (m + phi) h`, `m >= 1`, the applied torque is known history, interpolated
//! linearly between command samples: the step is explicit, the command at t_{n+1} is the law at the
//! new state (with the barrier clamp), stored in the ring. A switch-on inside a step (phi > 0) is
//! integrated exactly as zero before `d` and linear from `cmd(0)` after it. Off the grid the
//! applied torque has a kink inside each step, at the fraction phi, where it passes through a
//! command sample: the step adds the exact response to it, a unit hat times its height
//! ([`delayed_kink`], the per-mode coefficients `p::PH`, `p::VH`), so that the torque is integrated
//! exactly, as on the grid, and the step needs no cap.
//!
//! **A delay shorter than the step**, `d = phi h` (`m = 0`, any phi in (0, 1)), does not shorten
//! the step. With the command linear between samples, the applied end torque is the blend
//! `T = phi c_n + (1 - phi) c_{n+1}` of the known command `c_n` and the unknown `c_{n+1}`, the law
//! at the end state: the undelayed solve, for `c_{n+1}`, with the end torque's responses scaled by
//! `1 - phi` and the predictions shifted by `phi c_n` times them ([`blend_inputs`]). Its kink at
//! phi h (value `c_n`) is the hat as above, its known part in the prediction and its share
//! `-phi T` in the end torque's responses (`p::SET_BLEND`). At phi = 0 it
//! is the undelayed step, operation for operation in the limit; at phi = 1 the explicit step of a
//! one-step delay: the result is continuous in d. Stiff steps are sub-divided as undelayed ones,
//! each sub-step blending with `d / h_s`, where the delay is shorter than a sub-step
//! (`p::BLEND_SUB`); a longer delay's steps are never sub-divided, as every delayed step. The
//! switch-on step (the first) has its torque zero before `d` and linear from `c_0` to `T` after it:
//! its end torque acts through the tail's coefficients (`p::SET_TAIL`).

use super::sampled::{advance_sampled_step, first_sampled_sample, fold_held_peaks, is_sampled};
use super::shared::control::torque_rest;
use super::shared::envelope::{atanh_anchored, AtanhAnchor};
use super::shared::metrics::{metrics_update, MetricConfig, Sample};
pub use super::shared::modal_time::{
    advance_grid_time_functions, grid_time_functions, sub_time_functions, TIME_RESYNC_STEPS,
};
use super::shared::noise::random_noise;
use crate::metrics::slot;
use crate::real::{Precision, Real};
use crate::scheme::batch::InstanceState;
use crate::scheme::layout::{NO_TRAJECTORY, TRAJ_COLUMNS};
use crate::scheme::modal::layout::{p, s, u};
use crate::scheme::modal::prepare::NO_LIMIT;
use crate::scheme::modal::ModalSetup;

/// Largest mode slot count (rigid + elastic) the kernels support.
pub const MAX_SLOTS: usize = crate::scheme::modal::MAX_MODES + 1;

/// Iterations of the torque solve at most (bisection guarantees progress; 1-2 are used).
pub const NEWTON_MAX_ITER: u32 = 60;

/// The solve's tolerances on its last step `|du|`, relative to `1 - |u|`: after a Newton (or
/// bisection) step, `sqrt(eps)` leaves, by quadratic convergence, an error of order
/// `eps (1 - |u|)`; after a Halley step `cbrt(eps) / 10`, by cubic convergence, an error far below
/// it. Then the absolute floor on the torque step, a few ulp. (quadratic, cubic, absolute).
/// Written out, since every solve reads them and `cbrt` is a library call the compiler does not
/// fold (it was 5 % of a CPU sweep); `tolerances_are_the_formulas` checks them against
/// `(sqrt(eps), cbrt(eps) / 10, 4 eps)` of each precision's `EPSILON`.
#[inline]
pub fn newton_tolerances<R: Real>() -> (R, R, R) {
    let (quadratic, cubic, abs) = match R::PRECISION {
        Precision::F64 => NEWTON_TOLERANCES_F64,
        Precision::F32 => NEWTON_TOLERANCES_F32,
    };
    (R::from_f64(quadratic), R::from_f64(cubic), R::from_f64(abs))
}

const NEWTON_TOLERANCES_F64: (f64, f64, f64) = (
    1.4901161193847656e-8,
    6.05545445239334e-7,
    8.881784197001252e-16,
);
const NEWTON_TOLERANCES_F32: (f64, f64, f64) = (
    0.00034526698300124393,
    0.0004921566601151848,
    4.76837158203125e-7,
);

#[cfg(test)]
mod tolerance_tests {
    #[test]
    fn tolerances_are_the_formulas() {
        for (eps, written) in [
            (f64::EPSILON, super::NEWTON_TOLERANCES_F64),
            (f32::EPSILON as f64, super::NEWTON_TOLERANCES_F32),
        ] {
            assert_eq!(written, (eps.sqrt(), eps.cbrt() * 0.1, 4.0 * eps));
        }
    }
}

/// Sensor noise on the angle at `n + frac_steps` steps (0 <= frac_steps <= 1), rad. The random part
/// is a function of time: knot `k` at `t = k interval`, linear in between (as on the truth tier).
#[inline(always)]
pub fn measured_noise<R: Real>(pr: &[R], ur: &[u32], sine: R, n: u32, frac_steps: R) -> R {
    let mut noise = sine;
    if ur[u::RANDOM_ON] != 0 {
        let x = (R::from_f64(n as f64) + frac_steps) * pr[p::STEP_IN_KNOTS];
        let kf = x.floor();
        noise = noise
            + random_noise(
                ur[u::NOISE_KEY],
                kf.to_f64() as u32,
                x - kf,
                pr[p::RANDOM_SCALE],
            );
    }
    noise
}

/// The rate sensor's error at `n + frac_steps` steps (0 <= frac_steps <= 1), rad/s: the bias plus
/// the random rate noise, a function of time on the angle noise's knots (`p::STEP_IN_KNOTS`) from
/// its own key (`u::RATE_KEY`). Zero where `u::RATE_ON` is 0 (then never added, see
/// [`measured_rate`]).
#[inline(always)]
pub fn rate_offset<R: Real>(pr: &[R], ur: &[u32], n: u32, frac_steps: R) -> R {
    if ur[u::RATE_ON] == 0 {
        return R::zero();
    }
    let x = (R::from_f64(n as f64) + frac_steps) * pr[p::STEP_IN_KNOTS];
    let kf = x.floor();
    pr[p::RATE_BIAS]
        + random_noise(
            ur[u::RATE_KEY],
            kf.to_f64() as u32,
            x - kf,
            pr[p::RATE_SCALE],
        )
}

/// The rate the law reads, rad/s: `e_t + offset` ([`rate_offset`]) where the rate is measured with
/// a bias or noise, else `e_t` itself (bit for bit as before the rate sensor existed).
#[inline(always)]
pub fn measured_rate<R: Real>(ur: &[u32], edot: R, offset: R) -> R {
    if ur[u::RATE_ON] != 0 {
        edot + offset
    } else {
        edot
    }
}

/// The predictions `(e*, e_t*, z*)` as the law reads them: the rate's sensor error added to e_t*
/// (the solve's `D0`), so that the solved torque is the law on the measured rate. The tip force
/// reads z* alone, and the end state is untouched.
#[inline(always)]
pub fn law_predictions<R: Real>(ur: &[u32], pred: (R, R, R), offset: R) -> (R, R, R) {
    (pred.0, measured_rate(ur, pred.1, offset), pred.2)
}

/// Outputs of the modal state: (e, e_t, z_t(l), w(l)).
#[inline]
pub fn outputs<R: Real>(pr: &[R], x: &[R], v: &[R], slots: usize) -> (R, R, R, R) {
    let (mut e, mut edot, mut z, mut w) = (R::zero(), R::zero(), R::zero(), R::zero());
    for k in 0..slots {
        let b = p::MODE0 + k * p::MC;
        e = e + pr[b + p::OE] * x[k];
        edot = edot + pr[b + p::OE] * v[k];
        z = z + pr[b + p::OZ] * v[k];
        w = w + pr[b + p::OW] * x[k];
    }
    (e, edot, z, w)
}

/// Free propagation over a step (`sub`: a sub-step) with the known inputs: the start torque with
/// weight `tau_weight` (1 for an FOH of the torque, 0 for a ZOH of its end value), the start tip
/// force, the known end torque `tau_end_known` (delayed steps; 0 otherwise), the torque linear
/// over the step's tail after a switch-on, from `tail0` to `tail1` (0 otherwise), and the hat of
/// height `hat` at the delayed torque's kink ([`delayed_kink`]; 0 otherwise). Overwrites x, v
/// with the predictions and returns (e*, e_t*, z*).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn propagate<R: Real>(
    pr: &[R],
    x: &mut [R],
    v: &mut [R],
    slots: usize,
    sub: bool,
    delayed: bool,
    tau_weight: R,
    tau_start: R,
    f_start: R,
    tau_end_known: R,
    tail0: R,
    tail1: R,
    hat: R,
) -> (R, R, R) {
    let off = if sub { p::CS - p::C } else { 0 };
    let (mut e, mut edot, mut z) = (R::zero(), R::zero(), R::zero());
    for k in 0..slots {
        let b = p::MODE0 + k * p::MC;
        let c = pr[b + p::C + off];
        // The velocity's own factor: cos, as C, undamped; apart from C with damping.
        let cv = pr[b + if sub { p::CVS } else { p::CV }];
        let u0 = tau_weight * pr[b + p::GT] * tau_start + pr[b + p::GF] * f_start;
        let mut xn = c * x[k] + pr[b + p::SW + off] * v[k] + pr[b + p::P0 + off] * u0;
        let mut vn = cv * v[k] - pr[b + p::WS + off] * x[k] + pr[b + p::V0 + off] * u0;
        // The known end torque and the switch-on tail exist only with a delay (undelayed, they
        // are zero: the end torque is solved for afterwards).
        if delayed {
            let u1 = pr[b + p::GT] * tau_end_known;
            let ut0 = pr[b + p::GT] * tail0;
            let ut1 = pr[b + p::GT] * tail1;
            let uh = pr[b + p::GT] * hat;
            xn = xn
                + pr[b + p::P1 + off] * u1
                + (pr[b + p::PT0] * ut0 + pr[b + p::PT1] * ut1)
                + pr[b + p::PH] * uh;
            vn = vn
                + pr[b + p::V1 + off] * u1
                + (pr[b + p::VT0] * ut0 + pr[b + p::VT1] * ut1)
                + pr[b + p::VH] * uh;
        }
        x[k] = xn;
        v[k] = vn;
        e = e + pr[b + p::OE] * xn;
        edot = edot + pr[b + p::OE] * vn;
        z = z + pr[b + p::OZ] * vn;
    }
    (e, edot, z)
}

/// Adds the response to the end values: torque `tau_end` (FOH weight, ZOH = both weights, or
/// `tail`: linear over the switch-on tail of a delay shorter than the step; less `hat_weight`
/// times the hat at the kink of such a delay's torque, `p::SET_BLEND`) and tip force `f_end`
/// (FOH).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn finish<R: Real>(
    pr: &[R],
    x: &mut [R],
    v: &mut [R],
    slots: usize,
    sub: bool,
    zoh: bool,
    tail: bool,
    hat_weight: R,
    tau_end: R,
    f_end: R,
) {
    let off = if sub { p::CS - p::C } else { 0 };
    for k in 0..slots {
        let b = p::MODE0 + k * p::MC;
        let p1 = pr[b + p::P1 + off];
        let v1 = pr[b + p::V1 + off];
        let (pt, vt) = if zoh {
            (pr[b + p::P0 + off] + p1, pr[b + p::V0 + off] + v1)
        } else if tail {
            (pr[b + p::PT1], pr[b + p::VT1])
        } else if hat_weight != R::zero() {
            (
                p1 - hat_weight * pr[b + p::PH],
                v1 - hat_weight * pr[b + p::VH],
            )
        } else {
            (p1, v1)
        };
        let ut = pr[b + p::GT] * tau_end;
        let uf = pr[b + p::GF] * f_end;
        x[k] = x[k] + pt * ut + p1 * uf;
        v[k] = v[k] + vt * ut + v1 * uf;
    }
}

/// The law's stiffness `d tau / d e` (N m/rad) where the barrier function has derivative `d_barrier`
/// (`(1 + 2 u atanh u) / (1 - u^2)^2`).
#[inline]
pub fn law_stiffness<R: Real>(pr: &[R], d_barrier: R, rho: R) -> R {
    pr[p::K_P] + pr[p::K_B] * d_barrier / (rho * rho)
}

/// What the end-of-step solve produces.
#[derive(Debug, Clone, Copy)]
pub struct Solved<R> {
    /// Applied torque at the end, N m; tip force, N.
    pub tau: R,
    /// Tip force at the end, N.
    pub f: R,
    /// Measured error at the end, rad.
    pub e_m: R,
    /// Whether the barrier clamp decided the torque (the root lay beyond +-(1 - delta)).
    pub clamped: bool,
    /// Law stiffness at the end, N m/rad (0 where the actuator limits the torque: it no longer
    /// depends on the error).
    pub k_law: R,
    /// The warm-started atanh's anchor after the solve (the state's next one).
    pub anchor: AtanhAnchor<R>,
    /// Whether the actuator limit decided the torque ([`limit_torque`]).
    pub limited: bool,
    /// Whether the thrusters' limit decided the tip force ([`limit_force`]).
    pub f_limited: bool,
}

/// One affine set of the parameter table (see `layout::p::AFFINE_WIDTH`).
#[derive(Debug, Clone, Copy)]
pub struct Affine<R> {
    /// E1: the end error's response to the end torque (`e = E0 + E1 tau`), rad/(N m).
    pub e1: R,
    /// D1: the end error rate's response to the end torque (`e_t = D0 + D1 tau`), rad/(s N m).
    pub d1: R,
    /// KAPPA: the tip force's gain on the predicted z_t(l) (`f = -KAPPA z* - ...`), N s/m.
    pub kappa: R,
    /// KAPPA_AEF: weight of z* in `E0 = e* - KAPPA_AEF z*`, rad s/m.
    pub kappa_aef: R,
    /// KAPPA_ADF: weight of z* in `D0 = e_t* - KAPPA_ADF z*`, rad/m.
    pub kappa_adf: R,
    /// KAPPA_AZT: the tip force's response to the end torque (`f = ... - KAPPA_AZT tau`), 1/m.
    pub kappa_azt: R,
    /// ET, EF: e's raw responses to the end torque and tip force (`e = e* + ET tau + EF f`).
    pub et: R,
    /// EF, rad/N.
    pub ef: R,
    /// DT, DF: e_t's raw responses.
    pub dt: R,
    /// DF, rad/(s N).
    pub df: R,
    /// ZT: z_t(l)'s raw response to the end torque.
    pub zt: R,
}

/// The affine set starting at `a0`.
#[inline]
pub fn affine_at<R: Real>(pr: &[R], a0: usize) -> Affine<R> {
    Affine {
        e1: pr[a0 + p::A_E1],
        d1: pr[a0 + p::A_D1],
        kappa: pr[a0 + p::A_KAPPA],
        kappa_aef: pr[a0 + p::A_KAPPA_AEF],
        kappa_adf: pr[a0 + p::A_KAPPA_ADF],
        kappa_azt: pr[a0 + p::A_KAPPA_AZT],
        et: pr[a0 + p::A_ET],
        ef: pr[a0 + p::A_EF],
        dt: pr[a0 + p::A_DT],
        df: pr[a0 + p::A_DF],
        zt: pr[a0 + p::A_ZT],
    }
}

/// The sub-step set: ZOH of the torque where `zoh`, else FOH.
#[inline]
pub fn affine_sub<R: Real>(pr: &[R], zoh: bool) -> Affine<R> {
    affine_at(pr, if zoh { p::SET_ZOH_SUB } else { p::SET_FOH_SUB })
}

/// The solve's inputs for a delay shorter than the (sub-)step: with the applied end torque the
/// blend `T = blend c_prev + (1 - blend) c` of the last command and the unknown one, e and e_t are
/// affine in `c` with the responses `(1 - blend) E1`, `(1 - blend) D1` and the predictions shifted
/// by `blend c_prev` times `E1`, `D1` (the tip force's elimination is linear in T, so it carries
/// over). Returns the set and the predictions for [`solve_torque`], whose `tau` is then `c`.
/// Where the tip force is limited (`raw`) the known part shifts the raw predictions (e*, e_t*, z*)
/// by the raw responses instead, and every torque response is scaled: the same relations, and
/// the solve's saturated-force branch ([`limit_force`]) reads them too.
#[inline]
pub fn blend_inputs<R: Real>(
    aff: Affine<R>,
    pred: (R, R, R),
    blend: R,
    c_prev: R,
    raw: bool,
) -> (Affine<R>, (R, R, R)) {
    let keep = R::one() - blend;
    let known = blend * c_prev;
    if raw {
        let scaled = Affine {
            e1: keep * aff.e1,
            d1: keep * aff.d1,
            kappa_azt: keep * aff.kappa_azt,
            et: keep * aff.et,
            dt: keep * aff.dt,
            zt: keep * aff.zt,
            ..aff
        };
        let shifted = (
            pred.0 + aff.et * known,
            pred.1 + aff.dt * known,
            pred.2 + aff.zt * known,
        );
        return (scaled, shifted);
    }
    let scaled = Affine {
        e1: keep * aff.e1,
        d1: keep * aff.d1,
        ..aff
    };
    (
        scaled,
        (pred.0 + aff.e1 * known, pred.1 + aff.d1 * known, pred.2),
    )
}

/// Whether the instance's tip force is limited (`p::F_MAX` below the stand-in for none: half of
/// it, as f32's rounding of 1e30 lies above f64's).
#[inline]
pub fn force_limited<R: Real>(pr: &[R]) -> bool {
    pr[p::F_MAX] < R::from_f64(0.5 * NO_LIMIT)
}

/// The thrusters' limit on a tip force: `clamp(f, -F_MAX, F_MAX)` and whether it decided it.
///
/// In the implicit solve the eliminated force `f(tau) = -KAPPA z* - KAPPA_AZT tau` is the root of
/// `f = -k_tip z_t(l)(tau, f)`, whose right side decreases in f; so the root of the saturated law
/// `f = clamp(-k_tip z_t(l), -F, F)` is the eliminated one clamped (as the torque's,
/// [`limit_torque`]), and where it saturates, e and e_t are affine in tau through the raw
/// responses with f fixed at +-F ([`solve_torque`]).
#[inline]
pub fn limit_force<R: Real>(pr: &[R], f: R) -> (R, bool) {
    let f_max = pr[p::F_MAX];
    if f > f_max {
        (f_max, true)
    } else if f < -f_max {
        (-f_max, true)
    } else {
        (f, false)
    }
}

/// Solves the end-of-step torque of an undelayed step from the predictions (e*, e_t*, z*), the
/// affine set at `aff`, the envelope `rho` and noise `nu` at the end, the integral and measured
/// error at the start, the (sub-)step `hh`, the start torque (the initial guess) and the anchor of
/// the warm-started atanh ([`atanh_anchored`]: one division per evaluation where the ratio moved
/// less than the series' reach since the anchor, which between steps it nearly always has).
///
/// The unknown is the torque itself (its residual has no large cancelling terms, so it comes out
/// to relative round-off even where the torque is tiny against `rho / E1`): with
/// `e_m(tau) = E0 + nu + E1 tau`, `u = e_m / rho`, the residual
/// `R(tau) = g tau + K1 e_m + C + gamma atanh(u) / (1 - u^2)` (`g = 1 + k_rate D1`, `K1 = k_p + k_i hh/2`,
/// `C = k_rate D0 + k_i (I + hh/2 e_m,prev)`, `gamma = k_b / rho`) is strictly increasing; its root
/// lies where |u| < 1 - delta unless R has one sign there, and then the clamped law decides.
#[allow(clippy::too_many_arguments)]
pub fn solve_torque<R: Real>(
    pr: &[R],
    aff: Affine<R>,
    pred: (R, R, R),
    rho: R,
    nu: R,
    integral: R,
    em_prev: R,
    hh: R,
    tau_start: R,
    anchor: AtanhAnchor<R>,
) -> Solved<R> {
    let (es, eds, zs) = pred;
    let e0 = es - aff.kappa_aef * zs;
    let d0 = eds - aff.kappa_adf * zs;
    let lin = (aff.e1, aff.d1, e0, d0);
    let run = (rho, nu, integral, em_prev, hh, tau_start);
    let (mut tau, mut clamped, mut k_law, mut anchor) = solve_law(pr, lin, run, anchor);
    let limit_f = force_limited(pr);
    if limit_f {
        let f_lin = -(aff.kappa * zs) - aff.kappa_azt * tau;
        if f_lin.abs() > pr[p::F_MAX] {
            // The tip force saturates at this root, so the limited law's root has it at +-F:
            // e and e_t are then affine in tau through the raw responses.
            let fs = limit_force(pr, f_lin).0;
            let lin_sat = (aff.et, aff.dt, es + aff.ef * fs, eds + aff.df * fs);
            (tau, clamped, k_law, anchor) = solve_law(pr, lin_sat, run, anchor);
        }
    }
    let (tau, limited) = limit_torque(pr, tau, tau_start, hh);
    if limited {
        k_law = R::zero();
    }
    let (e_m, f, f_limited) = if limit_f {
        let (f, f_limited) = limit_force(pr, -(aff.kappa * zs) - aff.kappa_azt * tau);
        (es + nu + aff.et * tau + aff.ef * f, f, f_limited)
    } else {
        (
            e0 + nu + aff.e1 * tau,
            -(aff.kappa * zs) - aff.kappa_azt * tau,
            false,
        )
    };
    Solved {
        tau,
        f,
        e_m,
        clamped,
        k_law,
        anchor,
        limited,
        f_limited,
    }
}

/// The law's root for end relations `lin = (E1, D1, E0, D0)` (`e = E0 + E1 tau`, `e_t = D0 + D1
/// tau`) and the step's `run = (rho, nu, integral, em_prev, hh, tau_start)`: (tau, clamped, the
/// law's stiffness, the atanh anchor), the actuator's limits not yet applied (see
/// [`solve_torque`]).
#[inline]
pub fn solve_law<R: Real>(
    pr: &[R],
    lin: (R, R, R, R),
    run: (R, R, R, R, R, R),
    anchor: AtanhAnchor<R>,
) -> (R, bool, R, AtanhAnchor<R>) {
    let one = R::one();
    let half = R::from_f64(0.5);
    let (e1, d1, e0, d0) = lin;
    let (rho, nu, integral, em_prev, hh, tau_start) = run;
    let (kp, kb, kr, ki) = (pr[p::K_P], pr[p::K_B], pr[p::K_RATE], pr[p::K_I]);
    let g = one + kr * d1;
    let k1 = kp + ki * hh * half;
    let c0 = kr * d0 + ki * (integral + hh * half * em_prev);
    let em_free = e0 + nu;
    // The linear part L(tau) = slope tau + offset.
    let slope = g + k1 * e1;
    let offset = k1 * em_free + c0;
    let mut clamped = false;
    let mut k_law = kp;
    let mut anchor = anchor;
    let tau;
    if kb > R::zero() {
        let gamma = kb / rho;
        let ul = pr[p::U_CLAMP];
        let bc = pr[p::BARRIER_AT_CLAMP];
        let tau_hi = (ul * rho - em_free) / e1;
        let tau_lo = (-(ul * rho) - em_free) / e1;
        let r_hi = slope * tau_hi + offset + gamma * bc;
        let r_lo = slope * tau_lo + offset - gamma * bc;
        if r_hi < R::zero() {
            tau = -(offset + gamma * bc) / slope;
            clamped = true;
            k_law = law_stiffness(pr, pr[p::DBARRIER_AT_CLAMP], rho);
        } else if r_lo > R::zero() {
            tau = (gamma * bc - offset) / slope;
            clamped = true;
            k_law = law_stiffness(pr, pr[p::DBARRIER_AT_CLAMP], rho);
        } else {
            let (tol_quadratic, tol_cubic, tol_abs) = newton_tolerances::<R>();
            let mut lo = tau_lo;
            let mut hi = tau_hi;
            let mut t = tau_start.max(lo).min(hi);
            let mut d_barrier = R::zero();
            let (two, three, six) = (R::from_f64(2.0), R::from_f64(3.0), R::from_f64(6.0));
            for _ in 0..NEWTON_MAX_ITER {
                let uu = (em_free + e1 * t) / rho;
                let at = atanh_anchored(uu, &mut anchor);
                let inv_q = one / ((one - uu) * (one + uu));
                d_barrier = (one + R::from_f64(2.0) * uu * at) * inv_q * inv_q;
                let r = slope * t + offset + gamma * at * inv_q;
                if r == R::zero() {
                    break;
                }
                if r > R::zero() {
                    hi = t;
                } else {
                    lo = t;
                }
                // Halley's step t - 2 R R' / (2 R'^2 - R R''): the barrier's second derivative is
                // algebraic in (u, atanh u), so cubic convergence costs no second atanh (1.2
                // iterations per step instead of Newton's 1.8 on the Case 1 sweep, f64). Where the
                // correction is large (2 R'^2 - R R'' <= R'^2) it falls back to Newton's step.
                let du_dt = e1 / rho;
                let rp = slope + gamma * d_barrier * du_dt;
                let g2 = ((at + at) * (one + three * uu * uu) + six * uu) * inv_q * inv_q * inv_q;
                let rpp = gamma * g2 * du_dt * du_dt;
                let newton_den = two * rp * rp;
                let halley_den = newton_den - r * rpp;
                let mut cubic = halley_den > rp * rp;
                let den = if cubic { halley_den } else { newton_den };
                let mut tn = t - two * r * rp / den;
                // Bisect when the step leaves the bracket (equality: a step lost to round-off).
                if !(tn >= lo && tn <= hi) {
                    tn = half * (lo + hi);
                    cubic = false;
                }
                let step = (tn - t).abs();
                t = tn;
                let du = step * du_dt;
                let tol = if cubic { tol_cubic } else { tol_quadratic };
                if du <= tol * (one - ((em_free + e1 * t) / rho).abs()) || step <= tol_abs * t.abs()
                {
                    break;
                }
            }
            tau = t;
            k_law = law_stiffness(pr, d_barrier, rho);
        }
    } else {
        tau = -offset / slope;
    }
    (tau, clamped, k_law, anchor)
}

/// The actuator's limits on a torque (or command) `tau` that follows `prev` after `hh` seconds:
/// `|tau| <= TAU_MAX` and `|tau - prev| <= TAU_RATE_MAX hh` (a rate of 0: no slew limit). Returns
/// the limited value and whether a limit decided it. Without limits (`p::TAU_LIMITED` = 0) it is
/// `tau` itself.
///
/// In the implicit solve this is exact for the saturated law: the end-of-step residual is
/// strictly increasing in the end torque and the law decreasing, so the root of the limited law
/// `T = clamp(L(T), lo, hi)` is the unlimited root clamped to `[lo, hi]` (no second solve, and
/// the kink needs no iteration).
#[inline]
pub fn limit_torque<R: Real>(pr: &[R], tau: R, prev: R, hh: R) -> (R, bool) {
    if pr[p::TAU_LIMITED] == R::zero() {
        return (tau, false);
    }
    let rate = pr[p::TAU_RATE_MAX];
    let reach = if rate > R::zero() {
        rate * hh
    } else {
        R::from_f64(NO_LIMIT)
    };
    let t_max = pr[p::TAU_MAX];
    let hi = t_max.min(prev + reach);
    let lo = (-t_max).max(prev - reach);
    if tau > hi {
        (hi, true)
    } else if tau < lo {
        (lo, true)
    } else {
        (tau, false)
    }
}

/// The commanded torque at a sample from the measured error, the envelope, the integral and e_t
/// (explicit: the delayed law and the first sample), with the barrier clamp.
#[inline]
pub fn explicit_command<R: Real>(pr: &[R], e_m: R, rho: R, integral: R, edot: R) -> (R, bool) {
    let rest = torque_rest(
        pr[p::K_P],
        pr[p::K_B],
        pr[p::K_I],
        e_m,
        rho,
        integral,
        pr[p::CLAMP_DELTA],
    );
    (rest.tau_rest - pr[p::K_RATE] * edot, rest.clamped)
}

/// The delayed torque at sample j: (left limit, right limit), from the command ring.
#[inline]
pub fn delayed_torque<R: Real>(pr: &[R], ur: &[u32], ring: &[R], j: u32) -> (R, R) {
    let m = ur[u::DELAY_M];
    let phi = pr[p::DELAY_PHI];
    let slots = ring.len() as u32;
    let at = |k: u32| ring[(k % slots) as usize];
    if phi == R::zero() {
        if j < m {
            (R::zero(), R::zero())
        } else if j == m {
            (R::zero(), at(0))
        } else {
            let v = at(j - m);
            (v, v)
        }
    } else if j <= m {
        (R::zero(), R::zero())
    } else {
        let v = (R::one() - phi) * at(j - m) + phi * at(j - m - 1);
        (v, v)
    }
}

/// The delayed torque's kink inside step n (a delay of at least one step, off the grid): the
/// applied torque, linear between the command samples shifted by the delay, passes through the
/// command `c_{n-m}` at the fraction phi of the step, where the straight line from its start value
/// `tau_start` to its end value `tau_end` passes through `(1 - phi) tau_start + phi tau_end`. The
/// difference is the height of the hat that makes the step's torque exact (0 on the grid, at the
/// switch-on, whose tail is exact, and before it). A delay shorter than the step (m = 0) passes
/// `tau_end = 0`: its end torque is unknown, and its share `-phi T` of the hat is carried by the
/// end torque's coefficients (`p::SET_BLEND`, [`finish`]'s `hat_weight`).
#[inline]
pub fn delayed_kink<R: Real>(
    pr: &[R],
    ur: &[u32],
    ring: &[R],
    n: u32,
    tau_start: R,
    tau_end: R,
) -> R {
    let m = ur[u::DELAY_M];
    let phi = pr[p::DELAY_PHI];
    if phi == R::zero() || n <= m {
        return R::zero();
    }
    let c = ring[((n - m) % ring.len() as u32) as usize];
    c - ((R::one() - phi) * tau_start + phi * tau_end)
}

/// The sample at t_{n+1} that a step hands to the metrics and the trajectory.
#[derive(Debug, Clone, Copy)]
pub struct StepOut<R> {
    /// Largest |e| / rho at the ends of stiff sub-steps inside the step (0 when none): the
    /// barrier's peaks can fall between samples there.
    pub sub_peak: R,
    /// Applied torque at t_{n+1} (its right limit where a delayed torque jumps there), N m.
    pub tau: R,
    /// The applied torque's left limit at t_{n+1} (equal to `tau` unless delayed), N m.
    pub tau_left: R,
    /// Tip force at t_{n+1}, N.
    pub f: R,
    /// Whether the barrier clamp decided the law's output in the step (delayed: the command at
    /// t_{n+1}).
    pub clamped: bool,
    /// Whether the actuator limited the torque at t_{n+1} (delayed: the command that sets it).
    pub limited: bool,
    /// Whether the thrusters' limit decided the tip force at t_{n+1}.
    pub f_limited: bool,
    /// The envelope rho at t_{n+1}, rad.
    pub rho: R,
}

/// What a step knows before it propagates: the time functions and noise at its end, and the
/// known torques (see [`step_knowns`]).
#[derive(Debug, Clone, Copy)]
pub struct Knowns<R> {
    /// The sub-step recurrences at the step's start (f64: exp(-beta t), cos, sin).
    pub rec0: [R; 3],
    /// rho and the measured noise at t_{n+1}.
    pub rho1: R,
    /// The measured-error noise at t_{n+1}, rad.
    pub nu1: R,
    /// The rate sensor's error at t_{n+1} ([`rate_offset`]), rad/s.
    pub rate1: R,
    /// Whether the torque is delayed (`u::DELAY_ON`).
    pub delayed: bool,
    /// Whether the delay is shorter than the step (`u::DELAY_M` = 0): the step is solved for the
    /// blended command, not explicit.
    pub short: bool,
    /// Applied torque at the start (0 at a delayed switch-on), the known end torque (delayed),
    /// and the switch-on tail's torques (0 otherwise), N m.
    pub tau_start: R,
    /// The known end torque of a delayed step (0 at the switch-on and undelayed), N m.
    pub tau_end_known: R,
    /// The switch-on tail's torque at the switch-on (the first command), N m.
    pub tail0: R,
    /// The switch-on tail's torque at the step's end, N m.
    pub tail1: R,
    /// Height of the hat at the delayed torque's kink ([`delayed_kink`]), N m.
    pub hat: R,
    /// Whether the law is stiff at the start: the step runs as sub-steps (undelayed, or a delay
    /// shorter than a sub-step after the switch-on).
    pub sub: bool,
    /// Whether the step may run as sub-steps at all (see `sub`).
    pub sub_ok: bool,
}

/// The first part of [`advance_step`]: advances the f64 grid recurrences and returns what the
/// step knows before it propagates.
// Always inlined: the lane engine calls it per lane and step, and a call returns the 96-byte (f64)
// `Knowns` through memory that the caller then copies (a store-forwarding stall, 5 % of a sweep).
#[inline(always)]
pub fn step_knowns<R: Real>(pr: &[R], ur: &[u32], st: &mut [R], ring: &[R], n: u32) -> Knowns<R> {
    let rec0 = [st[s::RHO_P], st[s::SINE_C], st[s::SINE_S]];
    advance_grid_time_functions(pr, st, n);
    let (rho1, sine1) = grid_time_functions(pr, st, n + 1);
    let nu1 = measured_noise(pr, ur, sine1, n + 1, R::zero());
    let rate1 = rate_offset(pr, ur, n + 1, R::zero());
    let delayed = ur[u::DELAY_ON] != 0;
    let short = delayed && ur[u::DELAY_M] == 0;
    let switch = delayed && n == ur[u::SWITCH_STEP];
    // A delayed step's torque is known: at the switch-on, 0 then linear from cmd(0) to the end's
    // applied torque over the tail; else an FOH between the applied samples. A delay shorter than
    // the step knows only the switch-on's start (its end torque is solved for).
    let mut tau_start = st[s::TAU];
    let mut tau_end_known = R::zero();
    let mut tail0 = R::zero();
    let mut tail1 = R::zero();
    let mut hat = R::zero();
    if delayed && !short {
        let end = delayed_torque(pr, ur, ring, n + 1).0;
        if switch {
            tau_start = R::zero();
            tail0 = ring[0];
            tail1 = end;
        } else {
            tau_end_known = end;
            hat = delayed_kink(pr, ur, ring, n, tau_start, end);
        }
    } else if switch {
        tau_start = R::zero();
        tail0 = ring[0];
    } else if short {
        hat = delayed_kink(pr, ur, ring, n, tau_start, R::zero());
    }
    let sub_ok = !delayed || (short && pr[p::BLEND_SUB] > R::zero() && !switch);
    let sub = sub_ok && st[s::K_LAW] > pr[p::K_STIFF];
    Knowns {
        rec0,
        rho1,
        nu1,
        rate1,
        delayed,
        short,
        tau_start,
        tau_end_known,
        tail0,
        tail1,
        hat,
        sub,
        sub_ok,
    }
}

/// One grid step n -> n+1, every kind in one loop (one copy of the propagation and of the solve,
/// which keeps the GPU kernel small): a first pass over the whole step (FOH; delayed: known torque
/// and the explicit law after it), redone as `substeps` sub-steps when the law is stiff at its
/// start or turns out stiff at its end (undelayed only).
pub fn advance_step<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut [R],
    ring: &mut [R],
    slots: usize,
    n: u32,
) -> StepOut<R> {
    let kn = step_knowns(pr, ur, st, ring, n);
    advance_step_from(pr, ur, st, ring, slots, n, &kn)
}

/// The rest of [`advance_step`], from the step's knowns (the CPU lane engine calls it for a lane
/// whose step runs as sub-steps): the passes over the step (`run_pass`, each from the state at
/// the step's start), then the state written back (`write_step_state`).
pub fn advance_step_from<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut [R],
    ring: &mut [R],
    slots: usize,
    n: u32,
    kn: &Knowns<R>,
) -> StepOut<R> {
    let mut t = StepTables {
        pr,
        ur,
        ring,
        slots,
        x: [R::zero(); MAX_SLOTS],
        v: [R::zero(); MAX_SLOTS],
    };
    let mut sub = kn.sub;
    // At most two passes: a whole step that turns out stiff at its end is redone in sub-steps
    // (a sub-stepped pass is never redone).
    let run = loop {
        t.x[..slots].copy_from_slice(&st[s::X0..s::X0 + slots]);
        t.v[..slots].copy_from_slice(&st[s::X0 + slots..s::X0 + 2 * slots]);
        let mut run = start_pass(st, t.ring, n, kn);
        let redo = run_pass(&mut t, &mut run, n, kn, sub);
        if !redo || sub {
            break run;
        }
        sub = true;
    };
    write_step_state(st, &mut t, n, kn, &run);
    run.out
}

/// The tables a step's pass reads and writes (the shader's private tables and `ring` buffer): the
/// parameter rows, the command ring, the mode slot count, the modal coordinates x and rates v.
struct StepTables<'a, R> {
    /// The instance's real parameter row.
    pr: &'a [R],
    /// The instance's integer parameter row.
    ur: &'a [u32],
    /// The delayed commands (`ring.len()` slots).
    ring: &'a mut [R],
    /// Mode slots in use (rigid + elastic).
    slots: usize,
    /// Modal coordinates.
    x: [R; MAX_SLOTS],
    /// Modal rates.
    v: [R; MAX_SLOTS],
}

/// The running values of a pass over the step, at the end of its last (sub-)step.
#[derive(Debug, Clone, Copy)]
struct StepRun<R> {
    /// The sample so far (at the step's start: the start torque and tip force).
    out: StepOut<R>,
    /// Measured error, rad.
    em: R,
    /// Law stiffness, N m/rad.
    k_law: R,
    /// Error integral, rad s.
    integral: R,
    /// The warm-started atanh's anchor.
    anchor: AtanhAnchor<R>,
    /// The last command, N m (a delay shorter than the step blends it into the end torque).
    cmd: R,
}

/// One (sub-)step of a pass: how it runs and the time functions at its end.
#[derive(Debug, Clone, Copy)]
struct SubStep<R> {
    /// Whether the pass runs in sub-steps.
    sub: bool,
    /// Whether the end torque is held (ZOH: even the sub-step is stiff).
    zoh: bool,
    /// Its length, s.
    hh: R,
    /// The share of the last command in the end torque of a delay shorter than the (sub-)step.
    blend: R,
    /// rho at its end, rad.
    rho: R,
    /// The measured-error noise at its end, rad.
    nu: R,
    /// The rate sensor's error at its end, rad/s.
    rate: R,
}

/// A pass's running values at the step's start, from the state row (and the last command).
#[inline(always)]
fn start_pass<R: Real>(st: &[R], ring: &[R], n: u32, kn: &Knowns<R>) -> StepRun<R> {
    let rs = ring.len() as u32;
    StepRun {
        out: StepOut {
            sub_peak: R::zero(),
            tau: kn.tau_start,
            tau_left: kn.tau_start,
            f: st[s::F],
            clamped: false,
            limited: false,
            f_limited: false,
            rho: kn.rho1,
        },
        em: st[s::EM_PREV],
        k_law: st[s::K_LAW],
        integral: st[s::INTEGRAL],
        anchor: state_anchor(st),
        cmd: if kn.short {
            ring[(n % rs) as usize]
        } else {
            R::zero()
        },
    }
}

/// One pass over the step, whole or in `substeps` sub-steps (`sub`): each propagated, then its end
/// values, explicit ([`explicit_sub_step`]) or solved ([`solved_sub_step`]). Returns whether the
/// pass must be redone in sub-steps (a whole step stiff at its end).
#[inline(always)]
fn run_pass<R: Real>(
    t: &mut StepTables<R>,
    run: &mut StepRun<R>,
    n: u32,
    kn: &Knowns<R>,
    sub: bool,
) -> bool {
    let (pr, ur, slots) = (t.pr, t.ur, t.slots);
    // The explicit path: a delay of at least one step. A shorter one is solved, blended.
    let explicit = kn.delayed && !kn.short;
    let nsub = if sub { ur[u::SUBSTEPS] } else { 1 };
    let hh = if sub { pr[p::H_SUB] } else { pr[p::DT] };
    let blend = if sub {
        pr[p::BLEND_SUB]
    } else {
        pr[p::DELAY_PHI]
    };
    let mut rec = kn.rec0;
    for j in 0..nsub {
        // The last (or only) sub-step ends on the grid: the sample's own time functions.
        let (mut rho_j, mut nu_j, mut rate_j) = (kn.rho1, kn.nu1, kn.rate1);
        if j + 1 < nsub {
            let (r, sine_j) = sub_time_functions(pr, &mut rec, n, j);
            let frac = R::from_f64((j + 1) as f64) * pr[p::INV_SUBSTEPS];
            rho_j = r;
            nu_j = measured_noise(pr, ur, sine_j, n, frac);
            rate_j = rate_offset(pr, ur, n, frac);
        }
        let zoh = sub && run.k_law > pr[p::K_STIFF_SUB];
        let w = if zoh { R::zero() } else { R::one() };
        let pred = propagate(
            pr,
            &mut t.x[..slots],
            &mut t.v[..slots],
            slots,
            sub,
            kn.delayed,
            w,
            run.out.tau,
            run.out.f,
            kn.tau_end_known,
            kn.tail0,
            kn.tail1,
            if sub { R::zero() } else { kn.hat },
        );
        let ss = SubStep {
            sub,
            zoh,
            hh,
            blend,
            rho: rho_j,
            nu: nu_j,
            rate: rate_j,
        };
        if explicit {
            explicit_sub_step(t, run, n, kn, &ss, pred);
        } else if solved_sub_step(t, run, n, kn, &ss, pred) {
            return true;
        }
    }
    false
}

/// The end of a delayed step (a delay of at least one step: never sub-divided): the end torque is
/// known, so the tip force, the explicit law at the new state and its command into the ring.
#[inline(always)]
fn explicit_sub_step<R: Real>(
    t: &mut StepTables<R>,
    run: &mut StepRun<R>,
    n: u32,
    kn: &Knowns<R>,
    ss: &SubStep<R>,
    pred: (R, R, R),
) {
    let (pr, ur, slots) = (t.pr, t.ur, t.slots);
    let half = R::from_f64(0.5);
    let rs = t.ring.len() as u32;
    // The end torque is known: the eliminated tip force, clamped where limited.
    let (f1, f_limited) = if force_limited(pr) {
        limit_force(pr, -(pr[p::SET_FOH + p::A_KAPPA] * pred.2))
    } else {
        (-(pr[p::SET_FOH + p::A_KAPPA] * pred.2), false)
    };
    finish(
        pr,
        &mut t.x[..slots],
        &mut t.v[..slots],
        slots,
        false,
        false,
        false,
        R::zero(),
        R::zero(),
        f1,
    );
    let (e1, edot1, _, _) = outputs(pr, &t.x[..slots], &t.v[..slots], slots);
    let em1 = e1 + kn.nu1;
    run.integral = run.integral + ss.hh * half * (run.em + em1);
    let rate_m = measured_rate(ur, edot1, kn.rate1);
    let (cmd, clamped) = explicit_command(pr, em1, kn.rho1, run.integral, rate_m);
    // The actuator limits the delayed command: limits commute with a delay.
    let (cmd, limited) = limit_torque(pr, cmd, t.ring[(n % rs) as usize], ss.hh);
    t.ring[((n + 1) % rs) as usize] = cmd;
    let (tau_left, tau_right) = delayed_torque(pr, ur, t.ring, n + 1);
    run.out = StepOut {
        sub_peak: R::zero(),
        tau: tau_right,
        tau_left,
        f: f1,
        clamped,
        limited,
        f_limited,
        rho: kn.rho1,
    };
    run.em = em1;
}

/// The affine set of a solved (sub-)step: the switch-on tail's (`tail`), the sub-step's, the
/// blend's (`kinked`: a delay shorter than the step, its kink inside the whole step), else FOH.
#[inline(always)]
fn end_affine<R: Real>(pr: &[R], tail: bool, ss: &SubStep<R>, kinked: bool) -> Affine<R> {
    if tail {
        affine_at(pr, p::SET_TAIL)
    } else if ss.sub {
        affine_sub(pr, ss.zoh)
    } else if kinked {
        affine_at(pr, p::SET_BLEND)
    } else {
        affine_at(pr, p::SET_FOH)
    }
}

/// The end-of-(sub-)step solve on the measured predictions: for the command, blended
/// ([`blend_inputs`]), where the delay is shorter than the step, else for the end torque.
#[inline(always)]
fn solve_end<R: Real>(
    t: &StepTables<R>,
    run: &StepRun<R>,
    kn: &Knowns<R>,
    ss: &SubStep<R>,
    aff: Affine<R>,
    pred: (R, R, R),
) -> Solved<R> {
    let (pr, ur) = (t.pr, t.ur);
    if kn.short {
        let (aff_c, pred_c) = blend_inputs(aff, pred, ss.blend, run.cmd, force_limited(pr));
        let pred_m = law_predictions(ur, pred_c, ss.rate);
        solve_torque(
            pr,
            aff_c,
            pred_m,
            ss.rho,
            ss.nu,
            run.integral,
            run.em,
            ss.hh,
            run.cmd,
            run.anchor,
        )
    } else {
        let pred_m = law_predictions(ur, pred, ss.rate);
        solve_torque(
            pr,
            aff,
            pred_m,
            ss.rho,
            ss.nu,
            run.integral,
            run.em,
            ss.hh,
            run.out.tau,
            run.anchor,
        )
    }
}

/// The end of an undelayed (sub-)step or of a delay shorter than the step: the solve
/// ([`solve_end`]), then the applied end torque and tip force into the modes. Returns whether the
/// law is stiff at the end of a whole step that may run as sub-steps (the pass is redone; nothing
/// is updated).
#[inline(always)]
fn solved_sub_step<R: Real>(
    t: &mut StepTables<R>,
    run: &mut StepRun<R>,
    n: u32,
    kn: &Knowns<R>,
    ss: &SubStep<R>,
    pred: (R, R, R),
) -> bool {
    let (pr, slots) = (t.pr, t.slots);
    let half = R::from_f64(0.5);
    let tail = kn.short && n == t.ur[u::SWITCH_STEP];
    // A delay shorter than the step has its kink inside the full step (the blend set).
    let kinked = kn.short && !ss.sub && !tail;
    let aff = end_affine(pr, tail, ss, kinked);
    let sv = solve_end(t, run, kn, ss, aff, pred);
    if !ss.sub && kn.sub_ok && sv.k_law > pr[p::K_STIFF] {
        return true;
    }
    // The applied end torque and the tip force: the solved ones, or from the blend.
    // (A limited tip force's solve has the blend's relations: its force is the end's.)
    let (tau_end, f_end) = if kn.short && !force_limited(pr) {
        let te = ss.blend * run.cmd + (R::one() - ss.blend) * sv.tau;
        (te, -(aff.kappa * pred.2) - aff.kappa_azt * te)
    } else if kn.short {
        (ss.blend * run.cmd + (R::one() - ss.blend) * sv.tau, sv.f)
    } else {
        (sv.tau, sv.f)
    };
    finish(
        pr,
        &mut t.x[..slots],
        &mut t.v[..slots],
        slots,
        ss.sub,
        ss.zoh,
        tail,
        if kinked { ss.blend } else { R::zero() },
        tau_end,
        f_end,
    );
    run.integral = run.integral + ss.hh * half * (run.em + sv.e_m);
    let peak = if ss.sub {
        run.out.sub_peak.max((sv.e_m - ss.nu).abs() / ss.rho)
    } else {
        run.out.sub_peak
    };
    run.out = StepOut {
        sub_peak: peak,
        tau: tau_end,
        tau_left: tau_end,
        f: f_end,
        clamped: run.out.clamped || sv.clamped,
        limited: sv.limited,
        f_limited: sv.f_limited,
        rho: kn.rho1,
    };
    run.cmd = sv.tau;
    run.em = sv.e_m;
    run.k_law = sv.k_law;
    run.anchor = sv.anchor;
    false
}

/// The step's results into the state row (and, for a delay shorter than the step, its command
/// into the ring).
#[inline(always)]
fn write_step_state<R: Real>(
    st: &mut [R],
    t: &mut StepTables<R>,
    n: u32,
    kn: &Knowns<R>,
    run: &StepRun<R>,
) {
    let slots = t.slots;
    if kn.short {
        let rs = t.ring.len() as u32;
        t.ring[((n + 1) % rs) as usize] = run.cmd;
    }
    st[s::X0..s::X0 + slots].copy_from_slice(&t.x[..slots]);
    st[s::X0 + slots..s::X0 + 2 * slots].copy_from_slice(&t.v[..slots]);
    st[s::TAU] = run.out.tau;
    st[s::F] = run.out.f;
    st[s::K_LAW] = run.k_law;
    st[s::INTEGRAL] = run.integral;
    st[s::EM_PREV] = run.em;
    set_state_anchor(st, run.anchor);
}

/// The warm-started atanh's anchor held in a state row.
#[inline]
pub fn state_anchor<R: Real>(st: &[R]) -> AtanhAnchor<R> {
    AtanhAnchor {
        u: st[s::ATANH_U],
        at: st[s::ATANH_AT],
    }
}

/// Stores the warm-started atanh's anchor in a state row.
#[inline]
pub fn set_state_anchor<R: Real>(st: &mut [R], anchor: AtanhAnchor<R>) {
    st[s::ATANH_U] = anchor.u;
    st[s::ATANH_AT] = anchor.at;
}

/// The first sample: the law at rest (explicit), the applied torque (0 when delayed).
pub fn initial_sample<R: Real>(
    pr: &[R],
    ur: &[u32],
    st: &mut [R],
    ring: &mut [R],
    slots: usize,
) -> StepOut<R> {
    let (rho0, sine0) = grid_time_functions(pr, st, 0);
    let nu0 = measured_noise(pr, ur, sine0, 0, R::zero());
    let (e0, edot0, z0, _) = {
        let (x, rest) = st[s::X0..].split_at(slots);
        outputs(pr, x, &rest[..slots], slots)
    };
    let em0 = e0 + nu0;
    let rate0 = measured_rate(ur, edot0, rate_offset(pr, ur, 0, R::zero()));
    let (cmd, clamped) = explicit_command(pr, em0, rho0, R::zero(), rate0);
    // The actuator starts from rest: under a slew limit the first torque is 0.
    let (cmd, limited) = limit_torque(pr, cmd, R::zero(), R::zero());
    let f0 = -(pr[p::K_TIP] * z0);
    let tau = if ur[u::DELAY_ON] != 0 {
        ring[0] = cmd;
        R::zero()
    } else {
        cmd
    };
    st[s::TAU] = tau;
    st[s::F] = f0;
    // The law's stiffness at the start: its proportional part (a stiff start is caught by the
    // first step's end-of-step check and redone in sub-steps).
    st[s::K_LAW] = pr[p::K_P];
    st[s::EM_PREV] = em0;
    StepOut {
        sub_peak: R::zero(),
        tau,
        tau_left: tau,
        f: f0,
        clamped,
        limited,
        // At rest the tip force is 0: within any limit.
        f_limited: false,
        rho: rho0,
    }
}

/// A delayed torque switches on to the first command at t = d, inside a step unless d lies on the
/// grid, so no sample need hold that value: the torque peak counts it, where the switch-on falls
/// within the horizon (`DELAY_M` below the last step). Folded after the first sample.
#[inline]
pub fn fold_switch_on_peak<R: Real>(
    ur: &[u32],
    metrics: &mut [R; slot::COUNT],
    ring: &[R],
    last_step: u32,
) {
    if ur[u::DELAY_ON] != 0 && ur[u::DELAY_M] < last_step {
        metrics[slot::TAU_MAX] = metrics[slot::TAU_MAX].max(ring[0].abs());
    }
}

/// The metric configuration of an instance (its parameter row and the batch setup).
#[inline]
pub fn metric_config<R: Real>(pr: &[R], setup: &ModalSetup) -> MetricConfig<R> {
    MetricConfig {
        dt: pr[p::DT],
        last_step: setup.steps,
        residual_start: setup.residual_start,
        settle_tol: pr[p::SETTLE_TOL],
        theta_d: pr[p::THETA_D],
        tip_bound: pr[p::TIP_BOUND],
    }
}

/// Folds the sample at step `n` (the step's `out` and the state's outputs `(e, e_t, w(l))`) into
/// the metrics and the trajectory. Returns false when the instance diverged.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn record_sample<R: Real>(
    pr: &[R],
    ur: &[u32],
    metrics: &mut [R; slot::COUNT],
    cfg: &MetricConfig<R>,
    decimate: u32,
    n: u32,
    out: &StepOut<R>,
    o: (R, R, R),
    traj: Option<&mut [R]>,
) -> bool {
    let (e, _, w_tip) = o;
    let t = R::from_f64(n as f64) * pr[p::DT];
    let sample = Sample {
        n,
        t,
        e,
        rho: out.rho,
        w_tip,
        tau: out.tau,
        tau_left: out.tau_left,
        f: out.f,
        clamped: out.clamped,
        limited: out.limited,
        f_limited: out.f_limited,
    };
    // Peaks between samples (stiff sub-steps) count too; metrics_update keeps the verdict rule.
    if n > 0 {
        metrics[slot::MAX_E_OVER_RHO] = metrics[slot::MAX_E_OVER_RHO].max(out.sub_peak);
    }
    if !metrics_update(metrics, &sample, cfg) {
        return false;
    }
    cap_torque_peak(pr, metrics);
    record_trajectory(pr, ur, decimate, n, out, o, traj);
    true
}

/// A saturated torque (tip force) peaks at the actuator's limit: the parabolic refinement of a
/// flat top's edge must not put the peak above it (`TAU_MAX` capped at `p::TAU_MAX`, `F_MAX` at
/// `p::F_MAX`, where limited; an absent limit is the stand-in 1e30).
#[inline]
pub fn cap_torque_peak<R: Real>(pr: &[R], metrics: &mut [R; slot::COUNT]) {
    if pr[p::TAU_LIMITED] != R::zero() {
        metrics[slot::TAU_MAX] = metrics[slot::TAU_MAX].min(pr[p::TAU_MAX]);
        metrics[slot::F_MAX] = metrics[slot::F_MAX].min(pr[p::F_MAX]);
    }
}

/// The trajectory part of [`record_sample`]: the row of sample `n` where it is captured.
#[inline]
pub fn record_trajectory<R: Real>(
    pr: &[R],
    ur: &[u32],
    decimate: u32,
    n: u32,
    out: &StepOut<R>,
    o: (R, R, R),
    traj: Option<&mut [R]>,
) {
    if ur[u::TRAJ_SLOT] != NO_TRAJECTORY && n % decimate == 0 {
        if let Some(tr) = traj {
            let (e, edot, w_tip) = o;
            let t = R::from_f64(n as f64) * pr[p::DT];
            let base = (n / decimate) as usize * TRAJ_COLUMNS.len();
            let row = [
                t,
                e + pr[p::THETA_D],
                edot,
                e,
                out.rho,
                w_tip,
                out.tau,
                out.f,
            ];
            tr[base..base + TRAJ_COLUMNS.len()].copy_from_slice(&row);
        }
    }
}

/// Runs samples `n0..n1` (exclusive) of one instance: sample 0 from the initial state, sample n > 0
/// after the step from n - 1; metrics and the trajectory at every sample. A diverged instance is
/// frozen. `traj` is the instance's trajectory (`traj_samples * 8` scalars) when it is captured.
#[allow(clippy::too_many_arguments)]
pub fn run_steps<R: Real>(
    pr: &[R],
    ur: &[u32],
    ms: &mut InstanceState<R>,
    setup: &ModalSetup,
    n0: u32,
    n1: u32,
    mut traj: Option<&mut [R]>,
) {
    let cfg = metric_config(pr, setup);
    let slots = setup.slots;
    let sampled = is_sampled(ur);
    for n in n0..n1 {
        if ms.metrics[slot::DIVERGED] > R::zero() {
            return;
        }
        let before = (ms.metrics[slot::TAU_MAX], ms.metrics[slot::F_MAX]);
        let (out, held) = match (n, sampled) {
            (0, false) => (
                initial_sample(pr, ur, &mut ms.state, &mut ms.ring, slots),
                None,
            ),
            (0, true) => (
                first_sampled_sample(pr, ur, &mut ms.state, &mut ms.ring, slots),
                None,
            ),
            (_, false) => (
                advance_step(pr, ur, &mut ms.state, &mut ms.ring, slots, n - 1),
                None,
            ),
            (_, true) => {
                let (out, held) =
                    advance_sampled_step(pr, ur, &mut ms.state, &mut ms.ring, slots, n - 1);
                (out, Some(held))
            }
        };
        let (e, edot, _, w_tip) = {
            let (x, rest) = ms.state[s::X0..].split_at(slots);
            outputs(pr, x, &rest[..slots], slots)
        };
        if !record_sample(
            pr,
            ur,
            &mut ms.metrics,
            &cfg,
            setup.decimate,
            n,
            &out,
            (e, edot, w_tip),
            traj.as_deref_mut(),
        ) {
            return;
        }
        if let Some(held) = held {
            fold_held_peaks(&mut ms.metrics, before, held);
        }
        if n == 0 {
            fold_switch_on_peak(ur, &mut ms.metrics, &ms.ring, setup.steps);
        }
    }
}
