//! The vectorised CPU engine of the modal kernel: `W` instances of a batch step in lockstep, one
//! group per rayon task, so that the per-mode linear algebra (propagation, end-value response,
//! outputs: about 85 % of a step's counted operations at 8 modes) runs across instances in SIMD
//! lanes. It computes exactly what the scalar mirror ([`crate::kernels::modal`]) computes, bit for bit in both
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
//!   (A masked Newton solve across lanes was tried: bit-identical, and no faster on AVX-512.)
//! - **Stiff steps fall back to the mirror**: a lane whose law is stiff at the step's start, or turns
//!   out stiff at its end, is restored and redone by `advance_step_from` (the scalar sub-steps), which
//!   is rare (none in the benchmark sweep) and keeps the sub-step logic in one place.
//!
//! The one-pass step below is `advance_step`'s first pass (`sub = false`: a whole FOH step; delayed:
//! the known torque and the explicit law after it; a delay shorter than the step: the blended
//! solve, whose constants `SolveConstants` gathers per lane), in the same order.

#[cfg(target_arch = "x86_64")]
use super::lanes_metrics::{Avx2, Avx512};
use super::lanes_metrics::{Baseline, ConfigLanes, MetricLanes, MetricsIsa, SampleLanes};
use super::lanes_solve::{solve_torque_lanes, SolveConstants, SolveInputs, SolvedLanes};
use crate::kernels::modal::{
    advance_step_from, delayed_torque, explicit_command, fold_switch_on_peak, initial_sample,
    measured_rate, metric_config, outputs, record_sample, record_trajectory, step_knowns, Knowns,
    StepOut, MAX_SLOTS,
};
use crate::kernels::shared::metrics::MetricConfig;
use crate::metrics::slot;
use crate::real::Real;
use crate::scheme::batch::{param_row, InstanceState};
use crate::scheme::layout::NO_TRAJECTORY;
use crate::scheme::modal::layout::{p, s, u};
use crate::scheme::modal::ModalSetup;
use crate::scheme::KernelBatch;

/// Lanes per group for a scalar of `bytes` bytes: one 512-bit register (8 f64, 16 f32).
pub const fn lanes_for(bytes: usize) -> usize {
    64 / bytes
}

/// Per-mode coefficients of a group, lane-minor: `coef[k * MC + c][lane]`.
type Coef<R, const W: usize> = Vec<[R; W]>;
/// Modal coordinates (or rates) of a group: `[mode][lane]`.
type Modal<R, const W: usize> = [[R; W]; MAX_SLOTS];

/// [`crate::kernels::modal::propagate`] of a whole step (`sub = false`, FOH weight 1) across lanes: overwrites
/// x, v with the predictions and returns (e*, e_t*, z*) per lane.
#[inline(always)]
fn propagate_lanes<R: Real, const W: usize, const DAMPED: bool>(
    coef: &Coef<R, W>,
    x: &mut Modal<R, W>,
    v: &mut Modal<R, W>,
    slots: usize,
    delayed: &[bool; W],
    starts: &StepStarts<R, W>,
) -> ([R; W], [R; W], [R; W]) {
    let (tau_start, f_start) = (&starts.tau_start, &starts.f_start);
    let (tau_end_known, hat) = (&starts.tau_end_known, &starts.hat);
    let (tail0, tail1) = (&starts.tail0, &starts.tail1);
    // Groups without a delayed lane (most sweeps) skip the known-input terms, as the mirror does
    // per instance; mixed groups compute both and select per lane.
    let any_delayed = delayed.iter().any(|&d| d);
    let one = R::one();
    let (mut e, mut edot, mut z) = ([R::zero(); W], [R::zero(); W], [R::zero(); W]);
    for k in 0..slots {
        let b = k * p::MC;
        let (c, sw, ws) = (&coef[b + p::C], &coef[b + p::SW], &coef[b + p::WS]);
        // Undamped groups (DAMPED = false) read C for the velocity too (it equals CV there): one
        // load fewer in the hottest loop, which then compiles as before damping existed (measured:
        // the extra load cost the plain sweeps 45 %).
        let cv = if DAMPED { &coef[b + p::CV] } else { c };
        let (p0, p1, v0, v1) = (
            &coef[b + p::P0],
            &coef[b + p::P1],
            &coef[b + p::V0],
            &coef[b + p::V1],
        );
        let (gt, gf, oe, oz) = (
            &coef[b + p::GT],
            &coef[b + p::GF],
            &coef[b + p::OE],
            &coef[b + p::OZ],
        );
        let (pt0, pt1, vt0, vt1) = (
            &coef[b + p::PT0],
            &coef[b + p::PT1],
            &coef[b + p::VT0],
            &coef[b + p::VT1],
        );
        let (ph, vh) = (&coef[b + p::PH], &coef[b + p::VH]);
        let (xk, vk) = (&mut x[k], &mut v[k]);
        for l in 0..W {
            let u0 = one * gt[l] * tau_start[l] + gf[l] * f_start[l];
            let mut xn = c[l] * xk[l] + sw[l] * vk[l] + p0[l] * u0;
            let mut vn = cv[l] * vk[l] - ws[l] * xk[l] + v0[l] * u0;
            if any_delayed {
                let u1 = gt[l] * tau_end_known[l];
                let ut0 = gt[l] * tail0[l];
                let ut1 = gt[l] * tail1[l];
                let uh = gt[l] * hat[l];
                let xd = xn + p1[l] * u1 + (pt0[l] * ut0 + pt1[l] * ut1) + ph[l] * uh;
                let vd = vn + v1[l] * u1 + (vt0[l] * ut0 + vt1[l] * ut1) + vh[l] * uh;
                xn = if delayed[l] { xd } else { xn };
                vn = if delayed[l] { vd } else { vn };
            }
            xk[l] = xn;
            vk[l] = vn;
            e[l] += oe[l] * xn;
            edot[l] += oe[l] * vn;
            z[l] += oz[l] * vn;
        }
    }
    (e, edot, z)
}

