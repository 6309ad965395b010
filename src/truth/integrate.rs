//! The truth tier's integrator: classical RK4 on the Hermite FEM model
//! `M q'' + K q = b_tau tau + b_f f`, with the PID integral `I' = e_m` as one more state, under
//! local error control.
//!
//! # Grid and sub-steps
//!
//! Samples (metrics accumulator, observer, trajectory) lie on a uniform grid `t_n = n dt`. Inside
//! each grid step the state is carried by RK4 sub-steps of adaptive size `h <= h_max`, with
//! `h_max = min(dt, omega_dt / omega_max)` (`omega_dt` = [`TRUTH_OMEGA_DT`] = 0.25, a ninth of
//! RK4's stability limit 2.83 on the imaginary axis, so every FEM mode, the stiff top included, is
//! resolved whatever the user's `dt`). The default grid step is `h_max` itself: where the error
//! allows, each grid step is one accepted sub-step and the scheme is the fixed-step RK4 the tier
//! had before. The control is evaluated at every stage from the stage state and time (continuous-time
//! control, no sample-and-hold).
//!
//! # Error estimate: RK4 with its FSAL 3rd-order companion
//!
//! With `k5 = f(t + h, y_{n+1})` (the next sub-step's first stage, "first same as last"), the
//! weights `(1/6, 1/3, 1/3, 0, 1/6)` on `(k1, k2, k3, k4, k5)` form a third-order method (all
//! four order-3 conditions hold; `sum b a c^2 = 7/72 != 1/12` so not 4th). The difference to
//! RK4 is `err = h/6 (k4 - k5)`, `O(h^4)`; the 4th-order RK4 solution is propagated (local
//! extrapolation). Chosen over step doubling (11 evaluations per step instead of 4, i.e. ~2.75x the
//! cost of every smooth step) and over an embedded 5(4) pair (6-7 evaluations, and a different
//! scheme from the one the tier's balance-law and convergence evidence was built on): the estimate
//! is free, and where no grid step is refined the cost and the results are those of the fixed-step
//! RK4 the tier had before (case 1 ppc, 200 s, default tolerance: 319,695 sub-steps for 300,372
//! grid steps, the extra ones where the top FEM modes ring in the first 40 s). Its blind spot:
//! a forcing that is a pure function of time (rho(t), noise, the delayed torque) is integrated by
//! the same Simpson quadrature in both methods, so its error is not seen; those functions are smooth
//! inside a step except the random noise's knots (piecewise linear, kinks every
//! `random_interval_s`), which the tier resolves only at `h_max`.
//!
//! Norm: max over components of `|err_i| / (tol (1 + max(|y_i|, |y_{n+1,i}|)))` (absolute and
//! relative tolerance both `tol` = `numerics.truth_tol`; units rad, m, rad/s, m/s, rad s). A step
//! is accepted when the norm is <= 1; the next `h` is `h * min(4, max(0.2, 0.9 norm^(-1/4)))`,
//! capped at `h_max`; the last sub-step of a grid step is cut to land on `t_{n+1}` exactly (when
//! the remainder is less than 2 h, it is halved, so no sliver step is left).
//!
//! # Barrier rule
//!
//! Near `|e| = rho` the barrier `-k2 rho eps / (rho^2 - e^2)` is stiff like
//! `k2 / (J rho^2 (1 - u^2)^2)` (`u = e_m / rho`, `J` the hub's total inertia); an explicit step
//! can jump over the pole, where the clamp of the law ([`super::law::TruthLaw::torque`]) turns the
//! infinite barrier into a finite one. Without a torque delay the continuous law never leaves the
//! envelope (DESIGN.md §7), so for such an instance with a barrier (`k2 > 0`) a sub-step that
//! starts unclamped and has any stage (including `k5`) with a clamped command is rejected and
//! halved, down to the floor `h_max` x [`SUBSTEP_FLOOR_REL`]. At the floor the sub-step is accepted
//! (counted in [`TruthRun::floor_accepts`]) and its clamped stage marks the grid sample that ends
//! it as clamped, so the clamp count records it: the trajectory of the *clamped* law really reaches
//! `|u| = 1 - delta` there (measured: one of 48 tight 80 s envelopes, at t = 0.84 s, where the
//! envelope overtakes the still slow hub), which the unclamped law of the theorem may also do. The
//! same rule rejects a sub-step that starts clamped and has an unclamped stage: the clamp's switch
//! (a kink of the torque, invisible to the error estimate) is located to the floor in both
//! directions. Without it the clamped run above moved max |e|/rho by 1e-5 between tolerances 1e-9
//! and 1e-11; with it by 5e-9. A sub-step whose five evaluations are all clamped (a law too weak to
//! hold the envelope rides the clamp) is accepted on its error alone.
//!
//! # Torque delay
//!
//! A delay `d` is put on the grid (`dt = d / m`, `m` integer), as before: the delayed torque
//! switches on at a grid point `t_m = d`, so no sub-step straddles the jump, and a sub-step ending
//! there sees the left limit 0. The delayed command is needed at `t - d` for every stage time `t`
//! of grid step `n`, i.e. inside past grid step `n - m` at the same offset. The history keeps, for
//! every accepted sub-step end of the last `m + 1` grid steps, the three state components the law
//! reads (`theta`, `theta_t`, `I`) and their derivatives (left and right limits: they differ at
//! `t = d`); the command at a past offset is the law applied to the cubic Hermite interpolant of
//! those values on the past sub-step containing it (4th-order accurate, like RK4; at a node it is
//! the node itself). On a smooth run (one sub-step per grid step) this is exactly the old scheme:
//! commands at past grid points from the accepted states, at past midpoints from the Hermite
//! midpoint `(y_0 + y_1)/2 + dt/8 (f_0 - f_1)`. The delayed torque is history, not a function of
//! the stage state: the barrier rule does not apply, and nothing keeps |e| < rho.
//!
//! A delay shorter than the step the run would take without it (a *vanishing* delay; issue 23:
//! before, it set the grid step, and 1e-6 s was refused as 4e7 steps) keeps that step. Its delay
//! line (`RecentHistory`) holds the accepted sub-step ends at absolute times back to `t - d`. The
//! sub-step that reaches `t = d` ends there (the torque switches on: 0 before, the law at the
//! state at 0 after, the next first stage its right limit). A later sub-step longer than `d` needs
//! the state at `t - d` inside itself: the stages read it from the cubic Hermite interpolant
//! between the sub-step's start and a provisional end, starting from the explicit Euler guess and
//! iterated until that end moves by less than `VANISHING_SETTLED` of the tolerance (a contraction
//! of about `h` times the loop's rates: 2 passes). This is the treatment of vanishing delays in
//! continuous-extension DDE solvers; it converges at the order of the interpolant and RK4 (the
//! same delay on its grid agrees to 6e-8, `tests/truth.rs`), and tends to the undelayed run as
//! d -> 0 (8e-10 relative at 1e-9 s).
//!
//! `tests/truth.rs` shows that halving the step (grid and sub-step cap) changes the paper runs'
//! metrics by < 1e-6 relative, and that halving the tolerance on tight envelopes moves max |e|/rho
//! by a measured, bounded amount.

