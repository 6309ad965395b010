//! The analytic frequency equation of the uncontrolled hub + two beams (`shared/DESIGN.md` §1),
//! its limits, and a FEM-vs-analytic table.
//!
//! # Well-scaled form
//!
//! The §1 determinant in `(c1, c2, c3, c4, Theta)` has `cosh sl`, `sinh sl` entries: evaluated as
//! written, its LU suffers cancellation of order `eps * e^(sl)` and is useless beyond a few
//! modes. We evaluate it exactly through an equivalent O(1) determinant instead. With
//! `beta = s l`, `E = e^-beta`, `a = r s`, `J = Ih / (rho_m l^3)`, write the cosh/sinh part of
//! the mode as `p e^(s(x - l)) + q e^(-sx)` (`c1 = E p + q`, `c2 = E p - q`), and scale
//! `Theta = s Theta'`, row 2 by `1/s`, row 5 by `1/(EI s^2)`. Then
//!
//! ```text
//! B = [  E          1         1    0    -a      ]   z(0) = r Theta
//!     [  E         -1         0    1    -1      ]   z_x(0) = Theta
//!     [  1          E        -c   -sn    0      ]   z_xx(l) = 0
//!     [  1         -E         sn  -c     0      ]   z_xxx(l) = 0
//!     [ -2E(1-a)  -2(1+a)     2   -2a   -J b^3  ]   hub equation
//! det(§1) = -(e^beta / 2) EI s^2 det(B)
//! ```
//!
//! Every entry of `B` is bounded (row 5 is further divided by `2 + 2a + J beta^3` for root
//! finding), and `det B` is an entire function of `beta`: no poles, so every sign change is a
//! root. `det B` also vanishes at `beta = 0`, where the basis degenerates; that point is the rigid
//! mode and is never scanned (all flexible roots have `beta >= 1.8751`, the clamped-free
//! fundamental, by interlacing: clamping `theta` is one constraint).

use nalgebra::Matrix5;

use crate::params::Plant;
use crate::truth::fem::FemModel;

/// `beta = s l` at which root scans start: above the degenerate `beta = 0` and well below the
/// lowest possible flexible root (1.8751, the clamped-free fundamental).
const SCAN_START: f64 = 0.5;
/// Scan step in `beta`. Consecutive roots are about `pi` apart (never closer than the
/// interlacing with the clamped-free roots allows), so this cannot step over a pair of roots.
const SCAN_STEP: f64 = 0.01;

/// `s = (rho_m omega^2 / EI)^(1/4)`, 1/m.
fn wavenumber(plant: &Plant, omega: f64) -> f64 {
    (plant.rho_m * omega * omega / plant.ei).sqrt().sqrt()
}

/// `omega = beta^2 sqrt(EI / (rho_m l^4))`, rad/s.
fn omega_of_beta(plant: &Plant, beta: f64) -> f64 {
    beta * beta / (plant.l * plant.l) * plant.beam_c()
}

/// The O(1) matrix `B(beta)` of the module documentation (row 5 unnormalised).
fn scaled_matrix(plant: &Plant, beta: f64) -> Matrix5<f64> {
    let e = (-beta).exp();
    let a = plant.r / plant.l * beta;
    let j = plant.ih / (plant.rho_m * plant.l.powi(3));
    let (sn, c) = beta.sin_cos();
    #[rustfmt::skip]
    let b = Matrix5::new(
        e,                    1.0,              1.0,  0.0,       -a,
        e,                   -1.0,              0.0,  1.0,       -1.0,
        1.0,                  e,               -c,   -sn,         0.0,
        1.0,                 -e,                sn,  -c,          0.0,
        -2.0 * e * (1.0 - a), -2.0 * (1.0 + a), 2.0, -2.0 * a,   -j * beta.powi(3),
    );
    b
}

