//! Gain search: find gains that keep e(t) inside rho(t) for every plant of an uncertainty set, and
//! the best of them for an objective.
//!
//! Every candidate is run on every sample of the set, all candidates of a generation in one batch
//! on the backend (the GPU when there is one). The search is a cross-entropy method in the box
//! normalised to [0, 1]^d: generation 0 is a Latin hypercube; each later generation draws from a
//! normal fitted to the elite (feasible first, then by objective; infeasible ones by how far they
//! violate), keeping the elite. A final grid over two chosen gains (the others at the best
//! candidate's values) maps the feasible region. The chosen gains are then falsified over the
//! set's box (their worst plant found, checked on the truth tier) and re-run on the CPU truth tier
//! over a fresh sample of the set that the search never saw (delay and noise ranges included:
//! every uncertain key is drawn).
//!
//! Every instance of sample `s` gets instance id `s`, hence the same noise realisation whatever
//! the candidate (common random numbers: candidates are compared on the same draws).

mod evaluate;
mod report;
mod spec;

pub use evaluate::{fresh_seed, on_bounds, Candidate, Verification, Witness, WorstCase};
pub use report::pareto;
pub use spec::{
    load_search, load_search_with, Constraints, GainAxis, SearchOverrides, SearchSpec,
    DEFAULT_VERIFY_SAMPLES, OBJECTIVE_METRICS,
};

use crate::engine::{Backend, Precision};
use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::observe::Observer;
use crate::scheme::{plan_setup, BatchSetup};
use crate::sweep::sample::{draw, Distribution, Method};
use crate::truth::{simulate_truth, TruthOptions};
use evaluate::{evaluate, falsify_candidate, judge, rank_key};
use rayon::prelude::*;
use report::{write_outputs, SearchOutcome};
use std::path::Path;

/// One cell of the feasibility map: (gain a, gain b, worst max |e|/ρ, feasible, objective).
type MapRow = (f64, f64, f64, bool, f64);

/// What a search found.
pub struct SearchReport {
    /// Every candidate evaluated, over all generations, in evaluation order (`id`).
    pub candidates: Vec<Candidate>,
    /// The top-ranked candidate judged on the whole final set, when it is feasible.
    pub best: Option<Candidate>,
    /// [`on_bounds`] of the best candidate.
    pub on_bounds: Vec<String>,
    /// Kernel instance-runs of the whole search (generations, map, falsifications).
    pub instance_runs: usize,
    /// The best gains re-run on the truth tier over fresh samples (only with a feasible best).
    pub verification: Option<Verification>,
    /// Counterexample-guided mode: the witnesses that joined the set during the search.
    pub witnesses: Vec<Witness>,
    /// The falsified worst case of the best gains, with its truth-tier metrics (whenever the set
    /// is uncertain and gains were chosen; [`final_falsify_budget`] instance-runs).
    pub falsified_worst: Option<Witness>,
}

/// Instance-runs of the final falsification of the chosen gains: 4x `[search] defend_budget`
/// (default 4 x 120), in both modes, so that the worst case reported is searched harder than any
/// one during the counterexample-guided search.
pub fn final_falsify_budget(spec: &SearchSpec) -> usize {
    4 * spec.defend_budget
}

