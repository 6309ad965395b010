//! Closed-form modes of the hub + two-beam system for the modal kernel (DESIGN.md §1, §7).
//!
//! Independent of the truth tier (which judges the kernel): the frequency equation is solved here
//! from its own well-scaled form, and the modal masses come from closed-form integrals.
//!
//! ## The frequency equation, dimensionless
//! With `sigma = s l`, `s^4 = rho_m omega^2 / EI`, `xi = x / l`, `rho_r = r / l` and
//! `mu = Ih / (rho_m l^3)`, a mode with hub amplitude `Theta = 1` has the absolute transverse shape
//! `Z(x) = l y(xi)`,
//!
//! ```text
//! y(xi) = a e^{-sigma xi} + b e^{sigma (xi - 1)} + c cos(sigma xi) + d sin(sigma xi)
//! ```
//!
//! (a basis bounded by 1 on [0, 1], so high modes lose no digits to `cosh - sinh` cancellation),
//! with `y(0) = rho_r`, `y'(0) = 1` (clamp), `y''(1) = y'''(1) = 0` (free tip) and the hub equation
//! `mu sigma^2 / 2 + y''(0) / sigma^2 - rho_r y'''(0) / sigma^2 = 0` (from
//! `Ih omega^2 Theta + 2 EI (Z''(0) - r Z'''(0)) = 0`). The 5x5 determinant of that homogeneous
//! system in `(a, b, c, d, Theta)` is [`frequency_function`].
//!
//! ## Brackets
//! Fixing the hub (`Theta = 0`) gives the clamped-free beam, `1 + cosh(beta) cos(beta) = 0`, whose
//! roots `beta_k` do not depend on the plant. Fixing one coordinate of a conservative system
//! interlaces its spectrum (Rayleigh), so the k-th elastic root lies in `[beta_k, beta_{k+1}]`:
//! one sign change of the determinant per bracket, found by the Illinois method.
//!
//! ## Modal masses and gains
//! The modal mass (Theta = 1) is `Ih + 2 rho_m l^3 int_0^1 y^2 dxi`, the integral in closed form
//! from the ten integrals of products of the basis functions. Mass-normalised by `1/sqrt(mass)`,
//! the mode's hub angle is `Theta_k`, its absolute tip displacement `Z_k(l)` and its tip deflection
//! `W_k(l) = Z_k(l) - (l + r) Theta_k`; the modal equation is
//! `eta_k'' + omega_k^2 eta_k = Theta_k tau + 2 Z_k(l) f` (the virtual work of the torque and of the
//! two tip forces).

use crate::params::Plant;

/// Largest number of elastic modes the kernels carry (defined with the parameter it bounds).
pub use crate::params::MAX_MODES;

/// Roots `beta_k` of `1 + cosh(beta) cos(beta) = 0` (clamped-free beam), k = 1..=MAX_MODES + 1,
/// refined by Newton from the asymptote `(k - 1/2) pi` (to round-off).
pub fn clamped_free_roots() -> [f64; MAX_MODES + 1] {
    let mut out = [0.0; MAX_MODES + 1];
    for (k, o) in out.iter_mut().enumerate() {
        let mut b = (k as f64 + 0.5) * std::f64::consts::PI;
        if k == 0 {
            b = 1.875;
        }
        // g(b) = e^{-b} + cos(b) (cosh-scaled form of 1 + cosh cos = 0, divided by cosh b / 2 ... up
        // to a positive factor): g = 2 e^{-b} / (1 + e^{-2b}) + cos b.
        for _ in 0..60 {
            let em = (-b).exp();
            let sech = 2.0 * em / (1.0 + em * em);
            let tanh = (1.0 - em * em) / (1.0 + em * em);
            let g = sech + b.cos();
            let dg = -sech * tanh - b.sin();
            let step = g / dg;
            b -= step;
            if step.abs() < 1e-15 * b {
                break;
            }
        }
        *o = b;
    }
    out
}

/// The plant's dimensionless groups: `(mu, rho_r)` = `(Ih / (rho_m l^3), r / l)`.
pub fn dimensionless(plant: &Plant) -> (f64, f64) {
    (
        plant.ih / (plant.rho_m * plant.l.powi(3)),
        plant.r / plant.l,
    )
}

