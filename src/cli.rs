//! Command-line building blocks shared by the commands: how an instance is described on the
//! command line (a preset plus explicit overrides, each named like its field).

use crate::error::{Error, Result};
use crate::params::{Instance, Law, Numerics, Plant, PidGains, PpcGains};
use clap::Args;

/// One instance: the paper's case and law, optionally UND, then any field overridden.
#[derive(Debug, Clone, Args)]
pub struct InstanceArgs {
    /// The paper's gain case (Table: case 1 or 2).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=2))]
    pub case: u32,
    /// Control law: `ppc` (the proposed boundary controller) or `pid` (torque-only baseline).
    #[arg(long, default_value = "ppc", value_parser = ["ppc", "pid"])]
    pub law: String,
    /// The paper's UND run: "true" plant (l = 6 m, EI = 144 N m^2, Ih = 320 kg m^2), angle noise
    /// 0.001 sin(0.1 t) rad and 0.1 s torque delay.
    #[arg(long)]
    pub und: bool,
    /// Plant preset: `table1` or `und` (default: `und` with --und, else `table1`).
    #[arg(long)]
    pub plant: Option<String>,
    /// Beam length l, m.
    #[arg(long, allow_negative_numbers = true)]
    pub l: Option<f64>,
    /// Hub radius r, m.
    #[arg(long, allow_negative_numbers = true)]
    pub r: Option<f64>,
    /// Flexural rigidity EI, N m^2.
    #[arg(long, allow_negative_numbers = true)]
    pub ei: Option<f64>,
    /// Beam mass per length rho_m, kg/m.
    #[arg(long, allow_negative_numbers = true)]
    pub rho_m: Option<f64>,
    /// Hub inertia Ih, kg m^2.
    #[arg(long, allow_negative_numbers = true)]
    pub ih: Option<f64>,
    /// Envelope rho_0, rad (default 0.6).
    #[arg(long, allow_negative_numbers = true)]
    pub rho_0: Option<f64>,
    /// Envelope rho_inf, rad (default 0.02).
    #[arg(long, allow_negative_numbers = true)]
    pub rho_inf: Option<f64>,
    /// Envelope decay rate beta, 1/s (default 0.05).
    #[arg(long, allow_negative_numbers = true)]
    pub beta: Option<f64>,
    /// Desired angle theta_d, rad (default 0.5).
    #[arg(long, allow_negative_numbers = true)]
    pub theta_d: Option<f64>,
    /// Proposed law gains (override the case's).
    #[arg(long, allow_negative_numbers = true)]
    pub k1: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    pub k2: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    pub k3: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    pub k4: Option<f64>,
    /// PID gains (override the case's).
    #[arg(long, allow_negative_numbers = true)]
    pub kp: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    pub kd: Option<f64>,
    #[arg(long, allow_negative_numbers = true)]
    pub ki: Option<f64>,
    /// Angle noise sine amplitude, rad.
    #[arg(long, allow_negative_numbers = true)]
    pub noise_sine_amp: Option<f64>,
    /// Angle noise sine frequency, rad/s.
    #[arg(long, allow_negative_numbers = true)]
    pub noise_sine_freq: Option<f64>,
    /// Seeded random angle noise: standard deviation, rad (0: off).
    #[arg(long, allow_negative_numbers = true)]
    pub noise_random_std: Option<f64>,
    /// Seeded random angle noise: knot spacing, s (default 0.1).
    #[arg(long, allow_negative_numbers = true)]
    pub noise_random_interval_s: Option<f64>,
    /// Seed of the random noise (default 1).
    #[arg(long)]
    pub seed: Option<u32>,
    /// Hub torque delay, s.
    #[arg(long, allow_negative_numbers = true)]
    pub torque_delay_s: Option<f64>,
}

/// Numerical settings on the command line.
#[derive(Debug, Clone, Args)]
pub struct NumericsArgs {
    /// FD intervals of the kernel tier's `fd` scheme (default 16); the truth tier uses
    /// --truth-elements Hermite elements.
    #[arg(long)]
    pub elements: Option<usize>,
    /// Hermite elements of the truth tier (default 8).
    #[arg(long)]
    pub truth_elements: Option<usize>,
    /// Time step, s (default: automatic and stability-safe).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Simulated time, s (default 200).
    #[arg(long, allow_negative_numbers = true)]
    pub horizon: Option<f64>,
    /// Settling tolerance on |e|, rad (default 0.01).
    #[arg(long, allow_negative_numbers = true)]
    pub settle_tol: Option<f64>,
    /// Barrier clamp delta: e/rho is clamped to +-(1 - delta) (default 1e-6).
    #[arg(long, allow_negative_numbers = true)]
    pub clamp_delta: Option<f64>,
    /// Trajectory sample interval, s (default 0.1).
    #[arg(long, allow_negative_numbers = true)]
    pub sample_interval: Option<f64>,
    /// Kernel-tier scheme: `modal` (default: exact modal propagation, implicit barrier) or `fd`
    /// (finite differences + Verlet, an independent second check).
    #[arg(long, value_parser = ["modal", "fd"])]
    pub scheme: Option<String>,
    /// Elastic modes of the modal kernel (default: automatic from the truncation target).
    #[arg(long)]
    pub modes: Option<usize>,
    /// Local error tolerance of the truth tier's error-controlled steps (default 1e-9).
    #[arg(long, allow_negative_numbers = true)]
    pub truth_tol: Option<f64>,
}

