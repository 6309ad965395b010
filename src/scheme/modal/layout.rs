//! The binding layout of `shaders/modal.wgsl` and its CPU mirror (`step.rs`): indices into the
//! per-instance parameter table, the u32 table and the state. The WGSL constants are generated from
//! these ([`wgsl_constants`]). Names shared with the FD kernel's layout (`P_DT`, `P_RHO_INF`,
//! `S_RHO_P`, ...) mean the same quantity, so the shared WGSL parts (precision preludes, metrics)
//! serve both kernels.
//!
//! Buffers are struct-of-arrays: entry `k` of instance `i` lives at `k * n_instances + i`.

/// Scalars (kernel precision), host-computed in f64.
pub mod p {
    /// Grid step h, s; h / 2.
    pub const DT: usize = 0;
    /// h / 2, s.
    pub const HALF_DT: usize = 1;
    /// Stiff-zone sub-step h_s = h / substeps, s; h_s / 2.
    pub const H_SUB: usize = 2;
    /// h_s / 2, s.
    pub const HALF_H_SUB: usize = 3;
    /// theta_d, rad.
    pub const THETA_D: usize = 4;
    /// rho_inf, rad; rho_0 - rho_inf, rad; exp(-beta h) (f64 recurrence); -beta h (f32).
    pub const RHO_INF: usize = 5;
    /// rho_0 - rho_inf, rad.
    pub const RHO_SPAN: usize = 6;
    /// exp(-beta h), the factor of the grid recurrence.
    pub const RHO_Q: usize = 7;
    /// -beta h (rho afresh, f32).
    pub const NEG_BETA_DT: usize = 8;
    /// exp(-beta h_s); -beta h_s.
    pub const RHO_Q_SUB: usize = 9;
    /// -beta h_s (rho afresh at sub-steps, f32).
    pub const NEG_BETA_H_SUB: usize = 10;
    /// Affine law gains (see `control.rs`).
    pub const K_P: usize = 11;
    /// Barrier gain k_b, N m rad (0 for PID).
    pub const K_B: usize = 12;
    /// Rate gain on e_t, N m s/rad.
    pub const K_RATE: usize = 13;
    /// Integral gain, N m/(rad s) (0 for the proposed law).
    pub const K_I: usize = 14;
    /// Tip velocity feedback gain, N s/m (0 for PID).
    pub const K_TIP: usize = 15;
    /// Barrier clamp delta, 1 - delta, and atanh(1 - delta) / (1 - (1 - delta)^2).
    pub const CLAMP_DELTA: usize = 16;
    /// 1 - delta, the clamp bound on |e| / rho.
    pub const U_CLAMP: usize = 17;
    /// atanh(1 - delta) / (1 - (1 - delta)^2): the barrier function at the clamp.
    pub const BARRIER_AT_CLAMP: usize = 18;
    /// Noise sine: amplitude, rad; cos, sin of omega_n h (f64 rotation); omega_n h (f32); the same for h_s.
    pub const SINE_AMP: usize = 19;
    /// cos(omega_n h), the grid rotation.
    pub const SINE_CD: usize = 20;
    /// sin(omega_n h), the grid rotation.
    pub const SINE_SD: usize = 21;
    /// omega_n h, rad (the sine afresh, f32).
    pub const SINE_W_DT: usize = 22;
    /// cos(omega_n h_s), the sub-step rotation (f64).
    pub const SINE_CD_SUB: usize = 23;
    /// sin(omega_n h_s), the sub-step rotation (f64).
    pub const SINE_SD_SUB: usize = 24;
    /// omega_n h_s, rad (the sine afresh at sub-steps, f32).
    pub const SINE_W_H_SUB: usize = 25;
    /// random_std * sqrt(3), rad; h / knot interval (the random noise is a function of time, as on
    /// the truth tier: knot k at t = k interval); 1 / substeps.
    pub const RANDOM_SCALE: usize = 26;
    /// Grid step in random-noise knot intervals, h / interval.
    pub const STEP_IN_KNOTS: usize = 27;
    /// 1 / substeps.
    pub const INV_SUBSTEPS: usize = 28;
    /// Settling tolerance, rad; divergence bound on |w(l)|, m.
    pub const SETTLE_TOL: usize = 29;
    /// Divergence bound on |w(l)|, m.
    pub const TIP_BOUND: usize = 30;
    /// Law stiffness (N m/rad) above which a grid step (resp. a sub-step) is stiff:
    /// `Z_STIFF J / h^2` (resp. `/ h_s^2`).
    pub const K_STIFF: usize = 31;
    /// Stiffness threshold of a sub-step, `Z_STIFF J / h_s^2`, N m/rad.
    pub const K_STIFF_SUB: usize = 32;
    /// Delay: fractional part phi of delay / h (0 when the delay lies on the grid). A delay shorter
    /// than the step (`u::DELAY_M` = 0) is `phi h`: the applied end torque is then the blend
    /// `phi c_n + (1 - phi) c_{n+1}` of the commands, solved for implicitly.
    pub const DELAY_PHI: usize = 33;
    /// d/du of the barrier function at the clamp, `(1 + 2 u atanh u) / (1 - u^2)^2` at u = 1 - delta.
    pub const DBARRIER_AT_CLAMP: usize = 34;
    /// A delay shorter than a stiff sub-step, d / h_s (the sub-steps' blend, as [`DELAY_PHI`] is the
    /// grid step's); 0 where sub-steps do not blend: undelayed, or a delay of at least h_s, whose
    /// steps are never sub-divided (as every delayed step).
    pub const BLEND_SUB: usize = 35;
    /// Rate-sensor bias, rad/s: the law's rate term reads `e_t + RATE_BIAS + r(t)` where
    /// `u::RATE_ON`.
    pub const RATE_BIAS: usize = 36;
    /// Rate-sensor noise: rate_noise_std * sqrt(3), rad/s (knots as the angle's random noise,
    /// [`STEP_IN_KNOTS`]).
    pub const RATE_SCALE: usize = 37;
    /// 1 when the actuator limits the torque (`act.*` finite), else 0: the solve and the delayed
    /// command then clamp the torque to [`TAU_MAX`] and the slew rate [`TAU_RATE_MAX`].
    pub const TAU_LIMITED: usize = 38;
    /// Actuator torque limit, N m (a large finite stand-in, 1e30, when only the rate is limited).
    pub const TAU_MAX: usize = 39;
    /// Actuator slew-rate limit, N m/s (0 when only the magnitude is limited).
    pub const TAU_RATE_MAX: usize = 40;
    /// A digital controller's sample period in grid steps, `T / h` (0: continuous; `u::SAMPLED`).
    pub const SAMPLE_STEPS: usize = 41;
    /// A digital controller's torque delay in grid steps, `d / h` (0: undelayed).
    pub const SAMPLE_DELAY_STEPS: usize = 42;
    /// Tip-force limit, N (`act.f_max_n`; the finite stand-in [`crate::scheme::modal::prepare::NO_LIMIT`]
    /// (`prepare::NO_LIMIT`), 1e30, when none). Where it is finite [`TAU_LIMITED`] is 1 too: the
    /// limited instances take the limits' path.
    pub const F_MAX: usize = 43;
    /// First of the five affine sets (FOH at h, FOH at h_s, ZOH-torque at h_s, the switch-on tail of
    /// a delay shorter than the step, the blended step of such a delay), [`AFFINE_WIDTH`] each.
    pub const AFFINE0: usize = 44;
    /// First per-mode coefficient: mode k's coefficient c lives at `MODE0 + k * MC + c`.
    pub const MODE0: usize = AFFINE0 + 5 * AFFINE_WIDTH;
    /// Parameter count for `slots` modes (rigid + elastic).
    pub const fn count(slots: usize) -> usize {
        MODE0 + slots * MC
    }

