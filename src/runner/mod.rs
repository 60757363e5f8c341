//! One whole run, scene to run directory: what `tissue run` does.
//!
//! Layout of a run directory:
//!
//! * `scene.toml`: the resolved scene (every default filled in, overrides applied);
//! * `meta.json`: program version, git revision, seed, date, command line;
//! * `summary.json`: status, sizes, timings and end-of-run observables;
//! * `final/`: the final state as `.npy` arrays (see [`crate::io::run_dir::write_state`]).

pub mod replicas;
mod summary;

pub use summary::{read_summary, summarise, Status, Summary, SummaryRecord};
use tissue_models::Tissue;

use crate::io::meta::{scene_hash, write_meta};
use crate::io::run_dir::{
    create_run_dir, write_atomic, write_json, write_npy, write_state, PartialDir,
};
use crate::io::snapshot::write_snapshot;
use crate::io::trajectory::{chunk_dir, read_chunk_shapes, TrajectoryWriter};
use crate::observe::write::write_observables;
use crate::observe::Observables;
use crate::scene::Scene;
use crate::simulation::{Control, Failure, Outcome, RunError, Simulation, State};
use crate::trigger::{Trigger, WallTrigger};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Set by SIGINT or SIGTERM (the CLI installs the handler): the running
/// loop checkpoints at the next step and stops, marking the run
/// `interrupted`.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// How to drive a run beyond what its scene says.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Worker threads (default: `RAYON_NUM_THREADS` or all cores).
    pub threads: Option<usize>,
    /// Stop after this step of the run proper, checkpointed (status
    /// `incomplete`), to be continued with `--resume`.
    pub stop_after: Option<u64>,
    /// No progress bar (runs side by side in one terminal: a sweep).
    pub quiet: bool,
    /// A flag of the caller's that stops the run as [`INTERRUPTED`] does
    /// (checkpointed, status `interrupted`), for callers that must not
    /// install a process-wide signal handler (the Python module).
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// `checkpoint.json`: the simulation state and the timings so far.
#[derive(serde::Serialize, serde::Deserialize)]
struct CheckpointFile<S> {
    /// [`CHECKPOINT_FORMAT`].
    format: u32,
    /// The hash of the scene the state was written for
    /// ([`crate::io::meta::scene_hash`]; absent in checkpoints written
    /// before it was recorded).
    #[serde(default)]
    scene_hash: Option<String>,
    relax_seconds: f64,
    loop_seconds: f64,
    state: S,
}

/// The layout of `checkpoint.json` (2: the state is [`State`] whole).
const CHECKPOINT_FORMAT: u32 = 2;

/// Runs `scene` into `out` (which must not exist or be empty). Bad input must
/// have been rejected before: the scene is valid and the simulation built.
/// Returns the summary; a run that became invalid is reported in the
/// summary (status `"failed"`), not as an `Err`.
pub fn run_scene(
    scene: &Scene,
    sim: Simulation,
    out: &Path,
    scene_source: &str,
    options: RunOptions,
) -> Result<Summary> {
    run_scene_with(scene, sim, out, scene_source, options).map(|(s, _)| s)
}

/// [`run_scene`], returning the observables too.
pub fn run_scene_with(
    scene: &Scene,
    mut sim: Simulation,
    out: &Path,
    scene_source: &str,
    options: RunOptions,
) -> Result<(Summary, Observables)> {
    let wall = Instant::now();
    create_run_dir(out)?;
    write_atomic(&out.join("scene.toml"), scene.to_toml().as_bytes())?;
    write_meta(out, scene, scene_source)?;
    if let Some(t) = &scene.trajectory {
        let every = Trigger::every_time(t.every, scene.run.dt);
        sim.set_trajectory(TrajectoryWriter::new(out, every, t.chunk_frames as usize)?);
    }
    run_loop(scene, sim, out, options, None, wall)
}

/// A stopped run read back from its directory, ready to continue: what
/// `tissue run --resume` checks before it runs anything (an error here is
/// bad input, not a fault of the run).
pub struct Resumable {
    run_dir: std::path::PathBuf,
    scene: Scene,
    file: CheckpointFile<State>,
}

