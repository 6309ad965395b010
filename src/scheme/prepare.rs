//! From instances to the kernel's tables: the batch-wide step (stability-safe for every instance)
//! and one parameter row per instance. Shared by the GPU engine and the CPU mirror, so both step
//! exactly the same numbers.

use super::layout::{p, u, NO_TRAJECTORY};
use super::modal::layout::PathClass;
use super::{hub_inertia, omega_bound, DEFAULT_CFL};
use crate::kernels::shared::control::AffineLaw;
use crate::kernels::shared::noise::noise_key;
use crate::metrics::DIVERGED_TIP_PER_L;
use crate::params::{Instance, KernelScheme, Numerics, Plant};
use thiserror::Error;

/// Why a set of instances cannot be planned for the kernel schemes.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SchemeError {
    /// FD: the given `numerics.dt` is above the stable step of an instance.
    #[error("numerics.dt = {dt} s is above the stable step {stable:.6e} s of instance {instance} (l = {l} m, EI = {ei} N m^2, rho_m = {rho_m} kg/m, {nodes} nodes): velocity Verlet needs dt * omega_max < 2; leave dt unset for an automatic step")]
    UnstableStep {
        /// The given step, s.
        dt: f64,
        /// The stable step of the set, 2 / omega_max, s.
        stable: f64,
        /// The first instance with the largest frequency bound (its id in the planned set).
        instance: usize,
        /// Its beam length, m.
        l: f64,
        /// Its flexural rigidity EI, N m^2.
        ei: f64,
        /// Its beam mass per length, kg/m.
        rho_m: f64,
        /// FD intervals N of the grid.
        nodes: usize,
    },
    /// FD: an instance has no hub inertia (Ih = 0 and r = 0).
    #[error("instance {instance}: hub inertia Ih + rho_m h r^2 is zero (Ih = 0 and r = 0): the kernel scheme needs a hub with inertia")]
    NoHubInertia {
        /// The first such instance (its id in the planned set).
        instance: usize,
    },
    /// The horizon needs more than [`MAX_STEPS`] steps per instance.
    #[error("the run needs {steps:.3e} steps of {dt:.3e} s over numerics.horizon_s = {horizon} s, more than the {MAX_STEPS:.0e} steps per instance a run may take (hours of work); the step is set by {cause}: change that, or shorten numerics.horizon_s")]
    TooManySteps {
        /// The steps the horizon needs.
        steps: f64,
        /// The step, s.
        dt: f64,
        /// The horizon, s.
        horizon: f64,
        /// The key that sets the step (`numerics.dt`, `und.torque_delay_s`, ...).
        cause: &'static str,
    },
    /// The set has no instance.
    #[error("an empty batch")]
    Empty,
    /// FD: an instance sets a parameter that only the modal kernel models.
    #[error("instance {instance}: {key} = {value} is modelled by the modal kernel only; the fd scheme (numerics.scheme = \"fd\") does not have it: use the default modal scheme, or set {key} = 0")]
    FdUnsupported {
        /// The first such instance (its id in the planned set).
        instance: usize,
        /// The parameter's key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The most steps one instance may take, in either kernel scheme: 1e8 (200 s at 2e-6 s). One such
/// instance is seconds of work on the CPU backend (~2.5e7 instance-steps/s on 2 cores), a sweep of
/// them hours: a plan that needs more is refused up front, naming what sets the step, instead of
/// running for hours (a 1e-9 s step over 2 s was 2e9 steps). Well inside the kernels' u32 counter.
pub const MAX_STEPS: f64 = 1e8;

/// The law's gains, as the key that sets a modal step through the loop's bandwidth.
const LAW_GAINS: &str =
    "the law's gains (law.k1..law.k4 or law.kp, law.kd, law.ki: the loop's bandwidth)";

/// Batch-wide settings: one step and one grid for every instance of the batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchSetup {
    /// The scheme these tables are for.
    pub scheme: KernelScheme,
    /// FD intervals N (nodes 1..=N carry state); 0 for the modal scheme.
    pub nodes: usize,
    /// Modal scheme: mode slots (the rigid mode + the elastic modes); 0 for FD.
    pub slots: usize,
    /// Modal scheme: sub-steps of a stiff step; 0 for FD.
    pub substeps: u32,
    /// Time step, s.
    pub dt: f64,
    /// Number of steps; samples are taken at n = 0..=steps, the last at t = steps * dt.
    pub steps: u32,
    /// First sample of the tip-residual window (last 20 % of the horizon).
    pub residual_start: u32,
    /// Trajectory decimation: every `decimate`-th sample is captured.
    pub decimate: u32,
    /// Captured samples per trajectory.
    pub traj_samples: u32,
    /// Slots of the per-instance delayed-torque ring buffer (0 when no instance is delayed).
    pub ring_slots: u32,
    /// FD: highest bound of omega_max over the batch, rad/s, and the step it allows (2 / omega), s
    /// (modal: 0 and infinity, no stability limit).
    pub omega_max: f64,
    /// FD: the step `omega_max` allows, 2 / omega_max, s (modal: infinity).
    pub dt_stable: f64,
}

