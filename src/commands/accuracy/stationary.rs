//! Weak errors in the stationary state (the default of `tissue accuracy`).
//!
//! Each replica is relaxed as the scene says, then run at the scene's own
//! drive (v0, T, cycling) and step for `--equilibrate` time units. From
//! that state each integrator runs a ladder of steps `dt_ref * k`
//! (`k` in [`LADDER`]: dt / 4 to 2 dt) whose noise increments are sums of
//! the reference grid's (`run.noise_substeps = k`), so every fork follows
//! the reference's Brownian path (the fine grid's step numbers go on from
//! the equilibration's time, so the forks never reuse its numbers); the
//! reference is Heun at `dt_ref = dt / 8`. Every fork continues the
//! equilibration's clock (cycling schedules are in absolute time).
//!
//! Over the horizon each fork measures time-averaged stationary quantities:
//! the mean shape energy per cell (over every sample after the start), the
//! drift-removed MSD and Q(t) at the requested lags (time origins every
//! `observe.dynamics.origin_every`, interpolated between the observer's
//! log-spaced lags: log-log for the MSD, linear in ln t for Q), and
//! tau_alpha and D where the horizon reaches them. The weak error of a
//! quantity is the mean over replicas of its paired difference with the
//! reference, relative to the reference's mean, with the standard error of
//! that mean.
//!
//! Costs: replica 0's forks run one after the other on one thread (their
//! seconds per cell-step feed the budget); the other replicas run in
//! parallel.

use super::{budget, fork_scene, relative_difference, statistics, theory};
use crate::dynamics::integrator::Integrator;
use crate::dynamics::{Simulation, State};
use crate::io::run_dir::{create_run_dir, write_atomic, write_json};
use crate::observe::Observers;
use crate::scene::{DynamicsSection, Scene};
use anyhow::{anyhow, bail, Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use tissue_models::Tissue;

/// Ratios of the ladder's steps to the reference step: dt / 4, dt / 2, dt,
/// 2 dt for the scene's dt.
pub const LADDER: [u64; 4] = [2, 4, 8, 16];
/// The reference step is the scene's `dt` divided by this.
pub const REFINE: u64 = 8;

/// What the user asked for (command-line values, unchecked).
pub struct Request {
    /// Horizon of the weak errors (time units).
    pub horizon: f64,
    /// Replicas.
    pub replicas: usize,
    /// Time at the scene's own drive before the forks.
    pub equilibrate: f64,
    /// Lags of the MSD and Q (empty: the defaults).
    pub lags: Vec<f64>,
    /// Integrators of the ladder (empty: both).
    pub integrators: Vec<Integrator>,
    /// Durations of the statistical errors (empty: none).
    pub durations: Vec<f64>,
    /// Measure the weak errors.
    pub weak: bool,
    /// Target relative error of the budget.
    pub target: Option<f64>,
    /// Fewest replicas the budget recommends.
    pub min_replicas: usize,
}

/// The checked settings, every time rounded to whole sample intervals.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    /// Horizon of the weak errors (0 when they are skipped).
    pub horizon: f64,
    /// Replicas.
    pub replicas: usize,
    /// Equilibration after relaxation.
    pub equilibrate: f64,
    /// Lags of the MSD and Q.
    pub lags: Vec<f64>,
    /// Integrators of the ladder.
    pub integrators: Vec<Integrator>,
    /// Durations of the statistical errors, increasing.
    pub durations: Vec<f64>,
    /// Target relative error of the budget.
    pub target: Option<f64>,
    /// Fewest replicas the budget recommends.
    pub min_replicas: usize,
    /// Reference step (Heun).
    pub dt_ref: f64,
    /// The observers of the weak-error forks (largest lag: half the horizon).
    pub weak_sampling: DynamicsSection,
    /// The observers of the statistics runs (the scene's largest lag, or
    /// half the shortest duration).
    pub statistics_sampling: DynamicsSection,
}

/// `value` rounded to the nearest positive multiple of `unit`.
fn whole(value: f64, unit: f64) -> f64 {
    (value / unit).round().max(1.0) * unit
}

