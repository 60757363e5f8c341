//! `tissue analyze RUN_DIR`: the dynamics observables recomputed from a
//! saved trajectory, with the settings of the run's `[observe.dynamics]`
//! (defaults when it had none) and the trajectory's frame interval.
//! With `[cycling]` the tracers are followed, as in the run.
//! Frames are read one chunk at a time, so memory stays at one chunk plus
//! the accumulator.

use super::{input_error, make_room, read_or_write_error};
use crate::io::frames::RunTrajectory;
use crate::io::run_dir::{check_fresh_run_dir, create_run_dir, write_json};
use crate::io::trajectory::{chunk_dirs, read_chunk};
use crate::observe::write::write_observables;
use crate::observe::{
    accumulator_for, stationarity_of, summarise_dynamics, tracked_cells, Observables,
};
use crate::scene::Scene;
use crate::stats::plain;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;
use tissue_models::PeriodicBox;

#[derive(Serialize)]
struct AnalysisSummary<'a> {
    source: String,
    chunks: usize,
    frames: u64,
    frame_interval: f64,
    #[serde(flatten)]
    observables: &'a crate::observe::ObservablesSummary,
}

/// Analyses `run_dir`'s trajectory into `out` (which must be fresh).
pub fn analyze(run_dir: &Path, out: &Path) -> Result<Observables> {
    check_fresh_run_dir(out).map_err(anyhow::Error::msg)?;
    let scene = Scene::from_file(&run_dir.join("scene.toml"), &[])
        .with_context(|| format!("{} is not a run directory", run_dir.display()))?;
    let config = scene.observe.dynamics.clone().unwrap_or_default();
    let chunks = chunk_dirs(run_dir)?;
    if chunks.is_empty() {
        bail!(
            "{}: the trajectory has no complete chunk",
            run_dir.display()
        );
    }
    // Frame count and interval from the times, chunk by chunk.
    let mut times = Vec::new();
    for c in &chunks {
        times.extend(read_chunk(c)?.into_iter().map(|f| f.time));
    }
    if times.len() < 3 {
        bail!(
            "the trajectory has {} frames; at least 3 are needed",
            times.len()
        );
    }
    let interval = times[1] - times[0];
    if let Some(w) = times
        .windows(2)
        .find(|w| ((w[1] - w[0]) - interval).abs() > 1e-9 * interval.max(1.0))
    {
        bail!(
            "frames are not evenly spaced: {} to {} after an interval of {interval}",
            w[0],
            w[1]
        );
    }
    let mut acc = accumulator_for(&config, interval, times.len() as u64 - 1);
    let (lx, ly) = scene.box_sides();
    let bx = PeriodicBox::new(lx, ly);
    let mut tracked = tracked_cells(&scene);
    for c in &chunks {
        for f in read_chunk(c)? {
            tracked
                .sample(bx, &f.tags, &f.centres, &mut acc)
                .map_err(|e| {
                    anyhow::anyhow!(
                        "{}: tags.npy and centres.npy of the frame at t = {}: {e}",
                        c.display(),
                        f.time
                    )
                })?;
        }
    }
    let mut obs = Observables::default();
    summarise_dynamics(acc.curves(), &config, &mut obs);
    // Frames hold positions only: the two-time test without the energy.
    obs.summary.stationarity = stationarity_of(&acc, None, &obs.summary);
    create_run_dir(out)?;
    write_observables(out, &obs)?;
    write_json(
        &out.join("analysis.json"),
        &AnalysisSummary {
            source: run_dir.display().to_string(),
            chunks: chunks.len(),
            frames: times.len() as u64,
            frame_interval: interval,
            observables: &obs.summary,
        },
    )?;
    Ok(obs)
}

/// Arguments of `tissue analyze`.
#[derive(clap::Args)]
pub struct Args {
    /// Run directory with a `trajectory/`.
    run_dir: PathBuf,
    /// Output directory (must not exist or be empty); default RUN_DIR/analysis.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the results of an earlier `tissue analyze` there.
    #[arg(long)]
    force: bool,
}

/// What `tissue analyze` writes into its directory (for `--force`).
fn owns(name: &str) -> bool {
    matches!(name, "observables" | "plots" | "analysis.json") || name.contains(".partial.")
}

/// Runs `tissue analyze`.
pub fn main(args: Args) -> ExitCode {
    let out = args.out.unwrap_or_else(|| args.run_dir.join("analysis"));
    if let Err(e) = RunTrajectory::open(&args.run_dir, "`tissue analyze`") {
        return input_error(e);
    }
    if let Err(e) = make_room(&out, args.force, owns) {
        return input_error(e);
    }
    match analyze(&args.run_dir, &out) {
        Ok(obs) => {
            let s = &obs.summary;
            println!(
                "tau_alpha {}, D {}; results in {}",
                s.tau_alpha.flatten().map_or("not reached".into(), plain),
                s.diffusion_fit
                    .as_ref()
                    .map_or("not fitted".into(), |f| plain(f.diffusion)),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => read_or_write_error(e),
    }
}