/// Plans the search's step and refuses, before anything is allocated or run, a search whose
/// work exceeds [`crate::workload::MAX_INSTANCE_STEPS`] or whose generation this machine cannot
/// hold in memory; returns the step plan (one step for every candidate: planned over the set at
/// the box's largest gains, as the step bound grows with the proportional gain).
///
/// The instance-runs counted are an upper bound: every generation over the set grown by every
/// witness the counterexample-guided mode may add, the map, and the falsifications.
pub fn refuse_beyond_limits(spec: &SearchSpec) -> Result<BatchSetup> {
    let top: Vec<f64> = spec.gains.iter().map(|g| g.max).collect();
    let setup = plan_setup(&spec.instances_for(&top, &spec.samples)?, &spec.numerics)?;
    let (g, p, n0) = (
        spec.generations as u128,
        spec.population as u128,
        spec.samples.len() as u128,
    );
    let defend = if spec.uncertain.is_empty() {
        0
    } else {
        spec.defend as u128
    };
    let n_max = n0 + defend * g.saturating_sub(1);
    let map = spec
        .map
        .map_or(0, |_| (spec.map_cells * spec.map_cells) as u128);
    let finals = if spec.uncertain.is_empty() {
        0
    } else {
        final_falsify_budget(spec) as u128
    };
    let runs = p * (g * n0 + defend * g * g.saturating_sub(1) / 2)
        + map * n_max
        + g.saturating_sub(1) * defend * spec.defend_budget as u128
        + finals;
    let steps = setup.steps as u64;
    crate::workload::refuse_beyond_workload(
        &format!(
            "the search's `[search] generations` {g} x `population` {p} over {n0} samples (--generations, --population, --samples){}",
            if defend > 0 {
                format!(", `defend` {defend} x `defend_budget` {}", spec.defend_budget)
            } else if finals > 0 {
                format!(", the final falsification 4 x `defend_budget` {}", spec.defend_budget)
            } else {
                String::new()
            }
        ),
        runs,
        steps,
        &format!(
            "at most {} instance-runs of {steps} steps: lower generations, population, samples or defend, or `[numerics] horizon_s`",
            crate::workload::max_runs(steps)
        ),
    )?;
    // Memory: one generation's batch (its rows, the prepared batch, the backend's copy of it,
    // the metrics) plus every candidate's record and its row of candidates.csv, spread over the
    // batch's instances.
    let batch = (spec.population.max(spec.map_cells * spec.map_cells) as u128 * n_max)
        .min(usize::MAX as u128) as usize;
    let d = spec.gains.len() as u64;
    let per_candidate = std::mem::size_of::<Candidate>() as u64
        + 16 * d
        + 24 * (d + 8 + crate::metrics::METRIC_COUNT as u64);
    let candidates = (g * p) as u64 * per_candidate;
    let per_instance = std::mem::size_of::<(u32, crate::params::Instance)>() as u64
        + 2 * setup.instance_bytes(8)
        + 2 * std::mem::size_of::<Metrics>() as u64
        + candidates.div_ceil(batch.max(1) as u64);
    crate::memory::refuse_beyond_memory(
        &format!("one generation of `[search] population` (--population) {p} x {n_max} samples (--samples) ="),
        batch,
        per_instance,
    )?;
    Ok(setup)
}

/// Runs the search and writes its outputs into `out`.
pub fn run_search(
    spec: &SearchSpec,
    out: &Path,
    backend: &str,
    precision: Precision,
    quiet: bool,
    obs: &dyn Observer,
) -> Result<SearchReport> {
    let start = std::time::Instant::now();
    let be = Backend::open_for(backend, precision, quiet, obs)?;
    if !quiet {
        obs.status(&format!("search `{}`: {} gains, {} samples ({} Monte Carlo + {} corners), {} generations x {} candidates on {} ({})",
            spec.name, spec.gains.len(), spec.samples.len(), spec.monte_carlo, spec.corners, spec.generations, spec.population, be.name(), be.describe()));
    }
    let setup = refuse_beyond_limits(spec)?;
    std::fs::create_dir_all(out).map_err(Error::io("create", &out))?;
    let cx = SearchCtx {
        spec,
        be: &be,
        precision,
        setup: &setup,
        quiet,
        obs,
    };
    let mut st = SearchState {
        samples: spec.samples.clone(),
        witnesses: Vec::new(),
        falsified: 0,
        all: Vec::new(),
        runs: 0,
        gen_lines: Vec::new(),
    };
    run_generations(&cx, &mut st)?;
    let n = st.samples.len();
    let mut ranked: Vec<Candidate> = st.all.iter().filter(|c| c.samples == n).cloned().collect();
    ranked.sort_by(|a, b| {
        rank_key(a)
            .partial_cmp(&rank_key(b))
            .unwrap()
            .then(a.id.cmp(&b.id))
    });
    let best = ranked.first().filter(|c| c.feasible).cloned();

    // The feasible region over two gains, the others at the best (or top-ranked) candidate's.
    let map_rows = match spec.map {
        Some(axes) => feasibility_map(&cx, &mut st, axes, &ranked[0].gains)?,
        None => Vec::new(),
    };
    let falsified_worst = match (&best, !spec.uncertain.is_empty()) {
        (Some(b), true) => Some(falsify_best(&cx, &mut st, b)?),
        _ => None,
    };
    let verification = match &best {
        Some(b) if !spec.uncertain.is_empty() || spec.verify_samples > 0 => {
            Some(verify_on_truth(spec, b)?)
        }
        _ => None,
    };

    let bounds = best
        .as_ref()
        .map(|b| on_bounds(spec, b))
        .unwrap_or_default();
    write_outputs(
        spec,
        out,
        &SearchOutcome {
            all: &st.all,
            best: best.as_ref(),
            map_rows: &map_rows,
            gen_lines: &st.gen_lines,
            runs: st.runs,
            ver: verification.as_ref(),
            be: &be,
            wall: start.elapsed().as_secs_f64(),
            bounds: &bounds,
            witnesses: &st.witnesses,
            falsified: st.falsified,
            falsified_worst: falsified_worst.as_ref(),
        },
    )?;
    Ok(SearchReport {
        candidates: st.all,
        best,
        on_bounds: bounds,
        instance_runs: st.runs,
        verification,
        witnesses: st.witnesses,
        falsified_worst,
    })
}

