//! `FLEXSWEEP_SKIP_GPU_TESTS=1` at build time sets `cfg(skip_gpu_tests)`: the GPU tests
//! (`tests/gpu.rs`, the `gpu_*` stamps of `tests/common/mod.rs`) are then ignored, and listed as
//! such, instead of failing without an adapter. Unset (CI), they run and fail without one.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(skip_gpu_tests)");
    println!("cargo::rerun-if-env-changed=FLEXSWEEP_SKIP_GPU_TESTS");
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var("FLEXSWEEP_SKIP_GPU_TESTS").as_deref() == Ok("1") {
        println!("cargo::rustc-cfg=skip_gpu_tests");
    }
}
