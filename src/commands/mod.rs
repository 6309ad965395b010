//! The command handlers of the `flexsweep` binary, one module per command: each holds its
//! command's arguments and the function that runs it; `main.rs` parses and dispatches.

pub mod bench;
pub mod check;
pub mod conform;
pub mod devices;
pub mod falsify;
pub mod merge;
pub mod modes;
pub mod paper;
pub mod plot;
pub mod run;
pub mod search;
pub mod simulate;

/// Where and in what precision kernels run (shared by every command that runs them).
#[derive(clap::Args)]
pub struct BackendArgs {
    /// `auto` (default: a hardware GPU if there is one, else the CPU backend, said on screen),
    /// `gpu` or `cpu`.
    #[arg(long, value_parser = ["auto", "gpu", "cpu"])]
    pub backend: Option<String>,
    /// Kernel precision (default f64).
    #[arg(long, value_parser = ["f64", "f32"])]
    pub precision: Option<String>,
}

impl BackendArgs {
    /// The backend asked for, `auto` when none was.
    pub fn backend(&self) -> String {
        self.backend.clone().unwrap_or_else(|| "auto".into())
    }
    /// The precision asked for, f64 when none was.
    pub fn precision(&self) -> Result<flexsweep::engine::Precision, String> {
        flexsweep::engine::Precision::parse(self.precision.as_deref().unwrap_or("f64"))
    }
}
