//! GPU-versus-mirror conformance: random instances (gains, envelope, plant, UND) run through the
//! step kernel on the GPU and through its CPU mirror, compared quantity by quantity against stated
//! tolerances. Deliberately includes instances that leave the envelope, that diverge, and that take
//! the delay and noise paths.

use crate::engine::{Backend, Precision};
use crate::error::Result;
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::params::{
    Actuator, Control, Envelope, GainRanges, Instance, KernelScheme, Law, LawKind, Noise, Numerics,
    PidGains, Plant, PpcGains, Und,
};
use crate::sampling::SplitMix64;
use crate::scheme::batch::BatchResult;
use crate::scheme::layout::TRAJ_COLUMNS;
use crate::scheme::{prepare_batch, prepare_rows, KernelBatch};

/// What kind of instance a conformance instance is (so reports can say which paths were hit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Random gains, envelope, plant and UND.
    Random,
    /// Gains too small to follow the envelope: leaves it and runs on clamped.
    LeavesEnvelope,
    /// A stiff PID loop behind a long delay: grows without bound and is flagged diverged.
    Diverges,
}

/// The conformance instance set: `count` instances from `seed`; every 8th leaves the envelope,
/// every 16th (offset 5) diverges.
pub fn conformance_instances(count: usize, seed: u64) -> Vec<(Kind, Instance)> {
    let mut rng = SplitMix64::new(seed);
    // The rate sensor draws from a stream of its own, so that everything else about an instance
    // is what it was before the rate sensor existed.
    let mut rate_rng = SplitMix64::new(seed ^ RATE_DRAWS);
    let mut control_rng = SplitMix64::new(seed ^ CONTROL_DRAWS);
    (0..count)
        .map(|i| {
            // The draws in this order: plant, envelope, law, noise, delay, actuator.
            let plant = conformance_plant(&mut rng);
            let envelope = conformance_envelope(&mut rng);
            let law = conformance_law(&mut rng);
            let noise = conformance_noise(&mut rng);
            let torque_delay_s = conformance_delay(&mut rng);
            let act = conformance_actuator(&mut rng, &mut control_rng);
            let inst = Instance {
                plant,
                envelope,
                law,
                und: Und {
                    noise,
                    torque_delay_s,
                    ..random_rate_sensor(&mut rate_rng)
                },
                act,
                control: random_control(&mut control_rng),
            };
            forced_kind(i, inst)
        })
        .collect()
}

/// A conformance plant: wide ranges around Table 1, structural damping on half of them.
fn conformance_plant(rng: &mut SplitMix64) -> Plant {
    Plant {
        l: rng.uniform(3.0, 8.0),
        r: rng.uniform(0.2, 1.0),
        ei: rng.uniform(60.0, 300.0),
        rho_m: rng.uniform(10.0, 30.0),
        ih: rng.uniform(100.0, 800.0),
        // Structural damping on half of them (0-3 %: the damped propagation path).
        zeta: if rng.chance(0.5) {
            rng.uniform(0.0, 0.03)
        } else {
            0.0
        },
    }
}

/// A conformance envelope: rho_0 in [0.55, 0.8], rho_inf, beta (1/s) and theta_d (rad) drawn.
fn conformance_envelope(rng: &mut SplitMix64) -> Envelope {
    let rho_0 = rng.uniform(0.55, 0.8);
    Envelope {
        rho_0,
        rho_inf: rng.uniform(0.01, 0.05),
        beta: rng.uniform(0.02, 0.2),
        theta_d: rng.uniform(0.2, 0.5),
    }
}

/// A conformance law: the proposed law or PID, gains drawn over wide ranges.
fn conformance_law(rng: &mut SplitMix64) -> Law {
    let kind = LawKind::random(rng);
    kind.random_gains(rng, GainRanges::Conformance)
}

/// Conformance sensor noise: sine on half, random on 30 % (amplitudes rad).
fn conformance_noise(rng: &mut SplitMix64) -> Noise {
    Noise {
        sine_amp: if rng.chance(0.5) {
            rng.uniform(0.0, 0.002)
        } else {
            0.0
        },
        sine_freq: rng.uniform(0.05, 1.0),
        random_std: if rng.chance(0.3) {
            rng.uniform(0.0, 0.002)
        } else {
            0.0
        },
        random_interval_s: rng.uniform(0.05, 0.3),
        seed: (rng.next_u64() >> 40) as u32,
    }
}