impl Config {
    /// Checks `r` against `scene`: names the option, its value and what is
    /// allowed.
    pub fn new(scene: &Scene, r: Request) -> Result<Self, String> {
        let finite_positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{name} {v} is not allowed: must be a finite number > 0"
                ))
            }
        };
        if r.weak {
            finite_positive("--horizon", r.horizon)?;
        }
        if !(r.equilibrate.is_finite() && r.equilibrate >= 0.0) {
            return Err(format!(
                "--equilibrate {} is not allowed: must be a finite number >= 0",
                r.equilibrate
            ));
        }
        for &d in &r.durations {
            finite_positive("--durations", d)?;
        }
        for &l in &r.lags {
            finite_positive("--lags", l)?;
        }
        if !r.weak && r.durations.is_empty() {
            return Err("--skip-weak leaves nothing to do: give --durations".into());
        }
        if r.target.is_some() && (r.durations.is_empty() || !r.weak) {
            return Err(
                "--target needs both parts of the report: --durations, and no --skip-weak".into(),
            );
        }
        let dt_ref = scene.run.dt / REFINE as f64;
        let coarsest = dt_ref * LADDER[LADDER.len() - 1] as f64;
        let mut sampling = match &scene.observe.dynamics {
            Some(d) => d.clone(),
            None => toml::from_str::<DynamicsSection>("").map_err(|e| e.to_string())?,
        };
        sampling.every = (sampling.every / coarsest - 1e-9).ceil().max(1.0) * coarsest;
        let every = sampling.every;
        let horizon = if r.weak { whole(r.horizon, every) } else { 0.0 };
        let mut durations: Vec<f64> = r.durations.iter().map(|&d| whole(d, every)).collect();
        durations.sort_by(f64::total_cmp);
        durations.dedup();
        let lags = if r.lags.is_empty() {
            let base = if r.weak { horizon } else { durations[0] };
            let mut l: Vec<f64> = [200.0, 40.0, 10.0, 4.0]
                .iter()
                .map(|f| whole(base / f, every))
                .collect();
            l.dedup();
            l
        } else {
            r.lags.clone()
        };
        if let Some(&l) = lags.iter().find(|&&l| l < every * (1.0 - 1e-9)) {
            return Err(format!(
                "--lags {l} is not allowed: the lags must be at least the sample interval \
                 {every} (observe.dynamics.every, rounded up to whole steps of 2 dt)"
            ));
        }
        let mut weak_sampling = sampling.clone();
        weak_sampling.max_lag = horizon / 2.0;
        let mut statistics_sampling = sampling;
        if statistics_sampling.max_lag <= 0.0 {
            statistics_sampling.max_lag = durations.first().map_or(0.0, |d| d / 2.0);
        }
        let largest = lags.iter().copied().fold(0.0, f64::max);
        if r.weak && largest > weak_sampling.max_lag {
            return Err(format!(
                "--lags {largest} is not allowed: the lags must be at most half the horizon ({})",
                weak_sampling.max_lag
            ));
        }
        if let Some(&d) = durations.first() {
            let max_lag = statistics_sampling.max_lag;
            if d <= max_lag {
                return Err(format!(
                    "--durations {d} is not allowed: every duration must exceed the largest lag \
                     {max_lag} (observe.dynamics.max_lag, or half the shortest duration)"
                ));
            }
            if largest > max_lag {
                return Err(format!(
                    "--lags {largest} is not allowed: the lags must be at most the statistics' \
                     largest lag {max_lag}"
                ));
            }
        }
        let mut integrators = if r.integrators.is_empty() {
            Integrator::ALL.to_vec()
        } else {
            r.integrators
        };
        integrators.dedup();
        Ok(Self {
            horizon,
            replicas: r.replicas.max(1),
            equilibrate: if r.equilibrate > 0.0 {
                whole(r.equilibrate, every)
            } else {
                0.0
            },
            lags,
            integrators,
            durations,
            target: r.target,
            min_replicas: r.min_replicas.max(1),
            dt_ref,
            weak_sampling,
            statistics_sampling,
        })
    }
}