use super::continuous::{simulate_continuous, Plan};
use super::envelope::rho;
use super::fem::FemModel;
use super::law::{Measured, TruthLaw};
use super::metrics::MetricGrid;
use super::noise;
use crate::metrics::{Metrics, DIVERGED_TIP_PER_L};
use crate::params::{Instance, Numerics, ParamError};
use nalgebra::DMatrix;
use std::collections::VecDeque;

/// Default `omega_max * h` cap of the truth sub-step, and `omega_max * dt` of the default grid step.
/// RK4's stability limit is 2.8; at 0.25 even the top FEM modes, which carry the tip-force peaks,
/// are resolved well enough that halving the step changes every metric by < 1e-6 relative (at 0.5,
/// `f_max_n` still moved by 5e-6).
pub const TRUTH_OMEGA_DT: f64 = 0.25;

/// Default number of Hermite elements of the truth tier (frequencies of the first five modes
/// converged to < 1e-7 relative; see `tests/frequencies.rs`).
pub const TRUTH_ELEMENTS: usize = 8;

/// Most sub-steps a run may take in all (accepted and rejected): 1e8, minutes of work (measured:
/// 7.4e5 sub-steps/s at 8 elements on one core; 1e9 was 20-90 minutes, issue 24 item 18). A
/// `numerics.dt` (or horizon, a delay, a stiff beam) that needs more is refused up front, naming
/// the field; a run that needs more as it goes stops with an error naming `numerics.truth_tol`.
pub const MAX_SUBSTEPS: f64 = 1e8;

