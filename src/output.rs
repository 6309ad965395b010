//! Writing results: trajectories and metric rows as CSV. Files are written to a temporary name and
//! renamed into place, so a reader never sees half a file.

use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::scheme::layout::TRAJ_COLUMNS;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The marker file that says which flexsweep command wrote a results folder.
pub const MARKER: &str = ".flexsweep";

/// A claimed output folder: whether this command wrote it before, and the folder's lock, held
/// until the claim is dropped.
#[must_use = "the folder's lock is released when the claim is dropped"]
pub struct Claim {
    /// Whether the folder was already this command's (its marker named the command).
    pub ours: bool,
    _lock: FolderLock,
}

/// Refuses an `--out` that is the folder `input` a command reads (`what` says which): writing
/// there would replace the results it reads (`simulate --from R --out R` made R's metrics.csv a
/// one-row file beside the sweep's summary and plan).
pub fn refuse_out_into_input(out: &Path, input: &Path, what: &str) -> Result<()> {
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    if canon(out) == canon(input) {
        return Err(Error::refused(
            out,
            format!(
                "--out {} is {what} ({}): choose a new folder",
                out.display(),
                input.display()
            ),
        ));
    }
    Ok(())
}

/// Claims `dir` as the output folder of `command`, by one rule for every command that writes a
/// folder: a missing or empty folder is created and marked; a folder this command wrote before
/// (its marker names `command`) is accepted (the caller decides what continuing means: `run`
/// needs `--resume`); any other non-empty folder is refused unless `overwrite`, so a user's own
/// files are never replaced by accident. The folder's lock is taken before the marker is
/// written, so two writers never share a folder. A folder holding only what a killed claim
/// leaves (a marker's temporary, a stale lock) counts as empty.
pub fn claim_out_dir(dir: &Path, command: &str, overwrite: bool) -> Result<Claim> {
    let marker = dir.join(MARKER);
    // A marker that is not a regular file (a FIFO would block the read) is refused by name.
    crate::input::require_regular(&marker).map_err(Error::io("read", &marker))?;
    let ours = crate::input::read_regular_to_string(&marker)
        .map(|t| t.trim() == command)
        .unwrap_or(false);
    let leftovers = [temp_path(&marker), dir.join(LOCK)];
    let empty = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .flatten()
            .all(|e| leftovers.iter().any(|l| *l == e.path())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(Error::io("read", dir)(e)),
    };
    if !empty && !ours && !overwrite {
        let by = crate::input::read_regular_to_string(&marker)
            .ok()
            .map(|t| format!(" (written by flexsweep {})", t.trim()))
            .unwrap_or_default();
        return Err(Error::refused(
            dir,
            format!("{} is not empty and was not written by flexsweep {command}{by}: choose another --out, or add --overwrite to write into it", dir.display()),
        ));
    }
    std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
    let lock = FolderLock::take(dir, command)?;
    write_atomic(&marker, format!("{command}\n").as_bytes())
        .map_err(Error::io("write", &marker))?;
    if ours {
        // The report of the earlier run would describe results this run replaces.
        remove_stale_report(dir)?;
    }
    Ok(Claim { ours, _lock: lock })
}

/// Removes `dir/report.html` (`crate::report::REPORT_FILE`) when it is a regular file: in a
/// folder this command wrote, it is flexsweep's report of the results about to be replaced.
fn remove_stale_report(dir: &Path) -> Result<()> {
    let p = dir.join(crate::report::REPORT_FILE);
    match std::fs::symlink_metadata(&p) {
        Ok(m) if m.is_file() => std::fs::remove_file(&p).map_err(Error::io("remove", &p)),
        _ => Ok(()),
    }
}

/// The lock file of a results folder: the writer's process id and command.
pub const LOCK: &str = ".lock";

/// One writer per results folder: `DIR/.lock` holds the writer's process id (and command) while
/// it runs. A second writer fails at once, naming the folder and the process; a lock left by a
/// process that is gone (killed, or a zombie not yet reaped) is taken over.
struct FolderLock {
    path: PathBuf,
}