/// A conformance torque delay, s: over [0, 0.3] s, 15 % log-uniform over [1e-9, 0.04] s
/// (shorter than the modal step, tiny ones included), a quarter of the rest uniform over
/// [0, 0.3] s.
fn conformance_delay(rng: &mut SplitMix64) -> f64 {
    if rng.chance(0.15) {
        10f64.powf(rng.uniform(-9.0, -1.4))
    } else if rng.chance(0.3) {
        rng.uniform(0.0, 0.3)
    } else {
        0.0
    }
}

/// Conformance actuator limits on some (the saturated and the slew-limited paths); the force
/// limit from the control stream.
fn conformance_actuator(rng: &mut SplitMix64, control_rng: &mut SplitMix64) -> Actuator {
    Actuator {
        tau_max_nm: if rng.chance(0.25) {
            rng.uniform(2.0, 50.0)
        } else {
            f64::INFINITY
        },
        tau_rate_max_nm_s: if rng.chance(0.15) {
            rng.uniform(5.0, 200.0)
        } else {
            f64::INFINITY
        },
        f_max_n: random_force_limit(control_rng),
    }
}

/// Instance `i` of the set as its [`Kind`] makes it: every 16th (offset 5) a stiff PID behind a
/// 0.3 s delay, every 8th (offset 3) gains too small to follow the envelope, the rest as drawn.
fn forced_kind(i: usize, mut inst: Instance) -> (Kind, Instance) {
    let kind = if i % 16 == 5 {
        inst.law = Law::Pid(PidGains {
            kp: 1e5,
            kd: 0.0,
            ki: 0.0,
        });
        inst.und.torque_delay_s = 0.3;
        Kind::Diverges
    } else if i % 8 == 3 {
        inst.law = Law::Ppc(PpcGains {
            k1: 1e-3,
            k2: 1e-7,
            k3: 1.0,
            k4: 0.0,
        });
        Kind::LeavesEnvelope
    } else {
        Kind::Random
    };
    (kind, inst)
}

/// [`conformance_instances`] for `scheme`: on the FD scheme, which models no rate sensor (and
/// refuses one), without it; the rest of each instance as drawn.
pub fn conformance_set(count: usize, seed: u64, scheme: KernelScheme) -> Vec<(Kind, Instance)> {
    let mut set = conformance_instances(count, seed);
    if scheme == KernelScheme::Fd {
        for (_, inst) in &mut set {
            (inst.und.rate_bias, inst.und.rate_noise_std) = (0.0, 0.0);
            inst.plant.zeta = 0.0;
            inst.act = Actuator::default();
            inst.control = Control::default();
        }
    }
    set
}

/// Seed offset of [`conformance_instances`]' rate-sensor draws.
const RATE_DRAWS: u64 = 0x5241_5445_5241_5445;

/// Seed offset of [`conformance_instances`]' controller draws.
const CONTROL_DRAWS: u64 = 0x5341_4d50_4c45_4421;

/// A controller for a conformance instance: digital on 25 % of the instances, its sample period
/// log-uniform over [0.005, 0.1] s (the range: from several samples per modal step to
/// one every few steps), alone or with the delays, limits and noise drawn beside it.
fn random_control(rng: &mut SplitMix64) -> Control {
    let sampled = rng.chance(0.25);
    let period = 10f64.powf(rng.uniform(0.005f64.log10(), -1.0));
    Control {
        sample_period_s: if sampled { period } else { 0.0 },
    }
}

/// A tip-force limit for a conformance instance (its own stream, so the other draws keep their
/// values): on 25 % of the instances, uniform over [0.5, 5] N (the range; the laws' k4
/// up to 5 N s/m asks for several N in the first seconds).
fn random_force_limit(rng: &mut SplitMix64) -> f64 {
    let limited = rng.chance(0.25);
    let f = rng.uniform(0.5, 5.0);
    if limited {
        f
    } else {
        f64::INFINITY
    }
}

/// A rate sensor for a conformance instance (the rest of `Und` at its defaults): a bias uniform
/// over +-5e-4 rad/s on 30 % of the instances and noise of std uniform over [0, 5e-4] rad/s on 30 %,
/// independently (both on 9 %, alone or with the angle noise and the delays). At the paper's rate
/// gains the bias shifts the error by `k3 b / k1`, up to 0.03 rad: some instances leave the envelope.
fn random_rate_sensor(rng: &mut SplitMix64) -> Und {
    let mut und = Und::default();
    if rng.chance(0.3) {
        und.rate_bias = rng.uniform(-5e-4, 5e-4);
    }
    if rng.chance(0.3) {
        und.rate_noise_std = rng.uniform(0.0, 5e-4);
    }
    und
}

