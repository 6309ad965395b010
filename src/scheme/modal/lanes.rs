//! The vectorised CPU engine of the modal kernel: `W` instances of a batch step in lockstep, one
//! group per rayon task, so that the per-mode linear algebra (propagation, end-value response,
//! outputs: about 85 % of a step's counted operations at 8 modes) runs across instances in SIMD
//! lanes. It computes exactly what the scalar mirror ([`super::step`]) computes, bit for bit in both
//! precisions (`tests/lanes.rs` checks every slot of every metric and every trajectory sample).
//!
//! ## Why this shape
//! - **Struct-of-arrays over lanes, fixed-size arrays** (`[R; W]`, `W` = one 512-bit register: 8 f64
//!   or 16 f32): plain loops over `0..W` that LLVM vectorises on stable Rust, no SIMD crate and no
//!   `unsafe` arithmetic. The group kernel is compiled three times (AVX-512, AVX2 + FMA, baseline)
//!   and chosen at run time, so the binary stays portable. No FMA contraction happens: Rust never
//!   fuses `a * b + c` on its own, so the operations stay those of the WGSL, in the same order.
//! - **The scalar work stays scalar, per lane, through the mirror's own functions**: the time
//!   functions and noise (`step_knowns`), the implicit torque solve (`solve_torque`: a Newton loop of
//!   1-3 iterations whose divisions and square roots dominate its cost), the delayed law and ring,
//!   the metrics (`record_sample`). They are per-instance branchy code; sharing them keeps one copy.
//! - **Stiff steps fall back to the mirror**: a lane whose law is stiff at the step's start, or turns
//!   out stiff at its end, is restored and redone by `advance_step_from` (the scalar sub-steps), which
//!   is rare (none in the benchmark sweep) and keeps the sub-step logic in one place.
//!
//! The one-pass step below is `advance_step`'s first pass (`sub = false`: a whole FOH step; delayed:
//! the known torque and the explicit law after it), in the same order.

use super::layout::{p, s};
use super::step::{
    advance_step_from, delayed_torque, explicit_command, initial_sample, law_stiffness, metric_config, newton_tolerances, outputs, record_sample, step_knowns, Knowns, Solved, StepOut, MAX_SLOTS, NEWTON_MAX_ITER,
};
use super::ModalSetup;
use crate::metrics::slot;
use crate::real::Real;
use crate::scheme::layout::NO_TRAJECTORY;
use crate::scheme::mirror::{param_row, InstanceState};
use crate::scheme::KernelBatch;

/// Lanes per group for a scalar of `bytes` bytes: one 512-bit register (8 f64, 16 f32).
pub const fn lanes_for(bytes: usize) -> usize {
    64 / bytes
}

/// Per-mode coefficients of a group, lane-minor: `coef[k * MC + c][lane]`.
type Coef<R, const W: usize> = Vec<[R; W]>;
/// Modal coordinates (or rates) of a group: `[mode][lane]`.
type Modal<R, const W: usize> = [[R; W]; MAX_SLOTS];

/// [`super::step::propagate`] of a whole step (`sub = false`, FOH weight 1) across lanes: overwrites
/// x, v with the predictions and returns (e*, e_t*, z*) per lane.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn propagate_lanes<R: Real, const W: usize>(coef: &Coef<R, W>, x: &mut Modal<R, W>, v: &mut Modal<R, W>, slots: usize, tau_start: &[R; W], f_start: &[R; W], tau_end_known: &[R; W], tail0: &[R; W], tail1: &[R; W]) -> ([R; W], [R; W], [R; W]) {
    let one = R::one();
    let (mut e, mut edot, mut z) = ([R::zero(); W], [R::zero(); W], [R::zero(); W]);
    for k in 0..slots {
        let b = k * p::MC;
        let (c, sw, ws) = (&coef[b + p::C], &coef[b + p::SW], &coef[b + p::WS]);
        let (p0, p1, v0, v1) = (&coef[b + p::P0], &coef[b + p::P1], &coef[b + p::V0], &coef[b + p::V1]);
        let (gt, gf, oe, oz) = (&coef[b + p::GT], &coef[b + p::GF], &coef[b + p::OE], &coef[b + p::OZ]);
        let (pt0, pt1, vt0, vt1) = (&coef[b + p::PT0], &coef[b + p::PT1], &coef[b + p::VT0], &coef[b + p::VT1]);
        let (xk, vk) = (&mut x[k], &mut v[k]);
        for l in 0..W {
            let u0 = one * gt[l] * tau_start[l] + gf[l] * f_start[l];
            let u1 = gt[l] * tau_end_known[l];
            let ut0 = gt[l] * tail0[l];
            let ut1 = gt[l] * tail1[l];
            let xn = c[l] * xk[l] + sw[l] * vk[l] + p0[l] * u0 + p1[l] * u1 + (pt0[l] * ut0 + pt1[l] * ut1);
            let vn = c[l] * vk[l] - ws[l] * xk[l] + v0[l] * u0 + v1[l] * u1 + (vt0[l] * ut0 + vt1[l] * ut1);
            xk[l] = xn;
            vk[l] = vn;
            e[l] = e[l] + oe[l] * xn;
            edot[l] = edot[l] + oe[l] * vn;
            z[l] = z[l] + oz[l] * vn;
        }
    }
    (e, edot, z)
}

