//! The control laws as pure functions of a measurement (DESIGN.md §2); `torque_rest` is the CPU
//! mirror of `shaders/shared/control.wgsl`.
//!
//! Both laws are written in one affine form so that the kernels need a single code path:
//!
//! ```text
//! tau_cmd = tau_rest - k_rate * e_t,      tau_rest = -k_p e_m - k_b * barrier(e_m, rho) - k_i * I
//! f       = -k_tip * z_t(l)
//! ```
//!
//! with `e_m` the measured error (noise included), `I = int_0^t e_m dt`, and
//! `barrier = rho eps / (rho^2 - e_m^2)` (see [`crate::kernels::shared::envelope::transform`]).
//! The proposed law is `(k_p, k_b, k_rate, k_i, k_tip) = (k1, k2, k3, 0, k4)`, PID is
//! `(kp, 0, kd, ki, 0)`. Keeping the rate term apart lets the kernel scheme treat it implicitly.

use super::envelope::transform;
use crate::params::Law;
use crate::real::Real;

/// The law of one instance in affine form. Units as in [`crate::params::PpcGains`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineLaw {
    /// Proportional gain on the measured error, N m/rad.
    pub k_p: f64,
    /// Barrier gain (the proposed law's k2), N m rad; 0 for PID (no barrier, no clamping).
    pub k_b: f64,
    /// Rate gain on `e_t`, N m s/rad.
    pub k_rate: f64,
    /// Integral gain, N m/(rad s); 0 for the proposed law.
    pub k_i: f64,
    /// Tip velocity feedback, N s/m; 0 for PID (torque only).
    pub k_tip: f64,
}

impl From<&Law> for AffineLaw {
    fn from(law: &Law) -> Self {
        match *law {
            Law::Ppc(g) => Self {
                k_p: g.k1,
                k_b: g.k2,
                k_rate: g.k3,
                k_i: 0.0,
                k_tip: g.k4,
            },
            Law::Pid(g) => Self {
                k_p: g.kp,
                k_b: 0.0,
                k_rate: g.kd,
                k_i: g.ki,
                k_tip: 0.0,
            },
        }
    }
}

/// The rate-free part of the commanded torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueRest<R> {
    /// `-k_p e_m - k_b barrier - k_i I`, N m.
    pub tau_rest: R,
    /// Whether the barrier clamp was active (only when `k_b > 0`).
    pub clamped: bool,
}

/// `tau_rest` from the measured error `e_m` (rad), the envelope `rho` (rad), the integral
/// `integral_e` (rad s) and the barrier clamp `delta`. Gains are passed already in the kernel's
/// precision, in the order of the kernel's parameter table.
#[inline]
pub fn torque_rest<R: Real>(
    k_p: R,
    k_b: R,
    k_i: R,
    e_m: R,
    rho: R,
    integral_e: R,
    delta: R,
) -> TorqueRest<R> {
    let mut tau = -(k_p * e_m) - k_i * integral_e;
    let mut clamped = false;
    if k_b > R::zero() {
        let tr = transform(e_m, rho, delta);
        tau = tau - k_b * tr.barrier;
        clamped = tr.clamped;
    }
    TorqueRest {
        tau_rest: tau,
        clamped,
    }
}

/// Commanded torque, N m, in f64 (truth tier and checks).
pub fn torque_cmd(
    law: &AffineLaw,
    e_m: f64,
    e_t: f64,
    rho: f64,
    integral_e: f64,
    delta: f64,
) -> (f64, bool) {
    let r = torque_rest(law.k_p, law.k_b, law.k_i, e_m, rho, integral_e, delta);
    (r.tau_rest - law.k_rate * e_t, r.clamped)
}

/// Tip force, N, from the absolute tip velocity `z_t(l)` (m/s).
pub fn tip_force(law: &AffineLaw, tip_velocity: f64) -> f64 {
    -law.k_tip * tip_velocity
}

/// The closed form of the proposed law's initial torque (DESIGN.md §3 sanity value), at rest with
/// `e(0) = -theta_d` and no noise: `tau(0) = k1 theta_d + k2 rho_0 |eps_0| / (rho_0^2 - theta_d^2)`.
pub fn ppc_initial_torque_closed_form(k1: f64, k2: f64, rho_0: f64, theta_d: f64) -> f64 {
    let eps0 = (-theta_d / rho_0).atanh();
    k1 * theta_d + k2 * rho_0 * eps0.abs() / (rho_0 * rho_0 - theta_d * theta_d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_initial_torque() {
        // Case 1: k1 = 20, k2 = 0.1, rho_0 = 0.6, theta_d = 0.5.
        let law = AffineLaw::from(&Law::preset(1, "ppc").unwrap());
        let (tau, clamped) = torque_cmd(&law, -0.5, 0.0, 0.6, 0.0, 1e-6);
        let want = 0.5 * 20.0 + 0.1 * 0.6 * (0.5f64 / 0.6).atanh() / (0.36 - 0.25);
        assert!(!clamped);
        assert!((tau - want).abs() < 1e-12 * want, "{tau} vs {want}");
        assert!((ppc_initial_torque_closed_form(20.0, 0.1, 0.6, 0.5) - want).abs() < 1e-12 * want);
    }
}
