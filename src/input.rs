//! Reading the files a user names (sweep, search and falsification files, an `[instances]` CSV,
//! and every file read inside a results or shard folder: plan, checksum, metrics, parts, marker,
//! lock, trajectories): only regular files are read. A FIFO would block the read
//! until some writer comes, and `/dev/zero` would grow the read without end; both are refused
//! with what they are, before they are opened.

use std::io::{Error, ErrorKind, Result};
use std::path::Path;

/// Opens `path` for reading, refusing what is not a regular file (a symbolic link to one is
/// followed). A path that does not exist gives the open's own error.
pub fn open_regular(path: &Path) -> Result<std::fs::File> {
    require_regular(path)?;
    std::fs::File::open(path)
}

/// The bytes of `path`, a regular file (see [`open_regular`]).
pub fn read_regular(path: &Path) -> Result<Vec<u8>> {
    require_regular(path)?;
    std::fs::read(path)
}

/// The text of `path`, a regular file (see [`open_regular`]).
pub fn read_regular_to_string(path: &Path) -> Result<String> {
    require_regular(path)?;
    std::fs::read_to_string(path)
}

/// An error (`not a regular file: a FIFO`) when `path` exists and is not a regular file (a
/// symbolic link to a regular file passes); a missing path passes, for the open to report.
pub fn require_regular(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(Error::new(
            ErrorKind::InvalidInput,
            format!("not a regular file: {}", kind_of(m.file_type())),
        )),
        _ => Ok(()),
    }
}

/// What a file that is not a regular one is, in words.
fn kind_of(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a file"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_is_refused_and_a_file_read() {
        let d = tempfile::tempdir().unwrap();
        let e = read_regular(d.path()).unwrap_err();
        assert_eq!(e.to_string(), "not a regular file: a directory");
        let f = d.path().join("a.txt");
        std::fs::write(&f, "x").unwrap();
        assert_eq!(read_regular_to_string(&f).unwrap(), "x");
        assert!(open_regular(&d.path().join("missing")).is_err());
    }
}
