//! The damping table of `docs/damping.md`: the kernel tier against the truth tier on damped
//! instances (`plant.zeta`), and on their undamped twins.
//!
//!     cargo run --release --example damping_convergence
//!
//! Seeded (SplitMix64 seeds 77 and 78), so every number but the wall time is the same on any
//! machine. Instances like those of the sweeps: plants +-20 %, both laws with random gains,
//! angle noise on half, a torque delay over [0, 0.3] s on a third; zeta uniform over
//! [0, 0.02] (appendages) or [0, 0.1] (heavily damped), 40 s, one batch at the automatic step
//! against the truth with 16 Hermite elements.

mod support;

use flexsweep::conform::{draw_law_envelope_noise, random_plant};
use flexsweep::params::*;
use flexsweep::sampling::SplitMix64;
use flexsweep::truth::TruthOptions;
use std::time::Instant;
use support::*;

const COUNT: usize = 24;
const HORIZON: f64 = 40.0;

/// A damped instance like those of the sweeps, zeta uniform over [0, zeta_max].
fn damped_instance(rng: &mut SplitMix64, zeta_max: f64) -> Instance {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.plant = random_plant(rng);
    inst.plant.zeta = rng.uniform(0.0, zeta_max);
    draw_law_envelope_noise(rng, &mut inst);
    if rng.chance(0.33) {
        inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
    }
    inst
}

fn main() {
    let start = Instant::now();
    let num = horizon(HORIZON);
    let opts = TruthOptions {
        elements: 16,
        ..Default::default()
    };
    let ids: Vec<u32> = (0..COUNT as u32).collect();
    println!("| set | dt (s) | modes | {DEV_HEADER} |");
    println!("|---|---|---|{DEV_RULE}|");
    let mut worst = Vec::new();
    for (seed, zeta_max) in [(77u64, 0.02), (78, 0.1)] {
        let mut rng = SplitMix64::new(seed);
        let damped: Vec<Instance> = (0..COUNT)
            .map(|_| damped_instance(&mut rng, zeta_max))
            .collect();
        let twins: Vec<Instance> = damped
            .iter()
            .map(|i| Instance {
                plant: Plant {
                    zeta: 0.0,
                    ..i.plant
                },
                ..*i
            })
            .collect();
        for (label, insts) in [("damped", &damped), ("undamped twins", &twins)] {
            let truth = truth_runs(insts, &ids, &num, &opts);
            let (kernel, dt, modes) = kernel_batch(insts, &ids, &num);
            let d = deviation(&truth, &kernel);
            let name = format!("seed {seed}, zeta 0-{zeta_max}, {label}");
            println!("| {name} | {dt:.4e} | {modes} | {} |", dev_cells(&d));
            worst.push(worst_line(&name, &d, &ids));
        }
    }
    for w in worst {
        println!("{w}");
    }
    println!("wall time {:.0} s", start.elapsed().as_secs_f64());
}
