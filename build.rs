//! `FLEXSWEEP_SKIP_GPU_TESTS=1` at build time sets `cfg(skip_gpu_tests)`: the GPU tests
//! (`tests/gpu.rs`, the `gpu_*` stamps of `tests/common/mod.rs`) are then ignored, and listed as
//! such, instead of failing without an adapter. Unset (CI), they run and fail without one.
//! `FLEXSWEEP_SKIP_BROWSER_TESTS=1` likewise sets `cfg(skip_browser_tests)`: the headless-Chromium
//! tests of `tests/report.rs` are ignored instead of failing without a browser; CI never sets it.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(skip_gpu_tests)");
    println!("cargo::rerun-if-env-changed=FLEXSWEEP_SKIP_GPU_TESTS");
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var("FLEXSWEEP_SKIP_GPU_TESTS").as_deref() == Ok("1") {
        println!("cargo::rustc-cfg=skip_gpu_tests");
    }
    println!("cargo::rustc-check-cfg=cfg(skip_browser_tests)");
    println!("cargo::rerun-if-env-changed=FLEXSWEEP_SKIP_BROWSER_TESTS");
    if std::env::var("FLEXSWEEP_SKIP_BROWSER_TESTS").as_deref() == Ok("1") {
        println!("cargo::rustc-cfg=skip_browser_tests");
    }
}
