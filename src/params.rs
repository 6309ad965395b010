//! Parameters of one simulation instance: plant, envelope, control law, UND (uncertainty, noise,
//! delay) and numerics. One struct each, SI units throughout, defaults and presets from
//! Ma, Wen & Jin (2019), Table 1 (see `shared/DESIGN.md` §3).
//!
//! Every struct has a `validate` that refuses values the model cannot run, naming the field.

use thiserror::Error;

mod laws;
pub use laws::{GainRanges, Law, LawKind, PidGains, PpcGains};

/// Largest number of elastic modes a modal instance may carry (`numerics.modes` in
/// `1..=MAX_MODES`); the modal kernels size their per-mode tables by it.
pub const MAX_MODES: usize = 12;

/// A value that cannot be used, and why; the caller adds where it was written (file, line, key).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{0}")]
pub struct InvalidValue(pub String);

/// A value as a user would write it: plain for ordinary magnitudes, scientific otherwise.
pub(crate) fn shown(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A parameter that cannot be used, with the field that holds it.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid parameter `{field}` = {}: {why}", shown(*value))]
pub struct ParamError {
    /// Field name as written in sweep files and on the command line, e.g. `plant.l`.
    pub field: String,
    /// The offending value.
    pub value: f64,
    /// What was expected.
    pub why: String,
}

fn check(field: &str, value: f64, ok: bool, why: &str) -> Result<(), ParamError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            field: field.to_string(),
            value,
            why: why.to_string(),
        })
    }
}

fn positive(field: &str, value: f64) -> Result<(), ParamError> {
    check(field, value, value > 0.0, "must be a finite number > 0")
}

fn non_negative(field: &str, value: f64) -> Result<(), ParamError> {
    check(field, value, value >= 0.0, "must be a finite number >= 0")
}

fn within(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
    // The message is built only on failure: every instance of a sweep passes through here.
    if value >= lo && value <= hi && value.is_finite() {
        return Ok(());
    }
    check(
        field,
        value,
        false,
        &format!("must be in [{}, {}]", shown(lo), shown(hi)),
    )
}

/// Accepted ranges of l (m), r (m), EI (N m^2), rho_m (kg/m), I_h (kg m^2): from a 1 mm beam to a
/// 10 km one; beyond them the FEM and modal matrices overflow or lose every digit.
pub const PLANT_RANGES: [(f64, f64); 5] = [
    (1e-3, 1e4),
    (0.0, 1e4),
    (1e-6, 1e12),
    (1e-6, 1e6),
    (0.0, 1e12),
];
/// Largest modal damping ratio accepted (`plant.zeta`): the modal propagation is written for
/// underdamped modes, and structural damping of appendages is far below it (0.1-2 %).
pub const MAX_ZETA: f64 = 0.5;
/// Largest gain accepted, in its own units: a torque of `gain x barrier` stays finite in f64.
pub const MAX_GAIN: f64 = 1e12;
/// Largest noise amplitude or standard deviation, rad (beyond it the angle measurement means nothing).
pub const MAX_NOISE_RAD: f64 = 10.0;
/// Largest rate-sensor bias magnitude or rate-noise standard deviation, rad/s: 0.1 rad/s is 5.7
/// deg/s, four orders above a poor gyro's bias (1e-5 rad/s, DESIGN.md §8) and above the slew rates
/// of the paper's runs (< 0.05 rad/s): beyond it the measured rate means nothing.
pub const MAX_RATE_RAD_S: f64 = 0.1;
/// Longest horizon, s (one simulated year).
pub const MAX_HORIZON_S: f64 = 3.2e7;

/// Smallest truth-tier tolerance (`numerics.truth_tol`, `--truth-tol`): the error estimate of a
/// state of size ~1 is f64 round-off below it, so a smaller one is never met (1e-300 ran for
/// hours); halving 1e-9 already moves max |e|/rho by < 2e-12.
pub const MIN_TRUTH_TOL: f64 = 1e-13;

/// The flexible spacecraft: a rigid hub and two identical Euler-Bernoulli beams clamped to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant {
    /// Beam length `l`, m (Table 1: 5).
    pub l: f64,
    /// Hub radius `r`, m: the beams are clamped at `x = 0`, a distance `r` from the hub axis (Table 1: 0.5).
    pub r: f64,
    /// Flexural rigidity `EI`, N m^2 (Table 1: 120).
    pub ei: f64,
    /// Beam mass per unit length `rho_m`, kg/m (Table 1: 20).
    pub rho_m: f64,
    /// Hub moment of inertia about its axis `Ih`, kg m^2 (Table 1: 400).
    pub ih: f64,
    /// Modal damping ratio of every elastic mode, dimensionless (default 0: the paper's undamped
    /// beams; flexible appendages are typically specified at 0.001-0.02). The rigid mode is
    /// undamped. See `docs/damping.md` for why a modal ratio rather than Kelvin-Voigt.
    pub zeta: f64,
}

