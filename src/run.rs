//! One whole run, scene to run directory: what `tissue run` does.
//!
//! Layout of a run directory:
//!
//! * `scene.toml`: the resolved scene (every default filled in, overrides applied);
//! * `meta.json`: program version, git revision, seed, date, command line;
//! * `summary.json`: status, sizes, timings and end-of-run observables;
//! * `final/`: the final state as `.npy` arrays (see [`crate::output::write_state`]).

use crate::observe::write::write_observables;
use crate::observe::{Observables, ObservablesSummary};
use crate::output::{create_run_dir, utc_now, write_atomic, write_json, write_npy, write_state};
use crate::scene::Scene;
use crate::simulation::{Checkpoint, Control, Outcome, RunError, Simulation};
use crate::trajectory::TrajectoryWriter;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// `"complete"`; `"failed"` with `error` set; `"incomplete"` (stopped at
    /// `--stop-after`) or `"interrupted"` (SIGINT / SIGTERM), both
    /// checkpointed in `checkpoint.json` for `tissue run --resume`.
    pub status: &'static str,
    /// Why the run failed (step, cell or edge, cause), when it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// When the run failed: the step of the state in `last_valid/`, the
    /// last one that passed a full check.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_valid_step: Option<u64>,
    /// Model name (`avm`).
    pub model: &'static str,
    /// Number of cells.
    pub n_cells: usize,
    /// Number of degrees of freedom (vertices for vertex models).
    pub n_dof: usize,
    /// Time step.
    pub dt: f64,
    /// Steps of the run proper completed (relaxation excluded); fewer than
    /// the scene asked for when the run failed.
    pub steps: u64,
    /// Simulated time of the completed steps of the run proper.
    pub duration: f64,
    /// Relaxation steps at v0 = 0 before the run.
    pub relax_steps: u64,
    /// Whole command, setup and output included (s).
    pub wall_seconds: f64,
    /// Relaxation loop (s).
    pub relax_seconds: f64,
    /// Time-stepping loop of the run proper only (s).
    pub loop_seconds: f64,
    /// `steps / loop_seconds`.
    pub steps_per_second: f64,
    /// `loop_seconds / (steps * n_cells)` in microseconds.
    pub microseconds_per_cell_step: f64,
    /// Rayon worker threads.
    pub threads: usize,
    /// Model event counters of the run proper (`t1_count`, `t1_refused`,
    /// `t1_deferred`, `t1_would_fold`, `t1_repairs`, `t1_repair_failed`).
    #[serde(flatten)]
    pub counters: BTreeMap<String, u64>,
    /// The same counters for the preparation (initial T1 pass and
    /// relaxation), where a random start makes them large.
    pub relaxation: BTreeMap<String, u64>,
    /// Steps split by the displacement cap (`run.max_move`), and the
    /// sub-steps they took.
    pub capped_steps: u64,
    /// Sub-steps of the capped steps.
    pub substeps: u64,
    /// Folds the vertex models' repair left that lasted past a pass
    /// (`run.fold_grace`), and the longest one (time units).
    pub fold_episodes: u64,
    /// See `fold_episodes`.
    pub longest_fold: f64,
    /// T1s per cell per unit time of the run proper.
    pub t1_rate: f64,
    /// Shape energy per cell at the end.
    pub energy_per_cell: f64,
    /// Mean of P / sqrt(A) over cells at the end.
    pub mean_shape_index: f64,
    /// Scalars of the observers the scene asked for.
    #[serde(flatten)]
    pub observables: ObservablesSummary,
    /// The cell-cycling protocol's counts, when the scene has `[cycling]`
    /// (the events themselves are in `events.csv`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycling: Option<crate::cycling::CyclingSummary>,
}

#[derive(Serialize)]
struct Meta<'a> {
    program: &'static str,
    version: &'static str,
    git_revision: Option<&'static str>,
    /// Locked versions of the crates whose updates change the numbers.
    crates: BTreeMap<&'static str, &'static str>,
    seed: u64,
    /// FNV-1a 64 hash of the resolved scene (`scene.toml`), in hex.
    scene_hash: String,
    date_utc: String,
    scene_source: &'a str,
    command_line: Vec<String>,
}

