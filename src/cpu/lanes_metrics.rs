//! [`crate::kernels::shared::metrics::metrics_update`] across the lanes of a CPU lane group ([`super::lanes`]), for the
//! samples after the first: the same operations in the same order per lane, every per-lane branch a
//! select, so that it vectorises and stays bit for bit the scalar accumulator (`tests/lanes.rs`).
//! The sample index is the group's own (the lanes step in lockstep), so the branches on it stay
//! branches.

use crate::metrics::{
    peak, peak_prev, slot, DIVERGED_E_RAD, DIVERGED_INPUT, PEAKS, PEAK_IN_RESIDUAL,
};
use crate::real::Real;

/// A group's accumulators, slot-major: `m[slot][lane]`.
pub type MetricLanes<R, const W: usize> = [[R; W]; slot::COUNT];

/// Declares [`SampleLanes`] from the one list of a sample's fields,
/// [`crate::metrics::sample::with_sample_fields`]: every field but `n` (the group's), one value per lane.
macro_rules! sample_lanes_struct {
    ($(#[$n_doc:meta])* n: u32; $( $(#[$doc:meta])* $name:ident: $ty:ident; )*) => {
        /// One sample of every lane (the fields of
        /// [`crate::kernels::shared::metrics::Sample`] but `n`, lane-minor).
        pub struct SampleLanes<R, const W: usize> {
            $( $(#[$doc])* pub $name: [$ty; W], )*
        }
    };
}
crate::metrics::sample::with_sample_fields!(sample_lanes_struct);

/// The per-lane part of [`crate::kernels::shared::metrics::MetricConfig`] (the sample counts are the group's).
pub struct ConfigLanes<R, const W: usize> {
    /// Time step, s.
    pub dt: [R; W],
    /// Settling tolerance on |e|, rad.
    pub settle_tol: [R; W],
    /// theta_d, rad (theta = e + theta_d).
    pub theta_d: [R; W],
    /// Divergence bound on |w(l)|, m.
    pub tip_bound: [R; W],
    /// Index of the last sample (= number of steps), the group's.
    pub last_step: u32,
    /// First sample index of the residual window (last 20 % of the horizon).
    pub residual_start: u32,
}

/// `if c { a } else { b }`: WGSL's `select(b, a, c)` for one lane (also the modal solve's).
#[inline(always)]
pub(crate) fn sel<R: Copy>(c: bool, a: R, b: R) -> R {
    if c {
        a
    } else {
        b
    }
}

/// `out[l] = f(l)` for every lane: one short loop per quantity, which LLVM vectorises (one loop
/// over the lanes holding the whole update did not vectorise).
#[inline(always)]
fn lanes<T: Copy + Default, const W: usize>(f: impl Fn(usize) -> T) -> [T; W] {
    let mut out = [T::default(); W];
    for (l, o) in out.iter_mut().enumerate() {
        *o = f(l);
    }
    out
}

/// [`crate::kernels::shared::metrics::refine_peak`] across the lanes, written back where `upd`,
/// refined where `refine`.
#[inline(always)]
fn refine_peak_lanes<R: Real, const W: usize>(
    m: &mut MetricLanes<R, W>,
    max_slot: usize,
    prev: usize,
    x: &[R; W],
    n: u32,
    upd: &[bool; W],
    refine: &[bool; W],
) {
    let (p1, p2, mx) = (m[prev], m[prev + 1], m[max_slot]);
    let two = R::from_f64(2.0);
    let eight = R::from_f64(8.0);
    let uniform = n >= 2;
    let refined: [R; W] = lanes(|l| {
        let near = uniform & refine[l] & (p1[l] >= p2[l]) & (p1[l] >= x[l]);
        let curv = two * p1[l] - p2[l] - x[l];
        let d = p2[l] - x[l];
        let peak = p1[l] + d * d / (eight * curv);
        sel(near & (curv > R::zero()), mx[l].max(peak), mx[l])
    });
    m[max_slot] = lanes(|l| sel(upd[l], refined[l].max(x[l]), mx[l]));
    m[prev + 1] = lanes(|l| sel(upd[l], p1[l], p2[l]));
    m[prev] = lanes(|l| sel(upd[l], x[l], p1[l]));
}

/// [`crate::kernels::shared::metrics::sample_diverged`] per lane.
#[inline(always)]
fn sample_diverged_lanes<R: Real, const W: usize>(
    s: &SampleLanes<R, W>,
    c: &ConfigLanes<R, W>,
) -> [bool; W] {
    let bound = R::from_f64(DIVERGED_INPUT);
    let e_bound = R::from_f64(DIVERGED_E_RAD);
    let (e, w, tau, f) = (&s.e, &s.w_tip, &s.tau, &s.f);
    lanes(|l| {
        let e_ok = e[l].abs() < e_bound;
        let w_ok = w[l].abs() < c.tip_bound[l];
        let u_ok =
            tau[l].is_finite() & f[l].is_finite() & (tau[l].abs() < bound) & (f[l].abs() < bound);
        !(e_ok & w_ok & u_ok)
    })
}

/// [`crate::kernels::shared::metrics::peak_values`] per lane: one line per peak.
#[inline(always)]
fn peak_values_lanes<R: Real, const W: usize>(
    s: &SampleLanes<R, W>,
    c: &ConfigLanes<R, W>,
) -> [[R; W]; peak::COUNT] {
    let (e, w) = (&s.e, &s.w_tip);
    [
        lanes(|l| e[l].abs() / s.rho[l]), // MAX_E_OVER_RHO
        lanes(|l| e[l] + c.theta_d[l]),   // THETA_MAX
        lanes(|l| -w[l]),                 // TIP_MIN
        *w,                               // TIP_MAX
        lanes(|l| w[l].abs()),            // TIP_RESIDUAL
        lanes(|l| s.tau[l].abs()),        // TAU_MAX
        lanes(|l| s.f[l].abs()),          // F_MAX
    ]
}

/// [`crate::kernels::shared::metrics::fold_peaks`] across the lanes (sample `n >= 1`), written
/// back where `upd`.
#[inline(always)]
fn fold_peaks_lanes<R: Real, const W: usize>(
    m: &mut MetricLanes<R, W>,
    now: &[[R; W]; peak::COUNT],
    c: &ConfigLanes<R, W>,
    n: u32,
    upd: &[bool; W],
) {
    for (k, x) in now.iter().enumerate() {
        let start = if PEAK_IN_RESIDUAL[k] {
            c.residual_start
        } else {
            0
        };
        let (mx, p1, p2) = (m[PEAKS[k]], m[peak_prev(k)], m[peak_prev(k) + 1]);
        if n == start {
            m[PEAKS[k]] = lanes(|l| sel(upd[l], x[l], mx[l]));
            m[peak_prev(k)] = lanes(|l| sel(upd[l], x[l], p1[l]));
            m[peak_prev(k) + 1] = lanes(|l| sel(upd[l], x[l], p2[l]));
        } else if n > start {
            // The torque's parabola must not start before a delayed torque's switch-on (the mirror's rule).
            let inside = n >= start + 2;
            let refine = if k == peak::TAU_MAX {
                lanes(|l| inside & (p2[l] != R::zero()))
            } else {
                [inside; W]
            };
            refine_peak_lanes(m, PEAKS[k], peak_prev(k), x, n, upd, &refine);
        }
    }
}

/// [`crate::kernels::shared::metrics::metric_crossings`] across the lanes, where `upd`.
#[inline(always)]
fn metric_crossings_lanes<R: Real, const W: usize>(
    m: &mut MetricLanes<R, W>,
    s: &SampleLanes<R, W>,
    c: &ConfigLanes<R, W>,
    upd: &[bool; W],
    violation_gap: &[R; W],
    settle_gap: &[R; W],
) {
    use slot::*;
    let zero = R::zero();
    let (t, dt) = (&s.t, &c.dt);
    let (prev_v, first) = (m[PREV_VIOLATION_GAP], m[FIRST_VIOLATION]);
    m[FIRST_VIOLATION] = lanes(|l| {
        let crossing = t[l] - dt[l] + dt[l] * (-prev_v[l]) / (violation_gap[l] - prev_v[l]);
        sel(
            upd[l] & (first[l] < zero) & (violation_gap[l] >= zero),
            crossing,
            first[l],
        )
    });
    let (prev_s, settling) = (m[PREV_SETTLE_GAP], m[SETTLING_TIME]);
    m[SETTLING_TIME] = lanes(|l| {
        let down = t[l] - dt[l] + dt[l] * prev_s[l] / (prev_s[l] - settle_gap[l]);
        sel(
            upd[l],
            sel(
                settle_gap[l] > zero,
                t[l],
                sel(prev_s[l] > zero, down, settling[l]),
            ),
            settling[l],
        )
    });
}

/// [`crate::kernels::shared::metrics::metric_totals`] across the lanes (sample `n >= 1`), where
/// `upd`.
#[inline(always)]
fn metric_totals_lanes<R: Real, const W: usize>(
    m: &mut MetricLanes<R, W>,
    s: &SampleLanes<R, W>,
    c: &ConfigLanes<R, W>,
    n: u32,
    upd: &[bool; W],
    violation_gap: &[R; W],
) {
    use slot::*;
    let zero = R::zero();
    let one = R::one();
    let half_w = R::from_f64(0.5);
    let last = n == c.last_step;
    let (tau, f, dt) = (&s.tau, &s.f, &c.dt);
    let weight: [R; W] = lanes(|l| if last { dt[l] * half_w } else { dt[l] });
    m[VIOLATION_TIME] = lanes(|l| {
        sel(
            upd[l] & (violation_gap[l] >= zero),
            m[VIOLATION_TIME][l] + weight[l],
            m[VIOLATION_TIME][l],
        )
    });
    m[TAU_SATURATED] = lanes(|l| {
        sel(
            upd[l] & s.limited[l],
            m[TAU_SATURATED][l] + weight[l],
            m[TAU_SATURATED][l],
        )
    });
    m[F_SATURATED] = lanes(|l| {
        sel(
            upd[l] & s.f_limited[l],
            m[F_SATURATED][l] + weight[l],
            m[F_SATURATED][l],
        )
    });
    m[E_FINAL] = lanes(|l| sel(upd[l], s.e[l], m[E_FINAL][l]));
    m[CLAMPED] = lanes(|l| sel(upd[l] & s.clamped[l], m[CLAMPED][l] + one, m[CLAMPED][l]));
    let w_after = if last { zero } else { half_w };
    m[EFFORT_TAU] = lanes(|l| {
        let half = dt[l] * half_w;
        let wa = dt[l] * w_after;
        let tl = s.tau_left[l];
        sel(
            upd[l],
            m[EFFORT_TAU][l] + (half * tl * tl + wa * tau[l] * tau[l]),
            m[EFFORT_TAU][l],
        )
    });
    m[EFFORT_F] = lanes(|l| {
        sel(
            upd[l],
            m[EFFORT_F][l] + weight[l] * f[l] * f[l],
            m[EFFORT_F][l],
        )
    });
}

/// [`crate::kernels::shared::metrics::envelope_verdict`] across the lanes, where `upd`.
#[inline(always)]
fn envelope_verdict_lanes<R: Real, const W: usize>(m: &mut MetricLanes<R, W>, upd: &[bool; W]) {
    use slot::*;
    let zero = R::zero();
    let one = R::one();
    let one_below = R::one() - R::from_f64(0.5 * R::EPSILON);
    m[MAX_E_OVER_RHO] = lanes(|l| {
        let mx = m[MAX_E_OVER_RHO][l];
        sel(
            upd[l],
            sel(
                m[FIRST_VIOLATION][l] >= zero,
                mx.max(one),
                mx.min(one_below),
            ),
            mx,
        )
    });
}

/// Folds sample `n >= 1` into the lanes where `live`; returns, per lane, whether it is still live
/// (false where it was not, or where this sample diverged: that lane's accumulator then holds the
/// divergence flag and time, as [`crate::kernels::shared::metrics::metrics_update`] leaves it).
/// The steps are the mirror's, in its order.
#[inline(always)]
pub fn metrics_update_lanes<R: Real, const W: usize>(
    m: &mut MetricLanes<R, W>,
    s: &SampleLanes<R, W>,
    c: &ConfigLanes<R, W>,
    n: u32,
    live: [bool; W],
) -> [bool; W] {
    use slot::*;
    debug_assert!(n >= 1, "the first sample goes through metrics_update");
    let one = R::one();
    let diverged = sample_diverged_lanes(s, c);
    let upd: [bool; W] = lanes(|l| live[l] & !diverged[l]);
    let newly: [bool; W] = lanes(|l| live[l] & diverged[l]);
    m[DIVERGED] = lanes(|l| sel(newly[l], one, m[DIVERGED][l]));
    m[DIVERGED_AT] = lanes(|l| sel(newly[l], s.t[l], m[DIVERGED_AT][l]));

    let abs_e: [R; W] = lanes(|l| s.e[l].abs());
    let violation_gap: [R; W] = lanes(|l| abs_e[l] - s.rho[l]);
    let settle_gap: [R; W] = lanes(|l| abs_e[l] - c.settle_tol[l]);
    fold_peaks_lanes(m, &peak_values_lanes(s, c), c, n, &upd);
    let (prev_v, prev_s) = (m[PREV_VIOLATION_GAP], m[PREV_SETTLE_GAP]);
    metric_crossings_lanes(m, s, c, &upd, &violation_gap, &settle_gap);
    metric_totals_lanes(m, s, c, n, &upd, &violation_gap);
    envelope_verdict_lanes(m, &upd);
    m[PREV_VIOLATION_GAP] = lanes(|l| sel(upd[l], violation_gap[l], prev_v[l]));
    m[PREV_SETTLE_GAP] = lanes(|l| sel(upd[l], settle_gap[l], prev_s[l]));
    m[SAMPLES] = lanes(|l| sel(upd[l], m[SAMPLES][l] + one, m[SAMPLES][l]));
    upd
}

/// [`metrics_update_lanes`] compiled for one instruction set, out of line: inlined into the lane
/// engine's one big step function it did not vectorise (LLVM built each lane's vector element by
/// element), compiled on its own it does. The lane engine picks the copy of its own instruction set.
pub trait MetricsIsa {
    /// [`metrics_update_lanes`], compiled for this instruction set.
    fn update<R: Real, const W: usize>(
        m: &mut MetricLanes<R, W>,
        s: &SampleLanes<R, W>,
        c: &ConfigLanes<R, W>,
        n: u32,
        live: [bool; W],
    ) -> [bool; W];
}

/// The copy for any x86-64 or other CPU.
pub struct Baseline;

impl MetricsIsa for Baseline {
    #[inline(never)]
    fn update<R: Real, const W: usize>(
        m: &mut MetricLanes<R, W>,
        s: &SampleLanes<R, W>,
        c: &ConfigLanes<R, W>,
        n: u32,
        live: [bool; W],
    ) -> [bool; W] {
        metrics_update_lanes(m, s, c, n, live)
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;

    /// The AVX-512 copy; only called where the CPU has AVX-512F (the lane engine checks).
    pub struct Avx512;
    /// The AVX2 + FMA copy; only called where the CPU has both.
    pub struct Avx2;

    #[target_feature(enable = "avx512f")]
    #[inline(never)]
    fn update_avx512<R: Real, const W: usize>(
        m: &mut MetricLanes<R, W>,
        s: &SampleLanes<R, W>,
        c: &ConfigLanes<R, W>,
        n: u32,
        live: [bool; W],
    ) -> [bool; W] {
        metrics_update_lanes(m, s, c, n, live)
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline(never)]
    fn update_avx2<R: Real, const W: usize>(
        m: &mut MetricLanes<R, W>,
        s: &SampleLanes<R, W>,
        c: &ConfigLanes<R, W>,
        n: u32,
        live: [bool; W],
    ) -> [bool; W] {
        metrics_update_lanes(m, s, c, n, live)
    }

    impl MetricsIsa for Avx512 {
        #[inline(always)]
        fn update<R: Real, const W: usize>(
            m: &mut MetricLanes<R, W>,
            s: &SampleLanes<R, W>,
            c: &ConfigLanes<R, W>,
            n: u32,
            live: [bool; W],
        ) -> [bool; W] {
            // SAFETY: the lane engine uses `Avx512` only after detecting AVX-512F.
            unsafe { update_avx512(m, s, c, n, live) }
        }
    }

    impl MetricsIsa for Avx2 {
        #[inline(always)]
        fn update<R: Real, const W: usize>(
            m: &mut MetricLanes<R, W>,
            s: &SampleLanes<R, W>,
            c: &ConfigLanes<R, W>,
            n: u32,
            live: [bool; W],
        ) -> [bool; W] {
            // SAFETY: the lane engine uses `Avx2` only after detecting AVX2 and FMA.
            unsafe { update_avx2(m, s, c, n, live) }
        }
    }
}