/// [`crate::kernels::modal::finish`] of a whole step (FOH, the end torque less `hat_weight` times
/// the hat: phi for a delay shorter than the step, 0 otherwise) across lanes.
#[inline(always)]
fn finish_lanes<R: Real, const W: usize>(
    coef: &Coef<R, W>,
    x: &mut Modal<R, W>,
    v: &mut Modal<R, W>,
    slots: usize,
    tau_end: &[R; W],
    f_end: &[R; W],
    hat_weight: &[R; W],
) {
    // Groups without a blended lane (most sweeps) skip the hat's terms: p1 - 0 ph is p1 exactly.
    let any_blend = hat_weight.iter().any(|&w| w != R::zero());
    for k in 0..slots {
        let b = k * p::MC;
        let (p1, v1, gt, gf) = (
            &coef[b + p::P1],
            &coef[b + p::V1],
            &coef[b + p::GT],
            &coef[b + p::GF],
        );
        let (ph, vh) = (&coef[b + p::PH], &coef[b + p::VH]);
        let (xk, vk) = (&mut x[k], &mut v[k]);
        for l in 0..W {
            let ut = gt[l] * tau_end[l];
            let uf = gf[l] * f_end[l];
            let (pt, vt) = if any_blend {
                (p1[l] - hat_weight[l] * ph[l], v1[l] - hat_weight[l] * vh[l])
            } else {
                (p1[l], v1[l])
            };
            xk[l] = xk[l] + pt * ut + p1[l] * uf;
            vk[l] = vk[l] + vt * ut + v1[l] * uf;
        }
    }
}

/// [`crate::kernels::modal::outputs`] across lanes: (e, e_t, w(l)) per lane.
#[inline(always)]
fn outputs_lanes<R: Real, const W: usize>(
    coef: &Coef<R, W>,
    x: &Modal<R, W>,
    v: &Modal<R, W>,
    slots: usize,
) -> ([R; W], [R; W], [R; W]) {
    let (mut e, mut edot, mut w) = ([R::zero(); W], [R::zero(); W], [R::zero(); W]);
    for k in 0..slots {
        let b = k * p::MC;
        let (oe, ow) = (&coef[b + p::OE], &coef[b + p::OW]);
        for l in 0..W {
            e[l] += oe[l] * x[k][l];
            edot[l] += oe[l] * v[k][l];
            w[l] += ow[l] * x[k][l];
        }
    }
    (e, edot, w)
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
    /// The whole-step pass of a delay shorter than the step (after its switch-on): the solve for
    /// the command, blended into the end torque.
    Blend,
    /// The law is stiff, or the switch-on step of a delay shorter than the step: the mirror's step
    /// (`advance_step_from`).
    Stiff,
}

/// Results of one instance: raw metric slots and, when captured, (slot, trajectory).
pub type LaneResult<R> = ([R; slot::COUNT], Option<(usize, Vec<R>)>);

