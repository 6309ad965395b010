//! The kernels' WGSL as the GPU compiles it: the complete source from [`crate::kernels`] (which
//! owns the part list and the generated constants), and for the modal kernel passed through the
//! unroller of loops over constant bounds.

use crate::real::Real;
use crate::scheme::{BatchSetup, KernelScheme};

/// Entry point of `shaders/step.wgsl` (FD).
pub const KERNEL_NAME: &str = "step_main";
/// Entry point of `shaders/modal.wgsl`.
pub const MODAL_KERNEL_NAME: &str = "modal_main";

/// The complete WGSL source of the FD step kernel for precision `R` and `nodes` FD nodes.
pub fn kernel_source<R: Real>(nodes: usize) -> String {
    crate::kernels::fd_source::<R>(nodes)
}

/// The complete WGSL source of the modal kernel for precision `R` and `slots` mode slots, its
/// loops over constant bounds unrolled.
pub fn modal_kernel_source<R: Real>(slots: usize) -> String {
    unroll_constant_loops(&crate::kernels::modal_source::<R>(slots))
}

/// The loop header the unroller knows, up to its bound: `for (var k = 0u; k < BOUND; k = k + 1u) {`.
const LOOP_HEAD: &str = "for (var k = 0u; k < ";
const LOOP_TAIL: &str = "; k = k + 1u) {";

/// Unrolls every loop `for (var k = 0u; k < BOUND; k = k + 1u) { body }` whose BOUND is a `u32`
/// constant of the generated source (or a product `A * B` of two) into blocks
/// `{ let k = 0u; body } { let k = 1u; body } ...`; other loops are left as written. With constant
/// indices the private arrays (the instance's tables, state, modes and metrics) stay in registers
/// on drivers that keep dynamically indexed private arrays in memory (lavapipe: unrolling the mode
/// loops made the modal kernel 1.6-2x faster, unrolling the table loads and stores as well another
/// 1.25-1.6x). Same operations in the same order, so the mirror's loops are still its mirror.
fn unroll_constant_loops(src: &str) -> String {
    let consts: std::collections::HashMap<&str, usize> = src
        .lines()
        .filter_map(|l| {
            let (name, rest) = l.trim().strip_prefix("const ")?.split_once(": u32 = ")?;
            Some((name, rest.strip_suffix("u;")?.parse().ok()?))
        })
        .collect();
    unroll_loops_with(src, &|bound: &str| match bound.split_once('*') {
        Some((a, b)) => Some(consts.get(a.trim())? * consts.get(b.trim())?),
        None => consts.get(bound.trim()).copied(),
    })
}

fn unroll_loops_with(src: &str, bound_value: &dyn Fn(&str) -> Option<usize>) -> String {
    let mut out = String::with_capacity(src.len() * 2);
    let mut rest = src;
    while let Some(start) = rest.find(LOOP_HEAD) {
        let after = &rest[start + LOOP_HEAD.len()..];
        let count = after
            .find(LOOP_TAIL)
            .filter(|&end| !after[..end].contains(['\n', ';']))
            .and_then(|end| Some((end, bound_value(&after[..end])?)));
        let Some((bound_len, count)) = count else {
            out.push_str(&rest[..start + LOOP_HEAD.len()]);
            rest = after;
            continue;
        };
        out.push_str(&rest[..start]);
        let body_start = start + LOOP_HEAD.len() + bound_len + LOOP_TAIL.len();
        let mut depth = 1usize;
        let mut end = rest.len();
        for (i, ch) in rest[body_start..].char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                _ => {}
            }
            if depth == 0 {
                end = body_start + i;
                break;
            }
        }
        assert!(end < rest.len(), "unbalanced braces in a kernel loop body");
        let body = unroll_loops_with(&rest[body_start..end], bound_value);
        for k in 0..count {
            out.push_str(&format!("{{ let k = {k}u;{body}}}\n"));
        }
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    out
}

/// The entry point of a scheme's kernel.
pub fn entry_point(scheme: KernelScheme) -> &'static str {
    match scheme {
        KernelScheme::Fd => KERNEL_NAME,
        KernelScheme::Modal => MODAL_KERNEL_NAME,
    }
}

/// Kernel source and entry point for a batch's scheme.
pub fn batch_kernel<R: Real>(setup: &BatchSetup) -> (String, &'static str) {
    let source = match setup.scheme {
        KernelScheme::Fd => kernel_source::<R>(setup.nodes),
        KernelScheme::Modal => modal_kernel_source::<R>(setup.slots),
    };
    (source, entry_point(setup.scheme))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_loops_are_unrolled_and_others_kept() {
        let src = "const N: u32 = 2u;\nconst M: u32 = 3u;\nfn f() {\n    for (var k = 0u; k < N; k = k + 1u) { a[k] = 1.0; for (var k = 0u; k < M; k = k + 1u) { b[k] = 2.0; } }\n    for (var k = 0u; k < n_runtime; k = k + 1u) { c[k] = 0.0; }\n    for (var k = 0u; k < N * M; k = k + 1u) { d[k] = 3.0; }\n}\n";
        let out = unroll_constant_loops(src);
        // Two outer copies, each with three inner copies; the runtime-bound loop is untouched.
        assert_eq!(out.matches("a[k] = 1.0;").count(), 2);
        assert_eq!(out.matches("b[k] = 2.0;").count(), 6);
        assert_eq!(out.matches("d[k] = 3.0;").count(), 6);
        assert!(out.contains("for (var k = 0u; k < n_runtime; k = k + 1u) { c[k] = 0.0; }"));
        assert!(out.contains("{ let k = 1u; a[k] = 1.0; { let k = 0u; b[k] = 2.0; }"));
        assert!(out.contains("{ let k = 2u; b[k] = 2.0; }"));
        assert!(!out.contains("k < N;") && !out.contains("k < M;") && !out.contains("k < N * M;"));
    }

    #[test]
    fn the_modal_kernel_keeps_no_loop_over_a_constant_bound() {
        for slots in [2, 9] {
            let src = modal_kernel_source::<f64>(slots);
            for bound in [
                "MODE_SLOTS;",
                "P_MODE0;",
                "MODE_SLOTS * MC;",
                "U_COUNT;",
                "S_X0;",
                "M_COUNT;",
            ] {
                assert!(
                    !src.contains(&format!("{LOOP_HEAD}{bound}")),
                    "loop over {bound} left rolled ({slots} slots)"
                );
            }
        }
    }
}