    /// Entries of one affine set: `e = E0 + E1 tau`, `e_t = D0 + D1 tau` after the tip force
    /// `f = -KAPPA z* - KAPPA_AZT tau` is eliminated, with `E0 = e* - KAPPA_AEF z*`,
    /// `D0 = e_t* - KAPPA_ADF z*` (see `step.rs`); then the raw responses to the end torque and
    /// tip force (`e = e* + ET tau + EF f`, ...), which a saturated tip force needs (`A_ET` on).
    pub const AFFINE_WIDTH: usize = 11;
    /// `E1`: e at the end per unit tau, f eliminated, rad/(N m).
    pub const A_E1: usize = 0;
    /// `D1`: e_t at the end per unit tau, f eliminated, rad/(s N m).
    pub const A_D1: usize = 1;
    /// `KAPPA = k_tip / (1 + k_tip A_zf)` (A_zf: end z_t(l) per unit f), N s/m.
    pub const A_KAPPA: usize = 2;
    /// `KAPPA_AEF`: KAPPA times e's response per unit tip force, rad s/m.
    pub const A_KAPPA_AEF: usize = 3;
    /// `KAPPA_ADF`: KAPPA times e_t's response per unit tip force, rad/m.
    pub const A_KAPPA_ADF: usize = 4;
    /// `KAPPA_AZT`: KAPPA times z_t(l)'s response per unit tau, 1/m.
    pub const A_KAPPA_AZT: usize = 5;
    /// `ET`: e at the end per unit end torque, the tip force held fixed, rad/(N m).
    pub const A_ET: usize = 6;
    /// `EF`: e at the end per unit end tip force, rad/N.
    pub const A_EF: usize = 7;
    /// `DT`: e_t at the end per unit end torque, the tip force held fixed, rad/(s N m).
    pub const A_DT: usize = 8;
    /// `DF`: e_t at the end per unit end tip force, rad/(s N).
    pub const A_DF: usize = 9;
    /// `ZT`: z_t(l) at the end per unit end torque, the tip force held fixed, m/(s N m).
    pub const A_ZT: usize = 10;
    /// Affine set of a grid step h: torque and tip force both first-order hold.
    pub const SET_FOH: usize = AFFINE0;
    /// Affine set of a sub-step h_s: torque and tip force both first-order hold.
    pub const SET_FOH_SUB: usize = AFFINE0 + AFFINE_WIDTH;
    /// Affine set of a sub-step h_s: torque held (zero-order hold), tip force first-order hold.
    pub const SET_ZOH_SUB: usize = AFFINE0 + 2 * AFFINE_WIDTH;
    /// Affine set of the switch-on step of a delay shorter than the step: the end torque acts
    /// through the tail (PT1, VT1: linear over the step's last `(1 - phi) h`), the tip force FOH.
    pub const SET_TAIL: usize = AFFINE0 + 3 * AFFINE_WIDTH;
    /// Affine set of a step of a delay shorter than the step, after the switch-on: the applied
    /// torque is linear from its start value to the command `c_n` at the fraction phi of the step
    /// (the kink), then to the end value T; as an FOH plus the hat at the kink ([`PH`], [`VH`]),
    /// T acts through `P1 - phi PH`, `V1 - phi VH`, the tip force FOH.
    pub const SET_BLEND: usize = AFFINE0 + 4 * AFFINE_WIDTH;

