//! `tissue run [SCENE]`: one scene (or its replicas) into a run directory,
//! or a stopped run continued from its checkpoint (`--resume`).

use super::{failure, fresh_out, input_error, owns_run_entry, read_or_write_error};
use crate::runner::replicas;
use crate::runner::{run_scene, Resumable, RunOptions, Status, Summary, INTERRUPTED};
use crate::scene::Scene;
use crate::simulation::Simulation;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `tissue run`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: super::SceneArgs,
    /// Continue the stopped or interrupted run in this directory from its
    /// checkpoint (no scene, --out or --set with it).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["scene", "out", "set", "force"])]
    resume: Option<PathBuf>,
    /// Stop after this step of the run proper, with a checkpoint, to be
    /// continued with --resume (runs in pieces; status `incomplete`).
    #[arg(long, value_name = "STEP", value_parser = step_number)]
    stop_after: Option<u64>,
    /// Start from the final state of the run in this directory (the same as
    /// --set run.initial=RUN_DIR).
    #[arg(long, value_name = "RUN_DIR", conflicts_with = "resume")]
    from: Option<PathBuf>,
}

/// A step of the run proper for `--stop-after`: a whole number from 1
/// (step 0 never comes, so a run asked to stop there would not stop).
fn step_number(text: &str) -> Result<u64, String> {
    match text.parse::<u64>() {
        Ok(0) => Err("steps of the run proper count from 1".into()),
        Ok(n) => Ok(n),
        Err(_) => Err("not a step number (a whole number from 1)".into()),
    }
}

/// Runs `tissue run`.
pub fn main(mut args: Args) -> ExitCode {
    if let Some(dir) = &args.from {
        let dir = dir.display().to_string();
        args.scene.set.push(format!("run.initial={dir:?}"));
    }
    let options = RunOptions {
        threads: None,
        stop_after: args.stop_after,
        quiet: false,
        interrupt: None,
    };
    if let Some(run_dir) = args.resume {
        let resumable = match Resumable::open(&run_dir) {
            Ok(r) => r,
            Err(e) => return read_or_write_error(e),
        };
        // A step the run has passed would never come: the run would go on
        // to its end (hours, perhaps) instead of stopping.
        let done = resumable.steps_done();
        if let Some(stop) = args.stop_after.filter(|&s| s <= done) {
            return input_error(format!(
                "--stop-after {stop}: the run in {} is at step {done} already; give a later \
                 step, or leave --stop-after out to run it to its end",
                run_dir.display()
            ));
        }
        return match resumable.run(options) {
            Ok((s, _)) => report(&s, &run_dir),
            Err(e) => failure(e),
        };
    }
    let (scene, source) = match args.scene.load() {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    // The initial states first: a bad one is bad input, before anything
    // is written.
    let built = match scene.run.replicas {
        1 => Simulation::new(&scene).map(|s| Built::One(Box::new(s))),
        _ => replicas::build(&scene).map(Built::Replicas),
    };
    let built = match built {
        Ok(b) => b,
        Err(e) => return input_error(e),
    };
    let (force, kind) = (args.scene.force, scene.model.kind.name());
    let out = match fresh_out(args.scene.out, kind, force, owns_run_entry) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let sim = match built {
        Built::Replicas(sims) => return run_replicas(&scene, sims, &out, &source),
        Built::One(sim) => sim,
    };
    match run_scene(&scene, *sim, &out, &source, options) {
        Ok(s) => report(&s, &out),
        Err(e) => failure(e),
    }
}

/// The short human summary of a run, and its exit status: 0 complete or
/// stopped as asked, 1 failed, 130 interrupted.
fn report(s: &Summary, out: &Path) -> ExitCode {
    // The console follows the summary: a model without T1s (the SPV) has
    // no T1 count there, and none here.
    let t1s = s
        .counters
        .get(tissue_models::Counter::T1Count.name())
        .map_or(String::new(), |n| format!(", {n} T1s"));
    println!(
        "{}: {} cells, {} steps of dt = {} in {:.2} s ({:.0} steps/s, {:.3} us per cell-step){t1s}",
        s.model,
        s.n_cells,
        s.steps,
        s.dt,
        s.loop_seconds,
        s.steps_per_second,
        s.microseconds_per_cell_step,
    );
    // A failed run's state is the broken one (summary.json keeps its
    // figures); its last checked state is in last_valid/.
    if s.status != Status::Failed {
        println!(
            "end: energy per cell {:.5}, mean shape index {:.4}",
            s.energy_per_cell, s.mean_shape_index
        );
    }
    if let Some(st) = &s.observables.stationarity {
        println!("stationarity: {} ({})", st.verdict.name(), st.reason);
    }
    println!("results in {}", out.display());
    match s.status {
        Status::Failed => {
            eprintln!(
                "error: the run failed: {}",
                s.error.as_deref().unwrap_or("?")
            );
            ExitCode::from(1)
        }
        Status::Interrupted => {
            eprintln!(
                "interrupted after step {}; continue with: tissue run --resume {}",
                s.steps,
                out.display()
            );
            ExitCode::from(130)
        }
        Status::Incomplete => {
            println!(
                "stopped after step {} as asked; continue with: tissue run --resume {}",
                s.steps,
                out.display()
            );
            ExitCode::SUCCESS
        }
        Status::Complete => ExitCode::SUCCESS,
    }
}

/// The initial state of a run, or those of its replicas.
enum Built {
    One(Box<Simulation>),
    Replicas(Vec<(Scene, Simulation)>),
}

/// `tissue run` of a scene with `run.replicas > 1`.
fn run_replicas(
    scene: &Scene,
    sims: Vec<(Scene, Simulation)>,
    out: &Path,
    source: &str,
) -> ExitCode {
    match replicas::run_replicas(scene, sims, out, source, None) {
        Ok(failed) => {
            println!(
                "{}: {} replicas of {} cells, {} failed; results in {}",
                scene.model.kind.name(),
                scene.run.replicas,
                scene.model.n_cells,
                failed,
                out.display()
            );
            if failed > 0 {
                eprintln!("error: {failed} replicas failed (see their summary.json)");
                return ExitCode::from(1);
            }
            if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
                eprintln!(
                    "interrupted: each replica is checkpointed; continue one with tissue run --resume {}/replicas/rNNN",
                    out.display()
                );
                return ExitCode::from(130);
            }
            ExitCode::SUCCESS
        }
        Err(e) => failure(e),
    }
}
