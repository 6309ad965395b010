//! `flexsweep simulate`: one run of one instance (or, with --from, one instance of a sweep re-run).

use super::cli::{InstanceArgs, NumericsArgs};
use super::plot::{cmd_plot, PlotArgs};
use super::BackendArgs;
use flexsweep::output::{metrics_csv, trajectory_csv, write_atomic};
use flexsweep::truth::{simulate_truth, TruthOptions, TruthRun};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    instance: InstanceArgs,
    #[command(flatten)]
    numerics: NumericsArgs,
    /// `truth`: Hermite FEM + error-controlled RK4 (f64, CPU), the converged reference. `kernel`:
    /// the sweep kernels' scheme (`--scheme modal`, the default: exact modal propagation; `fd`:
    /// finite differences + velocity Verlet) on the chosen backend.
    #[arg(long, default_value = "truth", value_parser = ["truth", "kernel"], help_heading = "Backend")]
    tier: String,
    #[command(flatten)]
    exec: BackendArgs,
    /// Re-run one instance of a sweep's results folder DIR: its parameters from DIR/sweep.toml,
    /// the sweep's numerics and (kernel tier) step and mode count, the run's backend and precision
    /// from DIR/plan.txt unless --backend/--precision say otherwise. The kernel tier then
    /// reproduces the instance's row of DIR/metrics.csv, and says whether it does. Parameter and
    /// numerics flags (--torque-delay-s 0.3, --k1 25, --horizon 60, ...) make it a what-if: the
    /// values they change are listed, and the run is not a reproduction of the row. The preset
    /// flags (--case, --law, --und, --plant) are refused with it.
    #[arg(
        long,
        requires = "instance_id",
        value_name = "DIR",
        help_heading = "Re-run an instance of a sweep"
    )]
    from: Option<PathBuf>,
    /// The instance to re-run with --from (the `instance` column of DIR/metrics.csv).
    #[arg(
        long = "instance",
        requires = "from",
        value_name = "ID",
        help_heading = "Re-run an instance of a sweep"
    )]
    instance_id: Option<usize>,
    /// Output folder (created).
    #[arg(long, help_heading = "Output")]
    out: PathBuf,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long, help_heading = "Output")]
    overwrite: bool,
    /// Draw the run's trajectory figure into DIR/plots (as `flexsweep plot DIR`); --from always
    /// draws it.
    #[arg(long, help_heading = "Figures")]
    plot: bool,
    #[command(flatten)]
    figures: super::FigureArgs,
}

pub fn cmd_simulate(a: SimulateArgs) -> super::CmdResult {
    a.figures.apply();
    if let Some(dir) = &a.from {
        return cmd_simulate_from(
            &a,
            dir,
            a.instance_id.expect("clap requires --instance with --from"),
        );
    }
    let inst = a.instance.instance()?;
    let (numerics, truth_elements) = a.numerics.numerics()?;
    let claim = flexsweep::output::claim_out_dir(&a.out, "simulate", a.overwrite)?;
    let start = std::time::Instant::now();
    let (metrics, trajectory, context) = match a.tier.as_str() {
        "truth" => {
            let opts = TruthOptions {
                elements: truth_elements,
                ..Default::default()
            };
            let run = simulate_truth(&inst, &numerics, &opts, 0).map_err(|e| e.to_string())?;
            let ctx = truth_context(&run);
            (run.metrics, run.trajectory, ctx)
        }
        _ => flexsweep::engine::simulate_kernel_observed(
            &inst,
            &numerics,
            &a.exec.backend(),
            a.exec.precision()?.name(),
            &super::STDERR,
        )?,
    };
    let dir = &a.out;
    // The instance's parameters too (the columns of a sweep's metrics.csv), so the folder says
    // what ran and `plot` can title its figure.
    let mut context = context;
    context.extend(
        flexsweep::sweep::keys::column_names()
            .into_iter()
            .zip(flexsweep::sweep::keys::columns(&inst)),
    );
    clear_earlier_run(dir, claim.ours)?;
    write_named(&dir.join("trajectory.csv"), &trajectory_csv(&trajectory))?;
    write_named(&dir.join("metrics.csv"), &metrics_csv(&metrics, &context))?;
    let m = &metrics;
    outln!(
        "{} law, {} tier ({}): {:.2} s wall",
        inst.law.name(),
        a.tier,
        context
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" "),
        start.elapsed().as_secs_f64()
    );
    outln!(
        "  max |e|/rho = {}  first violation: {}  settling time = {:.2} s  e(T) = {:.3e} rad",
        flexsweep::metrics::registry::fixed_below_one(m.max_e_over_rho, 4),
        m.first_violation_s
            .map(|t| format!("{t:.3} s"))
            .unwrap_or_else(|| "none".into()),
        m.settling_time_s,
        m.e_final_rad
    );
    outln!(
        "  tip w(l) in [{:.4e}, {:.4e}] m, residual {:.3e} m; max |tau| = {:.3} N m, max |f| = {:.4} N; clamped steps {}; diverged {}",
        m.tip_min_m, m.tip_max_m, m.tip_residual_m, m.tau_max_nm, m.f_max_n, m.clamped_steps, m.diverged
    );
    outln!(
        "  wrote {} and {}",
        dir.join("trajectory.csv").display(),
        dir.join("metrics.csv").display()
    );
    if a.plot {
        plot_run(&a)?;
    }
    Ok(())
}

