//! `flexsweep falsify SPEC.toml --out DIR`: the worst case of fixed gains over an uncertainty box,
//! searched for, not sampled. Every generation is one kernel batch.
//!
//! ## The search (in the box normalised to [0, 1]^d)
//! 1. Generation 0: the box's 2^d vertices when they fit in half a generation (the worst case of
//!    a box is often at a vertex), the rest a Latin hypercube.
//! 2. Cross-entropy: the elite (`elite_fraction` of the restart's evaluations, worst first) gives a
//!    mean and a spread per dimension, the next generation is drawn from that normal, clamped to the
//!    box. When the spread collapses (every dimension below 0.02) the search restarts from a fresh
//!    Latin hypercube, keeping the worst case found.
//! 3. Local refinement with the last `REFINE_FRACTION` of the budget: a compass search around the
//!    worst case (+-step along each dimension, one batch per step, the step halved when nothing
//!    is worse).
//!
//! Plain Monte Carlo over the box with `mc_factor` times the budget runs beside it, in the same
//! run, as the yardstick, once per seed of `mc_seeds` (the spread of its worst case over seeds). The worst case is re-run on the truth tier (the converged reference).
//!
//! A torque delay in the box is drawn continuously, ends included: the kernel takes any delay at
//! the step it would take without one (a delay shorter than the step is blended inside it, a
//! longer one off the grid is interpolated exactly between command samples).

use crate::engine::{Backend, Precision};
use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::observe::{Observer, Silent};
use crate::output::{metrics_csv, trajectory_csv, write_atomic};
use crate::params::{Instance, Numerics};
use crate::sampling::SplitMix64;
use crate::scheme::{plan_setup, prepare_rows, BatchSetup};
use crate::sweep::keys::{self, Value};
use crate::sweep::sample::{draw, Distribution, Method};
use crate::sweep::spec::{
    build_instance, line_of, number, parse_base, parse_numerics, Ctx, SweepError,
};
use crate::truth::{simulate_truth, TruthOptions};
use std::path::{Path, PathBuf};

/// Share of the budget kept for the local refinement.
pub const REFINE_FRACTION: f64 = 0.15;
/// Spread (normalised) below which a cross-entropy restart is declared converged.
const COLLAPSED_STD: f64 = 0.02;

/// What is maximised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// max |e|/rho (a value >= 1 is a violation: the witness of a falsified envelope).
    MaxEOverRho,
    /// Largest tip deflection |w(l, t)|, m.
    TipPeak,
    /// max |tau|, N m.
    TauMax,
    /// Settling time, s.
    SettlingTime,
}

impl Objective {
    /// Every objective, in the order the README and the error message list them.
    pub const ALL: [Self; 4] = [
        Self::MaxEOverRho,
        Self::TipPeak,
        Self::TauMax,
        Self::SettlingTime,
    ];
    fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.name() == s)
    }
    /// The objective's name, as written in `[falsify] objective` (`max_e_over_rho`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::MaxEOverRho => "max_e_over_rho",
            Self::TipPeak => "tip_peak_m",
            Self::TauMax => "tau_max_nm",
            Self::SettlingTime => "settling_time_s",
        }
    }
    /// The value to maximise (a diverged run is the worst there is: +inf).
    pub fn of(self, m: &Metrics) -> f64 {
        if m.diverged {
            return f64::INFINITY;
        }
        match self {
            Self::MaxEOverRho => m.max_e_over_rho,
            Self::TipPeak => m.tip_min_m.abs().max(m.tip_max_m.abs()),
            Self::TauMax => m.tau_max_nm,
            Self::SettlingTime => m.settling_time_s,
        }
    }
}

/// One dimension of the box.
#[derive(Debug, Clone)]
pub struct BoxAxis {
    /// The swept key (`plant.l`, `und.torque_delay_s`, ...).
    pub key: String,
    /// Lower bound, in the key's units.
    pub lo: f64,
    /// Upper bound, in the key's units (> `lo`).
    pub hi: f64,
}

impl BoxAxis {
    /// The integers of a seed axis: `ceil(lo)..=floor(hi)` (a seed must stay inside the box).
    fn integer_bounds(&self) -> (f64, f64) {
        (self.lo.ceil(), self.hi.floor())
    }
}

/// A falsification file.
#[derive(Debug, Clone)]
pub struct FalsifySpec {
    /// The file read.
    pub path: PathBuf,
    /// The file's text (for error lines and the copy `falsify.toml` in the output).
    pub text: String,
    /// `[falsify] name` (default: the file name without extension).
    pub name: String,
    /// `[falsify] seed`: seeds the draws and is the instances' noise seed unless set (default 1).
    pub seed: u64,
    /// Instance-runs of the falsification (the Monte Carlo yardstick gets `mc_factor` times this).
    pub budget: usize,
    /// Candidates per generation, one kernel batch each (default 50).
    pub population: usize,
    /// Share of a restart's evaluations the next generation is fitted to (default 0.2).
    pub elite_fraction: f64,
    /// The Monte Carlo yardstick runs `mc_factor` x the falsification's instance-runs (default 10).
    pub mc_factor: usize,
    /// Independent Monte Carlo runs (seeds) of the yardstick, for its spread (default 3, at most
    /// [`MC_METHODS`]`.len()`).
    pub mc_seeds: usize,
    /// Stop as soon as a violation (objective max |e|/rho >= 1) is found.
    pub stop_at_violation: bool,
    /// What is maximised (default max |e|/rho).
    pub objective: Objective,
    /// Fixed values (gains, envelope, the rest of the plant).
    pub base: Vec<(String, Value)>,
    /// The box, one axis per `[box]` key.
    pub axes: Vec<BoxAxis>,
    /// `[numerics]`: one step and mode count for the whole box.
    pub numerics: Numerics,
    /// Re-run the worst case on the truth tier (default true).
    pub verify_truth: bool,
}

/// Keys a box may span (plant, noise, delay, rate sensor, actuator, desired angle).
const BOX_KEYS: [&str; 18] = [
    "plant.l",
    "plant.r",
    "plant.ei",
    "plant.rho_m",
    "plant.ih",
    "plant.zeta",
    "envelope.theta_d",
    "und.noise_sine_amp",
    "und.noise_sine_freq",
    "und.noise_random_std",
    "und.torque_delay_s",
    "und.rate_bias",
    "und.rate_noise_std",
    "und.noise_seed",
    "act.tau_max_nm",
    "act.tau_rate_max_nm_s",
    "act.f_max_n",
    "control.sample_period_s",
];