/// Runs the instances `ks` (at most `W`) of the batch in lockstep, samples 0..=steps: the mirror's
/// initial sample lane by lane, then every step across the lanes ([`lane_step`]).
#[inline(always)]
fn run_group<R: Real, const W: usize, I: MetricsIsa>(
    batch: &KernelBatch,
    ks: &[usize],
    samples: usize,
) -> Vec<LaneResult<R>> {
    let mut lanes = group_lanes(batch, ks, samples);
    let group = Group::<R, W>::gather(batch.setup, &lanes);
    let mut gs = GroupState {
        x: [[R::zero(); W]; MAX_SLOTS],
        v: [[R::zero(); W]; MAX_SLOTS],
        mets: [[R::zero(); W]; slot::COUNT],
    };
    initial_samples(&group, &mut lanes, &mut gs);
    for n in 1..=group.setup.steps {
        if !lanes.iter().any(|lane| lane.active) {
            break;
        }
        lane_step::<R, W, I>(&group, &mut lanes, &mut gs, n);
    }
    lane_results(lanes, &gs.mets)
}

/// The lanes of the instances `ks`: parameter rows, initial states, trajectories where captured.
#[inline(always)]
fn group_lanes<'a, R: Real>(
    batch: &'a KernelBatch,
    ks: &[usize],
    samples: usize,
) -> Vec<Lane<'a, R>> {
    let setup = batch.setup;
    let uw = setup.uparam_count();
    ks.iter()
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
        .collect()
}

/// A group's constants, gathered once from its lanes' parameter rows.
struct Group<R, const W: usize> {
    /// The batch's setup.
    setup: ModalSetup,
    /// Mode slots in use.
    slots: usize,
    /// The per-mode coefficients, lane-minor.
    coef: Coef<R, W>,
    /// Whether any lane's modes are damped (their velocity factor CV differs from C).
    damped: bool,
    /// Each lane's metric configuration.
    cfgs: Vec<MetricConfig<R>>,
    /// The implicit solve's constants.
    solve_k: SolveConstants<R, W>,
    /// The metric configurations, lane-minor (missing lanes: ones).
    metric_cfg: ConfigLanes<R, W>,
}

impl<R: Real, const W: usize> Group<R, W> {
    /// The constants of the group `lanes` of a batch with `setup`.
    #[inline(always)]
    fn gather(setup: ModalSetup, lanes: &[Lane<R>]) -> Self {
        let slots = setup.slots;
        let mut coef: Coef<R, W> = vec![[R::zero(); W]; slots * p::MC];
        for (l, lane) in lanes.iter().enumerate() {
            for (c, row) in coef.iter_mut().enumerate() {
                row[l] = lane.pr[p::MODE0 + c];
            }
        }
        let damped = (0..slots).any(|k| coef[k * p::MC + p::CV] != coef[k * p::MC + p::C]);
        let cfgs: Vec<_> = lanes
            .iter()
            .map(|lane| metric_config(&lane.pr, &setup))
            .collect();
        let blended: Vec<bool> = lanes
            .iter()
            .map(|lane| lane.ur[u::DELAY_ON] != 0 && lane.ur[u::DELAY_M] == 0)
            .collect();
        let solve_k = SolveConstants::<R, W>::gather(
            &lanes.iter().map(|lane| &lane.pr[..]).collect::<Vec<_>>(),
            &blended,
        );
        let lane_col = |f: &dyn Fn(&MetricConfig<R>) -> R| -> [R; W] {
            std::array::from_fn(|l| cfgs.get(l).map_or(R::one(), f))
        };
        let metric_cfg = ConfigLanes {
            dt: lane_col(&|c| c.dt),
            settle_tol: lane_col(&|c| c.settle_tol),
            theta_d: lane_col(&|c| c.theta_d),
            tip_bound: lane_col(&|c| c.tip_bound),
            last_step: setup.steps,
            residual_start: setup.residual_start,
        };
        Group {
            setup,
            slots,
            coef,
            damped,
            cfgs,
            solve_k,
            metric_cfg,
        }
    }
}

/// A group's running state across the lanes: the modal coordinates and rates, the metrics.
struct GroupState<R, const W: usize> {
    /// Modal coordinates.
    x: Modal<R, W>,
    /// Modal rates.
    v: Modal<R, W>,
    /// The metric slots.
    mets: MetricLanes<R, W>,
}