/// An instance like those of the sweeps (plants +-20 %, both laws with random gains, angle noise
/// on half) with a digital controller, its period log-uniform over [0.005, 0.1] s, and a torque
/// delay over [0, 0.3] s on a third; where `everything`, also a torque limit over [5, 200] N m
/// (half), a slew limit over [20, 2000] N m/s (a quarter), damping over [0, 2] %, a rate bias and
/// rate noise (half each). The sets of `tests/sampled.rs` and `examples/sampled_convergence.rs`.
pub fn sampled_instance(rng: &mut SplitMix64, everything: bool) -> Instance {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.plant = random_plant(rng);
    draw_law_envelope_noise(rng, &mut inst);
    inst.control.sample_period_s = 10f64.powf(rng.uniform(0.005f64.log10(), -1.0));
    if rng.chance(0.33) {
        inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
    }
    if everything {
        if rng.chance(0.5) {
            inst.act.tau_max_nm = rng.uniform(5.0, 200.0);
        }
        if rng.chance(0.25) {
            inst.act.tau_rate_max_nm_s = rng.uniform(20.0, 2000.0);
        }
        inst.plant.zeta = rng.uniform(0.0, 0.02);
        if rng.chance(0.5) {
            inst.und.rate_bias = rng.uniform(-1e-3, 1e-3);
        }
        if rng.chance(0.5) {
            inst.und.rate_noise_std = rng.uniform(0.0, 5e-4);
        }
    }
    inst
}

/// An instance like those of the sweeps (plants +-20 %, both laws with random gains, angle noise
/// on half) with each parameter of issue 25 drawn independently at the ranges: a torque
/// limit over [5, 200] N m (half), a tip-force limit over [0.5, 5] N (half), a slew-rate limit
/// over [20, 2000] N m/s (a quarter), a digital controller with its period log-uniform over
/// [0.005, 0.1] s (half), damping over [0, 2] % (all), a rate bias over +-1e-3 rad/s and rate
/// noise up to 5e-4 rad/s (half each), a torque delay over [0, 0.3] s (a third). The acceptance
/// set of `tests/spacecraft.rs` and `examples/spacecraft_convergence.rs`.
pub fn spacecraft_instance(rng: &mut SplitMix64) -> Instance {
    let mut inst = Instance::paper(1, "ppc", false).expect("paper preset");
    inst.plant = random_plant(rng);
    draw_law_envelope_noise(rng, &mut inst);
    if rng.chance(0.5) {
        inst.act.tau_max_nm = rng.uniform(5.0, 200.0);
    }
    if rng.chance(0.5) {
        inst.act.f_max_n = rng.uniform(0.5, 5.0);
    }
    if rng.chance(0.25) {
        inst.act.tau_rate_max_nm_s = rng.uniform(20.0, 2000.0);
    }
    if rng.chance(0.5) {
        inst.control.sample_period_s = 10f64.powf(rng.uniform(0.005f64.log10(), -1.0));
    }
    inst.plant.zeta = rng.uniform(0.0, 0.02);
    if rng.chance(0.5) {
        inst.und.rate_bias = rng.uniform(-1e-3, 1e-3);
    }
    if rng.chance(0.5) {
        inst.und.rate_noise_std = rng.uniform(0.0, 5e-4);
    }
    if rng.chance(0.33) {
        inst.und.torque_delay_s = rng.uniform(0.0, 0.3);
    }
    inst
}

/// A plant within +-20 % of Table 1 in every parameter (the seeded instance family of the modal
/// tests and the convergence examples).
pub fn random_plant(rng: &mut SplitMix64) -> Plant {
    let t = Plant::table1();
    Plant {
        l: t.l * rng.uniform(0.8, 1.2),
        r: t.r * rng.uniform(0.8, 1.2),
        ei: t.ei * rng.uniform(0.8, 1.2),
        rho_m: t.rho_m * rng.uniform(0.8, 1.2),
        ih: t.ih * rng.uniform(0.8, 1.2),
        zeta: 0.0,
    }
}