/// Reads a falsification file (sections `[falsify]`, `[base]`, `[box]`, `[numerics]`).
pub fn load_falsify(path: &Path) -> Result<FalsifySpec, SweepError> {
    load_falsify_sections(path, &[])
}

/// [`load_falsify`], accepting the sections `extra` too (read by the caller from `spec.text`:
/// `flexsweep margin`'s `[margin]`).
pub fn load_falsify_sections(path: &Path, extra: &[&str]) -> Result<FalsifySpec, SweepError> {
    let file = path.display().to_string();
    let text = crate::input::read_regular_to_string(path).map_err(|e| SweepError {
        file: file.clone(),
        line: None,
        key: None,
        msg: format!("cannot read: {e}"),
    })?;
    let cx = Ctx {
        file: file.clone(),
        text: &text,
    };
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| SweepError {
        file: file.clone(),
        line: e.span().map(|s| line_of(&text, s.start)),
        key: None,
        msg: format!("not valid TOML: {}", e.message()),
    })?;
    check_falsify_sections(&cx, &doc, extra)?;
    let table = |name: &str| match doc.get(name) {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t.clone()),
        Some(_) => Err(cx.err("", Some(name), format!("expected a table [{name}]"))),
    };
    let mut spec = FalsifySpec {
        path: path.to_path_buf(),
        text: text.clone(),
        name: crate::sweep::spec::printable_stem(path),
        seed: 1,
        budget: 1000,
        population: 50,
        elite_fraction: 0.2,
        mc_factor: 10,
        mc_seeds: 3,
        stop_at_violation: false,
        objective: Objective::MaxEOverRho,
        base: Vec::new(),
        axes: Vec::new(),
        numerics: Numerics::default(),
        verify_truth: true,
    };
    parse_falsify_section(&cx, &table("falsify")?, &mut spec)?;
    spec.base = parse_base(&cx, &table("base")?)?;
    // The nominal instance: the base values, for the relative bounds.
    let nominal_assign: Vec<(&str, &str, Value)> = spec
        .base
        .iter()
        .map(|(k, v)| ("base", k.as_str(), v.clone()))
        .collect();
    let nominal = build_instance(&cx, &nominal_assign, 0, spec.seed)?;
    for (k, v) in &table("box")? {
        let axis = parse_box_axis(&cx, k, v, &spec.base, &nominal)?;
        spec.axes.push(axis);
    }
    if spec.axes.is_empty() {
        return Err(cx.err(
            "box",
            None,
            "an empty box: add e.g. \"plant.l\" = { rel = 0.2 }",
        ));
    }
    spec.numerics = parse_numerics(&cx, &table("numerics")?)?;
    // The box must plan, and every vertex make a valid instance (checked now, not mid-run).
    spec.setup().map_err(|e| in_box(&cx, e, ""))?;
    for mask in 0..(1usize << spec.axes.len().min(12)) {
        let u: Vec<f64> = (0..spec.axes.len())
            .map(|i| if mask >> i & 1 == 1 { 1.0 } else { 0.0 })
            .collect();
        spec.instance(&u)
            .map_err(|e| in_box(&cx, e, "at a vertex of the box: "))?;
    }
    Ok(spec)
}

/// Refuses a section that is none of `[falsify]`, `[base]`, `[box]`, `[numerics]` and `extra`.
fn check_falsify_sections(cx: &Ctx, doc: &toml::Table, extra: &[&str]) -> Result<(), SweepError> {
    let sections: Vec<&str> = ["falsify", "base", "box", "numerics"]
        .into_iter()
        .chain(extra.iter().copied())
        .collect();
    for k in doc.keys() {
        if !sections.contains(&k.as_str()) {
            let names: Vec<String> = sections.iter().map(|s| format!("[{s}]")).collect();
            let msg = format!("unknown section; expected {}", names.join(", "));
            return Err(cx.err("", Some(k), msg));
        }
    }
    Ok(())
}

/// Parses `[falsify]` into `spec` (its defaults already there).
fn parse_falsify_section(
    cx: &Ctx,
    t: &toml::Table,
    spec: &mut FalsifySpec,
) -> Result<(), SweepError> {
    let int = |k: &str, v: &toml::Value, lo: i64, hi: i64| match v {
        toml::Value::Integer(i) if *i >= lo && *i <= hi => Ok(*i),
        _ => Err(cx.err(
            "falsify",
            Some(k),
            format!("expected an integer in {lo}..={hi}"),
        )),
    };
    for (k, v) in t {
        match k.as_str() {
            "name" => spec.name = cx.name("falsify", v)?,
            "seed" => spec.seed = int(k, v, 0, i64::MAX)? as u64,
            "budget" => spec.budget = int(k, v, 4, 10_000_000)? as usize,
            "population" => spec.population = int(k, v, 4, 100_000)? as usize,
            "mc_factor" => spec.mc_factor = int(k, v, 0, 1000)? as usize,
            "mc_seeds" => spec.mc_seeds = int(k, v, 1, MC_METHODS.len() as i64)? as usize,
            "elite_fraction" => spec.elite_fraction = number(v).filter(|x| *x > 0.0 && *x < 1.0).ok_or_else(|| cx.err("falsify", Some(k), "expected a number in (0, 1)"))?,
            "stop_at_violation" => spec.stop_at_violation = v.as_bool().ok_or_else(|| cx.err("falsify", Some(k), "expected true or false"))?,
            "objective" => {
                spec.objective = v
                    .as_str()
                    .and_then(Objective::parse)
                    .ok_or_else(|| {
                        let names: Vec<String> = Objective::ALL.iter().map(|o| format!("\"{}\"", o.name())).collect();
                        cx.err("falsify", Some(k), format!("expected {} or {}", names[..names.len() - 1].join(", "), names[names.len() - 1]))
                    })?
            }
            _ => return Err(cx.err("falsify", Some(k), "unknown key; expected name, seed, budget, population, elite_fraction, mc_factor, mc_seeds, stop_at_violation or objective")),
        }
    }
    Ok(())
}