/// `det B(beta)` with rows 1 and 5 divided by their positive scales `1 + a` and
/// `2 + 2a + J beta^3`: O(1), same zeros and signs as `det B`. Used for root finding.
fn normalized_det(plant: &Plant, beta: f64) -> f64 {
    let a = plant.r / plant.l * beta;
    let j = plant.ih / (plant.rho_m * plant.l.powi(3));
    let mut b = scaled_matrix(plant, beta);
    let s1 = 1.0 + a;
    let s5 = 2.0 + 2.0 * a + j * beta.powi(3);
    for k in 0..5 {
        b[(0, k)] /= s1;
        b[(4, k)] /= s5;
    }
    b.determinant()
}

/// The 5x5 determinant of `shared/DESIGN.md` §1 at angular frequency `omega` (rad/s), in the
/// units of the §1 matrix as written (rows: `z(0) - r Theta`, `z_x(0) - Theta`, `z_xx(l)/s^2`,
/// `z_xxx(l)/s^3`, hub equation in N m); zero at a natural frequency and at `omega = 0` (the
/// rigid mode). Evaluated exactly but without cancellation through the well-scaled form
/// (module documentation), `det = -(e^(sl) / 2) EI s^2 det B`; it overflows to infinity only
/// for `s l > ~700` (mode number above ~220). Even in `omega`.
pub fn frequency_determinant(plant: &Plant, omega: f64) -> f64 {
    let s = wavenumber(plant, omega);
    let beta = s * plant.l;
    -0.5 * beta.exp() * plant.ei * s * s * scaled_matrix(plant, beta).determinant()
}

/// Sign changes of `f` on `[SCAN_START, ...)` in steps of `SCAN_STEP`, each refined by bisection
/// to adjacent floating-point numbers; the first `count` roots, ascending.
fn scan_roots(count: usize, f: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut roots = Vec::with_capacity(count);
    let mut k = 0usize;
    let mut a = SCAN_START;
    let mut fa = f(a);
    while roots.len() < count {
        k += 1;
        let b = SCAN_START + k as f64 * SCAN_STEP;
        let fb = f(b);
        assert!(
            fb.is_finite(),
            "frequency equation is not finite at beta = {b}"
        );
        if fb == 0.0 {
            roots.push(b);
            // Restart just past the exact root.
            k += 1;
            a = SCAN_START + k as f64 * SCAN_STEP;
            fa = f(a);
            continue;
        }
        if fa.signum() != fb.signum() {
            roots.push(bisect(&f, a, b, fa));
        }
        a = b;
        fa = fb;
    }
    roots
}

