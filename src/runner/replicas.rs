//! Independent replicas of one scene, run in parallel, and their averages.
//!
//! Replica `r` runs the scene with seed `seed` (r = 0) or a seed drawn from
//! the counter-based generator keyed by (seed, r) (r > 0), single-threaded,
//! into `replicas/rNNN/` (a complete run directory each). The top-level
//! `summary.json` keeps every replica's scalars and adds, for each scalar,
//! the mean and standard error over the replicas where it exists, and the
//! scalars of the replica-averaged curves (`observables/*_mean.npy`,
//! `*_se.npy`), which is how the paper averages its 10 systems per state
//! point.

use crate::io::meta::write_meta;
use crate::io::plot::{write_dynamics_plots, DynamicsCurve, DynamicsFigures};
use crate::io::run_dir::{create_run_dir, write_atomic, write_json, write_npy};
use crate::observe::analysis::{diffusion, tau_alpha, Diffusion};
use crate::observe::dynamics::DynamicsCurves;
use crate::observe::{Observables, ObservablesSummary};
use crate::runner::{run_scene_with, RunOptions, Status, Summary};
use crate::scene::{Scene, SceneError};
use crate::simulation::Simulation;
use crate::stats::{mean_se, replica_seed, MeanSe};
use anyhow::Result;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// The scenes of every replica: the scene with its replica seed, one replica.
pub fn replica_scenes(scene: &Scene) -> Vec<Scene> {
    (0..scene.run.replicas)
        .map(|r| {
            let mut s = scene.clone();
            s.seed = replica_seed(scene.seed, r);
            s.run.replicas = 1;
            s
        })
        .collect()
}

/// `summary.json` of a replicated run.
#[derive(Serialize)]
struct ReplicasSummary {
    status: Status,
    replicas: usize,
    failed: usize,
    wall_seconds: f64,
    /// tau_alpha of the replica-averaged drift-removed Q(t).
    tau_alpha_of_mean: Option<f64>,
    /// Diffusive tail of the replica-averaged drift-removed MSD.
    diffusion_fit_of_mean: Option<Diffusion>,
    /// Mean and standard error of the per-replica values.
    tau_alpha: Option<MeanSe>,
    diffusion: Option<MeanSe>,
    long_time_alpha: Option<MeanSe>,
    t1_rate: Option<MeanSe>,
    mean_shape_index: Option<MeanSe>,
    steps_per_second: Option<MeanSe>,
    per_replica: Vec<ReplicaEntry>,
}

#[derive(Serialize)]
struct ReplicaEntry {
    seed: u64,
    dir: String,
    status: Status,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    #[serde(flatten)]
    observables: ObservablesSummary,
    t1_rate: f64,
    mean_shape_index: f64,
    steps_per_second: f64,
}

/// Builds every replica's initial state (a bad seed is a scene error, before
/// anything is written).
pub fn build(scene: &Scene) -> Result<Vec<(Scene, Simulation)>, SceneError> {
    replica_scenes(scene)
        .into_par_iter()
        .map(|s| Simulation::new(&s).map(|sim| (s, sim)))
        .collect()
}

/// Runs the replicas into `out`; returns the number that failed.
/// `interrupt` stops them as [`crate::runner::INTERRUPTED`] does
/// ([`RunOptions::interrupt`]).
pub fn run_replicas(
    scene: &Scene,
    sims: Vec<(Scene, Simulation)>,
    out: &Path,
    scene_source: &str,
    interrupt: Option<Arc<AtomicBool>>,
) -> Result<usize> {
    let wall = Instant::now();
    create_run_dir(out)?;
    write_atomic(&out.join("scene.toml"), scene.to_toml().as_bytes())?;
    write_meta(out, scene, scene_source)?;
    let results: Vec<(u64, String, Summary, Observables)> = sims
        .into_par_iter()
        .enumerate()
        .map(|(r, (s, sim))| {
            let dir = format!("replicas/r{r:03}");
            let (summary, obs) = run_scene_with(
                &s,
                sim,
                &out.join(&dir),
                scene_source,
                RunOptions {
                    threads: Some(1),
                    interrupt: interrupt.clone(),
                    ..Default::default()
                },
            )?;
            Ok((s.seed, dir, summary, obs))
        })
        .collect::<Result<_>>()?;
    let failed = results.iter().filter(|r| r.2.error.is_some()).count();
    // Replicas stopped by a signal are resumable one by one
    // (`tissue run --resume OUT/replicas/rNNN`); the averages then need a
    // new replicated run: they are not redone from the resumed replicas.
    let stopped = results.iter().filter(|r| r.2.status.resumable()).count();
    let per = |f: &dyn Fn(&Summary) -> Option<f64>| {
        mean_se(&results.iter().filter_map(|r| f(&r.2)).collect::<Vec<_>>())
    };
    let curves: Vec<&DynamicsCurves> = results
        .iter()
        .filter_map(|r| r.3.dynamics.as_ref())
        .collect();
    let averaged = average_curves(&curves);
    let (tau_of_mean, fit_of_mean) = match &averaged {
        Some((m, _)) => {
            let min_origins = scene.observe.dynamics.as_ref().map_or(1, |d| d.min_origins);
            (
                tau_alpha(&m.lag, &m.overlap_com_removed),
                diffusion(&m.lag, &m.msd_com_removed, &m.origins, min_origins),
            )
        }
        None => (None, None),
    };
    if let Some((mean, se)) = &averaged {
        write_averaged(out, mean, se)?;
    }
    let summary = ReplicasSummary {
        status: match (failed, stopped) {
            (0, 0) => Status::Complete,
            (0, _) => Status::Interrupted,
            _ => Status::Failed,
        },
        replicas: results.len(),
        failed,
        wall_seconds: wall.elapsed().as_secs_f64(),
        tau_alpha_of_mean: tau_of_mean,
        diffusion_fit_of_mean: fit_of_mean,
        tau_alpha: per(&|s| s.observables.tau_alpha.flatten()),
        diffusion: per(&|s| s.observables.diffusion_fit.as_ref().map(|f| f.diffusion)),
        long_time_alpha: per(&|s| {
            s.observables
                .diffusion_fit
                .as_ref()
                .map(|f| f.long_time_alpha)
        }),
        t1_rate: per(&|s| Some(s.t1_rate)),
        mean_shape_index: per(&|s| Some(s.mean_shape_index)),
        steps_per_second: per(&|s| Some(s.steps_per_second)),
        per_replica: results
            .into_iter()
            .map(|(seed, dir, s, _)| ReplicaEntry {
                seed,
                dir,
                status: s.status,
                error: s.error,
                observables: s.observables,
                t1_rate: s.t1_rate,
                mean_shape_index: s.mean_shape_index,
                steps_per_second: s.steps_per_second,
            })
            .collect(),
    };
    write_json(&out.join("summary.json"), &summary)?;
    Ok(failed)
}