/// One axis of `[box]`: key `k` over `[lo, hi]` or `{ rel = r }` about its value in `nominal`
/// (the instance of `base`); a range may not replace a `base` value.
fn parse_box_axis(
    cx: &Ctx,
    k: &str,
    v: &toml::Value,
    base: &[(String, Value)],
    nominal: &Instance,
) -> Result<BoxAxis, SweepError> {
    if !BOX_KEYS.contains(&k) {
        return Err(cx.err(
            "box",
            Some(k),
            format!("expected one of {}", BOX_KEYS.join(", ")),
        ));
    }
    let relative = matches!(v, toml::Value::Table(_));
    if !relative && base.iter().any(|(b, _)| b == k) {
        return Err(cx.err(
            "box",
            Some(k),
            "already set in [base]: a range [lo, hi] replaces it; remove one, or use { rel = r } (+-r around the base value)",
        ));
    }
    let bad = || {
        cx.err(
            "box",
            Some(k),
            "expected [lo, hi] with lo < hi, or { rel = r } (+-r around the base value, 0 < r < 1)",
        )
    };
    let (lo, hi) = match v {
        toml::Value::Array(a) if a.len() == 2 => (
            number(&a[0]).ok_or_else(bad)?,
            number(&a[1]).ok_or_else(bad)?,
        ),
        toml::Value::Table(t) if t.len() == 1 && t.contains_key("rel") => {
            let r = number(&t["rel"])
                .filter(|r| *r > 0.0 && *r < 1.0)
                .ok_or_else(bad)?;
            let c = keys::get(nominal, k).ok_or_else(bad)?;
            (c * (1.0 - r), c * (1.0 + r))
        }
        _ => return Err(bad()),
    };
    if !(lo < hi && lo.is_finite() && hi.is_finite()) {
        return Err(bad());
    }
    let axis = BoxAxis {
        key: k.to_string(),
        lo,
        hi,
    };
    if k == "und.noise_seed" {
        let (first, last) = axis.integer_bounds();
        if first > last {
            return Err(cx.err(
                "box",
                Some(k),
                format!("[{lo}, {hi}] holds no integer seed"),
            ));
        }
    }
    Ok(axis)
}

/// An error of the box's instances as a file error: one that already names its place in the
/// file keeps it (`what` goes before its message), any other is placed at `[box]`.
fn in_box(cx: &Ctx, e: Error, what: &str) -> SweepError {
    match e {
        Error::Input(mut inner) => {
            inner.msg = format!("{what}{}", inner.msg);
            inner
        }
        other => cx.err("box", None, format!("{what}{other}")),
    }
}

impl FalsifySpec {
    /// The box point at normalised `u` (a seed an integer inside the box, every other key as drawn).
    pub fn point(&self, u: &[f64]) -> Vec<f64> {
        self.axes
            .iter()
            .zip(u)
            .map(|(a, &x)| {
                let v = a.lo + (a.hi - a.lo) * x.clamp(0.0, 1.0);
                match a.key.as_str() {
                    // The nearest multiple of dt inside the box (the one below it when none is).
                    "und.noise_seed" => {
                        let (first, last) = a.integer_bounds();
                        v.floor().clamp(first, last)
                    }
                    _ => v,
                }
            })
            .collect()
    }

    /// The instance at normalised `u`.
    pub fn instance(&self, u: &[f64]) -> Result<Instance> {
        let cx = Ctx {
            file: self.path.display().to_string(),
            text: &self.text,
        };
        let p = self.point(u);
        let mut assign: Vec<(&str, &str, Value)> = self
            .base
            .iter()
            .map(|(k, v)| ("base", k.as_str(), v.clone()))
            .collect();
        for (a, x) in self.axes.iter().zip(&p) {
            let v = if a.key == "und.noise_seed" {
                Value::Integer(*x as i64)
            } else {
                Value::Number(*x)
            };
            assign.push(("box", &a.key, v));
        }
        Ok(build_instance(&cx, &assign, 0, self.seed)?)
    }

    /// One step and mode count for the whole box, planned over its vertices (the stiffest plant)
    /// at the box's upper delay: a fixed step for every evaluation, which any delay of the box
    /// runs at (the step does not depend on the delay).
    pub fn setup(&self) -> Result<BatchSetup> {
        let cx = Ctx {
            file: self.path.display().to_string(),
            text: &self.text,
        };
        let d = self.axes.len().min(12);
        let mut insts = Vec::new();
        for mask in 0..(1usize << d) {
            let mut assign: Vec<(&str, &str, Value)> = self
                .base
                .iter()
                .map(|(k, v)| ("base", k.as_str(), v.clone()))
                .collect();
            for (i, a) in self.axes.iter().enumerate() {
                let mut x = if mask >> i & 1 == 1 { a.hi } else { a.lo };
                if a.key == "und.noise_seed" {
                    let (first, last) = a.integer_bounds();
                    let seed = if mask >> i & 1 == 1 { last } else { first };
                    assign.push(("box", &a.key, Value::Integer(seed as i64)));
                    continue;
                }
                // Plan with the longest delay only (the slot count of the command ring grows with it).
                if a.key == "und.torque_delay_s" {
                    x = a.hi;
                }
                assign.push(("box", &a.key, Value::Number(x)));
            }
            insts.push(build_instance(&cx, &assign, 0, self.seed)?);
        }
        Ok(plan_setup(&insts, &self.numerics)?)
    }

    /// Refuses, before anything runs, a falsification of `setup`'s steps whose instance-runs
    /// (`budget` x (1 + `mc_factor` x `mc_seeds`)) exceed [`crate::workload::MAX_INSTANCE_STEPS`], or whose
    /// evaluations (every one kept, and written to `evaluations.csv`) this machine cannot hold.
    pub fn refuse_beyond_limits(&self, setup: &BatchSetup) -> Result<()> {
        let per_run = 1 + self.mc_factor as u128 * self.mc_seeds as u128;
        let runs = self.budget as u128 * per_run;
        let steps = setup.steps as u64;
        let most = crate::workload::max_runs(steps) / per_run;
        crate::workload::refuse_beyond_workload(
            &format!(
                "`[falsify] budget` (--budget) {} with `mc_factor` {} x `mc_seeds` {}",
                self.budget, self.mc_factor, self.mc_seeds
            ),
            runs,
            steps,
            &format!("lower the budget to at most {most}, or mc_factor or mc_seeds, or `[numerics] horizon_s`"),
        )?;
        // Each evaluation: its record, its two points, and its row of evaluations.csv.
        let d = self.axes.len() as u64;
        let per_eval = std::mem::size_of::<Evaluation>() as u64
            + 2 * 8 * d
            + 24 * (d + 2 + Metrics::HEADER.len() as u64);
        crate::memory::refuse_beyond_memory(
            &format!(
                "`[falsify] budget` {} x (1 + `mc_factor` {} x `mc_seeds` {}) =",
                self.budget, self.mc_factor, self.mc_seeds
            ),
            usize::try_from(runs).unwrap_or(usize::MAX),
            per_eval,
        )
    }
}

