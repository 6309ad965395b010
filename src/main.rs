//! The `flexsweep` command line: thin, one function per command.

use clap::{Parser, Subcommand};
use flexsweep::cli::{InstanceArgs, NumericsArgs};
use flexsweep::output::{metrics_csv, trajectory_csv, write_atomic};
use flexsweep::params::Plant;
use flexsweep::truth::{modes_table, simulate_truth, TruthOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "flexsweep", version, about = "Sweeps of a flexible spacecraft (hub + two Euler-Bernoulli beams) under prescribed-performance boundary control")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Width of each figure panel, px (default 760; figures of plot, run --plot, paper, search,
    /// simulate --from).
    #[arg(long, global = true, value_parser = clap::value_parser!(u32).range(200..=8000))]
    figure_width: Option<u32>,
    /// Height of each figure panel, px (default 500).
    #[arg(long, global = true, value_parser = clap::value_parser!(u32).range(150..=8000))]
    figure_height: Option<u32>,
}

#[derive(Subcommand)]
enum Command {
    /// Natural frequencies of the uncontrolled system: analytic roots of the frequency equation
    /// beside the Hermite FEM ones.
    Modes(ModesArgs),
    /// One run of one instance: writes DIR/trajectory.csv and DIR/metrics.csv.
    Simulate(SimulateArgs),
    /// Run a sweep file: DIR/metrics.csv (one row per instance), DIR/summary.md, trajectories of
    /// the instances it selects. Resumable (--resume) and shardable (--shard K/N).
    Run(RunArgs),
    /// Validate a sweep file without running it: instance count, kernel, step and steps, memory
    /// and disk, and an estimated wall time on the backend `run` would pick; exit 1 on any error.
    Check(CheckArgs),
    /// Join shard folders into the folder an unsharded run would have written.
    Merge(MergeArgs),
    /// Search a box of gains for ones that keep e(t) inside rho(t) on every plant of an
    /// uncertainty set, and the best of them for an objective.
    Search(SearchArgs),
    /// The worst case of fixed gains over an uncertainty box, searched for (cross-entropy from
    /// the box's vertices, restarts, local refinement), beside plain Monte Carlo with 10x the
    /// budget; the witness re-run on the truth tier.
    Falsify(FalsifyArgs),
    /// GPU adapters and the features and limits that matter to the engine.
    Devices,
    /// Random instances on the GPU and on the CPU mirror, compared quantity by quantity; exit
    /// status 1 on FAIL.
    Conform(ConformArgs),
    /// The same sweep (Case 1 gains over random plants) on each backend and precision: a table.
    Bench(BenchArgs),
    /// The paper's eight runs, its figures 3-12 (PNG and SVG), DIR/metrics.csv and DIR/report.md
    /// with each of its four claims decided (PASS/FAIL) from the computed numbers.
    Paper(PaperArgs),
    /// Figures of a sweep's results folder: a heat map of a metric over two grid axes with the
    /// envelope-feasible cells outlined, histograms over random draws, selected trajectories.
    Plot(PlotArgs),
}

#[derive(clap::Args)]
struct PaperArgs {
    /// Output folder (created).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long)]
    overwrite: bool,
}

#[derive(clap::Args)]
struct PlotArgs {
    /// A results folder of `flexsweep run` (holds metrics.csv, trajectories/).
    dir: PathBuf,
    /// Where the figures go (default DIR/plots).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Metric of the heat map (a metrics.csv column, e.g. settling_time_s).
    #[arg(long, default_value = "max_e_over_rho")]
    metric: String,
    /// Most trajectory figures drawn.
    #[arg(long, default_value_t = 24)]
    max_trajectories: usize,
}

/// Where and in what precision kernels run (shared by every command that runs them).
#[derive(clap::Args)]
struct BackendArgs {
    /// `auto` (default: a hardware GPU if there is one, else the CPU backend, said on screen),
    /// `gpu` or `cpu`.
    #[arg(long, value_parser = ["auto", "gpu", "cpu"])]
    backend: Option<String>,
    /// Kernel precision (default f64).
    #[arg(long, value_parser = ["f64", "f32"])]
    precision: Option<String>,
}

