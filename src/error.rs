//! The library's error type. Every public function that can fail returns [`Result`]; the
//! message (`Display`) names the file, line, key or path involved, and the error's `source()` is
//! the underlying I/O, CSV or GPU error where there is one. The binary prints `error: {message}`.

use std::path::PathBuf;

/// What went wrong, with the path, key or value involved. More variants may come: match with a
/// wildcard arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A sweep, search or falsification file (or the instance CSV it names) that cannot be used:
    /// file, line and key.
    #[error(transparent)]
    Input(#[from] crate::sweep::SweepError),
    /// A file or folder that cannot be read, written or created. `action` is the verb of the
    /// message: `cannot {action} {path}: {source}`.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// The verb: `read`, `write`, `create`, ...
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file that cannot be copied.
    #[error("cannot copy {} to {}: {source}", from.display(), to.display())]
    Copy {
        /// The file copied.
        from: PathBuf,
        /// Where it was to be copied.
        to: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV file that cannot be opened.
    #[error("cannot read {}: {source}", path.display())]
    CsvOpen {
        /// The CSV file.
        path: PathBuf,
        /// The CSV error.
        #[source]
        source: csv::Error,
    },
    /// A CSV file that cannot be parsed (the CSV error names the line).
    #[error("{}: {source}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The CSV error (it names the line).
        #[source]
        source: csv::Error,
    },
    /// CSV text (not a file) that cannot be parsed.
    #[error(transparent)]
    CsvText(csv::Error),
    /// A file whose content is not what it should be (`{path}:{line}: {message}` when the line is
    /// known, else `{path}: {message}`).
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Content {
        /// The file.
        path: PathBuf,
        /// The line (1-based), when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A figure that cannot be drawn (`{path}: ...`) or written (`cannot write {path}: ...`).
    #[error("{}{}: {message}", if *writing { "cannot write " } else { "" }, path.display())]
    Plot {
        /// The figure's file.
        path: PathBuf,
        /// Whether the failure was in writing the file (else in drawing).
        writing: bool,
        /// What went wrong (the drawing backend's message).
        message: String,
    },
    /// The GPU: no adapter, no f64, a kernel that failed.
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    /// A batch the kernel scheme cannot run (step, hub, step count).
    #[error(transparent)]
    Scheme(#[from] crate::scheme::SchemeError),
    /// A parameter out of its range.
    #[error(transparent)]
    Param(#[from] crate::params::ParamError),
    /// An unknown name: `unknown {what} `{value}` (expected {expected})`.
    #[error("unknown {what} `{value}` (expected {expected})")]
    Unknown {
        /// The kind of name (`backend`, `plant preset`, `scheme`, ...).
        what: &'static str,
        /// The name given.
        value: String,
        /// The names accepted, in words.
        expected: &'static str,
    },
    /// A request refused before anything is changed: an output folder that is not this
    /// command's, a run already there or locked, a resume or merge of runs that do not match.
    #[error("{message}")]
    Refused {
        /// The folder or file concerned (an output folder, its lock file).
        path: PathBuf,
        /// Why, and what to do instead.
        message: String,
    },
    /// A request or a set of inputs that cannot be used together (a command-line value, shards
    /// that do not fit, a truth-tier or search setting), with what was expected.
    #[error("{0}")]
    Invalid(String),
    /// An error of one part of a larger job, with the part named: `{context}: {source}`.
    #[error("{context}: {source}")]
    Context {
        /// The part of the job (a file, an instance, ...).
        context: String,
        /// The part's error.
        #[source]
        source: Box<Error>,
    },
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// For `map_err`: an I/O error on `path` (`cannot {action} {path}: ...`).
    pub fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Error {
        let path = path.into();
        move |source| Error::Io {
            action,
            path,
            source,
        }
    }
    /// For `map_err`: a CSV error in `path`.
    pub fn csv(path: impl Into<PathBuf>) -> impl FnOnce(csv::Error) -> Error {
        let path = path.into();
        move |source| Error::Csv { path, source }
    }
    /// A refusal concerning `path`.
    pub fn refused(path: impl Into<PathBuf>, message: impl Into<String>) -> Error {
        Error::Refused {
            path: path.into(),
            message: message.into(),
        }
    }
    /// This error as part of `context` (`{context}: {self}`).
    pub fn context(self, context: impl Into<String>) -> Error {
        Error::Context {
            context: context.into(),
            source: Box::new(self),
        }
    }
}

/// A value that cannot be used, and why (defined beside the parameters, which use it).
pub use crate::params::InvalidValue;