/// FNV-1a, 64 bits: a stable fingerprint of a scene's text (not a
/// cryptographic hash).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Writes `meta.json`: program, version, git revision, locked crate
/// versions, seed, scene hash, date, source, command line.
pub(crate) fn write_meta(out: &Path, scene: &Scene, scene_source: &str) -> Result<()> {
    let rev = option_env!("TISSUE_GIT_REVISION").filter(|r| !r.is_empty());
    write_json(
        &out.join("meta.json"),
        &Meta {
            program: "tissue",
            version: env!("CARGO_PKG_VERSION"),
            git_revision: rev,
            crates: [
                ("rand", env!("TISSUE_LOCKED_RAND")),
                ("rand_distr", env!("TISSUE_LOCKED_RAND_DISTR")),
                ("spade", env!("TISSUE_LOCKED_SPADE")),
            ]
            .into_iter()
            .filter(|(_, v)| !v.is_empty())
            .collect(),
            seed: scene.seed,
            scene_hash: format!("{:016x}", fnv1a(scene.to_toml().as_bytes())),
            date_utc: utc_now(),
            scene_source,
            command_line: std::env::args().collect(),
        },
    )
}

/// Set by SIGINT or SIGTERM (the CLI installs the handler): the running
/// loop checkpoints at the next step and stops, marking the run
/// `interrupted`.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// How to drive a run beyond what its scene says.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Worker threads (default: `RAYON_NUM_THREADS` or all cores).
    pub threads: Option<usize>,
    /// Stop after this step of the run proper, checkpointed (status
    /// `incomplete`), to be continued with `--resume`.
    pub stop_after: Option<u64>,
}

/// `checkpoint.json`: the simulation state and the timings so far.
#[derive(serde::Serialize, serde::Deserialize)]
struct CheckpointFile {
    format: u32,
    relax_seconds: f64,
    loop_seconds: f64,
    state: Checkpoint,
}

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
        let every = scene.interval_steps(t.every);
        sim.set_trajectory(TrajectoryWriter::new(out, every, t.chunk_frames as usize)?);
    }
    drive(scene, sim, out, options, None, wall)
}

/// Continues the run in `run_dir` from its `checkpoint.json`.
pub fn resume_run(run_dir: &Path, options: RunOptions) -> Result<(Summary, Observables)> {
    let wall = Instant::now();
    let status = std::fs::read_to_string(run_dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["status"].as_str().map(str::to_string));
    match status.as_deref() {
        Some("incomplete" | "interrupted") => {}
        Some(other) => bail!(
            "{}: the run is {other}, there is nothing to resume",
            run_dir.display()
        ),
        None => bail!("{}: no summary.json of a stopped run", run_dir.display()),
    }
    let scene = Scene::from_file(&run_dir.join("scene.toml"), &[])?;
    let path = run_dir.join("checkpoint.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let file: CheckpointFile = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a checkpoint", path.display()))?;
    let sim = Simulation::resume(&scene, file.state, run_dir);
    drive(
        &scene,
        sim,
        run_dir,
        options,
        Some([file.relax_seconds, file.loop_seconds]),
        wall,
    )
}

