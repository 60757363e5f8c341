//! The fork toolkit every part of the report uses: the scene of a fork,
//! replicas equilibrated at the scene's own drive, a fork run from such a
//! state with its observations at marks, the quantities compared, replica-0
//! timing runs, and paired relative differences.

use crate::observe::Observers;
use crate::scene::{DynamicsSection, Integrator, Scene};
use crate::simulation::{Simulation, State};
use anyhow::{anyhow, Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;
use tissue_models::Tissue;

/// Builds the scene of one fork: `scene` with another integrator, step,
/// noise grid and duration, without outputs and without re-sorts of the
/// cells (they fall on other steps at another `dt`, and a renumbering gives
/// the TVM's vertices other noise streams, so the forks would leave their
/// shared Brownian path); the T1 interval is kept at least one step.
pub(crate) fn fork_scene(
    scene: &Scene,
    integrator: Integrator,
    dt: f64,
    substeps: u64,
    duration: f64,
    sampling: Option<&DynamicsSection>,
) -> Result<Scene> {
    let mut s = scene.clone();
    s.run.integrator = integrator;
    s.run.dt = dt;
    s.run.noise_substeps = substeps;
    s.run.duration = duration;
    s.run.sort_every = 0;
    s.t1.interval = s.t1.interval.max(dt);
    s.observe = Default::default();
    s.observe.dynamics = sampling.cloned();
    s.trajectory = None;
    s.validate()?;
    Ok(s)
}

/// Mean and standard error of the paired differences `values - reference`,
/// relative to the mean of the reference values (NaN when empty).
pub(crate) fn relative_difference(values: &[f64], reference: &[f64]) -> (f64, f64) {
    let d: Vec<f64> = values.iter().zip(reference).map(|(a, b)| a - b).collect();
    let scale = reference.iter().sum::<f64>() / reference.len() as f64;
    crate::stats::mean_se(&d).map_or((f64::NAN, f64::NAN), |m| (m.mean / scale, m.se / scale))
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

/// A time rounded to 1e-6 for printing (multiples of the sample interval
/// carry rounding: 99999.95999999999 prints 99999.96).
pub fn time(t: f64) -> String {
    format!("{}", (t * 1e6).round() / 1e6)
}