/// Sample 0: the mirror's initial sample, lane by lane; then the modal state and the metrics into
/// the lanes.
#[inline(always)]
fn initial_samples<R: Real, const W: usize>(
    group: &Group<R, W>,
    lanes: &mut [Lane<R>],
    gs: &mut GroupState<R, W>,
) {
    let (setup, slots) = (&group.setup, group.slots);
    for (l, lane) in lanes.iter_mut().enumerate() {
        let out = initial_sample(
            &lane.pr,
            lane.ur,
            &mut lane.st.state,
            &mut lane.st.ring,
            slots,
        );
        let (e, edot, _, w_tip) = {
            let (xs, rest) = lane.st.state[s::X0..].split_at(slots);
            outputs(&lane.pr, xs, &rest[..slots], slots)
        };
        lane.active = record_sample(
            &lane.pr,
            lane.ur,
            &mut lane.st.metrics,
            &group.cfgs[l],
            setup.decimate,
            0,
            &out,
            (e, edot, w_tip),
            lane.traj.as_deref_mut(),
        );
        if lane.active {
            fold_switch_on_peak(lane.ur, &mut lane.st.metrics, &lane.st.ring, setup.steps);
        }
        for k in 0..slots {
            gs.x[k][l] = lane.st.state[s::X0 + k];
            gs.v[k][l] = lane.st.state[s::X0 + slots + k];
        }
    }
    for (l, lane) in lanes.iter().enumerate() {
        for (k, row) in gs.mets.iter_mut().enumerate() {
            row[l] = lane.st.metrics[k];
        }
    }
}

/// Sample n: the step from n - 1 across the lanes. Each lane's knowns and pass, the propagation,
/// the implicit solve and the end values, the mirror's step for the stiff lanes, then the sample
/// into the metrics and trajectories.
#[inline(always)]
fn lane_step<R: Real, const W: usize, I: MetricsIsa>(
    group: &Group<R, W>,
    lanes: &mut [Lane<R>],
    gs: &mut GroupState<R, W>,
    n: u32,
) {
    let (coef, slots) = (&group.coef, group.slots);
    let step = n - 1;
    let mut starts = step_starts(lanes, step);
    let (x_save, v_save) = (gs.x, gs.v);
    let pred = propagate_group(group, gs, &starts);
    // End values: the implicit solve across the lanes (`lanes_solve`), or the delayed tip force.
    let (inp, cmd) = solve_inputs(lanes, &starts, pred, step);
    let sv = solve_torque_lanes(&group.solve_k, &inp);
    let ends = end_values(lanes, &mut starts, &sv, &cmd, &pred.2);
    let (x, v) = (&mut gs.x, &mut gs.v);
    finish_lanes(
        coef,
        x,
        v,
        slots,
        &ends.tau_end,
        &ends.f_end,
        &ends.hat_weight,
    );
    let stiff_out = stiff_lanes(lanes, &starts, (&x_save, &v_save), gs, slots, step);
    let o = outputs_lanes(coef, &gs.x, &gs.v, slots);
    let (outs, live) = lane_outs(lanes, &starts, &sv, &ends, &stiff_out, &o, n);
    record_lanes::<R, W, I>(group, lanes, gs, &outs, live, &o, n);
}

/// What each lane does in a step and its known inputs (the mirror's `Knowns`, lane-minor where
/// the propagation reads them).
struct StepStarts<R, const W: usize> {
    /// Each lane's pass.
    pass: [Pass; W],
    /// Each active lane's knowns.
    kns: [Option<Knowns<R>>; W],
    /// Applied torque at the start, N m.
    tau_start: [R; W],
    /// Tip force at the start, N.
    f_start: [R; W],
    /// Known end torque (delayed), N m.
    tau_end_known: [R; W],
    /// The switch-on tail's torques, N m.
    tail0: [R; W],
    /// The switch-on tail's end torque, N m.
    tail1: [R; W],
    /// The hat's height at the delayed torque's kink, N m.
    hat: [R; W],
}

