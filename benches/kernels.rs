//! Criterion benchmark of the step kernel: the CPU backend's lane engine (`cpu_lanes_*`, f64 and
//! f32) and, when an adapter exists, the GPU kernel (`gpu_*`), on the `flexsweep bench` instance
//! set (Case 1 gains, random plants, UND on every other instance), 1024 instances, N = 16,
//! horizon 1 s. Throughput is in instance-steps.
//! `cargo bench --bench kernels`.

// `criterion_group!` generates a `pub fn benches` and takes no attributes for it.
#![allow(
    missing_docs,
    reason = "criterion_group! generates an undocumented pub fn"
)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use flexsweep::bench::bench_instances;
use flexsweep::engine::{Backend, Precision};
use flexsweep::params::Numerics;
use flexsweep::scheme::prepare_batch;

fn kernels(c: &mut Criterion) {
    let numerics = Numerics {
        horizon_s: 1.0,
        ..Numerics::default()
    };
    let batch = prepare_batch(&bench_instances(1024), &numerics, &[]).unwrap();
    let work = batch.len() as u64 * (batch.setup.steps as u64 + 1);
    let mut g = c.benchmark_group("step_kernel");
    g.throughput(Throughput::Elements(work));
    g.sample_size(10);
    let gpu = Backend::open("gpu").ok().map(|(b, _)| b);
    for p in [Precision::F64, Precision::F32] {
        g.bench_function(format!("cpu_lanes_{}", p.name()), |b| {
            b.iter(|| Backend::Cpu.run(&batch, p, &|_| {}).unwrap())
        });
        if let Some(gpu) = gpu.as_ref().filter(|g| g.supports(p)) {
            gpu.run(&batch, p, &|_| {}).unwrap(); // compile the pipeline outside the timing
            g.bench_function(format!("gpu_{}", p.name()), |b| {
                b.iter(|| gpu.run(&batch, p, &|_| {}).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