/// What every stage of a search runs with.
struct SearchCtx<'a> {
    /// The search.
    spec: &'a SearchSpec,
    /// The backend its batches run on.
    be: &'a Backend,
    /// The kernel precision.
    precision: Precision,
    /// The step plan of every candidate.
    setup: &'a BatchSetup,
    /// No progress lines.
    quiet: bool,
    /// Where progress goes.
    obs: &'a dyn Observer,
}

/// What a search has accumulated so far.
struct SearchState {
    /// The sample set; in the counterexample-guided mode it grows by the witnesses found.
    samples: Vec<Vec<f64>>,
    /// The witnesses that joined the set.
    witnesses: Vec<Witness>,
    /// Falsifications run during the search.
    falsified: usize,
    /// Every candidate evaluated, in evaluation order.
    all: Vec<Candidate>,
    /// Kernel instance-runs so far.
    runs: usize,
    /// search.md's generation table rows.
    gen_lines: Vec<String>,
}

/// The cross-entropy generations: evaluates each over the current set, records its line, and
/// draws the next from the elite (defending it first in counterexample-guided mode).
fn run_generations(cx: &SearchCtx, st: &mut SearchState) -> Result<()> {
    let spec = cx.spec;
    let d = spec.gains.len();
    let elite_n = ((spec.population as f64 * spec.elite_fraction).ceil() as usize).max(2);
    let mut us: Vec<Vec<f64>> = draw(
        &vec![Distribution::Uniform { min: 0.0, max: 1.0 }; d],
        spec.population,
        Method::LatinHypercube,
        spec.seed,
    );
    for gen in 0..spec.generations {
        let n = st.samples.len();
        let gains: Vec<Vec<f64>> = us
            .iter()
            .map(|u| spec.gains.iter().zip(u).map(|(g, x)| g.at(*x)).collect())
            .collect();
        let worst = evaluate(
            spec,
            cx.be,
            cx.precision,
            cx.setup,
            &gains,
            &st.samples,
            cx.obs,
        )?;
        st.runs += gains.len() * n;
        for ((u, g), w) in us.iter().zip(gains).zip(worst) {
            let (feasible, objective, violation) = judge(spec, &w, n);
            st.all.push(Candidate {
                id: st.all.len(),
                generation: gen,
                u: u.clone(),
                gains: g,
                worst: w,
                feasible,
                objective,
                violation,
                samples: n,
            });
        }
        // Only candidates judged on the whole current set compete.
        let mut ranked: Vec<&Candidate> = st.all.iter().filter(|c| c.samples == n).collect();
        ranked.sort_by(|a, b| {
            rank_key(a)
                .partial_cmp(&rank_key(b))
                .unwrap()
                .then(a.id.cmp(&b.id))
        });
        let feasible_gen = st
            .all
            .iter()
            .filter(|c| c.generation == gen && c.feasible)
            .count();
        let line = report_generation(cx, gen, feasible_gen, ranked[0]);
        st.gen_lines.push(line);
        if gen + 1 == spec.generations {
            break;
        }
        // Fit the elite and draw the next generation (the elite itself is kept in `all`).
        let elite: Vec<Candidate> = ranked.iter().take(elite_n).map(|c| (*c).clone()).collect();
        let carry = defend_elite(cx, st, gen, &elite)?;
        us = next_generation(spec, &elite, gen, carry);
    }
    Ok(())
}