impl BatchSetup {
    /// Scalars per instance in the parameter table.
    pub fn param_count(&self) -> usize {
        match self.scheme {
            KernelScheme::Modal => super::modal::layout::p::count(self.slots),
            KernelScheme::Fd => p::COUNT,
        }
    }
    /// u32 entries per instance.
    pub fn uparam_count(&self) -> usize {
        match self.scheme {
            KernelScheme::Modal => super::modal::layout::u::COUNT,
            KernelScheme::Fd => u::COUNT,
        }
    }
    /// State scalars per instance.
    pub fn state_count(&self) -> usize {
        match self.scheme {
            KernelScheme::Modal => super::modal::layout::s::count(self.slots),
            KernelScheme::Fd => super::layout::s::count(self.nodes),
        }
    }
    /// Bytes of one instance's kernel tables (parameters, state, metric slots, delay ring) with
    /// scalars of `real_bytes` bytes, and its u32 row.
    pub fn instance_bytes(&self, real_bytes: u64) -> u64 {
        let reals = self.param_count() + self.state_count() + crate::metrics::slot::COUNT;
        (reals as u64 + self.ring_slots as u64) * real_bytes + self.uparam_count() as u64 * 4
    }
    /// Index of the trajectory slot in the u32 row.
    pub fn traj_slot_index(&self) -> usize {
        match self.scheme {
            KernelScheme::Modal => super::modal::layout::u::TRAJ_SLOT,
            KernelScheme::Fd => u::TRAJ_SLOT,
        }
    }
    /// One instance's initial state row (f64; cast to the kernel precision by the backends): at
    /// rest, undeformed, theta = 0, so e(0) = -theta_d.
    pub fn initial_state(&self, theta_d: f64) -> Vec<f64> {
        let mut row = vec![0.0; self.state_count()];
        match self.scheme {
            KernelScheme::Modal => {
                use super::modal::layout::s;
                row[s::X0] = -theta_d;
                row[s::RHO_P] = 1.0;
                row[s::SINE_C] = 1.0;
            }
            KernelScheme::Fd => {
                use super::layout::s;
                row[s::E] = -theta_d;
                row[s::RHO_P] = 1.0;
                row[s::SINE_C] = 1.0;
            }
        }
        row
    }
    /// Context columns naming the discretisation: `scheme`, `modes` (elastic modes, modal),
    /// `elements` (FD intervals, fd); the one that does not apply is empty.
    pub fn discretisation_columns(&self) -> [(&'static str, String); 3] {
        let (modes, elements) = match self.scheme {
            KernelScheme::Modal => ((self.slots - 1).to_string(), String::new()),
            KernelScheme::Fd => (String::new(), self.nodes.to_string()),
        };
        [
            ("scheme", self.scheme.name().to_string()),
            ("modes", modes),
            ("elements", elements),
        ]
    }
    /// The discretisation in words: `modal, rigid + 5 modes` / `fd, N = 16`.
    pub fn describe(&self) -> String {
        match self.scheme {
            KernelScheme::Modal => format!("modal, rigid + {} elastic modes", self.slots - 1),
            KernelScheme::Fd => format!("fd, N = {}", self.nodes),
        }
    }
}

/// Everything the kernels need: the setup and the per-instance tables (f64, array-of-structs on the
/// host; cast to the kernel precision and transposed to struct-of-arrays for the GPU).
#[derive(Debug, Clone)]
pub struct KernelBatch {
    /// The batch-wide settings the tables are for.
    pub setup: BatchSetup,
    /// `n * p::COUNT`, row per instance.
    pub params: Vec<f64>,
    /// `n * u::COUNT`, row per instance.
    pub uparams: Vec<u32>,
    /// theta_d per instance (initial state e(0) = -theta_d).
    pub theta_d: Vec<f64>,
    /// Number of instances with a captured trajectory.
    pub traj_count: usize,
}

impl KernelBatch {
    /// Number of instances.
    pub fn len(&self) -> usize {
        self.theta_d.len()
    }
    /// Whether the batch has no instance.
    pub fn is_empty(&self) -> bool {
        self.theta_d.is_empty()
    }

