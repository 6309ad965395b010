//! Physical quantities of a state of the model: angular momentum, mechanical energy, tip velocity.

use nalgebra::DVector;

use super::assembly::beam_blocks;
use super::FemModel;

impl FemModel {
    /// Angular momentum of the whole spacecraft about the hub axis, kg m^2/s:
    /// `L = Ih theta_t + 2 rho_m int (x + r) z_t dx = (M q_t)[theta]`. When the hub is clamped
    /// (`theta_t = 0`) this is the beams' part `2 rho_m int (x + r) w_t dx`.
    /// `dL/dt = tau + 2 (l + r) f` exactly in the semi-discrete model.
    pub fn angular_momentum(&self, qdot: &DVector<f64>) -> f64 {
        assert_eq!(qdot.len(), self.dofs(), "qdot has the wrong length");
        if self.hub_clamped {
            let (_, m_thw, _, _) = beam_blocks(&self.plant, self.elements);
            m_thw.dot(qdot)
        } else {
            self.mass.row(0).transpose().dot(qdot)
        }
    }

    /// Total mechanical energy, J: `H = 1/2 q_t^T M q_t + 1/2 q^T K q`
    /// (`dH/dt = tau theta_t + 2 f z_t(l)`).
    pub fn energy(&self, q: &DVector<f64>, qdot: &DVector<f64>) -> f64 {
        assert_eq!(q.len(), self.dofs(), "q has the wrong length");
        assert_eq!(qdot.len(), self.dofs(), "qdot has the wrong length");
        0.5 * qdot.dot(&(&self.mass * qdot)) + 0.5 * q.dot(&(&self.stiffness * q))
    }

    /// Absolute tip velocity, m/s: `z_t(l) = (l + r) theta_t + w_t(l)` (`w_t(l)` when clamped).
    /// Equals `b_f . q_t / 2`.
    pub fn tip_velocity(&self, qdot: &DVector<f64>) -> f64 {
        assert_eq!(qdot.len(), self.dofs(), "qdot has the wrong length");
        let w_tip = qdot[self.tip_w_index()];
        match self.theta_index() {
            Some(i) => (self.plant.l + self.plant.r) * qdot[i] + w_tip,
            None => w_tip,
        }
    }
}
