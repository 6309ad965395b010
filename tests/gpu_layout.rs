//! The WGSL side of the shared layout, checked by naga reflection (no adapter needed): the kernel
//! parses and validates in both precisions, its uniform struct matches `StepUniforms` byte for
//! byte, the bindings are the ones the host binds, and each entry point's `@workgroup_size` is
//! the host's `WORKGROUP_SIZE`.

use flexsweep::gpu::{
    kernel_source, modal_kernel_source, StepUniforms, KERNEL_NAME, MODAL_KERNEL_NAME,
    WORKGROUP_SIZE,
};
use std::mem::{offset_of, size_of};

fn module(src: &str) -> naga::Module {
    let m =
        naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(src)));
    let caps = naga::valid::Capabilities::FLOAT64;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
        .validate(&m)
        .unwrap_or_else(|e| panic!("validation: {e:?}"));
    m
}

#[test]
fn kernel_validates_in_both_precisions_and_several_sizes() {
    for nodes in [2, 8, 16, 64] {
        module(&kernel_source::<f64>(nodes));
        module(&kernel_source::<f32>(nodes));
    }
    // The modal kernel from 1 to the largest mode count (rigid mode included in the slots).
    for slots in [2, 5, 7, flexsweep::scheme::modal::MAX_MODES + 1] {
        module(&modal_kernel_source::<f64>(slots));
        module(&modal_kernel_source::<f32>(slots));
    }
}

/// The host sizes dispatches as `n.div_ceil(WORKGROUP_SIZE)` workgroups: a shader whose
/// `@workgroup_size` differs would leave instances unrun, or run past the batch.
#[test]
fn workgroup_size_in_each_shader_is_the_hosts() {
    for (src, entry) in [
        (kernel_source::<f64>(16), KERNEL_NAME),
        (kernel_source::<f32>(16), KERNEL_NAME),
        (modal_kernel_source::<f64>(7), MODAL_KERNEL_NAME),
        (modal_kernel_source::<f32>(7), MODAL_KERNEL_NAME),
    ] {
        let m = module(&src);
        let ep = m
            .entry_points
            .iter()
            .find(|e| e.name == entry)
            .unwrap_or_else(|| panic!("no entry point `{entry}`"));
        assert_eq!(ep.workgroup_size, [WORKGROUP_SIZE, 1, 1], "`{entry}`");
        assert!(ep.workgroup_size_overrides.is_none(), "`{entry}`");
    }
}

#[test]
fn uniform_struct_matches_the_rust_one() {
    for src in [kernel_source::<f32>(16), modal_kernel_source::<f64>(7)] {
        uniform_matches(&src);
    }
}

fn uniform_matches(src: &str) {
    let m = module(src);
    let (_, var) = m
        .global_variables
        .iter()
        .find(|(_, v)| v.name.as_deref() == Some("dispatch"))
        .expect("uniform `dispatch`");
    assert_eq!(var.space, naga::AddressSpace::Uniform);
    let naga::TypeInner::Struct { members, span } = &m.types[var.ty].inner else {
        panic!("not a struct")
    };
    assert_eq!(*span as usize, size_of::<StepUniforms>());
    let rust = [
        ("n_instances", offset_of!(StepUniforms, n_instances)),
        ("step0", offset_of!(StepUniforms, step0)),
        ("step_count", offset_of!(StepUniforms, step_count)),
        ("last_step", offset_of!(StepUniforms, last_step)),
        ("residual_start", offset_of!(StepUniforms, residual_start)),
        ("decimate", offset_of!(StepUniforms, decimate)),
        ("traj_samples", offset_of!(StepUniforms, traj_samples)),
        ("ring_slots", offset_of!(StepUniforms, ring_slots)),
        ("pair_budget", offset_of!(StepUniforms, pair_budget)),
    ];
    assert_eq!(members.len(), rust.len());
    for (mem, (name, off)) in members.iter().zip(rust) {
        assert_eq!(mem.name.as_deref(), Some(name));
        assert_eq!(mem.offset as usize, off, "{name}");
        assert!(
            matches!(
                m.types[mem.ty].inner,
                naga::TypeInner::Scalar(naga::Scalar::U32)
            ),
            "{name} must be u32"
        );
    }
}

#[test]
fn bindings_are_the_ones_the_host_binds() {
    const FD: &[&str] = &[
        "0:0:dispatch",
        "0:1:params",
        "0:2:uparams",
        "0:3:state",
        "0:4:metrics",
        "0:5:ring",
        "0:6:traj",
    ];
    // The modal kernel also has the stalling pipeline's resume points (binding 7, u32).
    const MODAL: &[&str] = &[
        "0:0:dispatch",
        "0:1:params",
        "0:2:uparams",
        "0:3:state",
        "0:4:metrics",
        "0:5:ring",
        "0:6:traj",
        "0:7:resume",
    ];
    for (src, width, entry, want_names) in [
        (kernel_source::<f64>(16), 8, KERNEL_NAME, FD),
        (kernel_source::<f32>(16), 4, KERNEL_NAME, FD),
        (modal_kernel_source::<f64>(7), 8, MODAL_KERNEL_NAME, MODAL),
        (modal_kernel_source::<f32>(7), 4, MODAL_KERNEL_NAME, MODAL),
    ] {
        let m = module(&src);
        let mut found = Vec::new();
        for (_, v) in m.global_variables.iter() {
            if let Some(b) = &v.binding {
                found.push((b.group, b.binding, v.name.clone().unwrap()));
                if b.binding > 0 {
                    let naga::TypeInner::Array { base, stride, .. } = m.types[v.ty].inner else {
                        panic!("{:?} not an array", v.name)
                    };
                    let want = if matches!(v.name.as_deref(), Some("uparams" | "resume")) {
                        4
                    } else {
                        width
                    };
                    assert_eq!(stride, want, "{:?}", v.name);
                    let _ = base;
                }
            }
        }
        found.sort();
        let names: Vec<_> = found
            .iter()
            .map(|(g, b, n)| format!("{g}:{b}:{n}"))
            .collect();
        assert_eq!(names, want_names);
        assert!(m.entry_points.iter().any(|e| e.name == entry));
    }
}