/// `Evaluation::method` of each Monte Carlo seed's draws: `monte_carlo` for the first (the
/// yardstick of the report and the figure), `monte_carlo_2`, ... for the others.
pub const MC_METHODS: [&str; 10] = [
    "monte_carlo",
    "monte_carlo_2",
    "monte_carlo_3",
    "monte_carlo_4",
    "monte_carlo_5",
    "monte_carlo_6",
    "monte_carlo_7",
    "monte_carlo_8",
    "monte_carlo_9",
    "monte_carlo_10",
];

/// One evaluated point.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `falsify`, or a Monte Carlo seed's [`MC_METHODS`] name.
    pub method: &'static str,
    /// 1-based instance-run count of its method when it was evaluated.
    pub run: usize,
    /// The point normalised to the box, [0, 1] per axis.
    pub u: Vec<f64>,
    /// The point in the axes' units, one value per axis.
    pub point: Vec<f64>,
    /// The objective's value there (+inf for a diverged run).
    pub objective: f64,
    /// The kernel run's metrics.
    pub metrics: Metrics,
}

/// What a falsification found.
pub struct FalsifyReport {
    /// Every evaluated point, the falsification's first, then Monte Carlo's, in run order.
    pub evaluations: Vec<Evaluation>,
    /// Index (in `evaluations`) of the worst case of the falsification and of Monte Carlo.
    pub worst: usize,
    /// Index of Monte Carlo's worst case (none when `mc_factor` is 0).
    pub worst_mc: Option<usize>,
    /// Instance-runs the falsification made (at most the budget).
    pub falsify_runs: usize,
    /// Instance-runs of the Monte Carlo yardstick, per seed.
    pub mc_runs: usize,
    /// The witness on the truth tier.
    pub truth: Option<Metrics>,
    /// The step and mode count every evaluation ran on.
    pub setup: BatchSetup,
}

struct Evaluator<'a> {
    spec: &'a FalsifySpec,
    be: &'a Backend,
    precision: Precision,
    setup: BatchSetup,
    obs: &'a dyn Observer,
}

impl Evaluator<'_> {
    fn run(&self, us: &[Vec<f64>]) -> Result<Vec<(Vec<f64>, Metrics)>> {
        let rows: Vec<(u32, Instance)> = us
            .iter()
            .map(|u| self.spec.instance(u).map(|i| (0, i)))
            .collect::<Result<_, _>>()?;
        let batch = prepare_rows(&rows, &self.setup, &self.spec.numerics, &[]);
        let r = self
            .be
            .run_observed(&batch, self.precision, &|_| {}, self.obs)?;
        Ok(us
            .iter()
            .map(|u| self.spec.point(u))
            .zip(r.metrics)
            .collect())
    }
}

/// Runs the box points at normalised `us` (each in [0, 1]^d) on `setup`'s grid, in one batch:
/// their points in the axes' units and their metrics, in order.
pub fn evaluate(
    spec: &FalsifySpec,
    be: &Backend,
    precision: Precision,
    setup: &BatchSetup,
    us: &[Vec<f64>],
    obs: &dyn Observer,
) -> Result<Vec<(Vec<f64>, Metrics)>> {
    let ev = Evaluator {
        spec,
        be,
        precision,
        setup: *setup,
        obs,
    };
    ev.run(us)
}

fn lhs(d: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    draw(
        &vec![Distribution::Uniform { min: 0.0, max: 1.0 }; d],
        n,
        Method::LatinHypercube,
        seed,
    )
}

/// Runs the falsification and its Monte Carlo yardstick; writes nothing, reports nothing.
pub fn run_falsify(
    spec: &FalsifySpec,
    be: &Backend,
    precision: Precision,
) -> Result<FalsifyReport> {
    run_falsify_observed(spec, be, precision, &Silent)
}

/// [`run_falsify`], with warnings of the backend (a GPU batch retried) told to `obs`.
pub fn run_falsify_observed(
    spec: &FalsifySpec,
    be: &Backend,
    precision: Precision,
    obs: &dyn Observer,
) -> Result<FalsifyReport> {
    let obj = spec.objective;
    let stop = |v: f64| spec.stop_at_violation && obj == Objective::MaxEOverRho && v >= 1.0;
    run_falsify_warm(spec, be, precision, obs, &[], &stop)
}

/// [`run_falsify_observed`] warm-started: the normalised points `start` (witnesses found before,
/// each in [0, 1]^d) lead generation 0, and the search stops after the batch in which `stop`
/// holds for an objective value (`flexsweep margin`: a violation of its condition).
pub fn run_falsify_warm(
    spec: &FalsifySpec,
    be: &Backend,
    precision: Precision,
    obs: &dyn Observer,
    start: &[Vec<f64>],
    stop: &dyn Fn(f64) -> bool,
) -> Result<FalsifyReport> {
    let setup = spec.setup()?;
    spec.refuse_beyond_limits(&setup)?;
    let ev = Evaluator {
        spec,
        be,
        precision,
        setup,
        obs,
    };
    let d = spec.axes.len();
    let mut fs = Falsification {
        evals: Vec::new(),
        runs: 0,
        stop,
    };
    let refine_budget = ((spec.budget as f64 * REFINE_FRACTION) as usize)
        .max(2 * d)
        .min(spec.budget / 2);
    let search_budget = spec.budget - refine_budget;
    cross_entropy(&ev, &mut fs, start, search_budget)?;
    compass_refine(&ev, &mut fs)?;
    let falsify_runs = fs.runs;
    let mut evals = fs.evals;
    let worst = worst_of(&evals, "falsify")
        .ok_or_else(|| Error::Invalid("the falsification evaluated nothing".into()))?;
    let mc_runs = monte_carlo(&ev, &mut evals, spec.mc_factor * falsify_runs)?;
    let worst_mc = worst_of(&evals, "monte_carlo");

    // The witness on the truth tier.
    let inst = spec.instance(&evals[worst].u)?;
    let truth = if spec.verify_truth {
        simulate_truth(&inst, &spec.numerics, &TruthOptions::default(), 0)
            .ok()
            .map(|r| r.metrics)
    } else {
        None
    };
    Ok(FalsifyReport {
        evaluations: evals,
        worst,
        worst_mc,
        falsify_runs,
        mc_runs,
        truth,
        setup: ev.setup,
    })
}