/// Each active lane's knowns (`step_knowns`, which advances its grid recurrences) and its pass.
#[inline(always)]
fn step_starts<R: Real, const W: usize>(lanes: &mut [Lane<R>], step: u32) -> StepStarts<R, W> {
    let zero_w = [R::zero(); W];
    let mut starts = StepStarts {
        pass: [Pass::Idle; W],
        kns: [None; W],
        tau_start: zero_w,
        f_start: zero_w,
        tau_end_known: zero_w,
        tail0: zero_w,
        tail1: zero_w,
        hat: zero_w,
    };
    for (l, lane) in lanes.iter_mut().enumerate() {
        if !lane.active {
            continue;
        }
        let kn = step_knowns(&lane.pr, lane.ur, &mut lane.st.state, &lane.st.ring, step);
        // The switch-on of a delay shorter than the step (its tail) runs the mirror's step, as
        // a stiff step does; so does every step of an instance with actuator limits (not
        // vectorised: the limits are a per-instance option, off in the plain sweeps).
        let switch = step == lane.ur[u::SWITCH_STEP];
        let limited = lane.pr[p::TAU_LIMITED] != R::zero();
        starts.pass[l] = if kn.sub || (kn.short && switch) || limited {
            Pass::Stiff
        } else if kn.short {
            Pass::Blend
        } else if kn.delayed {
            Pass::Delayed
        } else {
            Pass::Solve
        };
        starts.tau_start[l] = kn.tau_start;
        starts.f_start[l] = lane.st.state[s::F];
        starts.tau_end_known[l] = kn.tau_end_known;
        starts.tail0[l] = kn.tail0;
        starts.tail1[l] = kn.tail1;
        starts.hat[l] = kn.hat;
        starts.kns[l] = Some(kn);
    }
    starts
}

/// The predictions across the lanes (e*, e_t*, z*) ([`propagate_lanes`], damped or not).
#[inline(always)]
fn propagate_group<R: Real, const W: usize>(
    group: &Group<R, W>,
    gs: &mut GroupState<R, W>,
    starts: &StepStarts<R, W>,
) -> ([R; W], [R; W], [R; W]) {
    let (coef, slots) = (&group.coef, group.slots);
    let delayed: [bool; W] =
        std::array::from_fn(|l| matches!(starts.pass[l], Pass::Delayed | Pass::Blend));
    let (x, v) = (&mut gs.x, &mut gs.v);
    if group.damped {
        propagate_lanes::<R, W, true>(coef, x, v, slots, &delayed, starts)
    } else {
        propagate_lanes::<R, W, false>(coef, x, v, slots, &delayed, starts)
    }
}

/// The solve's inputs of the solved lanes (undelayed, and blended: the predictions shifted by phi
/// c_n times the responses, as `blend_inputs` shifts them) and each blended lane's last command.
#[inline(always)]
fn solve_inputs<R: Real, const W: usize>(
    lanes: &[Lane<R>],
    starts: &StepStarts<R, W>,
    pred: ([R; W], [R; W], [R; W]),
    step: u32,
) -> (SolveInputs<R, W>, [R; W]) {
    let zero_w = [R::zero(); W];
    let (pe, ped, pz) = pred;
    let pass = &starts.pass;
    let mut inp = SolveInputs {
        solve: std::array::from_fn(|l| matches!(pass[l], Pass::Solve | Pass::Blend)),
        e_pred: pe,
        edot_pred: ped,
        z_pred: pz,
        rho: zero_w,
        nu: zero_w,
        integral: zero_w,
        em_prev: zero_w,
        tau_start: zero_w,
        anchor_u: zero_w,
        anchor_at: zero_w,
    };
    // The last command, which a delay shorter than the step blends into the end torque.
    let mut cmd = zero_w;
    for (l, lane) in lanes.iter().enumerate() {
        if let (Some(kn), true) = (starts.kns[l], inp.solve[l]) {
            let st = &lane.st.state;
            inp.rho[l] = kn.rho1;
            inp.nu[l] = kn.nu1;
            inp.integral[l] = st[s::INTEGRAL];
            inp.em_prev[l] = st[s::EM_PREV];
            inp.tau_start[l] = kn.tau_start;
            inp.anchor_u[l] = st[s::ATANH_U];
            inp.anchor_at[l] = st[s::ATANH_AT];
            if pass[l] == Pass::Blend {
                // `blend_inputs`: the predictions shifted by phi c_n times the responses.
                let pr = &lane.pr;
                let ring = &lane.st.ring;
                cmd[l] = ring[(step % ring.len() as u32) as usize];
                let known = pr[p::DELAY_PHI] * cmd[l];
                inp.e_pred[l] = pe[l] + pr[p::SET_BLEND + p::A_E1] * known;
                inp.edot_pred[l] = ped[l] + pr[p::SET_BLEND + p::A_D1] * known;
                inp.tau_start[l] = cmd[l];
            }
            // The law reads the measured rate (`law_predictions`, after the blend's shift).
            inp.edot_pred[l] = measured_rate(lane.ur, inp.edot_pred[l], kn.rate1);
        }
    }
    (inp, cmd)
}

