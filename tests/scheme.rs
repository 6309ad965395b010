use flexsweep::params::{Instance, Numerics};
use flexsweep::scheme::{prepare_batch, KernelBatch};
use flexsweep::scheme::layout::u;
use flexsweep::scheme::mirror::param_row;
use flexsweep::scheme::step::{evaluate, advance, InstanceState, Evaluated, momentum_and_moment, energy_and_power};
use flexsweep::truth::{simulate_truth, TruthOptions};
use flexsweep::engine::simulate_kernel;

fn drive(batch: &KernelBatch, k: usize, mut f: impl FnMut(u32, &InstanceState<f64>, &Evaluated<f64>, &[f64])) {
    let setup = batch.setup;
    let pr = param_row::<f64>(batch, k);
    let ur = &batch.uparams[k * u::COUNT..(k + 1) * u::COUNT];
    let mut st = InstanceState::<f64>::initial(&setup, batch.theta_d[k]);
    for n in 0..=setup.steps {
        let ev = evaluate(&pr, ur, &mut st, &setup, n);
        f(n, &st, &ev, &pr);
        if !st.ring.is_empty() { let s = st.ring.len() as u32; st.ring[(n % s) as usize] = ev.tau_cmd; }
        advance(&pr, &mut st, &setup, &ev, n);
    }
}

#[test]
fn explore_momentum() {
    for (label, inst) in [("ppc", Instance::paper(1,"ppc",false).unwrap()), ("pid", Instance::paper(1,"pid",false).unwrap()), ("und", Instance::paper(1,"ppc",true).unwrap())] {
        let num = Numerics::default();
        let batch = prepare_batch(&[(0, inst)], &num, &[]).unwrap();
        let setup = batch.setup;
        let mut prev: Option<(f64, f64)> = None;
        let mut worst: f64 = 0.0; let mut worst_abs: f64 = 0.0;
        drive(&batch, 0, |_n, _st, ev, pr| {
            let (l, q) = momentum_and_moment(pr, &setup, ev);
            if let Some((l0, q0)) = prev {
                let r = (l - l0 - 0.5 * setup.dt * (q0 + q)).abs();
                let sc = l.abs() + setup.dt * q.abs();
                worst = worst.max(r / sc / f64::EPSILON); worst_abs = worst_abs.max(r);
            }
            prev = Some((l, q));
        });
        eprintln!("{label}: steps {} dt {} worst resid/(|L|+dt|Q|)/eps {worst:.2} abs {worst_abs:.2e}", setup.steps, setup.dt);
    }
}

#[test]
fn explore_energy() {
    for (label, inst) in [("ppc", Instance::paper(1,"ppc",false).unwrap()), ("pid", Instance::paper(1,"pid",false).unwrap()), ("und", Instance::paper(1,"ppc",true).unwrap())] {
        let auto = prepare_batch(&[(0, inst)], &Numerics { horizon_s: 40.0, ..Numerics::default() }, &[]).unwrap().setup.dt;
        let mut res = vec![];
        for fac in [1.0, 0.5, 0.25, 0.125] {
            let num = Numerics { horizon_s: 40.0, dt: Some(auto * fac), ..Numerics::default() };
            let batch = prepare_batch(&[(0, inst)], &num, &[]).unwrap();
            let setup = batch.setup;
            let mut h0 = None; let mut ip = 0.0; let mut pprev = 0.0; let mut worst: f64 = 0.0; let mut endm = 0.0;
            drive(&batch, 0, |n, st, ev, pr| {
                let (h, p) = energy_and_power(pr, st, &setup, ev);
                if n == 0 { h0 = Some(h); } else { ip += 0.5 * setup.dt * (pprev + p); }
                pprev = p;
                let m = h - h0.unwrap() - ip;
                worst = worst.max(m.abs()); endm = m;
            });
            res.push((worst, endm));
            eprintln!("{label} dt {:.4e} steps {} max mismatch {worst:.4e} end {endm:.4e}", setup.dt, setup.steps);
        }
        for w in res.windows(2) { eprintln!("   ratio max {:.3} end {:.3}", w[0].0 / w[1].0, w[0].1 / w[1].1); }
    }
}

#[test]
fn explore_convergence() {
    let inst = Instance::paper(1,"ppc",false).unwrap();
    let h = 40.0;
    let t0 = std::time::Instant::now();
    let tr = simulate_truth(&inst, &Numerics { horizon_s: h, ..Numerics::default() }, &TruthOptions { elements: 16, ..Default::default() }, 0).unwrap().metrics;
    let tr8 = simulate_truth(&inst, &Numerics { horizon_s: h, ..Numerics::default() }, &TruthOptions { elements: 8, ..Default::default() }, 0).unwrap().metrics;
    eprintln!("truth {:?}", t0.elapsed());
    let names = ["tip_min_m", "tip_max_m", "max_e_over_rho", "f_max_n", "effort_tau_n2m2s", "theta_max_rad", "settling_time_s", "effort_f_n2s", "tau_max_nm", "e_final_rad"];
    let mut errs = vec![];
    for n in [8usize, 16, 32, 64] {
        let (m, _, ctx) = simulate_kernel(&inst, &Numerics { elements: n, horizon_s: h, ..Numerics::default() }, "cpu", "f64").unwrap();
        errs.push(names.iter().map(|nm| m.value(nm).unwrap() - tr.value(nm).unwrap()).collect::<Vec<_>>());
        eprintln!("N {n} {:?}", ctx);
    }
    for (i, nm) in names.iter().enumerate() {
        let t = tr.value(nm).unwrap();
        eprint!("{nm:>18} truth {t:.8e} (t8-t16 {:.1e})", tr8.value(nm).unwrap() - t);
        for k in 0..4 { eprint!(" e{k} {:.3e}", errs[k][i] / t.abs()); }
        for k in 0..3 { eprint!(" o {:.2}", (errs[k][i] / errs[k+1][i]).abs().log2()); }
        eprintln!();
    }
}

