//! `tissue accuracy --transient`: a work-precision report of the
//! integrators from the relaxed minimum (a transient, not the stationary
//! state that measurements use: see [`super::stationary`]).
//!
//! From one relaxed state (the scene's relaxation, handed over as a
//! checkpoint), each integrator runs with a ladder of steps
//! `dt_i = dt_ref * k_i` whose noise increments are sums of the `k_i`
//! increments of the reference grid (`run.noise_substeps`), so every run
//! follows the reference's Brownian path, polarity noise included. The
//! strong error of a run is the RMS distance of its degrees of freedom to
//! those of the reference (Heun at `dt_ref`) at the horizon; the horizon
//! ends before the reference's first T1 or fold repair, so that every run
//! integrates the same equations (Delaunay flips do not change them: the
//! Voronoi energy is continuous across a flip). Each error is reported
//! against the measured wall time of its run, and the order of convergence
//! is fitted per integrator. Weak errors (mean energy per cell, MSD of the
//! cell centres) are measured over the whole requested horizon on
//! independent replicas, as paired differences with the reference on each
//! replica's own path, with their standard errors.

use super::forks::{fork_scene, relative_difference};
use crate::io::plot::{write_plot, Axis, Plot, Series};
use crate::io::run_dir::{create_run_dir, write_atomic, write_json};
use crate::scene::Integrator;
use crate::scene::Scene;
use crate::simulation::{Simulation, State};
use crate::stats::linear_fit;
use anyhow::{bail, Result};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

use tissue_models::Vec2;
use tissue_models::{Counter, Tissue};

/// Ratios of the ladder's steps to the reference step.
pub const LADDER: [u64; 5] = [2, 4, 8, 16, 32];
/// The reference step is the scene's `dt` divided by this.
pub const REFINE: u64 = 16;

/// One point of the report.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// Integrator.
    pub integrator: Integrator,
    /// Time step.
    pub dt: f64,
    /// Strong error at the horizon (RMS over degrees of freedom).
    pub strong_error: f64,
    /// Wall time of the strong-error run (s).
    pub seconds: f64,
    /// Weak error of the mean energy per cell at the horizon, relative to
    /// the reference, over the replicas (paired on their Brownian paths).
    pub weak_error_energy: f64,
    /// Its standard error.
    pub weak_error_energy_se: f64,
    /// Weak error of the MSD over the horizon, relative.
    pub weak_error_msd: f64,
    /// Its standard error.
    pub weak_error_msd_se: f64,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Reference step.
    pub dt_ref: f64,
    /// Horizon of the strong errors after the relaxation (time units): the
    /// requested one, shortened to end before the first topology change.
    pub horizon: f64,
    /// Horizon of the weak errors: the requested one.
    pub weak_horizon: f64,
    /// Replicas of the weak errors (seeds derived from the scene's).
    pub replicas: usize,
    /// Every run.
    pub points: Vec<Point>,
    /// Fitted order of the strong error, per integrator.
    pub orders: Vec<(Integrator, f64)>,
}

fn with(
    scene: &Scene,
    integrator: Integrator,
    dt: f64,
    substeps: u64,
    horizon: f64,
) -> Result<Scene> {
    fork_scene(scene, integrator, dt, substeps, horizon, None)
}

/// What one run from a start state gives.
struct Run {
    /// Degrees of freedom at the horizon.
    positions: Vec<Vec2>,
    /// Wall time of the steps.
    seconds: f64,
    /// The topology changed on the way.
    changed: bool,
    /// Shape energy per cell at the horizon.
    energy: f64,
    /// Mean square displacement of the cell centres over the horizon.
    msd: f64,
}

/// Runs `scene` from `start` for its whole duration.
fn run_from(scene: &Scene, start: &State) -> Result<Run> {
    let mut sim = Simulation::resume(scene, start.clone(), None);
    let before = topology_changes(&sim);
    let mut c0 = Vec::new();
    sim.model().cell_centres(&mut c0);
    let t = Instant::now();
    for step in 1..=scene.steps() {
        sim.step(step)?;
    }
    let seconds = t.elapsed().as_secs_f64();
    let mut c1 = Vec::new();
    sim.model().cell_centres(&mut c1);
    let bx = sim.model().periodic_box();
    let n = c0.len() as f64;
    let msd = c0
        .iter()
        .zip(&c1)
        .map(|(a, b)| bx.delta(*a, *b).norm_squared())
        .sum::<f64>()
        / n;
    Ok(Run {
        positions: dof_positions(&sim),
        seconds,
        changed: topology_changes(&sim) != before,
        energy: sim.model().shape_energy() / n,
        msd,
    })
}

fn topology_changes(sim: &Simulation) -> u64 {
    sim.model()
        .counters()
        .iter()
        // Delaunay flips do not count: the Voronoi energy and forces are
        // continuous across them, so the equations stay the same.
        .filter(|(k, _)| k.is_t1() && *k != Counter::T1Deferred)
        .map(|c| c.1)
        .sum()
}

fn dof_positions(sim: &Simulation) -> Vec<Vec2> {
    let snap = sim.snapshot();
    match sim.model().n_dof() == snap.centres.len() {
        true => snap.centres,
        false => snap.vertices,
    }
}

fn rms_distance(a: &[Vec2], b: &[Vec2], bx: tissue_models::PeriodicBox) -> f64 {
    (a.iter()
        .zip(b)
        .map(|(p, q)| bx.delta(*p, *q).norm_squared())
        .sum::<f64>()
        / a.len() as f64)
        .sqrt()
}

