//! The modal kernel scheme (the default of the kernel tier; DESIGN.md §7): the plant in the
//! mass-normalised modes of the hub + two-beam system, rigid mode included (`modes.rs`, closed form),
//! truncated to a mode count chosen from a stated error target, every mode propagated exactly over
//! a step (`prepare.rs`), and the end-of-step torque solved implicitly from a monotone scalar
//! equation so that a step cannot jump through the envelope the continuous law keeps
//! ([`crate::kernels::modal`]).
//!
//! The CPU mirror of `shaders/modal.wgsl` (same names, same operation order) is
//! [`crate::kernels::modal`].
//! [`crate::cpu::lanes`] runs the same operations on many instances per core at once (the CPU backend).

pub mod layout;
pub mod modes;
pub mod plan;
pub mod prepare;

pub use modes::MAX_MODES;
pub use prepare::MODE_TRUNCATION_TARGET;

/// The batch setup of a modal batch (the shared [`crate::scheme::BatchSetup`], with `slots` and `substeps`).
pub type ModalSetup = crate::scheme::BatchSetup;
