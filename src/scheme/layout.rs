//! The binding layout shared by `shaders/step.wgsl` and its CPU mirror: indices into the
//! per-instance parameter table (scalars in the kernel precision), the per-instance u32 table,
//! and the per-instance state. The WGSL constants are generated from these (see [`wgsl_constants`]),
//! so the two sides cannot drift apart.
//!
//! GPU buffers are struct-of-arrays: entry `k` of instance `i` lives at `k * n_instances + i`.

/// Parameter table, scalars (kernel precision). Host-computed in f64, then cast.
pub mod p {
    /// Time step, s.
    pub const DT: usize = 0;
    /// dt / 2, s.
    pub const HALF_DT: usize = 1;
    /// Node spacing h = l / N, m.
    pub const H: usize = 2;
    /// 1 / h^2, 1/m^2.
    pub const INV_H2: usize = 3;
    /// 2 EI / h, N m (internal force scale).
    pub const EI2_OVER_H: usize = 4;
    /// Hub radius r, m.
    pub const R_HUB: usize = 5;
    /// l + r, m.
    pub const L_PLUS_R: usize = 6;
    /// 1 / J0, 1/(kg m^2).
    pub const INV_J0: usize = 7;
    /// 1 / (2 rho_m h): interior node, 1/kg.
    pub const INV_NODE_MASS: usize = 8;
    /// 1 / (rho_m h): tip node, 1/kg.
    pub const INV_TIP_MASS: usize = 9;
    /// theta_d, rad.
    pub const THETA_D: usize = 10;
    /// rho_inf, rad.
    pub const RHO_INF: usize = 11;
    /// rho_0 - rho_inf, rad.
    pub const RHO_SPAN: usize = 12;
    /// exp(-beta dt) (f64 recurrence).
    pub const RHO_Q: usize = 13;
    /// -beta dt (f32 native exp).
    pub const NEG_BETA_DT: usize = 14;
    /// Affine law gains (see `control.rs`).
    pub const K_P: usize = 15;
    /// Barrier gain k_b, N m rad (0 for PID).
    pub const K_B: usize = 16;
    /// Rate gain k_rate on e_t, N m s/rad.
    pub const K_RATE: usize = 17;
    /// Integral gain k_i, N m/(rad s) (0 for the proposed law).
    pub const K_I: usize = 18;
    /// Tip velocity feedback gain k_tip, N s/m (0 for PID).
    pub const K_TIP: usize = 19;
    /// Barrier clamp delta.
    pub const CLAMP_DELTA: usize = 20;
    /// Noise sine amplitude, rad; cos and sin of (omega_n dt) for the f64 rotation; omega_n dt for f32.
    pub const SINE_AMP: usize = 21;
    /// cos(omega_n dt) of the noise sine (f64 rotation).
    pub const SINE_CD: usize = 22;
    /// sin(omega_n dt) of the noise sine (f64 rotation).
    pub const SINE_SD: usize = 23;
    /// omega_n dt of the noise sine, rad (f32 kernel).
    pub const SINE_W_DT: usize = 24;
    /// random_std * sqrt(3), rad.
    pub const RANDOM_SCALE: usize = 25;
    /// 1 / steps_per_knot.
    pub const INV_STEPS_PER_KNOT: usize = 26;
    /// Delay: fractional part phi of delay / dt, and the weight of the current command
    /// (1 - phi when the integer part is 0, else 0).
    pub const DELAY_PHI: usize = 27;
    /// Delay: weight c_cur of the current command (1 - phi when the integer part is 0, else 0).
    pub const DELAY_C_CUR: usize = 28;
    /// 1 / (1 + dt/2 c_cur k_rate / J0): implicit hub half-kick.
    pub const HUB_IMPLICIT: usize = 29;
    /// 1 / (1 + dt k_tip / M_N): implicit tip half-kick.
    pub const TIP_IMPLICIT: usize = 30;
    /// Settling tolerance, rad.
    pub const SETTLE_TOL: usize = 31;
    /// Divergence bound on |w(l)|, m.
    pub const TIP_BOUND: usize = 32;
    /// Number of scalars per instance.
    pub const COUNT: usize = 33;
}

/// Parameter table, u32.
pub mod u {
    /// Noise hash key of the instance.
    pub const NOISE_KEY: usize = 0;
    /// Steps between random-noise knots (>= 1).
    pub const STEPS_PER_KNOT: usize = 1;
    /// 1 when random noise is on.
    pub const RANDOM_ON: usize = 2;
    /// Integer part m of delay / dt.
    pub const DELAY_M: usize = 3;
    /// 1 when the torque is delayed (delay > 0).
    pub const DELAY_ON: usize = 4;
    /// Trajectory slot of the instance, or [`super::NO_TRAJECTORY`].
    pub const TRAJ_SLOT: usize = 5;
    /// Number of u32 entries per instance.
    pub const COUNT: usize = 6;
}