impl Plant {
    /// The nominal plant of the paper's Table 1.
    pub fn table1() -> Self {
        Self {
            l: 5.0,
            r: 0.5,
            ei: 120.0,
            rho_m: 20.0,
            ih: 400.0,
            zeta: 0.0,
        }
    }

    /// The "true" plant of the paper's UND runs: l = 6 m, EI = 144 N m^2, Ih = 320 kg m^2,
    /// rho_m and r as in Table 1.
    pub fn und() -> Self {
        Self {
            l: 6.0,
            ei: 144.0,
            ih: 320.0,
            ..Self::table1()
        }
    }

    /// Looks up a plant preset by name (`table1`, `und`).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "table1" | "nominal" => Some(Self::table1()),
            "und" | "true" => Some(Self::und()),
            _ => None,
        }
    }

    /// Valid plants: every value finite and within [`PLANT_RANGES`] (wide physical ranges: a
    /// value outside them is a typo, and it would overflow the FEM and modal matrices).
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("plant.l", self.l)?;
        non_negative("plant.r", self.r)?;
        positive("plant.ei", self.ei)?;
        positive("plant.rho_m", self.rho_m)?;
        non_negative("plant.ih", self.ih)?;
        for (field, value, (lo, hi)) in [
            ("plant.l", self.l, PLANT_RANGES[0]),
            ("plant.r", self.r, PLANT_RANGES[1]),
            ("plant.ei", self.ei, PLANT_RANGES[2]),
            ("plant.rho_m", self.rho_m, PLANT_RANGES[3]),
            ("plant.ih", self.ih, PLANT_RANGES[4]),
        ] {
            within(field, value, lo, hi)?;
        }
        non_negative("plant.zeta", self.zeta)?;
        within("plant.zeta", self.zeta, 0.0, MAX_ZETA)?;
        Ok(())
    }

    /// Wave-speed-like constant `sqrt(EI / rho_m)`, m^2/s.
    pub fn beam_c(&self) -> f64 {
        (self.ei / self.rho_m).sqrt()
    }
}

impl Default for Plant {
    fn default() -> Self {
        Self::table1()
    }
}

/// Prescribed performance envelope `rho(t) = (rho_0 - rho_inf) exp(-beta t) + rho_inf` and the
/// set point it is measured against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Initial envelope half-width `rho_0`, rad (default 0.6). Must exceed `|e(0)| = |theta_d|`.
    pub rho_0: f64,
    /// Final envelope half-width `rho_inf`, rad (default 0.02); `0 < rho_inf < rho_0`.
    pub rho_inf: f64,
    /// Decay rate `beta`, 1/s (default 0.05).
    pub beta: f64,
    /// Desired attitude `theta_d`, rad (default 0.5). The run starts at rest, undeformed, at
    /// `theta = 0`, so `e(0) = -theta_d`.
    pub theta_d: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            rho_0: 0.6,
            rho_inf: 0.02,
            beta: 0.05,
            theta_d: 0.5,
        }
    }
}

impl Envelope {
    /// Valid envelopes: `0 < rho_inf < rho_0`, `beta > 0`, and a finite `|theta_d| < rho_0`
    /// (the run starts inside the envelope).
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("envelope.rho_0", self.rho_0)?;
        positive("envelope.rho_inf", self.rho_inf)?;
        check(
            "envelope.rho_inf",
            self.rho_inf,
            self.rho_inf < self.rho_0,
            "must be < envelope.rho_0",
        )?;
        positive("envelope.beta", self.beta)?;
        check(
            "envelope.theta_d",
            self.theta_d,
            self.theta_d.is_finite(),
            "must be finite",
        )?;
        check(
            "envelope.theta_d",
            self.theta_d,
            self.theta_d.abs() < self.rho_0,
            "|e(0)| = |theta_d| must be < envelope.rho_0, or the run starts outside the envelope",
        )?;
        Ok(())
    }
}