/// Draws, in this order, a law with random gains, the envelope's rho_inf over [0.01, 0.05] and
/// beta over [0.02, 0.08], and angle noise on half (sine and random) into `inst`: the part every
/// sweep-like instance family shares (the plant before it and the rest after are the caller's:
/// the delay, damping and actuator tests and convergence examples).
pub fn draw_law_envelope_noise(rng: &mut SplitMix64, inst: &mut Instance) {
    let law = LawKind::random(rng);
    inst.law = random_law(rng, law);
    inst.envelope.rho_inf = rng.uniform(0.01, 0.05);
    inst.envelope.beta = rng.uniform(0.02, 0.08);
    if rng.chance(0.5) {
        inst.und.noise.sine_amp = rng.uniform(0.0, 0.002);
        inst.und.noise.sine_freq = rng.uniform(0.05, 0.5);
        inst.und.noise.random_std = rng.uniform(0.0, 0.001);
    }
}

/// Random gains of `law` like the sweeps'.
pub fn random_law(rng: &mut SplitMix64, law: LawKind) -> Law {
    law.random_gains(rng, GainRanges::SweepLike)
}

/// A random instance like the sweeps' ([`random_plant`], [`random_law`] of a
/// [`LawKind::random`] law, rho_inf 0.01-0.05, beta 0.02-0.08, half of them with noise and
/// delay). `tight`: the proposed law only, tight envelopes (rho_inf 0.004-0.02, beta 0.08-0.25),
/// no UND.
pub fn random_instance(rng: &mut SplitMix64, tight: bool) -> Instance {
    let plant = random_plant(rng);
    let kind = if tight {
        LawKind::Ppc
    } else {
        LawKind::random(rng)
    };
    let law = random_law(rng, kind);
    let (rho_inf, beta) = if tight {
        (rng.uniform(0.004, 0.02), rng.uniform(0.08, 0.25))
    } else {
        (rng.uniform(0.01, 0.05), rng.uniform(0.02, 0.08))
    };
    let mut und = Und::default();
    if !tight && rng.chance(0.5) {
        und.noise.sine_amp = rng.uniform(0.0, 0.002);
        und.noise.sine_freq = rng.uniform(0.05, 0.5);
        und.noise.random_std = rng.uniform(0.0, 0.001);
        und.torque_delay_s = if rng.chance(0.5) {
            0.1
        } else {
            rng.uniform(0.02, 0.15)
        };
    }
    Instance {
        plant,
        envelope: Envelope {
            rho_0: 0.6,
            rho_inf,
            beta,
            theta_d: 0.5,
        },
        law,
        und,
        act: Actuator::default(),
        control: Control::default(),
    }
}

/// Tolerance of one compared quantity: `|gpu - cpu| <= abs + rel * |cpu|`.
pub use crate::metrics::Tolerance;

/// Per-quantity tolerances for `precision`.
///
/// f64: the kernel and the mirror execute the same IEEE operations in the same order; they can
/// differ only where a compiler contracts `a * b + c` into an FMA or a driver's division or sqrt
/// is not correctly rounded, i.e. by a few ulp per step, damped by the closed loop. `rel` 1e-9 is
/// ~1e7 ulp of headroom over that; interpolated crossing times get `abs` 1e-9 s; counts may move
/// by one sample that lies within round-off of a threshold.
///
/// f32: WGSL's f32 `exp`/`sin` (time functions), division and sqrt may differ from Rust's by a few
/// ulp, and over 1e3-1e4 steps those differences grow to the sizes measured with
/// `flexsweep conform --precision f32` on lavapipe (see docs/conformance.md); the tolerances are
/// those measured maxima times about 10, with floors at the f32 resolution of each quantity's scale.
///
/// A metric's tolerances are its row of the metric registry (`tol_f64`, `tol_f32` in
/// [`crate::metrics::METRICS`]); those of the trajectory columns are here.
pub fn tolerance(precision: Precision, quantity: &str) -> Tolerance {
    if let Some(d) = crate::metrics::metric(quantity) {
        return match precision {
            Precision::F64 => d.tol_f64,
            Precision::F32 => d.tol_f32,
        };
    }
    let (abs, rel) = match precision {
        Precision::F64 => match quantity {
            "t" => (1e-9, 1e-9),
            "e" | "theta" | "w_tip" => (1e-13, 1e-9),
            _ => (1e-12, 1e-9),
        },
        Precision::F32 => match quantity {
            "t" => (1e-5, 1e-6),
            "e" | "theta" | "omega" | "w_tip" => (2e-5, 1e-3),
            "tau" => (1e-3, 1e-3),
            "f" => (1e-4, 1e-3),
            _ => (1e-5, 1e-3),
        },
    };
    Tolerance { abs, rel }
}