/// [`super::step::finish`] of a whole step (FOH) across lanes.
#[inline(always)]
fn finish_lanes<R: Real, const W: usize>(coef: &Coef<R, W>, x: &mut Modal<R, W>, v: &mut Modal<R, W>, slots: usize, tau_end: &[R; W], f_end: &[R; W]) {
    for k in 0..slots {
        let b = k * p::MC;
        let (p1, v1, gt, gf) = (&coef[b + p::P1], &coef[b + p::V1], &coef[b + p::GT], &coef[b + p::GF]);
        let (xk, vk) = (&mut x[k], &mut v[k]);
        for l in 0..W {
            let ut = gt[l] * tau_end[l];
            let uf = gf[l] * f_end[l];
            xk[l] = xk[l] + p1[l] * ut + p1[l] * uf;
            vk[l] = vk[l] + v1[l] * ut + v1[l] * uf;
        }
    }
}

/// [`super::step::outputs`] across lanes: (e, e_t, w(l)) per lane.
#[inline(always)]
fn outputs_lanes<R: Real, const W: usize>(coef: &Coef<R, W>, x: &Modal<R, W>, v: &Modal<R, W>, slots: usize) -> ([R; W], [R; W], [R; W]) {
    let (mut e, mut edot, mut w) = ([R::zero(); W], [R::zero(); W], [R::zero(); W]);
    for k in 0..slots {
        let b = k * p::MC;
        let (oe, ow) = (&coef[b + p::OE], &coef[b + p::OW]);
        for l in 0..W {
            e[l] = e[l] + oe[l] * x[k][l];
            edot[l] = edot[l] + oe[l] * v[k][l];
            w[l] = w[l] + ow[l] * x[k][l];
        }
    }
    (e, edot, w)
}

