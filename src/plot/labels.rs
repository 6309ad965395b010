//! Axis labels with units for the columns of `metrics.csv` (parameters and metrics) and of
//! trajectories.

/// Label of a parameter key (`plant.l`, `law.k1`, ...), with its unit.
pub fn parameter(key: &str) -> String {
    match key {
        "case" => "paper gain case (1, 2)",
        "und" => "paper UND (0 off, 1 on)",
        "plant.l" => "beam length l (m)",
        "plant.r" => "hub radius r (m)",
        "plant.ei" => "flexural rigidity EI (N m²)",
        "plant.rho_m" => "beam mass per length ρ_m (kg/m)",
        "plant.ih" => "hub inertia I_h (kg m²)",
        "envelope.rho_0" => "initial envelope width ρ₀ (rad)",
        "envelope.rho_inf" => "final envelope width ρ∞ (rad)",
        "envelope.beta" => "envelope decay rate β (1/s)",
        "envelope.theta_d" => "desired angle θ_d (rad)",
        "law.k1" => "k1 (N m/rad)",
        "law.k2" => "k2 (N m rad)",
        "law.k3" => "k3 (N m s/rad)",
        "law.k4" => "k4 (N s/m)",
        "law.kp" => "kp (N m/rad)",
        "law.kd" => "kd (N m s/rad)",
        "law.ki" => "ki (N m/(rad s))",
        "und.noise_sine_amp" => "noise sine amplitude (rad)",
        "und.noise_sine_freq" => "noise sine frequency (rad/s)",
        "und.noise_random_std" => "random noise std (rad)",
        "und.noise_random_interval_s" => "random noise knot spacing (s)",
        "und.torque_delay_s" => "torque delay (s)",
        "und.noise_seed" => "noise seed",
        other => return other.to_string(),
    }
    .to_string()
}

/// Label of a metric column, with its unit.
pub fn metric(name: &str) -> String {
    match name {
        "max_e_over_rho" => "max |e|/ρ (–)",
        "first_violation_s" => "first envelope violation (s)",
        "violation_time_s" => "time outside the envelope (s)",
        "settling_time_s" => "settling time, |e| ≤ tol (s)",
        "settled" => "settled at the horizon (0/1)",
        "e_final_rad" => "e at the horizon (rad)",
        "theta_max_rad" => "max θ (rad)",
        "tip_min_m" => "min tip deflection w(l) (m)",
        "tip_max_m" => "max tip deflection w(l) (m)",
        "tip_residual_m" => "residual tip vibration, last 20 % (m)",
        "tau_max_nm" => "max |τ| (N m)",
        "f_max_n" => "max |f| (N)",
        "clamped_steps" => "clamped samples (–)",
        "diverged" => "diverged (0/1)",
        "diverged_at_s" => "divergence time (s)",
        "effort_tau_n2m2s" => "torque effort ∫τ² dt (N² m² s)",
        "effort_f_n2s" => "tip-force effort ∫f² dt (N² s)",
        other => return other.to_string(),
    }
    .to_string()
}

/// A metric's label without its unit, for titles: `max |e|/ρ`.
pub fn metric_title(name: &str) -> String {
    let l = metric(name);
    l.split(" (").next().unwrap_or(&l).to_string()
}

/// Symbol of a parameter key for titles: `envelope.beta` -> `β`, `law.k1` -> `k1`.
pub fn symbol(key: &str) -> &str {
    match key {
        "plant.ei" => "EI",
        "plant.rho_m" => "ρ_m",
        "plant.ih" => "I_h",
        "envelope.rho_0" => "ρ₀",
        "envelope.rho_inf" => "ρ∞",
        "envelope.beta" => "β",
        "envelope.theta_d" => "θ_d",
        "und.torque_delay_s" => "delay",
        "und.noise_sine_amp" => "noise amplitude",
        "und.noise_random_std" => "noise std",
        _ => key.rsplit('.').next().unwrap_or(key),
    }
}

/// Time axis label.
pub const TIME: &str = "time t (s)";
/// Trajectory axis labels.
pub const THETA: &str = "attitude angle θ (rad)";
pub const OMEGA: &str = "angular velocity θ_t (rad/s)";
pub const ERROR: &str = "tracking error e = θ − θ_d (rad)";
pub const TIP: &str = "tip deflection w(l, t) (m)";
pub const TORQUE: &str = "hub torque τ (N m)";
pub const FORCE: &str = "tip force f (N)";
pub const POSITION: &str = "position along the beam x (m)";
pub const DEFLECTION: &str = "deflection w(x, t) (m)";