/// Sensor noise added to the measured angle: `theta_meas = theta + n(t)`, with
/// `n(t) = sine_amp sin(sine_freq t) + random(t)`. The rate `theta_t` has its own bias and noise
/// ([`Und::rate_bias`], [`Und::rate_noise_std`]); the tip velocity is measured exactly.
///
/// `random(t)` is seeded and deterministic: at the knots `t_k = k random_interval_s` it takes
/// independent zero-mean values of standard deviation `random_std` (Irwin-Hall sum of four
/// uniforms from a counter-based hash of `(seed, instance, k)`), and it is linear in between, so it
/// is a proper function of time, independent of the integration step and identical on every
/// backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Amplitude of the sine, rad (paper UND: 0.001; default 0).
    pub sine_amp: f64,
    /// Angular frequency of the sine, rad/s (paper UND: 0.1).
    pub sine_freq: f64,
    /// Standard deviation of the random noise at its knots, rad (default 0: off).
    pub random_std: f64,
    /// Spacing of the random noise knots, s (default 0.1).
    pub random_interval_s: f64,
    /// Seed of the random noise (default 1). Each instance mixes in its own index.
    pub seed: u32,
}

impl Default for Noise {
    fn default() -> Self {
        Self {
            sine_amp: 0.0,
            sine_freq: 0.1,
            random_std: 0.0,
            random_interval_s: 0.1,
            seed: 1,
        }
    }
}

impl Noise {
    /// The paper's UND sensor noise: `0.001 sin(0.1 t)` rad.
    pub fn paper() -> Self {
        Self {
            sine_amp: 0.001,
            sine_freq: 0.1,
            ..Self::default()
        }
    }

    /// Valid noise: |amplitude| and standard deviation up to [`MAX_NOISE_RAD`], a frequency up to
    /// 1e4 rad/s, a positive knot spacing.
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            "und.noise_sine_amp",
            self.sine_amp,
            self.sine_amp.is_finite(),
            "must be finite",
        )?;
        within(
            "und.noise_sine_amp",
            self.sine_amp.abs(),
            0.0,
            MAX_NOISE_RAD,
        )?;
        non_negative("und.noise_sine_freq", self.sine_freq)?;
        within("und.noise_sine_freq", self.sine_freq, 0.0, 1e4)?;
        non_negative("und.noise_random_std", self.random_std)?;
        within("und.noise_random_std", self.random_std, 0.0, MAX_NOISE_RAD)?;
        positive("und.noise_random_interval_s", self.random_interval_s)?;
        Ok(())
    }
}

/// Noise and delay of one instance (the uncertainty part of UND is the plant itself: the
/// controller never uses plant parameters).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Und {
    /// Sensor noise on the measured angle (default none).
    pub noise: Noise,
    /// Hub torque delay, s (paper UND: 0.1; default 0): `tau_applied(t) = 0` for `t < delay`,
    /// `tau_cmd(t - delay)` after. The tip force is not delayed.
    pub torque_delay_s: f64,
    /// Rate-sensor bias `b`, rad/s (default 0): the law's rate term uses the measured rate
    /// `e_t + b + r(t)` (the proposed law's `k3`, PID's `kd`); the tip force law is unchanged.
    pub rate_bias: f64,
    /// Standard deviation of the rate-sensor noise `r(t)` at its knots, rad/s (default 0: off).
    /// The same model as the angle's random noise ([`Noise`]: Irwin-Hall knots every
    /// `noise.random_interval_s`, linear in between) from an independent stream: the key is
    /// `rate_noise_key(noise_key(seed, instance))` (`kernels::shared::noise`).
    pub rate_noise_std: f64,
}

impl Und {
    /// The paper's UND noise and delay (pair it with `Plant::und()`).
    pub fn paper() -> Self {
        Self {
            noise: Noise::paper(),
            torque_delay_s: 0.1,
            ..Self::default()
        }
    }

    /// Whether the law's rate is measured with a bias or noise (else it is the true `e_t`).
    pub fn rate_sensing(&self) -> bool {
        self.rate_bias != 0.0 || self.rate_noise_std != 0.0
    }

