//! Unit tests of the FEM model: element matrices against quadrature, the strain factor against
//! the assembled stiffness, the structure of `M` and `K`, exact integrals, and the modes.

use super::element::{element_mass, element_moment, element_stiffness};
use super::modes::strain_factor;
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
    let (me, ke, ce) = (
        element_mass(h),
        element_stiffness(h),
        element_moment(xa, r, h),
    );
    for i in 0..4 {
        // Both exact; they differ by round-off only.
        assert!(
            (c[i] - ce[i]).abs() < 1e-14,
            "moment {i}: {} vs {}",
            c[i],
            ce[i]
        );
        for j in 0..4 {
            assert!((m[i][j] - me[i][j]).abs() < 1e-14, "mass {i}{j}");
            assert!(
                (k[i][j] - ke[i][j]).abs() < 1e-12 * ke[0][0],
                "stiffness {i}{j}"
            );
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
    let mut ev: Vec<f64> = f
        .stiffness
        .symmetric_eigenvalues()
        .iter()
        .cloned()
        .collect();
    ev.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let top = ev[ev.len() - 1];
    // Exactly one zero eigenvalue (the theta row/column of K are zero), the rest positive.
    assert!(ev[0].abs() <= 1e-13 * top, "rigid eigenvalue {}", ev[0]);
    assert!(
        ev[1] > 1e-8 * top,
        "second eigenvalue {} must be positive",
        ev[1]
    );
    assert!(f.stiffness.row(0).iter().all(|&x| x == 0.0));

    let c = FemModel::assemble_hub_clamped(&p, 8);
    assert_eq!(c.dofs(), 16);
    assert_eq!(c.theta_index(), None);
    assert_eq!(c.tip_w_index(), 14);
    assert!(
        c.stiffness.clone().cholesky().is_some(),
        "clamped K must be SPD"
    );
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
    assert!(
        (got_c - want_c).abs() < 1e-12 * want_c,
        "{got_c} vs {want_c}"
    );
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
    for f in [
        FemModel::assemble(&p, 6),
        FemModel::assemble_hub_clamped(&p, 6),
    ] {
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
    for f in [
        FemModel::assemble(&p, 10),
        FemModel::assemble_hub_clamped(&p, 10),
    ] {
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
                assert!(
                    (g[(i, j)] - want_m).abs() < 1e-9,
                    "phi^T M phi [{i},{j}] = {}",
                    g[(i, j)]
                );
                let want_k = if i == j { om[i] * om[i] } else { 0.0 };
                let scale = om[i] * om[j];
                assert!(
                    (kk[(i, j)] - want_k).abs() < 1e-7 * scale,
                    "phi^T K phi [{i},{j}]"
                );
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
        let top = a
            .symmetric_eigenvalues()
            .iter()
            .cloned()
            .fold(0.0, f64::max)
            .sqrt();
        assert!((wmax - top).abs() < 1e-12 * wmax, "{wmax} vs {top}");
    }
}

/// Theory of modal damping: the first-order system `[[0, I], [-M^-1 K, -M^-1 C]]` with the
/// modal damping matrix has, for every elastic mode, the eigenvalue pair
/// `omega (-zeta +- i sqrt(1 - zeta^2))`, and the rigid mode's double zero; found here by the
/// general (non-symmetric) eigen solver, not by the modes `C` was built from.
#[test]
fn modal_damping_gives_each_elastic_mode_its_ratio_and_the_rigid_mode_none() {
    let zeta = 0.02;
    let f = FemModel::assemble(&Plant::table1(), 4);
    assert!(f.modal_damping(0.0).is_none());
    let c = f.modal_damping(zeta).unwrap();
    let n = f.dofs();
    // The rigid rotation is undamped: C e_theta = 0 (to round-off of C's scale).
    let scale = c.abs().max();
    for i in 0..n {
        assert!(
            c[(i, 0)].abs() < 1e-12 * scale,
            "C[{i}, theta] = {}",
            c[(i, 0)]
        );
    }
    let minv = f.mass.clone().try_inverse().unwrap();
    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n))
        .copy_from(&DMatrix::identity(n, n));
    a.view_mut((n, 0), (n, n))
        .copy_from(&-(&minv * &f.stiffness));
    a.view_mut((n, n), (n, n)).copy_from(&-(&minv * &c));
    let mut eig: Vec<_> = a.complex_eigenvalues().iter().copied().collect();
    eig.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
    let omega = f.natural_frequencies();
    // Round-off of the non-symmetric solver: about eps ||A|| ~ eps omega_max^2 absolute.
    let tol = 1e-13 * omega[omega.len() - 1].powi(2);
    assert!(
        eig[0].norm() < tol && eig[1].norm() < tol,
        "rigid pair {:?}",
        &eig[..2]
    );
    for (k, w) in omega.iter().enumerate() {
        for lam in &eig[2 + 2 * k..4 + 2 * k] {
            let ratio = -lam.re / lam.norm();
            assert!(
                (lam.norm() - w).abs() < tol + 1e-9 * w,
                "mode {k}: |lambda| {} vs {w}",
                lam.norm()
            );
            assert!(
                (ratio - zeta).abs() < tol / w + 1e-9,
                "mode {k}: ratio {ratio}"
            );
        }
    }
}