/// What a fork measured after `duration` time units.
#[derive(Clone, Debug, Serialize)]
pub struct Observation {
    /// Time since the fork's start.
    pub duration: f64,
    /// Mean shape energy per cell over the samples after the start.
    pub energy: f64,
    /// Observer lags.
    pub lag: Vec<f64>,
    /// Drift-removed MSD at those lags.
    pub msd: Vec<f64>,
    /// Drift-removed Q at those lags.
    pub overlap: Vec<f64>,
    /// tau_alpha (drift removed), when reached.
    pub tau_alpha: Option<f64>,
    /// D from the diffusive tail, when fitted.
    pub diffusion: Option<f64>,
}

/// A fork's observations at its marks and its cost.
#[derive(Clone, Debug)]
pub struct ForkRun {
    /// One per mark, in order.
    pub observations: Vec<Observation>,
    /// Wall seconds of the steps and samples.
    pub seconds: f64,
    /// Cells times steps.
    pub cell_steps: f64,
}

/// Runs `scene` (a fork: its duration is `t0` plus the last mark) from
/// `start` at time `t0`, observing from there, and reports at each mark
/// (times after `t0`, whole sample intervals, increasing).
pub fn run_fork(scene: &Scene, start: &State, t0: f64, marks: &[f64]) -> Result<ForkRun> {
    let dt = scene.run.dt;
    let sampling = scene
        .observe
        .dynamics
        .as_ref()
        .ok_or_else(|| anyhow!("a fork needs its sampling"))?;
    let every = scene.interval_steps(sampling.every);
    let s0 = (t0 / dt).round() as u64;
    let mut sim = Simulation::resume(scene, start.clone(), None);
    let mut observers = Observers::new(scene);
    observers.sample(s0, sim.model()).map_err(|e| anyhow!(e))?;
    let mark_steps: Vec<u64> = marks.iter().map(|m| s0 + (m / dt).round() as u64).collect();
    let last = mark_steps.last().copied().unwrap_or(s0);
    let (mut energy, mut samples, mut cell_steps) = (0.0, 0u64, 0.0);
    let mut observations = Vec::with_capacity(marks.len());
    let mut pending = mark_steps.iter().zip(marks).peekable();
    let clock = Instant::now();
    for step in s0 + 1..=last {
        sim.step(step)
            .map_err(|e| anyhow!("at t = {:.4}: {e}", step as f64 * dt))?;
        let model = sim.model();
        cell_steps += model.n_cells() as f64;
        observers.sample(step, model).map_err(|e| anyhow!(e))?;
        if step.is_multiple_of(every) {
            energy += model.shape_energy() / model.n_cells() as f64;
            samples += 1;
        }
        while let Some((_, &mark)) = pending.next_if(|(&m, _)| m == step) {
            let o = observers.finish();
            let c = o.dynamics.unwrap_or_default();
            observations.push(Observation {
                duration: mark,
                energy: energy / samples.max(1) as f64,
                lag: c.lag,
                msd: c.msd_com_removed,
                overlap: c.overlap_com_removed,
                tau_alpha: o.summary.tau_alpha.flatten(),
                diffusion: o.summary.diffusion_fit.map(|f| f.diffusion),
            });
        }
    }
    Ok(ForkRun {
        observations,
        seconds: clock.elapsed().as_secs_f64(),
        cell_steps,
    })
}

/// `values` at lag `l`, interpolated between the two lags around it
/// (log-log when `log`, else linear in ln t); `None` outside the lags.
fn at_lag(lag: &[f64], values: &[f64], l: f64, log: bool) -> Option<f64> {
    let k = lag.iter().position(|&t| t >= l * (1.0 - 1e-9))?;
    if (lag[k] - l).abs() <= 1e-9 * l {
        return Some(values[k]);
    }
    if k == 0 {
        return None;
    }
    let f = (l.ln() - lag[k - 1].ln()) / (lag[k].ln() - lag[k - 1].ln());
    let (a, b) = (values[k - 1], values[k]);
    if log {
        (a > 0.0 && b > 0.0).then(|| (a.ln() + f * (b.ln() - a.ln())).exp())
    } else {
        Some(a + f * (b - a))
    }
}

/// Named scalars of one observation, in a fixed order.
pub type Named = Vec<(String, Option<f64>)>;

