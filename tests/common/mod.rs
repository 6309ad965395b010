//! Shared by the integration tests that run one body per backend and precision (`mod common;`):
//! the [`stamp!`] macro and the backends it hands to the bodies.
//!
//! GPU tests run on a real adapter (Mesa's lavapipe counts). Without one they FAIL, loudly. Built
//! with `FLEXSWEEP_SKIP_GPU_TESTS=1` in the environment (`build.rs` then sets `cfg(skip_gpu_tests)`)
//! they are ignored instead, and `cargo test` lists them as ignored; CI never sets it.

#![allow(dead_code, unused_macros, unused_imports)]

pub mod targets;
pub mod truth;

use flexsweep::engine::Backend;

/// The GPU backend on the default adapter. Panics without one: a GPU test without an adapter fails.
pub fn gpu() -> Backend {
    match Backend::open("gpu") {
        Ok((b, _)) => b,
        Err(e) => panic!(
            "GPU tests need an adapter ({e}). Install one (e.g. apt-get install mesa-vulkan-drivers) or build the tests with FLEXSWEEP_SKIP_GPU_TESTS=1 to ignore them explicitly."
        ),
    }
}

/// The backend a stamp names: `cpu` (the CPU backend, `Backend::Cpu`) or `gpu` ([`gpu`]).
pub fn backend(name: &str) -> Backend {
    match name {
        "cpu" => Backend::Cpu,
        "gpu" => gpu(),
        _ => panic!("no backend {name}"),
    }
}

/// One test per backend x precision from one body, so a failure names the combination:
///
/// ```ignore
/// stamp! {
///     /// What the test checks.
///     fn name(backend, precision) for cpu_f64, cpu_f32, gpu_f64, gpu_f32 {
///         // `backend: Backend`, `precision: Precision`
///     }
/// }
/// ```
///
/// makes a module `name` with the tests `name::cpu_f64`, `name::cpu_f32`, `name::gpu_f64` and
/// `name::gpu_f32` (any subset, listed after `for`: only what is run per combination is stamped).
/// The module sees the test file's items (`use super::*`). The `gpu_*` tests are
/// `#[cfg_attr(skip_gpu_tests, ignore)]`: ignored when built with `FLEXSWEEP_SKIP_GPU_TESTS=1`,
/// failing without an adapter otherwise.
macro_rules! stamp {
    ($(#[$meta:meta])* fn $name:ident($b:ident, $p:ident) for $($combo:ident),+ $body:block) => {
        $(#[$meta])*
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            $($crate::common::stamp!(@one $combo, $b, $p, $body);)+
        }
    };
    (@one cpu_f64, $b:ident, $p:ident, $body:block) => {
        #[test]
        fn cpu_f64() {
            let $b: ::flexsweep::engine::Backend = $crate::common::backend("cpu");
            let $p = ::flexsweep::engine::Precision::F64;
            $body
        }
    };
    (@one cpu_f32, $b:ident, $p:ident, $body:block) => {
        #[test]
        fn cpu_f32() {
            let $b: ::flexsweep::engine::Backend = $crate::common::backend("cpu");
            let $p = ::flexsweep::engine::Precision::F32;
            $body
        }
    };
    (@one gpu_f64, $b:ident, $p:ident, $body:block) => {
        #[test]
        #[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
        fn gpu_f64() {
            let $b: ::flexsweep::engine::Backend = $crate::common::backend("gpu");
            let $p = ::flexsweep::engine::Precision::F64;
            $body
        }
    };
    (@one gpu_f32, $b:ident, $p:ident, $body:block) => {
        #[test]
        #[cfg_attr(skip_gpu_tests, ignore = "FLEXSWEEP_SKIP_GPU_TESTS=1")]
        fn gpu_f32() {
            let $b: ::flexsweep::engine::Backend = $crate::common::backend("gpu");
            let $p = ::flexsweep::engine::Precision::F32;
            $body
        }
    };
}
pub(crate) use stamp;