    /// The batch's tables as a GPU kernel reads them: struct-of-arrays (field `k` of instance `i`
    /// at `k * n + i`), in the kernel precision (cast as the mirror's `param_row` casts), the
    /// initial state the scheme starts from ([`BatchSetup::initial_state`]), the metric
    /// accumulators at their initial values and the delay ring zeroed. The GPU uploads them as
    /// they are, so it needs to know nothing of the physics.
    pub fn device_tables<R: crate::real::Real>(&self) -> DeviceTables<R> {
        let (n, setup) = (self.len(), &self.setup);
        let to_r = |v: Vec<f64>| v.into_iter().map(R::from_f64).collect::<Vec<R>>();
        let rows: Vec<f64> = self
            .theta_d
            .iter()
            .flat_map(|&td| setup.initial_state(td))
            .collect();
        let m0 = crate::kernels::shared::metrics::metrics_init::<R>();
        let count = crate::metrics::slot::COUNT;
        let mut metrics = vec![R::zero(); count * n];
        for k in 0..count {
            metrics[k * n..(k + 1) * n].fill(m0[k]);
        }
        DeviceTables {
            params: to_r(soa(&self.params, setup.param_count(), n)),
            uparams: soa(&self.uparams, setup.uparam_count(), n),
            state: to_r(soa(&rows, setup.state_count(), n)),
            metrics,
            ring: vec![R::zero(); (setup.ring_slots as usize * n).max(1)],
        }
    }
}

/// A batch's tables in the kernels' struct-of-arrays layout ([`KernelBatch::device_tables`]).
#[derive(Debug, Clone)]
pub struct DeviceTables<R> {
    /// Parameter table, `param_count * n`.
    pub params: Vec<R>,
    /// u32 parameter table, `uparam_count * n`.
    pub uparams: Vec<u32>,
    /// Initial state, `state_count * n`.
    pub state: Vec<R>,
    /// Metric accumulators at their initial values, `slot::COUNT * n`.
    pub metrics: Vec<R>,
    /// The delay ring, `ring_slots * n` (one element when no instance is delayed: a binding
    /// cannot be empty).
    pub ring: Vec<R>,
}

/// Rows of `width` fields per instance (`rows[i * width + k]`) to struct-of-arrays (`[k * n + i]`).
fn soa<T: Copy + Default>(rows: &[T], width: usize, n: usize) -> Vec<T> {
    let mut out = vec![T::default(); width * n];
    for i in 0..n {
        for k in 0..width {
            out[k * n + i] = rows[i * width + k];
        }
    }
    out
}

/// Builds the kernel tables for `instances` (with their global ids, which seed the noise), capturing
/// trajectories of those whose position in `instances` is listed in `capture`.
pub fn prepare_batch(
    instances: &[(u32, Instance)],
    numerics: &Numerics,
    capture: &[usize],
) -> Result<KernelBatch, SchemeError> {
    let list: Vec<Instance> = instances.iter().map(|(_, i)| *i).collect();
    let setup = plan_setup(&list, numerics)?;
    Ok(prepare_rows(instances, &setup, numerics, capture))
}

/// The batch-wide step and grid for a whole set of instances: stability-safe for every one of
/// them. A sweep plans once over all its instances, then prepares its batches with
/// [`prepare_rows`], so every instance gets the same step whatever the batch size or shard.
pub fn plan_setup(instances: &[Instance], numerics: &Numerics) -> Result<BatchSetup, SchemeError> {
    let mut facts = PlanFacts::new(numerics);
    for (id, inst) in instances.iter().enumerate() {
        facts.add(id, inst);
    }
    plan_from_facts(&facts, numerics, &|id| instances[id].plant)
}

/// What the planner needs to know about a set of instances, gathered in one pass over them by
/// [`PlanFacts::add`] (in id order), or over consecutive id ranges and joined in order by
/// [`PlanFacts::then`], so that a sweep of 10^8 instances plans without holding them. The plan
/// from the facts ([`plan_from_facts`]) is exactly the plan from the instances.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFacts {
    scheme: KernelScheme,
    /// FD nodes the stability bound is for.
    nodes: usize,
    /// Instances seen.
    pub count: usize,
    /// FD: the largest frequency bound, the first instance attaining it and its plant.
    omega_max: f64,
    omega_worst: Option<(usize, Plant)>,
    /// FD: the first instance without hub inertia.
    no_hub_inertia: Option<usize>,
    /// FD: the first instance with a parameter only the modal kernel models (id, key, value).
    fd_unsupported: Option<(usize, &'static str, f64)>,
    /// Modal: the smallest step the instances' bandwidth and noise ask for (infinite: none), s.
    dt_cap: f64,
    /// The key that asks for `dt_cap` (for an error naming it).
    dt_cap_by: &'static str,
    /// The first torque delay (id order) and whether every delay is either it or 0.
    first_delay: Option<f64>,
    delays_agree: bool,
    /// The longest torque delay (0 without delays), s: it sizes the delay ring.
    d_max: f64,
    /// Ring slots a delayed digital controller needs: its commands pending at once (`floor(d / T)
    /// + 2`), twice (the commands and their limit flags; 0 without one).
    sampled_ring: u32,
}

impl PlanFacts {
    /// No instance yet.
    pub fn new(numerics: &Numerics) -> Self {
        Self {
            scheme: numerics.scheme,
            nodes: numerics.elements,
            count: 0,
            omega_max: 0.0,
            omega_worst: None,
            no_hub_inertia: None,
            fd_unsupported: None,
            dt_cap: f64::INFINITY,
            dt_cap_by: "",
            first_delay: None,
            delays_agree: true,
            d_max: 0.0,
            sampled_ring: 0,
        }
    }

