//! Command-line building blocks shared by the commands: how an instance is described on the
//! command line (a preset plus explicit overrides, each named like its field).

mod overrides;

pub use overrides::{ParamOverrides, PlantOverrides};

use clap::Args;
use flexsweep::error::{Error, Result};
use flexsweep::params::{Instance, LawKind, Numerics, Plant};

/// `--law`'s parser: one of [`LawKind::ALL`] by name (listed in `--help`).
fn law_parser() -> impl clap::builder::TypedValueParser<Value = LawKind> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(LawKind::ALL.map(LawKind::name)).map(|name| {
        name.parse::<LawKind>()
            .expect("the possible values are LawKind::ALL's names")
    })
}

/// One instance: the paper's case and law, optionally UND, then any field overridden.
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Instance preset")]
pub struct InstanceArgs {
    /// The paper's gain case (Table: case 1 or 2; default 1).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=2))]
    pub case: Option<u32>,
    /// Control law: `ppc` (default: the proposed boundary controller) or `pid` (torque-only
    /// baseline).
    #[arg(long, value_parser = law_parser())]
    pub law: Option<LawKind>,
    /// The paper's UND run: "true" plant (l = 6 m, EI = 144 N m^2, Ih = 320 kg m^2), angle noise
    /// 0.001 sin(0.1 t) rad and 0.1 s torque delay.
    #[arg(long)]
    pub und: bool,
    /// Plant preset: `table1` or `und` (default: `und` with --und, else `table1`).
    #[arg(long)]
    pub plant: Option<String>,
    /// One flag per numeric and integer parameter of the registry (`--l`, `--k1`, `--seed`, ...).
    #[command(flatten)]
    pub overrides: ParamOverrides,
}

/// Numerical settings on the command line.
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Numerics")]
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
        let (case, law) = (self.case.unwrap_or(1), self.law.unwrap_or_default());
        let mut inst = Instance::paper_law(case, law, self.und)
            .ok_or_else(|| Error::Invalid(format!("no preset for case {case} law {law}")))?;
        if let Some(name) = &self.plant {
            inst.plant = Plant::preset(name).ok_or_else(|| Error::Unknown {
                what: "plant preset",
                value: name.clone(),
                expected: "`table1` or `und`",
            })?;
        }
        self.overrides.apply(&mut inst)?;
        inst.validate()?;
        Ok(inst)
    }

    /// The preset flags given (`--case`, `--law`, `--und`, `--plant`): they choose a whole
    /// instance, which `simulate --from` takes from the sweep instead.
    pub fn presets_given(&self) -> Vec<&'static str> {
        [
            ("--case", self.case.is_some()),
            ("--law", self.law.is_some()),
            ("--und", self.und),
            ("--plant", self.plant.is_some()),
        ]
        .into_iter()
        .filter_map(|(flag, given)| given.then_some(flag))
        .collect()
    }
}

impl NumericsArgs {
    /// (numerics, truth elements), validated.
    pub fn numerics(&self) -> Result<(Numerics, usize)> {
        let mut n = Numerics::default();
        self.apply(&mut n)?;
        n.validate()?;
        Ok((n, self.truth_elements()?))
    }

    /// Hermite elements of the truth tier: --truth-elements, else the default, checked.
    pub fn truth_elements(&self) -> Result<usize> {
        let te = self
            .truth_elements
            .unwrap_or(flexsweep::truth::TRUTH_ELEMENTS);
        if !(1..=64).contains(&te) {
            return Err(Error::Invalid(format!(
                "invalid parameter `numerics.truth_elements` = {te}: must be an integer in 1..=64"
            )));
        }
        Ok(te)
    }

    /// Sets the fields given on `n` (not validated: the caller validates the result).
    pub fn apply(&self, n: &mut Numerics) -> Result<()> {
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
            n.scheme = flexsweep::params::KernelScheme::parse(v).ok_or_else(|| Error::Unknown {
                what: "scheme",
                value: v.clone(),
                expected: "modal or fd",
            })?;
        }
        if let Some(v) = self.modes {
            n.modes = Some(v);
        }
        if let Some(v) = self.truth_tol {
            n.truth_tol = v;
        }
        Ok(())
    }
}
