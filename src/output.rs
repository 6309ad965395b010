//! Writing results: trajectories and metric rows as CSV. Files are written to a temporary name and
//! renamed into place, so a reader never sees half a file.

use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::scheme::layout::TRAJ_COLUMNS;
use std::io::Write;
use std::path::Path;

/// The marker file that says which flexsweep command wrote a results folder.
pub const MARKER: &str = ".flexsweep";

/// Claims `dir` as the output folder of `command`, by one rule for every command that writes a
/// folder: a missing or empty folder is created and marked; a folder this command wrote before
/// (its marker names `command`) is accepted (the caller decides what continuing means: `run`
/// needs `--resume`); any other non-empty folder is refused unless `overwrite`, so a user's own
/// files are never replaced by accident. Returns whether the folder was already this command's.
pub fn claim_out_dir(dir: &Path, command: &str, overwrite: bool) -> Result<bool> {
    let marker = dir.join(MARKER);
    let ours = std::fs::read_to_string(&marker)
        .map(|t| t.trim() == command)
        .unwrap_or(false);
    let empty = match std::fs::read_dir(dir) {
        Ok(mut rd) => rd.next().is_none(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(Error::io("read", dir)(e)),
    };
    if !empty && !ours && !overwrite {
        let by = std::fs::read_to_string(&marker)
            .ok()
            .map(|t| format!(" (written by flexsweep {})", t.trim()))
            .unwrap_or_default();
        return Err(Error::refused(
            dir,
            format!("{} is not empty and was not written by flexsweep {command}{by}: choose another --out, or add --overwrite to write into it", dir.display()),
        ));
    }
    std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
    write_atomic(&marker, format!("{command}\n").as_bytes())
        .map_err(Error::io("write", &marker))?;
    Ok(ours)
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
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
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

/// A trajectory as CSV with header `t,theta,omega,e,rho,w_tip,tau,f`. A diverged run's
/// trajectory ends at its last sample: the kernels leave the rows after a divergence unwritten
/// (zeros, `t = 0` included), and those are not samples.
pub fn trajectory_csv(rows: &[[f64; 8]]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(TRAJ_COLUMNS).unwrap();
    let end = rows
        .iter()
        .skip(1)
        .position(|r| r[0] == 0.0)
        .map(|k| k + 1)
        .unwrap_or(rows.len());
    for r in &rows[..end] {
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