    /// Adds instance `id` (ids in increasing order).
    pub fn add(&mut self, id: usize, inst: &Instance) {
        self.count += 1;
        let law = AffineLaw::from(&inst.law);
        match self.scheme {
            KernelScheme::Fd => {
                if hub_inertia(&inst.plant, self.nodes) <= 0.0 {
                    self.no_hub_inertia.get_or_insert(id);
                }
                if inst.plant.zeta > 0.0 {
                    self.fd_unsupported
                        .get_or_insert((id, "plant.zeta", inst.plant.zeta));
                }
                if inst.act.tau_max_nm.is_finite() {
                    self.fd_unsupported
                        .get_or_insert((id, "act.tau_max_nm", inst.act.tau_max_nm));
                }
                if inst.act.tau_rate_max_nm_s.is_finite() {
                    let v = inst.act.tau_rate_max_nm_s;
                    self.fd_unsupported
                        .get_or_insert((id, "act.tau_rate_max_nm_s", v));
                }
                if inst.act.f_max_n.is_finite() {
                    self.fd_unsupported
                        .get_or_insert((id, "act.f_max_n", inst.act.f_max_n));
                }
                if inst.control.sampled() {
                    let v = inst.control.sample_period_s;
                    self.fd_unsupported
                        .get_or_insert((id, "control.sample_period_s", v));
                }
                if inst.und.rate_sensing() {
                    let (key, v) = if inst.und.rate_bias != 0.0 {
                        ("und.rate_bias", inst.und.rate_bias)
                    } else {
                        ("und.rate_noise_std", inst.und.rate_noise_std)
                    };
                    self.fd_unsupported.get_or_insert((id, key, v));
                }
                let w = omega_bound(&inst.plant, self.nodes, law.k_p);
                if w > self.omega_max {
                    self.omega_max = w;
                    self.omega_worst = Some((id, inst.plant));
                }
            }
            KernelScheme::Modal => {
                let j = super::modal::prepare::total_inertia(inst);
                let wc = (law.k_p / j)
                    .sqrt()
                    .max(law.k_rate / j)
                    .max((law.k_i / j).cbrt());
                if wc > 0.0 {
                    self.cap(super::modal::prepare::BANDWIDTH_DT / wc, LAW_GAINS);
                }
                let nz = &inst.und.noise;
                if nz.random_std > 0.0 || inst.und.rate_noise_std > 0.0 {
                    // Resolve the noise's kinks: at least two steps per knot interval.
                    self.cap(0.5 * nz.random_interval_s, "und.noise_random_interval_s");
                }
                if nz.sine_amp != 0.0 && nz.sine_freq > 0.0 {
                    self.cap(0.2 / nz.sine_freq, "und.noise_sine_freq");
                }
                // A digital controller's limits act per sample, exactly: no step cap.
                if inst.act.f_max_n.is_finite() && !inst.control.sampled() {
                    self.cap(super::modal::prepare::FORCE_LIMIT_DT, "act.f_max_n");
                }
                if inst.act.tau_rate_max_nm_s.is_finite() && !inst.control.sampled() {
                    self.cap(
                        super::modal::prepare::RATE_LIMIT_DT,
                        "act.tau_rate_max_nm_s",
                    );
                }
            }
        }
        let d = inst.und.torque_delay_s;
        if d > 0.0 && inst.control.sampled() {
            let pending = (d / inst.control.sample_period_s + 1e-9).floor() as u32 + 2;
            self.sampled_ring = self.sampled_ring.max(2 * pending);
        }
        if d > 0.0 {
            match self.first_delay {
                None => self.first_delay = Some(d),
                Some(d0) => self.delays_agree &= d == d0,
            }
            self.d_max = self.d_max.max(d);
        }
    }