impl FolderLock {
    fn take(dir: &Path, command: &str) -> Result<Self> {
        let path = dir.join(LOCK);
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    let _ = writeln!(f, "{}\n{command}", std::process::id());
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    // A lock that is not a regular file (a FIFO would block the read) is no
                    // flexsweep lock: refused by name, never removed.
                    let text = crate::input::read_regular_to_string(&path).or_else(|e| match e
                        .kind()
                    {
                        std::io::ErrorKind::InvalidInput => Err(Error::io("read", &path)(e)),
                        _ => Ok(String::new()),
                    })?;
                    let mut lines = text.lines();
                    let pid: Option<u32> = lines.next().and_then(|t| t.trim().parse().ok());
                    let by = lines
                        .next()
                        .map(|c| format!(", flexsweep {}", c.trim()))
                        .unwrap_or_default();
                    if let Some(pid) = pid.filter(|&p| process_alive(p)) {
                        return Err(Error::refused(
                            dir,
                            format!(
                                "{} is being written by another flexsweep run (process {pid}{by}); wait for it, or remove {} if that process is gone",
                                dir.display(),
                                path.display()
                            ),
                        ));
                    }
                    let _ = std::fs::remove_file(&path); // stale: its process is gone
                }
                Err(e) => return Err(Error::io("create", &path)(e)),
            }
        }
        Err(Error::refused(
            &path,
            format!("cannot take the lock {}", path.display()),
        ))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether process `pid` is running: its `/proc` entry exists and its state is not zombie or
/// dead (a killed writer whose parent has not reaped it still has an entry). Without `/proc`
/// nothing can be told, and the process counts as running.
fn process_alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    // `pid (comm) S ...`: the state follows the last `)` (comm may hold parentheses).
    let state = stat
        .rsplit_once(')')
        .and_then(|(_, rest)| rest.trim_start().chars().next());
    !matches!(state, Some('Z' | 'X' | 'x'))
}

/// Removes the files directly in `dir` whose names `ours` accepts, leaving everything else; a
/// missing `dir` has nothing to remove.
pub fn remove_own_files(dir: &Path, mut ours: impl FnMut(&Path) -> bool) -> Result<()> {
    let entries = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io("read", dir)(e)),
    };
    for e in entries.flatten() {
        let path = e.path();
        if e.file_type().is_ok_and(|t| t.is_file()) && ours(&path) {
            match std::fs::remove_file(&path) {
                Err(err) if err.kind() != std::io::ErrorKind::NotFound => {
                    return Err(Error::io("remove", &path)(err))
                }
                _ => {}
            }
        }
    }
    Ok(())
}

/// Whether `path` is a trajectory file flexsweep wrote (`instance-N.csv` starting with the
/// trajectory header), or the temporary of one.
pub fn is_trajectory_file(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    let numbered = |s: &str| {
        s.strip_prefix("instance-")
            .and_then(|s| s.strip_suffix(".csv"))
            .is_some_and(|id| !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()))
    };
    if let Some(stem) = name.strip_suffix(".tmp") {
        return numbered(stem);
    }
    let header = TRAJ_COLUMNS.join(",") + "\n";
    numbered(name) && starts_with(path, header.as_bytes())
}

/// Whether the file at `path` starts with `prefix` (false when it cannot be read).
fn starts_with(path: &Path, prefix: &[u8]) -> bool {
    use std::io::Read;
    let mut head = vec![0u8; prefix.len()];
    crate::input::open_regular(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|_| head == prefix)
}

/// The temporary name [`write_atomic`] writes `path` under before renaming it into place.
fn temp_path(path: &Path) -> PathBuf {
    path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ))
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes `path` atomically from a writer (temporary file in the same folder, then rename), so a
/// large file (a sweep's `metrics.csv`) streams to disk without being held in memory. A failed
/// `fill` leaves `path` as it was.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let written = (|| {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&tmp)?);
        fill(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path)
}

/// The captured samples of a trajectory: the rows up to the first unused one (a row whose time
/// is 0 after the first; a run that diverged stops capturing).
pub fn trajectory_len(rows: &[[f64; 8]]) -> usize {
    rows.iter()
        .skip(1)
        .position(|r| r[0] == 0.0)
        .map(|k| k + 1)
        .unwrap_or(rows.len())
}

/// A trajectory as CSV with header `t,theta,omega,e,rho,w_tip,tau,f`. A diverged run's
/// trajectory ends at its last sample: the kernels leave the rows after a divergence unwritten
/// (zeros, `t = 0` included), and those are not samples.
pub fn trajectory_csv(rows: &[[f64; 8]]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(TRAJ_COLUMNS).unwrap();
    for r in &rows[..trajectory_len(rows)] {
        w.write_record(r.iter().map(|x| format!("{x:.9e}")))
            .unwrap();
    }
    w.into_inner().unwrap()
}

/// One metrics row: the metric columns first, then `extra` (name, value) context columns.
pub fn metrics_csv(m: &Metrics, extra: &[(&str, String)]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<&str> = Metrics::HEADER.to_vec();
    header.extend(extra.iter().map(|(k, _)| *k));
    w.write_record(&header).unwrap();
    let mut row = m.fields();
    row.extend(extra.iter().map(|(_, v)| v.clone()));
    w.write_record(&row).unwrap();
    w.into_inner().unwrap()
}