/// The scalars compared, named: energy, MSD and Q at each lag, tau_alpha,
/// D (`None` where the observation does not define them).
pub fn quantities(o: &Observation, lags: &[f64]) -> Named {
    let mut q = vec![("energy".to_string(), Some(o.energy))];
    for &l in lags {
        q.push((format!("MSD({l})"), at_lag(&o.lag, &o.msd, l, true)));
    }
    for &l in lags {
        q.push((format!("Q({l})"), at_lag(&o.lag, &o.overlap, l, false)));
    }
    q.push(("tau_alpha".into(), o.tau_alpha));
    q.push(("D".into(), o.diffusion));
    q
}

/// One relaxed replica per seed of the scene (`replica_seed`), each run
/// at the scene's own drive and step for `equilibrate` time units; in
/// parallel.
pub fn equilibrated(scene: &Scene, replicas: usize, equilibrate: f64) -> Result<Vec<State>> {
    let mut s = scene.clone();
    s.run.replicas = replicas as u32;
    crate::runner::replicas::replica_scenes(&s)
        .par_iter()
        .map(|s| -> Result<State> {
            // A scene needs a positive duration; only `steps` are run.
            let steps = (equilibrate / s.run.dt).round() as u64;
            let sc = fork_scene(
                s,
                s.run.integrator,
                s.run.dt,
                s.run.noise_substeps,
                equilibrate.max(s.run.dt),
                None,
            )?;
            let mut sim = Simulation::new(&sc)?;
            sim.relax(&mut |_| {})
                .map_err(|e| anyhow!("{e}"))
                .with_context(|| format!("relaxing the replica of seed {}", s.seed))?;
            for step in 1..=steps {
                sim.step(step).map_err(|e| {
                    anyhow!(
                        "the equilibration of the replica of seed {} failed at t = {:.4}: {e}",
                        s.seed,
                        step as f64 * sc.run.dt
                    )
                })?;
            }
            Ok(sim.checkpoint().clone())
        })
        .collect()
}

/// `job(r, j)` for every replica `r` and job `j < jobs`: replica 0's jobs
/// one after the other on one thread (their timings are the costs the
/// report quotes), then the others in parallel; results by replica.
pub fn across_replicas<T: Send>(
    replicas: usize,
    jobs: usize,
    bar: &indicatif::ProgressBar,
    job: impl Fn(usize, usize) -> T + Sync,
) -> Result<Vec<Vec<T>>> {
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let first: Vec<T> = one.install(|| {
        (0..jobs)
            .map(|j| {
                let r = job(0, j);
                bar.inc(1);
                r
            })
            .collect()
    });
    let mut rest: Vec<T> = (jobs..replicas * jobs)
        .into_par_iter()
        .with_max_len(1)
        .map(|i| {
            let r = job(i / jobs, i % jobs);
            bar.inc(1);
            r
        })
        .collect();
    let mut out = vec![first];
    while !rest.is_empty() {
        let tail = rest.split_off(jobs);
        out.push(std::mem::replace(&mut rest, tail));
    }
    Ok(out)
}

/// The weak error of one quantity at one ladder point.
#[derive(Clone, Debug, Serialize)]
pub struct WeakError {
    /// Quantity.
    pub quantity: String,
    /// Mean relative paired difference; `None` when a replica's fork or
    /// reference does not define the quantity.
    pub relative: Option<f64>,
    /// Its standard error.
    pub se: Option<f64>,
}

/// One ladder point.
#[derive(Clone, Debug, Serialize)]
pub struct WeakPoint {
    /// Integrator.
    pub integrator: Integrator,
    /// Step.
    pub dt: f64,
    /// Seconds per cell-step of replica 0's fork on one thread.
    pub seconds_per_cell_step: f64,
    /// Errors, one per quantity.
    pub errors: Vec<WeakError>,
    /// Why the point has no errors (a fork failed).
    pub failed: Option<String>,
}

/// The weak errors.
#[derive(Clone, Debug, Serialize)]
pub struct Weak {
    /// Reference means over replicas, per quantity.
    pub reference: Vec<(String, Option<f64>)>,
    /// Seconds per cell-step of the reference (replica 0, one thread).
    pub reference_seconds_per_cell_step: f64,
    /// Ladder points.
    pub points: Vec<WeakPoint>,
    /// The harmonic theory of the energy bias, when the scene is thermal.
    pub theory: Option<theory::EnergyBias>,
}

