//! `flexsweep modes`: natural frequencies of the uncontrolled system, analytic beside FEM.

use flexsweep::params::Plant;
use flexsweep::truth::modes_table;

#[derive(clap::Args)]
pub struct ModesArgs {
    /// Plant preset: `table1` (the paper's nominal plant) or `und` (its "true" plant).
    #[arg(long, default_value = "table1")]
    plant: String,
    /// One flag per plant parameter of the registry (`--l`, `--ei`, ...).
    #[command(flatten)]
    plant_overrides: super::cli::PlantOverrides,
    /// Number of flexible modes.
    #[arg(long, default_value_t = 5)]
    count: usize,
    /// Hermite elements of the FEM model (default: enough for 1e-6 relative on the listed modes).
    #[arg(long)]
    elements: Option<usize>,
    /// Print CSV (header `mode,analytic_rad_s,fem_rad_s,rel_error,analytic_hz`) instead of a table.
    #[arg(long)]
    csv: bool,
}

pub fn cmd_modes(a: ModesArgs) -> super::CmdResult {
    let plant = Plant::preset(&a.plant).ok_or_else(|| {
        format!(
            "unknown plant preset `{}` (expected `table1` or `und`)",
            a.plant
        )
    })?;
    let mut inst = flexsweep::params::Instance {
        plant,
        ..Default::default()
    };
    a.plant_overrides.apply(&mut inst)?;
    let plant = inst.plant;
    plant.validate().map_err(|e| e.to_string())?;
    if a.count == 0 || a.count > 40 {
        return Err(format!("--count {} must be in 1..=40", a.count).into());
    }
    // Hermite FEM converges at O(h^4) in (beta h): 73 elements put mode 5 of Table 1 below 1e-6
    // (tests/frequencies.rs), and beta_k grows linearly with k, so 15 elements per mode.
    let elements = a.elements.unwrap_or((15 * a.count).max(16));
    // The dense FEM eigenproblem is O(elements^3) in time and O(elements^2) in memory.
    if !(1..=2000).contains(&elements) {
        return Err(format!("--elements {elements} must be in 1..=2000").into());
    }
    let rows = modes_table(&plant, a.count, elements);
    if a.csv {
        outln!("mode,analytic_rad_s,fem_rad_s,rel_error,analytic_hz");
        for r in &rows {
            outln!(
                "{},{:.12e},{:.12e},{:.3e},{:.12e}",
                r.mode,
                r.analytic_rad_s,
                r.fem_rad_s,
                r.rel_error,
                r.analytic_rad_s / std::f64::consts::TAU
            );
        }
    } else {
        outln!(
            "plant: l = {} m, r = {} m, EI = {} N m^2, rho_m = {} kg/m, Ih = {} kg m^2; FEM: {} Hermite elements",
            plant.l, plant.r, plant.ei, plant.rho_m, plant.ih, elements
        );
        outln!(
            "{:>4}  {:>18}  {:>18}  {:>10}  {:>12}",
            "mode",
            "analytic rad/s",
            "FEM rad/s",
            "rel error",
            "analytic Hz"
        );
        for r in &rows {
            outln!(
                "{:>4}  {:>18.10}  {:>18.10}  {:>10.2e}  {:>12.6}",
                r.mode,
                r.analytic_rad_s,
                r.fem_rad_s,
                r.rel_error,
                r.analytic_rad_s / std::f64::consts::TAU
            );
        }
    }
    Ok(())
}