impl BackendArgs {
    /// The backend asked for, `auto` when none was.
    fn backend(&self) -> String {
        self.backend.clone().unwrap_or_else(|| "auto".into())
    }
    /// The precision asked for, f64 when none was.
    fn precision(&self) -> Result<flexsweep::engine::Precision, String> {
        flexsweep::engine::Precision::parse(self.precision.as_deref().unwrap_or("f64"))
    }
}

#[derive(clap::Args)]
struct RunArgs {
    /// The sweep file (TOML; see sweeps/README.md).
    sweep: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Continue an interrupted run in --out (completed batches are kept).
    #[arg(long)]
    resume: bool,
    /// Run the K-th of N deterministic shares of the instances (instance id mod N = K - 1).
    #[arg(long)]
    shard: Option<String>,
    /// No progress line.
    #[arg(long)]
    quiet: bool,
    /// Draw the results' figures into DIR/plots afterwards (as `flexsweep plot DIR`).
    #[arg(long)]
    plot: bool,
    /// Start afresh in --out: replaces a run there (without --resume, one is refused), or writes
    /// into a folder holding files flexsweep did not write.
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,
}

#[derive(clap::Args)]
struct CheckArgs {
    /// The sweep file (TOML; see sweeps/README.md).
    sweep: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
}

#[derive(clap::Args)]
struct SearchArgs {
    /// The search file (TOML; see sweeps/README.md, "Search files").
    spec: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// No per-generation lines.
    #[arg(long)]
    quiet: bool,
    /// Override the file's `[search] generations`.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100))]
    generations: Option<u64>,
    /// Override the file's `[search] population` (candidates per generation).
    #[arg(long, value_parser = clap::value_parser!(u64).range(4..=100_000))]
    population: Option<u64>,
    /// Override the file's `[uncertainty] samples` (Monte Carlo plants; corners come on top).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    samples: Option<u64>,
    /// Counterexample-guided: falsify the N best candidates of each generation over the set's
    /// box and add the worst plants found to the set (`[search] defend`; 0: off).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=100))]
    defend: Option<u64>,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long)]
    overwrite: bool,
}

#[derive(clap::Args)]
struct FalsifyArgs {
    /// The falsification file (TOML; see sweeps/README.md, "Falsification files").
    spec: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    exec: BackendArgs,
    /// Override the file's `[falsify] budget` (instance-runs of the falsification).
    #[arg(long, value_parser = clap::value_parser!(u64).range(4..=10_000_000))]
    budget: Option<u64>,
    /// Write into --out even when it holds files flexsweep did not write there.
    #[arg(long)]
    overwrite: bool,
}

#[derive(clap::Args)]
struct MergeArgs {
    /// Shard result folders.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder (never one of the shard folders).
    #[arg(long)]
    out: PathBuf,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long)]
    overwrite: bool,
}

