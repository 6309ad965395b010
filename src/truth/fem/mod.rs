//! Hermite-cubic Galerkin FEM of the whole spacecraft: the rigid hub and the two identical beams
//! (`shared/DESIGN.md` §1, §4, truth tier).
//!
//! # Model
//!
//! Each beam is cut into `N` uniform elements of length `h = l / N`, `x` measured from the hub
//! surface. On each element `w` is the cubic Hermite interpolant of the nodal values `w_k` (m) and
//! slopes `w_x,k` (rad). Node 0 sits at the hub surface and is clamped, `w_0 = w_x,0 = 0`; it is
//! eliminated. Both beams deform identically, so each beam integral counts twice. The Lagrangian
//!
//! ```text
//! T = 1/2 Ih theta_t^2 + rho_m int_0^l ((x + r) theta_t + w_t)^2 dx     (= 2 * 1/2 rho_m int z_t^2)
//! V = EI int_0^l w_xx^2 dx                                              (= 2 * 1/2 EI int w_xx^2)
//! ```
//!
//! with the virtual work `tau dtheta + 2 f dz(l)`, `z(l) = (l + r) theta + w(l)`, gives
//!
//! ```text
//! M q_tt + K q = b_tau tau + b_f f
//! M_thth = Ih + 2 rho_m int (x + r)^2 dx = Ih + 2 rho_m ((l + r)^3 - r^3) / 3      kg m^2
//! M_thw  = 2 rho_m int (x + r) N dx,    M_ww = 2 rho_m int N^T N dx,    K_ww = 2 EI int N''^T N'' dx
//! b_tau  = e_theta,                     b_f  = 2 (l + r) e_theta + 2 e_{w_N}
//! ```
//!
//! All element integrals are exact (closed-form Hermite element matrices). The natural boundary
//! conditions at the tip and the hub equation hold weakly; `w_xx(0)`, `w_xxx(0)` are never needed.
//!
//! # Degrees of freedom
//!
//! Free hub ([`FemModel::assemble`]), `n = 2N + 1`:
//! `q = [theta, w_1, w_x1, w_2, w_x2, ..., w_N, w_xN]`, so `theta` is `q[0]`, `w_k` is `q[2k - 1]`,
//! `w_x,k` is `q[2k]`.
//!
//! Hub clamped ([`FemModel::assemble_hub_clamped`], the `Ih -> infinity` limit: two clamped-free
//! beams), `n = 2N`: `q = [w_1, w_x1, ..., w_N, w_xN]`, `w_k` is `q[2k - 2]`, `w_x,k` is `q[2k - 1]`.
//!
//! Units of `q`: rad for `theta` and the slopes `w_x`, m for `w`. `M` has the matching units
//! (kg, kg m, kg m^2), `K` (N/m, N, N m), `b_tau` is dimensionless (multiplies `tau` in N m),
//! `b_f` has units m (theta row) and 1 (w rows), multiplying `f` in N.

use nalgebra::{DMatrix, DVector};

use crate::params::Plant;

/// The assembled FEM model `M q_tt + K q = b_tau tau + b_f f` of the hub and both beams.
/// See the module documentation for the dof ordering and units.
#[derive(Debug, Clone, PartialEq)]
pub struct FemModel {
    /// The plant it was assembled for.
    pub plant: Plant,
    /// Number of Hermite elements per beam, `N`.
    pub elements: usize,
    /// Consistent mass matrix, `n x n`, symmetric positive definite (`n = 2N + 1`, or `2N` when
    /// the hub is clamped).
    pub mass: DMatrix<f64>,
    /// Stiffness matrix, `n x n`, symmetric positive semi-definite; for the free hub its `theta`
    /// row and column are zero (one rigid-body mode), when clamped it is positive definite.
    pub stiffness: DMatrix<f64>,
    /// Input vector of the hub torque `tau` (N m): `e_theta`. All zero when the hub is clamped
    /// (the clamp absorbs the torque).
    pub b_tau: DVector<f64>,
    /// Input vector of the tip force `f` (N, one at each tip): `2 (l + r) e_theta + 2 e_{w_N}`
    /// (`2 e_{w_N}` when the hub is clamped).
    pub b_f: DVector<f64>,
    /// `true`: the `theta` dof is removed (`Ih -> infinity` limit), the beams are clamped-free.
    pub hub_clamped: bool,
}

