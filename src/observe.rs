//! How the library tells its caller what is happening: notes (which backend `auto` chose and
//! why), warnings (a GPU batch retried), status lines (what runs, a generation finished), result
//! lines (the `bench` table) and progress. The library never prints; the binary's observer
//! writes these to stderr (and result lines to stdout), [`Silent`] drops them.

/// Receives what the library reports while it works. Every method has a default that drops the
/// report, so an observer implements only what it shows.
pub trait Observer: Sync {
    /// A remark on how the work runs, e.g. which backend `auto` chose and why (the binary prints
    /// `note: {text}`).
    fn note(&self, _text: &str) {}
    /// Something that went wrong but did not stop the work (the binary prints `warning: {text}`).
    fn warn(&self, _text: &str) {}
    /// A line saying what runs or how far it got (the binary prints it as it is, on stderr).
    fn status(&self, _text: &str) {}
    /// A line of a command's result, e.g. a row of the `bench` table (the binary prints it on
    /// stdout).
    fn result(&self, _text: &str) {}
    /// Work of `total` items starts, `done` of them already done (a resumed run).
    fn progress_start(&self, _total: u64, _done: u64) {}
    /// `done` items of the work are finished in all (called from worker threads).
    fn progress(&self, _done: u64) {}
    /// The work of the last `progress_start` is over.
    fn progress_finish(&self) {}
}

/// An observer that drops every report: for tests and for library users who want no output.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}