/// A sub-step cap below this, s, comes from a beam far stiffer than an ordinary one (Table 1's
/// plant gives 3.3e-4 s at the default 8 elements; 1e-5 s is a beam ~1000x stiffer): a run refused
/// for its sub-step count then names `plant.ei`, otherwise `numerics.horizon_s` (or `numerics.dt`).
const STIFF_BEAM_CAP_S: f64 = 1e-5;

/// Most fixed-point passes of a sub-step longer than a vanishing delay (see `RecentHistory`): the
/// pass maps the provisional end state through the interpolant back to itself with a contraction
/// of about `h` times the loop's rates (1e-5 at the truth's sub-steps), so 2 passes settle it; one
/// that has not settled after this many is rejected and halved.
pub(super) const VANISHING_ITERATIONS: usize = 6;

/// A fixed-point pass has settled when the end state it reads moved by at most this fraction of
/// the local error tolerance (the error it leaves is far below the one the step accepts).
pub(super) const VANISHING_SETTLED: f64 = 1e-3;

/// The smallest sub-step, relative to the cap `h_max` (2^-24: ~4e-11 s at the default cap, far
/// below the ~1e-6 s the barrier needs at the clamp, |u| = 1 - 1e-6, with rho = 0.004).
pub const SUBSTEP_FLOOR_REL: f64 = 1.0 / 16_777_216.0;

/// One truth run.
#[derive(Debug, Clone)]
pub struct TruthRun {
    /// The run's metrics.
    pub metrics: Metrics,
    /// Decimated samples: [`crate::scheme::layout::TRAJ_COLUMNS`].
    pub trajectory: Vec<[f64; 8]>,
    /// Grid (sample) step, s, and number of grid steps.
    pub dt: f64,
    /// Number of grid steps (samples at n = 0..=steps).
    pub steps: u32,
    /// Hermite elements of the FEM model ([`TruthOptions::elements`]).
    pub elements: usize,
    /// Local error tolerance used (`numerics.truth_tol`).
    pub tol: f64,
    /// Sub-step cap `h_max = min(dt, omega_dt / omega_max)`, s.
    pub max_substep: f64,
    /// Accepted sub-steps in all (`>= steps`; `== steps` when no grid step was refined).
    pub substeps: u64,
    /// Rejected sub-step tries (error above tolerance, or the barrier rule).
    pub rejected: u64,
    /// Of the rejections, those by the barrier rule (the evaluations of a sub-step on both sides of
    /// the clamp).
    pub rejected_clamp: u64,
    /// Smallest accepted sub-step, s (the cut last sub-steps of grid steps included).
    pub min_substep: f64,
    /// Sub-steps accepted at the floor although the error or the barrier rule was not met.
    pub floor_accepts: u64,
}

/// Settings of the truth integrator.
#[derive(Debug, Clone, Copy)]
pub struct TruthOptions {
    /// Hermite elements.
    pub elements: usize,
    /// `omega_max h` cap of the sub-steps; the default grid step is `omega_dt / omega_max` unless
    /// `numerics.dt` is given.
    pub omega_dt: f64,
}

impl Default for TruthOptions {
    fn default() -> Self {
        Self {
            elements: TRUTH_ELEMENTS,
            omega_dt: TRUTH_OMEGA_DT,
        }
    }
}

/// The dense first-order system, precomputed.
pub(super) struct System {
    pub(super) n: usize,
    /// -M^-1 K, row-major n x n.
    neg_minv_k: Vec<f64>,
    /// -M^-1 C, row-major n x n: the modal damping of `plant.zeta` (empty when undamped).
    neg_minv_c: Vec<f64>,
    minv_btau: Vec<f64>,
    minv_bf: Vec<f64>,
    pub(super) tip: usize,
    l_plus_r: f64,
}

impl System {
    pub(super) fn new(fem: &FemModel) -> Self {
        let n = fem.dofs();
        let minv = fem
            .mass
            .clone()
            .cholesky()
            .expect("FEM mass matrix is SPD")
            .inverse();
        let row_major =
            |a: &DMatrix<f64>| -> Vec<f64> { (0..n * n).map(|ij| a[(ij / n, ij % n)]).collect() };
        let neg_minv_k = row_major(&-(&minv * &fem.stiffness));
        let neg_minv_c = fem
            .modal_damping(fem.plant.zeta)
            .map(|c| row_major(&-(&minv * c)))
            .unwrap_or_default();
        Self {
            n,
            neg_minv_k,
            neg_minv_c,
            minv_btau: (&minv * &fem.b_tau).iter().copied().collect(),
            minv_bf: (&minv * &fem.b_f).iter().copied().collect(),
            tip: fem.tip_w_index(),
            l_plus_r: fem.plant.l + fem.plant.r,
        }
    }
}