/// [`super::step::solve_torque`] of a whole step (the FOH affine set) for the lanes in `live`,
/// the same operations per lane: the safeguarded Newton iteration runs across lanes under a mask
/// until every lane has left it, and each lane keeps the values of its own last iteration. The
/// scalar solve is latency-bound (a chain of divisions, square roots and a Horner series); across
/// lanes those latencies overlap.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn solve_lanes<R: Real, const W: usize>(prs: &[&[R]], live: &[bool; W], pred: (&[R; W], &[R; W], &[R; W]), rho: &[R; W], nu: &[R; W], integral: &[R; W], em_prev: &[R; W], tau_start: &[R; W]) -> [Solved<R>; W] {
    let (one, zero, half, two) = (R::one(), R::zero(), R::from_f64(0.5), R::from_f64(2.0));
    let (tol_rel, tol_abs) = newton_tolerances::<R>();
    let get = |idx: usize| -> [R; W] { std::array::from_fn(|l| if live[l] { prs[l][idx] } else { zero }) };
    let a0 = p::SET_FOH;
    let (e1, d1, kappa, k_aef, k_adf, k_azt) = (get(a0 + p::A_E1), get(a0 + p::A_D1), get(a0 + p::A_KAPPA), get(a0 + p::A_KAPPA_AEF), get(a0 + p::A_KAPPA_ADF), get(a0 + p::A_KAPPA_AZT));
    let (kp, kb, kr, ki) = (get(p::K_P), get(p::K_B), get(p::K_RATE), get(p::K_I));
    let (ul, bc, dbc, hh) = (get(p::U_CLAMP), get(p::BARRIER_AT_CLAMP), get(p::DBARRIER_AT_CLAMP), get(p::DT));
    let (es, eds, zs) = pred;
    let mut em_free = [zero; W];
    let mut slope = [zero; W];
    let mut offset = [zero; W];
    let mut gamma = [zero; W];
    let mut lo = [zero; W];
    let mut hi = [zero; W];
    let mut tau = [zero; W];
    let mut k_law = kp;
    let mut clamped = [false; W];
    let mut newton = [false; W];
    for l in 0..W {
        let e0 = es[l] - k_aef[l] * zs[l];
        let d0 = eds[l] - k_adf[l] * zs[l];
        let g = one + kr[l] * d1[l];
        let k1 = kp[l] + ki[l] * hh[l] * half;
        let c0 = kr[l] * d0 + ki[l] * (integral[l] + hh[l] * half * em_prev[l]);
        em_free[l] = e0 + nu[l];
        slope[l] = g + k1 * e1[l];
        offset[l] = k1 * em_free[l] + c0;
    }
    for l in 0..W {
        if !live[l] {
            continue;
        }
        if kb[l] > zero {
            gamma[l] = kb[l] / rho[l];
            let tau_hi = (ul[l] * rho[l] - em_free[l]) / e1[l];
            let tau_lo = (-(ul[l] * rho[l]) - em_free[l]) / e1[l];
            let r_hi = slope[l] * tau_hi + offset[l] + gamma[l] * bc[l];
            let r_lo = slope[l] * tau_lo + offset[l] - gamma[l] * bc[l];
            if r_hi < zero {
                tau[l] = -(offset[l] + gamma[l] * bc[l]) / slope[l];
                clamped[l] = true;
                k_law[l] = law_stiffness(prs[l], dbc[l], rho[l]);
            } else if r_lo > zero {
                tau[l] = (gamma[l] * bc[l] - offset[l]) / slope[l];
                clamped[l] = true;
                k_law[l] = law_stiffness(prs[l], dbc[l], rho[l]);
            } else {
                lo[l] = tau_lo;
                hi[l] = tau_hi;
                tau[l] = tau_start[l].max(tau_lo).min(tau_hi);
                newton[l] = true;
            }
        } else {
            tau[l] = -offset[l] / slope[l];
        }
    }
    // The Newton loop across lanes; `tau` holds each lane's iterate t.
    let mut d_barrier = [zero; W];
    let mut running = newton;
    let rho_n: [R; W] = std::array::from_fn(|l| if newton[l] { rho[l] } else { one });
    for _ in 0..NEWTON_MAX_ITER {
        if !running.iter().any(|&r| r) {
            break;
        }
        let uu: [R; W] = std::array::from_fn(|l| if running[l] { (em_free[l] + e1[l] * tau[l]) / rho_n[l] } else { zero });
        let at = atanh_lanes(&uu, &running);
        // Branch-free per lane (selects), so that the loop runs in SIMD lanes; each lane's values
        // are those of the scalar iteration (r == 0: d_barrier updated, t kept; converged: t updated).
        for l in 0..W {
            let t = tau[l];
            let inv_q = one / ((one - uu[l]) * (one + uu[l]));
            let db = (one + two * uu[l] * at[l]) * inv_q * inv_q;
            let r = slope[l] * t + offset[l] + gamma[l] * at[l] * inv_q;
            let (lo_n, hi_n) = if r > zero { (lo[l], t) } else { (t, hi[l]) };
            let tn0 = t - r / (slope[l] + gamma[l] * db * e1[l] / rho_n[l]);
            let tn = if tn0 >= lo_n && tn0 <= hi_n { tn0 } else { half * (lo_n + hi_n) };
            let step = (tn - t).abs();
            let du = step * e1[l] / rho_n[l];
            let converged = du <= tol_rel * (one - ((em_free[l] + e1[l] * tn) / rho_n[l]).abs()) || step <= tol_abs * tn.abs();
            let run = running[l];
            let moved = run && r != zero;
            d_barrier[l] = if run { db } else { d_barrier[l] };
            lo[l] = if moved { lo_n } else { lo[l] };
            hi[l] = if moved { hi_n } else { hi[l] };
            tau[l] = if moved { tn } else { t };
            running[l] = moved && !converged;
        }
    }
    std::array::from_fn(|l| {
        if newton[l] {
            k_law[l] = law_stiffness(prs[l], d_barrier[l], rho[l]);
        }
        let e_m = em_free[l] + e1[l] * tau[l];
        let f = -(kappa[l] * zs[l]) - k_azt[l] * tau[l];
        Solved { tau: tau[l], f, e_m, clamped: clamped[l], k_law: k_law[l] }
    })
}

