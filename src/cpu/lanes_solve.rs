//! [`crate::kernels::modal::solve_torque`] across the lanes of a group: the same operations in the same
//! order per lane, bit for bit (`tests/lanes.rs`), with the per-lane branches as selects and the
//! Newton loop run until every lane has stopped, a stopped lane keeping its values.
//!
//! Why it pays now: the warm-started atanh ([`crate::kernels::shared::envelope::atanh_anchored`]) made the solve's
//! operation count the same in every lane (a division and a fixed series), so the solve vectorises
//! like the linear algebra. Its one branchy part, the full atanh where a ratio moved beyond the
//! series' reach since its anchor, runs per lane through the mirror's own [`atanh`] (a few times
//! per instance and run). Before the warm start, the per-lane reduction loop (up to 12 square
//! roots and divisions, a different count in each lane) made a masked solve no faster than the
//! scalar one.

use super::lanes_metrics::sel;
use crate::kernels::modal::{newton_tolerances, NEWTON_MAX_ITER};
use crate::kernels::shared::envelope::{anchor_step, atanh, atanh_series, SERIES_REACH};
use crate::real::Real;
use crate::scheme::modal::layout::p;

/// A group's constant inputs of the solve, lane-minor: the gains, the barrier's clamp data and the
/// whole-step affine set, gathered once per group from the parameter rows: the FOH set
/// (`p::SET_FOH`), or for a lane whose delay is shorter than the step the blend set
/// (`p::SET_BLEND`) with its responses scaled by `1 - phi`, as `blend_inputs` scales them (its
/// unknown is then the command, see `crate::kernels::modal::blend_inputs`).
pub struct SolveConstants<R, const W: usize> {
    kp: [R; W],
    kb: [R; W],
    kr: [R; W],
    ki: [R; W],
    u_clamp: [R; W],
    barrier_at_clamp: [R; W],
    dbarrier_at_clamp: [R; W],
    hh: [R; W],
    e1: [R; W],
    d1: [R; W],
    kappa: [R; W],
    kappa_aef: [R; W],
    kappa_adf: [R; W],
    kappa_azt: [R; W],
}

impl<R: Real, const W: usize> SolveConstants<R, W> {
    /// From the lanes' parameter rows and whether each lane's delay is shorter than the step
    /// (missing lanes: zeros, never solved).
    pub fn gather(rows: &[&[R]], blended: &[bool]) -> Self {
        let col = |i: usize| -> [R; W] {
            std::array::from_fn(|l| rows.get(l).map_or(R::zero(), |pr| pr[i]))
        };
        // The affine set's entry `i` per lane; `scaled`: times `1 - phi` where blended.
        let aff = |i: usize, scaled: bool| -> [R; W] {
            std::array::from_fn(|l| match rows.get(l) {
                Some(pr) if blended[l] => {
                    let keep = R::one() - pr[p::DELAY_PHI];
                    let v = pr[p::SET_BLEND + i];
                    if scaled {
                        keep * v
                    } else {
                        v
                    }
                }
                Some(pr) => pr[p::SET_FOH + i],
                None => R::zero(),
            })
        };
        SolveConstants {
            kp: col(p::K_P),
            kb: col(p::K_B),
            kr: col(p::K_RATE),
            ki: col(p::K_I),
            u_clamp: col(p::U_CLAMP),
            barrier_at_clamp: col(p::BARRIER_AT_CLAMP),
            dbarrier_at_clamp: col(p::DBARRIER_AT_CLAMP),
            hh: col(p::DT),
            e1: aff(p::A_E1, true),
            d1: aff(p::A_D1, true),
            kappa: aff(p::A_KAPPA, false),
            kappa_aef: aff(p::A_KAPPA_AEF, false),
            kappa_adf: aff(p::A_KAPPA_ADF, false),
            kappa_azt: aff(p::A_KAPPA_AZT, false),
        }
    }
}

