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

use super::config::{Config, LADDER};
use super::forks::{
    across_replicas, fork_scene, quantities, relative_difference, run_fork, time, ForkRun, Named,
};
use crate::scene::{Integrator, Scene};
use crate::simulation::State;
use anyhow::{bail, Result};
use serde::Serialize;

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
pub fn weak(scene: &Scene, config: &Config, starts: &[State]) -> Result<Weak> {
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
    Ok(Weak {
        reference: means,
        reference_seconds_per_cell_step: reference_cost,
        points,
    })
}

/// `value +- se` in percent.
fn percent(value: Option<f64>, se: Option<f64>) -> String {
    match (value, se) {
        (Some(v), Some(s)) => format!("{:+.2}% +- {:.2}", 100.0 * v, 100.0 * s),
        (Some(v), None) => format!("{:+.2}%", 100.0 * v),
        _ => "n/a".into(),
    }
}

/// The weak errors as a Markdown table (with the paragraph that says what
/// they are).
pub fn markdown(w: &Weak, c: &Config) -> String {
    let mut t = String::new();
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
    t
}