/// The whole stationary report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The settings.
    pub config: Config,
    /// Cells.
    pub n_cells: usize,
    /// The scene's own integrator and step (what the statistics use).
    pub scene_integrator: Integrator,
    /// The scene's step.
    pub scene_dt: f64,
    /// Weak errors (unless skipped).
    pub weak: Option<Weak>,
    /// Statistical errors (with `--durations`).
    pub statistics: Option<statistics::Statistics>,
    /// The budget (with `--target`).
    pub budget: Option<budget::Budget>,
}

/// Paired relative differences of each quantity of `runs` against `reference`
/// (both by replica).
fn weak_errors(runs: &[Named], reference: &[Named]) -> Vec<WeakError> {
    (0..reference[0].len())
        .map(|q| {
            let pairs: Option<Vec<(f64, f64)>> = runs
                .iter()
                .zip(reference)
                .map(|(a, b)| Some((a[q].1?, b[q].1?)))
                .collect();
            let (relative, se) = match pairs {
                Some(p) => {
                    let (a, b): (Vec<f64>, Vec<f64>) = p.into_iter().unzip();
                    let (m, s) = relative_difference(&a, &b);
                    (Some(m), Some(s).filter(|s| s.is_finite()))
                }
                None => (None, None),
            };
            WeakError {
                quantity: reference[0][q].0.clone(),
                relative,
                se,
            }
        })
        .collect()
}

/// The ladder's forks: the reference (Heun at `dt_ref`) first.
fn ladder(config: &Config) -> Vec<(Integrator, u64)> {
    let mut forks = vec![(Integrator::Heun, 1)];
    for &i in &config.integrators {
        forks.extend(LADDER.iter().map(|&k| (i, k)));
    }
    forks
}

/// Measures the weak errors from `starts`.
fn weak(scene: &Scene, config: &Config, starts: &[State]) -> Result<Weak> {
    let forks = ladder(config);
    let t0 = config.equilibrate;
    let scenes: Vec<Scene> = forks
        .iter()
        .map(|&(i, k)| {
            fork_scene(
                scene,
                i,
                config.dt_ref * k as f64,
                k,
                t0 + config.horizon,
                Some(&config.weak_sampling),
            )
        })
        .collect::<Result<_>>()?;
    let bar = super::super::count_bar((forks.len() * starts.len()) as u64, "forks");
    let runs = across_replicas(starts.len(), forks.len(), &bar, |r, j| {
        run_fork(&scenes[j], &starts[r], t0, &[config.horizon]).map_err(|e| format!("{e:#}"))
    })?;
    bar.finish_and_clear();
    let named = |r: &ForkRun| quantities(&r.observations[0], &config.lags);
    let reference: Vec<Named> = runs
        .iter()
        .enumerate()
        .map(|(r, runs)| match &runs[0] {
            Ok(run) => Ok(named(run)),
            Err(e) => bail!(
                "the reference (Heun at dt = {}) of replica {r} failed {e}",
                config.dt_ref
            ),
        })
        .collect::<Result<_>>()?;
    let cost = |r: &ForkRun| r.seconds / r.cell_steps.max(1.0);
    let reference_cost = runs[0][0].as_ref().map(cost).unwrap_or(f64::NAN);
    let points = forks
        .iter()
        .enumerate()
        .skip(1)
        .map(|(j, &(integrator, k))| {
            let all: Result<Vec<&ForkRun>, &String> = runs.iter().map(|r| r[j].as_ref()).collect();
            let dt = config.dt_ref * k as f64;
            match all {
                Ok(all) => WeakPoint {
                    integrator,
                    dt,
                    seconds_per_cell_step: cost(all[0]),
                    errors: weak_errors(
                        &all.iter().map(|r| named(r)).collect::<Vec<_>>(),
                        &reference,
                    ),
                    failed: None,
                },
                Err(e) => WeakPoint {
                    integrator,
                    dt,
                    seconds_per_cell_step: f64::NAN,
                    errors: Vec::new(),
                    failed: Some(e.clone()),
                },
            }
        })
        .collect();
    let means = (0..reference[0].len())
        .map(|q| {
            let v: Option<Vec<f64>> = reference.iter().map(|r| r[q].1).collect();
            (
                reference[0][q].0.clone(),
                v.map(|v| v.iter().sum::<f64>() / v.len() as f64),
            )
        })
        .collect();
    let mut weak = Weak {
        reference: means,
        reference_seconds_per_cell_step: reference_cost,
        points,
        theory: None,
    };
    if scene.model.temperature > 0.0 {
        weak.theory = Some(theory::energy_bias(scene, config, starts, &weak)?);
    }
    Ok(weak)
}

