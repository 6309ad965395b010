//! The kernels: the R-generic CPU mirror of every WGSL file in `shaders/`, one Rust file per WGSL
//! file, of the same path and stem (`shaders/X.wgsl` <-> `src/kernels/X.rs`), with the same
//! functions in the same operation order, and the assembly of each kernel's complete source.
//!
//! | WGSL | mirror |
//! |---|---|
//! | `shaders/step.wgsl` (FD kernel) | [`step`] |
//! | `shaders/modal.wgsl` (modal kernel) | [`modal`] |
//! | `shaders/shared/prelude_f64.wgsl`, `prelude_f32.wgsl` | [`shared::prelude`] |
//! | `shaders/shared/modal_time_f64.wgsl`, `modal_time_f32.wgsl` | [`shared::modal_time`] |
//! | `shaders/shared/portable.wgsl` | [`shared::portable`] |
//! | `shaders/shared/noise.wgsl` | [`shared::noise`] |
//! | `shaders/shared/envelope.wgsl` | [`shared::envelope`] |
//! | `shaders/shared/control.wgsl` | [`shared::control`] |
//! | `shaders/shared/metrics.wgsl` | [`shared::metrics`] |
//!
//! The shared functions read no kernel global: as their mirrors, they take the tables they use as
//! arguments (WGSL `ptr<private, ...>` for the accumulator `m` and the instance's tables `pr`,
//! `st`, whose types each kernel file names `Params` and `State`).
//!
//! Two pairs of WGSL files share one mirror: the f64/f32 preludes and the f64/f32 modal time
//! functions. WGSL has no generics, so each precision has its file; the mirror is generic over
//! [`crate::real::Real`] and tells the two apart by `Real::TIME_FUNCTIONS_AFRESH`. The stem rule is
//! then "the WGSL stem less its `_f64` / `_f32` suffix".
//!
//! The part list, which files make a kernel and in which order, is `shaders/parts.rs` (mounted
//! here as [`parts`]); [`fd_source`] and [`modal_source`] prepend the constants generated from the
//! layouts (`crate::scheme::layout`, `crate::scheme::modal::layout`). `crate::gpu` only asks for
//! a kernel's source.

// The mirrors spell each statement as its WGSL line does, so that a mirror and its shader read
// side by side line for line: WGSL's updates are written `x = x + y` and its tests `n % k == 0u`.
#![allow(
    clippy::assign_op_pattern,
    clippy::manual_is_multiple_of,
    reason = "the mirrors keep the WGSL's spelling, statement for statement"
)]

use crate::real::{Precision, Real};

pub mod modal;
#[path = "../../shaders/parts.rs"]
pub mod parts;
pub mod sampled;
pub mod shared;
pub mod step;

/// The complete WGSL source of the FD kernel (`shaders/step.wgsl`) for precision `R` and `nodes`
/// FD nodes: the generated layout constants, `const NODES`, then [`parts::fd_parts`].
pub fn fd_source<R: Real>(nodes: usize) -> String {
    let mut src = crate::scheme::layout::wgsl_constants();
    src.push_str(&format!("const NODES: u32 = {nodes}u;\n"));
    join(&mut src, &parts::fd_parts(R::PRECISION));
    src
}

/// The complete WGSL source of the modal kernel (`shaders/modal.wgsl`) for precision `R` and
/// `slots` mode slots: the generated layout constants and the torque solve's constants, then
/// [`parts::modal_parts`]. Its loops are still rolled (`crate::gpu` unrolls them).
pub fn modal_source<R: Real>(slots: usize) -> String {
    use modal::{newton_tolerances, NEWTON_MAX_ITER, TIME_RESYNC_STEPS};
    let mut src = crate::scheme::modal::layout::wgsl_constants(slots);
    let (rel, rel_cubic, abs) = newton_tolerances::<R>();
    src.push_str(&format!("const NEWTON_MAX_ITER: u32 = {NEWTON_MAX_ITER}u;\nconst TIME_RESYNC_STEPS: u32 = {TIME_RESYNC_STEPS}u;\n"));
    let lit = |x: R| match R::PRECISION {
        Precision::F64 => format!("{:?}lf", x.to_f64()),
        Precision::F32 => format!("{:?}f", x.to_f64() as f32),
    };
    join(&mut src, &parts::modal_parts(R::PRECISION));
    src.push_str(&format!("\nconst NEWTON_REL: real = {};\nconst HALLEY_REL: real = {};\nconst NEWTON_ABS: real = {};\n", lit(rel), lit(rel_cubic), lit(abs)));
    src
}

fn join(src: &mut String, parts: &[&str]) {
    for part in parts {
        src.push('\n');
        src.push_str(part);
    }
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files(&path, ext, out);
            } else if path.extension().is_some_and(|e| e == ext) {
                out.push(path);
            }
        }
    }

    /// The leading comment block of a file (`//` lines; `//!` in Rust).
    fn header(path: &Path) -> String {
        let text = std::fs::read_to_string(path).unwrap();
        text.lines()
            .take_while(|l| l.starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// `shaders/D/X_f64.wgsl` -> `src/kernels/D/X.rs` (the precision suffix dropped).
    fn mirror_of(rel: &Path) -> PathBuf {
        let stem = rel.file_stem().unwrap().to_str().unwrap();
        let stem = stem
            .strip_suffix("_f64")
            .or_else(|| stem.strip_suffix("_f32"))
            .unwrap_or(stem);
        Path::new("src/kernels")
            .join(rel.parent().unwrap())
            .join(format!("{stem}.rs"))
    }

    #[test]
    fn every_shader_has_its_mirror_and_each_names_the_other() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut shaders = Vec::new();
        files(&root.join("shaders"), "wgsl", &mut shaders);
        assert!(shaders.len() >= 11, "found {} WGSL files", shaders.len());
        let mut mirrored = std::collections::BTreeSet::new();
        for path in &shaders {
            let rel = path.strip_prefix(root.join("shaders")).unwrap();
            let wgsl = format!("shaders/{}", rel.to_str().unwrap());
            let mirror = mirror_of(rel);
            let mirror_name = mirror.to_str().unwrap().to_string();
            assert!(
                root.join(&mirror).is_file(),
                "{wgsl} has no mirror {mirror_name}"
            );
            assert!(
                header(&root.join(&mirror)).contains(&format!("`{wgsl}`")),
                "{mirror_name}'s header does not name `{wgsl}`"
            );
            assert!(
                header(path).contains(&mirror_name),
                "{wgsl}'s header does not name its mirror {mirror_name}"
            );
            mirrored.insert(mirror);
        }
        // And back: every file here but this one and the folders' mod.rs mirrors a WGSL file.
        let mut rust = Vec::new();
        files(&root.join("src/kernels"), "rs", &mut rust);
        for path in rust {
            let rel = path.strip_prefix(root).unwrap().to_path_buf();
            if rel.file_name().unwrap() != "mod.rs" {
                assert!(
                    mirrored.contains(&rel),
                    "{} mirrors no WGSL file",
                    rel.display()
                );
            }
        }
    }
}