    /// Per-mode coefficients.
    pub const MC: usize = 27;
    /// Input gains: torque, tip force (modal force per N m, per N).
    pub const GT: usize = 0;
    /// Tip force input gain (modal force per N).
    pub const GF: usize = 1;
    /// Output gains: e (and e_t) per coordinate, z_t(l) per velocity, w(l) per coordinate.
    pub const OE: usize = 2;
    /// Output gain of the tip velocity z_t(l) per modal velocity.
    pub const OZ: usize = 3;
    /// Output gain of the tip deflection w(l) per modal coordinate.
    pub const OW: usize = 4;
    /// Free propagation over h, `x1 = C x0 + SW v0`, `v1 = CV v0 - WS x0`: undamped
    /// cos(omega h), sin(omega h) / omega, omega sin(omega h) (and `CV` = `C`); with the modal
    /// damping ratio zeta, `exp(-zeta omega h)` times the damped oscillator's factors (see
    /// `prepare::damped_oscillator_coefficients`).
    pub const C: usize = 5;
    /// sin(omega h) / omega, s (damped: `exp(-zeta omega h) sin(omega_d h) / omega_d`).
    pub const SW: usize = 6;
    /// omega sin(omega h), 1/s (damped: `omega^2 SW`).
    pub const WS: usize = 7;
    /// Input response over h for a first-order hold: position from the start and end values, velocity likewise.
    pub const P0: usize = 8;
    /// Position response to the input's end value over h, s^2.
    pub const P1: usize = 9;
    /// Velocity response to the input's start value over h, s.
    pub const V0: usize = 10;
    /// Velocity response to the input's end value over h, s.
    pub const V1: usize = 11;
    /// The same seven over h_s.
    pub const CS: usize = 12;
    /// [`SW`] over h_s.
    pub const SWS: usize = 13;
    /// [`WS`] over h_s.
    pub const WSS: usize = 14;
    /// [`P0`] over h_s.
    pub const P0S: usize = 15;
    /// [`P1`] over h_s.
    pub const P1S: usize = 16;
    /// [`V0`] over h_s.
    pub const V0S: usize = 17;
    /// [`V1`] over h_s.
    pub const V1S: usize = 18;
    /// Response at the step's end to an input linear over its tail after the delayed torque's
    /// switch-on (from its value at the switch-on to its value at the end): position from the
    /// start and end values, velocity likewise.
    pub const PT0: usize = 19;
    /// Tail response: position from the end value, s^2.
    pub const PT1: usize = 20;
    /// Tail response: velocity from the switch-on value, s.
    pub const VT0: usize = 21;
    /// Tail response: velocity from the end value, s.
    pub const VT1: usize = 22;
    /// Response at the step's end to a unit hat over the step, 0 at both ends and 1 at the fraction
    /// [`DELAY_PHI`] of it: where the delayed torque, linear between command samples, has its kink
    /// (a delay of at least one step, off the grid): position, s^2.
    pub const PH: usize = 23;
    /// Hat response: velocity, s.
    pub const VH: usize = 24;
    /// The velocity's own factor over h, `v1 = CV v0 - WS x0`: cos(omega h) undamped (equal to
    /// [`C`]), `exp(-zeta omega h) (cos(omega_d h) - zeta omega sin(omega_d h) / omega_d)` damped.
    pub const CV: usize = 25;
    /// [`CV`] over h_s.
    pub const CVS: usize = 26;
    /// A digital controller's instance (`u::SAMPLED`) propagates over sub-intervals of any
    /// length, with coefficients computed as it goes, and has no switch-on tail: it keeps the
    /// mode's natural frequency (rad/s) in the tail's first column ...
    pub const OMEGA: usize = PT0;
    /// ... and its damping ratio (0 for the rigid mode) in the second.
    pub const ZETA: usize = PT1;
}