/// The deviations of one quantity over all instances.
#[derive(Debug, Clone)]
pub struct QuantityReport {
    /// `metrics` (the accumulated metrics) or `trajectory` (captured samples).
    pub output: &'static str,
    /// Name of the quantity (a metric name or a trajectory column).
    pub quantity: String,
    /// Largest |gpu - cpu| over the compared values.
    pub max_abs: f64,
    /// Largest |gpu - cpu| / |cpu| over the compared values with cpu != 0.
    pub max_rel: f64,
    /// The tolerance the values were held to ([`tolerance()`]).
    pub tolerance: Tolerance,
    /// Number of values compared (the ill-conditioned ones excluded).
    pub compared: usize,
    /// Number of compared values out of tolerance, or present on one side only.
    pub failures: usize,
    /// f32 only: values left out as ill-conditioned at f32 resolution: the mirror's own f32 and
    /// f64 results differ by more than [`ILL_CONDITIONED_FACTOR`] times the tolerance (chaotic runs,
    /// e.g. chattering on the clamped barrier with 1e6 N m torques), or magnitudes of a run that
    /// diverged (amplified round-off; its divergence flag and time are still compared).
    pub ill_conditioned: usize,
    /// First failing instance (batch position), for the report.
    pub first_failure: Option<usize>,
}

/// A whole conformance comparison of one precision.
#[derive(Debug, Clone)]
pub struct ConformanceReport {
    /// Entry point and discretisation of the kernel checked.
    pub kernel: String,
    /// Precision both sides ran in.
    pub precision: Precision,
    /// Number of instances run.
    pub instances: usize,
    /// Time steps per instance.
    pub steps: u32,
    /// Time step (s).
    pub dt: f64,
    /// Instance counts per [`Kind`]: random, leaves the envelope, diverges.
    pub kinds: [usize; 3],
    /// Instances the mirror flagged diverged.
    pub diverged: usize,
    /// Instances that left the envelope in the mirror (a first violation recorded).
    pub left_envelope: usize,
    /// Instances with a torque delay.
    pub delayed: usize,
    /// Instances with sine or random sensor noise.
    pub noisy: usize,
    /// Instances with a rate-sensor bias or noise (none on the FD scheme, which models neither).
    pub rate_sensing: usize,
    /// One report per metric, then per trajectory column.
    pub quantities: Vec<QuantityReport>,
}

impl ConformanceReport {
    /// Whether no quantity has a failure.
    pub fn passed(&self) -> bool {
        self.quantities.iter().all(|q| q.failures == 0)
    }
    /// Failures summed over all quantities.
    pub fn failures(&self) -> usize {
        self.quantities.iter().map(|q| q.failures).sum()
    }
}

/// An f32 value is compared only when the mirror's own f32 and f64 results agree within this
/// many tolerances: where they do not, f32 round-off alone moves the quantity by more than the
/// tolerance, and no two f32 implementations (lavapipe's reciprocal-multiply division and fused
/// multiply-adds against the CPU's correctly rounded operations) can be asked to agree closer than
/// either is to the exact value. It was 10 (compare wherever f32 is within 10 tolerances of f64);
/// on conformance draws where the two f32 results each sat 2-4 tolerances from f64, on opposite
/// sides (the peak torque of a run that left the envelope, seed 777002), that compared digits
/// f32 does not have.
pub const ILL_CONDITIONED_FACTOR: f64 = 1.0;

/// The instance with its beam stiffness EI and its law's proportional gain (k1 or kp) moved by
/// 2^-20 relative: the parameter perturbation of the f32 ill-conditioning check.
pub fn nudge_parameters(mut inst: Instance) -> Instance {
    let f = 1.0 + 2f64.powi(-20);
    inst.plant.ei *= f;
    match &mut inst.law {
        Law::Ppc(g) => g.k1 *= f,
        Law::Pid(g) => g.kp *= f,
    }
    inst
}

