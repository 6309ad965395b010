//! Ctrl-C (SIGINT) and SIGTERM for commands that write results as they go: the first signal asks
//! the run to stop after the work in flight (at most a few seconds: `run` checkpoints in chunks of
//! about [`crate::sweep::run::CHECKPOINT_S`]), a second one stops the process at once.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once per process; later calls do nothing).
pub fn install() {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if REQUESTED.swap(true, Ordering::SeqCst) {
                eprintln!("\nstopped at once: finished batches are kept; --resume continues");
                std::process::exit(130);
            }
            eprintln!("\ninterrupt: stopping after the batch in flight (a few seconds; press again to stop at once)");
        });
    });
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