/// Controller-side quantities of one instance.
pub(super) struct Loop {
    pub(super) law: TruthLaw,
    pub(super) inst: Instance,
    delta: f64,
    key: u32,
    /// The slew-rate limiter's tracking gain, 1/s (see [`Loop::actuate`]); 0 without a rate limit.
    rate_gain: f64,
    /// The rate-sensor noise's key ([`noise::rate_key`] of `key`).
    rate_key: u32,
}

/// The truth's slew-rate limiter tracks its input at the gain `RATE_TRACKING / h_max`: 2 keeps
/// RK4 stable on the real axis (its limit is 2.78) and the tracking lag `h_max / 2` a small
/// fraction of a sub-step; the limiter tends to the ideal one as the step is refined.
const RATE_TRACKING: f64 = 2.0;

impl Loop {
    /// The actuator (`act.*`) on a command `cmd`, N m: the applied torque, whether a limit decided
    /// it, and the slew-rate limiter state's derivative. Saturation is `clamp(cmd, -T, T)`; a rate
    /// limit makes the applied torque a state `tau_a` (last entry of y) with
    /// `tau_a' = clamp(K (sat(cmd) - tau_a), -R, R)`, starting at rest, 0 N m. Written here apart
    /// from the kernel's `limit_torque` (which clamps the end-of-step torque of its implicit solve).
    pub(super) fn actuate(&self, cmd: f64, y: &[f64]) -> (f64, bool, f64) {
        let act = &self.inst.act;
        let t_max = act.tau_max_nm;
        let sat = cmd.clamp(-t_max, t_max);
        let saturated = cmd.abs() > t_max;
        if self.rate_gain == 0.0 {
            return (sat, saturated, 0.0);
        }
        let tau_a = y[y.len() - 1];
        let slew = self.rate_gain * (sat - tau_a);
        let r = act.tau_rate_max_nm_s;
        (tau_a, saturated || slew.abs() > r, slew.clamp(-r, r))
    }
    /// The thrusters (`act.f_max_n`) on a tip-force command, N: `clamp(f, -F, F)` and whether the
    /// limit decided it (written apart from the kernel's `limit_force`).
    pub(super) fn thrust(&self, f: f64) -> (f64, bool) {
        let f_max = self.inst.act.f_max_n;
        (f.clamp(-f_max, f_max), f.abs() > f_max)
    }
    pub(super) fn noise(&self, t: f64) -> f64 {
        let nz = &self.inst.und.noise;
        nz.sine_amp * (nz.sine_freq * t).sin()
            + noise::random(self.key, t, nz.random_interval_s, nz.random_std)
    }
    /// The rate the law reads at time t, rad/s: `theta_t + b + r(t)` with the rate sensor's bias
    /// and noise (the angle noise's model on its own key), `theta_t` itself without a rate sensor.
    fn measured_rate(&self, theta_t: f64, t: f64) -> f64 {
        let und = &self.inst.und;
        if !und.rate_sensing() {
            return theta_t;
        }
        let r = noise::random(
            self.rate_key,
            t,
            und.noise.random_interval_s,
            und.rate_noise_std,
        );
        theta_t + (und.rate_bias + r)
    }
    /// Commanded torque at time t from (theta, theta_t, I); and whether it was clamped.
    pub(super) fn command_of(
        &self,
        theta: f64,
        theta_t: f64,
        integral: f64,
        t: f64,
    ) -> (f64, bool) {
        let measured = Measured {
            error: theta - self.inst.envelope.theta_d + self.noise(t),
            rate: self.measured_rate(theta_t, t),
            integral,
            rho: rho(&self.inst.envelope, t),
        };
        self.law.torque(&measured, self.delta)
    }
    /// Commanded torque at time t from the state y = [q, qd, I]; and whether it was clamped.
    pub(super) fn command(&self, sys: &System, y: &[f64], t: f64) -> (f64, bool) {
        self.command_of(y[0], y[sys.n], y[2 * sys.n], t)
    }
    pub(super) fn tip_velocity(&self, sys: &System, y: &[f64]) -> f64 {
        sys.l_plus_r * y[sys.n] + y[sys.n + sys.tip]
    }
}

