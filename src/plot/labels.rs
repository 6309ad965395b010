//! Axis labels with units for the columns of `metrics.csv` (parameters and metrics) and of
//! trajectories.

/// Label of a parameter key (`plant.l`, `law.k1`, ...), with its unit (the parameter registry's
/// `label`).
pub fn parameter(key: &str) -> String {
    crate::sweep::registry::param(key)
        .map(|d| d.label)
        .unwrap_or(key)
        .to_string()
}

/// Label of a metric column, with its unit (the metric registry's `label`).
pub fn metric(name: &str) -> String {
    crate::metrics::metric(name)
        .map(|d| d.label)
        .unwrap_or(name)
        .to_string()
}

/// A metric's label without its unit, for titles: `max |e|/ρ`.
pub fn metric_title(name: &str) -> String {
    let l = metric(name);
    l.split(" (").next().unwrap_or(&l).to_string()
}

/// Symbol of a parameter key for titles: `envelope.beta` -> `β`, `law.k1` -> `k1` (the parameter
/// registry's `symbol`; for other keys the part after the last dot).
pub fn symbol(key: &str) -> &str {
    match crate::sweep::registry::param(key) {
        Some(d) => d.symbol,
        None => key.rsplit('.').next().unwrap_or(key),
    }
}

/// Time axis label.
pub const TIME: &str = "time t (s)";
/// Trajectory axis labels.
pub const THETA: &str = "attitude angle θ (rad)";
/// Hub angular velocity axis label.
pub const OMEGA: &str = "angular velocity θ_t (rad/s)";
/// Tracking error axis label.
pub const ERROR: &str = "tracking error e = θ − θ_d (rad)";
/// Tip deflection axis label.
pub const TIP: &str = "tip deflection w(l, t) (m)";
/// Hub torque axis label.
pub const TORQUE: &str = "hub torque τ (N m)";
/// Tip force axis label.
pub const FORCE: &str = "tip force f (N)";
/// Beam position axis label (deflection heat maps over t and x).
pub const POSITION: &str = "position along the beam x (m)";
/// Beam deflection colour-scale label (deflection heat maps over t and x).
pub const DEFLECTION: &str = "deflection w(x, t) (m)";