/// The columns of `metrics.csv` that say how a truth-tier run ran (the same for every
/// `simulate`, with or without --from).
fn truth_context(run: &TruthRun) -> Vec<(&'static str, String)> {
    vec![
        ("tier", "truth".to_string()),
        ("backend", "cpu".to_string()),
        (
            "precision",
            flexsweep::engine::Precision::F64.name().to_string(),
        ),
        ("elements", run.elements.to_string()),
        ("dt_s", format!("{:e}", run.dt)),
        ("steps", run.steps.to_string()),
        ("truth_tol", format!("{:e}", run.tol)),
        ("substeps", run.substeps.to_string()),
        ("min_substep_s", format!("{:e}", run.min_substep)),
    ]
}

/// The trajectory figure of the run just written to `--out`, into `--out/plots`.
fn plot_run(a: &SimulateArgs) -> super::CmdResult {
    cmd_plot(PlotArgs {
        dir: a.out.clone(),
        out: None,
        metric: "max_e_over_rho".into(),
        max_trajectories: 1,
        overwrite: a.overwrite,
        figures: Default::default(),
    })
}

/// `simulate --from DIR --instance ID`: one instance of a sweep's results, re-run exactly, or
/// with parameter and numerics flags a what-if of it.
pub fn cmd_simulate_from(a: &SimulateArgs, dir: &std::path::Path, id: usize) -> super::CmdResult {
    use flexsweep::sweep::keys;
    let from = FromRun::load(a, dir, id)?;
    let claim = flexsweep::output::claim_out_dir(&a.out, "simulate", a.overwrite)?;
    let start = std::time::Instant::now();
    let mut context: Vec<(&str, String)> = vec![
        ("from", dir.display().to_string()),
        ("from_instance", id.to_string()),
        ("what_if", from.changes.join("; ")),
    ];
    let (metrics, trajectory) = if a.tier == "truth" {
        let opts = TruthOptions {
            elements: a.numerics.truth_elements()?,
            ..Default::default()
        };
        let run = simulate_truth(&from.inst, &from.numerics, &opts, id as u32)
            .map_err(|e| e.to_string())?;
        context.extend(truth_context(&run));
        (run.metrics, run.trajectory)
    } else {
        from.run_kernel(a, id, &mut context)?
    };
    for (k, v) in keys::column_names()
        .into_iter()
        .zip(keys::columns(&from.inst))
    {
        context.push((k, v));
    }
    clear_earlier_run(&a.out, claim.ours)?;
    write_named(&a.out.join("trajectory.csv"), &trajectory_csv(&trajectory))?;
    write_named(&a.out.join("metrics.csv"), &metrics_csv(&metrics, &context))?;
    outln!(
        "instance {id} of {} ({} tier): {:.2} s wall; wrote {}",
        dir.display(),
        a.tier,
        start.elapsed().as_secs_f64(),
        a.out.display()
    );
    let changes = &from.changes;
    if changes.is_empty() {
        compare_with_row(a, dir, id, &metrics)?;
    } else {
        outln!(
            "  what-if: {} value{} changed from the sweep's instance: {}",
            changes.len(),
            if changes.len() == 1 { "" } else { "s" },
            changes.join("; ")
        );
        outln!("  (not a reproduction of the sweep's row: its metrics are this run's own)");
    }
    plot_run(a)
}

/// A kernel-tier run of one instance: its metrics and its trajectory samples.
type KernelRun = (flexsweep::metrics::Metrics, Vec<[f64; 8]>);

/// What `simulate --from` re-runs: the sweep, its instance and numerics with the flags'
/// changes applied, those changes in words, and the sweep run's `plan.txt` (empty if absent).
struct FromRun {
    spec: flexsweep::sweep::SweepSpec,
    inst: flexsweep::params::Instance,
    numerics: flexsweep::params::Numerics,
    changes: Vec<String>,
    plan: String,
}

