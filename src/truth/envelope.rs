//! The truth tier's own prescribed-performance envelope and barrier transformation (DESIGN.md §2),
//! in plain f64, written apart from the kernels' (`tests/truth_independent.rs` checks that the two
//! agree).
//!
//! `rho(t) = (rho_0 - rho_inf) exp(-beta t) + rho_inf` and `eps = atanh(e / rho)`, defined only for
//! `|e| < rho`. The project's rule at and outside the envelope (DESIGN.md §2, defined in the
//! kernels' envelope module): the ratio `u = e / rho` is clamped to `+-(1 - delta)` before the
//! transformation and the evaluation counts as clamped; a ratio that is not a number clamps to
//! `+(1 - delta)`, so no NaN ever reaches the law.

use crate::params::Envelope;

/// The envelope half-width `rho(t)`, rad, at time `t`, s.
pub fn rho(env: &Envelope, t: f64) -> f64 {
    let decaying = env.rho_0 - env.rho_inf;
    env.rho_inf + decaying * (-env.beta * t).exp()
}

/// The barrier of the proposed law at one measured error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    /// The transformed error `eps = atanh(u)`, with `u = e / rho` clamped to `+-(1 - delta)`.
    pub eps: f64,
    /// `rho eps / (rho^2 - e^2)`, 1/rad, written with the clamped ratio: `eps / (rho (1 - u^2))`.
    pub factor: f64,
    /// Whether the clamp decided `u` (the error was on or outside the envelope, or not a number).
    pub clamped: bool,
}

/// The barrier at measured error `e`, rad, envelope `rho` (> 0), rad, and clamp margin `delta`.
pub fn barrier(e: f64, rho: f64, delta: f64) -> Barrier {
    let bound = 1.0 - delta;
    let ratio = e / rho;
    let inside = ratio.abs() < bound;
    let u = if inside {
        ratio
    } else if ratio < 0.0 {
        -bound
    } else {
        // Also a NaN ratio: the clamp's positive side.
        bound
    };
    let eps = u.atanh();
    // (1 - u)(1 + u) rather than 1 - u^2: both factors are exact near |u| = 1.
    let factor = eps / (rho * ((1.0 - u) * (1.0 + u)));
    Barrier {
        eps,
        factor,
        clamped: !inside,
    }
}