    /// Lowers the step cap to `dt` (s), asked for by `key`.
    fn cap(&mut self, dt: f64, key: &'static str) {
        if dt < self.dt_cap {
            (self.dt_cap, self.dt_cap_by) = (dt, key);
        }
    }

    /// The key that sets a modal step of `dt_target` (for an error that names it).
    pub(crate) fn step_cause(&self, numerics: &Numerics, dt_target: f64) -> &'static str {
        if numerics.dt.is_some() {
            "numerics.dt"
        } else if dt_target >= self.dt_cap {
            self.dt_cap_by
        } else {
            "the automatic step"
        }
    }

    /// The facts of this range of ids followed by those of the next range.
    pub fn then(self, later: Self) -> Self {
        let (omega_max, omega_worst) = if later.omega_max > self.omega_max {
            (later.omega_max, later.omega_worst)
        } else {
            (self.omega_max, self.omega_worst)
        };
        let both = matches!((self.first_delay, later.first_delay), (Some(a), Some(b)) if a != b);
        Self {
            scheme: self.scheme,
            nodes: self.nodes,
            count: self.count + later.count,
            omega_max,
            omega_worst,
            no_hub_inertia: self.no_hub_inertia.or(later.no_hub_inertia),
            fd_unsupported: self.fd_unsupported.or(later.fd_unsupported),
            dt_cap: self.dt_cap.min(later.dt_cap),
            dt_cap_by: if later.dt_cap < self.dt_cap {
                later.dt_cap_by
            } else {
                self.dt_cap_by
            },
            first_delay: self.first_delay.or(later.first_delay),
            delays_agree: self.delays_agree && later.delays_agree && !both,
            d_max: self.d_max.max(later.d_max),
            sampled_ring: self.sampled_ring.max(later.sampled_ring),
        }
    }

    /// The delay shared by every delayed instance, if there is one: `None` when no instance is
    /// delayed or the delays differ.
    pub(crate) fn common_delay(&self) -> Option<f64> {
        self.first_delay.filter(|_| self.delays_agree)
    }

    pub(crate) fn any_delay(&self) -> bool {
        self.first_delay.is_some()
    }

    /// The smallest step the modal instances' bandwidth and noise ask for (infinite: none), s.
    pub(crate) fn dt_cap(&self) -> f64 {
        self.dt_cap
    }
}

