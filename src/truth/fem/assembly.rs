//! Assembly of the global model from the element matrices (free hub and hub clamped), with the
//! checks of its inputs and the indices of the dofs in `q`.

use nalgebra::{DMatrix, DVector};

use super::element::{element_mass, element_moment, element_stiffness};
use super::FemModel;
use crate::params::Plant;

/// The beam blocks of the model: `(M_thth, M_thw, M_ww, K_ww)`, the `w` block ordered
/// `[w_1, w_x1, ..., w_N, w_xN]` (node 0 clamped and removed).
pub(super) fn beam_blocks(
    plant: &Plant,
    elements: usize,
) -> (f64, DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    assert!(
        elements >= 1,
        "FemModel needs at least one element, got {elements}"
    );
    if let Err(e) = plant.validate() {
        panic!("FemModel: {e}");
    }
    let n = 2 * elements;
    let h = plant.l / elements as f64;
    let me = element_mass(h);
    let ke = element_stiffness(h);
    let mut m_ww = DMatrix::<f64>::zeros(n, n);
    let mut k_ww = DMatrix::<f64>::zeros(n, n);
    let mut m_thw = DVector::<f64>::zeros(n);
    for e in 0..elements {
        let xa = e as f64 * h;
        let mom = element_moment(xa, plant.r, h);
        // Global w-block index of each local dof; None for the clamped node 0.
        let map = |i: usize| -> Option<usize> {
            let node = e + i / 2; // node of local dof i
            if node == 0 {
                None
            } else {
                Some(2 * (node - 1) + i % 2)
            }
        };
        for i in 0..4 {
            let Some(gi) = map(i) else { continue };
            m_thw[gi] += 2.0 * plant.rho_m * mom[i];
            for j in 0..4 {
                let Some(gj) = map(j) else { continue };
                m_ww[(gi, gj)] += 2.0 * plant.rho_m * me[i][j];
                k_ww[(gi, gj)] += 2.0 * plant.ei * ke[i][j];
            }
        }
    }
    let (l, r) = (plant.l, plant.r);
    let m_thth = plant.ih + 2.0 * plant.rho_m * ((l + r).powi(3) - r.powi(3)) / 3.0;
    (m_thth, m_thw, m_ww, k_ww)
}

impl FemModel {
    /// Assembles the free-hub model with `elements` Hermite elements per beam (`n = 2N + 1` dofs,
    /// `q = [theta, w_1, w_x1, ..., w_N, w_xN]`).
    ///
    /// Panics if `elements == 0` or the plant does not validate.
    pub fn assemble(plant: &Plant, elements: usize) -> Self {
        let (m_thth, m_thw, m_ww, k_ww) = beam_blocks(plant, elements);
        let nw = 2 * elements;
        let n = nw + 1;
        let mut mass = DMatrix::<f64>::zeros(n, n);
        let mut stiffness = DMatrix::<f64>::zeros(n, n);
        mass[(0, 0)] = m_thth;
        for i in 0..nw {
            mass[(0, i + 1)] = m_thw[i];
            mass[(i + 1, 0)] = m_thw[i];
        }
        mass.view_mut((1, 1), (nw, nw)).copy_from(&m_ww);
        stiffness.view_mut((1, 1), (nw, nw)).copy_from(&k_ww);
        let mut b_tau = DVector::<f64>::zeros(n);
        b_tau[0] = 1.0;
        let mut b_f = DVector::<f64>::zeros(n);
        b_f[0] = 2.0 * (plant.l + plant.r);
        b_f[n - 2] = 2.0; // w_N
        Self {
            plant: *plant,
            elements,
            mass,
            stiffness,
            b_tau,
            b_f,
            hub_clamped: false,
        }
    }

    /// Assembles the hub-clamped model (`theta` removed, the `Ih -> infinity` limit): two
    /// clamped-free beams, `n = 2N` dofs, `q = [w_1, w_x1, ..., w_N, w_xN]`. `b_tau` is zero.
    ///
    /// Panics if `elements == 0` or the plant does not validate.
    pub fn assemble_hub_clamped(plant: &Plant, elements: usize) -> Self {
        let (_, _, mass, stiffness) = beam_blocks(plant, elements);
        let n = 2 * elements;
        let b_tau = DVector::<f64>::zeros(n);
        let mut b_f = DVector::<f64>::zeros(n);
        b_f[n - 2] = 2.0; // w_N
        Self {
            plant: *plant,
            elements,
            mass,
            stiffness,
            b_tau,
            b_f,
            hub_clamped: true,
        }
    }

    /// Number of generalised coordinates `n` (`2N + 1`, or `2N` when the hub is clamped).
    pub fn dofs(&self) -> usize {
        self.mass.nrows()
    }

    /// Index of `theta` in `q`: `Some(0)` for the free hub, `None` when clamped.
    pub fn theta_index(&self) -> Option<usize> {
        if self.hub_clamped {
            None
        } else {
            Some(0)
        }
    }

    /// Index of the tip deflection `w_N = w(l)` in `q` (`2N - 1` free, `2N - 2` clamped); the tip
    /// slope `w_x(l)` follows it.
    pub fn tip_w_index(&self) -> usize {
        self.dofs() - 2
    }

    /// Offset of the `w` block in `q` (1 for the free hub, 0 when clamped).
    pub(super) fn w_offset(&self) -> usize {
        if self.hub_clamped {
            0
        } else {
            1
        }
    }

    /// Index of the node `k` deflection `w_k` in `q`, `k = 1..=N` (node 0 is clamped, not a dof).
    pub fn w_index(&self, node: usize) -> usize {
        assert!(
            (1..=self.elements).contains(&node),
            "node {node} is not a dof (1..={})",
            self.elements
        );
        self.w_offset() + 2 * (node - 1)
    }
}