impl Resumable {
    /// The run in `run_dir`, whose summary must say it stopped (or which
    /// has no summary: killed, or stopped by a write error before it),
    /// with its scene and checkpoint.
    pub fn open(run_dir: &Path) -> Result<Self> {
        if !run_dir.is_dir() {
            bail!(
                "{} {}: --resume takes the directory of a stopped run",
                run_dir.display(),
                if run_dir.exists() {
                    "is a file, not a directory"
                } else {
                    "does not exist"
                }
            );
        }
        match read_summary(run_dir)?.map(|s| s.status) {
            Some(s) if s.resumable() => {}
            Some(other) => bail!(
                "{}: the run is {other}, there is nothing to resume",
                run_dir.display()
            ),
            None if run_dir.join("checkpoint.json").exists() => {}
            None => bail!(
                "{}: no summary.json of a stopped run and no checkpoint.json",
                run_dir.display()
            ),
        }
        Self::open_checkpoint(run_dir)
    }

    /// The run in `run_dir` from its `checkpoint.json`, whatever its
    /// summary says (a run killed outright has none): what a sweep does
    /// with a point that was running when it was killed.
    pub fn open_checkpoint(run_dir: &Path) -> Result<Self> {
        let scene_file = run_dir.join("scene.toml");
        let scene = Scene::from_file(&scene_file, &[])?;
        let path = run_dir.join("checkpoint.json");
        if !path.is_file() && run_dir.join("final").is_dir() {
            bail!(
                "{} has no checkpoint.json: the run is complete (a complete run keeps none; its \
                 final state is in final/)",
                run_dir.display()
            );
        }
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let file: CheckpointFile<State> = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a checkpoint", path.display()))?;
        if file.format != CHECKPOINT_FORMAT {
            bail!(
                "{}: checkpoint format {} is not this program's ({CHECKPOINT_FORMAT})",
                path.display(),
                file.format
            );
        }
        let expected = scene_hash(&scene);
        if file.scene_hash.as_ref().is_some_and(|h| *h != expected) {
            bail!(
                "{} was written for another scene than {} (scene hash {}, this scene's {expected})",
                path.display(),
                scene_file.display(),
                file.scene_hash.unwrap_or_default()
            );
        }
        if let Err(why) = file.state.check_against(&scene) {
            bail!(
                "{} does not fit {}: {why}",
                path.display(),
                scene_file.display()
            );
        }
        // The chunks written before the checkpoint stay as they are: each
        // must be there and whole (its arrays fit together).
        let written = file.state.trajectory().map_or(0, |w| w.chunks_written());
        for k in 0..written {
            read_chunk_shapes(&chunk_dir(run_dir, k)).with_context(|| {
                format!(
                    "{} needs the {written} trajectory chunks written before it",
                    path.display()
                )
            })?;
        }
        Ok(Self {
            run_dir: run_dir.to_path_buf(),
            scene,
            file,
        })
    }

    /// The scene and the state of the checkpoint, to be continued
    /// elsewhere (a Python simulation).
    pub fn into_parts(self) -> (Scene, State) {
        (self.scene, self.file.state)
    }

    /// The steps of the run proper its checkpoint has done.
    pub fn steps_done(&self) -> u64 {
        self.file.state.steps_done
    }

    /// Runs the rest of the run, into its directory.
    pub fn run(self, options: RunOptions) -> Result<(Summary, Observables)> {
        let wall = Instant::now();
        let Self {
            run_dir,
            scene,
            file,
        } = self;
        let sim = Simulation::resume(&scene, file.state, Some(&run_dir));
        run_loop(
            &scene,
            sim,
            &run_dir,
            options,
            Some([file.relax_seconds, file.loop_seconds]),
            wall,
        )
    }
}

