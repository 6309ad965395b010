use flexsweep::params::{Instance, Numerics};
use flexsweep::truth::{simulate_truth, TruthOptions};

#[test]
fn explore_step() {
    let base = Instance::paper(1, "ppc", true).unwrap();
    let mut nodelay = base; nodelay.und.torque_delay_s = 0.0;
    let mut nonoise = base; nonoise.und.noise.sine_amp = 0.0;
    let mut nom_delay = Instance::paper(1, "ppc", false).unwrap(); nom_delay.und.torque_delay_s = 0.1;
    for (label, inst) in [("und", base), ("und-no-delay", nodelay), ("und-no-noise", nonoise), ("nominal+delay", nom_delay)] {
        let num = Numerics { horizon_s: 200.0, ..Numerics::default() };
        let a = simulate_truth(&inst, &num, &TruthOptions::default(), 0).unwrap();
        let b = simulate_truth(&inst, &Numerics { dt: Some(a.dt / 2.0), ..num }, &TruthOptions::default(), 0).unwrap();
        let c = simulate_truth(&inst, &Numerics { dt: Some(a.dt / 4.0), ..num }, &TruthOptions::default(), 0).unwrap();
        eprintln!("{label} dt {} {} {}", a.dt, b.dt, c.dt);
        for name in ["max_e_over_rho", "settling_time_s", "e_final_rad", "tip_min_m", "tip_max_m", "tau_max_nm", "f_max_n", "effort_tau_n2m2s"] {
            let x = a.metrics.value(name).unwrap();
            let y = b.metrics.value(name).unwrap();
            let z = c.metrics.value(name).unwrap();
            eprintln!("  {name:>20} {z:.12e} d1 {:.3e} d2 {:.3e} ratio {:.2}", (x - y).abs() / y.abs(), (y-z).abs()/z.abs(), (x-y).abs()/(y-z).abs());
        }
    }
}