/// Generation `gen`'s row of search.md's table (returned), and its progress line on screen
/// unless quiet; `best` is the top-ranked candidate so far.
fn report_generation(cx: &SearchCtx, gen: usize, feasible_gen: usize, best: &Candidate) -> String {
    let spec = cx.spec;
    // Generations count from 1, as on screen.
    let line = format!(
        "| {} | {} | {feasible_gen} | {} | {} |",
        gen + 1,
        spec.population,
        if best.feasible {
            format!("{:.6e}", best.objective)
        } else {
            "none feasible yet".into()
        },
        spec.gains
            .iter()
            .zip(&best.gains)
            .map(|(g, x)| format!("{} = {x:.4}", g.key))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if !cx.quiet {
        cx.obs.status(&format!(
            "  generation {}/{}: {feasible_gen} of {} candidates feasible; best so far: {}, {}",
            gen + 1,
            spec.generations,
            spec.population,
            if best.feasible {
                format!("objective {}", crate::sweep::summary::plain(best.objective))
            } else {
                "none feasible yet".into()
            },
            spec.gains
                .iter()
                .zip(&best.gains)
                .map(|(g, x)| format!("{} = {}", g.key, crate::sweep::summary::plain(*x)))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    line
}

/// Counterexample-guided: falsifies the best elite candidates over the set's box; their
/// witnesses join the set, and the elite is re-judged on it in the next generation. Returns the
/// elite's positions to carry into the next generation (none when the set did not grow).
fn defend_elite(
    cx: &SearchCtx,
    st: &mut SearchState,
    gen: usize,
    elite: &[Candidate],
) -> Result<Vec<Vec<f64>>> {
    let spec = cx.spec;
    let mut carry: Vec<Vec<f64>> = Vec::new();
    if spec.defend > 0 && !spec.uncertain.is_empty() {
        let grown = st.samples.len();
        for (k, c) in elite.iter().take(spec.defend).enumerate() {
            let f = falsify_candidate(
                spec,
                cx.be,
                cx.precision,
                &c.gains,
                spec.defend_budget,
                spec.seed.wrapping_add(31 * gen as u64 + k as u64),
                false,
                cx.obs,
            )?;
            st.runs += f.runs;
            st.falsified += 1;
            if !st.samples.contains(&f.point) {
                st.samples.push(f.point.clone());
                st.witnesses.push(Witness {
                    generation: gen,
                    candidate: c.id,
                    point: f.point,
                    max_e_over_rho: f.objective,
                    truth: None,
                    runs: f.runs,
                });
            }
        }
        if st.samples.len() > grown {
            carry = elite.iter().map(|c| c.u.clone()).collect();
            if !cx.quiet {
                cx.obs.status(&format!("  generation {}/{}: falsified {} elite candidates, {} new worst plants join the set ({} samples now)", gen + 1, spec.generations, spec.defend.min(elite.len()), st.samples.len() - grown, st.samples.len()));
            }
        }
    }
    Ok(carry)
}

/// The next generation's normalised positions: drawn from a normal fitted to the elite (std at
/// least 0.02), clamped to the box, the first ones replaced by `carry`.
fn next_generation(
    spec: &SearchSpec,
    elite: &[Candidate],
    gen: usize,
    carry: Vec<Vec<f64>>,
) -> Vec<Vec<f64>> {
    let d = spec.gains.len();
    let mean: Vec<f64> = (0..d)
        .map(|k| elite.iter().map(|c| c.u[k]).sum::<f64>() / elite.len() as f64)
        .collect();
    let std: Vec<f64> = (0..d)
        .map(|k| {
            (elite
                .iter()
                .map(|c| (c.u[k] - mean[k]).powi(2))
                .sum::<f64>()
                / elite.len() as f64)
                .sqrt()
                .max(0.02)
        })
        .collect();
    let dists: Vec<Distribution> = mean
        .iter()
        .zip(&std)
        .map(|(m, s)| Distribution::Normal { mean: *m, std: *s })
        .collect();
    let mut us: Vec<Vec<f64>> = draw(
        &dists,
        spec.population,
        Method::MonteCarlo,
        spec.seed.wrapping_add(1000 * (gen as u64 + 1)),
    )
    .into_iter()
    .map(|u| u.into_iter().map(|x| x.clamp(0.0, 1.0)).collect())
    .collect();
    for (slot, u) in us.iter_mut().zip(carry) {
        *slot = u;
    }
    us
}

/// The feasible region over gains `ia` and `ib` (the others at `anchor`'s), over the final set:
/// one row (gain a, gain b, worst max |e|/ρ, feasible, objective) per cell.
fn feasibility_map(
    cx: &SearchCtx,
    st: &mut SearchState,
    (ia, ib): (usize, usize),
    anchor: &[f64],
) -> Result<Vec<MapRow>> {
    let spec = cx.spec;
    let n = st.samples.len();
    let m = spec.map_cells;
    let grid: Vec<Vec<f64>> = (0..m * m)
        .map(|c| {
            let mut g = anchor.to_vec();
            g[ia] = spec.gains[ia].at((c / m) as f64 / (m - 1) as f64);
            g[ib] = spec.gains[ib].at((c % m) as f64 / (m - 1) as f64);
            g
        })
        .collect();
    let worst = evaluate(
        spec,
        cx.be,
        cx.precision,
        cx.setup,
        &grid,
        &st.samples,
        cx.obs,
    )?;
    st.runs += grid.len() * n;
    let mut map_rows = Vec::new();
    for (g, w) in grid.iter().zip(worst) {
        let (feasible, objective, _) = judge(spec, &w, n);
        map_rows.push((g[ia], g[ib], w.max_e_over_rho(), feasible, objective));
    }
    Ok(map_rows)
}

/// The chosen gains falsified over the set's box (in both modes), the witness on the truth
/// tier: the worst plant found, not only the worst of the samples.
fn falsify_best(cx: &SearchCtx, st: &mut SearchState, b: &Candidate) -> Result<Witness> {
    let spec = cx.spec;
    let f = falsify_candidate(
        spec,
        cx.be,
        cx.precision,
        &b.gains,
        final_falsify_budget(spec),
        spec.seed ^ 0xdef3_u64,
        true,
        cx.obs,
    )?;
    st.runs += f.runs;
    Ok(Witness {
        generation: spec.generations,
        candidate: b.id,
        point: f.point,
        max_e_over_rho: f.objective,
        truth: f.truth,
        runs: f.runs,
    })
}

/// Verification on the truth tier over samples the search never saw.
fn verify_on_truth(spec: &SearchSpec, b: &Candidate) -> Result<Verification> {
    let fresh = if spec.uncertain.is_empty() {
        vec![vec![]]
    } else {
        let dists: Vec<Distribution> = spec.uncertain.iter().map(|(_, d)| d.clone()).collect();
        draw(
            &dists,
            spec.verify_samples,
            Method::MonteCarlo,
            fresh_seed(spec),
        )
    };
    let insts = spec.instances_for(&b.gains, &fresh)?;
    let ms: Vec<Metrics> = insts
        .par_iter()
        .enumerate()
        .map(|(s, inst)| {
            simulate_truth(inst, &spec.numerics, &TruthOptions::default(), s as u32)
                .map(|r| r.metrics)
                .map_err(Error::from)
        })
        .collect::<Result<_>>()?;
    let w = WorstCase::of(&ms);
    Ok(Verification {
        samples: ms.len(),
        inside: ms.iter().filter(|m| m.inside_envelope()).count(),
        worst_max_e_over_rho: w.max_e_over_rho(),
        worst_settling_time_s: w.metric("settling_time_s"),
    })
}