/// dy/dt for applied torque `tau` and tip force `f`; writes into `out`.
pub(super) fn rhs(sys: &System, lp: &Loop, y: &[f64], t: f64, tau: f64, f: f64, out: &mut [f64]) {
    let n = sys.n;
    out[..n].copy_from_slice(&y[n..2 * n]);
    for i in 0..n {
        let row = &sys.neg_minv_k[i * n..(i + 1) * n];
        let mut acc = sys.minv_btau[i] * tau + sys.minv_bf[i] * f;
        for j in 0..n {
            acc += row[j] * y[j];
        }
        if !sys.neg_minv_c.is_empty() {
            let damp = &sys.neg_minv_c[i * n..(i + 1) * n];
            for j in 0..n {
                acc += damp[j] * y[n + j];
            }
        }
        out[n + i] = acc;
    }
    out[2 * n] = y[0] - lp.inst.envelope.theta_d + lp.noise(t);
}

/// A node of the delay line: the end (or start) of an accepted sub-step at offset `off` inside grid
/// step `k`, with (theta, theta_t, I) and their time derivatives, left and right limits.
pub(super) struct Node {
    pub(super) k: i64,
    pub(super) off: f64,
    pub(super) v: [f64; 3],
    pub(super) d_left: [f64; 3],
    pub(super) d_right: [f64; 3],
}

/// The delay line: nodes of the last `m + 1` grid steps, in time order.
pub(super) struct History {
    pub(super) nodes: VecDeque<Node>,
}

impl History {
    pub(super) fn pick(sys: &System, y: &[f64]) -> [f64; 3] {
        [y[0], y[sys.n], y[2 * sys.n]]
    }
    pub(super) fn push(
        &mut self,
        sys: &System,
        k: i64,
        off: f64,
        y: &[f64],
        d_left: &[f64],
        d_right: &[f64],
    ) {
        self.nodes.push_back(Node {
            k,
            off,
            v: Self::pick(sys, y),
            d_left: Self::pick(sys, d_left),
            d_right: Self::pick(sys, d_right),
        });
    }
    /// Drops the nodes of grid steps before `k`.
    pub(super) fn prune(&mut self, k: i64) {
        while self.nodes.front().is_some_and(|nd| nd.k < k) {
            self.nodes.pop_front();
        }
    }
    /// The command at offset `off` in past grid step `k` (time `k dt + off`); 0 before t = 0. The
    /// offset `dt` of step `k` is the left limit at `t_{k+1}`, offset 0 of step `k + 1` the right
    /// limit.
    pub(super) fn command(&self, lp: &Loop, k: i64, off: f64, dt: f64) -> f64 {
        if k < 0 {
            return 0.0;
        }
        // The last node of step k at or before `off` (step k's first node has offset 0).
        let after = self
            .nodes
            .partition_point(|nd| nd.k < k || (nd.k == k && nd.off <= off));
        assert!(
            after > 0 && self.nodes[after - 1].k == k,
            "truth delay line: no history for grid step {k}"
        );
        let j = after - 1;
        let t = k as f64 * dt + off;
        let a = &self.nodes[j];
        if a.off == off || j + 1 >= self.nodes.len() || self.nodes[j + 1].k != k {
            return lp.command_of(a.v[0], a.v[1], a.v[2], t).0;
        }
        let b = &self.nodes[j + 1];
        let x = hermite(a, b, b.off - a.off, (off - a.off) / (b.off - a.off));
        lp.command_of(x[0], x[1], x[2], t).0
    }
}

/// The cubic Hermite interpolant of the law's state (theta, theta_t, I) between nodes `a` and `b`,
/// `h` apart, at the fraction `s` of the way (4th-order accurate, like RK4; `a`'s right and `b`'s
/// left derivatives).
fn hermite(a: &Node, b: &Node, h: f64, s: f64) -> [f64; 3] {
    let s2 = s * s;
    let s3 = s2 * s;
    let (h00, h10, h01, h11) = (
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        3.0 * s2 - 2.0 * s3,
        s3 - s2,
    );
    std::array::from_fn(|i| {
        h00 * a.v[i] + h10 * h * a.d_right[i] + h01 * b.v[i] + h11 * h * b.d_left[i]
    })
}