/// The stationary report for `scene`, written into `out`.
pub fn report(scene: &Scene, config: &Config, out: &Path) -> Result<Report> {
    let starts = equilibrated(scene, config.replicas, config.equilibrate)?;
    let weak = if config.horizon > 0.0 {
        Some(weak(scene, config, &starts)?)
    } else {
        None
    };
    let statistics = if config.durations.is_empty() {
        None
    } else {
        Some(statistics::measure(scene, config, &starts)?)
    };
    let budget = match (config.target, &weak, &statistics) {
        (Some(target), Some(w), Some(s)) => Some(budget::plan(scene, config, target, w, s)),
        _ => None,
    };
    let report = Report {
        config: config.clone(),
        n_cells: scene.model.n_cells as usize,
        scene_integrator: scene.run.integrator,
        scene_dt: scene.run.dt,
        weak,
        statistics,
        budget,
    };
    create_run_dir(out)?;
    write_json(&out.join("accuracy.json"), &report)?;
    write_atomic(&out.join("accuracy.md"), markdown(&report).as_bytes())?;
    Ok(report)
}

/// A time rounded to 1e-6 for printing (multiples of the sample interval
/// carry rounding: 99999.95999999999 prints 99999.96).
pub fn time(t: f64) -> String {
    format!("{}", (t * 1e6).round() / 1e6)
}

/// `value +- se` in percent.
fn percent(value: Option<f64>, se: Option<f64>) -> String {
    match (value, se) {
        (Some(v), Some(s)) => format!("{:+.2}% +- {:.2}", 100.0 * v, 100.0 * s),
        (Some(v), None) => format!("{:+.2}%", 100.0 * v),
        _ => "n/a".into(),
    }
}

/// The report as Markdown tables.
pub fn markdown(r: &Report) -> String {
    let c = &r.config;
    let mut t = format!(
        "stationary report: {} replicas relaxed, then {} time units at the scene's drive \
         (dt = {}, {}); samples every {}, time origins every {}\n",
        c.replicas,
        time(c.equilibrate),
        r.scene_dt,
        r.scene_integrator,
        c.weak_sampling.every,
        c.weak_sampling.origin_every
    );
    if let Some(w) = &r.weak {
        t.push_str(&format!(
            "\nweak errors over a horizon of {} (reference: Heun at dt = {:.3e}), relative, \
             paired over replicas, +- standard error; n/a: not defined on every replica\n\n",
            time(c.horizon),
            c.dt_ref
        ));
        let names: Vec<&str> = w.reference.iter().map(|q| q.0.as_str()).collect();
        t.push_str(&format!(
            "| integrator | dt | us per cell-step | {} |\n|{}\n",
            names.join(" | "),
            " --- |".repeat(names.len() + 3)
        ));
        t.push_str(&format!(
            "| reference | {:.5} | {:.3} | {} |\n",
            c.dt_ref,
            1e6 * w.reference_seconds_per_cell_step,
            w.reference
                .iter()
                .map(|q| q.1.map_or("n/a".into(), |v| format!("{v:.4e}")))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
        for p in &w.points {
            let cells = match &p.failed {
                Some(e) => format!("failed: {e}"),
                None => p
                    .errors
                    .iter()
                    .map(|e| percent(e.relative, e.se))
                    .collect::<Vec<_>>()
                    .join(" | "),
            };
            t.push_str(&format!(
                "| {} | {:.5} | {:.3} | {} |\n",
                p.integrator,
                p.dt,
                1e6 * p.seconds_per_cell_step,
                cells
            ));
        }
        if let Some(th) = &w.theory {
            t.push_str(&theory::markdown(th));
        }
    }
    if let Some(s) = &r.statistics {
        t.push_str(&statistics::markdown(s));
    }
    if let Some(b) = &r.budget {
        t.push_str(&budget::markdown(b));
    }
    t
}