/// A step's inputs of the solve per lane (see `solve_torque`): the predictions, rho and noise at
/// the end, the integral and measured error at the start, the start torque, the atanh anchor.
pub struct SolveInputs<R, const W: usize> {
    /// Whether the lane is solved this step (the results of the others mean nothing).
    pub solve: [bool; W],
    /// Predicted error e* at the end of the step, rad (free propagation).
    pub e_pred: [R; W],
    /// Predicted error rate e_t* at the end, rad/s.
    pub edot_pred: [R; W],
    /// Predicted tip rate z_t(l)* at the end, m/s.
    pub z_pred: [R; W],
    /// Envelope rho at the end, rad.
    pub rho: [R; W],
    /// Measurement noise at the end, rad.
    pub nu: [R; W],
    /// Error integral I at the start, rad s.
    pub integral: [R; W],
    /// Measured error at the start, rad.
    pub em_prev: [R; W],
    /// Torque at the start (the initial guess), N m.
    pub tau_start: [R; W],
    /// The warm-started atanh's anchor: its ratio `u`.
    pub anchor_u: [R; W],
    /// The anchor's `atanh(u)`.
    pub anchor_at: [R; W],
}

/// The solve's results per lane (`Solved`'s fields); meaningful where `solve` was set.
pub struct SolvedLanes<R, const W: usize> {
    /// Applied torque at the end, N m.
    pub tau: [R; W],
    /// Tip force at the end, N.
    pub f: [R; W],
    /// Measured error at the end, rad.
    pub e_m: [R; W],
    /// Whether the barrier clamp decided the torque.
    pub clamped: [bool; W],
    /// Law stiffness at the end, N m/rad.
    pub k_law: [R; W],
    /// The anchor's ratio `u` after the solve.
    pub anchor_u: [R; W],
    /// The anchor's `atanh(u)` after the solve.
    pub anchor_at: [R; W],
}

/// `solve_torque(pr, affine_at(pr, p::SET_FOH), pred, rho, nu, integral, em_prev, pr[p::DT],
/// tau_start, anchor)` for every lane where `inp.solve`: the linear part and the clamp
/// (`solve_setup_lanes`), Newton's iterations while a lane runs (`anchored_atanh_lanes`,
/// `newton_step_lanes`), then the results (`solve_results_lanes`).
#[inline(always)]
pub fn solve_torque_lanes<R: Real, const W: usize>(
    k: &SolveConstants<R, W>,
    inp: &SolveInputs<R, W>,
) -> SolvedLanes<R, W> {
    let (mut out, mut nl) = solve_setup_lanes(k, inp);
    for _ in 0..NEWTON_MAX_ITER {
        if !nl.running.iter().any(|&r| r) {
            break;
        }
        let (uu, at) = anchored_atanh_lanes(k, inp, &nl, &mut out);
        newton_step_lanes(k, inp, &mut nl, &uu, &at);
    }
    solve_results_lanes(k, inp, &nl, &mut out);
    out
}

/// The Newton iteration's state per lane: the law's linear part `slope tau + offset` on the free
/// measured error, the barrier's weight `gamma = k_b / rho`, the bracket `[lo, hi]`, the iterate,
/// the barrier's derivative there, and whether the lane still runs.
struct NewtonLanes<R, const W: usize> {
    /// `E0 + nu`, rad.
    em_free: [R; W],
    /// The linear part's slope.
    slope: [R; W],
    /// The linear part's offset.
    offset: [R; W],
    /// `k_b / rho`.
    gamma: [R; W],
    /// The bracket's lower end, N m.
    lo: [R; W],
    /// The bracket's upper end, N m.
    hi: [R; W],
    /// The iterate, N m.
    t: [R; W],
    /// The barrier function's derivative at the iterate.
    d_barrier: [R; W],
    /// Whether the lane is still iterating.
    running: [bool; W],
}

