//! The command handlers of the `flexsweep` binary, one module per command: each holds its
//! command's arguments and the function that runs it; `main.rs` parses and dispatches.

#[macro_use]
pub mod console;
pub mod bench;
pub mod check;
pub mod cli;
pub mod conform;
pub mod devices;
pub mod falsify;
pub mod margin;
pub mod merge;
pub mod modes;
pub mod paper;
pub mod plot;
pub mod report;
pub mod run;
pub mod search;
pub mod simulate;

/// Where and in what precision kernels run (shared by every command that runs them).
#[derive(clap::Args)]
#[command(next_help_heading = "Backend")]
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
    pub fn precision(&self) -> flexsweep::Result<flexsweep::engine::Precision> {
        self.precision.as_deref().map_or(
            Ok(flexsweep::engine::Precision::F64),
            flexsweep::engine::Precision::parse,
        )
    }
}

/// The size of figure panels (shared by every command that draws: `simulate`, `run`, `plot`,
/// `search`, `falsify`, `paper`).
#[derive(clap::Args, Default)]
#[command(next_help_heading = "Figures")]
pub struct FigureArgs {
    /// Width of each figure panel, px (default 760).
    #[arg(long, value_parser = clap::value_parser!(u32).range(200..=8000))]
    pub figure_width: Option<u32>,
    /// Height of each figure panel, px (default 500).
    #[arg(long, value_parser = clap::value_parser!(u32).range(150..=8000))]
    pub figure_height: Option<u32>,
}

impl FigureArgs {
    /// Sets the panel size of every figure this process draws (nothing when neither was given).
    pub fn apply(&self) {
        flexsweep::plot::set_panel_size(self.figure_width, self.figure_height);
    }
}

/// What a command handler returns: a library error or a message of the binary's own, printed by
/// `main` as `error: {message}` with exit status 1.
pub type CmdResult = Result<(), Box<dyn std::error::Error>>;

/// The binary's observer: notes, warnings and status lines on stderr as `note: ...`,
/// `warning: ...` and the line itself, result lines on stdout, and progress as a bar on stderr
/// (indicatif: instances done, rate, time left) when stderr is a terminal.
pub struct Stderr {
    bar: std::sync::Mutex<Option<indicatif::ProgressBar>>,
}

/// The one instance (the interrupt handler needs a `'static` observer).
pub static STDERR: Stderr = Stderr {
    bar: std::sync::Mutex::new(None),
};

impl Stderr {
    fn with_bar(&self, f: impl FnOnce(&indicatif::ProgressBar)) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            f(b);
        }
    }
}

impl flexsweep::observe::Observer for Stderr {
    fn note(&self, text: &str) {
        errln!("note: {text}");
    }
    fn warn(&self, text: &str) {
        errln!("warning: {text}");
    }
    fn status(&self, text: &str) {
        errln!("{text}");
    }
    fn result(&self, text: &str) {
        outln!("{text}");
    }
    fn progress_start(&self, total: u64, done: u64) {
        use std::io::IsTerminal;
        if !std::io::stderr().is_terminal() {
            return;
        }
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template("  {bar:40} {human_pos}/{human_len} instances ({percent} %), {elapsed} elapsed, ~{eta} left")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_position(done);
        bar.reset_eta();
        *self.bar.lock().unwrap_or_else(|e| e.into_inner()) = Some(bar);
    }
    fn progress(&self, done: u64) {
        self.with_bar(|b| b.set_position(done));
    }
    fn progress_finish(&self) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish();
        }
    }
}