/// `envelope::atanh` across lanes for the lanes in `live` (the others return 0): the half-argument
/// reduction runs under a mask, lane by lane as long as the scalar would, then the same series.
#[inline(always)]
fn atanh_lanes<R: Real, const W: usize>(x: &[R; W], live: &[bool; W]) -> [R; W] {
    let (one, two, eighth) = (R::one(), R::from_f64(2.0), R::from_f64(0.125));
    let mut y = *x;
    let mut scale = [one; W];
    let mut reducing = *live;
    for _ in 0..12 {
        for l in 0..W {
            reducing[l] = reducing[l] && !(y[l].abs() < eighth);
        }
        if !reducing.iter().any(|&r| r) {
            break;
        }
        for l in 0..W {
            let yr = y[l] / (one + ((one - y[l]) * (one + y[l])).sqrt());
            y[l] = if reducing[l] { yr } else { y[l] };
            scale[l] = if reducing[l] { scale[l] * two } else { scale[l] };
        }
    }
    let mut out = [R::zero(); W];
    for l in 0..W {
        let y2 = y[l] * y[l];
        let mut s = R::from_f64(1.0 / 23.0);
        let mut k = 21.0;
        while k > 0.0 {
            s = s * y2 + R::from_f64(1.0 / k);
            k -= 2.0;
        }
        out[l] = scale[l] * y[l] * s;
    }
    out
}

/// One lane's instance: its parameter row, its state, its trajectory.
struct Lane<'a, R> {
    pr: Vec<R>,
    ur: &'a [u32],
    st: InstanceState<R>,
    traj: Option<Vec<R>>,
    traj_slot: u32,
    active: bool,
}

/// What a lane does in the current step.
#[derive(Clone, Copy, PartialEq)]
enum Pass {
    /// Padding or diverged: nothing.
    Idle,
    /// The whole-step pass, undelayed: the implicit torque solve.
    Solve,
    /// The whole-step pass, delayed: the known torque, then the explicit law.
    Delayed,
    /// The law is stiff: the mirror's sub-steps (`advance_step_from`).
    Stiff,
}

/// Results of one instance: raw metric slots and, when captured, (slot, trajectory).
pub type LaneResult<R> = ([R; slot::COUNT], Option<(usize, Vec<R>)>);