/// The 5x5 system of the mode at `sigma` (rows: y(0), y'(0)/sigma... see the module doc), unknowns
/// `(a, b, c, d, Theta)`.
fn system(sigma: f64, mu: f64, rho_r: f64) -> [[f64; 5]; 5] {
    let e = (-sigma).exp();
    let (sn, cs) = sigma.sin_cos();
    [
        [1.0, e, 1.0, 0.0, -rho_r],
        [-sigma, sigma * e, 0.0, sigma, -1.0],
        [e, 1.0, -cs, -sn, 0.0],
        [-e, 1.0, sn, -cs, 0.0],
        [
            1.0 + rho_r * sigma,
            e * (1.0 - rho_r * sigma),
            -1.0,
            rho_r * sigma,
            0.5 * mu * sigma * sigma,
        ],
    ]
}

/// Determinant of an n x n matrix (n <= 5) by Gaussian elimination with partial pivoting.
fn det<const N: usize>(mut a: [[f64; N]; N]) -> f64 {
    let mut d = 1.0;
    for col in 0..N {
        let piv = (col..N)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        if a[piv][col] == 0.0 {
            return 0.0;
        }
        if piv != col {
            a.swap(piv, col);
            d = -d;
        }
        d *= a[col][col];
        for row in col + 1..N {
            let f = a[row][col] / a[col][col];
            for k in col..N {
                a[row][k] -= f * a[col][k];
            }
        }
    }
    d
}

/// The frequency determinant at `sigma` (zero at the elastic modes).
pub fn frequency_function(sigma: f64, mu: f64, rho_r: f64) -> f64 {
    det(system(sigma, mu, rho_r))
}

/// The elastic roots `sigma_1..=sigma_count` of `frequency_function`, the k-th in its interlacing
/// bracket `[beta_k, beta_{k+1}]` (see the module docs).
///
/// Each root after the first is first sought in the part of its bracket below a guess: its
/// fractional position in the bracket falls with k (for the Table 1 plant 0.32, 0.08, 0.03, 0.01,
/// ...; near 0.5 for a light hub), so 1.5x the previous root's position nearly always brackets it
/// and the search starts from a bracket up to 50x narrower; where it does not, the rest of the
/// bracket is searched. With the stop below, 6.3 evaluations per root on random plants (Case 1's
/// ranges and far wider ones), against 12.5 for the previous plain Illinois over the whole bracket.
fn elastic_roots(count: usize, mu: f64, rho_r: f64) -> Vec<f64> {
    let roots = clamped_free_roots();
    let mut out = Vec::with_capacity(count);
    let mut frac: Option<f64> = None;
    for k in 0..count {
        let (lo, hi) = (roots[k], roots[k + 1]);
        let flo = frequency_function(lo, mu, rho_r);
        let sigma = match frac {
            Some(fr) if 1.5 * fr < 0.9 => {
                let g = lo + 1.5 * fr * (hi - lo);
                let fg = frequency_function(g, mu, rho_r);
                if (fg > 0.0) != (flo > 0.0) || fg == 0.0 {
                    bracketed_root(lo, flo, g, fg, mu, rho_r)
                } else {
                    bracketed_root(g, fg, hi, frequency_function(hi, mu, rho_r), mu, rho_r)
                }
            }
            _ => bracketed_root(lo, flo, hi, frequency_function(hi, mu, rho_r), mu, rho_r),
        };
        frac = Some((sigma - lo) / (hi - lo));
        out.push(sigma);
    }
    out
}

