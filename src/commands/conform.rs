//! `flexsweep conform`: random instances on the GPU and on the CPU mirror, compared.

#[derive(clap::Args)]
pub struct ConformArgs {
    /// Number of random instances.
    #[arg(long, default_value_t = 512)]
    instances: usize,
    /// Seed of the instance draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Precision(s) to check.
    #[arg(long, default_value = "both", value_parser = ["f64", "f32", "both"])]
    precision: String,
    /// Simulated time per instance, s.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    horizon: f64,
    /// Kernel scheme(s) to check: `modal` (the default kernel), `fd`, or `both`.
    #[arg(long, default_value = "modal", value_parser = ["modal", "fd", "both"])]
    scheme: String,
}

/// A horizon of 0, below 0 or NaN compares no run at all: an input error, not a PASS or a FAIL.
fn check_horizon(horizon_s: f64) -> Result<(), String> {
    let max = flexsweep::params::MAX_HORIZON_S;
    if horizon_s > 0.0 && horizon_s <= max {
        return Ok(());
    }
    Err(format!(
        "--horizon {horizon_s}: must be a finite number of seconds > 0 and <= {max:e}"
    ))
}

pub fn cmd_conform(a: ConformArgs) -> super::CmdResult {
    use flexsweep::engine::{Backend, Precision};
    if a.instances == 0 {
        return Err("--instances must be at least 1".into());
    }
    check_horizon(a.horizon)?;
    let schemes = match a.scheme.as_str() {
        "both" => vec![
            flexsweep::params::KernelScheme::Modal,
            flexsweep::params::KernelScheme::Fd,
        ],
        s => vec![flexsweep::params::KernelScheme::parse(s).expect("clap checked the value")],
    };
    for &scheme in &schemes {
        flexsweep::conform::refuse_beyond_memory(a.instances, scheme, a.horizon)?;
    }
    let (gpu, _) =
        Backend::open("gpu").map_err(|e| format!("conformance needs a GPU adapter: {e}"))?;
    let precisions = match a.precision.as_str() {
        "both" => vec![Precision::F64, Precision::F32],
        p => vec![Precision::parse(p)?],
    };
    let mut summary = Vec::new();
    let mut all_pass = true;
    for (scheme, p) in schemes
        .iter()
        .flat_map(|&s| precisions.iter().map(move |&p| (s, p)))
    {
        if !gpu.supports(p) {
            outln!(
                "precision {}: skipped, {} has no SHADER_F64",
                p.name(),
                gpu.describe()
            );
            summary.push(format!("{}: not supported by the adapter", p.name()));
            all_pass = false;
            continue;
        }
        let r = flexsweep::conform::run_conformance(
            &gpu,
            scheme,
            a.instances,
            a.seed,
            p,
            a.horizon,
            &super::STDERR,
        )?;
        out!("{}", flexsweep::conform::format_report(&r, &gpu.describe()));
        let total: usize = r.quantities.iter().map(|q| q.compared).sum();
        summary.push(format!(
            "{} {}: {} of {} comparisons out of tolerance",
            scheme.name(),
            p.name(),
            r.failures(),
            total
        ));
        all_pass &= r.passed();
    }
    outln!(
        "conformance: {} ({} instances, seed {}; {})",
        if all_pass { "PASS" } else { "FAIL" },
        a.instances,
        a.seed,
        summary.join("; ")
    );
    if all_pass {
        Ok(())
    } else {
        std::process::exit(1);
    }
}
