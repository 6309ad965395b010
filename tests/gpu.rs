//! GPU tests: they run on a real adapter (Mesa's lavapipe counts). Without an adapter they FAIL.
//! Built with `FLEXSWEEP_SKIP_GPU_TESTS=1` in the environment (`build.rs` sets
//! `cfg(skip_gpu_tests)`) every test here is ignored instead, and listed as ignored (CI never sets
//! it; `.ci/run` installs lavapipe instead).

mod common;

use common::{gpu, stamp};
use flexsweep::conform::run_conformance;
use flexsweep::engine::{Backend, Precision};
use flexsweep::gpu::GpuContext;
use flexsweep::params::{Instance, KernelScheme, LawKind, Numerics};
use flexsweep::real::Real;
use flexsweep::scheme::prepare_batch;
use std::process::Command;
use wgpu::util::DeviceExt;

/// Every metric of a GPU run within the f64 conformance bounds of the CPU mirror's (an absent
/// optional value must be absent on both).
fn assert_metrics_conform(
    gpu: &flexsweep::metrics::Metrics,
    cpu: &flexsweep::metrics::Metrics,
    what: &str,
) {
    for name in flexsweep::metrics::Metrics::HEADER {
        match (gpu.value(name), cpu.value(name)) {
            (Some(x), Some(y)) => {
                let tol = flexsweep::conform::tolerance(Precision::F64, name);
                assert!(
                    (x - y).abs() <= tol.abs + tol.rel * y.abs(),
                    "{what} {name}: gpu {x} cpu {y}"
                );
            }
            (x, y) => assert_eq!(x, y, "{what} {name}"),
        }
    }
}