/// Writes `state` of a run of `scene` as a stopped run directory `out`
/// (which must not exist or be empty): `scene.toml`, `meta.json` and
/// `checkpoint.json`, assembled beside it and renamed when whole, which
/// `tissue run --resume` continues and [`Resumable::open_checkpoint`]
/// reads. `seconds` are the relaxation's and the loop's so far.
pub fn save_checkpoint(out: &Path, scene: &Scene, state: &State, seconds: [f64; 2]) -> Result<()> {
    let dir = PartialDir::new(out)?;
    let work = dir.path();
    write_atomic(&work.join("scene.toml"), scene.to_toml().as_bytes())?;
    write_meta(work, scene, "saved simulation")?;
    let file = CheckpointFile {
        format: CHECKPOINT_FORMAT,
        scene_hash: Some(scene_hash(scene)),
        relax_seconds: seconds[0],
        loop_seconds: seconds[1],
        state,
    };
    write_json(&work.join("checkpoint.json"), &file)?;
    dir.finish()
}

/// Continues the run in `run_dir` from its `checkpoint.json`, whatever its
/// summary says ([`Resumable::open_checkpoint`]).
pub fn continue_from_checkpoint(
    run_dir: &Path,
    options: RunOptions,
) -> Result<(Summary, Observables)> {
    Resumable::open_checkpoint(run_dir)?.run(options)
}

/// The loop of a fresh run (`prior` = None: relaxation first) or of a
/// resumed one (`prior` = the seconds spent before), with checkpoints, and
/// the outputs.
fn run_loop(
    scene: &Scene,
    mut sim: Simulation,
    out: &Path,
    options: RunOptions,
    prior: Option<[f64; 2]>,
    wall: Instant,
) -> Result<(Summary, Observables)> {
    let bar = progress_bar(scene.relax_steps() + scene.steps());
    // The loop runs on a worker of a pool (sized by RAYON_NUM_THREADS as the
    // global one would be), so parallel loops do not hand work across threads
    // at every step (what that costs: benchmarks/results/scaling.md).
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = options.threads {
        builder = builder.num_threads(t);
    }
    let pool = builder.build()?;
    let threads = pool.current_num_threads();
    let hash = scene_hash(scene);
    let by_steps = Trigger::every_steps(scene.run.checkpoint_every);
    let mut by_wall = WallTrigger::every_seconds(scene.run.checkpoint_seconds);
    let mut checkpoint_error: Option<anyhow::Error> = None;
    let mut last_checkpoint = prior.map(|_| sim.steps_done());
    let mut interrupted = false;
    let (result, relax_seconds, loop_seconds) = pool.install(|| {
        let relax_start = Instant::now();
        let mut result = match prior {
            None => sim.relax(&mut |s| tick(&bar, s, options.quiet)),
            Some(_) => Ok(()),
        };
        let relax_seconds = prior.map_or(relax_start.elapsed().as_secs_f64(), |p| p[0]);
        let loop_start = Instant::now();
        let loop_before = prior.map_or(0.0, |p| p[1]);
        by_wall.restart();
        let mut outcome = Outcome::Complete;
        if result.is_ok() {
            let offset = scene.relax_steps();
            let run = sim.run(&mut |s: &Simulation| {
                let step = s.steps_done();
                tick(&bar, offset + step, options.quiet);
                interrupted = INTERRUPTED.load(Ordering::Relaxed)
                    || options
                        .interrupt
                        .as_ref()
                        .is_some_and(|f| f.load(Ordering::Relaxed));
                let stop = interrupted || options.stop_after == Some(step);
                let due = stop || by_steps.fires(step) || by_wall.fires();
                if due {
                    let file = CheckpointFile {
                        format: CHECKPOINT_FORMAT,
                        scene_hash: Some(hash.clone()),
                        relax_seconds,
                        loop_seconds: loop_before + loop_start.elapsed().as_secs_f64(),
                        state: s.checkpoint(),
                    };
                    if let Err(e) = write_json(&out.join("checkpoint.json"), &file) {
                        checkpoint_error = Some(e);
                        return Control::Stop;
                    }
                    last_checkpoint = Some(step);
                    by_wall.restart();
                }
                if stop {
                    Control::Stop
                } else {
                    Control::Continue
                }
            });
            match run {
                Ok(o) => outcome = o,
                Err(e) => result = Err(e),
            }
        }
        (
            result.map(|()| outcome),
            relax_seconds,
            loop_before + loop_start.elapsed().as_secs_f64(),
        )
    });
    bar.finish_and_clear();
    if let Some(e) = checkpoint_error {
        return Err(output_fault(e, sim.steps_done(), last_checkpoint, out));
    }
    if let Err(RunError {
        source: Failure::Output(why),
        step,
        ..
    }) = &result
    {
        let e = anyhow::anyhow!("{why}");
        return Err(output_fault(e, *step, last_checkpoint, out));
    }
    let stopped = matches!(result, Ok(Outcome::Stopped));
    let status = match (&result, stopped, interrupted) {
        (Err(_), _, _) => Status::Failed,
        (_, true, true) => Status::Interrupted,
        (_, true, false) => Status::Incomplete,
        _ => Status::Complete,
    };
    // An output that cannot be written now leaves the run resumable from
    // its last checkpoint (unless it failed: that run is over).
    let done = sim.steps_done();
    let fault = |e: anyhow::Error| match status {
        Status::Failed => e,
        _ => output_fault(e, done, last_checkpoint, out),
    };
    let observables = if stopped {
        Observables::default()
    } else {
        write_outputs(scene, &sim, result.is_ok(), out).map_err(fault)?
    };
    let mut summary = summarise(
        scene,
        &sim,
        observables.summary.clone(),
        result.err(),
        [relax_seconds, loop_seconds],
        threads,
        wall,
    );
    summary.status = status;
    if status == Status::Failed {
        summary.last_valid_step = sim.last_valid().map(|v| v.step);
    }
    write_json(&out.join("summary.json"), &summary).map_err(fault)?;
    if status == Status::Complete {
        // The checkpoint of a finished run is stale; the summary is written.
        let _ = std::fs::remove_file(out.join("checkpoint.json"));
    }
    Ok((summary, observables))
}

