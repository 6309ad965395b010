//! Writing results: trajectories and metric rows as CSV. Files are written to a temporary name and
//! renamed into place, so a reader never sees half a file.

use crate::metrics::Metrics;
use crate::scheme::layout::TRAJ_COLUMNS;
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// A trajectory as CSV with header `t,theta,omega,e,rho,w_tip,tau,f`.
pub fn trajectory_csv(rows: &[[f64; 8]]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(TRAJ_COLUMNS).unwrap();
    for r in rows {
        w.write_record(r.iter().map(|x| format!("{x:.9e}"))).unwrap();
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
