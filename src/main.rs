//! The `flexsweep` command line: thin, one function per command. The commands' arguments and
//! handlers are in `commands/`, one module per command; this file parses and dispatches, and
//! turns a handler's error, or output that could not be written, into `error: ...` on stderr and
//! exit status 1.

mod commands;

use clap::{Parser, Subcommand};
use commands::bench::{cmd_bench, BenchArgs};
use commands::check::{cmd_check, CheckArgs};
use commands::conform::{cmd_conform, ConformArgs};
use commands::devices::cmd_devices;
use commands::falsify::{cmd_falsify, FalsifyArgs};
use commands::margin::{cmd_margin, MarginArgs};
use commands::merge::{cmd_merge, MergeArgs};
use commands::modes::{cmd_modes, ModesArgs};
use commands::paper::{cmd_paper, PaperArgs};
use commands::plot::{cmd_plot, PlotArgs};
use commands::report::{cmd_report, ReportArgs};
use commands::run::{cmd_run, RunArgs};
use commands::search::{cmd_search, SearchArgs};
use commands::simulate::{cmd_simulate, SimulateArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "flexsweep",
    version,
    about = "Sweeps of a flexible spacecraft (hub + two Euler-Bernoulli beams) under prescribed-performance boundary control"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
#[allow(
    clippy::large_enum_variant,
    reason = "parsed once per process; boxing the argument structs would only obscure the match"
)]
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
    /// How far an uncertainty box of fixed gains can grow about its nominal before falsification
    /// finds a violation: the joint margin on the box scale s (bracketing and bisection) and
    /// per-parameter margins, beside plain Monte Carlo at the same budget; witnesses on the truth tier.
    Margin(MarginArgs),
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
    /// One self-contained DIR/report.html of a results folder (run, search, falsify, margin,
    /// paper): the verdict, the summary, the figures inline, a sortable table of the instances that
    /// left the envelope and the worst ones with the commands that reproduce them, the run record.
    Report(ReportArgs),
}

fn main() -> ExitCode {
    // Mesa's lavapipe prints an alarming "XDG_RUNTIME_DIR is invalid" when it is unset; compute
    // does not need it. Set before any thread exists.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    let cli = Cli::parse();
    cap_thread_pool();
    let result = match cli.command {
        Command::Modes(a) => cmd_modes(a),
        Command::Simulate(a) => cmd_simulate(a),
        Command::Run(a) => cmd_run(a),
        Command::Check(a) => cmd_check(a),
        Command::Merge(a) => cmd_merge(a),
        Command::Search(a) => cmd_search(a),
        Command::Falsify(a) => cmd_falsify(a),
        Command::Margin(a) => cmd_margin(a),
        Command::Paper(a) => cmd_paper(a),
        Command::Plot(a) => cmd_plot(a),
        Command::Report(a) => cmd_report(a),
        Command::Devices => cmd_devices(),
        Command::Conform(a) => cmd_conform(a),
        Command::Bench(a) => cmd_bench(a),
    };
    exit_code(result)
}

/// Most worker threads per core: `RAYON_NUM_THREADS` beyond this only spawns threads that wait
/// (100,000 took minutes to start, at ~75 a second).
const MAX_THREADS_PER_CORE: usize = 4;

/// Caps the global thread pool at [`MAX_THREADS_PER_CORE`] times the cores when
/// `RAYON_NUM_THREADS` asks for more, saying so.
fn cap_thread_pool() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cap = MAX_THREADS_PER_CORE * cores;
    let asked = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok());
    if let Some(asked) = asked.filter(|&n| n > cap) {
        if rayon::ThreadPoolBuilder::new()
            .num_threads(cap)
            .build_global()
            .is_ok()
        {
            commands::console::write(
                commands::console::Stream::Stderr,
                &format!("note: RAYON_NUM_THREADS={asked} capped at {cap} threads ({MAX_THREADS_PER_CORE} per core)\n"),
            );
        }
    }
}

/// Exit status 0 only when the command succeeded and every line it printed went out (a closed
/// pipe excepted: its reader chose to stop reading); the error, if any, on stderr.
fn exit_code(result: commands::CmdResult) -> ExitCode {
    use commands::console::{failure, write, Stream};
    let error = result.err().map(|e| e.to_string()).or_else(failure);
    match error {
        None => ExitCode::SUCCESS,
        Some(e) => {
            write(Stream::Stderr, &format!("error: {e}\n"));
            ExitCode::FAILURE
        }
    }
}
