//! The beam's deformation field `w(x, t)` of one instance, from the CPU mirror of the kernel scheme
//! (FD: the nodal deflections; modal: the sum of the mode shapes times their coordinates).
//!
//! The GPU kernels read back only metrics and the decimated trajectory (`TRAJ_COLUMNS`), never the
//! nodal state. Where a figure needs the whole beam (the paper's Figs. 7 and 12), this steps the same
//! instance through the mirror's [`run_steps`] (f64, the same scheme, step
//! and operation order as the kernels) and records `w` at every node every `every` steps.

use super::batch::param_row;
use super::layout::{p, s, u};
use super::prepare::KernelBatch;
use super::KernelScheme;
use crate::kernels::step::{run_steps, InstanceState};
use crate::metrics::{slot, Metrics};
use crate::params::Plant;

/// `w(x_j, t_k)` on the scheme's grid.
#[derive(Debug, Clone)]
pub struct Field {
    /// Node positions `x_j = j h`, `j = 0..=N`, m, measured from the hub surface (`x_0 = 0` is the
    /// clamp, where `w = 0`; `x_N = l` is the tip).
    pub x: Vec<f64>,
    /// Sample times `t_k = k every dt`, s, up to the horizon (or the divergence).
    pub t: Vec<f64>,
    /// `w[k][j]`: deflection at `x_j` and `t_k`, m (`w[k][0] = 0`).
    pub w: Vec<Vec<f64>>,
    /// The instance's metrics from this same run (equal to the CPU backend's for the batch).
    pub metrics: Metrics,
}

/// Steps instance `k` of `batch` through the f64 CPU mirror, recording the field every `every`
/// steps (`every >= 1`; sample 0 is the initial state, and the last step is always included when
/// it falls on the grid of `every`).
/// `plant` is the instance's plant (the modal scheme evaluates its mode shapes on 16 intervals).
pub fn capture_field(batch: &KernelBatch, k: usize, plant: &Plant, every: u32) -> Field {
    match batch.setup.scheme {
        KernelScheme::Fd => capture_fd(batch, k, every),
        KernelScheme::Modal => capture_modal(batch, k, plant, every),
    }
}

/// Intervals of the modal field's grid.
const MODAL_FIELD_INTERVALS: usize = 16;

fn capture_modal(batch: &KernelBatch, k: usize, plant: &Plant, every: u32) -> Field {
    use super::modal::layout::s as ms;
    use super::modal::modes::deflection_shapes;
    use crate::kernels::modal::run_steps;
    let setup = batch.setup;
    let every = every.max(1);
    let pr = param_row::<f64>(batch, k);
    let uw = setup.uparam_count();
    let ur = &batch.uparams[k * uw..(k + 1) * uw];
    let mut st = InstanceState::<f64>::initial(&setup, batch.theta_d[k]);
    let x: Vec<f64> = (0..=MODAL_FIELD_INTERVALS)
        .map(|j| j as f64 * plant.l / MODAL_FIELD_INTERVALS as f64)
        .collect();
    let shapes = deflection_shapes(plant, setup.slots - 1, &x);
    let (mut t, mut w) = (Vec::new(), Vec::new());
    for n in 0..=setup.steps {
        run_steps(&pr, ur, &mut st, &setup, n, n + 1, None);
        if st.metrics[slot::DIVERGED] > 0.0 {
            break;
        }
        if n % every == 0 {
            t.push(n as f64 * setup.dt);
            // Mode 0 (rigid) has no deflection; elastic mode k + 1 has shape k. The clamp is exactly
            // 0 and the tip is the kernel's own output (its tip gains), as in the trajectory.
            let mut row: Vec<f64> = (0..x.len())
                .map(|j| {
                    shapes
                        .iter()
                        .enumerate()
                        .map(|(m, sh)| sh[j] * st.state[ms::X0 + 1 + m])
                        .sum()
                })
                .collect();
            row[0] = 0.0;
            let (xs, rest) = st.state[ms::X0..].split_at(setup.slots);
            row[MODAL_FIELD_INTERVALS] =
                crate::kernels::modal::outputs(&pr, xs, &rest[..setup.slots], setup.slots).3;
            w.push(row);
        }
    }
    Field {
        x,
        t,
        w,
        metrics: Metrics::from_slots(&st.metrics),
    }
}

fn capture_fd(batch: &KernelBatch, k: usize, every: u32) -> Field {
    let setup = batch.setup;
    let nodes = setup.nodes;
    let every = every.max(1);
    let pr = param_row::<f64>(batch, k);
    let ur = &batch.uparams[k * u::COUNT..(k + 1) * u::COUNT];
    let mut st = InstanceState::<f64>::initial(&setup, batch.theta_d[k]);
    let h = pr[p::H];
    let x: Vec<f64> = (0..=nodes).map(|j| j as f64 * h).collect();
    let (mut t, mut w) = (Vec::new(), Vec::new());
    for n in 0..=setup.steps {
        if st.metrics[slot::DIVERGED] > 0.0 {
            break;
        }
        if n % every == 0 {
            t.push(n as f64 * setup.dt);
            let mut row = Vec::with_capacity(nodes + 1);
            row.push(0.0);
            row.extend_from_slice(&st.state[s::W0..s::W0 + nodes]);
            w.push(row);
        }
        run_steps(&pr, ur, &mut st, &setup, n, n + 1, None);
    }
    Field {
        x,
        t,
        w,
        metrics: Metrics::from_slots(&st.metrics),
    }
}

impl Field {
    /// The field as CSV: header `t,x=0,x=<x_1>,...` (m), one row per sample time.
    pub fn to_csv(&self) -> Vec<u8> {
        let mut out = csv::Writer::from_writer(Vec::new());
        let mut head = vec!["t".to_string()];
        head.extend(self.x.iter().map(|x| format!("x={x}")));
        out.write_record(&head).unwrap();
        for (t, row) in self.t.iter().zip(&self.w) {
            let mut rec = vec![format!("{t:.9e}")];
            rec.extend(row.iter().map(|v| format!("{v:.9e}")));
            out.write_record(&rec).unwrap();
        }
        out.into_inner().unwrap()
    }

    /// Largest |w| over the field, m.
    pub fn max_abs(&self) -> f64 {
        self.w
            .iter()
            .flatten()
            .fold(0.0, |m: f64, v| m.max(v.abs()))
    }
}