impl FromRun {
    /// Loads instance `id` of the sweep in `dir` and applies the flags of `a`; refuses, before
    /// `--out` is claimed, what cannot run: preset flags, an unknown id, a plan that changed, an
    /// `--out` inside `dir`, an unreadable `metrics.csv`.
    fn load(
        a: &SimulateArgs,
        dir: &std::path::Path,
        id: usize,
    ) -> Result<Self, Box<dyn std::error::Error>> {
        let presets = a.instance.presets_given();
        if !presets.is_empty() {
            return Err(format!(
                "{} with --from: the instance is the sweep's; change its values with parameter flags (--k1, --torque-delay-s, ...) instead",
                presets.join(", ")
            )
            .into());
        }
        let spec = flexsweep::sweep::load(&dir.join("sweep.toml")).map_err(|e| e.to_string())?;
        if id >= spec.len() {
            return Err(format!(
                "--instance {id}: {} has instances 0..{}",
                dir.join("sweep.toml").display(),
                spec.len()
            )
            .into());
        }
        let swept = spec.instance(id);
        let mut inst = swept;
        a.instance.overrides.apply(&mut inst)?;
        inst.validate()?;
        let mut numerics = spec.numerics;
        a.numerics.apply(&mut numerics)?;
        numerics.validate()?;
        let changes = what_if_changes(&swept, &inst, &spec.numerics, &numerics);
        flexsweep::sweep::check_plan(dir, &spec)?;
        flexsweep::output::refuse_out_into_input(&a.out, dir, "the --from results folder")?;
        let plan =
            flexsweep::input::read_regular_to_string(&dir.join("plan.txt")).unwrap_or_default();
        // The row compared with at the end must be readable: a FIFO is refused before --out is claimed.
        let sweep_metrics = dir.join("metrics.csv");
        flexsweep::input::require_regular(&sweep_metrics)
            .map_err(|e| format!("cannot read {}: {e}", sweep_metrics.display()))?;
        Ok(FromRun {
            spec,
            inst,
            numerics,
            changes,
            plan,
        })
    }

    /// The value of `key` in the sweep run's `plan.txt` (a line `key value`).
    fn planned(&self, key: &str) -> Option<String> {
        self.plan
            .lines()
            .find_map(|l| l.strip_prefix(key).map(|v| v.trim().to_string()))
    }

    /// The kernel-tier run: the sweep's own step and mode count (planned over all its
    /// instances; re-planned for a what-if), its noise key, and its backend and precision unless
    /// the flags say otherwise; what ran goes into `context`.
    fn run_kernel(
        &self,
        a: &SimulateArgs,
        id: usize,
        context: &mut Vec<(&str, String)>,
    ) -> Result<KernelRun, Box<dyn std::error::Error>> {
        use flexsweep::engine::{Backend, Precision};
        let backend = a
            .exec
            .backend
            .clone()
            .or_else(|| self.planned("backend "))
            .unwrap_or_else(|| "auto".into());
        let precision = match &a.exec.precision {
            Some(p) => Precision::parse(p)?,
            None => self
                .planned("precision ")
                .map_or(Ok(Precision::F64), |p| Precision::parse(&p))?,
        };
        let setup = if self.changes.is_empty() {
            self.spec.setup
        } else {
            what_if_setup(&self.spec, &self.inst, &self.numerics)?
        };
        let batch = flexsweep::scheme::prepare_rows(
            &[(id as u32, self.inst)],
            &setup,
            &self.numerics,
            &[0],
        );
        let be = Backend::open_for(&backend, precision, false, &super::STDERR)?;
        let r = be.run_observed(&batch, precision, &|_| {}, &super::STDERR)?;
        context.extend([
            ("tier", "kernel".to_string()),
            ("backend", be.name().to_string()),
            ("precision", precision.name().to_string()),
        ]);
        context.extend(setup.discretisation_columns());
        context.extend([
            ("dt_s", format!("{:e}", setup.dt)),
            ("steps", setup.steps.to_string()),
        ]);
        Ok((
            r.metrics[0],
            r.trajectories.into_iter().next().unwrap_or_default(),
        ))
    }
}