/// Per lane: the linear part, the barrier's bracket and clamp (a clamped or barrier-free lane's
/// torque is decided here), and the first iterate (the start torque in the bracket).
#[inline(always)]
fn solve_setup_lanes<R: Real, const W: usize>(
    k: &SolveConstants<R, W>,
    inp: &SolveInputs<R, W>,
) -> (SolvedLanes<R, W>, NewtonLanes<R, W>) {
    let one = R::one();
    let zero = R::zero();
    let half = R::from_f64(0.5);
    let zw = [zero; W];
    let mut nl = NewtonLanes {
        em_free: zw,
        slope: zw,
        offset: zw,
        gamma: zw,
        lo: zw,
        hi: zw,
        t: zw,
        d_barrier: zw,
        running: [false; W],
    };
    let mut out = SolvedLanes {
        tau: zw,
        f: zw,
        e_m: zw,
        clamped: [false; W],
        k_law: zw,
        anchor_u: inp.anchor_u,
        anchor_at: inp.anchor_at,
    };
    for l in 0..W {
        let (es, eds, zs) = (inp.e_pred[l], inp.edot_pred[l], inp.z_pred[l]);
        let (e1, d1, rho, hh) = (k.e1[l], k.d1[l], inp.rho[l], k.hh[l]);
        let e0 = es - k.kappa_aef[l] * zs;
        let d0 = eds - k.kappa_adf[l] * zs;
        let (kp, kb, kr, ki) = (k.kp[l], k.kb[l], k.kr[l], k.ki[l]);
        let g = one + kr * d1;
        let k1 = kp + ki * hh * half;
        let c0 = kr * d0 + ki * (inp.integral[l] + hh * half * inp.em_prev[l]);
        let ef = e0 + inp.nu[l];
        let sl = g + k1 * e1;
        let of = k1 * ef + c0;
        let barrier = kb > zero;
        let gm = kb / rho;
        let ul = k.u_clamp[l];
        let bc = k.barrier_at_clamp[l];
        let tau_hi = (ul * rho - ef) / e1;
        let tau_lo = (-(ul * rho) - ef) / e1;
        let r_hi = sl * tau_hi + of + gm * bc;
        let r_lo = sl * tau_lo + of - gm * bc;
        let clamp_hi = barrier && r_hi < zero;
        let clamp_lo = barrier && !clamp_hi && r_lo > zero;
        let k_clamp = kp + kb * k.dbarrier_at_clamp[l] / (rho * rho);
        let tau_free = -of / sl;
        let tau_clamp_hi = -(of + gm * bc) / sl;
        let tau_clamp_lo = (gm * bc - of) / sl;
        out.tau[l] = sel(barrier, sel(clamp_hi, tau_clamp_hi, tau_clamp_lo), tau_free);
        out.clamped[l] = clamp_hi || clamp_lo;
        out.k_law[l] = sel(clamp_hi || clamp_lo, k_clamp, kp);
        nl.running[l] = inp.solve[l] && barrier && !clamp_hi && !clamp_lo;
        nl.em_free[l] = ef;
        nl.slope[l] = sl;
        nl.offset[l] = of;
        nl.gamma[l] = gm;
        nl.lo[l] = tau_lo;
        nl.hi[l] = tau_hi;
        nl.t[l] = inp.tau_start[l].max(tau_lo).min(tau_hi);
    }
    (out, nl)
}

/// The ratio `u` at each lane's iterate and its atanh: the warm one in every lane, then the full
/// one where a running lane's ratio is beyond the series' reach from its anchor (the mirror's
/// `atanh_anchored`, split in two; the anchor moves there).
#[inline(always)]
fn anchored_atanh_lanes<R: Real, const W: usize>(
    k: &SolveConstants<R, W>,
    inp: &SolveInputs<R, W>,
    nl: &NewtonLanes<R, W>,
    out: &mut SolvedLanes<R, W>,
) -> ([R; W], [R; W]) {
    let reach = R::from_f64(SERIES_REACH);
    let mut uu = [R::zero(); W];
    let mut at = [R::zero(); W];
    let mut far = [false; W];
    for l in 0..W {
        let u = (nl.em_free[l] + k.e1[l] * nl.t[l]) / inp.rho[l];
        let w = anchor_step(u, out.anchor_u[l]);
        uu[l] = u;
        at[l] = out.anchor_at[l] + atanh_series(w);
        far[l] = !(w.abs() < reach);
    }
    for l in 0..W {
        if nl.running[l] && far[l] {
            at[l] = atanh(uu[l]);
            out.anchor_u[l] = uu[l];
            out.anchor_at[l] = at[l];
        }
    }
    (uu, at)
}