/// u32 table.
pub mod u {
    /// Noise hash key; 1 when random noise is on.
    pub const NOISE_KEY: usize = 0;
    /// 1 when random noise is on, else 0.
    pub const RANDOM_ON: usize = 1;
    /// Integer part m of delay / h: 0 for a delay shorter than the step (the implicit blend, see
    /// `p::DELAY_PHI`), m >= 1 otherwise (the applied torque is known history).
    pub const DELAY_M: usize = 2;
    /// 1 when the torque is delayed, else 0.
    pub const DELAY_ON: usize = 3;
    /// Trajectory slot, or [`crate::scheme::layout::NO_TRAJECTORY`].
    pub const TRAJ_SLOT: usize = 4;
    /// Sub-steps of a stiff grid step.
    pub const SUBSTEPS: usize = 5;
    /// The step n whose interval (t_n, t_{n+1}) holds the delayed torque's switch-on (delay not on the
    /// grid), else u32::MAX.
    pub const SWITCH_STEP: usize = 6;
    /// Rate-sensor noise hash key (`noise::rate_noise_key` of [`NOISE_KEY`]).
    pub const RATE_KEY: usize = 7;
    /// 1 when the law's rate is measured with a bias or noise (`und.rate_bias`,
    /// `und.rate_noise_std`), else 0: the rate is the true e_t, bit for bit.
    pub const RATE_ON: usize = 8;
    /// 1 for a digital controller (`control.sample_period_s`), else 0: the step is the sampled
    /// one (`kernels::sampled`), and [`DELAY_ON`] is 0 (its delay is `p::SAMPLE_DELAY_STEPS`).
    pub const SAMPLED: usize = 9;
    /// Entries of the u32 table.
    pub const COUNT: usize = 10;
}