/// The falsification's evaluations so far, its instance-runs, and when it stops.
struct Falsification<'a> {
    /// Every evaluation, in order.
    evals: Vec<Evaluation>,
    /// The falsification's instance-runs so far.
    runs: usize,
    /// Stops the search after a batch with an objective value for which this holds.
    stop: &'a dyn Fn(f64) -> bool,
}

impl Falsification<'_> {
    /// Whether a falsification evaluation met the stop condition.
    fn violated(&self) -> bool {
        self.evals
            .iter()
            .any(|e| e.method == "falsify" && (self.stop)(e.objective))
    }

    /// Records the falsification's evaluations of the points `us` (results `res`, in order).
    fn push(&mut self, obj: Objective, us: &[Vec<f64>], res: Vec<(Vec<f64>, Metrics)>) {
        for (u, (point, m)) in us.iter().zip(res) {
            self.runs += 1;
            self.evals.push(Evaluation {
                method: "falsify",
                run: self.runs,
                u: u.clone(),
                point,
                objective: obj.of(&m),
                metrics: m,
            });
        }
    }
}

/// The index of the worst (largest objective; ties: the earliest) evaluation of `method`.
fn worst_of(evals: &[Evaluation], method: &str) -> Option<usize> {
    (0..evals.len())
        .filter(|&i| evals[i].method == method)
        .max_by(|&a, &b| {
            evals[a]
                .objective
                .total_cmp(&evals[b].objective)
                .then(b.cmp(&a))
        })
}

/// Generation 0 (the `start` points, the vertices when they fit, a Latin hypercube), then
/// cross-entropy with restarts, until `search_budget` instance-runs or the stop condition.
fn cross_entropy(
    ev: &Evaluator,
    fs: &mut Falsification,
    start: &[Vec<f64>],
    search_budget: usize,
) -> Result<()> {
    let spec = ev.spec;
    let d = spec.axes.len();
    // 1. Generation 0: vertices (when they fit) and a Latin hypercube.
    let mut restart = 0u64;
    let mut gen: Vec<Vec<f64>> = start.iter().take(spec.population).cloned().collect();
    if d <= 12 && (1usize << d) * 2 <= spec.population {
        for mask in 0..(1usize << d) {
            gen.push(
                (0..d)
                    .map(|i| if mask >> i & 1 == 1 { 1.0 } else { 0.0 })
                    .collect(),
            );
        }
    }
    gen.truncate(spec.population);
    gen.extend(lhs(d, spec.population - gen.len(), spec.seed));
    let mut restart_start = 0usize;
    let elite_n = ((spec.population as f64 * spec.elite_fraction).ceil() as usize).max(2);
    let mut rng_gen = 0u64;
    // 2. Cross-entropy with restarts.
    while fs.runs < search_budget && !fs.violated() {
        gen.truncate(search_budget - fs.runs);
        let res = ev.run(&gen)?;
        fs.push(spec.objective, &gen, res);
        let mut mine: Vec<&Evaluation> = fs.evals[restart_start..].iter().collect();
        mine.sort_by(|a, b| b.objective.total_cmp(&a.objective));
        let elite: Vec<&Evaluation> = mine.into_iter().take(elite_n).collect();
        let mean: Vec<f64> = (0..d)
            .map(|k| elite.iter().map(|e| e.u[k]).sum::<f64>() / elite.len() as f64)
            .collect();
        let std: Vec<f64> = (0..d)
            .map(|k| {
                (elite
                    .iter()
                    .map(|e| (e.u[k] - mean[k]).powi(2))
                    .sum::<f64>()
                    / elite.len() as f64)
                    .sqrt()
            })
            .collect();
        rng_gen += 1;
        if std.iter().all(|s| *s < COLLAPSED_STD) {
            restart += 1;
            restart_start = fs.evals.len();
            gen = lhs(d, spec.population, spec.seed.wrapping_add(7919 * restart));
        } else {
            let dists: Vec<Distribution> = mean
                .iter()
                .zip(&std)
                .map(|(m, s)| Distribution::Normal {
                    mean: *m,
                    std: s.max(COLLAPSED_STD),
                })
                .collect();
            gen = draw(
                &dists,
                spec.population,
                Method::MonteCarlo,
                spec.seed.wrapping_add(1000 * rng_gen),
            )
            .into_iter()
            .map(|u| u.into_iter().map(|x| x.clamp(0.0, 1.0)).collect())
            .collect();
        }
    }
    Ok(())
}

/// Compass search around the worst case (the falsification's third stage): steps of 0.1 on each
/// axis, halved when nothing improves, within the budget and until the stop condition.
fn compass_refine(ev: &Evaluator, fs: &mut Falsification) -> Result<()> {
    let spec = ev.spec;
    let d = spec.axes.len();
    let mut step = 0.1;
    while fs.runs + 2 * d <= spec.budget && step > 1e-3 && !fs.violated() {
        let Some(w) = worst_of(&fs.evals, "falsify") else {
            break;
        };
        let (center, best) = (fs.evals[w].u.clone(), fs.evals[w].objective);
        let mut trial = Vec::new();
        for k in 0..d {
            for s in [-step, step] {
                let mut u = center.clone();
                u[k] = (u[k] + s).clamp(0.0, 1.0);
                if u != center {
                    trial.push(u);
                }
            }
        }
        if trial.is_empty() {
            break;
        }
        let res = ev.run(&trial)?;
        fs.push(spec.objective, &trial, res);
        let improved = fs.evals[fs.evals.len() - trial.len()..]
            .iter()
            .any(|e| e.objective > best);
        if !improved {
            step /= 2.0;
        }
    }
    Ok(())
}

/// Monte Carlo with `mc_total` instance-runs, uniform over the box, in batches; once per seed
/// (the first seed's draws are those of a single-seed run). Returns the runs of one seed.
fn monte_carlo(ev: &Evaluator, evals: &mut Vec<Evaluation>, mc_total: usize) -> Result<usize> {
    let spec = ev.spec;
    let d = spec.axes.len();
    let mut mc_runs = 0usize;
    for (k, method) in MC_METHODS.iter().enumerate().take(spec.mc_seeds) {
        let mut rng = SplitMix64::new(spec.seed ^ 0x5851_f42d_4c95_7f2d ^ ((k as u64) << 40));
        mc_runs = 0;
        while mc_runs < mc_total {
            let n = (mc_total - mc_runs).min(4096);
            let us: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..d).map(|_| rng.uniform(0.0, 1.0)).collect())
                .collect();
            let res = ev.run(&us)?;
            for (u, (point, m)) in us.into_iter().zip(res) {
                mc_runs += 1;
                evals.push(Evaluation {
                    method,
                    run: mc_runs,
                    u,
                    point,
                    objective: spec.objective.of(&m),
                    metrics: m,
                });
            }
        }
    }
    Ok(mc_runs)
}