/// One safeguarded Halley (Newton) step in every running lane, from the ratio `uu` and its atanh
/// `at` at the iterate (see the mirror's `solve_law`).
#[inline(always)]
fn newton_step_lanes<R: Real, const W: usize>(
    k: &SolveConstants<R, W>,
    inp: &SolveInputs<R, W>,
    nl: &mut NewtonLanes<R, W>,
    uu: &[R; W],
    at: &[R; W],
) {
    let one = R::one();
    let zero = R::zero();
    let half = R::from_f64(0.5);
    let (two, three, six) = (R::from_f64(2.0), R::from_f64(3.0), R::from_f64(6.0));
    let (tol_quadratic, tol_cubic, tol_abs) = newton_tolerances::<R>();
    for l in 0..W {
        // Every input loaded first and every condition a plain (non-short-circuit) mask, so
        // that the loop stays one straight run of selects that LLVM vectorises.
        let (u, a, tl, lol, hil, run) = (uu[l], at[l], nl.t[l], nl.lo[l], nl.hi[l], nl.running[l]);
        let (e1, rho, sl, gm) = (k.e1[l], inp.rho[l], nl.slope[l], nl.gamma[l]);
        let inv_q = one / ((one - u) * (one + u));
        let db = (one + two * u * a) * inv_q * inv_q;
        let r = sl * tl + nl.offset[l] + gm * a * inv_q;
        let r_zero = r == zero;
        let r_pos = r > zero;
        let hi1 = sel(r_pos, tl, hil);
        let lo1 = sel(r_pos, lol, tl);
        let du_dt = e1 / rho;
        let rp = sl + gm * db * du_dt;
        let g2 = ((a + a) * (one + three * u * u) + six * u) * inv_q * inv_q * inv_q;
        let rpp = gm * g2 * du_dt * du_dt;
        let newton_den = two * rp * rp;
        let halley_den = newton_den - r * rpp;
        let cubic0 = halley_den > rp * rp;
        let den = sel(cubic0, halley_den, newton_den);
        let tn0 = tl - two * r * rp / den;
        let inside = (tn0 >= lo1) & (tn0 <= hi1);
        let tn = sel(inside, tn0, half * (lo1 + hi1));
        let cubic = cubic0 & inside;
        let step = (tn - tl).abs();
        let du = step * du_dt;
        let tol = sel(cubic, tol_cubic, tol_quadratic);
        let converged = (du <= tol * (one - ((nl.em_free[l] + e1 * tn) / rho).abs()))
            | (step <= tol_abs * tn.abs());
        // A running lane takes this iteration's values (r == 0: it stops where it stands).
        nl.d_barrier[l] = sel(run, db, nl.d_barrier[l]);
        nl.t[l] = sel(run & !r_zero, tn, tl);
        nl.lo[l] = sel(run, lo1, lol);
        nl.hi[l] = sel(run, hi1, hil);
        nl.running[l] = run & !r_zero & !converged;
    }
}

/// Per lane: the iterated torque and the law's stiffness where Newton ran, then the measured error
/// and the tip force at the torque.
#[inline(always)]
fn solve_results_lanes<R: Real, const W: usize>(
    k: &SolveConstants<R, W>,
    inp: &SolveInputs<R, W>,
    nl: &NewtonLanes<R, W>,
    out: &mut SolvedLanes<R, W>,
) {
    let zero = R::zero();
    for l in 0..W {
        let newton = inp.solve[l] && k.kb[l] > zero && !out.clamped[l];
        let rho = inp.rho[l];
        out.tau[l] = sel(newton, nl.t[l], out.tau[l]);
        out.k_law[l] = sel(
            newton,
            k.kp[l] + k.kb[l] * nl.d_barrier[l] / (rho * rho),
            out.k_law[l],
        );
        out.e_m[l] = nl.em_free[l] + k.e1[l] * out.tau[l];
        out.f[l] = -(k.kappa[l] * inp.z_pred[l]) - k.kappa_azt[l] * out.tau[l];
    }
}