/// Least-squares slope of ln y against ln x (NaN when it cannot be fitted).
fn order(points: &[(f64, f64)]) -> f64 {
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    linear_fit(&lx, &ly).map_or(f64::NAN, |(slope, _)| slope)
}

/// The report for `scene` with horizon `horizon` (shortened to end before
/// the reference's first topology change), written into `out`.
pub fn report(scene: &Scene, horizon: f64, replicas: usize, out: &Path) -> Result<Report> {
    let replicas = replicas.max(1);
    let starts: Vec<(State, tissue_models::PeriodicBox)> =
        crate::runner::replicas::replica_scenes(&{
            let mut s = scene.clone();
            s.run.replicas = replicas as u32;
            s
        })
        .iter()
        .map(|s| -> Result<_> {
            let mut sim = Simulation::new(s)?;
            sim.relax(&mut |_| {})?;
            Ok((sim.checkpoint().clone(), sim.model().periodic_box()))
        })
        .collect::<Result<_>>()?;
    let (start, bx) = (&starts[0].0, starts[0].1);
    let dt_ref = scene.run.dt / REFINE as f64;
    let coarsest = dt_ref * LADDER[LADDER.len() - 1] as f64;
    // Halve the horizon (in whole coarsest steps) until the reference of
    // replica 0 keeps its topology (strong errors need the same equations).
    let mut h = (horizon / coarsest).floor().max(1.0) * coarsest;
    let reference = loop {
        let r = run_from(&with(scene, Integrator::Heun, dt_ref, 1, h)?, start)?;
        if !r.changed {
            break r;
        }
        if h <= coarsest {
            bail!("the topology changes within one coarsest step ({coarsest}): no horizon is free of T1s; lower run.dt");
        }
        h = ((h / 2.0) / coarsest).floor().max(1.0) * coarsest;
    };
    // Weak errors over the whole requested horizon (topology changes are
    // part of the dynamics there), in whole coarsest steps.
    let weak_horizon = (horizon / coarsest).round().max(1.0) * coarsest;
    let mut ref_energy = Vec::new();
    let mut ref_msd = Vec::new();
    for (s, _) in &starts {
        let r = run_from(&with(scene, Integrator::Heun, dt_ref, 1, weak_horizon)?, s)?;
        ref_energy.push(r.energy);
        ref_msd.push(r.msd);
    }
    let mut points = Vec::new();
    for integrator in Integrator::ALL {
        for k in LADDER {
            let dt = dt_ref * k as f64;
            let strong = run_from(&with(scene, integrator, dt, k, h)?, start)?;
            let sc = with(scene, integrator, dt, k, weak_horizon)?;
            let runs: Vec<Run> = starts
                .iter()
                .map(|(s, _)| run_from(&sc, s))
                .collect::<Result<_>>()?;
            let energy: Vec<f64> = runs.iter().map(|r| r.energy).collect();
            let msd: Vec<f64> = runs.iter().map(|r| r.msd).collect();
            let (we, we_se) = relative_difference(&energy, &ref_energy);
            let (wm, wm_se) = relative_difference(&msd, &ref_msd);
            points.push(Point {
                integrator,
                dt,
                strong_error: rms_distance(&strong.positions, &reference.positions, bx),
                seconds: strong.seconds,
                weak_error_energy: we,
                weak_error_energy_se: we_se,
                weak_error_msd: wm,
                weak_error_msd_se: wm_se,
            });
        }
    }
    let orders = Integrator::ALL
        .iter()
        .map(|&i| {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.integrator == i && p.strong_error > 0.0)
                .map(|p| (p.dt, p.strong_error))
                .collect();
            (i, order(&pts))
        })
        .collect();
    let report = Report {
        dt_ref,
        horizon: h,
        weak_horizon,
        replicas,
        points,
        orders,
    };
    create_run_dir(out)?;
    write_json(&out.join("accuracy.json"), &report)?;
    write_atomic(&out.join("accuracy.md"), markdown(&report).as_bytes())?;
    let series = Integrator::ALL
        .iter()
        .map(|&i| {
            let points = report
                .points
                .iter()
                .filter(|p| p.integrator == i)
                .map(|p| (p.seconds, p.strong_error))
                .collect();
            Series::markers(i.name(), points)
        })
        .collect();
    write_plot(
        &out.join("accuracy"),
        &Plot {
            title: "strong error against wall time".into(),
            x: Axis::log("wall time (s)"),
            y: Axis::log("strong error (relative)"),
            series,
        },
    )?;
    Ok(report)
}

/// The report as a Markdown table.
pub fn markdown(r: &Report) -> String {
    let mut t = format!(
        "reference: Heun at dt = {:.3e}; strong errors at t = {:.4} after relaxation, weak \
         errors at t = {:.4}, relative, over {} replicas, +- standard error\n\n\
         | integrator | dt | strong error | weak error, energy | weak error, MSD | wall seconds |\n\
         | --- | --- | --- | --- | --- | --- |\n",
        r.dt_ref, r.horizon, r.weak_horizon, r.replicas
    );
    for p in &r.points {
        t.push_str(&format!(
            "| {} | {:.5} | {:.3e} | {:.2e} +- {:.1e} | {:.2e} +- {:.1e} | {:.4} |\n",
            p.integrator,
            p.dt,
            p.strong_error,
            p.weak_error_energy,
            p.weak_error_energy_se,
            p.weak_error_msd,
            p.weak_error_msd_se,
            p.seconds
        ));
    }
    for (i, o) in &r.orders {
        t.push_str(&format!("\nfitted strong order, {i}: {o:.2}"));
    }
    t.push('\n');
    t
}