/// Compares (instance, gpu, cpu, reference) values. With `skip_ill_conditioned` (f32 runs), the
/// reference is the larger of the mirror's f32-vs-f64 difference divided by
/// [`ILL_CONDITIONED_FACTOR`] and its f32 changes under 2^-20 relative perturbations of the initial
/// error and of EI and the proportional gain ([`nudge_parameters`]); values whose reference exceeds one tolerance are counted apart and not compared.
fn compare(
    output: &'static str,
    name: &str,
    pairs: impl Iterator<Item = (usize, Option<f64>, Option<f64>, Option<f64>)>,
    tol: Tolerance,
    skip_ill_conditioned: bool,
) -> QuantityReport {
    let mut r = QuantityReport {
        output,
        quantity: name.to_string(),
        max_abs: 0.0,
        max_rel: 0.0,
        tolerance: tol,
        compared: 0,
        failures: 0,
        ill_conditioned: 0,
        first_failure: None,
    };
    for (i, g, c, sensitivity) in pairs {
        let bound = |c: f64| tol.abs + tol.rel * c.abs();
        let ill = skip_ill_conditioned
            && match (c, sensitivity) {
                (Some(c), Some(sens)) => !(sens <= bound(c)),
                (None, None) => false,
                _ => true,
            };
        if ill {
            r.ill_conditioned += 1;
            continue;
        }
        r.compared += 1;
        let bad = match (g, c) {
            (None, None) => false,
            (Some(g), Some(c)) => {
                let d = (g - c).abs();
                r.max_abs = r.max_abs.max(d);
                if c != 0.0 {
                    r.max_rel = r.max_rel.max(d / c.abs());
                }
                !(d <= bound(c))
            }
            _ => true,
        };
        if bad {
            r.failures += 1;
            r.first_failure.get_or_insert(i);
        }
    }
    r
}

/// Refuses, before anything runs, a `count` of instances this machine cannot hold for a
/// conformance run of `scheme`: the instance set twice, four batches (the batch, the device's
/// copy, the two perturbed ones of f32) and five results with their raw metric slots.
pub fn refuse_beyond_memory(count: usize, scheme: KernelScheme, horizon_s: f64) -> Result<()> {
    let numerics = Numerics {
        horizon_s,
        scheme,
        ..Numerics::default()
    };
    let probe = prepare_batch(&[(0, conformance_set(1, 1, scheme)[0].1)], &numerics, &[])?;
    let raw_slots = 24 + 16 + crate::metrics::slot::COUNT as u64 * 8;
    let per_result = std::mem::size_of::<Metrics>() as u64 + raw_slots;
    let per_instance = 2 * std::mem::size_of::<(Kind, Instance)>() as u64
        + 4 * probe.setup.instance_bytes(8)
        + 5 * per_result;
    crate::memory::refuse_beyond_memory("--instances", count, per_instance)
}

/// Runs `count` conformance instances on `gpu` and on the CPU mirror in `precision`, over
/// `horizon_s` seconds, and compares every metric and the captured trajectories (`obs` is warned
/// of a GPU batch retried).
pub fn run_conformance(
    gpu: &Backend,
    scheme: KernelScheme,
    count: usize,
    seed: u64,
    precision: Precision,
    horizon_s: f64,
    obs: &dyn Observer,
) -> Result<ConformanceReport> {
    let set = conformance_set(count, seed, scheme);
    let instances: Vec<(u32, Instance)> = set
        .iter()
        .enumerate()
        .map(|(i, (_, inst))| (i as u32, *inst))
        .collect();
    let numerics = Numerics {
        horizon_s,
        scheme,
        ..Numerics::default()
    };
    let capture = captured_instances(&set, count);
    let batch = prepare_batch(&instances, &numerics, &capture)?;
    let g = gpu.run_observed(&batch, precision, &|_| {}, obs)?;
    let mirror = mirror_runs(&batch, &instances, &numerics, &capture, precision)?;
    let mut quantities = compare_metrics(&g, &mirror, count, precision);
    quantities.extend(compare_trajectories(
        &g,
        &mirror.c,
        &mirror.c64,
        &[&mirror.perturbed, &mirror.perturbed_params],
        precision,
    ));
    Ok(summarise(&set, &batch, &mirror.c, precision, quantities))
}

/// The instances whose trajectories are captured: the first four, and the first of each forced
/// [`Kind`].
fn captured_instances(set: &[(Kind, Instance)], count: usize) -> Vec<usize> {
    let mut capture: Vec<usize> = (0..count.min(4)).collect();
    for want in [Kind::LeavesEnvelope, Kind::Diverges] {
        if let Some(k) = set.iter().position(|(kind, _)| *kind == want) {
            if !capture.contains(&k) {
                capture.push(k);
            }
        }
    }
    capture
}

