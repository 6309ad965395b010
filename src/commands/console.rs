//! Every line the binary prints goes through here (the `outln!`, `out!` and `errln!` macros),
//! never through `println!`, which panics when its stream cannot be written. A closed pipe
//! (`flexsweep devices | head -c1`) is what a reader that has seen enough does: the rest of that
//! stream is dropped quietly and the command finishes its work. Any other failure (a full disk
//! behind `> /dev/full`) is remembered and ends the process with exit status 1 once the command is
//! done, so the files it writes are never cut short by its messages.

use std::io::Write;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Mutex;

/// A stream's state: still written, or given up on (its reader left, or it failed).
const OPEN: u8 = 0;
const CLOSED: u8 = 1;

static STDOUT_STATE: AtomicU8 = AtomicU8::new(OPEN);
static STDERR_STATE: AtomicU8 = AtomicU8::new(OPEN);
/// The first failure other than a closed pipe: which stream, and why.
static FAILURE: Mutex<Option<String>> = Mutex::new(None);

/// Which standard stream a line goes to.
#[derive(Clone, Copy)]
pub enum Stream {
    /// Results.
    Stdout,
    /// Notes, warnings, status lines and errors.
    Stderr,
}

impl Stream {
    fn state(self) -> &'static AtomicU8 {
        match self {
            Stream::Stdout => &STDOUT_STATE,
            Stream::Stderr => &STDERR_STATE,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Stream::Stdout => "stdout",
            Stream::Stderr => "stderr",
        }
    }
    fn write_all(self, bytes: &[u8]) -> std::io::Result<()> {
        match self {
            Stream::Stdout => {
                let mut out = std::io::stdout().lock();
                out.write_all(bytes).and_then(|()| out.flush())
            }
            Stream::Stderr => std::io::stderr().lock().write_all(bytes),
        }
    }
}

/// Writes `text` to `stream` as one piece; a failure closes the stream (see the module doc).
pub fn write(stream: Stream, text: &str) {
    if stream.state().load(Ordering::SeqCst) != OPEN {
        return;
    }
    if let Err(e) = stream.write_all(text.as_bytes()) {
        stream.state().store(CLOSED, Ordering::SeqCst);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            let mut failure = FAILURE.lock().unwrap_or_else(|p| p.into_inner());
            failure.get_or_insert_with(|| format!("cannot write to {}: {e}", stream.name()));
        }
    }
}

/// The first write failure other than a closed pipe, as a message (`cannot write to stdout:
/// No space left on device (os error 28)`), after flushing stdout; `None` when all went out.
pub fn failure() -> Option<String> {
    write(Stream::Stdout, "");
    FAILURE.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// A line on stdout (a `println!` that never panics).
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::commands::console::write(
            $crate::commands::console::Stream::Stdout,
            &format!("{}\n", format_args!($($arg)*)),
        )
    };
}

/// Text on stdout as it is (a `print!` that never panics).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::commands::console::write(
            $crate::commands::console::Stream::Stdout,
            &format!($($arg)*),
        )
    };
}

/// A line on stderr (an `eprintln!` that never panics).
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::commands::console::write(
            $crate::commands::console::Stream::Stderr,
            &format!("{}\n", format_args!($($arg)*)),
        )
    };
}