/// The plan of [`plan_setup`] from the facts of the instances; `plant_at(id)` gives the plant of
/// instance `id` (the modal mode count is chosen on a sample of them).
pub fn plan_from_facts(
    facts: &PlanFacts,
    numerics: &Numerics,
    plant_at: &(dyn Fn(usize) -> Plant + Sync),
) -> Result<BatchSetup, SchemeError> {
    if facts.count == 0 {
        return Err(SchemeError::Empty);
    }
    match numerics.scheme {
        KernelScheme::Modal => super::modal::prepare::plan_modal(facts, numerics, plant_at),
        KernelScheme::Fd => plan_fd(facts, numerics),
    }
}

fn plan_fd(facts: &PlanFacts, numerics: &Numerics) -> Result<BatchSetup, SchemeError> {
    let nodes = numerics.elements;
    if let Some(instance) = facts.no_hub_inertia {
        return Err(SchemeError::NoHubInertia { instance });
    }
    if let Some((instance, key, value)) = facts.fd_unsupported {
        return Err(SchemeError::FdUnsupported {
            instance,
            key,
            value,
        });
    }
    // The stability-safe step: the smallest over the batch.
    let omega_max = facts.omega_max;
    let dt_stable = 2.0 / omega_max;
    let dt_target = match numerics.dt {
        Some(dt) if dt > dt_stable => {
            let (worst, pl) = facts
                .omega_worst
                .expect("a positive frequency bound has an instance");
            return Err(SchemeError::UnstableStep {
                dt,
                stable: dt_stable,
                instance: worst,
                l: pl.l,
                ei: pl.ei,
                rho_m: pl.rho_m,
                nodes,
            });
        }
        Some(dt) => dt,
        None => DEFAULT_CFL * dt_stable,
    };
    let horizon = numerics.horizon_s;
    let steps_f = (horizon / dt_target - 1e-9).ceil().max(1.0);
    if steps_f > MAX_STEPS {
        let cause = if numerics.dt.is_some() {
            "numerics.dt"
        } else {
            "the stable step of the stiffest plant (plant.*, numerics.elements, the law's gains)"
        };
        return Err(SchemeError::TooManySteps {
            steps: steps_f,
            dt: dt_target,
            horizon,
            cause,
        });
    }
    let mut steps = steps_f as u32;
    let mut dt = horizon / steps as f64;
    // A common delay that falls on the grid keeps the scheme second order: the jump of the delayed
    // torque at t = delay is then a step point, split into left and right limits by `evaluate`
    // (a jump inside a step, with interpolation across it, costs an O(dt) impulse).
    // Instances without delay do not care about the grid, so only the delayed ones must agree.
    if let Some((d, n)) = common_delay_grid(facts, horizon, dt_target) {
        dt = d;
        steps = n;
    }
    let GridDerived {
        residual_start,
        decimate,
        traj_samples,
        ring_slots,
    } = grid_derived(facts, numerics, dt, steps);
    Ok(BatchSetup {
        scheme: KernelScheme::Fd,
        nodes,
        slots: 0,
        substeps: 0,
        dt,
        steps,
        residual_start,
        decimate,
        traj_samples,
        ring_slots,
        omega_max,
        dt_stable,
    })
}

/// What follows from a grid (step `dt`, `steps` steps) for a set of instances.
pub(crate) struct GridDerived {
    /// First sample of the tip-residual window (last 20 % of the horizon).
    pub residual_start: u32,
    /// Trajectory decimation and captured samples per trajectory.
    pub decimate: u32,
    pub traj_samples: u32,
    /// Ring slots for the largest delay of the whole set (0 when none is delayed), a power of two
    /// so that the kernels index the ring with a mask (an integer division per access is slow in
    /// SIMD: lavapipe has no vector one).
    pub ring_slots: u32,
}

pub(crate) fn grid_derived(
    facts: &PlanFacts,
    numerics: &Numerics,
    dt: f64,
    steps: u32,
) -> GridDerived {
    let residual_start = (0.8 * steps as f64).ceil() as u32;
    let decimate = ((numerics.sample_interval_s / dt).round() as u32).max(1);
    // The slot count grows with the delay, so the longest delay sets it.
    let ring_slots = if facts.any_delay() {
        ((facts.d_max / dt + 1e-9).floor() as u32 + 2)
            .max(facts.sampled_ring)
            .next_power_of_two()
    } else {
        0
    };
    GridDerived {
        residual_start,
        decimate,
        traj_samples: steps / decimate + 1,
        ring_slots,
    }
}