/// Closed-form Hermite element matrices of an element of length `h` (unit density and rigidity),
/// local dofs `[w_a, w_x,a, w_b, w_x,b]`.
fn element_mass(h: f64) -> [[f64; 4]; 4] {
    let c = h / 420.0;
    [
        [156.0 * c, 22.0 * h * c, 54.0 * c, -13.0 * h * c],
        [22.0 * h * c, 4.0 * h * h * c, 13.0 * h * c, -3.0 * h * h * c],
        [54.0 * c, 13.0 * h * c, 156.0 * c, -22.0 * h * c],
        [-13.0 * h * c, -3.0 * h * h * c, -22.0 * h * c, 4.0 * h * h * c],
    ]
}

/// `int_elem N''^T N'' dx` for an element of length `h`.
fn element_stiffness(h: f64) -> [[f64; 4]; 4] {
    let c = 1.0 / (h * h * h);
    [
        [12.0 * c, 6.0 * h * c, -12.0 * c, 6.0 * h * c],
        [6.0 * h * c, 4.0 * h * h * c, -6.0 * h * c, 2.0 * h * h * c],
        [-12.0 * c, -6.0 * h * c, 12.0 * c, -6.0 * h * c],
        [6.0 * h * c, 2.0 * h * h * c, -6.0 * h * c, 4.0 * h * h * c],
    ]
}

/// `int_elem (x + r) N dx` for an element `[xa, xa + h]`: with `x = xa + h xi`,
/// `h int_0^1 (xa + r + h xi) N(xi) dxi`, using `int N = [1/2, h/12, 1/2, -h/12]` and
/// `int xi N = [3/20, h/30, 7/20, -h/20]`.
fn element_moment(xa: f64, r: f64, h: f64) -> [f64; 4] {
    let i0 = [0.5, h / 12.0, 0.5, -h / 12.0];
    let i1 = [3.0 / 20.0, h / 30.0, 7.0 / 20.0, -h / 20.0];
    let mut out = [0.0; 4];
    for i in 0..4 {
        out[i] = h * ((xa + r) * i0[i] + h * i1[i]);
    }
    out
}

