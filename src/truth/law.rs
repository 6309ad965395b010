//! The truth tier's own control laws (DESIGN.md §2), in plain f64, written apart from the kernels'
//! affine form (`tests/truth_independent.rs` checks that the two agree).
//!
//! Proposed law (paper eqs. 41-42): `tau = -k1 e_m - k2 rho eps / (rho^2 - e_m^2) - k3 e_t`,
//! `f = -k4 z_t(l)`. PID baseline: `tau = -kp e_m - kd e_t - ki I`, `f = 0`. `e_m` is the measured
//! error (noise included), `e_t` the measured rate, `I` the integral of `e_m`. The barrier term
//! follows the clamp rule of [`super::envelope::barrier`], and only a positive `k2` has one (a
//! zero barrier gain neither clamps nor counts clamps, as in the kernels).

use super::envelope::barrier;
use crate::params::{Law, PidGains, PpcGains};

/// The law of one instance, with the gains of [`crate::params::Law`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TruthLaw {
    /// The proposed prescribed-performance boundary controller.
    Ppc(PpcGains),
    /// The PID baseline (torque only).
    Pid(PidGains),
}

impl From<&Law> for TruthLaw {
    fn from(law: &Law) -> Self {
        match *law {
            Law::Ppc(g) => TruthLaw::Ppc(g),
            Law::Pid(g) => TruthLaw::Pid(g),
        }
    }
}

/// What the law reads at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Measured attitude error `e_m = theta + noise - theta_d`, rad.
    pub error: f64,
    /// Measured rate `e_t`, rad/s.
    pub rate: f64,
    /// Integral of the measured error, rad s (read by PID only).
    pub integral: f64,
    /// Envelope half-width `rho(t)`, rad (read by the proposed law only).
    pub rho: f64,
}

impl TruthLaw {
    /// Whether the law has a barrier term (the proposed law with `k2 > 0`).
    pub fn has_barrier(&self) -> bool {
        matches!(self, TruthLaw::Ppc(g) if g.k2 > 0.0)
    }

    /// Commanded hub torque, N m, and whether the barrier's clamp decided it; `delta` is the clamp
    /// margin (`numerics.clamp_delta`).
    pub fn torque(&self, m: &Measured, delta: f64) -> (f64, bool) {
        match *self {
            TruthLaw::Ppc(g) => {
                let proportional = g.k1 * m.error;
                let rate = g.k3 * m.rate;
                if g.k2 > 0.0 {
                    let b = barrier(m.error, m.rho, delta);
                    (-proportional - g.k2 * b.factor - rate, b.clamped)
                } else {
                    (-proportional - rate, false)
                }
            }
            TruthLaw::Pid(g) => (-g.kp * m.error - g.ki * m.integral - g.kd * m.rate, false),
        }
    }

    /// Commanded tip force, N, from the absolute tip velocity `z_t(l) = (l + r) theta_t + w_t(l)`,
    /// m/s: `-k4 z_t(l)` for the proposed law, 0 for PID.
    pub fn tip_force(&self, tip_velocity: f64) -> f64 {
        match *self {
            TruthLaw::Ppc(g) => -(g.k4 * tip_velocity),
            TruthLaw::Pid(_) => 0.0,
        }
    }
}