/// State (kernel precision), at sample n.
pub mod s {
    /// int e_m dt, rad s (PID).
    pub const INTEGRAL: usize = 0;
    /// Measured error at t_n, rad.
    pub const EM_PREV: usize = 1;
    /// Applied torque at t_n (right limit), N m; tip force at t_n, N.
    pub const TAU: usize = 2;
    /// Tip force at t_n, N.
    pub const F: usize = 3;
    /// Law stiffness d tau / d e at t_n, N m/rad (selects the stiff treatment of the next step).
    pub const K_LAW: usize = 4;
    /// exp(-beta t) by recurrence; cos, sin of omega_n t by rotation (f64 kernel).
    pub const RHO_P: usize = 5;
    /// cos(omega_n t), by rotation.
    pub const SINE_C: usize = 6;
    /// sin(omega_n t), by rotation.
    pub const SINE_S: usize = 7;
    /// The anchor of the torque solve's warm-started atanh (`envelope::atanh_anchored`): a ratio
    /// e/rho and its atanh, both 0 at the start.
    pub const ATANH_U: usize = 8;
    /// atanh of the anchor ratio [`ATANH_U`].
    pub const ATANH_AT: usize = 9;
    /// First modal coordinate; `slots` coordinates follow, then `slots` velocities. Mode 0 is the
    /// rigid mode, in the units of e (rad): its coordinate is the rigid part of e.
    pub const X0: usize = 10;
    /// State entries for `slots` modes (rigid + elastic).
    pub const fn count(slots: usize) -> usize {
        X0 + 2 * slots
    }
    /// A digital controller (`u::SAMPLED`) has no stiff steps, no implicit solve and a sampled
    /// integral: it keeps the index k of its next sample, at `t = k T`, in the law's stiffness ...
    pub const SAMPLE_NEXT: usize = K_LAW;
    /// ... the index j of the next command to apply (at `t = j T + d`, delayed) in the previous
    /// measured error ...
    pub const APPLY_NEXT: usize = EM_PREV;
    /// ... 1 where the actuator limited the held torque (else 0) in the atanh anchor ...
    pub const HELD_LIMITED: usize = ATANH_U;
    /// ... and 1 where the thrusters' limit decided the held tip force in its atanh.
    pub const HELD_F_LIMITED: usize = ATANH_AT;
}

/// The layout as WGSL `const` declarations.
pub fn wgsl_constants(slots: usize) -> String {
    let mut out = String::from(
        "// Generated from src/scheme/modal/layout.rs and src/metrics.rs: do not edit.\n",
    );
    let counts = [
        ("P_COUNT", p::count(slots)),
        (
            "HELD_SERIES_TERMS",
            crate::kernels::sampled::HELD_SERIES_TERMS as usize,
        ),
    ];
    let sizes = [("MODE_SLOTS", slots)];
    let groups: [&[(&str, usize)]; 7] = [
        &wgsl_parameter_slots(),
        &wgsl_affine_set_slots(),
        &wgsl_mode_slots(),
        &counts,
        &wgsl_flag_slots(),
        &wgsl_state_slots(),
        &sizes,
    ];
    for (name, v) in groups.into_iter().flatten() {
        out.push_str(&format!("const {name}: u32 = {v}u;\n"));
    }
    out.push_str(&format!(
        "const NO_LIMIT: f32 = {:?};\n",
        super::prepare::NO_LIMIT as f32
    ));
    out.push_str(&crate::scheme::layout::shared_wgsl_constants());
    out
}