/// Root of `frequency_function` in the bracket `[lo, hi]` (sign change; `flo`, `fhi` its values
/// there): regula falsi with the Anderson-Bjorck weight on an end kept twice in a row (Illinois
/// halves it instead), to `ROOT_REL_TOL`.
fn bracketed_root(
    mut lo: f64,
    mut flo: f64,
    mut hi: f64,
    mut fhi: f64,
    mu: f64,
    rho_r: f64,
) -> f64 {
    if flo == 0.0 {
        return lo;
    }
    if fhi == 0.0 {
        return hi;
    }
    let mut x = 0.5 * (lo + hi);
    // Which end the last iterate replaced (1: hi, -1: lo): an end kept twice in a row is weighted.
    let mut side = 0;
    for _ in 0..200 {
        let prev = x;
        // The secant point as a correction of an end: no cancellation near convergence.
        x = hi - fhi * (hi - lo) / (fhi - flo);
        if !(x > lo && x < hi) {
            // The secant point is a convex combination of the ends: outside only by rounding, on
            // an end whose value is round-off against the other's (that end is the root), or NaN.
            if x.is_nan() {
                x = 0.5 * (lo + hi);
            } else {
                x = if flo.abs() <= fhi.abs() { lo } else { hi };
                break;
            }
        }
        if (x - prev).abs() <= ROOT_REL_TOL * x || (hi - lo) <= ROOT_REL_TOL * hi {
            break;
        }
        let fx = frequency_function(x, mu, rho_r);
        if fx == 0.0 {
            break;
        }
        if (fx > 0.0) == (fhi > 0.0) {
            if side == 1 {
                let m = 1.0 - fx / fhi;
                flo *= if m > 0.0 { m } else { 0.5 };
            }
            hi = x;
            fhi = fx;
            side = 1;
        } else {
            if side == -1 {
                let m = 1.0 - fx / flo;
                fhi *= if m > 0.0 { m } else { 0.5 };
            }
            lo = x;
            flo = fx;
            side = -1;
        }
    }
    x
}

/// Relative tolerance of the elastic roots `sigma` (the frequencies then to twice it): 1e-14,
/// a few ulp above the determinant's round-off, far below every use (the truth tier and the modal
/// kernel agree to ~1e-6 on the outputs).
const ROOT_REL_TOL: f64 = 1e-14;

/// Solves the 4x4 beam rows for `(a, b, c, d)` with `Theta = 1`.
fn shape_coefficients(sigma: f64, mu: f64, rho_r: f64) -> [f64; 4] {
    let s = system(sigma, mu, rho_r);
    let mut a = [[0.0; 5]; 4];
    for i in 0..4 {
        for j in 0..4 {
            a[i][j] = s[i][j];
        }
        a[i][4] = -s[i][4];
    }
    // Gaussian elimination with partial pivoting on the augmented 4x5.
    for col in 0..4 {
        let piv = (col..4)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(piv, col);
        for row in col + 1..4 {
            let f = a[row][col] / a[col][col];
            for k in col..5 {
                a[row][k] -= f * a[col][k];
            }
        }
    }
    let mut x = [0.0; 4];
    for i in (0..4).rev() {
        let mut acc = a[i][4];
        for k in i + 1..4 {
            acc -= a[i][k] * x[k];
        }
        x[i] = acc / a[i][i];
    }
    x
}

/// `int_0^1 y^2 dxi` for `y = a e^{-s xi} + b e^{s(xi-1)} + c cos(s xi) + d sin(s xi)`, closed form.
fn shape_square_integral(sigma: f64, co: &[f64; 4]) -> f64 {
    let s = sigma;
    let e = (-s).exp();
    let (sn, cs) = s.sin_cos();
    let (sn2, _) = (2.0 * s).sin_cos();
    // Basis integrals.
    let i_aa = (1.0 - e * e) / (2.0 * s);
    let i_bb = i_aa;
    let i_ab = e;
    let i_cc = 0.5 + sn2 / (4.0 * s);
    let i_dd = 0.5 - sn2 / (4.0 * s);
    let i_cd = sn * sn / (2.0 * s);
    // int e^{-s xi} e^{i s xi} = (e^{(-1+i)s} - 1) / ((-1+i) s); 1/(-1+i) = (-1-i)/2.
    let (nr, ni) = (e * cs - 1.0, e * sn);
    let (ac_re, ac_im) = ((-nr + ni) / (2.0 * s), (-nr - ni) / (2.0 * s));
    // int e^{s(xi-1)} e^{i s xi} = (e^{i s} - e^{-s}) / ((1+i) s); 1/(1+i) = (1-i)/2.
    let (mr, mi) = (cs - e, sn);
    let (bc_re, bc_im) = ((mr + mi) / (2.0 * s), (mi - mr) / (2.0 * s));
    let [a, b, c, d] = *co;
    a * a * i_aa
        + b * b * i_bb
        + c * c * i_cc
        + d * d * i_dd
        + 2.0
            * (a * b * i_ab
                + a * c * ac_re
                + a * d * ac_im
                + b * c * bc_re
                + b * d * bc_im
                + c * d * i_cd)
}

