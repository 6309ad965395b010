//! The per-sample quantities and the peaks, declared once (`src/metrics/sample.rs`, and the
//! `[peak ...]` rows of the metric registry, `src/metrics/registry.rs`), checked where the
//! executors use them: the WGSL `struct Sample` of every assembled kernel, parsed by naga (no
//! adapter needed), has the Rust declaration's fields in its order with the kernel precision's
//! types; every WGSL producer sets each field by name; and every executor (the CPU mirror, the
//! WGSL kernels, the CPU lanes) has one producer line per peak, in peak order.

use flexsweep::gpu::{kernel_source, modal_kernel_source};
use flexsweep::metrics::sample::SAMPLE_FIELDS;
use flexsweep::metrics::{PEAKS, PEAK_NAMED};
use std::path::Path;

fn module(src: &str) -> naga::Module {
    let m =
        naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::FLOAT64,
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("validation: {e:?}"));
    m
}

/// The naga scalar of a declared field type in a kernel of `real_width` bytes.
fn scalar_of(rust: &str, real_width: u8) -> naga::Scalar {
    match rust {
        "R" => naga::Scalar {
            kind: naga::ScalarKind::Float,
            width: real_width,
        },
        "u32" => naga::Scalar::U32,
        "bool" => naga::Scalar::BOOL,
        other => panic!("undeclared field type `{other}`"),
    }
}

#[test]
fn wgsl_sample_struct_is_the_rust_declaration() {
    for (src, width, which) in [
        (kernel_source::<f64>(16), 8, "fd f64"),
        (kernel_source::<f32>(16), 4, "fd f32"),
        (modal_kernel_source::<f64>(7), 8, "modal f64"),
        (modal_kernel_source::<f32>(7), 4, "modal f32"),
    ] {
        let m = module(&src);
        let samples: Vec<_> = m
            .types
            .iter()
            .filter(|(_, t)| t.name.as_deref() == Some("Sample"))
            .collect();
        assert_eq!(samples.len(), 1, "{which}: one `struct Sample`");
        let naga::TypeInner::Struct { members, .. } = &samples[0].1.inner else {
            panic!("{which}: `Sample` is not a struct")
        };
        let wgsl: Vec<(String, naga::TypeInner)> = members
            .iter()
            .map(|mb| (mb.name.clone().unwrap(), m.types[mb.ty].inner.clone()))
            .collect();
        let rust: Vec<(String, naga::TypeInner)> = SAMPLE_FIELDS
            .iter()
            .map(|(name, ty)| {
                (
                    name.to_string(),
                    naga::TypeInner::Scalar(scalar_of(ty, width)),
                )
            })
            .collect();
        assert_eq!(wgsl, rust, "{which}: WGSL `Sample` vs the Rust declaration");
    }
}

/// The trailing `// NAME` comments of the lines of function `name`'s body in `text`: the peak
/// each producer line computes.
fn producer_lines(text: &str, name: &str) -> Vec<String> {
    let start = text
        .find(&format!("fn {name}"))
        .unwrap_or_else(|| panic!("no `fn {name}`"));
    let body = &text[start..];
    let end = body.find("\n}").expect("end of the function");
    body[..end]
        .lines()
        .filter_map(|l| l.split_once("// ").map(|(_, c)| c))
        .map(|c| c.split_whitespace().next().unwrap_or("").to_string())
        .filter(|c| PEAK_NAMED.iter().any(|(n, _)| n == c))
        .collect()
}

/// A new peak is one registry row marked `[peak ...]` plus one producer line per executor: this
/// fails until each executor has it (the arrays' lengths, `peak::COUNT`, fail to compile in Rust
/// and to validate in WGSL before that; this names the executor and the order).
#[test]
fn every_executor_has_one_producer_line_per_peak() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let want: Vec<String> = PEAK_NAMED.iter().map(|(n, _)| n.to_string()).collect();
    for (file, function) in [
        ("src/kernels/shared/metrics.rs", "peak_values"),
        ("shaders/shared/metrics.wgsl", "peak_values"),
        ("src/cpu/lanes_metrics.rs", "peak_values_lanes"),
    ] {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        assert_eq!(
            producer_lines(&text, function),
            want,
            "{file} `{function}`: one line per peak, in peak order"
        );
    }
    for (k, s) in PEAKS.iter().enumerate() {
        assert!(!PEAKS[..k].contains(s), "peak {k} tracks a slot twice");
    }
}

/// The WGSL kernels build their `Sample` by name, never positionally (naga would not catch two
/// swapped reals): each producer declares `var sample: Sample;` once and then sets every declared
/// field exactly once (a field left out would silently read 0). Fails until a new field is set in
/// each kernel.
#[test]
fn wgsl_producers_set_every_sample_field_by_name() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for file in ["shaders/step.wgsl", "shaders/modal.wgsl"] {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        assert_eq!(
            text.matches("var sample: Sample;").count(),
            1,
            "{file}: one named `Sample`"
        );
        assert!(
            !text.contains("Sample("),
            "{file}: a positional `Sample(...)`"
        );
        for (name, _) in SAMPLE_FIELDS {
            let set = text.matches(&format!("sample.{name} = ")).count();
            assert_eq!(set, 1, "{file}: `sample.{name}` set {set} times");
        }
        for line in text.lines().map(str::trim) {
            if let Some((field, _)) = line
                .strip_prefix("sample.")
                .and_then(|r| r.split_once(" = "))
            {
                assert!(
                    SAMPLE_FIELDS.iter().any(|(n, _)| *n == field),
                    "{file}: `sample.{field}` is not a declared field"
                );
            }
        }
    }
    for dir in ["shaders", "shaders/shared"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let text = std::fs::read_to_string(&path).unwrap();
                assert!(
                    !text.contains("Sample("),
                    "{path:?}: a positional `Sample(...)`"
                );
            }
        }
    }
}

/// Every peak-tracked maximum reaches `metrics.csv`: a marker in its slot comes out as the value
/// of some registry metric (`Metrics::from_slots` reads it and a `METRICS` row writes it). Fails
/// for a new peak until its registry row is there.
#[test]
fn every_peak_is_a_registry_metric() {
    use flexsweep::kernels::shared::metrics::metrics_init;
    use flexsweep::metrics::{Metrics, METRICS};
    let marker = 12345.0;
    for (name, k) in PEAK_NAMED {
        let mut m = metrics_init::<f64>();
        m[PEAKS[k]] = marker;
        let r = Metrics::from_slots(&m);
        assert!(
            METRICS
                .iter()
                .any(|d| (d.value)(&r).is_some_and(|x| x.abs() == marker)),
            "peak `{name}`: no registry metric reads its slot"
        );
    }
}