    /// Valid noise, a torque delay in 0..=60 s, a rate bias with `|b|` and a rate-noise standard
    /// deviation in 0..=[`MAX_RATE_RAD_S`].
    pub fn validate(&self) -> Result<(), ParamError> {
        self.noise.validate()?;
        within(
            "und.rate_bias",
            self.rate_bias,
            -MAX_RATE_RAD_S,
            MAX_RATE_RAD_S,
        )?;
        non_negative("und.rate_noise_std", self.rate_noise_std)?;
        within(
            "und.rate_noise_std",
            self.rate_noise_std,
            0.0,
            MAX_RATE_RAD_S,
        )?;
        non_negative("und.torque_delay_s", self.torque_delay_s)?;
        check(
            "und.torque_delay_s",
            self.torque_delay_s,
            self.torque_delay_s <= 60.0,
            "must be <= 60 s",
        )?;
        Ok(())
    }
}

/// The actuators' limits (issue 25). Default: unlimited, the paper's ideal actuators. The torque
/// limits act on the applied torque: the command (delayed, if `und.torque_delay_s` is set) is
/// saturated and slew-rate limited by the actuator, `tau = RL(sat(tau_cmd))`; the force limit
/// saturates each tip force, `f = sat(f_cmd)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Largest |torque| the actuator gives, N m (default `inf`: no limit; a reaction wheel gives
    /// 0.1-1 N m, a control-moment gyro some 100 N m).
    pub tau_max_nm: f64,
    /// Largest |d tau / dt|, N m/s (default `inf`: no limit). With a finite rate the actuator
    /// starts from 0 N m at t = 0 and slews.
    pub tau_rate_max_nm_s: f64,
    /// Largest |tip force| each tip thruster gives, N (default `inf`: no limit; cold-gas
    /// thrusters give 0.01-10 N): the applied force is `clamp(f_cmd, -F, F)`.
    pub f_max_n: f64,
}

impl Default for Actuator {
    fn default() -> Self {
        Self {
            tau_max_nm: f64::INFINITY,
            tau_rate_max_nm_s: f64::INFINITY,
            f_max_n: f64::INFINITY,
        }
    }
}

impl Actuator {
    /// Whether any limit is set.
    pub fn limited(&self) -> bool {
        self.tau_limited() || self.f_max_n.is_finite()
    }

    /// Whether the hub torque is limited (magnitude or slew rate).
    pub fn tau_limited(&self) -> bool {
        self.tau_max_nm.is_finite() || self.tau_rate_max_nm_s.is_finite()
    }

    /// Valid limits: each > 0 (`inf`: none).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (field, v) in [
            ("act.tau_max_nm", self.tau_max_nm),
            ("act.tau_rate_max_nm_s", self.tau_rate_max_nm_s),
            ("act.f_max_n", self.f_max_n),
        ] {
            // `inf` is the default (no limit), so not `check`, which wants finite values.
            if !(v > 0.0) {
                return Err(ParamError {
                    field: field.to_string(),
                    value: v,
                    why: "must be > 0 (inf: no limit)".to_string(),
                });
            }
        }
        Ok(())
    }
}

/// Shortest sample period of a digital controller, s: 2e6 samples over a 200 s horizon (each
/// sample is one evaluation of the law and one more sub-interval of exact propagation).
pub const MIN_SAMPLE_PERIOD_S: f64 = 1e-4;
/// Longest sample period of a digital controller, s.
pub const MAX_SAMPLE_PERIOD_S: f64 = 10.0;

/// The controller's implementation (issue 25). Default: continuous time, the paper's law.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Control {
    /// Sample period of a digital controller, s (default 0: continuous). With a period `T` the law
    /// is evaluated on the measured signals at `t_k = k T` (k = 0, 1, ...) and both its outputs,
    /// the torque command and the tip force, are held (zero-order hold) until the next sample; the
    /// PID's integral is the exact integral of the held measured error, the sampled sum
    /// `I_k = T (e_0 + ... + e_{k-1})`; a torque delay shifts the held command by the delay. In
    /// [`MIN_SAMPLE_PERIOD_S`, `MAX_SAMPLE_PERIOD_S`] when set.
    pub sample_period_s: f64,
}

impl Control {
    /// Whether the controller is digital (sampled).
    pub fn sampled(&self) -> bool {
        self.sample_period_s > 0.0
    }

    /// Valid: 0 (continuous) or a period in [`MIN_SAMPLE_PERIOD_S`, `MAX_SAMPLE_PERIOD_S`].
    pub fn validate(&self) -> Result<(), ParamError> {
        let t = self.sample_period_s;
        if t == 0.0 || (MIN_SAMPLE_PERIOD_S..=MAX_SAMPLE_PERIOD_S).contains(&t) {
            return Ok(());
        }
        Err(ParamError {
            field: "control.sample_period_s".to_string(),
            value: t,
            why: format!(
                "must be 0 (continuous) or in [{MIN_SAMPLE_PERIOD_S:e}, {MAX_SAMPLE_PERIOD_S}] s"
            ),
        })
    }
}

