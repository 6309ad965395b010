//! Ctrl-C (SIGINT) and SIGTERM for commands that write results as they go: the first signal asks
//! the run to stop after the work in flight (at most a few seconds: `run` checkpoints in chunks of
//! about [`crate::sweep::run::CHECKPOINT_S`]), a second one is the caller's to act on (the binary
//! says so and stops the process at once).

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Which signal of a run arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// The first: a stop after the work in flight is now requested (see [`requested`]).
    First,
    /// A later one: the user wants to stop at once.
    Again,
}

/// Installs the handler (once per process; later calls do nothing). `on_signal` is called on
/// every signal, after the stop is recorded; it decides what to say and whether to exit.
pub fn install(on_signal: impl Fn(Signal) + Send + 'static) {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let _ = ctrlc::set_handler(move || {
            let again = REQUESTED.swap(true, Ordering::SeqCst);
            on_signal(if again { Signal::Again } else { Signal::First });
        });
    });
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Asks the run in progress to stop after the work in flight, as a first signal does: for callers
/// that learn of the stop themselves (the Python module polls Python's own SIGINT handling).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Forgets an earlier stop request, so that a later run in the same process runs (a library
/// caller's process outlives one run; the binary's does not need it).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}