#[test]
fn explore_time_error() {
    let inst = Instance::paper(1,"ppc",false).unwrap();
    let h = 40.0;
    let names = ["tip_min_m", "tip_max_m", "max_e_over_rho", "f_max_n", "effort_tau_n2m2s", "theta_max_rad", "effort_f_n2s", "e_final_rad"];
    for n in [8usize, 16, 32] {
        let (m, _, ctx) = simulate_kernel(&inst, &Numerics { elements: n, horizon_s: h, ..Numerics::default() }, "cpu", "f64").unwrap();
        let dt: f64 = ctx[4].1.parse().unwrap();
        let (m4, _, _) = simulate_kernel(&inst, &Numerics { elements: n, horizon_s: h, dt: Some(dt / 4.0), ..Numerics::default() }, "cpu", "f64").unwrap();
        eprint!("N {n}:");
        for nm in names { let a = m.value(nm).unwrap(); let b = m4.value(nm).unwrap(); eprint!(" {nm} {:.2e}", (a-b)/b.abs()); }
        eprintln!();
    }
}

#[test]
fn explore_delay_order() {
    let und = Instance::paper(1,"ppc",true).unwrap();
    let mut nod = und; nod.und.torque_delay_s = 0.0;
    let mut nom = Instance::paper(1,"ppc",false).unwrap(); nom.und.torque_delay_s = 0.1;
    let names = ["tip_min_m", "max_e_over_rho", "effort_tau_n2m2s", "theta_max_rad", "effort_f_n2s", "e_final_rad"];
    for (label, inst) in [("und", und), ("und-nodelay", nod), ("nom+delay", nom)] {
        let base = Numerics { horizon_s: 40.0, ..Numerics::default() };
        let dt0 = prepare_batch(&[(0, inst)], &base, &[]).unwrap().setup.dt;
        let ms: Vec<_> = [1.0, 0.5, 0.25, 0.125].iter().map(|f| simulate_kernel(&inst, &Numerics { dt: Some(dt0 * f), ..base }, "cpu", "f64").unwrap()).collect();
        eprint!("{label} dt0 {dt0:e} dts {:?}:", ms.iter().map(|m| m.2[4].1.clone()).collect::<Vec<_>>());
        for nm in names {
            let v: Vec<f64> = ms.iter().map(|m| m.0.value(nm).unwrap()).collect();
            eprint!(" {nm} {:.2} {:.2}", ((v[0]-v[1])/(v[1]-v[2])).abs(), ((v[1]-v[2])/(v[2]-v[3])).abs());
        }
        eprintln!();
    }
}

#[test]
fn explore_nodelay_diffs() {
    let und = Instance::paper(1,"ppc",true).unwrap();
    let mut nod = und; nod.und.torque_delay_s = 0.0;
    let nom = Instance::paper(1,"ppc",false).unwrap();
    let names = ["max_e_over_rho", "effort_tau_n2m2s", "effort_f_n2s", "e_final_rad"];
    for (label, inst) in [("und-nodelay", nod), ("nom", nom)] {
        let base = Numerics { horizon_s: 40.0, ..Numerics::default() };
        let dt0 = prepare_batch(&[(0, inst)], &base, &[]).unwrap().setup.dt;
        let ms: Vec<_> = [1.0, 0.5, 0.25, 0.125, 0.0625].iter().map(|f| simulate_kernel(&inst, &Numerics { dt: Some(dt0 * f), ..base }, "cpu", "f64").unwrap()).collect();
        for nm in names {
            let v: Vec<f64> = ms.iter().map(|m| m.0.value(nm).unwrap()).collect();
            eprintln!("{label} {nm} {:?}", v.windows(2).map(|w| (w[0]-w[1]) / w[1].abs()).collect::<Vec<_>>());
        }
    }
}

#[test]
fn explore_n8_time() {
    let und = Instance::paper(1,"ppc",true).unwrap();
    let mut nod = und; nod.und.torque_delay_s = 0.0;
    let nom = Instance::paper(1,"ppc",false).unwrap();
    let mut nomd = nom; nomd.und.torque_delay_s = 0.1;
    let names = ["max_e_over_rho", "effort_tau_n2m2s", "effort_f_n2s", "e_final_rad", "tip_min_m", "theta_max_rad"];
    for n in [8usize, 16] {
    for (label, inst) in [("und-nodelay", nod), ("nom", nom), ("und", und), ("nom+delay", nomd)] {
        let base = Numerics { horizon_s: 40.0, elements: n, ..Numerics::default() };
        let dt0 = prepare_batch(&[(0, inst)], &base, &[]).unwrap().setup.dt;
        let ms: Vec<_> = [0.25, 0.125, 0.0625, 0.03125].iter().map(|f| simulate_kernel(&inst, &Numerics { dt: Some(dt0 * f), ..base }, "cpu", "f64").unwrap()).collect();
        eprint!("N{n} {label:>12}");
        for nm in names {
            let v: Vec<f64> = ms.iter().map(|m| m.0.value(nm).unwrap()).collect();
            let d: Vec<f64> = v.windows(2).map(|w| w[0]-w[1]).collect();
            eprint!(" {nm} {:.2} {:.2}", (d[0]/d[1]).abs(), (d[1]/d[2]).abs());
        }
        eprintln!();
    }}
}