/// The kernel tier's discretisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum KernelScheme {
    /// Mass-normalised modes of the hub + two-beam system, each propagated exactly, with the
    /// end-of-step torque solved implicitly (the default; `scheme::modal`).
    #[default]
    Modal,
    /// Finite differences + velocity Verlet (`kernels::step`): an independent second check.
    Fd,
}

impl KernelScheme {
    /// `modal` or `fd`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Modal => "modal",
            Self::Fd => "fd",
        }
    }
    /// Parses `modal` or `fd`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "modal" => Some(Self::Modal),
            "fd" => Some(Self::Fd),
            _ => None,
        }
    }
}

/// Numerical settings shared by every tier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Numerics {
    /// The kernel tier's scheme (default modal).
    pub scheme: KernelScheme,
    /// FD intervals of the kernel tier's `fd` scheme. Default 16.
    pub elements: usize,
    /// Time step, s. `None` (default): chosen automatically (modal: from accuracy, see
    /// `scheme::modal::prepare`; fd: from the highest discrete frequency with a safety margin, and a
    /// given step larger than the stable one is refused).
    pub dt: Option<f64>,
    /// Simulated time, s (paper: 200).
    pub horizon_s: f64,
    /// Barrier clamp `delta`: `e / rho` is clamped to `+-(1 - delta)` before `atanh`. Default 1e-6
    /// (then `|eps| <= 7.6`).
    pub clamp_delta: f64,
    /// Settling tolerance on `|e|`, rad: the settling time is the last time `|e| > settle_tol_rad`.
    /// Default 0.01.
    pub settle_tol_rad: f64,
    /// Sample interval of written trajectories, s (default 0.1).
    pub sample_interval_s: f64,
    /// Elastic modes of the modal kernel scheme (the rigid mode comes on top). `None` (default):
    /// chosen per batch from the truncation target `scheme::modal::MODE_TRUNCATION_TARGET`.
    pub modes: Option<usize>,
    /// Local error tolerance of the truth tier's error-controlled steps (relative to the state's
    /// scale; see `truth::integrate`). Default [`DEFAULT_TRUTH_TOL`].
    pub truth_tol: f64,
}

/// Default local error tolerance of the truth tier (see `truth::integrate`).
pub const DEFAULT_TRUTH_TOL: f64 = 1e-9;

impl Default for Numerics {
    fn default() -> Self {
        Self {
            scheme: KernelScheme::Modal,
            elements: 16,
            dt: None,
            horizon_s: 200.0,
            clamp_delta: 1e-6,
            settle_tol_rad: 0.01,
            sample_interval_s: 0.1,
            modes: None,
            truth_tol: DEFAULT_TRUTH_TOL,
        }
    }
}

impl Numerics {
    /// The kernel discretisation asked for, in words: `modal, automatic modes` / `modal, 4 modes` /
    /// `fd, N = 16`.
    pub fn kernel_description(&self) -> String {
        match (self.scheme, self.modes) {
            (KernelScheme::Modal, None) => "modal, automatic modes".into(),
            (KernelScheme::Modal, Some(m)) => format!("modal, {m} elastic modes"),
            (KernelScheme::Fd, _) => format!("fd, N = {}", self.elements),
        }
    }

    /// Valid settings: `elements` in 2..=64, a horizon up to [`MAX_HORIZON_S`], and every other
    /// field within its range (named in the error).
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            "numerics.elements",
            self.elements as f64,
            (2..=64).contains(&self.elements),
            "must be an integer in 2..=64",
        )?;
        positive("numerics.horizon_s", self.horizon_s)?;
        within("numerics.horizon_s", self.horizon_s, 0.0, MAX_HORIZON_S)?;
        if let Some(dt) = self.dt {
            positive("numerics.dt", dt)?;
            check(
                "numerics.dt",
                dt,
                dt <= self.horizon_s,
                "must not exceed numerics.horizon_s",
            )?;
        }
        check(
            "numerics.clamp_delta",
            self.clamp_delta,
            self.clamp_delta > 0.0 && self.clamp_delta < 0.5,
            "must be in (0, 0.5)",
        )?;
        positive("numerics.settle_tol_rad", self.settle_tol_rad)?;
        positive("numerics.sample_interval_s", self.sample_interval_s)?;
        if let Some(m) = self.modes {
            check(
                "numerics.modes",
                m as f64,
                (1..=MAX_MODES).contains(&m),
                "must be an integer in 1..=12",
            )?;
        }
        check(
            "numerics.truth_tol",
            self.truth_tol,
            (MIN_TRUTH_TOL..=1e-2).contains(&self.truth_tol),
            "must be in [1e-13, 1e-2] (below 1e-13 the error estimate is f64 round-off and the sub-steps shrink without end)",
        )?;
        Ok(())
    }
}