/// `y(1)` of the shape.
fn shape_at_tip(sigma: f64, co: &[f64; 4]) -> f64 {
    let e = (-sigma).exp();
    let (sn, cs) = sigma.sin_cos();
    co[0] * e + co[1] + co[2] * cs + co[3] * sn
}

/// One mass-normalised mode: frequency and the gains the kernel needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Natural frequency, rad/s (0 for the rigid mode).
    pub omega: f64,
    /// Hub angle of the mode, rad per unit modal coordinate (`Theta_k`, 1/sqrt(kg m^2)).
    pub theta: f64,
    /// Absolute transverse displacement at the tip, `Z_k(l) = (l + r) Theta_k + W_k(l)`, m per unit coordinate.
    pub z_tip: f64,
    /// Tip deflection relative to the rigid line, `W_k(l)`, m per unit coordinate.
    pub w_tip: f64,
}

/// The rigid mode (`Theta = 1 / sqrt(J)`, `J = Ih + 2 rho_m ((l + r)^3 - r^3) / 3`) and the first
/// `count` elastic modes of `plant`, mass-normalised.
pub fn modes(plant: &Plant, count: usize) -> Vec<Mode> {
    assert!(count <= MAX_MODES);
    let (mu, rho_r) = dimensionless(plant);
    let sigmas = elastic_roots(count, mu, rho_r);
    let (l, r, rho_m) = (plant.l, plant.r, plant.rho_m);
    let j_total = plant.ih + 2.0 * rho_m * ((l + r).powi(3) - r.powi(3)) / 3.0;
    let th0 = 1.0 / j_total.sqrt();
    let mut out = Vec::with_capacity(count + 1);
    out.push(Mode {
        omega: 0.0,
        theta: th0,
        z_tip: (l + r) * th0,
        w_tip: 0.0,
    });
    let omega_scale = (plant.ei / (rho_m * l.powi(4))).sqrt();
    for &sigma in &sigmas {
        let co = shape_coefficients(sigma, mu, rho_r);
        let mass = plant.ih + 2.0 * rho_m * l.powi(3) * shape_square_integral(sigma, &co);
        let norm = 1.0 / mass.sqrt();
        let z_tip = l * shape_at_tip(sigma, &co) * norm;
        out.push(Mode {
            omega: sigma * sigma * omega_scale,
            theta: norm,
            z_tip,
            w_tip: z_tip - (l + r) * norm,
        });
    }
    out
}

/// The deflections `W_k(x_j)` (m per unit modal coordinate) of the first `count` elastic modes at
/// the positions `xs` (m from the hub surface), mass-normalised as in [`modes`]: `out[k][j]`.
pub fn deflection_shapes(plant: &Plant, count: usize, xs: &[f64]) -> Vec<Vec<f64>> {
    let (mu, rho_r) = dimensionless(plant);
    let (l, r, rho_m) = (plant.l, plant.r, plant.rho_m);
    elastic_roots(count, mu, rho_r)
        .into_iter()
        .map(|sigma| {
            let co = shape_coefficients(sigma, mu, rho_r);
            let norm = 1.0
                / (plant.ih + 2.0 * rho_m * l.powi(3) * shape_square_integral(sigma, &co)).sqrt();
            xs.iter()
                .map(|&x| {
                    let xi = x / l;
                    let (sn, cs) = (sigma * xi).sin_cos();
                    let y = co[0] * (-sigma * xi).exp()
                        + co[1] * (sigma * (xi - 1.0)).exp()
                        + co[2] * cs
                        + co[3] * sn;
                    norm * (l * y - (x + r))
                })
                .collect()
        })
        .collect()
}

