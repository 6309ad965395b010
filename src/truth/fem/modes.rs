//! The flexible-mode eigen-solution: the exact strain factor of the stiffness, the inverse and
//! direct eigen forms, and from them the natural frequencies and the M-orthonormal mode shapes.

use nalgebra::DMatrix;

use super::FemModel;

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
pub(super) fn strain_factor(elements: usize) -> DMatrix<f64> {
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
        let mut lambda: Vec<f64> = a
            .symmetric_eigenvalues()
            .iter()
            .map(|&nu| sigma2 / nu)
            .collect();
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
    let c = m_scaled
        .clone()
        .cholesky()
        .expect("mass matrix must be positive definite")
        .l();
    // B^T = C^-1 F^T.
    let bt = c
        .solve_lower_triangular(&f.transpose())
        .expect("Cholesky factor is nonsingular");
    let a = &bt * bt.transpose() * sigma2;
    let a = (&a + a.transpose()) * 0.5;
    let mut lambda: Vec<f64> = a.symmetric_eigenvalues().iter().cloned().collect();
    lambda.sort_by(|a, b| a.partial_cmp(b).unwrap());
    lambda
}

impl FemModel {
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
        direct_eigenvalues(&f, sigma2, &m)
            .last()
            .copied()
            .unwrap_or(0.0)
            .max(0.0)
            .sqrt()
    }
}