/// Everything that defines one simulation instance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Instance {
    /// The hub and beams.
    pub plant: Plant,
    /// The prescribed performance envelope and the set point theta_d.
    pub envelope: Envelope,
    /// The control law and its gains.
    pub law: Law,
    /// Sensor noise and torque delay (the UND runs; default none).
    pub und: Und,
    /// Actuator limits (default none).
    pub act: Actuator,
    /// The controller's implementation (default continuous).
    pub control: Control,
}

impl Instance {
    /// One of the paper's eight runs: `case` 1 or 2, `law` a [`LawKind`]'s name (`ppc` or
    /// `pid`), with or without UND.
    pub fn paper(case: u32, law: &str, und: bool) -> Option<Self> {
        Self::paper_law(case, law.parse().ok()?, und)
    }

    /// [`Instance::paper`] for a law given by its kind.
    pub fn paper_law(case: u32, law: LawKind, und: bool) -> Option<Self> {
        Some(Self {
            plant: if und { Plant::und() } else { Plant::table1() },
            envelope: Envelope::default(),
            law: law.preset(case)?,
            und: if und { Und::paper() } else { Und::default() },
            act: Actuator::default(),
            control: Control::default(),
        })
    }

    /// Valid instances: plant, envelope, law and UND each valid.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.plant.validate()?;
        self.envelope.validate()?;
        self.law.validate()?;
        self.und.validate()?;
        self.act.validate()?;
        self.control.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid() {
        for case in [1, 2] {
            for law in LawKind::ALL {
                for und in [false, true] {
                    Instance::paper_law(case, law, und)
                        .unwrap()
                        .validate()
                        .unwrap();
                }
            }
        }
        Numerics::default().validate().unwrap();
    }

    /// The rate sensor's parameters: a negative std and values beyond [`MAX_RATE_RAD_S`] are
    /// refused, naming the field; a negative bias within the bound is fine.
    #[test]
    fn rate_bias_and_noise_are_validated() {
        let mut und = Und {
            rate_bias: -0.05,
            rate_noise_std: 0.01,
            ..Und::default()
        };
        und.validate().unwrap();
        assert!(und.rate_sensing() && !Und::default().rate_sensing());
        for (bias, std, field) in [
            (0.0, -1e-6, "und.rate_noise_std"),
            (0.0, 0.2, "und.rate_noise_std"),
            (0.11, 0.0, "und.rate_bias"),
            (-0.11, 0.0, "und.rate_bias"),
            (f64::NAN, 0.0, "und.rate_bias"),
        ] {
            und.rate_bias = bias;
            und.rate_noise_std = std;
            assert_eq!(und.validate().unwrap_err().field, field, "{bias} {std}");
        }
        let e = Und {
            rate_bias: 0.5,
            ..Und::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid parameter `und.rate_bias` = 0.5: must be in [-0.1, 0.1]"
        );
    }

    #[test]
    fn law_kinds_parse_their_names_and_name_the_others_when_unknown() {
        for k in LawKind::ALL {
            assert_eq!(k.name().parse::<LawKind>(), Ok(k));
            assert_eq!(k.preset(1).unwrap().kind(), k);
        }
        assert_eq!(LawKind::expected(), "\"ppc\" or \"pid\"");
        assert_eq!(
            "lqr".parse::<LawKind>().unwrap_err().0,
            "expected \"ppc\" or \"pid\", found \"lqr\""
        );
    }

    /// [`LawKind::random`] is `rng.chance(0.5)` draw for draw (the instance families' draws).
    #[test]
    fn a_random_law_kind_is_one_chance_draw() {
        let (mut a, mut b) = (
            crate::sampling::SplitMix64::new(7),
            crate::sampling::SplitMix64::new(7),
        );
        for _ in 0..1000 {
            let k = LawKind::random(&mut a);
            let ppc = b.chance(0.5);
            assert_eq!(k == LawKind::Ppc, ppc);
        }
    }
}