/// What a what-if changes from the sweep's instance `swept` and numerics: `key old -> new` for
/// each parameter (registry keys) and numerics field that differs (empty: a plain re-run).
fn what_if_changes(
    swept: &flexsweep::params::Instance,
    inst: &flexsweep::params::Instance,
    n0: &flexsweep::params::Numerics,
    n1: &flexsweep::params::Numerics,
) -> Vec<String> {
    use flexsweep::sweep::keys;
    let mut out: Vec<String> = keys::column_names()
        .into_iter()
        .zip(keys::columns(swept).into_iter().zip(keys::columns(inst)))
        .filter(|(_, (a, b))| a != b)
        .map(|(k, (a, b))| format!("{k} {a} -> {b}"))
        .collect();
    let fields = |n: &flexsweep::params::Numerics| {
        [
            ("numerics.horizon_s", format!("{}", n.horizon_s)),
            ("numerics.dt", n.dt.map_or("auto".into(), |d| d.to_string())),
            ("numerics.scheme", n.scheme.name().to_string()),
            ("numerics.elements", n.elements.to_string()),
            (
                "numerics.modes",
                n.modes.map_or("auto".into(), |m| m.to_string()),
            ),
            ("numerics.settle_tol_rad", format!("{}", n.settle_tol_rad)),
            ("numerics.clamp_delta", format!("{}", n.clamp_delta)),
            (
                "numerics.sample_interval_s",
                format!("{}", n.sample_interval_s),
            ),
            ("numerics.truth_tol", format!("{}", n.truth_tol)),
        ]
    };
    out.extend(
        fields(n0)
            .into_iter()
            .zip(fields(n1))
            .filter(|(a, b)| a.1 != b.1)
            .map(|(a, b)| format!("{} {} -> {}", a.0, a.1, b.1)),
    );
    out
}

/// The kernel tier's step for a what-if: planned over the sweep's instances and the changed one
/// (so a change the sweep's plan already covers keeps the sweep's step and mode count), or for
/// the changed instance alone when the scheme or its grid changed.
fn what_if_setup(
    spec: &flexsweep::sweep::SweepSpec,
    inst: &flexsweep::params::Instance,
    numerics: &flexsweep::params::Numerics,
) -> Result<flexsweep::scheme::BatchSetup, String> {
    let same_grid =
        numerics.scheme == spec.numerics.scheme && numerics.elements == spec.numerics.elements;
    let planned = if same_grid {
        let mut facts = spec.facts.clone();
        let extra = spec.len();
        facts.add(extra, inst);
        flexsweep::scheme::plan_from_facts(&facts, numerics, &|k| {
            if k == extra {
                inst.plant
            } else {
                spec.instance(k).plant
            }
        })
    } else {
        flexsweep::scheme::plan_setup(&[*inst], numerics)
    };
    planned.map_err(|e| format!("the what-if cannot run on the kernel tier: {e}"))
}

/// Compares a plain re-run's metrics with instance `id`'s row of `dir/metrics.csv`, on screen.
fn compare_with_row(
    a: &SimulateArgs,
    dir: &std::path::Path,
    id: usize,
    metrics: &flexsweep::metrics::Metrics,
) -> super::CmdResult {
    use flexsweep::metrics::Metrics;
    let table = flexsweep::input::read_regular_to_string(&dir.join("metrics.csv"))
        .map_err(|e| format!("cannot read {}: {e}", dir.join("metrics.csv").display()))?;
    let mut rdr = csv::Reader::from_reader(table.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| e.to_string())?
        .iter()
        .map(String::from)
        .collect();
    let row = rdr
        .records()
        .flatten()
        .find(|r| r.get(0) == Some(id.to_string().as_str()));
    match row {
        None => outln!("  the sweep's metrics.csv has no row for instance {id} (not run yet, or another shard)"),
        Some(row) => {
            let mine = metrics.fields();
            let differ: Vec<String> = Metrics::HEADER
                .iter()
                .zip(&mine)
                .filter_map(|(k, v)| {
                    let theirs = header.iter().position(|h| h == k).and_then(|c| row.get(c))?;
                    (theirs != v).then(|| format!("{k}: sweep {theirs}, now {v}"))
                })
                .collect();
            if differ.is_empty() {
                outln!("  reproduces the sweep's row exactly (all {} metrics)", Metrics::HEADER.len());
            } else {
                outln!("  differs from the sweep's row in {} of {} metrics{}:", differ.len(), Metrics::HEADER.len(), if a.tier == "truth" { " (the truth tier is the converged reference; the sweep ran the kernel tier)" } else { "" });
                for d in differ {
                    outln!("    {d}");
                }
            }
        }
    }
    Ok(())
}

/// What an earlier `simulate` wrote in its folder `dir` (`ours`) goes before this one writes:
/// its trajectory, metrics and figure, so no stale figure stays beside the new run.
fn clear_earlier_run(dir: &std::path::Path, ours: bool) -> flexsweep::Result<()> {
    if !ours {
        return Ok(());
    }
    flexsweep::plot::results::remove_figures(&dir.join("plots"))?;
    flexsweep::output::remove_own_files(dir, |p| {
        p.file_name()
            .is_some_and(|n| n == "trajectory.csv" || n == "metrics.csv")
    })
}

/// Writes `path` atomically; an error names the file ("No space left on device" alone does not).
fn write_named(path: &std::path::Path, bytes: &[u8]) -> Result<(), flexsweep::error::Error> {
    write_atomic(path, bytes).map_err(flexsweep::error::Error::io("write", path))
}