/// The loop of a fresh run (`prior` = None: relaxation first) or of a
/// resumed one (`prior` = the seconds spent before), with checkpoints, and
/// the outputs.
fn drive(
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
    // at every step: measured 20% of a single-threaded step otherwise.
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = options.threads {
        builder = builder.num_threads(t);
    }
    let pool = builder.build()?;
    let threads = pool.current_num_threads();
    let every = scene.run.checkpoint_every;
    let seconds = scene.run.checkpoint_seconds;
    let mut checkpoint_error: Option<anyhow::Error> = None;
    let mut interrupted = false;
    let (result, relax_seconds, loop_seconds) = pool.install(|| {
        let relax_start = Instant::now();
        let mut result = match prior {
            None => sim.relax(&mut |s| tick(&bar, s)),
            Some(_) => Ok(()),
        };
        let relax_seconds = prior.map_or(relax_start.elapsed().as_secs_f64(), |p| p[0]);
        let loop_start = Instant::now();
        let loop_before = prior.map_or(0.0, |p| p[1]);
        let mut last_checkpoint = Instant::now();
        let mut outcome = Outcome::Complete;
        if result.is_ok() {
            let offset = scene.relax_steps();
            let run = sim.run(&mut |s: &Simulation| {
                let step = s.steps_done();
                tick(&bar, offset + step);
                interrupted = INTERRUPTED.load(Ordering::Relaxed);
                let stop = interrupted || options.stop_after == Some(step);
                let due = stop
                    || (every > 0 && step % every == 0)
                    || (seconds > 0.0 && last_checkpoint.elapsed().as_secs_f64() > seconds);
                if due {
                    let file = CheckpointFile {
                        format: 1,
                        relax_seconds,
                        loop_seconds: loop_before + loop_start.elapsed().as_secs_f64(),
                        state: s.checkpoint(),
                    };
                    if let Err(e) = write_json(&out.join("checkpoint.json"), &file) {
                        checkpoint_error = Some(e);
                        return Control::Stop;
                    }
                    last_checkpoint = Instant::now();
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
        return Err(e.context("cannot write the checkpoint"));
    }
    let stopped = matches!(result, Ok(Outcome::Stopped));
    let status = match (&result, stopped, interrupted) {
        (Err(_), _, _) => "failed",
        (_, true, true) => "interrupted",
        (_, true, false) => "incomplete",
        _ => "complete",
    };
    let model = sim.model();
    let box_sides = [model.periodic_box().lx(), model.periodic_box().ly()];
    let observables = if stopped {
        Observables::default()
    } else {
        if result.is_ok() {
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
        observables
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
    if status == "failed" {
        summary.last_valid_step = sim.last_valid().map(|v| v.step);
    }
    write_json(&out.join("summary.json"), &summary)?;
    if status == "complete" {
        // The checkpoint of a finished run is stale; the summary is written.
        let _ = std::fs::remove_file(out.join("checkpoint.json"));
    }
    Ok((summary, observables))
}

fn summarise(
    scene: &Scene,
    sim: &Simulation,
    observables: ObservablesSummary,
    error: Option<RunError>,
    [relax_seconds, loop_seconds]: [f64; 2],
    threads: usize,
    wall: Instant,
) -> Summary {
    let model = sim.model();
    let steps = sim.steps_done();
    let n = model.n_cells();
    let relaxation: BTreeMap<String, u64> = sim
        .relax_counters()
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    let counters: BTreeMap<String, u64> = model
        .counters()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v - relaxation.get(k).copied().unwrap_or(0)))
        .collect();
    let t1 = counters.get("t1_count").copied().unwrap_or(0);
    let duration = steps as f64 * scene.run.dt;
    // Rates over zero steps are reported as 0, not NaN.
    let per_step = |x: f64| if steps > 0 { x / steps as f64 } else { 0.0 };
    Summary {
        status: if error.is_some() {
            "failed"
        } else {
            "complete"
        },
        error: error.map(|e| e.to_string()),
        last_valid_step: None,
        model: scene.model.kind.name(),
        n_cells: n,
        n_dof: model.n_dof(),
        dt: scene.run.dt,
        steps,
        duration,
        relax_steps: scene.relax_steps(),
        wall_seconds: wall.elapsed().as_secs_f64(),
        relax_seconds,
        loop_seconds,
        steps_per_second: if loop_seconds > 0.0 {
            steps as f64 / loop_seconds
        } else {
            0.0
        },
        microseconds_per_cell_step: per_step(1e6 * loop_seconds / n as f64),
        threads,
        counters,
        relaxation,
        capped_steps: sim.split_steps().0,
        substeps: sim.split_steps().1,
        fold_episodes: sim.fold_episodes().episodes,
        longest_fold: sim.fold_episodes().longest_steps as f64 * scene.run.dt,
        t1_rate: per_step(t1 as f64 / (n as f64 * scene.run.dt)),
        energy_per_cell: model.shape_energy() / n as f64,
        mean_shape_index: model.mean_shape_index(),
        observables,
        cycling: sim.cycling().map(|c| c.summary(duration, model)),
    }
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

fn tick(bar: &ProgressBar, step: u64) {
    if step % 256 != 0 {
        return;
    }
    if bar.is_hidden() && bar.elapsed() > Duration::from_secs(2) && std::io::stderr().is_terminal()
    {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_position(step);
}