/// The mirror's runs a GPU run is compared with: `c` in the same precision; for f32 also `c64`
/// in f64 and the two perturbed f32 runs that measure each value's sensitivity (in f64 all
/// four are `c`).
struct MirrorRuns {
    c: BatchResult,
    c64: BatchResult,
    perturbed: BatchResult,
    perturbed_params: BatchResult,
}

/// Runs the CPU mirror on `batch` in `precision`, and for f32 the f64 and perturbed runs.
fn mirror_runs(
    batch: &KernelBatch,
    instances: &[(u32, Instance)],
    numerics: &Numerics,
    capture: &[usize],
    precision: Precision,
) -> Result<MirrorRuns> {
    let c = Backend::CpuMirror.run(batch, precision, &|_| {})?;
    let skip = precision == Precision::F32;
    let c64 = if skip {
        Backend::CpuMirror.run(batch, Precision::F64, &|_| {})?
    } else {
        c.clone()
    };
    // The same f32 runs from an initial error moved by 2^-20 relative (a few f32 ulp), and with
    // the beam stiffness EI and the law's proportional gain moved by 2^-20 (every step's
    // coefficients a few ulp off, as another f32 implementation's rounding leaves them; same
    // step and modes): a stable instance forgets both, a chaotic one amplifies them to the size
    // of its attractor. (The initial error alone missed an instance that left the envelope under
    // noise and whose f32 maximum of |e|/rho moved 8 % with the gain.)
    let (perturbed, perturbed_params) = if skip {
        let mut b = batch.clone();
        for td in &mut b.theta_d {
            *td *= 1.0 + 2f64.powi(-20);
        }
        let moved: Vec<(u32, Instance)> = instances
            .iter()
            .map(|&(id, inst)| (id, nudge_parameters(inst)))
            .collect();
        let bp = prepare_rows(&moved, &batch.setup, numerics, capture);
        (
            Backend::CpuMirror.run(&b, precision, &|_| {})?,
            Backend::CpuMirror.run(&bp, precision, &|_| {})?,
        )
    } else {
        (c.clone(), c.clone())
    };
    Ok(MirrorRuns {
        c,
        c64,
        perturbed,
        perturbed_params,
    })
}

/// Sensitivity of one value: max(|f32 - f64| / factor, |f32 - f32 perturbed| for each
/// perturbation); None when one of them is absent while the f32 value is present.
fn sensitivity(a: Option<f64>, b64: Option<f64>, bp: Option<f64>, bq: Option<f64>) -> Option<f64> {
    match (a, b64, bp, bq) {
        (Some(a), Some(b), Some(p), Some(q)) => Some(
            ((a - b).abs() / ILL_CONDITIONED_FACTOR)
                .max((a - p).abs())
                .max((a - q).abs()),
        ),
        (None, None, None, None) => None,
        (Some(_), _, _, _) => Some(f64::INFINITY),
        _ => None,
    }
}

/// Compares every metric of the GPU run `g` with the mirror's, over the `count` instances.
fn compare_metrics(
    g: &BatchResult,
    mirror: &MirrorRuns,
    count: usize,
    precision: Precision,
) -> Vec<QuantityReport> {
    let skip = precision == Precision::F32;
    let MirrorRuns {
        c,
        c64,
        perturbed,
        perturbed_params,
    } = mirror;
    let mut quantities = Vec::new();
    // In f32, the magnitudes reached by a run that blows up are amplified round-off: for runs the
    // mirror flags diverged only the outcome (flag, divergence and violation times) is compared.
    let outcome = ["diverged", "diverged_at_s", "first_violation_s"];
    for name in Metrics::HEADER {
        let pairs = (0..count).map(|i| {
            let cv = c.metrics[i].value(name);
            let s = if skip && c.metrics[i].diverged && !outcome.contains(&name) {
                Some(f64::INFINITY)
            } else {
                sensitivity(
                    cv,
                    c64.metrics[i].value(name),
                    perturbed.metrics[i].value(name),
                    perturbed_params.metrics[i].value(name),
                )
            };
            (i, g.metrics[i].value(name), cv, s)
        });
        quantities.push(compare(
            "metrics",
            name,
            pairs,
            tolerance(precision, name),
            skip,
        ));
    }
    quantities
}