/// The beam blocks of the model: `(M_thth, M_thw, M_ww, K_ww)`, the `w` block ordered
/// `[w_1, w_x1, ..., w_N, w_xN]` (node 0 clamped and removed).
fn beam_blocks(plant: &Plant, elements: usize) -> (f64, DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    assert!(elements >= 1, "FemModel needs at least one element, got {elements}");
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

/// The beams' stiffness as a product of exact strain operators, for accurate eigenvalues.
///
/// Work in the scaled beam dofs `v~ = [w_1, h w_x1, ..., w_N, h w_xN]` (`v = S v~`,
/// `S = diag(1, 1/h, ...)`). On element `e` (nodes `a = e - 1`, `b = e`) the curvature is linear,
/// `h^2 w_xx = G_e [w_a, h w_xa, w_b, h w_xb]` at its two ends with the integer matrix
/// `G_e = [[-6, -4, 6, -2], [6, 2, -6, 4]]`, and `int_e w_xx^2 dx = (h / 3) (k_a^2 + k_a k_b + k_b^2)
/// / h^4 = |L^T G_e v~_e|^2 / (3 h^3)`, `L L^T = [[1, 1/2], [1/2, 1]]`. Hence
///
/// ```text
/// S^T K_ww S = sigma^2 F^T F,   sigma^2 = 2 EI / (3 h^3),
/// F rows of element e:  [-3, -3, 3, 0] and (sqrt 3 / 2) [6, 2, -6, 4]   (on w_a, hw_xa, w_b, hw_xb)
/// ```
///
/// `F` is square (`2N`, node 0 clamped) and lower triangular with diagonal `3, 2 sqrt 3`: applying
/// `F^-1` is integration from the clamp outwards, which loses no accuracy. Eigenvalues from this
/// factor avoid the `eps * cond(K) ~ eps N^4` round-off of any method that factors the assembled
/// `K` (Cholesky of `K` gave ~5e-10 relative error on mode 1 at N = 73).
fn strain_factor(elements: usize) -> DMatrix<f64> {
    let n = 2 * elements;
    let s3 = 0.75f64.sqrt(); // sqrt(3) / 2
    let mut f = DMatrix::<f64>::zeros(n, n);
    for e in 0..elements {
        let (r1, r2) = (2 * e, 2 * e + 1);
        let row1 = [-3.0, -3.0, 3.0, 0.0];
        let row2 = [6.0 * s3, 2.0 * s3, -6.0 * s3, 4.0 * s3];
        for i in 0..4 {
            let node = e + i / 2;
            if node == 0 {
                continue; // clamped
            }
            let col = 2 * (node - 1) + i % 2;
            f[(r1, col)] = row1[i];
            f[(r2, col)] = row2[i];
        }
    }
    f
}

/// `lambda` ascending (`2N` values) from the inverse form, with M_red-orthonormal vectors in
/// scaled coordinates `v~` if asked: `M~ v~ = mu sigma^2 F^T F v~`; with `y = F v~`,
/// `F^-T M~ F^-1 y = nu y`, `nu = sigma^2 / lambda`. The symmetric eigen solver's round-off is
/// `eps * nu_max`, so the low modes come out to near relative round-off and mode k carries
/// about `eps * lambda_k / lambda_1`.
fn inverse_eigen(
    f: &DMatrix<f64>,
    sigma2: f64,
    m_scaled: &DMatrix<f64>,
    vectors: bool,
) -> (Vec<f64>, Option<DMatrix<f64>>) {
    let n = f.nrows();
    let z = f
        .solve_lower_triangular(&DMatrix::<f64>::identity(n, n))
        .expect("strain factor is nonsingular");
    let a = z.transpose() * (m_scaled * &z);
    let a = (&a + a.transpose()) * 0.5;
    if !vectors {
        let mut lambda: Vec<f64> = a.symmetric_eigenvalues().iter().map(|&nu| sigma2 / nu).collect();
        lambda.sort_by(|a, b| a.partial_cmp(b).unwrap());
        return (lambda, None);
    }
    let eig = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    // Descending nu = ascending lambda.
    order.sort_by(|&i, &j| eig.eigenvalues[j].partial_cmp(&eig.eigenvalues[i]).unwrap());
    let mut lambda = Vec::with_capacity(n);
    let mut v = DMatrix::<f64>::zeros(n, n);
    for (col, &i) in order.iter().enumerate() {
        let nu = eig.eigenvalues[i];
        lambda.push(sigma2 / nu);
        // y orthonormal: v~ = Z y has v~^T M~ v~ = y^T A y = nu.
        let vt = &z * eig.eigenvectors.column(i) / nu.sqrt();
        v.set_column(col, &vt);
    }
    (lambda, Some(v))
}

/// `lambda` ascending from the direct form: `M~ = C C^T` (Cholesky), eigenvalues of
/// `sigma^2 B^T B`, `B = F C^-T`. Round-off `eps * lambda_max`: accurate at the top of the
/// spectrum.
fn direct_eigenvalues(f: &DMatrix<f64>, sigma2: f64, m_scaled: &DMatrix<f64>) -> Vec<f64> {
    let c = m_scaled.clone().cholesky().expect("mass matrix must be positive definite").l();
    // B^T = C^-1 F^T.
    let bt = c.solve_lower_triangular(&f.transpose()).expect("Cholesky factor is nonsingular");
    let a = &bt * bt.transpose() * sigma2;
    let a = (&a + a.transpose()) * 0.5;
    let mut lambda: Vec<f64> = a.symmetric_eigenvalues().iter().cloned().collect();
    lambda.sort_by(|a, b| a.partial_cmp(b).unwrap());
    lambda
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
        Self { plant: *plant, elements, mass, stiffness, b_tau, b_f, hub_clamped: false }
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
        Self { plant: *plant, elements, mass, stiffness, b_tau, b_f, hub_clamped: true }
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
    fn w_offset(&self) -> usize {
        if self.hub_clamped {
            0
        } else {
            1
        }
    }

    /// Index of the node `k` deflection `w_k` in `q`, `k = 1..=N` (node 0 is clamped, not a dof).
    pub fn w_index(&self, node: usize) -> usize {
        assert!((1..=self.elements).contains(&node), "node {node} is not a dof (1..={})", self.elements);
        self.w_offset() + 2 * (node - 1)
    }

    /// The flexible-mode generalised eigenproblem `K_ww v = lambda M_red v` on the `w` block, in
    /// the scaled coordinates of [`strain_factor`]: returns `(F, sigma^2, M~_red, h)`.
    ///
    /// For the free hub the rigid rotation is deflated exactly: every mode with `lambda != 0` is
    /// M-orthogonal to the rigid mode `e_theta`, i.e. `(M q)_theta = 0`, so
    /// `theta = -M_thw w / M_thth`, and the `w` rows give the Schur complement
    /// `M_red = M_ww - M_thw^T M_thw / M_thth` (SPD). When clamped, `M_red = M_ww`.
    ///
    /// The mass comes from `self.mass`; the stiffness from its exact factorisation (it equals
    /// `self.stiffness` to round-off, see the unit tests), which depends on `plant.ei` and `h`.
    fn reduced_problem(&self) -> (DMatrix<f64>, f64, DMatrix<f64>, f64) {
        let o = self.w_offset();
        let nw = 2 * self.elements;
        let h = self.plant.l / self.elements as f64;
        let mut m = self.mass.view((o, o), (nw, nw)).into_owned();
        if !self.hub_clamped {
            let m_thth = self.mass[(0, 0)];
            let c = self.mass.view((1, 0), (nw, 1)).into_owned();
            m -= &c * c.transpose() / m_thth;
        }
        // M~ = S^T M S, S = diag(1, 1/h, ...).
        let sc = |i: usize| if i % 2 == 1 { 1.0 / h } else { 1.0 };
        let m_scaled = DMatrix::from_fn(nw, nw, |i, j| m[(i, j)] * sc(i) * sc(j));
        let sigma2 = 2.0 * self.plant.ei / (3.0 * h * h * h);
        (strain_factor(self.elements), sigma2, m_scaled, h)
    }

    /// Natural frequencies of the uncontrolled system, rad/s, ascending, flexible modes only
    /// (`2N` values; the rigid rotation's zero is not computed at all, it is deflated exactly,
    /// see [`Self::flexible_modes`]).
    ///
    /// Accurate to near round-off across the whole spectrum: the lower part comes from the
    /// inverse form (accurate for low modes), the upper part from the direct form (accurate for
    /// high modes), split at `sqrt(lambda_1 lambda_max)`; the worst relative round-off is then
    /// about `eps sqrt(lambda_max / lambda_1)` (~1e-11 at N = 64) at the split, ~1e-14 for the
    /// low modes.
    pub fn natural_frequencies(&self) -> Vec<f64> {
        let (f, sigma2, m, _) = self.reduced_problem();
        let (low, _) = inverse_eigen(&f, sigma2, &m, false);
        let high = direct_eigenvalues(&f, sigma2, &m);
        let split = (low[0] * high[high.len() - 1]).sqrt();
        low.iter()
            .zip(&high)
            .map(|(&lo, &hi)| if lo <= split { lo } else { hi })
            .map(|l| l.max(0.0).sqrt())
            .collect()
    }

    /// Flexible modes: `(omega, phi)`, `omega` in rad/s ascending (exactly
    /// [`Self::natural_frequencies`]) and `phi` an `n x 2N` matrix whose columns are the mode
    /// shapes in full `q` coordinates (for the free hub including the `theta` component
    /// `-M_thw w / M_thth`), M-orthonormal: `phi^T M phi = I`, `phi^T K phi = diag(omega^2)`.
    /// The rigid mode of the free hub, not included, is `e_theta / sqrt(M_thth)`. The shapes
    /// come from the inverse form: the low modes' shapes are the accurate ones.
    pub fn flexible_modes(&self) -> (Vec<f64>, DMatrix<f64>) {
        let (f, sigma2, m, h) = self.reduced_problem();
        let (_, v) = inverse_eigen(&f, sigma2, &m, true);
        let mut v = v.expect("vectors requested");
        let nw = 2 * self.elements;
        // v = S v~: the slope rows carry 1/h.
        for i in (1..nw).step_by(2) {
            v.row_mut(i).scale_mut(1.0 / h);
        }
        let o = self.w_offset();
        let mut phi = DMatrix::<f64>::zeros(self.dofs(), nw);
        phi.view_mut((o, 0), (nw, nw)).copy_from(&v);
        if !self.hub_clamped {
            let m_thth = self.mass[(0, 0)];
            let c = self.mass.view((0, 1), (1, nw)).into_owned();
            let theta = &c * &v / (-m_thth);
            phi.view_mut((0, 0), (1, nw)).copy_from(&theta);
        }
        (self.natural_frequencies(), phi)
    }

    /// Highest natural frequency of the discrete model, rad/s (for explicit step limits: RK4
    /// needs `dt < 2.8 / max_frequency`). From the direct form, which resolves the top of the
    /// spectrum to relative round-off. Equals the last of [`Self::natural_frequencies`].
    pub fn max_frequency(&self) -> f64 {
        let (f, sigma2, m, _) = self.reduced_problem();
        direct_eigenvalues(&f, sigma2, &m).last().copied().unwrap_or(0.0).max(0.0).sqrt()
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    /// 4-point Gauss-Legendre on [0, 1]: exact for polynomials of degree <= 7.
    fn gauss4() -> [(f64, f64); 4] {
        let a = (3.0 / 7.0 - 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
        let b = (3.0 / 7.0 + 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
        let wa = (18.0 + 30.0f64.sqrt()) / 36.0;
        let wb = (18.0 - 30.0f64.sqrt()) / 36.0;
        [(-b, wb), (-a, wa), (a, wa), (b, wb)].map(|(x, w)| (0.5 * (x + 1.0), 0.5 * w))
    }

    /// Hermite shape functions and their second x-derivatives on an element of length h.
    fn shape(xi: f64, h: f64) -> ([f64; 4], [f64; 4]) {
        let n = [
            1.0 - 3.0 * xi * xi + 2.0 * xi.powi(3),
            h * (xi - 2.0 * xi * xi + xi.powi(3)),
            3.0 * xi * xi - 2.0 * xi.powi(3),
            h * (-xi * xi + xi.powi(3)),
        ];
        let d2 = [
            (-6.0 + 12.0 * xi) / (h * h),
            (-4.0 + 6.0 * xi) / h,
            (6.0 - 12.0 * xi) / (h * h),
            (-2.0 + 6.0 * xi) / h,
        ];
        (n, d2)
    }

    #[test]
    fn element_matrices_match_gauss_quadrature() {
        let (h, xa, r) = (0.37, 1.3, 0.5);
        let (mut m, mut k, mut c) = ([[0.0; 4]; 4], [[0.0; 4]; 4], [0.0; 4]);
        for (xi, w) in gauss4() {
            let (n, d2) = shape(xi, h);
            for i in 0..4 {
                c[i] += w * h * (xa + r + h * xi) * n[i];
                for j in 0..4 {
                    m[i][j] += w * h * n[i] * n[j];
                    k[i][j] += w * h * d2[i] * d2[j];
                }
            }
        }
        let (me, ke, ce) = (element_mass(h), element_stiffness(h), element_moment(xa, r, h));
        for i in 0..4 {
            // Both exact; they differ by round-off only.
            assert!((c[i] - ce[i]).abs() < 1e-14, "moment {i}: {} vs {}", c[i], ce[i]);
            for j in 0..4 {
                assert!((m[i][j] - me[i][j]).abs() < 1e-14, "mass {i}{j}");
                assert!((k[i][j] - ke[i][j]).abs() < 1e-12 * ke[0][0], "stiffness {i}{j}");
            }
        }
    }

    #[test]
    fn strain_factor_reproduces_the_stiffness() {
        // S^T K_ww S = sigma^2 F^T F with S = diag(1, 1/h, ...): K_ww = sigma^2 (F S^-1)^T (F S^-1).
        let p = Plant::und();
        for n in [1usize, 3, 17] {
            let c = FemModel::assemble_hub_clamped(&p, n);
            let h = p.l / n as f64;
            let mut fs = strain_factor(n);
            for j in (1..2 * n).step_by(2) {
                fs.column_mut(j).scale_mut(h);
            }
            let k = (fs.transpose() * &fs) * (2.0 * p.ei / (3.0 * h.powi(3)));
            let scale = c.stiffness.amax();
            assert!((&k - &c.stiffness).amax() < 1e-14 * scale, "N = {n}");
            // Lower triangular with diagonal 3, 2 sqrt(3).
            let f = strain_factor(n);
            assert_eq!(f.upper_triangle(), DMatrix::from_diagonal(&f.diagonal()));
        }
    }

    #[test]
    fn mass_spd_stiffness_psd_one_rigid_mode() {
        let p = Plant::table1();
        let f = FemModel::assemble(&p, 8);
        assert_eq!(f.dofs(), 17);
        assert_eq!(f.theta_index(), Some(0));
        assert_eq!(f.tip_w_index(), 15);
        assert_eq!(f.w_index(8), 15);
        assert_eq!(&f.mass, &f.mass.transpose());
        assert_eq!(&f.stiffness, &f.stiffness.transpose());
        assert!(f.mass.clone().cholesky().is_some(), "M must be SPD");
        let mut ev: Vec<f64> = f.stiffness.symmetric_eigenvalues().iter().cloned().collect();
        ev.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let top = ev[ev.len() - 1];
        // Exactly one zero eigenvalue (the theta row/column of K are zero), the rest positive.
        assert!(ev[0].abs() <= 1e-13 * top, "rigid eigenvalue {}", ev[0]);
        assert!(ev[1] > 1e-8 * top, "second eigenvalue {} must be positive", ev[1]);
        assert!(f.stiffness.row(0).iter().all(|&x| x == 0.0));

        let c = FemModel::assemble_hub_clamped(&p, 8);
        assert_eq!(c.dofs(), 16);
        assert_eq!(c.theta_index(), None);
        assert_eq!(c.tip_w_index(), 14);
        assert!(c.stiffness.clone().cholesky().is_some(), "clamped K must be SPD");
    }

    #[test]
    fn hub_inertia_and_moment_are_exact() {
        let p = Plant::table1();
        let f = FemModel::assemble(&p, 5);
        let (l, r) = (p.l, p.r);
        let want = p.ih + 2.0 * p.rho_m * ((l + r).powi(3) - r.powi(3)) / 3.0;
        assert!((f.mass[(0, 0)] - want).abs() < 1e-12 * want);
        // A deflection w(x) = x^2 (exact in the cubic space, w(0) = w_x(0) = 0):
        // M_thw . w = 2 rho int (x + r) x^2 = 2 rho (l^4/4 + r l^3/3).
        let mut w = DVector::<f64>::zeros(f.dofs());
        let h = l / 5.0;
        for k in 1..=5 {
            let x = k as f64 * h;
            w[f.w_index(k)] = x * x;
            w[f.w_index(k) + 1] = 2.0 * x;
        }
        let want_c = 2.0 * p.rho_m * (l.powi(4) / 4.0 + r * l.powi(3) / 3.0);
        let got_c = f.mass.row(0).transpose().dot(&w);
        assert!((got_c - want_c).abs() < 1e-12 * want_c, "{got_c} vs {want_c}");
        // Strain energy of w = x^2: EI int (2)^2 dx = 4 EI l, i.e. 1/2 w^T K w = 4 EI l.
        let v = 0.5 * w.dot(&(&f.stiffness * &w));
        assert!((v - 4.0 * p.ei * l).abs() < 1e-12 * v, "{v}");
        // Kinetic part: 1/2 w^T M w = rho int x^4 = rho l^5 / 5.
        let t = 0.5 * w.dot(&(&f.mass * &w));
        let want_t = p.rho_m * l.powi(5) / 5.0;
        assert!((t - want_t).abs() < 1e-12 * want_t);
    }

    #[test]
    fn power_of_the_inputs_is_consistent() {
        // b_tau . q_t = theta_t and b_f . q_t = 2 z_t(l): the discrete dH/dt = tau theta_t + 2 f z_t(l).
        let p = Plant::und();
        for f in [FemModel::assemble(&p, 6), FemModel::assemble_hub_clamped(&p, 6)] {
            let qdot = DVector::from_fn(f.dofs(), |i, _| (i as f64 * 0.7).sin() + 0.3);
            let th = f.theta_index().map_or(0.0, |i| qdot[i]);
            assert!((f.b_tau.dot(&qdot) - th).abs() < 1e-15);
            assert!((f.b_f.dot(&qdot) - 2.0 * f.tip_velocity(&qdot)).abs() < 1e-13);
        }
        let f = FemModel::assemble(&p, 6);
        let mut e = DVector::<f64>::zeros(f.dofs());
        e[0] = 1.0;
        assert_eq!(f.angular_momentum(&e), f.mass[(0, 0)]);
        // Rigid rotation: energy is 1/2 M_thth theta_t^2, tip velocity (l + r) theta_t.
        assert!((f.energy(&DVector::zeros(f.dofs()), &e) - 0.5 * f.mass[(0, 0)]).abs() < 1e-12);
        assert_eq!(f.tip_velocity(&e), p.l + p.r);
        // Clamped: the beams' angular momentum uses the same coupling as the free model.
        let c = FemModel::assemble_hub_clamped(&p, 6);
        let qc = DVector::from_fn(c.dofs(), |i, _| (i as f64).cos());
        let mut qf = DVector::<f64>::zeros(f.dofs());
        qf.rows_mut(1, c.dofs()).copy_from(&qc);
        let lf = f.angular_momentum(&qf);
        assert!((c.angular_momentum(&qc) - lf).abs() < 1e-12 * lf.abs().max(1.0));
    }

    #[test]
    fn flexible_modes_are_orthonormal_and_match_frequencies() {
        let p = Plant::table1();
        for f in [FemModel::assemble(&p, 10), FemModel::assemble_hub_clamped(&p, 10)] {
            let (om, phi) = f.flexible_modes();
            let freq = f.natural_frequencies();
            assert_eq!(om.len(), 20);
            for (a, b) in om.iter().zip(&freq) {
                assert!((a - b).abs() <= 1e-9 * b, "{a} vs {b}");
            }
            let g = phi.transpose() * &f.mass * &phi;
            let kk = phi.transpose() * &f.stiffness * &phi;
            for i in 0..20 {
                for j in 0..20 {
                    let want_m = if i == j { 1.0 } else { 0.0 };
                    assert!((g[(i, j)] - want_m).abs() < 1e-9, "phi^T M phi [{i},{j}] = {}", g[(i, j)]);
                    let want_k = if i == j { om[i] * om[i] } else { 0.0 };
                    let scale = om[i] * om[j];
                    assert!((kk[(i, j)] - want_k).abs() < 1e-7 * scale, "phi^T K phi [{i},{j}]");
                }
            }
            if !f.hub_clamped {
                // Flexible modes carry no angular momentum (M-orthogonal to the rigid mode).
                for i in 0..20 {
                    let lm = f.angular_momentum(&phi.column(i).into_owned());
                    assert!(lm.abs() < 1e-9, "mode {i} angular momentum {lm}");
                }
            }
            let wmax = f.max_frequency();
            assert_eq!(wmax, freq[19]);
            // Against the plain full-matrix route (Cholesky of M, eigenvalues of L^-1 K L^-T),
            // which is also accurate at the top of the spectrum.
            let l = f.mass.clone().cholesky().unwrap().l();
            let x = l.solve_lower_triangular(&f.stiffness).unwrap();
            let a = l.solve_lower_triangular(&x.transpose()).unwrap();
            let top = a.symmetric_eigenvalues().iter().cloned().fold(0.0, f64::max).sqrt();
            assert!((wmax - top).abs() < 1e-12 * wmax, "{wmax} vs {top}");
        }
    }
}