/// The end values [`finish_lanes`] adds, per lane.
struct EndValues<R, const W: usize> {
    /// The applied end torque, N m.
    tau_end: [R; W],
    /// The end tip force, N.
    f_end: [R; W],
    /// The hat's weight in the end torque's response (phi where blended, else 0).
    hat_weight: [R; W],
}

/// Each lane's end values from the solve (or the delayed tip force); a lane stiff at the end
/// (where its step may be sub-divided) turns `Stiff`, to be redone in sub-steps.
#[inline(always)]
fn end_values<R: Real, const W: usize>(
    lanes: &[Lane<R>],
    starts: &mut StepStarts<R, W>,
    sv: &SolvedLanes<R, W>,
    cmd: &[R; W],
    pz: &[R; W],
) -> EndValues<R, W> {
    let zero_w = [R::zero(); W];
    let (mut tau_end, mut f_end, mut hat_weight) = (zero_w, zero_w, zero_w);
    let pass = &mut starts.pass;
    for (l, lane) in lanes.iter().enumerate() {
        let pr = &lane.pr;
        // Stiff at the end (where the step may be sub-divided): redone in sub-steps.
        let stiff_end = sv.k_law[l] > pr[p::K_STIFF];
        match pass[l] {
            Pass::Delayed => f_end[l] = -(pr[p::SET_FOH + p::A_KAPPA] * pz[l]),
            Pass::Solve if stiff_end => pass[l] = Pass::Stiff,
            Pass::Solve => {
                tau_end[l] = sv.tau[l];
                f_end[l] = sv.f[l];
            }
            Pass::Blend if stiff_end && starts.kns[l].is_some_and(|kn| kn.sub_ok) => {
                pass[l] = Pass::Stiff
            }
            Pass::Blend => {
                let phi = pr[p::DELAY_PHI];
                let t = phi * cmd[l] + (R::one() - phi) * sv.tau[l];
                tau_end[l] = t;
                f_end[l] = -(pr[p::SET_BLEND + p::A_KAPPA] * pz[l])
                    - pr[p::SET_BLEND + p::A_KAPPA_AZT] * t;
                hat_weight[l] = phi;
            }
            Pass::Stiff | Pass::Idle => {}
        }
    }
    EndValues {
        tau_end,
        f_end,
        hat_weight,
    }
}

/// Stiff lanes: the mirror's step (`advance_step_from`, its sub-steps) from the saved modal
/// state, whose end state then replaces the lanes' own.
#[inline(always)]
fn stiff_lanes<R: Real, const W: usize>(
    lanes: &mut [Lane<R>],
    starts: &StepStarts<R, W>,
    saved: (&Modal<R, W>, &Modal<R, W>),
    gs: &mut GroupState<R, W>,
    slots: usize,
    step: u32,
) -> [Option<StepOut<R>>; W] {
    let (x_save, v_save) = saved;
    let mut stiff_out: [Option<StepOut<R>>; W] = [None; W];
    for (l, lane) in lanes.iter_mut().enumerate() {
        if starts.pass[l] != Pass::Stiff {
            continue;
        }
        let st = &mut lane.st.state;
        for k in 0..slots {
            st[s::X0 + k] = x_save[k][l];
            st[s::X0 + slots + k] = v_save[k][l];
        }
        let kn = starts.kns[l].expect("a stiff lane has its knowns");
        stiff_out[l] = Some(advance_step_from(
            &lane.pr,
            lane.ur,
            st,
            &mut lane.st.ring,
            slots,
            step,
            &kn,
        ));
        for k in 0..slots {
            gs.x[k][l] = st[s::X0 + k];
            gs.v[k][l] = st[s::X0 + slots + k];
        }
    }
    stiff_out
}