/// The WGSL names of the per-instance parameter slots (`p`): step, envelope, law, noise, limits.
fn wgsl_parameter_slots() -> [(&'static str, usize); 49] {
    [
        ("P_DT", p::DT),
        ("P_HALF_DT", p::HALF_DT),
        ("P_H_SUB", p::H_SUB),
        ("P_HALF_H_SUB", p::HALF_H_SUB),
        ("P_THETA_D", p::THETA_D),
        ("P_RHO_INF", p::RHO_INF),
        ("P_RHO_SPAN", p::RHO_SPAN),
        ("P_RHO_Q", p::RHO_Q),
        ("P_NEG_BETA_DT", p::NEG_BETA_DT),
        ("P_RHO_Q_SUB", p::RHO_Q_SUB),
        ("P_NEG_BETA_H_SUB", p::NEG_BETA_H_SUB),
        ("P_K_P", p::K_P),
        ("P_K_B", p::K_B),
        ("P_K_RATE", p::K_RATE),
        ("P_K_I", p::K_I),
        ("P_K_TIP", p::K_TIP),
        ("P_CLAMP_DELTA", p::CLAMP_DELTA),
        ("P_U_CLAMP", p::U_CLAMP),
        ("P_BARRIER_AT_CLAMP", p::BARRIER_AT_CLAMP),
        ("P_SINE_AMP", p::SINE_AMP),
        ("P_SINE_CD", p::SINE_CD),
        ("P_SINE_SD", p::SINE_SD),
        ("P_SINE_W_DT", p::SINE_W_DT),
        ("P_SINE_CD_SUB", p::SINE_CD_SUB),
        ("P_SINE_SD_SUB", p::SINE_SD_SUB),
        ("P_SINE_W_H_SUB", p::SINE_W_H_SUB),
        ("P_RANDOM_SCALE", p::RANDOM_SCALE),
        ("P_STEP_IN_KNOTS", p::STEP_IN_KNOTS),
        ("P_INV_SUBSTEPS", p::INV_SUBSTEPS),
        ("P_SETTLE_TOL", p::SETTLE_TOL),
        ("P_TIP_BOUND", p::TIP_BOUND),
        ("P_K_STIFF", p::K_STIFF),
        ("P_K_STIFF_SUB", p::K_STIFF_SUB),
        ("P_DELAY_PHI", p::DELAY_PHI),
        ("P_DBARRIER_AT_CLAMP", p::DBARRIER_AT_CLAMP),
        ("P_BLEND_SUB", p::BLEND_SUB),
        ("P_RATE_BIAS", p::RATE_BIAS),
        ("P_RATE_SCALE", p::RATE_SCALE),
        ("P_TAU_LIMITED", p::TAU_LIMITED),
        ("P_TAU_MAX", p::TAU_MAX),
        ("P_TAU_RATE_MAX", p::TAU_RATE_MAX),
        ("P_SAMPLE_STEPS", p::SAMPLE_STEPS),
        ("P_SAMPLE_DELAY_STEPS", p::SAMPLE_DELAY_STEPS),
        ("P_F_MAX", p::F_MAX),
        ("P_SET_FOH", p::SET_FOH),
        ("P_SET_FOH_SUB", p::SET_FOH_SUB),
        ("P_SET_ZOH_SUB", p::SET_ZOH_SUB),
        ("P_SET_TAIL", p::SET_TAIL),
        ("P_SET_BLEND", p::SET_BLEND),
    ]
}

/// The WGSL names of the offsets within one affine set (`p::A_*`).
fn wgsl_affine_set_slots() -> [(&'static str, usize); 11] {
    [
        ("A_E1", p::A_E1),
        ("A_D1", p::A_D1),
        ("A_KAPPA", p::A_KAPPA),
        ("A_KAPPA_AEF", p::A_KAPPA_AEF),
        ("A_KAPPA_ADF", p::A_KAPPA_ADF),
        ("A_KAPPA_AZT", p::A_KAPPA_AZT),
        ("A_ET", p::A_ET),
        ("A_EF", p::A_EF),
        ("A_DT", p::A_DT),
        ("A_DF", p::A_DF),
        ("A_ZT", p::A_ZT),
    ]
}

/// The WGSL names of the per-mode slots: the first mode's offset, a mode's width and each
/// coefficient's offset within it (`p::GT` .. `p::ZETA`).
fn wgsl_mode_slots() -> [(&'static str, usize); 31] {
    [
        ("P_MODE0", p::MODE0),
        ("MC", p::MC),
        ("C_GT", p::GT),
        ("C_GF", p::GF),
        ("C_OE", p::OE),
        ("C_OZ", p::OZ),
        ("C_OW", p::OW),
        ("C_C", p::C),
        ("C_SW", p::SW),
        ("C_WS", p::WS),
        ("C_P0", p::P0),
        ("C_P1", p::P1),
        ("C_V0", p::V0),
        ("C_V1", p::V1),
        ("C_CS", p::CS),
        ("C_SWS", p::SWS),
        ("C_WSS", p::WSS),
        ("C_P0S", p::P0S),
        ("C_P1S", p::P1S),
        ("C_V0S", p::V0S),
        ("C_V1S", p::V1S),
        ("C_PT0", p::PT0),
        ("C_PT1", p::PT1),
        ("C_VT0", p::VT0),
        ("C_VT1", p::VT1),
        ("C_PH", p::PH),
        ("C_VH", p::VH),
        ("C_CV", p::CV),
        ("C_CVS", p::CVS),
        ("C_OMEGA", p::OMEGA),
        ("C_ZETA", p::ZETA),
    ]
}

/// The WGSL names of the per-instance integer slots (`u`).
fn wgsl_flag_slots() -> [(&'static str, usize); 11] {
    [
        ("U_NOISE_KEY", u::NOISE_KEY),
        ("U_RANDOM_ON", u::RANDOM_ON),
        ("U_DELAY_M", u::DELAY_M),
        ("U_DELAY_ON", u::DELAY_ON),
        ("U_TRAJ_SLOT", u::TRAJ_SLOT),
        ("U_SUBSTEPS", u::SUBSTEPS),
        ("U_SWITCH_STEP", u::SWITCH_STEP),
        ("U_RATE_KEY", u::RATE_KEY),
        ("U_RATE_ON", u::RATE_ON),
        ("U_SAMPLED", u::SAMPLED),
        ("U_COUNT", u::COUNT),
    ]
}

/// The WGSL names of the state slots (`s`).
fn wgsl_state_slots() -> [(&'static str, usize); 15] {
    [
        ("S_INTEGRAL", s::INTEGRAL),
        ("S_EM_PREV", s::EM_PREV),
        ("S_TAU", s::TAU),
        ("S_F", s::F),
        ("S_K_LAW", s::K_LAW),
        ("S_RHO_P", s::RHO_P),
        ("S_SINE_C", s::SINE_C),
        ("S_SINE_S", s::SINE_S),
        ("S_ATANH_U", s::ATANH_U),
        ("S_ATANH_AT", s::ATANH_AT),
        ("S_SAMPLE_NEXT", s::SAMPLE_NEXT),
        ("S_APPLY_NEXT", s::APPLY_NEXT),
        ("S_HELD_LIMITED", s::HELD_LIMITED),
        ("S_HELD_F_LIMITED", s::HELD_F_LIMITED),
        ("S_X0", s::X0),
    ]
}

/// Which optional paths of `shaders/modal.wgsl` every instance of a dispatch takes: the torque
/// delay, random sensor noise, the barrier term (k_b > 0), the measured rate (bias or noise). The
/// GPU runs each class as its own dispatches, with these as the pipeline-overridable constants
/// `DELAY_PATH`, `RANDOM_NOISE_PATH`, `BARRIER_PATH` and `RATE_PATH` (all or none), so the driver drops the code the class
/// never takes: lavapipe runs both sides of every branch under a mask, and a GPU warp that mixes
/// delayed and undelayed instances runs both sides too. The results are those of the mirror,
/// which decides per instance; without constants the shader decides per instance as well.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PathClass {
    /// The torque is delayed (`DELAY_PATH`).
    pub delayed: bool,
    /// Random sensor noise is on (`RANDOM_NOISE_PATH`).
    pub random_noise: bool,
    /// The law has a barrier term, k_b > 0 (`BARRIER_PATH`).
    pub barrier: bool,
    /// The law's rate is measured with a bias or noise (`RATE_PATH`).
    pub rate: bool,
    /// The actuator limits the torque (`LIMIT_PATH`).
    pub limited: bool,
    /// A digital controller (`SAMPLED_PATH`): the sampled step, no stiff steps.
    pub sampled: bool,
}

impl PathClass {
    /// The class of one instance from its rows of the parameter and u32 tables.
    pub fn of(params_row: &[f64], uparams_row: &[u32]) -> Self {
        Self {
            delayed: uparams_row[u::DELAY_ON] != 0,
            random_noise: uparams_row[u::RANDOM_ON] != 0,
            barrier: params_row[p::K_B] > 0.0,
            rate: uparams_row[u::RATE_ON] != 0,
            limited: params_row[p::TAU_LIMITED] != 0.0,
            sampled: uparams_row[u::SAMPLED] != 0,
        }
    }

    /// The pipeline constants (`PATH_ALL` = 1 or `PATH_NONE` = 0 in the shader).
    pub fn overrides(&self) -> [(&'static str, f64); 6] {
        let path = |taken: bool| if taken { 1.0 } else { 0.0 };
        [
            ("DELAY_PATH", path(self.delayed)),
            ("RANDOM_NOISE_PATH", path(self.random_noise)),
            ("BARRIER_PATH", path(self.barrier)),
            ("RATE_PATH", path(self.rate)),
            ("LIMIT_PATH", path(self.limited)),
            ("SAMPLED_PATH", path(self.sampled)),
        ]
    }

    /// A short name for the pipeline cache key and messages, e.g. `delay+barrier`.
    pub fn name(&self) -> String {
        let parts: Vec<&str> = [
            (self.delayed, "delay"),
            (self.random_noise, "random-noise"),
            (self.barrier, "barrier"),
            (self.rate, "rate"),
            (self.limited, "limits"),
            (self.sampled, "sampled"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect();
        if parts.is_empty() {
            "plain".into()
        } else {
            parts.join("+")
        }
    }
}