stamp! {
    /// Both kernels in this precision on the adapter against the CPU mirror, within the
    /// conformance bounds.
    fn conformance_on_the_adapter(g, p) for gpu_f64, gpu_f32 {
        for scheme in [KernelScheme::Modal, KernelScheme::Fd] {
            assert!(g.supports(p), "{} lacks {}: lavapipe has SHADER_F64", g.describe(), p.name());
            // 256 instances over 10 s: every path (delay, noise, rate sensor on the modal scheme,
            // envelope exits, divergence) occurs.
            let r = run_conformance(&g, scheme, 256, 7, p, 10.0, &flexsweep::observe::Silent).unwrap();
            eprint!("{}", flexsweep::conform::format_report(&r, &g.describe()));
            assert!(r.left_envelope > 0 && r.diverged > 0 && r.delayed > 0 && r.noisy > 0, "{scheme:?}: the set must exercise every path");
            assert_eq!(r.rate_sensing > 0, scheme == KernelScheme::Modal, "{scheme:?}: the rate sensor is the modal scheme's");
            assert!(r.passed(), "{scheme:?} {} conformance failed: {} comparisons out of tolerance", p.name(), r.failures());
            // The ill-conditioned exclusion may not swallow the comparison.
            for q in &r.quantities {
                assert!(q.compared >= q.ill_conditioned, "{scheme:?} {}: {}: more values left out than compared", p.name(), q.quantity);
            }
        }
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn conform_command_passes_and_fails_by_exit_status() {
    gpu();
    let out = Command::new(env!("CARGO_BIN_EXE_flexsweep"))
        .args(["conform", "--instances", "64", "--horizon", "5"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap_or("");
    assert!(
        last.starts_with("conformance: PASS"),
        "last line: {last}\n{stdout}"
    );
    assert!(out.status.success());
    assert!(stdout.contains("max abs dev") && stdout.contains("tolerance"));
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn kernel_tier_gpu_matches_cpu_for_the_paper_cases() {
    let g = gpu();
    for und in [false, true] {
        for law in LawKind::ALL {
            let inst = Instance::paper_law(1, law, und).unwrap();
            let numerics = Numerics {
                horizon_s: 30.0,
                ..Numerics::default()
            };
            let batch = prepare_batch(&[(0, inst)], &numerics, &[0]).unwrap();
            let a = g.run(&batch, Precision::F64, &|_| {}).unwrap();
            let b = Backend::Cpu.run(&batch, Precision::F64, &|_| {}).unwrap();
            assert_metrics_conform(&a.metrics[0], &b.metrics[0], &format!("{law} und={und}"));
            // The trajectory too, sample by sample and column by column, within the same bounds.
            let (ta, tb) = (&a.trajectories[0], &b.trajectories[0]);
            assert!(
                ta.len() > 100 && ta.len() == tb.len(),
                "{law} und={und}: {} vs {} samples",
                ta.len(),
                tb.len()
            );
            for (k, (ra, rb)) in ta.iter().zip(tb).enumerate() {
                for (c, name) in flexsweep::scheme::layout::TRAJ_COLUMNS.iter().enumerate() {
                    let tol = flexsweep::conform::tolerance(Precision::F64, name);
                    assert!(
                        (ra[c] - rb[c]).abs() <= tol.abs + tol.rel * rb[c].abs(),
                        "{law} und={und} sample {k} {name}: gpu {} cpu {}",
                        ra[c],
                        rb[c]
                    );
                }
            }
        }
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn batches_split_to_the_binding_limit_give_the_same_metrics() {
    let Backend::Gpu(ctx) = gpu() else {
        panic!("not a GPU backend")
    };
    // Shrink the binding limit seen by the engine so that 300 instances need several batches (of
    // one size, which reuse one set of buffers, and a last smaller one).
    let mut small = GpuContext::new().unwrap();
    small.limits.max_storage_buffer_binding_size = 64 * 1024;
    let instances: Vec<(u32, Instance)> = flexsweep::bench::bench_instances(300);
    let numerics = Numerics {
        horizon_s: 1.0,
        ..Numerics::default()
    };
    let batch = prepare_batch(&instances, &numerics, &[5, 299]).unwrap();
    let cap = flexsweep::engine::gpu_batch_capacity::<f64>(&small, &batch);
    assert!(cap < 300, "capacity {cap} must force a split");
    let split = Backend::Gpu(Box::new(small))
        .run(&batch, Precision::F64, &|_| {})
        .unwrap();
    let whole = Backend::Gpu(ctx)
        .run(&batch, Precision::F64, &|_| {})
        .unwrap();
    assert_eq!(split.metrics, whole.metrics);
    assert_eq!(split.trajectories, whole.trajectories);
}

/// A tiny kernel evaluating the shared WGSL functions over their ranges, compared with the
/// mirror's Rust functions (same operations) and with std (accuracy).
fn eval_functions<R: Real>(ctx: &GpuContext, xs: &[R], body: &str, extra: &str) -> Vec<R> {
    let prelude = format!("alias real = {};\n", R::NAME);
    let src = format!(
        "{prelude}{extra}\n{}\n{}\n@group(0) @binding(0) var<storage, read> xs: array<real>;\n@group(0) @binding(1) var<storage, read_write> ys: array<real>;\n@compute @workgroup_size(64) fn main(@builtin(global_invocation_id) g: vec3<u32>) {{ let i = g.x; if (i >= arrayLength(&xs)) {{ return; }} let x = xs[i]; {body} }}",
        flexsweep::kernels::parts::ENVELOPE,
        flexsweep::kernels::parts::NOISE,
    );
    let dev = &ctx.device;
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: None,
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let pipe = dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bytes = std::mem::size_of_val(xs) as u64;
    let bx = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(xs),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let by = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let rb = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipe.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: bx.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: by.as_entire_binding(),
            },
        ],
    });
    let mut enc = dev.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipe);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups((xs.len() as u32).div_ceil(64), 1, 1);
    }
    enc.copy_buffer_to_buffer(&by, 0, &rb, 0, bytes);
    ctx.queue.submit([enc.finish()]);
    rb.map_async(wgpu::MapMode::Read, .., |r| r.unwrap());
    dev.poll(wgpu::PollType::Wait {
        submission_index: None,
        timeout: None,
    })
    .unwrap();
    let v = bytemuck::cast_slice::<u8, R>(&rb.get_mapped_range(..).unwrap()).to_vec();
    v
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn shared_functions_agree_with_the_mirror_over_their_ranges() {
    let Backend::Gpu(ctx) = gpu() else {
        panic!("not a GPU backend")
    };
    // atanh over the whole clamped range, f64 and f32 (the f64 kernel cannot use WGSL's log).
    let n = 20_001;
    let xs64: Vec<f64> = (0..n)
        .map(|i| -(1.0 - 1e-6) + 2.0 * (1.0 - 1e-6) * i as f64 / (n - 1) as f64)
        .collect();
    let ys = eval_functions(&ctx, &xs64, "ys[i] = atanh_portable(x);", "");
    for (x, y) in xs64.iter().zip(&ys) {
        // Same IEEE operations as the mirror: equal to round-off (a driver may contract an FMA).
        let m = flexsweep::kernels::shared::envelope::atanh(*x);
        assert!(
            (y - m).abs() <= 8.0 * f64::EPSILON * m.abs().max(1e-300) / (1.0 - x * x),
            "atanh({x}): gpu {y} mirror {m}"
        );
        // And accurate: within the conditioning of atanh of std's value.
        assert!(
            (y - x.atanh()).abs() <= 1e-13 * x.atanh().abs() + 8.0 * f64::EPSILON / (1.0 - x * x)
        );
    }
    if ctx.shader_f64 {
        // The hazard this design avoids: WGSL f64 exp/log are unreliable on some drivers. Not
        // asserted (it is the driver's bug), reported so a reader sees why recurrences are used.
        let probe = eval_functions(&ctx, &[1.0f64, 2.0], "ys[i] = exp(x) + log(x);", "");
        eprintln!("native f64 exp(x) + log(x) on this adapter: {probe:?} (true: [2.718281828, 8.082216553])");
    }
    let xs32: Vec<f32> = xs64.iter().map(|&x| x as f32).collect();
    let ys = eval_functions(&ctx, &xs32, "ys[i] = atanh_portable(x);", "");
    for (x, y) in xs32.iter().zip(&ys) {
        let m = flexsweep::kernels::shared::envelope::atanh(*x);
        // f32 division/sqrt may be lowered to reciprocal forms by the driver: a few ulp, scaled by
        // atanh's conditioning 1/(1 - x^2).
        let cond = 1.0 / (1.0 - (*x as f64) * (*x as f64));
        assert!(
            ((y - m).abs() as f64) <= 16.0 * f32::EPSILON as f64 * (m.abs() as f64 + 1.0) * cond,
            "atanh({x}): gpu {y} mirror {m}"
        );
    }
    // Portable exp and sin (f32 time functions) over their ranges.
    let portable = &format!(
        "{}\n{}",
        flexsweep::kernels::parts::POW2_F32,
        flexsweep::kernels::parts::PORTABLE
    );
    let xe: Vec<f32> = (0..4000).map(|i| -100.0 + i as f32 * 0.025).collect();
    let ye = eval_functions(&ctx, &xe, "ys[i] = exp_portable(x);", portable);
    for (x, y) in xe.iter().zip(&ye) {
        let m = flexsweep::kernels::shared::portable::exp_portable(*x);
        assert!(
            (y - m).abs() <= 4.0 * f32::EPSILON * m,
            "exp({x}): gpu {y} mirror {m}"
        );
    }
    let xsn: Vec<f32> = (0..4000)
        .map(|i| -std::f32::consts::PI + i as f32 * (2.0 * std::f32::consts::PI / 3999.0))
        .collect();
    let ysn = eval_functions(&ctx, &xsn, "ys[i] = sin_portable(x);", portable);
    for (x, y) in xsn.iter().zip(&ysn) {
        let m = flexsweep::kernels::shared::portable::sin_portable(*x);
        assert!(
            (y - m).abs() <= 4.0 * f32::EPSILON,
            "sin({x}): gpu {y} mirror {m}"
        );
    }
    // The same in f64 (the digital controller's step, `kernels::sampled`): bit-identical, as
    // +, -, *, /, floor and the exact 2^k are correctly rounded in both.
    let portable64 = &format!(
        "{}\n{}",
        flexsweep::kernels::parts::POW2_F64,
        flexsweep::kernels::parts::PORTABLE
    );
    let xe64: Vec<f64> = (0..4000).map(|i| -700.0 + i as f64 * 0.2).collect();
    let ye64 = eval_functions(&ctx, &xe64, "ys[i] = exp_portable(x);", portable64);
    for (x, y) in xe64.iter().zip(&ye64) {
        let m = flexsweep::kernels::shared::portable::exp_portable(*x);
        assert_eq!(*y, m, "f64 exp({x})");
    }
    let xs64: Vec<f64> = (0..4000).map(|i| -60.0 + i as f64 * 0.03).collect();
    let ys64 = eval_functions(&ctx, &xs64, "ys[i] = sin_reduced(x);", portable64);
    for (x, y) in xs64.iter().zip(&ys64) {
        let m = flexsweep::kernels::shared::portable::sin_reduced(*x);
        assert_eq!(*y, m, "f64 sin({x})");
    }
    // The noise hash: integer arithmetic, bit-identical.
    let ks: Vec<f64> = (0..5000).map(|k| k as f64).collect();
    let key = flexsweep::kernels::shared::noise::noise_key(3, 11);
    let yk = eval_functions(
        &ctx,
        &ks,
        &format!("ys[i] = knot_value({key}u, u32(x), real(1.0));"),
        "",
    );
    for (k, y) in ks.iter().zip(&yk) {
        assert_eq!(
            *y,
            flexsweep::kernels::shared::noise::knot_value::<f64>(key, *k as u32, 1.0),
            "knot {k}"
        );
    }
}

/// Regression: lavapipe silently dropped single dispatches of ~0.5 s (64 instances x 20001 steps
/// came back with no sample folded). Dispatches now have a step budget per adapter
/// (`DispatchBudget`: at most 1024 steps on lavapipe); the run must complete and agree with the
/// mirror.
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn long_runs_complete_in_step_bounded_dispatches() {
    let g = gpu();
    let mut instances = flexsweep::bench::bench_instances(64);
    for (_, inst) in &mut instances {
        inst.und.torque_delay_s = 0.1;
    }
    let numerics = Numerics {
        horizon_s: 200.0,
        dt: Some(0.01),
        ..Numerics::default()
    };
    let batch = prepare_batch(&instances, &numerics, &[]).unwrap();
    assert!(batch.setup.steps >= 20000);
    let a = g.run(&batch, Precision::F64, &|_| {}).unwrap();
    let b = Backend::Cpu.run(&batch, Precision::F64, &|_| {}).unwrap();
    for (x, y) in a.metrics.iter().zip(&b.metrics) {
        let tol = flexsweep::conform::tolerance(Precision::F64, "max_e_over_rho");
        assert!(
            (x.max_e_over_rho - y.max_e_over_rho).abs() <= tol.abs + tol.rel * y.max_e_over_rho
        );
        assert_eq!(x.diverged, y.diverged);
    }
}

/// Regression: on lavapipe a single long dispatch through a violently clamped barrier (beta = 0.2,
/// rho_inf = 0.005, 200 s) came back with no sample folded; steps per dispatch are now bounded.
/// The GPU must complete it and agree with the mirror on the outcome.
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn a_wild_clamped_instance_completes_on_the_gpu() {
    let g = gpu();
    let mut inst = Instance::paper(1, "ppc", false).unwrap();
    inst.envelope.beta = 0.2;
    inst.envelope.rho_inf = 0.005;
    let batch = prepare_batch(&[(0, inst)], &Numerics::default(), &[]).unwrap();
    let a = g.run(&batch, Precision::F64, &|_| {}).unwrap();
    let b = Backend::Cpu.run(&batch, Precision::F64, &|_| {}).unwrap();
    let tol = flexsweep::conform::tolerance(Precision::F64, "first_violation_s");
    match (
        a.metrics[0].first_violation_s,
        b.metrics[0].first_violation_s,
    ) {
        (Some(x), Some(y)) => assert!((x - y).abs() <= tol.abs + tol.rel * y),
        (x, y) => assert_eq!(x, y),
    }
    assert_eq!(a.metrics[0].diverged, b.metrics[0].diverged);
}

/// Regression: tight envelopes (the barrier stiff for most of the run) made lavapipe drop the full
/// pipeline's dispatch of a stalling pair (~1000 steps of 16 sub-steps each) and the batch was
/// rerun with short dispatches, with a warning. A pair's full pipeline now has its own budget: the
/// batch completes on the first try and agrees with the mirror within the f64 conformance bounds.
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
fn tight_envelopes_complete_without_a_retry() {
    let g = gpu();
    let Backend::Gpu(ctx) = &g else {
        panic!("not a GPU backend")
    };
    let mut instances = flexsweep::bench::bench_instances(12);
    for (k, (_, inst)) in instances.iter_mut().enumerate() {
        inst.envelope.rho_inf = 0.004 + 0.0015 * k as f64;
        inst.envelope.beta = 0.25 - 0.01 * k as f64;
        inst.und = Default::default();
    }
    let batch = prepare_batch(
        &instances,
        &Numerics {
            horizon_s: 40.0,
            ..Numerics::default()
        },
        &[],
    )
    .unwrap();
    assert!(
        batch.setup.substeps >= 8,
        "the test needs sub-stepped stiff steps"
    );
    let before = ctx
        .retried_batches
        .load(std::sync::atomic::Ordering::Relaxed);
    let a = g.run(&batch, Precision::F64, &|_| {}).unwrap();
    assert_eq!(
        ctx.retried_batches
            .load(std::sync::atomic::Ordering::Relaxed),
        before,
        "the batch was retried"
    );
    let b = Backend::Cpu.run(&batch, Precision::F64, &|_| {}).unwrap();
    for (x, y) in a.metrics.iter().zip(&b.metrics) {
        assert!(
            y.first_violation_s.is_none(),
            "without delay the envelope holds"
        );
        assert_metrics_conform(x, y, "tight envelope");
    }
}