/// State slots (kernel precision). Velocities hold v_0 before step 0 and v_{n-1/2} before step n > 0.
pub mod s {
    /// e = theta - theta_d, rad.
    pub const E: usize = 0;
    /// e_t, rad/s.
    pub const EDOT: usize = 1;
    /// int e_m dt, rad s (PID).
    pub const INTEGRAL: usize = 2;
    /// Measured error at the previous step, rad.
    pub const EM_PREV: usize = 3;
    /// exp(-beta t) by recurrence (f64 kernel).
    pub const RHO_P: usize = 4;
    /// cos and sin of omega_n t by rotation (f64 kernel).
    pub const SINE_C: usize = 5;
    /// sin of omega_n t by rotation (f64 kernel).
    pub const SINE_S: usize = 6;
    /// First node slot: w_1..w_N follow, then v_1..v_N.
    pub const W0: usize = 7;
    /// State slots for N nodes.
    pub const fn count(nodes: usize) -> usize {
        W0 + 2 * nodes
    }
}

/// Columns of a captured trajectory sample.
pub const TRAJ_COLUMNS: [&str; 8] = ["t", "theta", "omega", "e", "rho", "w_tip", "tau", "f"];
/// Units of [`TRAJ_COLUMNS`].
pub const TRAJ_UNITS: [&str; 8] = ["s", "rad", "rad/s", "rad", "rad", "m", "N m", "N"];

/// Column indices of a trajectory row (`t, theta, omega, e, rho, w_tip, tau, f`).
pub mod traj_col {
    /// Time, s.
    pub const T: usize = 0;
    /// Attitude angle theta, rad.
    pub const THETA: usize = 1;
    /// Angular velocity theta_t, rad/s.
    pub const OMEGA: usize = 2;
    /// Tracking error e = theta - theta_d, rad.
    pub const E: usize = 3;
    /// Envelope rho(t), rad.
    pub const RHO: usize = 4;
    /// Tip deflection w(l, t), m.
    pub const W_TIP: usize = 5;
    /// Applied hub torque, N m.
    pub const TAU: usize = 6;
    /// Tip force, N.
    pub const F: usize = 7;
}

/// Marks an instance whose trajectory is not captured.
pub const NO_TRAJECTORY: u32 = u32::MAX;

/// The layout as WGSL `const` declarations, prepended to the kernel source.
pub fn wgsl_constants() -> String {
    let mut out =
        String::from("// Generated from src/scheme/layout.rs and src/metrics.rs: do not edit.\n");
    let mut c = |name: &str, v: usize| out.push_str(&format!("const {name}: u32 = {v}u;\n"));
    for (name, v) in [
        ("P_DT", p::DT),
        ("P_HALF_DT", p::HALF_DT),
        ("P_H", p::H),
        ("P_INV_H2", p::INV_H2),
        ("P_EI2_OVER_H", p::EI2_OVER_H),
        ("P_R_HUB", p::R_HUB),
        ("P_L_PLUS_R", p::L_PLUS_R),
        ("P_INV_J0", p::INV_J0),
        ("P_INV_NODE_MASS", p::INV_NODE_MASS),
        ("P_INV_TIP_MASS", p::INV_TIP_MASS),
        ("P_THETA_D", p::THETA_D),
        ("P_RHO_INF", p::RHO_INF),
        ("P_RHO_SPAN", p::RHO_SPAN),
        ("P_RHO_Q", p::RHO_Q),
        ("P_NEG_BETA_DT", p::NEG_BETA_DT),
        ("P_K_P", p::K_P),
        ("P_K_B", p::K_B),
        ("P_K_RATE", p::K_RATE),
        ("P_K_I", p::K_I),
        ("P_K_TIP", p::K_TIP),
        ("P_CLAMP_DELTA", p::CLAMP_DELTA),
        ("P_SINE_AMP", p::SINE_AMP),
        ("P_SINE_CD", p::SINE_CD),
        ("P_SINE_SD", p::SINE_SD),
        ("P_SINE_W_DT", p::SINE_W_DT),
        ("P_RANDOM_SCALE", p::RANDOM_SCALE),
        ("P_INV_STEPS_PER_KNOT", p::INV_STEPS_PER_KNOT),
        ("P_DELAY_PHI", p::DELAY_PHI),
        ("P_DELAY_C_CUR", p::DELAY_C_CUR),
        ("P_HUB_IMPLICIT", p::HUB_IMPLICIT),
        ("P_TIP_IMPLICIT", p::TIP_IMPLICIT),
        ("P_SETTLE_TOL", p::SETTLE_TOL),
        ("P_TIP_BOUND", p::TIP_BOUND),
        ("P_COUNT", p::COUNT),
        ("U_NOISE_KEY", u::NOISE_KEY),
        ("U_STEPS_PER_KNOT", u::STEPS_PER_KNOT),
        ("U_RANDOM_ON", u::RANDOM_ON),
        ("U_DELAY_M", u::DELAY_M),
        ("U_DELAY_ON", u::DELAY_ON),
        ("U_TRAJ_SLOT", u::TRAJ_SLOT),
        ("U_COUNT", u::COUNT),
        ("S_E", s::E),
        ("S_EDOT", s::EDOT),
        ("S_INTEGRAL", s::INTEGRAL),
        ("S_EM_PREV", s::EM_PREV),
        ("S_RHO_P", s::RHO_P),
        ("S_SINE_C", s::SINE_C),
        ("S_SINE_S", s::SINE_S),
        ("S_W0", s::W0),
    ] {
        c(name, v);
    }
    out.push_str(&shared_wgsl_constants());
    out
}