impl InstanceArgs {
    /// The instance these arguments describe, validated.
    pub fn instance(&self) -> Result<Instance> {
        let mut inst = Instance::paper(self.case, &self.law, self.und)
            .ok_or_else(|| Error::Invalid(format!("no preset for case {} law {}", self.case, self.law)))?;
        if let Some(name) = &self.plant {
            inst.plant = Plant::preset(name)
                .ok_or_else(|| Error::Unknown { what: "plant preset", value: name.clone(), expected: "`table1` or `und`" })?;
        }
        let p = &mut inst.plant;
        for (dst, src) in [(&mut p.l, self.l), (&mut p.r, self.r), (&mut p.ei, self.ei), (&mut p.rho_m, self.rho_m), (&mut p.ih, self.ih)] {
            if let Some(v) = src {
                *dst = v;
            }
        }
        let e = &mut inst.envelope;
        for (dst, src) in [(&mut e.rho_0, self.rho_0), (&mut e.rho_inf, self.rho_inf), (&mut e.beta, self.beta), (&mut e.theta_d, self.theta_d)] {
            if let Some(v) = src {
                *dst = v;
            }
        }
        match &mut inst.law {
            Law::Ppc(PpcGains { k1, k2, k3, k4 }) => {
                for (dst, src) in [(k1, self.k1), (k2, self.k2), (k3, self.k3), (k4, self.k4)] {
                    if let Some(v) = src {
                        *dst = v;
                    }
                }
                if self.kp.is_some() || self.kd.is_some() || self.ki.is_some() {
                    return Err(Error::Invalid("--kp/--kd/--ki are PID gains; use them with --law pid".into()));
                }
            }
            Law::Pid(PidGains { kp, kd, ki }) => {
                for (dst, src) in [(kp, self.kp), (kd, self.kd), (ki, self.ki)] {
                    if let Some(v) = src {
                        *dst = v;
                    }
                }
                if self.k1.is_some() || self.k2.is_some() || self.k3.is_some() || self.k4.is_some() {
                    return Err(Error::Invalid("--k1..--k4 are gains of the proposed law; use them with --law ppc".into()));
                }
            }
        }
        let n = &mut inst.und.noise;
        for (dst, src) in [
            (&mut n.sine_amp, self.noise_sine_amp),
            (&mut n.sine_freq, self.noise_sine_freq),
            (&mut n.random_std, self.noise_random_std),
            (&mut n.random_interval_s, self.noise_random_interval_s),
        ] {
            if let Some(v) = src {
                *dst = v;
            }
        }
        if let Some(s) = self.seed {
            n.seed = s;
        }
        if let Some(d) = self.torque_delay_s {
            inst.und.torque_delay_s = d;
        }
        inst.validate()?;
        Ok(inst)
    }
}

impl NumericsArgs {
    /// (numerics, truth elements), validated.
    pub fn numerics(&self) -> Result<(Numerics, usize)> {
        let mut n = Numerics::default();
        if let Some(v) = self.elements {
            n.elements = v;
        }
        n.dt = self.dt.or(n.dt);
        if let Some(v) = self.horizon {
            n.horizon_s = v;
        }
        if let Some(v) = self.settle_tol {
            n.settle_tol_rad = v;
        }
        if let Some(v) = self.clamp_delta {
            n.clamp_delta = v;
        }
        if let Some(v) = self.sample_interval {
            n.sample_interval_s = v;
        }
        if let Some(v) = &self.scheme {
            n.scheme = crate::params::KernelScheme::parse(v).ok_or_else(|| Error::Unknown { what: "scheme", value: v.clone(), expected: "modal or fd" })?;
        }
        if let Some(v) = self.modes {
            n.modes = Some(v);
        }
        if let Some(v) = self.truth_tol {
            n.truth_tol = v;
        }
        n.validate()?;
        let te = self.truth_elements.unwrap_or(crate::truth::TRUTH_ELEMENTS);
        if !(1..=64).contains(&te) {
            return Err(Error::Invalid(format!("invalid parameter `numerics.truth_elements` = {te}: must be an integer in 1..=64")));
        }
        Ok((n, te))
    }
}