/// Runs the falsification and writes `DIR/falsify.md`, `DIR/worst.toml`, `DIR/evaluations.csv`,
/// `DIR/witness/` (the worst case on the truth tier: trajectory, metrics, figure) and
/// `DIR/figures/convergence.png` (worst objective against instance-runs, both methods).
pub fn falsify_to(
    spec: &FalsifySpec,
    out: &Path,
    backend: &str,
    precision: Precision,
    overwrite: bool,
    obs: &dyn Observer,
) -> Result<FalsifyReport> {
    // Refused before the output folder is claimed or anything runs.
    spec.refuse_beyond_limits(&spec.setup()?)?;
    let _claim = crate::output::claim_out_dir(out, "falsify", overwrite)?;
    let start = std::time::Instant::now();
    let be = Backend::open_for(backend, precision, false, obs)?;
    let r = run_falsify_observed(spec, &be, precision, obs)?;

    let p = out.join("evaluations.csv");
    write_atomic(&p, &evaluations_csv(spec, &r, &p)?).map_err(Error::io("write", &p))?;
    let wst = &r.evaluations[r.worst];
    let p = out.join("worst.toml");
    write_atomic(&p, worst_toml(spec, &r)?.as_bytes()).map_err(Error::io("write", &p))?;
    // The witness on the truth tier, with its figure.
    write_truth_witness(spec, &spec.instance(&wst.u)?, &out.join("witness"))?;
    // The convergence figure.
    draw_convergence(spec, out, &r)?;
    let s = falsify_md(spec, &r, &be, start.elapsed().as_secs_f64());
    let p = out.join("falsify.md");
    write_atomic(&p, s.as_bytes()).map_err(Error::io("write", &p))?;
    write_atomic(&out.join("falsify.toml"), spec.text.as_bytes())
        .map_err(Error::io("write", out))?;
    Ok(r)
}

/// evaluations.csv: every evaluation of both methods (method, run, point, objective, metrics);
/// `p` names the file in an error.
fn evaluations_csv(spec: &FalsifySpec, r: &FalsifyReport, p: &Path) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head: Vec<String> = vec!["method".into(), "run".into()];
    head.extend(spec.axes.iter().map(|a| a.key.clone()));
    head.push(format!("objective_{}", spec.objective.name()));
    head.extend(Metrics::HEADER.iter().map(|s| s.to_string()));
    w.write_record(&head).map_err(Error::CsvText)?;
    for e in &r.evaluations {
        let mut row = vec![e.method.to_string(), e.run.to_string()];
        row.extend(e.point.iter().map(|x| format!("{x}")));
        row.push(format!("{}", e.objective));
        row.extend(e.metrics.fields());
        w.write_record(&row).map_err(Error::CsvText)?;
    }
    w.into_inner()
        .map_err(|e| Error::io("write", p)(e.into_error()))
}

/// worst.toml: the witness as a sweep file.
fn worst_toml(spec: &FalsifySpec, r: &FalsifyReport) -> Result<String> {
    let wst = &r.evaluations[r.worst];
    witness_toml(
        spec,
        &r.setup,
        &wst.point,
        &format!(
            "The worst case `flexsweep falsify {}` found: {} = {}.",
            spec.path
                .file_name()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_default(),
            spec.objective.name(),
            crate::sweep::summary::plain(wst.objective)
        ),
        "worst",
    )
}

/// An objective's value in falsify.md: plain, or "diverged" when infinite.
fn fmt_objective(v: f64) -> String {
    if v.is_infinite() {
        "diverged".to_string()
    } else {
        crate::sweep::summary::plain(v)
    }
}

/// falsify.md's margin after a max |e|/ρ value (` (margin 1 - max |e|/ρ = ...)`), empty for
/// other objectives.
fn margin_md(obj: Objective, v: f64) -> String {
    if obj == Objective::MaxEOverRho {
        format!(" (margin 1 - max |e|/ρ = {})", fmt_objective(1.0 - v))
    } else {
        String::new()
    }
}

/// falsify.md: what was maximised, the worst cases of both methods, the comparison with Monte
/// Carlo, the vertices and the truth tier's verdict; `wall` seconds so far.
fn falsify_md(spec: &FalsifySpec, r: &FalsifyReport, be: &Backend, wall: f64) -> String {
    let plain = crate::sweep::summary::plain;
    let obj = spec.objective;
    let fmt_obj = fmt_objective;
    let wst = &r.evaluations[r.worst];
    let mut s = format!("# Falsification `{}`\n\n", spec.name);
    s.push_str(&format!("Maximised: `{}` over the box below; {} instance-runs of falsification (cross-entropy from the box's vertices and a Latin hypercube, restarts, compass refinement), and plain Monte Carlo with {} instance-runs ({}x) beside it in the same run; {}; step {} s x {} steps, {}. Wall time {:.1} s.\n\n", obj.name(), r.falsify_runs, r.mc_runs, spec.mc_factor, be.describe(), plain(r.setup.dt), r.setup.steps, r.setup.describe(), wall));
    s.push_str(&worst_case_table(spec, r));
    s.push_str(&format!(
        "**Worst case found**: {} = {}{}, after {} of {} instance-runs.\n\n",
        obj.name(),
        fmt_obj(wst.objective),
        margin_md(obj, wst.objective),
        wst.run,
        r.falsify_runs
    ));
    s.push_str(&monte_carlo_md(spec, r));
    s.push_str(&vertices_md(spec, r, &fmt_obj));
    match &r.truth {
        Some(m) => {
            let tv = obj.of(m);
            let left = |v: f64| v >= 1.0;
            let agree = obj != Objective::MaxEOverRho || left(tv) == left(wst.objective);
            s.push_str(&format!(
                "**On the truth tier** (Hermite FEM + error-controlled RK4, the converged reference): {} = {}{}; the kernel's value was {} ({}). Trajectory and figure: `witness/`.\n\n",
                obj.name(),
                fmt_obj(tv),
                margin_md(obj, tv),
                fmt_obj(wst.objective),
                if agree { "the verdict is confirmed" } else { "the verdicts differ" }
            ));
        }
        None => s.push_str("The truth tier could not run the witness.\n\n"),
    }
    s.push_str("![worst objective against instance-runs](figures/convergence.png)\n\nFiles: `worst.toml` (a sweep file reproducing the witness), `evaluations.csv` (every evaluation of both methods), `witness/` (the witness on the truth tier).\n");
    s
}