/// The constants every kernel shares (metric slots, peaks, trajectory columns, markers) and the
/// `struct Sample` the metric accumulator takes, as WGSL.
pub fn shared_wgsl_constants() -> String {
    let mut out = String::new();
    // The metric slots, as declared in `crate::metrics::slot` (COUNT last).
    for (name, v) in crate::metrics::slot::NAMED {
        out.push_str(&format!("const M_{name}: u32 = {v}u;\n"));
    }
    out.push_str(&format!(
        "const TRAJ_COLS: u32 = {}u;\n",
        TRAJ_COLUMNS.len()
    ));
    out.push_str(&format!("const NO_TRAJECTORY: u32 = {}u;\n", NO_TRAJECTORY));
    // The peak-tracked maxima, as declared with their metrics (`crate::metrics::registry`): each
    // one's index `M_PEAK_<NAME>` and slot `M_<NAME>`, their slots and windows in peak order.
    for (name, k) in crate::metrics::PEAK_NAMED {
        out.push_str(&format!("const M_PEAK_{name}: u32 = {k}u;\n"));
        out.push_str(&format!(
            "const M_{name}: u32 = {}u;\n",
            crate::metrics::PEAKS[k]
        ));
    }
    out.push_str(&format!(
        "const M_PEAK_COUNT: u32 = {}u;\n",
        crate::metrics::peak::COUNT
    ));
    let slots: Vec<String> = crate::metrics::PEAK_NAMED
        .iter()
        .map(|(name, _)| format!("M_{name}"))
        .collect();
    out.push_str(&format!(
        "fn peak_slots() -> array<u32, M_PEAK_COUNT> {{\n    return array<u32, M_PEAK_COUNT>({});\n}}\n",
        slots.join(", ")
    ));
    let residual: Vec<String> = crate::metrics::PEAK_IN_RESIDUAL
        .iter()
        .map(|r| r.to_string())
        .collect();
    out.push_str(&format!(
        "fn peak_in_residual() -> array<bool, M_PEAK_COUNT> {{\n    return array<bool, M_PEAK_COUNT>({});\n}}\n",
        residual.join(", ")
    ));
    out.push_str(&format!(
        "const DIVERGED_E_RAD: f32 = {:?};\n",
        crate::metrics::DIVERGED_E_RAD as f32
    ));
    out.push_str(&format!(
        "const DIVERGED_INPUT: f32 = {:?};\n",
        crate::metrics::DIVERGED_INPUT as f32
    ));
    // The per-sample quantities the accumulator takes, as declared in `crate::metrics::sample`.
    out.push_str(&crate::metrics::sample::wgsl_struct());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_column_indices_name_their_columns() {
        use traj_col::*;
        let pairs = [
            (T, "t"),
            (THETA, "theta"),
            (OMEGA, "omega"),
            (E, "e"),
            (RHO, "rho"),
            (W_TIP, "w_tip"),
            (TAU, "tau"),
            (F, "f"),
        ];
        for (i, name) in pairs {
            assert_eq!(TRAJ_COLUMNS[i], name);
        }
    }
}