/// Each live lane's sample at t_n and its state written back: the stiff lanes' from the mirror,
/// the delayed ones' ([`delayed_lane_out`]) and the solved ones' ([`solved_lane_out`]). Returns
/// the samples and which lanes are live (active this step).
#[inline(always)]
fn lane_outs<R: Real, const W: usize>(
    lanes: &mut [Lane<R>],
    starts: &StepStarts<R, W>,
    sv: &SolvedLanes<R, W>,
    ends: &EndValues<R, W>,
    stiff_out: &[Option<StepOut<R>>; W],
    o: &([R; W], [R; W], [R; W]),
    n: u32,
) -> ([StepOut<R>; W], [bool; W]) {
    let (oe, oed, _) = o;
    let mut outs = [StepOut {
        sub_peak: R::zero(),
        tau: R::zero(),
        tau_left: R::zero(),
        f: R::zero(),
        clamped: false,
        limited: false,
        f_limited: false,
        rho: R::one(),
    }; W];
    let mut live = [false; W];
    for (l, lane) in lanes.iter_mut().enumerate() {
        let Some(kn) = starts.kns[l] else { continue };
        outs[l] = match starts.pass[l] {
            Pass::Stiff => stiff_out[l].expect("a stiff lane ran the mirror"),
            Pass::Delayed => delayed_lane_out(lane, &kn, (oe[l], oed[l]), ends.f_end[l], n),
            pass @ (Pass::Solve | Pass::Blend) => solved_lane_out(lane, &kn, pass, sv, ends, l, n),
            Pass::Idle => continue,
        };
        live[l] = true;
    }
    (outs, live)
}

/// A delayed lane's end of step (the mirror's explicit path): the law at the new state, its
/// command into the ring, the delayed torque at t_n, the state row.
#[inline(always)]
fn delayed_lane_out<R: Real>(
    lane: &mut Lane<R>,
    kn: &Knowns<R>,
    o: (R, R),
    f_end: R,
    n: u32,
) -> StepOut<R> {
    let half = R::from_f64(0.5);
    let pr = &lane.pr;
    let st = &mut lane.st.state;
    let em1 = o.0 + kn.nu1;
    let int_s = st[s::INTEGRAL] + pr[p::DT] * half * (st[s::EM_PREV] + em1);
    let rate_m = measured_rate(lane.ur, o.1, kn.rate1);
    let (cmd, clamped) = explicit_command(pr, em1, kn.rho1, int_s, rate_m);
    let ring = &mut lane.st.ring;
    let rs = ring.len() as u32;
    ring[(n % rs) as usize] = cmd;
    let (tau_left, tau_right) = delayed_torque(pr, lane.ur, ring, n);
    st[s::TAU] = tau_right;
    st[s::F] = f_end;
    st[s::INTEGRAL] = int_s;
    st[s::EM_PREV] = em1;
    StepOut {
        sub_peak: R::zero(),
        tau: tau_right,
        tau_left,
        f: f_end,
        clamped,
        limited: false,
        f_limited: false,
        rho: kn.rho1,
    }
}

/// A solved lane's end of step (undelayed, or blended: its command into the ring): the state row.
#[inline(always)]
fn solved_lane_out<R: Real, const W: usize>(
    lane: &mut Lane<R>,
    kn: &Knowns<R>,
    pass: Pass,
    sv: &SolvedLanes<R, W>,
    ends: &EndValues<R, W>,
    l: usize,
    n: u32,
) -> StepOut<R> {
    let half = R::from_f64(0.5);
    let pr = &lane.pr;
    let st = &mut lane.st.state;
    let int_s = st[s::INTEGRAL] + pr[p::DT] * half * (st[s::EM_PREV] + sv.e_m[l]);
    // The applied end torque and tip force: the solved ones, or from the blend.
    let (tau, f) = if pass == Pass::Blend {
        let ring = &mut lane.st.ring;
        let rs = ring.len() as u32;
        ring[(n % rs) as usize] = sv.tau[l];
        (ends.tau_end[l], ends.f_end[l])
    } else {
        (sv.tau[l], sv.f[l])
    };
    st[s::TAU] = tau;
    st[s::F] = f;
    st[s::K_LAW] = sv.k_law[l];
    st[s::INTEGRAL] = int_s;
    st[s::EM_PREV] = sv.e_m[l];
    st[s::ATANH_U] = sv.anchor_u[l];
    st[s::ATANH_AT] = sv.anchor_at[l];
    StepOut {
        sub_peak: R::zero(),
        tau,
        tau_left: tau,
        f,
        clamped: sv.clamped[l],
        limited: false,
        f_limited: false,
        rho: kn.rho1,
    }
}

