//! Trajectories as the kernels capture them (rows of [`TRAJ_COLUMNS`]): reading them back from
//! CSV, and taking one column as an `(t, y)` series.

use crate::error::{Error, Result};
use crate::scheme::layout::TRAJ_COLUMNS;
use std::path::Path;

/// Column indices of a trajectory row, defined beside [`TRAJ_COLUMNS`].
pub use crate::scheme::layout::traj_col as col;

/// A trajectory: rows of the 8 columns above.
pub type Trajectory = Vec<[f64; 8]>;

/// `(t, row[c])` for every row. Rows past a divergence (all zero after t = 0) are dropped.
pub fn series(traj: &[[f64; 8]], c: usize) -> Vec<(f64, f64)> {
    valid(traj).iter().map(|r| (r[col::T], r[c])).collect()
}

/// The rows up to the last one actually written (the kernels leave rows past a divergence zero).
pub fn valid(traj: &[[f64; 8]]) -> &[[f64; 8]] {
    let end = traj
        .iter()
        .rposition(|r| r[col::T] > 0.0 || r[col::RHO] > 0.0)
        .map(|k| k + 1)
        .unwrap_or(0);
    &traj[..end]
}

/// Reads a trajectory CSV (header [`TRAJ_COLUMNS`]).
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let file = crate::input::open_regular(path).map_err(Error::io("read", path))?;
    let mut rdr = csv::Reader::from_reader(file);
    let head: Vec<String> = rdr
        .headers()
        .map_err(Error::csv(path))?
        .iter()
        .map(String::from)
        .collect();
    if head != TRAJ_COLUMNS {
        return Err(Error::Content {
            path: path.into(),
            line: None,
            message: format!("header {:?}, expected {:?}", head, TRAJ_COLUMNS),
        });
    }
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(Error::csv(path))?;
        let mut row = [0.0; 8];
        for (i, v) in rec.iter().enumerate().take(8) {
            row[i] = v.trim().parse().map_err(|_| Error::Content {
                path: path.into(),
                line: Some(k + 2),
                message: format!("`{v}` is not a number"),
            })?;
        }
        out.push(row);
    }
    Ok(out)
}

/// Largest `|row[c]|` over rows with `t >= t0`; `None` when there are none.
pub fn max_abs_after(traj: &[[f64; 8]], c: usize, t0: f64) -> Option<f64> {
    valid(traj)
        .iter()
        .filter(|r| r[col::T] >= t0 - 1e-9)
        .map(|r| r[c].abs())
        .reduce(f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_indices_match_the_layout() {
        for (i, name) in [
            (col::T, "t"),
            (col::THETA, "theta"),
            (col::OMEGA, "omega"),
            (col::E, "e"),
            (col::RHO, "rho"),
            (col::W_TIP, "w_tip"),
            (col::TAU, "tau"),
            (col::F, "f"),
        ] {
            assert_eq!(TRAJ_COLUMNS[i], name);
        }
    }
}