/// Elastic frequencies only (rad/s), for checks and tables.
pub fn elastic_frequencies(plant: &Plant, count: usize) -> Vec<f64> {
    modes(plant, count)
        .iter()
        .skip(1)
        .map(|m| m.omega)
        .collect()
}

/// Fraction of the quasi-static elastic tip response to a tip force, `sum_k W_k(l) Z_k(l) / omega_k^2`
/// ... measured as `sum_k Z_k(l)^2 / omega_k^2` (the elastic tip compliance), that modes beyond the
/// first `m` carry, for m = 0..=MAX_MODES. The tail past MAX_MODES is extrapolated with the
/// modes' asymptotic `Z_k(l)^2 / omega_k^2 ~ sigma_k^-4` law.
pub fn truncation_tail(plant: &Plant) -> [f64; MAX_MODES + 1] {
    let all = modes(plant, MAX_MODES);
    let terms: Vec<f64> = all
        .iter()
        .skip(1)
        .map(|m| m.z_tip * m.z_tip / (m.omega * m.omega))
        .collect();
    // sigma_k ~ (k - 1/2) pi past the last computed mode: the sum of (sigma_last / sigma_j)^4 is
    // the same for every plant, so it is summed once (20 000 terms were most of the mode count's
    // cost per sampled plant).
    static BEYOND: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    let beyond = *BEYOND.get_or_init(|| {
        let last = clamped_free_roots()[MAX_MODES - 1];
        let mut beyond = 0.0;
        for j in MAX_MODES + 1..MAX_MODES + 20_000 {
            let s = (j as f64 - 0.5) * std::f64::consts::PI;
            beyond += (last / s).powi(4);
        }
        beyond
    });
    let beyond = terms[MAX_MODES - 1] * beyond;
    let total: f64 = terms.iter().sum::<f64>() + beyond;
    let mut out = [0.0; MAX_MODES + 1];
    let mut tail = total;
    for m in 0..=MAX_MODES {
        out[m] = tail / total;
        if m < MAX_MODES {
            tail -= terms[m];
        }
    }
    out
}

/// The smallest elastic mode count whose truncation tail is at most `target` (at least 1).
pub fn modes_for_target(plant: &Plant, target: f64) -> usize {
    let tail = truncation_tail(plant);
    (1..=MAX_MODES)
        .find(|&m| tail[m] <= target)
        .unwrap_or(MAX_MODES)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The k-th root by plain bisection of its interlacing bracket, to the last bit.
    fn bisected(k: usize, mu: f64, rho_r: f64) -> f64 {
        let roots = clamped_free_roots();
        let (mut a, mut b) = (roots[k], roots[k + 1]);
        let fa = frequency_function(a, mu, rho_r);
        loop {
            let c = 0.5 * (a + b);
            if c <= a || c >= b {
                return c;
            }
            if (frequency_function(c, mu, rho_r) > 0.0) == (fa > 0.0) {
                a = c;
            } else {
                b = c;
            }
        }
    }

    #[test]
    fn roots_match_bisection_from_heavy_to_light_hubs() {
        // Plants from a hub 1000x the beams' inertia to one 1/1000 of it, short stubby beams to
        // long thin ones: every root within 2e-14 relative of bisection's: the stop's 1e-14
        // (ROOT_REL_TOL) plus the determinant's round-off near the root, a few ulp (measured
        // 2.5e-16 on 2000 random plants). Written out, so that loosening the stop fails here.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let l = 0.5 + 20.0 * rnd();
            let rho_m = 1.0 + 50.0 * rnd();
            let beams = 2.0 * rho_m * l.powi(3) / 3.0;
            let plant = Plant {
                l,
                r: rnd(),
                ei: 10.0 + 1e4 * rnd(),
                rho_m,
                ih: beams * 10f64.powf(6.0 * rnd() - 3.0),
                zeta: 0.0,
            };
            let (mu, rho_r) = dimensionless(&plant);
            for (k, &sigma) in elastic_roots(MAX_MODES, mu, rho_r).iter().enumerate() {
                let want = bisected(k, mu, rho_r);
                assert!(
                    (sigma - want).abs() <= 2e-14 * want,
                    "{plant:?} mode {}: {sigma} vs {want}",
                    k + 1
                );
            }
        }
    }
}