/// The outputs of a run that ended (complete, or failed: `valid` false):
/// the final state (a failed run's last checked one instead), the
/// observables, the event log and the snapshot picture.
fn write_outputs(scene: &Scene, sim: &Simulation, valid: bool, out: &Path) -> Result<Observables> {
    let model = sim.model();
    let box_sides = [model.periodic_box().lx(), model.periodic_box().ly()];
    if valid {
        write_state(
            &out.join("final"),
            &sim.snapshot(),
            box_sides,
            sim.polarity().as_deref(),
        )?;
    } else if let Some(v) = sim.last_valid() {
        // A failed run's state is invalid: the last checked one is
        // written instead, never the broken one.
        write_state(
            &out.join("last_valid"),
            &v.snapshot,
            box_sides,
            v.polarity.as_deref(),
        )?;
        write_npy(&out.join("last_valid").join("step.npy"), &[1], &[v.step])?;
    }
    let observables = sim.observables();
    write_observables(out, &observables)?;
    if let Some(c) = sim.cycling() {
        c.write_log(out)
            .with_context(|| format!("cannot write {}", out.join("events.csv").display()))?;
    }
    if scene.output.snapshot {
        write_snapshot(out, scene)?;
    }
    Ok(observables)
}

/// The error of a run stopped because its output could not be written (a
/// full disk, an unwritable directory): the cause, and how to go on from
/// the last checkpoint, which a failed write never replaces.
fn output_fault(
    e: anyhow::Error,
    step: u64,
    last_checkpoint: Option<u64>,
    out: &Path,
) -> anyhow::Error {
    let next = match last_checkpoint {
        Some(k) => format!(
            "the checkpoint of step {k} is intact: make room and continue with tissue run --resume {}",
            out.display()
        ),
        None => "no checkpoint was written yet: make room and run again".to_string(),
    };
    anyhow::anyhow!("{e:#}; the run stopped at step {step}; {next}")
}

/// A progress bar on stderr that appears only after two seconds and only on
/// a terminal.
fn progress_bar(total: u64) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

fn tick(bar: &ProgressBar, step: u64, quiet: bool) {
    if quiet || !step.is_multiple_of(256) {
        return;
    }
    if bar.is_hidden() && bar.elapsed() > Duration::from_secs(2) && std::io::stderr().is_terminal()
    {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_position(step);
}