/// Element-wise mean and standard error of curves measured at the same lags
/// (`None` without curves or when the lags differ).
fn average_curves(curves: &[&DynamicsCurves]) -> Option<(DynamicsCurves, DynamicsCurves)> {
    let first = curves.first()?;
    let len = curves.iter().map(|c| c.lag.len()).min()?;
    if curves.iter().any(|c| c.lag[..len] != first.lag[..len]) {
        return None;
    }
    let column = |f: &dyn Fn(&DynamicsCurves) -> &Vec<f64>| -> (Vec<f64>, Vec<f64>) {
        (0..len)
            .map(|k| {
                let v: Vec<f64> = curves.iter().map(|c| f(c)[k]).collect();
                let m = mean_se(&v).expect("at least one curve");
                (m.mean, m.se)
            })
            .unzip()
    };
    let (msd, msd_se) = column(&|c| &c.msd);
    let (overlap, overlap_se) = column(&|c| &c.overlap);
    let (msd_c, msd_c_se) = column(&|c| &c.msd_com_removed);
    let (q_c, q_c_se) = column(&|c| &c.overlap_com_removed);
    let origins: Vec<u64> = (0..len)
        .map(|k| curves.iter().map(|c| c.origins[k]).sum())
        .collect();
    let lag = first.lag[..len].to_vec();
    Some((
        DynamicsCurves {
            lag: lag.clone(),
            msd,
            overlap,
            msd_com_removed: msd_c,
            overlap_com_removed: q_c,
            origins: origins.clone(),
        },
        DynamicsCurves {
            lag,
            msd: msd_se,
            overlap: overlap_se,
            msd_com_removed: msd_c_se,
            overlap_com_removed: q_c_se,
            origins,
        },
    ))
}

fn write_averaged(out: &Path, mean: &DynamicsCurves, se: &DynamicsCurves) -> Result<()> {
    let dir = out.join("observables");
    std::fs::create_dir_all(&dir)?;
    let v = |name: &str, x: &[f64]| write_npy(&dir.join(format!("{name}.npy")), &[x.len()], x);
    v("lag", &mean.lag)?;
    v("msd_mean", &mean.msd)?;
    v("msd_se", &se.msd)?;
    v("msd_com_removed_mean", &mean.msd_com_removed)?;
    v("msd_com_removed_se", &se.msd_com_removed)?;
    v("overlap_mean", &mean.overlap)?;
    v("overlap_se", &se.overlap)?;
    v("overlap_com_removed_mean", &mean.overlap_com_removed)?;
    v("overlap_com_removed_se", &se.overlap_com_removed)?;
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots)?;
    let mut curve = DynamicsCurve::new(
        "mean over replicas (band: ±1 standard error)",
        &mean.lag,
        &mean.msd_com_removed,
        &mean.overlap_com_removed,
    );
    curve.se = Some([&se.msd_com_removed, &se.overlap_com_removed]);
    write_dynamics_plots(
        &DynamicsFigures {
            msd: plots.join("msd_mean"),
            overlap: plots.join("overlap_mean"),
            exponent: None,
            titles: [
                "replica-averaged MSD (drift removed)".into(),
                "replica-averaged Q(t) (drift removed)".into(),
                String::new(),
            ],
            time: "time t".into(),
            slope_one: true,
        },
        &[curve],
    )
}