/// The mirror's `record_sample` across the lanes: sub-step peaks, the accumulator, the actuator's
/// caps, then the captured trajectories lane by lane; a lane that diverged is frozen.
#[inline(always)]
fn record_lanes<R: Real, const W: usize, I: MetricsIsa>(
    group: &Group<R, W>,
    lanes: &mut [Lane<R>],
    gs: &mut GroupState<R, W>,
    outs: &[StepOut<R>; W],
    live: [bool; W],
    o: &([R; W], [R; W], [R; W]),
    n: u32,
) {
    let (oe, oed, ow) = o;
    let (metric_cfg, mets) = (&group.metric_cfg, &mut gs.mets);
    for l in 0..W {
        if live[l] {
            mets[slot::MAX_E_OVER_RHO][l] = mets[slot::MAX_E_OVER_RHO][l].max(outs[l].sub_peak);
        }
    }
    let t_n: [R; W] = std::array::from_fn(|l| R::from_f64(n as f64) * metric_cfg.dt[l]);
    let sample = SampleLanes {
        t: t_n,
        e: *oe,
        rho: std::array::from_fn(|l| outs[l].rho),
        w_tip: *ow,
        tau: std::array::from_fn(|l| outs[l].tau),
        tau_left: std::array::from_fn(|l| outs[l].tau_left),
        f: std::array::from_fn(|l| outs[l].f),
        clamped: std::array::from_fn(|l| outs[l].clamped),
        limited: std::array::from_fn(|l| outs[l].limited),
        f_limited: std::array::from_fn(|l| outs[l].f_limited),
    };
    let still = I::update(mets, &sample, metric_cfg, n, live);
    for (l, lane) in lanes.iter().enumerate() {
        if still[l] && lane.pr[p::TAU_LIMITED] != R::zero() {
            // The mirror's `cap_torque_peak`.
            mets[slot::TAU_MAX][l] = mets[slot::TAU_MAX][l].min(lane.pr[p::TAU_MAX]);
            mets[slot::F_MAX][l] = mets[slot::F_MAX][l].min(lane.pr[p::F_MAX]);
        }
    }
    for (l, lane) in lanes.iter_mut().enumerate() {
        if !live[l] {
            continue;
        }
        lane.active = still[l];
        if still[l] {
            if lane.traj.is_some() {
                record_trajectory(
                    &lane.pr,
                    lane.ur,
                    group.setup.decimate,
                    n,
                    &outs[l],
                    (oe[l], oed[l], ow[l]),
                    lane.traj.as_deref_mut(),
                );
            }
        } else {
            // Frozen (diverged): keep its lanes finite for the rest of the group.
            for k in 0..group.slots {
                gs.x[k][l] = R::zero();
                gs.v[k][l] = R::zero();
            }
        }
    }
}

/// Each lane's raw metric slots and, where captured, its trajectory.
#[inline(always)]
fn lane_results<R: Real, const W: usize>(
    lanes: Vec<Lane<R>>,
    mets: &MetricLanes<R, W>,
) -> Vec<LaneResult<R>> {
    lanes
        .into_iter()
        .enumerate()
        .map(|(l, mut lane)| {
            for (k, row) in mets.iter().enumerate() {
                lane.st.metrics[k] = row[l];
            }
            (
                lane.st.metrics,
                lane.traj.map(|t| (lane.traj_slot as usize, t)),
            )
        })
        .collect()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_group_avx512<R: Real, const W: usize>(
    batch: &KernelBatch,
    ks: &[usize],
    samples: usize,
) -> Vec<LaneResult<R>> {
    run_group::<R, W, Avx512>(batch, ks, samples)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_group_avx2<R: Real, const W: usize>(
    batch: &KernelBatch,
    ks: &[usize],
    samples: usize,
) -> Vec<LaneResult<R>> {
    run_group::<R, W, Avx2>(batch, ks, samples)
}

/// The instruction set the lane engine runs with on this CPU (`AVX-512`, `AVX2+FMA`, `baseline`).
pub fn lane_isa() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return "AVX-512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "AVX2+FMA";
        }
    }
    "baseline"
}

/// Runs the instances `ks` (at most `W`) as one lane group, with the widest instruction set this
/// CPU has. Returns one result per instance of `ks`, in order.
pub fn run_lane_group<R: Real, const W: usize>(
    batch: &KernelBatch,
    ks: &[usize],
    samples: usize,
) -> Vec<LaneResult<R>> {
    assert!(ks.len() <= W, "a lane group holds at most {W} instances");
    #[cfg(target_arch = "x86_64")]
    {
        match lane_isa() {
            // SAFETY: the CPU has the features these copies were compiled for (checked just now).
            "AVX-512" => return unsafe { run_group_avx512::<R, W>(batch, ks, samples) },
            // SAFETY: as above, for AVX2 and FMA.
            "AVX2+FMA" => return unsafe { run_group_avx2::<R, W>(batch, ks, samples) },
            _ => {}
        }
    }
    run_group::<R, W, Baseline>(batch, ks, samples)
}