/// falsify.md's table: each parameter's box and its value at both methods' worst cases, then
/// their objectives and when they were found.
fn worst_case_table(spec: &FalsifySpec, r: &FalsifyReport) -> String {
    let plain = crate::sweep::summary::plain;
    let fmt_obj = fmt_objective;
    let wst = &r.evaluations[r.worst];
    let mut s = String::from("| parameter | box | worst case (falsification) | worst case (Monte Carlo) |\n|---|---|---:|---:|\n");
    for (i, a) in spec.axes.iter().enumerate() {
        let mc = r
            .worst_mc
            .map(|j| plain(r.evaluations[j].point[i]))
            .unwrap_or_else(|| "-".into());
        s.push_str(&format!(
            "| `{}` | [{}, {}] | {} | {} |\n",
            a.key,
            plain(a.lo),
            plain(a.hi),
            plain(wst.point[i]),
            mc
        ));
    }
    s.push_str(&format!(
        "| **{}** | | **{}** | {} |\n",
        spec.objective.name(),
        fmt_obj(wst.objective),
        r.worst_mc
            .map(|j| fmt_obj(r.evaluations[j].objective))
            .unwrap_or_else(|| "-".into())
    ));
    s.push_str(&format!(
        "| found after (instance-runs) | | {} | {} |\n\n",
        wst.run,
        r.worst_mc
            .map(|j| r.evaluations[j].run.to_string())
            .unwrap_or_else(|| "-".into())
    ));
    s
}

/// falsify.md's comparison with Monte Carlo: at the same budget (its first draws), then with
/// its whole budget and the spread of its worst.
fn monte_carlo_md(spec: &FalsifySpec, r: &FalsifyReport) -> String {
    let (obj, fmt_obj) = (spec.objective, fmt_objective);
    let wst = &r.evaluations[r.worst];
    let mut s = String::new();
    // Monte Carlo at the same budget: its first `falsify_runs` draws.
    let mc_same = r
        .evaluations
        .iter()
        .filter(|e| e.method == "monte_carlo" && e.run <= r.falsify_runs)
        .map(|e| e.objective)
        .fold(f64::NEG_INFINITY, f64::max);
    if mc_same.is_finite() || mc_same == f64::INFINITY {
        s.push_str(&format!("**Against Monte Carlo at the same budget** ({} instance-runs, its first draws): worst {}{}.\n\n", r.falsify_runs, fmt_obj(mc_same), margin_md(obj, mc_same)));
    }
    if let Some(j) = r.worst_mc {
        let mc = r.evaluations[j].objective;
        let verdict = if wst.objective > mc {
            "worse than"
        } else if wst.objective == mc {
            "as bad as"
        } else {
            "not as bad as"
        };
        s.push_str(&format!("**Against Monte Carlo**: with {} instance-runs ({}x the budget), Monte Carlo's worst is {}{}: the falsification's witness is {verdict} it.\n\n", r.mc_runs, spec.mc_factor, fmt_obj(mc), margin_md(obj, mc)));
        s.push_str(&mc_spread_md(spec, r, &fmt_obj));
    }
    s
}

/// falsify.md's paragraph on the box's vertices: how many the falsification evaluated, and the
/// worst of them.
fn vertices_md(spec: &FalsifySpec, r: &FalsifyReport, fmt: &dyn Fn(f64) -> String) -> String {
    let d = spec.axes.len();
    let is_vertex = |e: &&Evaluation| e.u.iter().all(|x| *x == 0.0 || *x == 1.0);
    let vertices: Vec<&Evaluation> = r
        .evaluations
        .iter()
        .filter(|e| e.method == "falsify")
        .filter(is_vertex)
        .collect();
    let mut seen: Vec<&Vec<f64>> = vertices.iter().map(|e| &e.u).collect();
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    seen.dedup();
    let total = if d < 64 {
        format!("{}", 1u64 << d)
    } else {
        "2^d".into()
    };
    let how = if d <= 12 && (1usize << d) * 2 <= spec.population {
        "all of them in generation 0".to_string()
    } else {
        format!(
            "those the search reached: generation 0 holds the vertices only when they fit in half a generation, `population` >= {}",
            (1u128 << d.min(100)) * 2
        )
    };
    let mut s = format!(
        "**Vertices of the box**: {} of its 2^{d} = {total} vertices evaluated, {how}",
        seen.len()
    );
    if let Some(w) = vertices
        .iter()
        .max_by(|a, b| a.objective.total_cmp(&b.objective))
    {
        let at: Vec<String> = spec
            .axes
            .iter()
            .zip(&w.point)
            .map(|(a, x)| format!("{} = {}", a.key, crate::sweep::summary::plain(*x)))
            .collect();
        s.push_str(&format!(
            "; the worst of them: {} = {} at {}",
            spec.objective.name(),
            fmt(w.objective),
            at.join(", ")
        ));
    }
    s.push_str(".\n\n");
    s
}

