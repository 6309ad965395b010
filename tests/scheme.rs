//! The kernel scheme (FD + lumped mass + velocity Verlet) on its CPU mirror, validated against
//! theory: the discrete angular momentum balance to round-off, the energy balance at second order
//! in time, second-order convergence in space to the truth tier (the table of
//! `docs/convergence.md`), second order in time also with a torque delay, and the stability of the
//! automatic step over a batch of very different plants.
//!
//! Regenerate the convergence table: `cargo test --release --test scheme -- --nocapture`.

use flexsweep::cpu::run_mirror;
use flexsweep::engine::simulate_kernel;
use flexsweep::kernels::step::{
    advance, elastic_forces, energy_and_power, evaluate, momentum_and_moment, Evaluated,
    InstanceState, MAX_NODES,
};
use flexsweep::metrics::Metrics;
use flexsweep::params::{Instance, KernelScheme, Law, Numerics, PidGains, Plant, PpcGains};
use flexsweep::sampling::SplitMix64;
use flexsweep::scheme::batch::param_row;
use flexsweep::scheme::layout::{p, s, u};
use flexsweep::scheme::{omega_bound, prepare_batch, KernelBatch, SchemeError};
use flexsweep::truth::{simulate_truth, TruthOptions};
use nalgebra::DMatrix;

const EPS: f64 = f64::EPSILON;

fn paper(case: u32, law: &str, und: bool) -> Instance {
    Instance::paper(case, law, und).expect("paper preset")
}