/// A grid with a common delay on it (its switch-on is then a sample: exact left and right limits):
/// the step `delay / k` nearest below `dt_target`, when the horizon is a whole number of such steps.
/// Returns (step, steps).
pub(crate) fn common_delay_grid(
    facts: &PlanFacts,
    horizon: f64,
    dt_target: f64,
) -> Option<(f64, u32)> {
    let d0 = facts.common_delay()?;
    // A delay shorter than the step is blended inside it (exact at any phi): no grid for it.
    if d0 < dt_target * (1.0 - 1e-9) {
        return None;
    }
    let k = (d0 / dt_target - 1e-9).ceil().max(1.0);
    let dt_d = d0 / k;
    let n = horizon / dt_d;
    ((n - n.round()).abs() < 1e-9 * n && n.round() <= (u32::MAX / 2) as f64)
        .then(|| (dt_d, n.round() as u32))
}

/// Parameter rows of `instances` for a planned `setup` (which must come from a set containing
/// them: [`plan_setup`]).
pub fn prepare_rows(
    instances: &[(u32, Instance)],
    setup: &BatchSetup,
    numerics: &Numerics,
    capture: &[usize],
) -> KernelBatch {
    match setup.scheme {
        KernelScheme::Modal => {
            super::modal::prepare::modal_rows(instances, setup, numerics, capture)
        }
        KernelScheme::Fd => fd_rows(instances, setup, numerics, capture),
    }
}

fn fd_rows(
    instances: &[(u32, Instance)],
    setup: &BatchSetup,
    numerics: &Numerics,
    capture: &[usize],
) -> KernelBatch {
    let nodes = setup.nodes;
    let dt = setup.dt;
    let h = |l: f64| l / nodes as f64;
    let mut params = vec![0.0; instances.len() * p::COUNT];
    let mut uparams = vec![0u32; instances.len() * u::COUNT];
    let mut theta_d = Vec::with_capacity(instances.len());
    for (k, (id, inst)) in instances.iter().enumerate() {
        let pl = &inst.plant;
        let hh = h(pl.l);
        let j0 = hub_inertia(pl, nodes);
        let law = AffineLaw::from(&inst.law);
        let env = &inst.envelope;
        let noise = &inst.und.noise;
        let delay = inst.und.torque_delay_s;
        let (m, phi) = if delay > 0.0 {
            let x = delay / dt;
            let m = (x + 1e-9).floor();
            let phi = (x - m).max(0.0);
            (m as u32, if phi < 1e-9 { 0.0 } else { phi })
        } else {
            (0, 0.0)
        };
        let c_cur = if m == 0 { 1.0 - phi } else { 0.0 };
        debug_assert!(
            delay == 0.0 || m + 2 <= setup.ring_slots,
            "setup not planned for this instance"
        );
        let inv_tip_mass = 1.0 / (pl.rho_m * hh);
        let steps_per_knot = ((noise.random_interval_s / dt).round() as u32).max(1);
        let row = &mut params[k * p::COUNT..(k + 1) * p::COUNT];
        row[p::DT] = dt;
        row[p::HALF_DT] = 0.5 * dt;
        row[p::H] = hh;
        row[p::INV_H2] = 1.0 / (hh * hh);
        row[p::EI2_OVER_H] = 2.0 * pl.ei / hh;
        row[p::R_HUB] = pl.r;
        row[p::L_PLUS_R] = pl.l + pl.r;
        row[p::INV_J0] = 1.0 / j0;
        row[p::INV_NODE_MASS] = 1.0 / (2.0 * pl.rho_m * hh);
        row[p::INV_TIP_MASS] = inv_tip_mass;
        row[p::THETA_D] = env.theta_d;
        row[p::RHO_INF] = env.rho_inf;
        row[p::RHO_SPAN] = env.rho_0 - env.rho_inf;
        row[p::RHO_Q] = (-env.beta * dt).exp();
        row[p::NEG_BETA_DT] = -env.beta * dt;
        row[p::K_P] = law.k_p;
        row[p::K_B] = law.k_b;
        row[p::K_RATE] = law.k_rate;
        row[p::K_I] = law.k_i;
        row[p::K_TIP] = law.k_tip;
        row[p::CLAMP_DELTA] = numerics.clamp_delta;
        row[p::SINE_AMP] = noise.sine_amp;
        row[p::SINE_CD] = (noise.sine_freq * dt).cos();
        row[p::SINE_SD] = (noise.sine_freq * dt).sin();
        row[p::SINE_W_DT] = noise.sine_freq * dt;
        row[p::RANDOM_SCALE] = noise.random_std * 3f64.sqrt();
        row[p::INV_STEPS_PER_KNOT] = 1.0 / steps_per_knot as f64;
        row[p::DELAY_PHI] = phi;
        row[p::DELAY_C_CUR] = c_cur;
        row[p::HUB_IMPLICIT] = 1.0 / (1.0 + 0.5 * dt * c_cur * law.k_rate / j0);
        row[p::TIP_IMPLICIT] = 1.0 / (1.0 + dt * law.k_tip * inv_tip_mass);
        row[p::SETTLE_TOL] = numerics.settle_tol_rad;
        row[p::TIP_BOUND] = DIVERGED_TIP_PER_L * pl.l;
        let urow = &mut uparams[k * u::COUNT..(k + 1) * u::COUNT];
        urow[u::NOISE_KEY] = noise_key(noise.seed, *id);
        urow[u::STEPS_PER_KNOT] = steps_per_knot;
        urow[u::RANDOM_ON] = (noise.random_std > 0.0) as u32;
        urow[u::DELAY_M] = m;
        urow[u::DELAY_ON] = (delay > 0.0) as u32;
        urow[u::TRAJ_SLOT] = NO_TRAJECTORY;
        theta_d.push(env.theta_d);
    }
    for (slot, &k) in capture.iter().enumerate() {
        uparams[k * u::COUNT + u::TRAJ_SLOT] = slot as u32;
    }
    KernelBatch {
        setup: *setup,
        params,
        uparams,
        theta_d,
        traj_count: capture.len(),
    }
}

