//! Natural frequencies: the Hermite FEM of the truth tier against the analytic frequency equation
//! of `shared/DESIGN.md` §1 and its two limits (clamped-free, pinned-free), plus the FEM's
//! convergence order. Every tolerance says where it comes from.

use flexsweep::params::Plant;
use flexsweep::truth::{
    analytic_betas, analytic_frequencies, clamped_free_betas, clamped_free_frequencies,
    frequency_determinant, modes_table, FemModel,
};

/// `Ih = 0, r = 0`: the spacecraft degenerates to a pinned-free beam (plus its rigid rotation).
fn pinned_free() -> Plant {
    Plant {
        ih: 0.0,
        r: 0.0,
        ..Plant::table1()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Hermite-cubic FEM frequency errors behave like `C_k (beta_k / N)^4`. Measured (this file's
/// `convergence_order_is_four` prints the table): mode 5 of Table 1 / UND has error 1.65e-6 at
/// N = 64, so N >= 64 (1.65)^(1/4) = 72.5 is needed for 1e-6; the pinned-free beam has
/// 3.05e-6 at N = 64, so N >= 85. These are the element counts used below.
const N_HUB: usize = 73;
const N_PINNED: usize = 85;

#[test]
fn fem_matches_the_frequency_equation_table1_and_und() {
    for (name, p) in [("table1", Plant::table1()), ("und", Plant::und())] {
        let ana = analytic_frequencies(&p, 5);
        let fem = FemModel::assemble(&p, N_HUB).natural_frequencies();
        let fem_coarser = FemModel::assemble(&p, N_HUB - 1).natural_frequencies();
        eprintln!("{name}: analytic omega_1..5 = {ana:?} rad/s");
        for k in 0..5 {
            let e = rel(fem[k], ana[k]);
            eprintln!(
                "  mode {}: analytic {:.12} fem(N={N_HUB}) {:.12} rel {:.2e}",
                k + 1,
                ana[k],
                fem[k],
                e
            );
            // Brief: 1e-6 relative with enough elements (N_HUB, see its comment).
            assert!(e < 1e-6, "{name} mode {}: rel error {e:e}", k + 1);
            // Rayleigh-Ritz: the FEM frequency is an upper bound (up to round-off, ~1e-13).
            assert!(
                fem[k] > ana[k] * (1.0 - 1e-13),
                "{name} mode {}: FEM below analytic",
                k + 1
            );
        }
        // N_HUB is the smallest count that does it: one element fewer misses 1e-6 on mode 5.
        assert!(
            rel(fem_coarser[4], ana[4]) > 1e-6,
            "{name}: N_HUB is not minimal"
        );
    }
}

#[test]
fn no_root_missed_or_repeated() {
    // A skipped or doubled root would pair mode k with mode k +- 1 (frequencies apart by far
    // more than 10%); with N = 80 the FEM error of mode 12 (beta ~ 36) is ~2e-4.
    for p in [
        Plant::table1(),
        Plant::und(),
        pinned_free(),
        Plant {
            ih: 1e12,
            ..Plant::table1()
        },
    ] {
        let ana = analytic_frequencies(&p, 12);
        let fem = FemModel::assemble(&p, 80).natural_frequencies();
        for k in 0..12 {
            assert!(
                rel(fem[k], ana[k]) < 1e-3,
                "{p:?} mode {}: {} vs {}",
                k + 1,
                fem[k],
                ana[k]
            );
        }
        assert!(
            ana[0] > 0.0,
            "the rigid mode omega = 0 must not be reported"
        );
        assert!(ana.windows(2).all(|w| w[1] > w[0]), "ascending, distinct");
    }
}

#[test]
fn frequencies_interlace_with_the_clamped_free_beam() {
    // Clamping theta is one constraint: the k-th flexible frequency lies between the k-th and
    // (k+1)-th clamped-free ones. 30 modes reach beta ~ 95 (cosh ~ 1e41), which exercises the
    // scaling of the determinant.
    for p in [Plant::table1(), Plant::und(), pinned_free()] {
        let ana = analytic_frequencies(&p, 30);
        let cf = clamped_free_frequencies(&p, 31);
        for k in 0..30 {
            assert!(
                cf[k] < ana[k] && ana[k] < cf[k + 1],
                "{p:?} mode {}: {} not in ({}, {})",
                k + 1,
                ana[k],
                cf[k],
                cf[k + 1]
            );
        }
    }
}

#[test]
fn determinant_changes_sign_at_each_root() {
    for p in [
        Plant::table1(),
        Plant::und(),
        pinned_free(),
        Plant {
            ih: 1e12,
            ..Plant::table1()
        },
    ] {
        let ana = analytic_frequencies(&p, 30);
        for (k, &w) in ana.iter().enumerate() {
            // Roots are refined to ~1e-16 relative in beta; +-1e-9 relative in omega is far
            // outside that and far inside the ~pi spacing of roots in beta.
            let (lo, hi) = (
                frequency_determinant(&p, w * (1.0 - 1e-9)),
                frequency_determinant(&p, w * (1.0 + 1e-9)),
            );
            assert!(lo.is_finite() && hi.is_finite());
            assert!(
                lo * hi < 0.0,
                "{p:?} mode {}: det {lo:e}, {hi:e} around {w}",
                k + 1
            );
            // And |det| at the root is tiny against the neighbourhood (a real zero, not a pole).
            let at = frequency_determinant(&p, w).abs();
            assert!(
                at < 1e-3 * lo.abs().max(hi.abs()),
                "{p:?} mode {}: |det(root)| = {at:e}",
                k + 1
            );
        }
        // The rigid mode: the determinant vanishes at omega = 0 (and is not reported).
        assert_eq!(frequency_determinant(&p, 0.0), 0.0);
    }
}

#[test]
fn hub_clamped_limit() {
    let p = Plant::table1();
    let cf = clamped_free_frequencies(&p, 5);
    // FEM with theta removed is two clamped-free beams: same O(N^-4) error as the free hub
    // (mode 5: 2.6e-5 at N = 32, 1.65e-6 at 64), so 1e-6 at N_HUB as above.
    let fem = FemModel::assemble_hub_clamped(&p, N_HUB).natural_frequencies();
    for k in 0..5 {
        assert!(
            rel(fem[k], cf[k]) < 1e-6,
            "clamped FEM mode {}: {} vs {}",
            k + 1,
            fem[k],
            cf[k]
        );
    }
    // Analytic with a huge hub: the hub's motion perturbs the clamped-free frequencies by
    // O(I_beams / Ih), I_beams = 2 rho_m ((l + r)^3 - r^3) / 3 = 2216.7 kg m^2 the beams' inertia
    // about the axis (measured shift of mode 1: 0.47 I_beams / Ih, higher modes less). The
    // perturbation must also shrink like 1/Ih.
    let i_beams = 2.0 * p.rho_m * ((p.l + p.r).powi(3) - p.r.powi(3)) / 3.0;
    let shifts: Vec<Vec<f64>> = [1e10, 1e12]
        .iter()
        .map(|&ih| {
            let a = analytic_frequencies(&Plant { ih, ..p }, 5);
            let s: Vec<f64> = (0..5).map(|k| (a[k] - cf[k]) / cf[k]).collect();
            for (k, &sk) in s.iter().enumerate() {
                assert!(
                    sk > 0.0 && sk < i_beams / ih,
                    "Ih = {ih:e} mode {}: shift {sk:e}",
                    k + 1
                );
            }
            s
        })
        .collect();
    // 1/Ih scaling (first order): ratio 100 between Ih = 1e10 and 1e12; 1% slack covers the
    // second-order term (~I_beams/Ih = 2e-7) and the round-off of the smallest shift (~1e-12
    // against a 1.5e-12 shift of mode 5: only modes 1-3 are checked).
    for k in 0..3 {
        let ratio = shifts[0][k] / shifts[1][k];
        assert!(
            (ratio - 100.0).abs() < 1.0,
            "mode {}: shift ratio {ratio}",
            k + 1
        );
    }
}

#[test]
fn pinned_free_limit() {
    let p = pinned_free();
    let b = analytic_betas(&p, 3);
    // Literature values to 6 decimals: half a unit in the last place.
    for (got, want) in b.iter().zip([3.926602, 7.068583, 10.210176]) {
        assert!((got - want).abs() < 5e-7, "beta {got} vs {want}");
    }
    // Sharper: the pinned-free equation is tan(bl) = tanh(bl); its roots, by bisection on the
    // bounded form sin(b) - cos(b) tanh(b) near (k + 1/4) pi, agree to round-off (~1e-14 abs).
    for (k, got) in b.iter().enumerate() {
        let f = |x: f64| x.sin() - x.cos() * x.tanh();
        let (mut lo, mut hi) = (
            (k as f64 + 1.0) * std::f64::consts::PI,
            (k as f64 + 1.5) * std::f64::consts::PI,
        );
        assert!(f(lo) * f(hi) < 0.0);
        for _ in 0..100 {
            let m = 0.5 * (lo + hi);
            if f(m) * f(lo) > 0.0 {
                lo = m
            } else {
                hi = m
            }
        }
        assert!(
            (got - lo).abs() < 1e-12,
            "beta {got} vs tan = tanh root {lo}"
        );
    }
    // FEM of the full model with Ih = 0, r = 0 (free hub) agrees, 1e-6 at N_PINNED.
    let ana = analytic_frequencies(&p, 5);
    let fem = FemModel::assemble(&p, N_PINNED).natural_frequencies();
    for k in 0..5 {
        assert!(
            rel(fem[k], ana[k]) < 1e-6,
            "pinned-free FEM mode {}: {} vs {}",
            k + 1,
            fem[k],
            ana[k]
        );
    }
}

#[test]
fn clamped_free_betas_are_literature_values() {
    // cosh(bl) cos(bl) = -1: 1.87510, 4.69409, 7.85476 (DESIGN.md §1, 5 decimals: half unit).
    let b = clamped_free_betas(3);
    for (got, want) in b.iter().zip([1.87510, 4.69409, 7.85476]) {
        assert!((got - want).abs() < 5e-6, "{got} vs {want}");
    }
}

#[test]
fn convergence_order_is_four() {
    // Hermite cubics: frequency error O(h^4). Measured orders log2(e_N / e_2N) must lie in
    // [3.5, 4.5]. N starts at 4: at N = 2 modes 2-3 are pre-asymptotic (order ~2.4 for mode 2).
    // Errors at N = 32 are >= 1.7e-8, far above the ~1e-15 round-off of both sides.
    let ns = [4usize, 8, 16, 32];
    for (name, p) in [("table1", Plant::table1()), ("und", Plant::und())] {
        let ana = analytic_frequencies(&p, 3);
        let errs: Vec<Vec<f64>> = ns
            .iter()
            .map(|&n| {
                let f = FemModel::assemble(&p, n).natural_frequencies();
                (0..3).map(|k| rel(f[k], ana[k])).collect()
            })
            .collect();
        eprintln!(
            "{name}: relative frequency error of the free-hub FEM (order = log2(e_N / e_2N))"
        );
        eprintln!(
            "  {:>4} {:>22} {:>22} {:>22}",
            "N", "mode 1", "mode 2", "mode 3"
        );
        for (i, &n) in ns.iter().enumerate() {
            let cells: Vec<String> = (0..3)
                .map(|k| {
                    if i == 0 {
                        format!("{:>10.3e}            ", errs[i][k])
                    } else {
                        format!(
                            "{:>10.3e} (order {:.2})",
                            errs[i][k],
                            (errs[i - 1][k] / errs[i][k]).log2()
                        )
                    }
                })
                .collect();
            eprintln!("  {n:>4} {}", cells.join(" "));
        }
        for i in 1..ns.len() {
            for k in 0..3 {
                let order = (errs[i - 1][k] / errs[i][k]).log2();
                assert!(
                    (3.5..=4.5).contains(&order),
                    "{name} mode {} N {}->{}: order {order}",
                    k + 1,
                    ns[i - 1],
                    ns[i]
                );
            }
        }
    }
}

#[test]
fn modes_table_for_the_cli() {
    let t = modes_table(&Plant::table1(), 5, N_HUB);
    assert_eq!(t.len(), 5);
    for (k, row) in t.iter().enumerate() {
        assert_eq!(row.mode, k + 1);
        assert!(row.rel_error >= -1e-13 && row.rel_error < 1e-6, "{row:?}");
        assert!((row.fem_rad_s - row.analytic_rad_s) / row.analytic_rad_s == row.rel_error);
    }
}

#[test]
fn max_frequency_bounds_the_spectrum() {
    // Highest discrete frequency grows like N^2 (h^-2): doubling N multiplies it by ~4
    // (measured 4.0000 for N = 16 -> 32 -> 64), and it is the top of natural_frequencies.
    let p = Plant::table1();
    let w: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| FemModel::assemble(&p, n).max_frequency())
        .collect();
    for i in 1..3 {
        let ratio = w[i] / w[i - 1];
        assert!((3.9..4.1).contains(&ratio), "ratio {ratio}");
    }
    let f = FemModel::assemble(&p, 32);
    assert_eq!(*f.natural_frequencies().last().unwrap(), f.max_frequency());
}

#[test]
fn fem_round_off_is_negligible() {
    // The truncation error is C h^4 (1 + O(h^2)), so e_N N^4 must settle smoothly; measured
    // C_1 = 1.7634e-2 (N = 64) -> 1.7642e-2 (N = 128) for Table 1, a 0.05% drift. At N = 128 the
    // mode-1 error is only 6.6e-11, so agreement of C_N within 0.5% bounds the round-off of
    // FEM + analytic roots together below ~3e-13 relative. (Factoring the assembled K instead
    // of its exact strain factor fails this: its round-off is ~eps N^4, ~4e-9 at N = 128.)
    for p in [Plant::table1(), Plant::und()] {
        let ana = analytic_frequencies(&p, 2);
        let c: Vec<[f64; 2]> = [64usize, 96, 128]
            .iter()
            .map(|&n| {
                let f = FemModel::assemble(&p, n).natural_frequencies();
                let n4 = (n as f64).powi(4);
                [(f[0] - ana[0]) / ana[0] * n4, (f[1] - ana[1]) / ana[1] * n4]
            })
            .collect();
        for k in 0..2 {
            for w in c.windows(2) {
                assert!(
                    rel(w[1][k], w[0][k]) < 5e-3,
                    "{p:?} mode {}: C_N {:e} -> {:e}",
                    k + 1,
                    w[0][k],
                    w[1][k]
                );
            }
        }
    }
}