/// Bisection on a bracket `[a, b]` with `f(a) = fa`, `f(a) f(b) < 0`, down to adjacent doubles
/// (relative width ~1e-16); returns the midpoint of the final bracket.
fn bisect(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if fm.signum() == fa.signum() {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// First `count` flexible natural frequencies (rad/s, ascending) from the frequency equation of
/// `shared/DESIGN.md` §1 (roots in `beta = s l`, refined to ~1e-16 relative; the rigid mode
/// `omega = 0` is not reported). Works for any valid plant, including `Ih = 0, r = 0` (the
/// pinned-free beam) and very large `Ih` (approaching the clamped-free beam).
pub fn analytic_frequencies(plant: &Plant, count: usize) -> Vec<f64> {
    if let Err(e) = plant.validate() {
        panic!("analytic_frequencies: {e}");
    }
    scan_roots(count, |beta| normalized_det(plant, beta))
        .into_iter()
        .map(|beta| omega_of_beta(plant, beta))
        .collect()
}

/// Roots `beta = s l` of the frequency equation, the first `count` (ascending), dimensionless.
pub fn analytic_betas(plant: &Plant, count: usize) -> Vec<f64> {
    if let Err(e) = plant.validate() {
        panic!("analytic_betas: {e}");
    }
    scan_roots(count, |beta| normalized_det(plant, beta))
}

/// Roots of `cosh(bl) cos(bl) = -1` (the clamped-free beam), the first `count`, ascending,
/// found from the bounded equivalent `cos(bl) + 1 / cosh(bl) = 0`.
pub fn clamped_free_betas(count: usize) -> Vec<f64> {
    scan_roots(count, |b| b.cos() + 1.0 / b.cosh())
}

/// Clamped-free beam (`Ih -> infinity` limit): roots of `cosh(bl) cos(bl) = -1`,
/// `omega = (bl)^2 sqrt(EI / (rho_m l^4))`, rad/s, the first `count`, ascending.
pub fn clamped_free_frequencies(plant: &Plant, count: usize) -> Vec<f64> {
    clamped_free_betas(count)
        .into_iter()
        .map(|b| omega_of_beta(plant, b))
        .collect()
}

/// One row of the FEM-vs-analytic frequency table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeRow {
    /// Mode number, 1-based (flexible modes; the rigid rotation is not counted).
    pub mode: usize,
    /// Root of the frequency equation, rad/s.
    pub analytic_rad_s: f64,
    /// Free-hub Hermite FEM frequency, rad/s.
    pub fem_rad_s: f64,
    /// Signed relative error `(fem - analytic) / analytic`. Non-negative in exact arithmetic
    /// (the FEM is a Rayleigh-Ritz approximation, an upper bound).
    pub rel_error: f64,
}

/// The first `count` flexible modes (at most the `2 * elements` the FEM has): analytic vs
/// free-hub FEM with `elements` Hermite elements per beam.
pub fn modes_table(plant: &Plant, count: usize, elements: usize) -> Vec<ModeRow> {
    let fem = FemModel::assemble(plant, elements).natural_frequencies();
    let count = count.min(fem.len());
    let ana = analytic_frequencies(plant, count);
    ana.iter()
        .zip(&fem)
        .enumerate()
        .map(|(i, (&a, &f))| ModeRow {
            mode: i + 1,
            analytic_rad_s: a,
            fem_rad_s: f,
            rel_error: (f - a) / a,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The §1 matrix exactly as written, evaluated naively.
    fn raw_det(p: &Plant, omega: f64) -> f64 {
        let s = wavenumber(p, omega);
        let sl = s * p.l;
        let (ch, sh, c, sn) = (sl.cosh(), sl.sinh(), sl.cos(), sl.sin());
        let (ei, r) = (p.ei, p.r);
        #[rustfmt::skip]
        let a = Matrix5::new(
            1.0,              0.0,                  1.0,             0.0,                  -r,
            0.0,              s,                    0.0,             s,                    -1.0,
            ch,               sh,                  -c,              -sn,                    0.0,
            sh,               ch,                   sn,             -c,                     0.0,
            -2.0 * ei * s * s, 2.0 * r * ei * s.powi(3), 2.0 * ei * s * s, -2.0 * r * ei * s.powi(3), -p.ih * omega * omega,
        );
        a.determinant()
    }

    #[test]
    fn scaled_form_equals_the_raw_determinant() {
        // For small s l the raw LU is accurate (cancellation ~ eps e^(sl)), so both must agree.
        for p in [
            Plant::table1(),
            Plant::und(),
            Plant {
                ih: 0.0,
                r: 0.0,
                ..Plant::table1()
            },
        ] {
            for &omega in &[0.05, 0.3, 0.77, 1.4, 2.9] {
                let (a, b) = (frequency_determinant(&p, omega), raw_det(&p, omega));
                assert!(
                    (a - b).abs() <= 1e-10 * b.abs(),
                    "omega {omega}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn clamped_free_literature_values() {
        let b = clamped_free_betas(5);
        let want = [
            1.875_104_068_7,
            4.694_091_132_9,
            7.854_757_438_2,
            10.995_540_734_9,
            14.137_168_391_0,
        ];
        for (g, w) in b.iter().zip(want) {
            // Literature values to 11 significant digits.
            assert!((g - w).abs() < 1e-9, "{g} vs {w}");
        }
    }

    #[test]
    fn modes_table_rows() {
        let t = modes_table(&Plant::table1(), 50, 4);
        assert_eq!(t.len(), 8, "capped at 2N FEM modes");
        assert_eq!(t[0].mode, 1);
        assert!(
            t.iter().all(|r| r.rel_error > -1e-12),
            "FEM is an upper bound"
        );
    }
}