impl KernelBatch {
    /// The instances `range` of this batch as a batch of their own (same step and grid), with the
    /// captured trajectories renumbered from 0; also returns, per new slot, the slot it had here.
    pub fn sub_batch(&self, range: std::ops::Range<usize>) -> (KernelBatch, Vec<usize>) {
        self.select(&range.collect::<Vec<_>>())
    }

    /// The instances at positions `rows` (in that order) as a batch of their own, as [`Self::sub_batch`].
    pub fn select(&self, rows: &[usize]) -> (KernelBatch, Vec<usize>) {
        let (pw, uw, traj_slot) = (
            self.setup.param_count(),
            self.setup.uparam_count(),
            self.setup.traj_slot_index(),
        );
        let mut params = Vec::with_capacity(rows.len() * pw);
        let mut uparams = Vec::with_capacity(rows.len() * uw);
        let mut slots = Vec::new();
        for &i in rows {
            params.extend_from_slice(&self.params[i * pw..(i + 1) * pw]);
            let mut row = self.uparams[i * uw..(i + 1) * uw].to_vec();
            if row[traj_slot] != NO_TRAJECTORY {
                slots.push(row[traj_slot] as usize);
                row[traj_slot] = (slots.len() - 1) as u32;
            }
            uparams.extend(row);
        }
        let theta_d = rows.iter().map(|&i| self.theta_d[i]).collect();
        (
            KernelBatch {
                setup: self.setup,
                params,
                uparams,
                theta_d,
                traj_count: slots.len(),
            },
            slots,
        )
    }

    /// The batch's positions grouped by modal path class (classes in order of first appearance,
    /// positions ascending); `None` and every position for the FD scheme, whose kernel decides
    /// per instance.
    pub fn path_classes(&self) -> Vec<(Option<PathClass>, Vec<usize>)> {
        if self.setup.scheme != KernelScheme::Modal {
            return vec![(None, (0..self.len()).collect())];
        }
        let (pw, uw) = (self.setup.param_count(), self.setup.uparam_count());
        let mut groups: Vec<(Option<PathClass>, Vec<usize>)> = Vec::new();
        for i in 0..self.len() {
            let class = Some(PathClass::of(
                &self.params[i * pw..(i + 1) * pw],
                &self.uparams[i * uw..(i + 1) * uw],
            ));
            match groups.iter_mut().find(|(c, _)| *c == class) {
                Some((_, rows)) => rows.push(i),
                None => groups.push((class, vec![i])),
            }
        }
        groups
    }
}