/// falsify.md's table of Monte Carlo's worst case over its seeds, at the falsification's budget
/// (each seed's first draws) and at `mc_factor` times it.
fn mc_spread_md(spec: &FalsifySpec, r: &FalsifyReport, fmt: &dyn Fn(f64) -> String) -> String {
    let seeds = &MC_METHODS[..spec.mc_seeds];
    let worst = |m: &str, runs: usize| {
        r.evaluations
            .iter()
            .filter(|e| e.method == m && e.run <= runs)
            .map(|e| e.objective)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut s = format!(
        "**Monte Carlo over {} seeds** (the falsification's worst: {} after {} instance-runs):\n\n| Monte Carlo budget | instance-runs per seed | worst per seed | min | max | seeds with a violation |\n|---|---:|---|---:|---:|---:|\n",
        seeds.len(),
        fmt(r.evaluations[r.worst].objective),
        r.falsify_runs
    );
    for (what, runs) in [
        ("the same as the falsification", r.falsify_runs),
        (&*format!("{}x", spec.mc_factor), r.mc_runs),
    ] {
        let w: Vec<f64> = seeds.iter().map(|m| worst(m, runs)).collect();
        let violated = if spec.objective == Objective::MaxEOverRho {
            w.iter().filter(|v| **v >= 1.0).count().to_string()
        } else {
            "-".into()
        };
        s.push_str(&format!(
            "| {what} | {runs} | {} | {} | {} | {violated} |\n",
            w.iter().map(|v| fmt(*v)).collect::<Vec<_>>().join(", "),
            fmt(w.iter().copied().fold(f64::INFINITY, f64::min)),
            fmt(w.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        ));
    }
    s.push('\n');
    s
}

/// Re-runs `inst` (a point of `spec`'s box) on the truth tier into `dir`: `trajectory.csv`,
/// `metrics.csv` (with the tier and the instance's parameters) and its figure under `plots/`.
/// Returns its metrics; none when the truth tier cannot run it (nothing is written then).
pub fn write_truth_witness(
    spec: &FalsifySpec,
    inst: &Instance,
    dir: &Path,
) -> Result<Option<Metrics>> {
    std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
    let Ok(run) = simulate_truth(inst, &spec.numerics, &TruthOptions::default(), 0) else {
        return Ok(None);
    };
    let mut ctx: Vec<(&str, String)> = vec![
        ("tier", "truth".into()),
        ("backend", "cpu".into()),
        ("precision", Precision::F64.name().into()),
        ("elements", run.elements.to_string()),
        ("dt_s", format!("{:e}", run.dt)),
    ];
    ctx.extend(keys::column_names().into_iter().zip(keys::columns(inst)));
    write_atomic(
        &dir.join("trajectory.csv"),
        &trajectory_csv(&run.trajectory),
    )
    .map_err(Error::io("write", dir))?;
    write_atomic(&dir.join("metrics.csv"), &metrics_csv(&run.metrics, &ctx))
        .map_err(Error::io("write", dir))?;
    crate::plot::results::plot_results(&crate::plot::results::PlotOptions {
        dir: dir.to_path_buf(),
        out: Some(dir.join("plots")),
        metric: "max_e_over_rho".into(),
        max_trajectories: 1,
    })?;
    Ok(Some(run.metrics))
}

/// A box point as a sweep file that reproduces it: `[sweep]` (named `{spec.name}_{suffix}`), the
/// base values with the point's, and `setup`'s step and mode count (so it runs on the grid the
/// point was evaluated on), under the comment line `what` and how to run it.
pub fn witness_toml(
    spec: &FalsifySpec,
    setup: &BatchSetup,
    point: &[f64],
    what: &str,
    suffix: &str,
) -> Result<String> {
    let mut sweep = toml::Table::new();
    sweep.insert(
        "name".into(),
        toml::Value::String(format!("{}_{suffix}", spec.name)),
    );
    sweep.insert("seed".into(), toml::Value::Integer(spec.seed as i64));
    let mut base = toml::Table::new();
    for (k, v) in &spec.base {
        base.insert(k.clone(), v.to_toml());
    }
    for (a, x) in spec.axes.iter().zip(point) {
        base.insert(
            a.key.clone(),
            if a.key == "und.noise_seed" {
                toml::Value::Integer(*x as i64)
            } else {
                toml::Value::Float(*x)
            },
        );
    }
    let mut numerics = toml::Table::new();
    numerics.insert(
        "horizon_s".into(),
        toml::Value::Float(spec.numerics.horizon_s),
    );
    numerics.insert("dt".into(), toml::Value::Float(setup.dt));
    numerics.insert(
        "scheme".into(),
        toml::Value::String(setup.scheme.name().into()),
    );
    if setup.scheme == crate::params::KernelScheme::Modal {
        numerics.insert("modes".into(), toml::Value::Integer(setup.slots as i64 - 1));
    }
    let doc = toml::Table::from_iter([
        ("sweep".to_string(), toml::Value::Table(sweep)),
        ("base".into(), toml::Value::Table(base)),
        ("numerics".into(), toml::Value::Table(numerics)),
    ]);
    Ok(format!(
        "# {what}\n# A sweep file that reproduces it: `flexsweep run {suffix}.toml --out DIR` (instance 0).\n{}",
        toml::to_string(&doc).map_err(|e| Error::Invalid(format!("{suffix}.toml: {e}")))?
    ))
}

fn draw_convergence(spec: &FalsifySpec, out: &Path, r: &FalsifyReport) -> Result<()> {
    use crate::plot::line::{LineChart, Series};
    use crate::plot::{color, BrokenChart, Figure, Panel};
    // The running worst of a method against its instance-runs; a diverged run (+inf) is kept:
    // the curve then steps onto the chart's `diverged` row.
    let curve = |method: &str| -> Vec<(f64, f64)> {
        let mut best = f64::NEG_INFINITY;
        let mut pts = Vec::new();
        for e in r.evaluations.iter().filter(|e| e.method == method) {
            let v = e.objective;
            if v > best {
                if best.is_finite() {
                    pts.push(((e.run as f64).log10(), best));
                }
                best = v;
                pts.push(((e.run as f64).log10(), best));
            }
        }
        if let (Some(last), Some(e)) = (
            pts.last().copied(),
            r.evaluations.iter().rfind(|e| e.method == method),
        ) {
            pts.push(((e.run as f64).log10(), last.1));
        }
        pts
    };
    let title = format!(
        "Worst {} found against instance-runs",
        spec.objective.name()
    );
    let mut series = vec![
        Series::line("falsification", curve("falsify"), color::RED),
        Series::line(
            &format!("Monte Carlo ({}x budget)", spec.mc_factor),
            curve("monte_carlo"),
            color::BLUE,
        ),
    ];
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    if spec.objective == Objective::MaxEOverRho && x0 < x1 {
        series.push(Series::dashed(
            "|e| = ρ (violation)",
            vec![(x0, 1.0), (x1, 1.0)],
            color::BLACK,
        ));
    }
    let diverged = series
        .iter()
        .any(|s| s.points.iter().any(|p| p.1 == f64::INFINITY));
    let panel = if diverged {
        let mut chart = BrokenChart::new(&title, "log10 instance-runs", spec.objective.name());
        chart.series = series;
        Panel::Broken(chart)
    } else {
        let mut chart = LineChart::new(&title, "log10 instance-runs", spec.objective.name())
            .with_legend(crate::plot::line::Legend::LowerRight);
        chart.series = series;
        Panel::Line(chart)
    };
    Figure::single(panel)
        .save(&out.join("figures"), "convergence")
        .map(|_| ())
}