/// The report of a comparison: what the set and the mirror's run `c` of `batch` hold, and the
/// per-quantity `quantities`.
fn summarise(
    set: &[(Kind, Instance)],
    batch: &KernelBatch,
    c: &BatchResult,
    precision: Precision,
    quantities: Vec<QuantityReport>,
) -> ConformanceReport {
    let kinds = [Kind::Random, Kind::LeavesEnvelope, Kind::Diverges]
        .map(|k| set.iter().filter(|(kind, _)| *kind == k).count());
    ConformanceReport {
        kernel: format!(
            "{} ({})",
            crate::gpu::batch_kernel::<f32>(&batch.setup).1,
            batch.setup.describe()
        ),
        precision,
        instances: set.len(),
        steps: batch.setup.steps,
        dt: batch.setup.dt,
        kinds,
        diverged: c.metrics.iter().filter(|m| m.diverged).count(),
        left_envelope: c
            .metrics
            .iter()
            .filter(|m| m.first_violation_s.is_some())
            .count(),
        delayed: set
            .iter()
            .filter(|(_, i)| i.und.torque_delay_s > 0.0)
            .count(),
        noisy: set
            .iter()
            .filter(|(_, i)| i.und.noise.sine_amp > 0.0 || i.und.noise.random_std > 0.0)
            .count(),
        rate_sensing: set.iter().filter(|(_, i)| i.und.rate_sensing()).count(),
        quantities,
    }
}

fn compare_trajectories(
    g: &BatchResult,
    c: &BatchResult,
    c64: &BatchResult,
    perturbed: &[&BatchResult],
    precision: Precision,
) -> Vec<QuantityReport> {
    TRAJ_COLUMNS
        .iter()
        .enumerate()
        .map(|(col, name)| {
            let pairs = (0..g.trajectories.len()).flat_map(move |slot| {
                (0..g.trajectories[slot].len()).map(move |k| {
                    let cv = c.trajectories[slot][k][col];
                    let sens = perturbed.iter().fold(
                        (cv - c64.trajectories[slot][k][col]).abs() / ILL_CONDITIONED_FACTOR,
                        |s, cp| s.max((cv - cp.trajectories[slot][k][col]).abs()),
                    );
                    (
                        slot,
                        Some(g.trajectories[slot][k][col]),
                        Some(cv),
                        Some(sens),
                    )
                })
            });
            compare(
                "trajectory",
                name,
                pairs,
                tolerance(precision, name),
                precision == Precision::F32,
            )
        })
        .collect()
}

/// The printed table of a report.
pub fn format_report(r: &ConformanceReport, adapter: &str) -> String {
    let mut s = format!(
        "kernel {}, precision {}: {} instances ({} random, {} forced out of the envelope, {} forced to diverge; {} with torque delay, {} with noise, {} with a rate sensor), {} steps of {:.4e} s, on {}\n",
        r.kernel, r.precision.name(), r.instances, r.kinds[0], r.kinds[1], r.kinds[2], r.delayed, r.noisy, r.rate_sensing, r.steps, r.dt, adapter
    );
    s.push_str(&format!(
        "  mirror outcome: {} left the envelope, {} diverged\n",
        r.left_envelope, r.diverged
    ));
    if r.precision == Precision::F32 {
        s.push_str(&format!("  'ill-cond.': values not compared because they are chaotic at f32 resolution: the mirror's f32 result moves by more than one tolerance under a 2^-20 change of the initial error or of EI and the proportional gain, or differs from f64 by more than {ILL_CONDITIONED_FACTOR} tolerance; and magnitudes of diverged runs (their outcome is compared)\n"));
    }
    s.push_str(&format!(
        "  {:<10} {:<20} {:>12} {:>12} {:>22} {:>10} {:>8}\n",
        "output",
        "quantity",
        "max abs dev",
        "max rel dev",
        "tolerance abs + rel",
        "ill-cond.",
        "fails"
    ));
    for q in &r.quantities {
        s.push_str(&format!(
            "  {:<10} {:<20} {:>12.3e} {:>12.3e} {:>10.1e} + {:>9.1e} {:>10} {:>8}{}\n",
            q.output,
            q.quantity,
            q.max_abs,
            q.max_rel,
            q.tolerance.abs,
            q.tolerance.rel,
            q.ill_conditioned,
            q.failures,
            q.first_failure
                .map(|i| format!("  (first: instance {i})"))
                .unwrap_or_default()
        ));
    }
    s
}
