//! `flexsweep bench`: the same sweep on each backend and precision, timed into a table.

#[derive(clap::Args)]
pub struct BenchArgs {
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

pub fn cmd_bench(a: BenchArgs) -> super::CmdResult {
    let schemes: Vec<_> = a
        .schemes
        .iter()
        .map(|s| {
            flexsweep::params::KernelScheme::parse(s)
                .ok_or_else(|| format!("unknown scheme `{s}` (expected modal or fd)"))
        })
        .collect::<Result<_, String>>()?;
    flexsweep::bench::run_bench_table(
        &a.instances,
        a.horizon,
        a.elements,
        a.modes,
        &schemes,
        &a.backends,
        &a.precisions,
        a.cpu_max_instances,
        a.repeat as usize,
        &super::STDERR,
    )?;
    Ok(())
}
