//! `tissue accuracy [SCENE]`: a work-precision report of the integrators.
//!
//! From one relaxed state (the scene's relaxation, handed over as a
//! checkpoint), each integrator runs with a ladder of steps
//! `dt_i = dt_ref * k_i` whose noise increments are sums of the `k_i`
//! increments of the reference grid (`run.noise_substeps`), so every run
//! follows the reference's Brownian path, polarity noise included. The
//! strong error of a run is the RMS distance of its degrees of freedom to
//! those of the reference (Heun at `dt_ref`) at the horizon; the horizon
//! ends before the reference's first topology change (T1, fold repair,
//! Delaunay flip), so that every run integrates the same equations. Each
//! error is reported against the measured wall time of its run, and the
//! order of convergence is fitted per integrator.

use crate::observe::write::log10_points;
use crate::output::{create_run_dir, write_atomic, write_json};
use crate::plot::{write_plot, Plot, Series};
use crate::scene::Scene;
use crate::simulation::{Checkpoint, Simulation};
use anyhow::{bail, Result};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use tissue_models::Vec2;

/// Ratios of the ladder's steps to the reference step.
pub const LADDER: [u64; 5] = [2, 4, 8, 16, 32];
/// The reference step is the scene's `dt` divided by this.
pub const REFINE: u64 = 16;

/// One point of the report.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    /// Integrator.
    pub integrator: &'static str,
    /// Time step.
    pub dt: f64,
    /// Strong error at the horizon (RMS over degrees of freedom).
    pub strong_error: f64,
    /// Wall time of the run (s).
    pub seconds: f64,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Reference step.
    pub dt_ref: f64,
    /// Horizon after the relaxation (time units).
    pub horizon: f64,
    /// Every run.
    pub points: Vec<Point>,
    /// Fitted order of the strong error, per integrator.
    pub orders: Vec<(&'static str, f64)>,
}

fn with(scene: &Scene, integrator: &str, dt: f64, substeps: u64, horizon: f64) -> Result<Scene> {
    let mut s = scene.clone();
    s.run.integrator = match integrator {
        "heun" => crate::integrator::Integrator::Heun,
        _ => crate::integrator::Integrator::Euler,
    };
    s.run.dt = dt;
    s.run.noise_substeps = substeps;
    s.run.duration = horizon;
    s.t1.interval = s.t1.interval.max(dt);
    s.observe = Default::default();
    s.trajectory = None;
    s.validate()?;
    Ok(s)
}

/// Runs `scene` from `start` for its whole duration; returns the positions
/// of its degrees of freedom, the wall time and whether the topology changed.
fn run_from(scene: &Scene, start: &str) -> Result<(Vec<Vec2>, f64, bool)> {
    let checkpoint: Checkpoint = serde_json::from_str(start)?;
    let mut sim = Simulation::resume(scene, checkpoint, Path::new("."));
    let before = topology_changes(&sim);
    let t = Instant::now();
    for step in 1..=scene.steps() {
        sim.step(step)?;
    }
    let seconds = t.elapsed().as_secs_f64();
    let changed = topology_changes(&sim) != before;
    Ok((dof_positions(&sim), seconds, changed))
}

fn topology_changes(sim: &Simulation) -> u64 {
    sim.model()
        .counters()
        .iter()
        .filter(|(k, _)| *k != "t1_deferred")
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

/// Least-squares slope of ln y against ln x.
fn order(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// The report for `scene` with horizon `horizon` (shortened to end before
/// the reference's first topology change), written into `out`.
pub fn accuracy(scene: &Scene, horizon: f64, out: &Path) -> Result<Report> {
    let mut sim = Simulation::new(scene)?;
    sim.relax(&mut |_| {})?;
    let start = serde_json::to_string(&sim.checkpoint())?;
    let bx = sim.model().periodic_box();
    let dt_ref = scene.run.dt / REFINE as f64;
    let coarsest = dt_ref * LADDER[LADDER.len() - 1] as f64;
    // Halve the horizon (in whole coarsest steps) until the reference keeps
    // its topology.
    let mut h = (horizon / coarsest).floor().max(1.0) * coarsest;
    let reference = loop {
        let (p, _, changed) = run_from(&with(scene, "heun", dt_ref, 1, h)?, &start)?;
        if !changed {
            break p;
        }
        if h <= coarsest {
            bail!("the topology changes within one coarsest step ({coarsest}): no horizon is free of T1s; lower run.dt");
        }
        h = ((h / 2.0) / coarsest).floor().max(1.0) * coarsest;
    };
    let mut points = Vec::new();
    for integrator in ["euler", "heun"] {
        for k in LADDER {
            let dt = dt_ref * k as f64;
            let (p, seconds, _) = run_from(&with(scene, integrator, dt, k, h)?, &start)?;
            points.push(Point {
                integrator,
                dt,
                strong_error: rms_distance(&p, &reference, bx),
                seconds,
            });
        }
    }
    let orders = ["euler", "heun"]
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
        points,
        orders,
    };
    create_run_dir(out)?;
    write_json(&out.join("accuracy.json"), &report)?;
    write_atomic(&out.join("accuracy.md"), markdown(&report).as_bytes())?;
    let series = ["euler", "heun"]
        .iter()
        .map(|&i| {
            let (t, e): (Vec<f64>, Vec<f64>) = report
                .points
                .iter()
                .filter(|p| p.integrator == i)
                .map(|p| (p.seconds, p.strong_error))
                .unzip();
            Series {
                label: i.into(),
                points: log10_points(&t, &e, true),
                guide: false,
            }
        })
        .collect();
    write_plot(
        &out.join("accuracy"),
        &Plot {
            title: "strong error against wall time".into(),
            x_label: "log10 wall seconds".into(),
            y_label: "log10 strong error".into(),
            series,
        },
    )?;
    Ok(report)
}

/// The report as a Markdown table.
pub fn markdown(r: &Report) -> String {
    let mut t = format!(
        "reference: Heun at dt = {:.3e}, horizon {:.4} after relaxation\n\n\
         | integrator | dt | strong error | wall seconds |\n| --- | --- | --- | --- |\n",
        r.dt_ref, r.horizon
    );
    for p in &r.points {
        t.push_str(&format!(
            "| {} | {:.5} | {:.3e} | {:.4} |\n",
            p.integrator, p.dt, p.strong_error, p.seconds
        ));
    }
    for (i, o) in &r.orders {
        t.push_str(&format!("\nfitted strong order, {i}: {o:.2}"));
    }
    t.push('\n');
    t
}