#[derive(clap::Args)]
struct ConformArgs {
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

#[derive(clap::Args)]
struct BenchArgs {
    /// Instance counts, comma-separated.
    #[arg(long, default_value = "1000", value_delimiter = ',')]
    instances: Vec<usize>,
    /// Simulated time per instance, s.
    #[arg(long, default_value_t = 200.0, allow_negative_numbers = true)]
    horizon: f64,
    /// Kernel schemes to measure, comma-separated (`modal`, the default kernel; `fd`).
    #[arg(long, default_value = "modal,fd", value_delimiter = ',')]
    schemes: Vec<String>,
    /// FD intervals of the fd scheme.
    #[arg(long, default_value_t = 16)]
    elements: usize,
    /// Elastic modes of the modal scheme (default: automatic).
    #[arg(long)]
    modes: Option<usize>,
    /// Backends to measure, comma-separated (`gpu`, `cpu`).
    #[arg(long, default_value = "gpu,cpu", value_delimiter = ',')]
    backends: Vec<String>,
    /// Precisions to measure, comma-separated.
    #[arg(long, default_value = "f64,f32", value_delimiter = ',')]
    precisions: Vec<String>,
    /// Largest instance count the CPU mirror is timed at (larger counts are extrapolated from the
    /// largest measured CPU rate, and marked so); 0 for no limit.
    #[arg(long, default_value_t = 10000)]
    cpu_max_instances: usize,
    /// Times each run this many times and reports the fastest (timings on a shared machine vary
    /// by tens of percent between runs; the fastest is the least disturbed).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    repeat: u32,
}

#[derive(clap::Args)]
struct ModesArgs {
    /// Plant preset: `table1` (the paper's nominal plant) or `und` (its "true" plant).
    #[arg(long, default_value = "table1")]
    plant: String,
    /// Beam length l, m.
    #[arg(long, allow_negative_numbers = true)]
    l: Option<f64>,
    /// Hub radius r, m.
    #[arg(long, allow_negative_numbers = true)]
    r: Option<f64>,
    /// Flexural rigidity EI, N m^2.
    #[arg(long, allow_negative_numbers = true)]
    ei: Option<f64>,
    /// Beam mass per length rho_m, kg/m.
    #[arg(long, allow_negative_numbers = true)]
    rho_m: Option<f64>,
    /// Hub inertia Ih, kg m^2.
    #[arg(long, allow_negative_numbers = true)]
    ih: Option<f64>,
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

#[derive(clap::Args)]
struct SimulateArgs {
    #[command(flatten)]
    instance: InstanceArgs,
    #[command(flatten)]
    numerics: NumericsArgs,
    /// `truth`: Hermite FEM + RK4 (f64, CPU), the converged reference. `kernel`: the sweep kernels'
    /// scheme (FD + velocity Verlet) on the chosen backend.
    #[arg(long, default_value = "truth", value_parser = ["truth", "kernel"])]
    tier: String,
    #[command(flatten)]
    exec: BackendArgs,
    /// Re-run one instance of a sweep's results folder DIR: its parameters from DIR/sweep.toml,
    /// the sweep's step and mode count, and (kernel tier) the run's backend and precision from
    /// DIR/plan.txt unless --backend/--precision say otherwise. The kernel tier then reproduces
    /// the instance's row of DIR/metrics.csv, and says whether it does. Instance and numerics
    /// flags are ignored with it.
    #[arg(long, requires = "instance_id", value_name = "DIR")]
    from: Option<PathBuf>,
    /// The instance to re-run with --from (the `instance` column of DIR/metrics.csv).
    #[arg(long = "instance", requires = "from", value_name = "ID")]
    instance_id: Option<usize>,
    /// Output folder (created).
    #[arg(long)]
    out: PathBuf,
    /// Write into --out even when it holds files flexsweep did not write there (they may be
    /// replaced); without it such a folder is refused.
    #[arg(long)]
    overwrite: bool,
}

fn main() -> ExitCode {
    // Mesa's lavapipe prints an alarming "XDG_RUNTIME_DIR is invalid" when it is unset; compute
    // does not need it. Set before any thread exists.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    let cli = Cli::parse();
    flexsweep::plot::set_panel_size(cli.figure_width, cli.figure_height);
    let result = match cli.command {
        Command::Modes(a) => cmd_modes(a),
        Command::Simulate(a) => cmd_simulate(a),
        Command::Run(a) => cmd_run(a),
        Command::Check(a) => cmd_check(a),
        Command::Merge(a) => flexsweep::sweep::merge(&a.dirs, &a.out, a.overwrite).map(|n| {
            println!("merged {n} instances from {} folders into {}", a.dirs.len(), a.out.display());
        }),
        Command::Search(a) => cmd_search(a),
        Command::Falsify(a) => cmd_falsify(a),
        Command::Paper(a) => cmd_paper(a),
        Command::Plot(a) => cmd_plot(a),
        Command::Devices => cmd_devices(),
        Command::Conform(a) => cmd_conform(a),
        Command::Bench(a) => {
            let schemes: Result<Vec<_>, String> = a
                .schemes
                .iter()
                .map(|s| flexsweep::params::KernelScheme::parse(s).ok_or_else(|| format!("unknown scheme `{s}` (expected modal or fd)")))
                .collect();
            schemes.and_then(|sc| flexsweep::bench::run_bench_table(&a.instances, a.horizon, a.elements, a.modes, &sc, &a.backends, &a.precisions, a.cpu_max_instances, a.repeat as usize))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn cmd_modes(a: ModesArgs) -> Result<(), String> {
    let mut plant = Plant::preset(&a.plant)
        .ok_or_else(|| format!("unknown plant preset `{}` (expected `table1` or `und`)", a.plant))?;
    for (dst, src) in [(&mut plant.l, a.l), (&mut plant.r, a.r), (&mut plant.ei, a.ei), (&mut plant.rho_m, a.rho_m), (&mut plant.ih, a.ih)] {
        if let Some(v) = src {
            *dst = v;
        }
    }
    plant.validate().map_err(|e| e.to_string())?;
    if a.count == 0 || a.count > 40 {
        return Err(format!("--count {} must be in 1..=40", a.count));
    }
    // Hermite FEM converges at O(h^4) in (beta h): 73 elements put mode 5 of Table 1 below 1e-6
    // (tests/frequencies.rs), and beta_k grows linearly with k, so 15 elements per mode.
    let elements = a.elements.unwrap_or((15 * a.count).max(16));
    // The dense FEM eigenproblem is O(elements^3) in time and O(elements^2) in memory.
    if !(1..=2000).contains(&elements) {
        return Err(format!("--elements {elements} must be in 1..=2000"));
    }
    let rows = modes_table(&plant, a.count, elements);
    if a.csv {
        println!("mode,analytic_rad_s,fem_rad_s,rel_error,analytic_hz");
        for r in &rows {
            println!(
                "{},{:.12e},{:.12e},{:.3e},{:.12e}",
                r.mode, r.analytic_rad_s, r.fem_rad_s, r.rel_error,
                r.analytic_rad_s / std::f64::consts::TAU
            );
        }
    } else {
        println!(
            "plant: l = {} m, r = {} m, EI = {} N m^2, rho_m = {} kg/m, Ih = {} kg m^2; FEM: {} Hermite elements",
            plant.l, plant.r, plant.ei, plant.rho_m, plant.ih, elements
        );
        println!("{:>4}  {:>18}  {:>18}  {:>10}  {:>12}", "mode", "analytic rad/s", "FEM rad/s", "rel error", "analytic Hz");
        for r in &rows {
            println!(
                "{:>4}  {:>18.10}  {:>18.10}  {:>10.2e}  {:>12.6}",
                r.mode, r.analytic_rad_s, r.fem_rad_s, r.rel_error, r.analytic_rad_s / std::f64::consts::TAU
            );
        }
    }
    Ok(())
}

fn cmd_simulate(a: SimulateArgs) -> Result<(), String> {
    if let Some(dir) = &a.from {
        return cmd_simulate_from(&a, dir, a.instance_id.expect("clap requires --instance with --from"));
    }
    let inst = a.instance.instance()?;
    let (numerics, truth_elements) = a.numerics.numerics()?;
    flexsweep::output::claim_out_dir(&a.out, "simulate", a.overwrite)?;
    let start = std::time::Instant::now();
    let (metrics, trajectory, context) = match a.tier.as_str() {
        "truth" => {
            let opts = TruthOptions { elements: truth_elements, ..Default::default() };
            let run = simulate_truth(&inst, &numerics, &opts, 0).map_err(|e| e.to_string())?;
            let ctx = vec![
                ("tier", "truth".to_string()),
                ("backend", "cpu".to_string()),
                ("precision", "f64".to_string()),
                ("elements", run.elements.to_string()),
                ("dt_s", format!("{:e}", run.dt)),
                ("steps", run.steps.to_string()),
                ("truth_tol", format!("{:e}", run.tol)),
                ("substeps", run.substeps.to_string()),
                ("min_substep_s", format!("{:e}", run.min_substep)),
            ];
            (run.metrics, run.trajectory, ctx)
        }
        _ => flexsweep::engine::simulate_kernel(&inst, &numerics, &a.exec.backend(), a.exec.precision()?.name())?,
    };
    let dir = &a.out;
    // The instance's parameters too (the columns of a sweep's metrics.csv), so the folder says
    // what ran and `plot` can title its figure.
    let mut context = context;
    context.extend(flexsweep::sweep::keys::column_names().into_iter().zip(flexsweep::sweep::keys::columns(&inst)));
    write_atomic(&dir.join("trajectory.csv"), &trajectory_csv(&trajectory)).map_err(|e| e.to_string())?;
    write_atomic(&dir.join("metrics.csv"), &metrics_csv(&metrics, &context)).map_err(|e| e.to_string())?;
    let m = &metrics;
    println!(
        "{} law, {} tier ({}): {:.2} s wall",
        inst.law.name(),
        a.tier,
        context.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "),
        start.elapsed().as_secs_f64()
    );
    println!(
        "  max |e|/rho = {:.4}  first violation: {}  settling time = {:.2} s  e(T) = {:.3e} rad",
        m.max_e_over_rho,
        m.first_violation_s.map(|t| format!("{t:.3} s")).unwrap_or_else(|| "none".into()),
        m.settling_time_s,
        m.e_final_rad
    );
    println!(
        "  tip w(l) in [{:.4e}, {:.4e}] m, residual {:.3e} m; max |tau| = {:.3} N m, max |f| = {:.4} N; clamped steps {}; diverged {}",
        m.tip_min_m, m.tip_max_m, m.tip_residual_m, m.tau_max_nm, m.f_max_n, m.clamped_steps, m.diverged
    );
    println!("  wrote {} and {}", dir.join("trajectory.csv").display(), dir.join("metrics.csv").display());
    Ok(())
}

/// `simulate --from DIR --instance ID`: one instance of a sweep's results, re-run exactly.
fn cmd_simulate_from(a: &SimulateArgs, dir: &std::path::Path, id: usize) -> Result<(), String> {
    use flexsweep::engine::{Backend, Precision};
    use flexsweep::metrics::Metrics;
    use flexsweep::sweep::keys;
    let spec = flexsweep::sweep::load(&dir.join("sweep.toml")).map_err(|e| e.to_string())?;
    let inst = *spec.instances.get(id).ok_or_else(|| format!("--instance {id}: {} has instances 0..{}", dir.join("sweep.toml").display(), spec.instances.len()))?;
    let plan = std::fs::read_to_string(dir.join("plan.txt")).unwrap_or_default();
    let planned = |key: &str| plan.lines().find_map(|l| l.strip_prefix(key).map(|v| v.trim().to_string()));
    flexsweep::output::claim_out_dir(&a.out, "simulate", a.overwrite)?;
    let start = std::time::Instant::now();
    let mut context: Vec<(&str, String)> = vec![("from", dir.display().to_string()), ("from_instance", id.to_string())];
    let (metrics, trajectory) = if a.tier == "truth" {
        let run = simulate_truth(&inst, &spec.numerics, &TruthOptions::default(), id as u32).map_err(|e| e.to_string())?;
        context.extend([("tier", "truth".to_string()), ("backend", "cpu".into()), ("precision", "f64".into()), ("elements", run.elements.to_string()), ("dt_s", format!("{:e}", run.dt))]);
        (run.metrics, run.trajectory)
    } else {
        // The sweep's own step and mode count (planned over all its instances), its noise key.
        let backend = a.exec.backend.clone().or_else(|| planned("backend ")).unwrap_or_else(|| "auto".into());
        let precision = match &a.exec.precision {
            Some(p) => Precision::parse(p)?,
            None => Precision::parse(&planned("precision ").unwrap_or_else(|| "f64".into()))?,
        };
        let setup = flexsweep::scheme::plan_setup(&spec.instances, &spec.numerics).map_err(|e| e.to_string())?;
        let batch = flexsweep::scheme::prepare_rows(&[(id as u32, inst)], &setup, &spec.numerics, &[0]);
        let be = Backend::open_for(&backend, precision, false)?;
        let r = be.run(&batch, precision, &|_| {})?;
        context.extend([("tier", "kernel".to_string()), ("backend", be.name().to_string()), ("precision", precision.name().to_string())]);
        context.extend(setup.discretisation_columns());
        context.extend([("dt_s", format!("{:e}", setup.dt)), ("steps", setup.steps.to_string())]);
        (r.metrics[0], r.trajectories.into_iter().next().unwrap_or_default())
    };
    let params = keys::columns(&inst);
    for (k, v) in keys::column_names().into_iter().zip(params) {
        context.push((k, v));
    }
    write_atomic(&a.out.join("trajectory.csv"), &trajectory_csv(&trajectory)).map_err(|e| e.to_string())?;
    write_atomic(&a.out.join("metrics.csv"), &metrics_csv(&metrics, &context)).map_err(|e| e.to_string())?;
    println!("instance {id} of {} ({} tier): {:.2} s wall; wrote {}", dir.display(), a.tier, start.elapsed().as_secs_f64(), a.out.display());
    // Compare with the sweep's row.
    let table = std::fs::read_to_string(dir.join("metrics.csv")).map_err(|e| format!("cannot read {}: {e}", dir.join("metrics.csv").display()))?;
    let mut rdr = csv::Reader::from_reader(table.as_bytes());
    let header: Vec<String> = rdr.headers().map_err(|e| e.to_string())?.iter().map(String::from).collect();
    let row = rdr.records().flatten().find(|r| r.get(0) == Some(id.to_string().as_str()));
    match row {
        None => println!("  the sweep's metrics.csv has no row for instance {id} (not run yet, or another shard)"),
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
                println!("  reproduces the sweep's row exactly (all {} metrics)", Metrics::HEADER.len());
            } else {
                println!("  differs from the sweep's row in {} of {} metrics{}:", differ.len(), Metrics::HEADER.len(), if a.tier == "truth" { " (the truth tier is the converged reference; the sweep ran the kernel tier)" } else { "" });
                for d in differ {
                    println!("    {d}");
                }
            }
        }
    }
    cmd_plot(PlotArgs { dir: a.out.clone(), out: None, metric: "max_e_over_rho".into(), max_trajectories: 1 })
}

fn cmd_run(a: RunArgs) -> Result<(), String> {
    use flexsweep::sweep::{load, run_sweep, RunOptions, Shard};
    let spec = load(&a.sweep).map_err(|e| e.to_string())?;
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?.unwrap_or(Shard::all());
    let opts = RunOptions {
        out: a.out.clone(),
        precision: a.exec.precision()?,
        backend: a.exec.backend(),
        resume: a.resume,
        overwrite: a.overwrite,
        shard,
        quiet: a.quiet,
    };
    if !a.quiet {
        eprintln!("sweep `{}`: {} instances, horizon {} s, kernel {}", spec.name, spec.instances.len(), spec.numerics.horizon_s, spec.numerics.kernel_description());
    }
    flexsweep::interrupt::install();
    let r = run_sweep(&spec, &opts)?;
    if r.interrupted {
        eprintln!(
            "interrupted: {} of {} instances are saved in {}; run the same command with --resume to continue",
            r.saved,
            r.instances,
            a.out.join("parts").display()
        );
        std::process::exit(130);
    }
    println!(
        "{} instances ({} chunks run, {} already on disk) in {:.2} s on {}: {}",
        r.instances,
        r.batches_run,
        r.batches_skipped,
        r.wall_s,
        r.backend,
        a.out.join("summary.md").display()
    );
    if a.plot {
        cmd_plot(PlotArgs { dir: a.out.clone(), out: None, metric: "max_e_over_rho".into(), max_trajectories: 24 })?;
    }
    Ok(())
}

fn cmd_check(a: CheckArgs) -> Result<(), String> {
    let spec = flexsweep::sweep::load(&a.sweep).map_err(|e| e.to_string())?;
    let r = flexsweep::sweep::check::check_sweep(&spec, &a.exec.backend(), a.exec.precision()?)?;
    print!("{}", r.render(&spec));
    Ok(())
}

fn cmd_paper(a: PaperArgs) -> Result<(), String> {
    let mut opts = flexsweep::paper::PaperOptions::new(&a.out);
    opts.precision = a.exec.precision()?;
    opts.backend = a.exec.backend();
    opts.overwrite = a.overwrite;
    let r = flexsweep::paper::run_paper(&opts)?;
    for c in &r.claims {
        println!("claim {}: {}  {}", c.number, if c.pass { "PASS" } else { "FAIL" }, c.statement);
    }
    println!(
        "8 runs on the {} backend ({}) in {:.2} s; {} figures (PNG + SVG) in {}; report: {}",
        r.run.backend,
        r.run.adapter,
        r.run.wall_s,
        r.figures.len(),
        a.out.join("figures").display(),
        r.report.display()
    );
    Ok(())
}

fn cmd_plot(a: PlotArgs) -> Result<(), String> {
    let mut opts = flexsweep::plot::PlotOptions::new(&a.dir);
    opts.out = a.out;
    opts.metric = a.metric;
    opts.max_trajectories = a.max_trajectories;
    let r = flexsweep::plot::plot_results(&opts)?;
    for n in &r.notes {
        println!("  {n}");
    }
    println!("{} figures (PNG + SVG) in {}: {}", r.figures.len(), r.out.display(), r.out.join("index.md").display());
    Ok(())
}

fn cmd_search(a: SearchArgs) -> Result<(), String> {
    let over = flexsweep::search::SearchOverrides {
        generations: a.generations.map(|v| v as usize),
        population: a.population.map(|v| v as usize),
        samples: a.samples.map(|v| v as usize),
        defend: a.defend.map(|v| v as usize),
    };
    let spec = flexsweep::search::load_search_with(&a.spec, &over).map_err(|e| e.to_string())?;
    let p = a.exec.precision()?;
    flexsweep::output::claim_out_dir(&a.out, "search", a.overwrite)?;
    let r = flexsweep::search::run_search(&spec, &a.out, &a.exec.backend(), p, a.quiet)?;
    match &r.best {
        Some(b) => println!(
            "best robustly feasible gains: {} (worst max |e|/rho {:.4}); {} instance-runs; {}",
            spec.gains.iter().zip(&b.gains).map(|(g, x)| format!("{} = {x:.5}", g.key)).collect::<Vec<_>>().join(", "),
            b.worst.max_e_over_rho,
            r.instance_runs,
            a.out.join("search.md").display()
        ),
        None => println!("no robustly feasible gains found in {} instance-runs; {}", r.instance_runs, a.out.join("search.md").display()),
    }
    for w in &r.on_bounds {
        eprintln!("warning: {w}");
    }
    if let Some(w) = &r.defended {
        println!(
            "falsified worst case of the chosen gains: max |e|/rho = {:.4} ({} witnesses joined the set during the search){}",
            w.max_e_over_rho,
            r.witnesses.len(),
            w.truth.map(|t| format!("; truth tier {:.4}", t.max_e_over_rho)).unwrap_or_default()
        );
    }
    if let Some(v) = &r.verification {
        println!("truth-tier verification on {} fresh samples: {} inside the envelope", v.samples, v.inside);
    }
    Ok(())
}

fn cmd_falsify(a: FalsifyArgs) -> Result<(), String> {
    let mut spec = flexsweep::falsify::load_falsify(&a.spec).map_err(|e| e.to_string())?;
    if let Some(b) = a.budget {
        spec.budget = b as usize;
    }
    let r = flexsweep::falsify::falsify_to(&spec, &a.out, &a.exec.backend(), a.exec.precision()?, a.overwrite)?;
    let w = &r.evaluations[r.worst];
    let plain = flexsweep::sweep::summary::plain;
    println!(
        "worst {} = {} after {} of {} instance-runs at {}",
        spec.objective.name(),
        plain(w.objective),
        w.run,
        r.falsify_runs,
        spec.axes.iter().zip(&w.point).map(|(ax, x)| format!("{} = {}", ax.key, plain(*x))).collect::<Vec<_>>().join(", ")
    );
    if let Some(j) = r.worst_mc {
        println!("Monte Carlo, {} instance-runs: worst {} = {}", r.mc_runs, spec.objective.name(), plain(r.evaluations[j].objective));
    }
    if let Some(t) = &r.truth {
        println!("truth tier on the witness: {} = {}", spec.objective.name(), plain(spec.objective.of(t)));
    }
    println!("report: {}", a.out.join("falsify.md").display());
    Ok(())
}

fn cmd_devices() -> Result<(), String> {
    let adapters = flexsweep::gpu::list_adapters();
    if adapters.is_empty() {
        println!("no GPU adapter found; flexsweep will use the CPU backend");
        return Ok(());
    }
    for (i, a) in adapters.iter().enumerate() {
        println!("[{i}] {} ({}, {})", a.name, a.backend, a.device_type);
        println!("    driver: {}", a.driver);
        println!("    SHADER_F64: {}", if a.shader_f64 { "yes (f64 kernels)" } else { "no (f32 kernels only)" });
        println!("    max storage buffer binding: {} MiB", a.max_storage_buffer_binding_size >> 20);
        println!("    max buffer size: {} MiB", a.max_buffer_size >> 20);
        println!("    max workgroups per dimension: {}", a.max_compute_workgroups_per_dimension);
        println!("    max storage buffers per stage: {}", a.max_storage_buffers_per_shader_stage);
    }
    println!("--backend gpu uses the first (set FLEXSWEEP_ADAPTER=<part of a name> to choose); --backend auto uses it only when it is a hardware GPU (device type other than Cpu), else the CPU backend");
    Ok(())
}

fn cmd_conform(a: ConformArgs) -> Result<(), String> {
    use flexsweep::engine::{Backend, Precision};
    if a.instances == 0 {
        return Err("--instances must be at least 1".into());
    }
    let (gpu, _) = Backend::open("gpu").map_err(|e| format!("conformance needs a GPU adapter: {e}"))?;
    let precisions = match a.precision.as_str() {
        "both" => vec![Precision::F64, Precision::F32],
        p => vec![Precision::parse(p)?],
    };
    let schemes = match a.scheme.as_str() {
        "both" => vec![flexsweep::params::KernelScheme::Modal, flexsweep::params::KernelScheme::Fd],
        s => vec![flexsweep::params::KernelScheme::parse(s).expect("clap checked the value")],
    };
    let mut summary = Vec::new();
    let mut all_pass = true;
    for (scheme, p) in schemes.iter().flat_map(|&s| precisions.iter().map(move |&p| (s, p))) {
        if !gpu.supports(p) {
            println!("precision {}: skipped, {} has no SHADER_F64", p.name(), gpu.describe());
            summary.push(format!("{}: not supported by the adapter", p.name()));
            all_pass = false;
            continue;
        }
        let r = flexsweep::conform::run_conformance(&gpu, scheme, a.instances, a.seed, p, a.horizon)?;
        print!("{}", flexsweep::conform::format_report(&r, &gpu.describe()));
        let total: usize = r.quantities.iter().map(|q| q.compared).sum();
        summary.push(format!("{} {}: {} of {} comparisons out of tolerance", scheme.name(), p.name(), r.failures(), total));
        all_pass &= r.passed();
    }
    println!("conformance: {} ({} instances, seed {}; {})", if all_pass { "PASS" } else { "FAIL" }, a.instances, a.seed, summary.join("; "));
    if all_pass {
        Ok(())
    } else {
        std::process::exit(1);
    }
}