/// Steps instance `k` of `batch` through the mirror's `evaluate`/`advance` exactly as `run_steps`
/// does (delay ring written between the two), calling `f` after each evaluation. `pr` may be
/// changed by `tweak` first (a negative control overrides the step).
fn drive(
    batch: &KernelBatch,
    k: usize,
    init: impl FnOnce(&mut InstanceState<f64>),
    tweak: impl FnOnce(&mut Vec<f64>),
    steps: u32,
    mut f: impl FnMut(u32, &InstanceState<f64>, &Evaluated<f64>, &[f64]) -> bool,
) {
    let setup = batch.setup;
    let mut pr = param_row::<f64>(batch, k);
    tweak(&mut pr);
    let ur = &batch.uparams[k * u::COUNT..(k + 1) * u::COUNT];
    let mut st = InstanceState::<f64>::initial(&setup, batch.theta_d[k]);
    init(&mut st);
    for n in 0..=steps {
        let ev = evaluate(&pr, ur, &mut st, &setup, n);
        if !f(n, &st, &ev, &pr) {
            return;
        }
        if !st.ring.is_empty() {
            let slots = st.ring.len() as u32;
            st.ring[(n % slots) as usize] = ev.tau_cmd;
        }
        advance(&pr, &mut st, &setup, &ev, n);
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Discrete angular momentum balance
// ---------------------------------------------------------------------------------------------

/// `L_{n+1} - L_n = dt/2 (Q_n + Q_{n+1})` at every step (at a delayed torque's switch-on with the
/// left limit of Q_{n+1}) (an exact identity of the scheme: the
/// hub is driven by the moment of the nodal forces, and the kicks are trapezoidal in Q), so the
/// residual is round-off: relative to |L| + dt |Q|, at most a small multiple of eps times the
/// number of nodes (the sums over nodes in L and in the hub moment). Returns the worst
/// residual in units of eps (|L| + dt |Q|).
fn momentum_residual(label: &str, inst: &Instance) -> f64 {
    let batch = prepare_batch(
        &[(0, *inst)],
        &Numerics {
            scheme: KernelScheme::Fd,
            ..Numerics::default()
        },
        &[],
    )
    .unwrap();
    let setup = batch.setup;
    let mut prev: Option<(f64, f64)> = None;
    let mut worst: f64 = 0.0;
    let mut worst_abs: f64 = 0.0;
    let mut max_l: f64 = 0.0;
    let mut fmax: f64 = 0.0;
    drive(
        &batch,
        0,
        |_| {},
        |_| {},
        setup.steps,
        |_, _, ev, pr| {
            let (l, q, q_left) = momentum_and_moment(pr, &setup, ev);
            if let Some((l0, q0)) = prev {
                let r = (l - l0 - 0.5 * setup.dt * (q0 + q_left)).abs();
                let scale = l.abs().max(l0.abs()) + setup.dt * q.abs().max(q0.abs());
                worst = worst.max(r / (scale * EPS));
                worst_abs = worst_abs.max(r);
            }
            max_l = max_l.max(l.abs());
            fmax = fmax.max(ev.f.abs());
            prev = Some((l, q));
            true
        },
    );
    eprintln!(
        "{label}: {} steps of dt = {:.4e} s, N = {}: max |L| {max_l:.3e}, max |f| {fmax:.3e}; worst residual {worst_abs:.2e} = {worst:.1} eps (|L| + dt|Q|)",
        setup.steps, setup.dt, setup.nodes
    );
    // Tolerance: 4 (N + 1) eps (|L| + dt |Q|): one rounding per term of the N + 1 term sums, a
    // factor 4 for the kicks and the implicit solves. Measured up to 12.8 eps at N = 16 (bound 68).
    let tol = 4.0 * (setup.nodes as f64 + 1.0);
    assert!(
        worst <= tol,
        "{label}: momentum residual {worst:.1} eps > {tol} eps"
    );
    worst
}

#[test]
fn discrete_momentum_balance_ppc_with_tip_force() {
    let inst = paper(1, "ppc", false);
    momentum_residual("ppc (tip force on)", &inst);
}

#[test]
fn discrete_momentum_balance_pid() {
    momentum_residual("pid", &paper(1, "pid", false));
}

#[test]
fn discrete_momentum_balance_und_delay_and_noise() {
    momentum_residual("ppc UND (delay 0.1 s, noise)", &paper(1, "ppc", true));
}

// ---------------------------------------------------------------------------------------------
// 2. Energy balance: second order in time
// ---------------------------------------------------------------------------------------------

/// max_n |H_n - H_0 - trapezoid_0^n P| over a 40 s run at step `dt` (None: automatic).
fn energy_mismatch(inst: &Instance, dt: Option<f64>) -> (f64, f64) {
    let num = Numerics {
        horizon_s: 40.0,
        dt,
        ..Numerics {
            scheme: KernelScheme::Fd,
            ..Numerics::default()
        }
    };
    let batch = prepare_batch(&[(0, *inst)], &num, &[]).unwrap();
    let setup = batch.setup;
    let (mut h0, mut int_p, mut p_prev, mut worst) = (0.0, 0.0, 0.0, 0.0f64);
    drive(
        &batch,
        0,
        |_| {},
        |_| {},
        setup.steps,
        |n, st, ev, pr| {
            let (h, pw) = energy_and_power(pr, st, &setup, ev);
            if n == 0 {
                h0 = h;
            } else {
                int_p += 0.5 * setup.dt * (p_prev + pw);
            }
            p_prev = pw;
            worst = worst.max((h - h0 - int_p).abs());
            true
        },
    );
    (worst, setup.dt)
}

/// Velocity Verlet does not keep H exactly; the mismatch against the trapezoid of the power is
/// O(dt^2). Halving the step must divide it by ~4: observed order log2(ratio) within 2 +- 0.3.
fn energy_order(label: &str, inst: &Instance) {
    let (m1, dt1) = energy_mismatch(inst, None);
    let (m2, dt2) = energy_mismatch(inst, Some(dt1 / 2.0));
    assert!(
        (dt2 - dt1 / 2.0).abs() < 1e-12 * dt1,
        "the halved run must halve the step"
    );
    let order = (m1 / m2).log2();
    eprintln!("{label}: energy mismatch {m1:.4e} at dt = {dt1:.4e} s, {m2:.4e} at dt/2: ratio {:.3}, order {order:.3}", m1 / m2);
    // Far above round-off (H ~ 1 J, 2500 steps: ~1e-12): the order is measurable.
    assert!(
        m2 > 1e-9,
        "{label}: mismatch {m2:e} too small to measure an order"
    );
    assert!(
        (order - 2.0).abs() <= 0.3,
        "{label}: energy balance order {order} (expected 2 +- 0.3)"
    );
}

#[test]
fn energy_balance_is_second_order_ppc() {
    energy_order("ppc", &paper(1, "ppc", false));
}

#[test]
fn energy_balance_is_second_order_pid() {
    energy_order("pid", &paper(1, "pid", false));
}

#[test]
fn energy_balance_is_second_order_und() {
    energy_order("ppc UND", &paper(1, "ppc", true));
}

// ---------------------------------------------------------------------------------------------
// 3. Convergence to the truth tier
// ---------------------------------------------------------------------------------------------

/// Convergence table of the kernel scheme (f64, automatic dt) against the truth tier (16
/// Hermite elements) for case 1 ppc over 40 s (the first tip swings, the peak of |e|/rho and the
/// bulk of the manoeuvre: theta peaks at 0.55 rad around 40 s).
///
/// Space error O(h^2) (FD, lumped mass); the automatic step scales like h^2, so the time error
/// O(dt^2) = O(h^4) is much smaller: measured at N = 8 (auto dt vs dt/4) 1e-6 relative on
/// max_e_over_rho, 7e-5 on tip_min_m and effort_tau, against spatial errors of 1e-3 to 2e-2.
///
/// Asserted (order log2(err_N / err_2N) in [1.6, 2.4]): the well-conditioned metrics tip_min_m
/// (the first big swing, -0.27 m), theta_max_rad, effort_tau, effort_f (integrals) on the pairs
/// 8->16 and 16->32; max_e_over_rho on 16->32 and 32->64, because N = 8 is pre-asymptotic for it
/// (order 2.85 at 8->16, then 2.12, 2.04: a sizeable h^4 term at N = 8, not time error, which is
/// 1e-6 there). Reported only: tip_max_m (the small 0.047 m rebound) and f_max_n (peak of the tip
/// velocity feedback, carried by high modes), whose kernel errors change sign with N (no
/// asymptotic order; f_max_n's truth itself moves 1e-4 between 8 and 16 elements), and
/// e_final_rad (e at 40 s, mid-manoeuvre).
#[test]
fn kernel_converges_to_truth_at_second_order_in_space() {
    let inst = paper(1, "ppc", false);
    let horizon = 40.0;
    let num = Numerics {
        horizon_s: horizon,
        ..Numerics {
            scheme: KernelScheme::Fd,
            ..Numerics::default()
        }
    };
    let truth16 = simulate_truth(
        &inst,
        &num,
        &TruthOptions {
            elements: 16,
            ..Default::default()
        },
        0,
    )
    .unwrap()
    .metrics;
    let truth8 = simulate_truth(
        &inst,
        &num,
        &TruthOptions {
            elements: 8,
            ..Default::default()
        },
        0,
    )
    .unwrap()
    .metrics;
    let ns = [8usize, 16, 32, 64];
    let runs: Vec<(Metrics, f64)> = ns
        .iter()
        .map(|&n| {
            let (m, _, ctx) =
                simulate_kernel(&inst, &Numerics { elements: n, ..num }, "cpu", "f64").unwrap();
            let dt: f64 = ctx
                .iter()
                .find(|(k, _)| *k == "dt_s")
                .unwrap()
                .1
                .parse()
                .unwrap();
            (m, dt)
        })
        .collect();
    type Get = fn(&Metrics) -> f64;
    let metrics: [(&str, Get); 8] = [
        ("tip_min_m", |m| m.tip_min_m),
        ("theta_max_rad", |m| m.theta_max_rad),
        ("effort_tau", |m| m.effort_tau),
        ("effort_f", |m| m.effort_f),
        ("max_e_over_rho", |m| m.max_e_over_rho),
        ("tip_max_m", |m| m.tip_max_m),
        ("f_max_n", |m| m.f_max_n),
        ("e_final_rad", |m| m.e_final_rad),
    ];
    // Pairs (index into ns) whose order is asserted, per metric.
    let asserted = |name: &str| -> &'static [usize] {
        match name {
            "tip_min_m" | "theta_max_rad" | "effort_tau" | "effort_f" => &[0, 1],
            "max_e_over_rho" => &[1, 2],
            _ => &[],
        }
    };
    eprintln!("Kernel scheme (CPU mirror, f64, automatic dt) vs truth (16 Hermite elements), case 1 ppc, {horizon} s");
    eprintln!(
        "dt per N: {}",
        runs.iter()
            .zip(ns)
            .map(|((_, dt), n)| format!("N={n}: {dt:.4e} s"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    eprintln!(
        "| metric | truth (16 el.) | truth 8 vs 16 | err N=8 | err N=16 | err N=32 | err N=64 | order 8->16 | order 16->32 | order 32->64 | asserted |"
    );
    eprintln!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for (name, get) in metrics {
        let t = get(&truth16);
        let truth_own = (get(&truth8) - t).abs() / t.abs();
        let errs: Vec<f64> = runs.iter().map(|(m, _)| (get(m) - t) / t.abs()).collect();
        let orders: Vec<f64> = errs
            .windows(2)
            .map(|w| (w[0] / w[1]).abs().log2())
            .collect();
        let pairs = asserted(name);
        eprintln!(
            "| {name} | {t:.6e} | {truth_own:.1e} | {} | {} | {} |",
            errs.iter()
                .map(|e| format!("{e:+.3e}"))
                .collect::<Vec<_>>()
                .join(" | "),
            orders
                .iter()
                .map(|o| format!("{o:.2}"))
                .collect::<Vec<_>>()
                .join(" | "),
            pairs
                .iter()
                .map(|&i| format!("{}->{}", ns[i], ns[i + 1]))
                .collect::<Vec<_>>()
                .join(", ")
        );
        for &i in pairs {
            // The kernel's error must be clearly above the truth's own: the truth moves by
            // truth_own between 8 and 16 elements and converges at O(h^4), so its 16-element
            // error is ~truth_own / 15; require 10x truth_own itself.
            for e in [errs[i], errs[i + 1]] {
                assert!(
                    e.abs() > 10.0 * truth_own,
                    "{name}: kernel error {e:e} not clearly above the truth's {truth_own:e}"
                );
            }
            if !(1.6..=2.4).contains(&orders[i]) {
                failures.push(format!(
                    "{name} {}->{}: order {:.3}",
                    ns[i],
                    ns[i + 1],
                    orders[i]
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "orders outside [1.6, 2.4]: {}",
        failures.join("; ")
    );
}

// ---------------------------------------------------------------------------------------------
// 3b. Second order in time, with and without a torque delay
// ---------------------------------------------------------------------------------------------

/// Observed time orders log2(d1 / d2) of metric differences between runs at dt, dt/2, dt/4
/// (N = 8, dt = auto/8 .. auto/32 so that even the top FD modes are resolved: at the automatic
/// step, omega_max dt ~ 1.3-1.6 and the top modes, excited by the tip force, are not in the
/// asymptotic range).
fn time_orders(inst: &Instance) -> Vec<(&'static str, f64)> {
    let base = Numerics {
        horizon_s: 40.0,
        elements: 8,
        ..Numerics {
            scheme: KernelScheme::Fd,
            ..Numerics::default()
        }
    };
    let auto = prepare_batch(&[(0, *inst)], &base, &[]).unwrap().setup.dt;
    let ms: Vec<Metrics> = [8.0, 16.0, 32.0]
        .iter()
        .map(|f| {
            simulate_kernel(
                inst,
                &Numerics {
                    dt: Some(auto / f),
                    ..base
                },
                "cpu",
                "f64",
            )
            .unwrap()
            .0
        })
        .collect();
    type Get = fn(&Metrics) -> f64;
    let list: [(&str, Get); 3] = [
        ("max_e_over_rho", |m| m.max_e_over_rho),
        ("effort_tau", |m| m.effort_tau),
        ("effort_f", |m| m.effort_f),
    ];
    list.iter()
        .map(|(name, g)| {
            let d1 = g(&ms[0]) - g(&ms[1]);
            let d2 = g(&ms[1]) - g(&ms[2]);
            (*name, (d1 / d2).abs().log2())
        })
        .collect()
}

fn assert_time_order_two(label: &str, inst: &Instance) {
    let orders = time_orders(inst);
    eprintln!("{label}: time orders {orders:?}");
    for (name, o) in orders {
        // Velocity Verlet is second order: 2 +- 0.4 (measured 1.96-2.10 without delay).
        assert!(
            (o - 2.0).abs() <= 0.4,
            "{label}: {name} converges in time at order {o:.3}, expected 2"
        );
    }
}

#[test]
fn second_order_in_time_without_delay() {
    assert_time_order_two("case 1 ppc", &paper(1, "ppc", false));
    let mut und_no_delay = paper(1, "ppc", true);
    und_no_delay.und.torque_delay_s = 0.0;
    assert_time_order_two("case 1 ppc UND plant + noise, no delay", &und_no_delay);
}

/// With the paper's 0.1 s torque delay on the grid. Regression: the scheme used to be first order
/// in time here (measured 1.00): `delayed_torque` applied the full cmd(0) at the switch-on sample
/// and velocity Verlet used it for both half-kicks around t = delay (a spurious dt/2 cmd(0)
/// impulse); `evaluate` now gives the arriving half-kick the left limit, and the effort integral
/// takes the half interval before a sample with the left limit.
#[test]
fn second_order_in_time_with_torque_delay() {
    let mut nominal_delay = paper(1, "ppc", false);
    nominal_delay.und.torque_delay_s = 0.1;
    assert_time_order_two("case 1 ppc, 0.1 s delay", &nominal_delay);
    assert_time_order_two("case 1 ppc UND", &paper(1, "ppc", true));
}

// ---------------------------------------------------------------------------------------------
// 4. Stability of the automatic step over a batch of different plants
// ---------------------------------------------------------------------------------------------

/// Plants spanning l in [2, 10] m, EI in [20, 500] N m^2, rho_m in [5, 50] kg/m, Ih in
/// [10, 1000] kg m^2, r in [0, 1] m: the corners that make the beam and the hub rows of the bound
/// largest, then 11 uniform draws from the crate's `SplitMix64` (the generator the sweeps use). Index
/// 0 is the stiffest (short, stiff, light beam on a light hub).
fn plants() -> Vec<Plant> {
    let mut v = vec![
        Plant {
            l: 2.0,
            ei: 500.0,
            rho_m: 5.0,
            ih: 10.0,
            r: 1.0,
            zeta: 0.0,
        },
        Plant {
            l: 10.0,
            ei: 20.0,
            rho_m: 50.0,
            ih: 1000.0,
            r: 0.0,
            zeta: 0.0,
        },
        Plant {
            l: 2.0,
            ei: 500.0,
            rho_m: 50.0,
            ih: 1000.0,
            r: 0.0,
            zeta: 0.0,
        },
        Plant {
            l: 10.0,
            ei: 500.0,
            rho_m: 5.0,
            ih: 10.0,
            r: 1.0,
            zeta: 0.0,
        },
        Plant {
            l: 2.0,
            ei: 20.0,
            rho_m: 50.0,
            ih: 10.0,
            r: 1.0,
            zeta: 0.0,
        },
    ];
    let mut g = SplitMix64::new(0x5eed_1234);
    for _ in 0..11 {
        v.push(Plant {
            l: g.uniform(2.0, 10.0),
            ei: g.uniform(20.0, 500.0),
            rho_m: g.uniform(5.0, 50.0),
            ih: g.uniform(10.0, 1000.0),
            r: g.uniform(0.0, 1.0),
            zeta: 0.0,
        });
    }
    v
}

/// Uncontrolled-ish law: the proposed law with small gains (k1 = 1e-3 N m/rad enters the bound).
/// No barrier (k2 = 0): with e stuck near -0.5 the run leaves the envelope at 3.8 s, and the
/// clamped barrier torque is then k2 eps / (rho 2 delta) ~ 3.6e6 k2 / rho N m, not small at all.
fn small_gains(plant: Plant) -> Instance {
    Instance {
        plant,
        law: Law::Ppc(PpcGains {
            k1: 1e-3,
            k2: 0.0,
            k3: 1e-3,
            k4: 1e-3,
        }),
        ..Instance::default()
    }
}

/// The discrete system in coordinates (theta, w_1..w_N), built in the test: the lumped masses
/// of the scheme's Lagrangian (src/scheme/mod.rs docs: M_j = 2 rho_m h interior, rho_m h at the
/// tip, J0 = Ih + rho_m h r^2 for the hub) give the mass matrix of
/// T = 1/2 J0 theta_t^2 + sum 1/2 M_j ((x_j + r) theta_t + w_j_t)^2; the stiffness columns are
/// -F(e_j) from `elastic_forces` with unit displacements, and the hub coordinate gets the
/// proportional control stiffness k_p (no elastic stiffness: a rigid rotation strains nothing).
fn discrete_system(
    plant: &Plant,
    pr: &[f64],
    nodes: usize,
    k_p: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let h = plant.l / nodes as f64;
    let dim = nodes + 1;
    let mut m = DMatrix::<f64>::zeros(dim, dim);
    let mut k = DMatrix::<f64>::zeros(dim, dim);
    m[(0, 0)] = plant.ih + plant.rho_m * h * plant.r * plant.r;
    for j in 1..=nodes {
        let mj = if j == nodes {
            plant.rho_m * h
        } else {
            2.0 * plant.rho_m * h
        };
        let arm = j as f64 * h + plant.r;
        m[(0, 0)] += mj * arm * arm;
        m[(0, j)] = mj * arm;
        m[(j, 0)] = mj * arm;
        m[(j, j)] = mj;
    }
    k[(0, 0)] = k_p;
    let mut force = [0.0f64; MAX_NODES];
    for c in 0..nodes {
        let mut w = vec![0.0; nodes];
        w[c] = 1.0;
        // The returned hub moment is not needed: in (theta, w) coordinates the hub row of K is
        // the control stiffness only (a rigid rotation strains nothing).
        let _ = elastic_forces(pr, &w, nodes, &mut force);
        for r in 0..nodes {
            k[(r + 1, c + 1)] = -force[r];
        }
    }
    (m, k)
}

/// Largest eigenvalue of M^-1 K (symmetric form C^-1 K C^-T with M = C C^T).
fn max_eigenvalue(m: &DMatrix<f64>, k: &DMatrix<f64>) -> f64 {
    let c = m.clone().cholesky().expect("lumped mass SPD").l();
    let ci = c.try_inverse().unwrap();
    let a = &ci * k * ci.transpose();
    let a = (&a + a.transpose()) * 0.5;
    a.symmetric_eigenvalues()
        .iter()
        .cloned()
        .fold(f64::MIN, f64::max)
}

#[test]
fn omega_bound_bounds_the_true_discrete_spectrum() {
    for nodes in [8usize, 16, 32] {
        let mut worst_ratio: f64 = f64::MAX;
        let mut loosest: f64 = 0.0;
        for plant in plants() {
            let inst = small_gains(plant);
            let batch = prepare_batch(
                &[(0, inst)],
                &Numerics {
                    elements: nodes,
                    ..Numerics {
                        scheme: KernelScheme::Fd,
                        ..Numerics::default()
                    }
                },
                &[],
            )
            .unwrap();
            let pr = param_row::<f64>(&batch, 0);
            let (m, k) = discrete_system(&plant, &pr, nodes, 1e-3);
            let omega_true = max_eigenvalue(&m, &k).sqrt();
            // Cross-check the hand-built system against the scheme itself: `evaluate` at n = 0
            // with zero velocities returns the accelerations -M^-1 K q. PID with kp only (no rate,
            // no barrier, no tip force), unit displacement per coordinate.
            let pid = Instance {
                plant,
                law: Law::Pid(PidGains {
                    kp: 1e-3,
                    kd: 0.0,
                    ki: 0.0,
                }),
                ..Instance::default()
            };
            let bp = prepare_batch(
                &[(0, pid)],
                &Numerics {
                    elements: nodes,
                    ..Numerics {
                        scheme: KernelScheme::Fd,
                        ..Numerics::default()
                    }
                },
                &[],
            )
            .unwrap();
            let ppr = param_row::<f64>(&bp, 0);
            let ur = &bp.uparams[..u::COUNT];
            let minv_k = m.clone().cholesky().unwrap().solve(&k);
            for c in 0..=nodes {
                let mut st = InstanceState::<f64>::initial(&bp.setup, 0.0);
                st.state[s::E] = 0.0;
                if c == 0 {
                    st.state[s::E] = 1.0;
                } else {
                    st.state[s::W0 + c - 1] = 1.0;
                }
                let ev = evaluate(&ppr, ur, &mut st, &bp.setup, 0);
                let col_scale = minv_k.column(c).amax();
                let got = std::iter::once(ev.theta_dd).chain(ev.w_dd[..nodes].iter().copied());
                for (r, a) in got.enumerate() {
                    // Round-off of an N-term sum and a solve: 1e-10 of the column's largest entry.
                    assert!(
                        (a + minv_k[(r, c)]).abs() <= 1e-10 * col_scale,
                        "N {nodes} {plant:?}: A[{r},{c}] {a} vs {}",
                        -minv_k[(r, c)]
                    );
                }
            }
            let bound = omega_bound(&plant, nodes, 1e-3);
            assert!(
                bound >= omega_true * (1.0 - 1e-12),
                "N {nodes} {plant:?}: omega_bound {bound} < true {omega_true}"
            );
            // The automatic step is inside the true stability limit 2 / omega_true.
            assert!(
                batch.setup.dt * omega_true < 2.0,
                "N {nodes} {plant:?}: dt omega = {}",
                batch.setup.dt * omega_true
            );
            worst_ratio = worst_ratio.min(bound / omega_true);
            loosest = loosest.max(bound / omega_true);
        }
        eprintln!("N = {nodes}: omega_bound / omega_true in [{worst_ratio:.4}, {loosest:.4}] over {} plants", plants().len());
    }
}

/// The discrete energy of the uncontrolled scheme (zero gains) from a random deflected, moving
/// state, over `steps` steps at the step of `pr`; returns (H_0, min H, max H, y = omega_true dt).
fn free_run(
    inst: &Instance,
    nodes: usize,
    dt_override: Option<f64>,
    steps: u32,
    seed: u64,
) -> (f64, f64, f64, f64) {
    let batch = prepare_batch(
        &[(0, *inst)],
        &Numerics {
            elements: nodes,
            ..Numerics {
                scheme: KernelScheme::Fd,
                ..Numerics::default()
            }
        },
        &[],
    )
    .unwrap();
    let pr0 = param_row::<f64>(&batch, 0);
    let (m, k) = discrete_system(&inst.plant, &pr0, nodes, 0.0);
    let omega_true = max_eigenvalue(&m, &k).sqrt();
    let dt = dt_override.unwrap_or(batch.setup.dt);
    let mut g = SplitMix64::new(seed);
    let setup = batch.setup;
    let (mut h0, mut hmin, mut hmax) = (0.0, f64::MAX, 0.0f64);
    drive(
        &batch,
        0,
        |st| {
            st.state[s::E] = 0.0;
            st.state[s::EDOT] = g.uniform(-0.01, 0.01);
            for j in 0..nodes {
                st.state[s::W0 + j] = g.uniform(-0.01, 0.01) * inst.plant.l;
                st.state[s::W0 + nodes + j] = g.uniform(-0.01, 0.01);
            }
        },
        |pr| {
            pr[p::DT] = dt;
            pr[p::HALF_DT] = 0.5 * dt;
        },
        steps,
        |n, st, ev, pr| {
            let (h, _) = energy_and_power(pr, st, &setup, ev);
            if n == 0 {
                h0 = h;
            }
            hmin = hmin.min(h);
            hmax = hmax.max(h);
            h.is_finite() && h < 1e6 * h0
        },
    );
    (h0, hmin, hmax, omega_true * dt)
}

#[test]
fn automatic_step_is_stable_for_a_batch_of_different_plants() {
    let nodes = 16;
    let steps = 20_000;
    let zero = |plant| Instance {
        plant,
        law: Law::Ppc(PpcGains {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
        }),
        ..Instance::default()
    };
    for (i, plant) in plants().into_iter().enumerate() {
        // Each plant at its own automatic step (0.8 of the bound's limit: the closest to the
        // true limit any instance of a batch gets).
        let (h0, hmin, hmax, y) = free_run(&zero(plant), nodes, None, steps, 7 + i as u64);
        // Theory: velocity Verlet conserves E* = 1/2 v^2 + 1/2 omega^2 (1 - (omega dt)^2/4) q^2 per
        // mode, so H stays in [H0 (1 - y^2/4), H0 / (1 - y^2/4)] with y = omega_max dt < 2
        // (the rigid rotation is integrated exactly). Round-off margin 1e-9 relative.
        let lo = h0 * (1.0 - y * y / 4.0) * (1.0 - 1e-9);
        let hi = h0 / (1.0 - y * y / 4.0) * (1.0 + 1e-9);
        assert!(
            y < 2.0 && hmin >= lo && hmax <= hi,
            "{plant:?}: y = {y}, H in [{hmin}, {hmax}], allowed [{lo}, {hi}]"
        );
        if i < 5 {
            eprintln!(
                "{plant:?}: omega_true dt = {y:.3}, H/H0 in [{:.4}, {:.4}] over {steps} steps",
                hmin / h0,
                hmax / h0
            );
        }
    }
    // Negative control: the same check fails just above the true limit (the check can fail, and
    // 2 / omega_true is the limit that matters).
    let plant = plants()[0];
    let batch = prepare_batch(
        &[(0, zero(plant))],
        &Numerics {
            elements: nodes,
            ..Numerics {
                scheme: KernelScheme::Fd,
                ..Numerics::default()
            }
        },
        &[],
    )
    .unwrap();
    let (m, k) = discrete_system(&plant, &param_row::<f64>(&batch, 0), nodes, 0.0);
    let omega_true = max_eigenvalue(&m, &k).sqrt();
    let (h0, _, hmax, y) = free_run(&zero(plant), nodes, Some(2.02 / omega_true), 2_000, 3);
    assert!(
        y > 2.0 && hmax > 1e3 * h0,
        "above the limit the energy must blow up: H max / H0 = {}",
        hmax / h0
    );

    // The whole batch in one lockstep run on the mirror (the sweep path), small gains, from
    // rest, 50 s (8e4 steps of the stiffest instance's step): one common step, safe for the
    // stiffest; nothing diverges, everything finite.
    let insts: Vec<(u32, Instance)> = plants()
        .into_iter()
        .enumerate()
        .map(|(i, p)| (i as u32, small_gains(p)))
        .collect();
    let batch = prepare_batch(
        &insts,
        &Numerics {
            elements: nodes,
            horizon_s: 50.0,
            ..Numerics {
                scheme: KernelScheme::Fd,
                ..Numerics::default()
            }
        },
        &[],
    )
    .unwrap();
    let worst = insts
        .iter()
        .map(|(_, i)| omega_bound(&i.plant, nodes, 1e-3))
        .fold(0.0, f64::max);
    assert_eq!(
        batch.setup.omega_max, worst,
        "the batch step is set by its stiffest instance"
    );
    assert!(batch.setup.dt <= 0.8 * 2.0 / worst * (1.0 + 1e-12));
    let res = run_mirror::<f64>(&batch, &|_| {});
    eprintln!(
        "batch of {}: dt = {:.4e} s, {} steps",
        insts.len(),
        batch.setup.dt,
        batch.setup.steps
    );
    for (i, m) in res.metrics.iter().enumerate() {
        assert!(!m.diverged, "instance {i} diverged");
        assert!(
            res.raw_metrics[i].iter().all(|x| x.is_finite()),
            "instance {i}: non-finite metric"
        );
        // Small gains from rest: the tip barely moves (tau <= k1 |e| ~ 5e-4 N m); 1 m is generous
        // and far below the divergence bound 100 l.
        assert!(
            m.tip_min_m.abs() < 1.0 && m.tip_max_m.abs() < 1.0,
            "instance {i}: tip {} .. {}",
            m.tip_min_m,
            m.tip_max_m
        );
    }
}

#[test]
fn a_user_step_above_the_stable_step_is_refused_naming_the_instance() {
    // The stiffest plant placed at index 3 of the batch.
    let mut ps = plants();
    ps.swap(0, 3);
    let insts: Vec<(u32, Instance)> = ps
        .iter()
        .enumerate()
        .map(|(i, p)| (i as u32, small_gains(*p)))
        .collect();
    let auto = prepare_batch(
        &insts,
        &Numerics {
            scheme: KernelScheme::Fd,
            ..Numerics::default()
        },
        &[],
    )
    .unwrap()
    .setup;
    let err = prepare_batch(
        &insts,
        &Numerics {
            dt: Some(auto.dt_stable * 1.01),
            ..Numerics {
                scheme: KernelScheme::Fd,
                ..Numerics::default()
            }
        },
        &[],
    )
    .unwrap_err();
    match &err {
        SchemeError::UnstableStep {
            instance,
            dt,
            stable,
            l,
            ei,
            rho_m,
            ..
        } => {
            assert_eq!(*instance, 3, "names the stiffest instance");
            assert_eq!((*l, *ei, *rho_m), (2.0, 500.0, 5.0));
            assert_eq!(*dt, auto.dt_stable * 1.01);
            assert_eq!(*stable, auto.dt_stable);
        }
        other => panic!("expected UnstableStep, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("numerics.dt") && msg.contains("instance 3"),
        "{msg}"
    );
    // Just below the limit is accepted and used (up to landing on the horizon).
    let ok = prepare_batch(
        &insts,
        &Numerics {
            dt: Some(auto.dt_stable * 0.99),
            ..Numerics {
                scheme: KernelScheme::Fd,
                ..Numerics::default()
            }
        },
        &[],
    )
    .unwrap();
    assert!(ok.setup.dt <= auto.dt_stable * 0.99 * (1.0 + 1e-12));
}

// ---------------------------------------------------------------------------------------------
// 5. The f32 precision trap (DESIGN.md §4)
// ---------------------------------------------------------------------------------------------

/// In f32 a scheme that integrates theta stalls near theta_d = 0.5 rad (its increments fall below
/// theta's resolution, 3e-8 rad) and reports e(200 s) = 0 exactly. The kernel integrates e instead:
/// the f32 e(200 s) must be nonzero and close to the f64 one. Tolerance 1e-2 relative: measured
/// 4e-4 (8.5587e-6 vs 8.5552e-6 rad) for Case 1; a stalled scheme is off by 100 %.
#[test]
fn f32_kernel_does_not_stall_near_the_set_point() {
    let inst = paper(1, "ppc", false);
    let num = Numerics {
        scheme: KernelScheme::Fd,
        ..Numerics::default()
    };
    let (m64, _, _) = simulate_kernel(&inst, &num, "cpu", "f64").unwrap();
    let (m32, _, _) = simulate_kernel(&inst, &num, "cpu", "f32").unwrap();
    eprintln!(
        "e(200 s): f64 {:.6e} rad, f32 {:.6e} rad",
        m64.e_final_rad, m32.e_final_rad
    );
    assert!(
        m64.e_final_rad.abs() > 1e-6,
        "the reference itself must be measurably nonzero"
    );
    assert!(m32.e_final_rad != 0.0);
    assert!((m32.e_final_rad - m64.e_final_rad).abs() <= 1e-2 * m64.e_final_rad.abs());
    // And the set point itself cannot resolve that error in f32: theta = 0.5 + e rounds to 0.5
    // plus a multiple of 2^-25 ~ 3e-8, i.e. a relative error of e of ~0.4 %, ten times the kernel's.
    let theta32 = 0.5f32 + m64.e_final_rad as f32;
    let e_from_theta = (theta32 - 0.5f32) as f64;
    assert!((e_from_theta - m64.e_final_rad).abs() > (m32.e_final_rad - m64.e_final_rad).abs());
}

/// The plan a sweep makes from facts gathered over consecutive id ranges (in parallel, joined in
/// order) is the plan from all instances at once, for both schemes, with delays that agree, that
/// differ, or are absent, and with the worst (first) instance of an FD stability refusal kept.
#[test]
fn plans_from_facts_joined_over_ranges_equal_the_whole_plan() {
    use flexsweep::scheme::{plan_from_facts, plan_setup, PlanFacts};
    let mut rng = SplitMix64::new(31);
    for trial in 0..24 {
        let n = 1 + (rng.next_u64() % 200) as usize;
        let common = [0.0, 0.1, 0.05][trial % 3];
        let instances: Vec<Instance> = (0..n)
            .map(|_| {
                let mut inst = paper(
                    1 + (rng.next_u64() % 2) as u32,
                    if rng.chance(0.5) { "ppc" } else { "pid" },
                    false,
                );
                inst.plant.l *= rng.uniform(0.8, 1.2);
                inst.plant.ei *= rng.uniform(0.8, 1.2);
                inst.und.torque_delay_s = match trial % 4 {
                    0 => 0.0,
                    1 => {
                        if rng.chance(0.5) {
                            common
                        } else {
                            0.0
                        }
                    }
                    _ => {
                        if rng.chance(0.3) {
                            rng.uniform(0.03, 0.12)
                        } else {
                            common
                        }
                    }
                };
                inst.und.noise.random_std = if rng.chance(0.3) { 1e-4 } else { 0.0 };
                inst
            })
            .collect();
        for scheme in [KernelScheme::Modal, KernelScheme::Fd] {
            for dt in [None, Some(1e-3), Some(0.5)] {
                let numerics = Numerics {
                    scheme,
                    dt,
                    horizon_s: 10.0,
                    ..Numerics::default()
                };
                let whole = plan_setup(&instances, &numerics);
                // Random cut points; each range gathered on its own, then joined in order.
                let mut cuts: Vec<usize> = (0..3)
                    .map(|_| (rng.next_u64() % (n as u64 + 1)) as usize)
                    .collect();
                cuts.extend([0, n]);
                cuts.sort_unstable();
                let facts = cuts.windows(2).fold(PlanFacts::new(&numerics), |acc, w| {
                    let mut part = PlanFacts::new(&numerics);
                    for id in w[0]..w[1] {
                        part.add(id, &instances[id]);
                    }
                    acc.then(part)
                });
                let mut all = PlanFacts::new(&numerics);
                for (id, inst) in instances.iter().enumerate() {
                    all.add(id, inst);
                }
                assert_eq!(
                    facts, all,
                    "trial {trial} {scheme:?}: facts joined over {cuts:?}"
                );
                assert_eq!(
                    plan_from_facts(&facts, &numerics, &|id| instances[id].plant),
                    whole,
                    "trial {trial} {scheme:?} dt {dt:?}"
                );
            }
        }
    }
}