/// Runs the instances `ks` (at most `W`) of the batch in lockstep, samples 0..=steps.
#[inline(always)]
fn run_group<R: Real, const W: usize>(batch: &KernelBatch, ks: &[usize], samples: usize) -> Vec<LaneResult<R>> {
    let setup: ModalSetup = batch.setup;
    let slots = setup.slots;
    let uw = setup.uparam_count();
    let half = R::from_f64(0.5);
    let mut lanes: Vec<Lane<R>> = ks
        .iter()
        .map(|&k| {
            let ur = &batch.uparams[k * uw..(k + 1) * uw];
            let traj_slot = ur[setup.traj_slot_index()];
            Lane {
                pr: param_row::<R>(batch, k),
                ur,
                st: InstanceState::initial(&setup, batch.theta_d[k]),
                traj: (traj_slot != NO_TRAJECTORY).then(|| vec![R::zero(); samples]),
                traj_slot,
                active: true,
            }
        })
        .collect();
    let mut coef: Coef<R, W> = vec![[R::zero(); W]; slots * p::MC];
    for (l, lane) in lanes.iter().enumerate() {
        for (c, row) in coef.iter_mut().enumerate() {
            row[l] = lane.pr[p::MODE0 + c];
        }
    }
    let cfgs: Vec<_> = lanes.iter().map(|lane| metric_config(&lane.pr, &setup)).collect();
    let mut x: Modal<R, W> = [[R::zero(); W]; MAX_SLOTS];
    let mut v: Modal<R, W> = [[R::zero(); W]; MAX_SLOTS];

    // Sample 0: the mirror's initial sample, lane by lane; then the modal state into the lanes.
    for (l, lane) in lanes.iter_mut().enumerate() {
        let out = initial_sample(&lane.pr, lane.ur, &mut lane.st.state, &mut lane.st.ring, slots);
        let (e, edot, _, w_tip) = {
            let (xs, rest) = lane.st.state[s::X0..].split_at(slots);
            outputs(&lane.pr, xs, &rest[..slots], slots)
        };
        lane.active = record_sample(&lane.pr, lane.ur, &mut lane.st.metrics, &cfgs[l], setup.decimate, 0, &out, (e, edot, w_tip), lane.traj.as_deref_mut());
        for k in 0..slots {
            x[k][l] = lane.st.state[s::X0 + k];
            v[k][l] = lane.st.state[s::X0 + slots + k];
        }
    }

    let zero_w = [R::zero(); W];
    for n in 1..=setup.steps {
        if !lanes.iter().any(|lane| lane.active) {
            break;
        }
        let step = n - 1;
        let mut pass = [Pass::Idle; W];
        let mut kns: [Option<Knowns<R>>; W] = [None; W];
        let (mut tau_start, mut f_start, mut tau_end_known, mut tail0, mut tail1) = (zero_w, zero_w, zero_w, zero_w, zero_w);
        for (l, lane) in lanes.iter_mut().enumerate() {
            if !lane.active {
                continue;
            }
            let kn = step_knowns(&lane.pr, lane.ur, &mut lane.st.state, &lane.st.ring, step);
            pass[l] = if kn.sub {
                Pass::Stiff
            } else if kn.delayed {
                Pass::Delayed
            } else {
                Pass::Solve
            };
            tau_start[l] = kn.tau_start;
            f_start[l] = lane.st.state[s::F];
            tau_end_known[l] = kn.tau_end_known;
            tail0[l] = kn.tail0;
            tail1[l] = kn.tail1;
            kns[l] = Some(kn);
        }
        let (x_save, v_save) = (x, v);
        let (pe, ped, pz) = propagate_lanes(&coef, &mut x, &mut v, slots, &tau_start, &f_start, &tau_end_known, &tail0, &tail1);

        // End values: the implicit solve across the undelayed lanes; the delayed tip force.
        let (mut tau_end, mut f_end) = (zero_w, zero_w);
        let solving: [bool; W] = std::array::from_fn(|l| pass[l] == Pass::Solve);
        let (mut rho1, mut nu1, mut integral, mut em_prev) = (zero_w, zero_w, zero_w, zero_w);
        for (l, kn) in kns.iter().enumerate() {
            if let (true, Some(kn)) = (solving[l], kn) {
                let st = &lanes[l].st.state;
                (rho1[l], nu1[l], integral[l], em_prev[l]) = (kn.rho1, kn.nu1, st[s::INTEGRAL], st[s::EM_PREV]);
            }
        }
        let prs: Vec<&[R]> = lanes.iter().map(|lane| lane.pr.as_slice()).chain(std::iter::repeat(&[][..])).take(W).collect();
        let sv = if solving.iter().any(|&b| b) { Some(solve_lanes(&prs, &solving, (&pe, &ped, &pz), &rho1, &nu1, &integral, &em_prev, &tau_start)) } else { None };
        let mut solved: [Option<Solved<R>>; W] = [None; W];
        for (l, lane) in lanes.iter().enumerate() {
            match pass[l] {
                Pass::Delayed => f_end[l] = -(lane.pr[p::SET_FOH + p::A_KAPPA] * pz[l]),
                Pass::Solve => {
                    let sv = sv.as_ref().expect("solved lanes")[l];
                    if sv.k_law > lane.pr[p::K_STIFF] {
                        pass[l] = Pass::Stiff; // stiff at the end: redone in sub-steps
                    } else {
                        tau_end[l] = sv.tau;
                        f_end[l] = sv.f;
                        solved[l] = Some(sv);
                    }
                }
                Pass::Stiff | Pass::Idle => {}
            }
        }
        finish_lanes(&coef, &mut x, &mut v, slots, &tau_end, &f_end);

        // Stiff lanes: the mirror's sub-steps from the saved state.
        let mut stiff_out: [Option<StepOut<R>>; W] = [None; W];
        for (l, lane) in lanes.iter_mut().enumerate() {
            if pass[l] != Pass::Stiff {
                continue;
            }
            let st = &mut lane.st.state;
            for k in 0..slots {
                st[s::X0 + k] = x_save[k][l];
                st[s::X0 + slots + k] = v_save[k][l];
            }
            let kn = kns[l].expect("a stiff lane has its knowns");
            stiff_out[l] = Some(advance_step_from(&lane.pr, lane.ur, st, &mut lane.st.ring, slots, step, &kn));
            for k in 0..slots {
                x[k][l] = st[s::X0 + k];
                v[k][l] = st[s::X0 + slots + k];
            }
        }

        let (oe, oed, ow) = outputs_lanes(&coef, &x, &v, slots);
        for (l, lane) in lanes.iter_mut().enumerate() {
            let Some(kn) = kns[l] else { continue };
            let pr = &lane.pr;
            let st = &mut lane.st.state;
            let out = match pass[l] {
                Pass::Stiff => stiff_out[l].expect("a stiff lane ran the mirror"),
                Pass::Delayed => {
                    let em1 = oe[l] + kn.nu1;
                    let int_s = st[s::INTEGRAL] + pr[p::DT] * half * (st[s::EM_PREV] + em1);
                    let (cmd, clamped) = explicit_command(pr, em1, kn.rho1, int_s, oed[l]);
                    let ring = &mut lane.st.ring;
                    let rs = ring.len() as u32;
                    ring[(n % rs) as usize] = cmd;
                    let (tau_left, tau_right) = delayed_torque(pr, lane.ur, ring, n);
                    st[s::TAU] = tau_right;
                    st[s::F] = f_end[l];
                    st[s::INTEGRAL] = int_s;
                    st[s::EM_PREV] = em1;
                    StepOut { sub_peak: R::zero(), tau: tau_right, tau_left, f: f_end[l], clamped, rho: kn.rho1 }
                }
                Pass::Solve => {
                    let sv = solved[l].expect("a solved lane has its torque");
                    let int_s = st[s::INTEGRAL] + pr[p::DT] * half * (st[s::EM_PREV] + sv.e_m);
                    st[s::TAU] = sv.tau;
                    st[s::F] = sv.f;
                    st[s::K_LAW] = sv.k_law;
                    st[s::INTEGRAL] = int_s;
                    st[s::EM_PREV] = sv.e_m;
                    StepOut { sub_peak: R::zero(), tau: sv.tau, tau_left: sv.tau, f: sv.f, clamped: sv.clamped, rho: kn.rho1 }
                }
                Pass::Idle => continue,
            };
            lane.active = record_sample(pr, lane.ur, &mut lane.st.metrics, &cfgs[l], setup.decimate, n, &out, (oe[l], oed[l], ow[l]), lane.traj.as_deref_mut());
            if !lane.active {
                // Frozen (diverged): keep its lanes finite for the rest of the group.
                for k in 0..slots {
                    x[k][l] = R::zero();
                    v[k][l] = R::zero();
                }
            }
        }
    }
    lanes.into_iter().map(|lane| (lane.st.metrics, lane.traj.map(|t| (lane.traj_slot as usize, t)))).collect()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_group_avx512<R: Real, const W: usize>(batch: &KernelBatch, ks: &[usize], samples: usize) -> Vec<LaneResult<R>> {
    run_group::<R, W>(batch, ks, samples)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_group_avx2<R: Real, const W: usize>(batch: &KernelBatch, ks: &[usize], samples: usize) -> Vec<LaneResult<R>> {
    run_group::<R, W>(batch, ks, samples)
}

/// The instruction set the lane engine runs with on this CPU (`AVX-512`, `AVX2+FMA`, `baseline`).
pub fn lane_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "AVX-512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return "AVX2+FMA";
        }
    }
    "baseline"
}

/// Runs the instances `ks` (at most `W`) as one lane group, with the widest instruction set this
/// CPU has. Returns one result per instance of `ks`, in order.
pub fn run_lane_group<R: Real, const W: usize>(batch: &KernelBatch, ks: &[usize], samples: usize) -> Vec<LaneResult<R>> {
    assert!(ks.len() <= W, "a lane group holds at most {W} instances");
    #[cfg(target_arch = "x86_64")]
    {
        match lane_isa() {
            // SAFETY: the CPU has the features these copies were compiled for (checked just now).
            "AVX-512" => return unsafe { run_group_avx512::<R, W>(batch, ks, samples) },
            "AVX2+FMA" => return unsafe { run_group_avx2::<R, W>(batch, ks, samples) },
            _ => {}
        }
    }
    run_group::<R, W>(batch, ks, samples)
}