/// The delay line of a delay shorter than the grid step (a "vanishing" delay, `d` < the step the
/// run would take without it): nodes at absolute times (`Node::off` is the time, `k` unused), the
/// accepted sub-step ends back to `t - d`. The delayed torque at a stage time `t` is the law at the
/// interpolated state at `t - d`, which for a sub-step longer than `d` lies inside the sub-step
/// itself: there the interpolant runs from the sub-step's start to a provisional end, and the
/// sub-step is iterated to a fixed point (see [`VANISHING_ITERATIONS`]).
pub(super) struct RecentHistory {
    pub(super) nodes: VecDeque<Node>,
}

impl RecentHistory {
    pub(super) fn push(
        &mut self,
        sys: &System,
        t: f64,
        y: &[f64],
        d_left: &[f64],
        d_right: &[f64],
    ) {
        self.nodes.push_back(Node {
            k: 0,
            off: t,
            v: History::pick(sys, y),
            d_left: History::pick(sys, d_left),
            d_right: History::pick(sys, d_right),
        });
    }
    /// Drops the nodes before the last one at or before `t` (the queries go back to `t`).
    pub(super) fn prune(&mut self, t: f64) {
        while self.nodes.len() > 1 && self.nodes[1].off <= t {
            self.nodes.pop_front();
        }
    }
    /// The law's state at time `q` (>= 0): from the accepted nodes, or past the last of them from
    /// the interpolant to the current sub-step's provisional end `end`.
    pub(super) fn state_at(&self, q: f64, end: Option<&Node>) -> [f64; 3] {
        let last = self.nodes.back().expect("the delay line starts with t = 0");
        if q >= last.off {
            return match end {
                Some(b) if q > last.off => hermite(
                    last,
                    b,
                    b.off - last.off,
                    (q - last.off) / (b.off - last.off),
                ),
                _ => last.v,
            };
        }
        let after = self.nodes.partition_point(|nd| nd.off <= q);
        assert!(after > 0, "truth delay line: no history at t = {q}");
        let (a, b) = (&self.nodes[after - 1], &self.nodes[after]);
        if a.off == q {
            return a.v;
        }
        hermite(a, b, b.off - a.off, (q - a.off) / (b.off - a.off))
    }
}

/// One accepted sample of a truth run, for checks: time, the state `y = [q, q', I]`, the applied
/// torque and the tip force.
pub struct TruthSample<'a> {
    /// Time, s.
    pub t: f64,
    /// The state `[q, q', I]`: FEM coordinates, their rates, the PID integral.
    pub y: &'a [f64],
    /// Applied torque (its right limit at the delayed switch-on), N m.
    pub tau: f64,
    /// Tip force, N.
    pub f: f64,
}

/// Runs one instance on the truth tier. `instance_id` seeds the random noise as on every backend.
pub fn simulate_truth(
    inst: &Instance,
    numerics: &Numerics,
    opts: &TruthOptions,
    instance_id: u32,
) -> Result<TruthRun, ParamError> {
    simulate_truth_observed(
        inst,
        numerics,
        opts,
        instance_id,
        &mut |_: &FemModel, _: &TruthSample| {},
    )
}

