//! The per-sample quantities, declared once: every backend hands the accumulator one
//! [`crate::kernels::shared::metrics::Sample`] per step, and `with_sample_fields!` is the one list
//! of its fields. Generated from it: the Rust `Sample<R>`, the lane groups' `SampleLanes<R, W>`
//! ([`crate::cpu::lanes_metrics`]), the WGSL `struct Sample` ([`wgsl_struct`], prepended to every
//! kernel with the slot constants), which the WGSL producers set field by field, by name.
//! `tests/sample_layout.rs` compares the WGSL struct naga parses with [`SAMPLE_FIELDS`] and checks
//! that every producer sets each field once. Adding a field: docs/adding-a-metric.md.

/// Calls `$then!` with the fields of a sample, in order: `n: u32` first (the step index, which a
/// lane group shares), then `name: Type;` with `Type` one of `R` (a real: WGSL `real`), `bool`.
/// Each field's doc comment says what it holds and its unit.
macro_rules! with_sample_fields {
    ($then:ident) => {
        $then! {
            /// Step index n (t = n dt).
            n: u32;
            /// Time, s.
            t: R;
            /// True attitude error e = theta - theta_d, rad (the envelope is judged on the true
            /// error).
            e: R;
            /// Envelope rho(t), rad.
            rho: R;
            /// Tip deflection w(l, t), m.
            w_tip: R;
            /// Applied hub torque, N m (right limit at t).
            tau: R;
            /// Applied torque's left limit at t (differs from `tau` only where the delayed torque
            /// switches on), N m: the effort integral takes the half interval before t with it.
            tau_left: R;
            /// Applied tip force (the boundary control at w(l)), N; 0 under PID.
            f: R;
            /// Whether the controller's barrier clamp was active at this sample.
            clamped: bool;
            /// Whether the actuator limited the applied torque at this sample (`act.*`).
            limited: bool;
            /// Whether the thrusters' limit decided the tip force at this sample (`act.f_max_n`).
            f_limited: bool;
        }
    };
}
pub(crate) use with_sample_fields;

/// Declares [`SAMPLE_FIELDS`] from [`with_sample_fields`].
macro_rules! field_list {
    ($( $(#[$doc:meta])* $name:ident: $ty:ident; )*) => {
        /// Every field of a sample, in declaration order: (name, Rust type: `u32`, `R`, `bool`).
        pub const SAMPLE_FIELDS: &[(&str, &str)] = &[$( (stringify!($name), stringify!($ty)) ),*];
    };
}
with_sample_fields!(field_list);

/// The WGSL type of a field of Rust type `rust` (`R` is the kernel's precision alias `real`).
pub fn wgsl_type(rust: &str) -> &'static str {
    match rust {
        "R" => "real",
        "u32" => "u32",
        "bool" => "bool",
        other => panic!("sample field type `{other}` has no WGSL type"),
    }
}

/// The WGSL `struct Sample`, field for field [`SAMPLE_FIELDS`].
pub fn wgsl_struct() -> String {
    let mut out = String::from(
        "// Generated from src/metrics/sample.rs: do not edit. Producers set it field by field, by name.\nstruct Sample {\n",
    );
    for (name, ty) in SAMPLE_FIELDS {
        out.push_str(&format!("    {name}: {},\n", wgsl_type(ty)));
    }
    out.push_str("}\n");
    out
}