/// The grid: (dt, steps, delay steps m), and the sub-step cap. A requested `numerics.dt` is the
/// grid step, rounded so that the horizon is a whole number of steps or, with a delay at least as
/// long as the step, down onto the delay grid (`dt = d / m`, the horizon then rounded to a whole
/// number of steps). A shorter delay has m = 0 and the undelayed grid (a vanishing delay).
pub(super) fn grid(
    inst: &Instance,
    numerics: &Numerics,
    h_cap: f64,
) -> Result<(f64, u32, usize, f64), ParamError> {
    let horizon = numerics.horizon_s;
    let delay = inst.und.torque_delay_s;
    let target = numerics.dt.unwrap_or(h_cap);
    let field = if numerics.dt.is_some() {
        "numerics.dt"
    } else {
        "numerics.horizon_s"
    };
    let blamed = if numerics.dt.is_some() {
        target
    } else {
        horizon
    };
    let refuse_as = |field: &str, value: f64, steps: f64| {
        ParamError {
        field: field.to_string(),
        value,
        why: format!(
            "the truth tier would need {steps:.3e} steps over {horizon} s (at most {MAX_SUBSTEPS:e} sub-steps in all)"
        ),
    }
    };
    // Without a given step the sub-step cap follows the beam's stiffest mode: the beam is to blame
    // where that cap is far below an ordinary beam's, the horizon otherwise.
    let refuse = |steps: f64| {
        if numerics.dt.is_none() && h_cap < STIFF_BEAM_CAP_S {
            stiff_beam(inst, horizon, steps, h_cap)
        } else {
            refuse_as(field, blamed, steps)
        }
    };
    // A delay shorter than the step the run would take without it does not set the step (it is
    // integrated inside it, see `RecentHistory`); a longer one is put on the grid.
    let (dt, steps, m) = if delay >= target {
        let m = (delay / target - 1e-9).ceil().max(1.0);
        let dt = delay / m;
        let steps = (horizon / dt).round().max(1.0);
        if steps > MAX_SUBSTEPS || m > MAX_SUBSTEPS {
            return Err(refuse(steps.max(m)));
        }
        (dt, steps, m as usize)
    } else {
        let steps = if numerics.dt.is_some() {
            (horizon / target).round()
        } else {
            (horizon / target - 1e-9).ceil()
        }
        .max(1.0);
        if steps > MAX_SUBSTEPS {
            return Err(refuse(steps));
        }
        (horizon / steps, steps, 0)
    };
    let h_max = h_cap.min(dt);
    let least = (steps * dt / h_max).max(steps);
    if least > MAX_SUBSTEPS {
        return Err(refuse(least));
    }
    Ok((dt, steps as u32, m, h_max))
}

/// The refusal of a truth run whose explicit sub-step cap `h_cap`, set by the stiffest FEM mode,
/// would need `steps` sub-steps over `horizon`: the beam's stiffness is to blame.
fn stiff_beam(inst: &Instance, horizon: f64, steps: f64, h_cap: f64) -> ParamError {
    ParamError {
        field: "plant.ei".to_string(),
        value: inst.plant.ei,
        why: format!(
            "the truth tier would need {steps:.3e} sub-steps over {horizon} s (at most {MAX_SUBSTEPS:e}): its RK4 sub-step, {h_cap:.3e} s, follows the beam's stiffest mode (plant.ei, plant.rho_m, plant.l and the element count)"
        ),
    }
}

/// The metric configuration of a run on the grid (`dt`, `steps`) and the trajectory's decimation
/// (every `sample_interval_s`).
pub(super) fn sample_grid(
    inst: &Instance,
    numerics: &Numerics,
    dt: f64,
    steps: u32,
) -> (MetricGrid, u32) {
    let cfg = MetricGrid {
        dt,
        last: steps,
        residual_start: (0.8 * steps as f64).ceil() as u32,
        settle_tol: numerics.settle_tol_rad,
        theta_d: inst.envelope.theta_d,
        tip_bound: DIVERGED_TIP_PER_L * inst.plant.l,
    };
    (
        cfg,
        ((numerics.sample_interval_s / dt).round() as u32).max(1),
    )
}

/// [`simulate_truth`] with an observer called at every sample (balance-law tests use it).
pub fn simulate_truth_observed(
    inst: &Instance,
    numerics: &Numerics,
    opts: &TruthOptions,
    instance_id: u32,
    observer: &mut dyn FnMut(&FemModel, &TruthSample),
) -> Result<TruthRun, ParamError> {
    inst.validate()?;
    numerics.validate()?;
    let fem = FemModel::assemble(&inst.plant, opts.elements);
    let sys = System::new(&fem);
    let key = noise::instance_key(inst.und.noise.seed, instance_id);
    let lp = Loop {
        law: TruthLaw::from(&inst.law),
        inst: *inst,
        delta: numerics.clamp_delta,
        key,
        rate_gain: 0.0,
        rate_key: noise::rate_key(key),
    };
    let h_cap = opts.omega_dt / fem.max_frequency();
    if inst.control.sampled() {
        return super::sampled::simulate_sampled(
            inst,
            numerics,
            &fem,
            &lp,
            h_cap,
            opts.elements,
            observer,
        );
    }
    let plan = Plan::new(inst, numerics, h_cap, &sys, &lp)?;
    let lp = Loop {
        rate_gain: if plan.rated {
            RATE_TRACKING / plan.h_max
        } else {
            0.0
        },
        ..lp
    };
    simulate_continuous(&fem, &sys, &lp, &plan, numerics, opts.elements, observer)
}
