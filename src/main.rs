//! The `tissue` command line: parse, call the library, report. Exit status 0
//! on success, 2 on bad input (nothing written), 1 when a run fails.

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tissue::replicas;
use tissue::run::{run_scene, RunOptions, Summary, INTERRUPTED};
use tissue::scene::{Scene, SceneError, DEFAULT_SCENE};
use tissue::simulation::Simulation;

#[derive(Parser)]
#[command(
    name = "tissue",
    version,
    about = "Simulator and benchmark of 2D confluent tissues"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the embedded default AVM scene when none is given).
    Run {
        /// Scene file (TOML).
        scene: Option<PathBuf>,
        /// Output directory (must not exist or be empty); default runs/<model>-<UTC time>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene field, for example --set model.s0=3.9 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Continue the stopped or interrupted run in this directory from its
        /// checkpoint (no scene, --out or --set with it).
        #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["scene", "out", "set"])]
        resume: Option<PathBuf>,
        /// Stop after this step of the run proper, with a checkpoint, to be
        /// continued with --resume (runs in pieces; status `incomplete`).
        #[arg(long, value_name = "STEP")]
        stop_after: Option<u64>,
    },
    /// Run several scenes (for example configs/avm.toml configs/spv.toml) one
    /// after the other, single-threaded, and write one comparison table and
    /// overlaid MSD and Q(t) plots.
    Compare {
        /// Scene files (TOML), at least one.
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        /// Output directory (must not exist or be empty); default runs/compare-<UTC time>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a field in every scene (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Work-precision report: strong error of each integrator at a ladder of
    /// time steps against a fine reference on the same Brownian path.
    Accuracy {
        /// Scene file (TOML); the embedded default scene when none is given.
        scene: Option<PathBuf>,
        /// Output directory (must not exist or be empty); default runs/accuracy-<UTC time>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene field (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Horizon after relaxation (time units), shortened to end before
        /// the first topology change.
        #[arg(long, default_value_t = 1.0)]
        horizon: f64,
        /// Independent replicas for the weak errors (1 to 1000).
        #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..=1000))]
        replicas: u64,
    },
    /// Largest stable time step per model, integrator and stiff or extreme
    /// case (bisection), and what breaks first above it.
    Stability {
        /// Output directory (must not exist or be empty); default runs/stability-<UTC time>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Include N = 30000 (slow).
        #[arg(long)]
        large: bool,
        /// Only the cases whose name contains this text (for example
        /// "tau_delta"); all cases when absent.
        #[arg(long)]
        case: Option<String>,
    },
    /// Single-event experiments: equilibrate the scene's bare model, make one
    /// random cell divide or die, follow the others, and bin their
    /// displacements around the event (mean field, fluctuations, and the
    /// cycling diffusion they predict), over many realisations.
    Events {
        /// Scene file (TOML); the embedded default scene when none is given.
        /// Its [cycling] table, if any, gives a_min, division_distance and the
        /// tau_delta of the predicted D_delta; its random schedule is not run.
        scene: Option<PathBuf>,
        /// Output directory (must not exist or be empty); default runs/events-<UTC time>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene field (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Which events: mitosis, apoptosis or both.
        #[arg(long, default_value = "both", value_parser = ["mitosis", "apoptosis", "both"])]
        kind: String,
        /// Realisations per kind (the paper: 1000).
        #[arg(long, default_value_t = 100)]
        realisations: u32,
        /// Dynamics after the scene's relaxation before the event (time units).
        #[arg(long, default_value_t = 10.0)]
        equilibrate: f64,
        /// Time the other cells are followed after the event (time units).
        #[arg(long, default_value_t = 10.0)]
        window: f64,
        /// Radial bin width (length units).
        #[arg(long, default_value_t = 0.5)]
        bin_width: f64,
        /// Angular sectors (relative to the division line for mitosis).
        #[arg(long, default_value_t = 12)]
        angle_bins: usize,
        /// Spacing of the Cartesian map of the mean field (the paper's Fig. 5
        /// uses 1.5).
        #[arg(long, default_value_t = 1.5)]
        map_spacing: f64,
        /// Interval of the centre samples that unwrap trajectories (time units).
        #[arg(long, default_value_t = 0.1)]
        sample_every: f64,
        /// Start of the far field, as a fraction of the shorter box side.
        #[arg(long, default_value_t = 0.35)]
        far_field: f64,
    },
    /// Recompute the dynamics observables of a run from its trajectory.
    Analyze {
        /// Run directory with a `trajectory/`.
        run_dir: PathBuf,
        /// Output directory (must not exist or be empty); default RUN_DIR/analysis.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Validate a scene and build its initial state; run nothing, write nothing.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene field (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

fn load(scene: Option<&Path>, set: &[String]) -> Result<(Scene, String), SceneError> {
    match scene {
        Some(p) => Ok((Scene::from_file(p, set)?, p.display().to_string())),
        None => Ok((
            Scene::from_text(DEFAULT_SCENE, "embedded default scene", set)?,
            "embedded default scene".into(),
        )),
    }
}

/// `runs/<prefix>-<UTC time>`.
fn default_out(prefix: &str) -> PathBuf {
    let stamp = tissue::output::utc_now().replace([':', '-'], "");
    PathBuf::from("runs").join(format!("{prefix}-{stamp}"))
}

/// Prints the table of a finished command and where its results are, or
/// its error (exit status 1).
fn report_table<T>(
    out: &Path,
    result: anyhow::Result<T>,
    table: impl Fn(&T) -> String,
) -> ExitCode {
    match result {
        Ok(r) => {
            print!("{}", table(&r));
            println!("results in {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn input_error(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // SIGINT and SIGTERM: the running loop checkpoints and stops. Without a
    // handler (it cannot be installed) the default of dying stays.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed));
    match cli.command {
        Command::Accuracy {
            scene,
            out,
            set,
            horizon,
            replicas,
        } => {
            let (scene, _) = match load(scene.as_deref(), &set) {
                Ok(s) => s,
                Err(e) => return input_error(e),
            };
            if !(horizon.is_finite() && horizon > 0.0) {
                return input_error(format!(
                    "--horizon {horizon} is not allowed: must be a finite number > 0"
                ));
            }
            let out = out.unwrap_or_else(|| default_out("accuracy"));
            if let Err(e) = tissue::output::check_fresh_run_dir(&out) {
                return input_error(e);
            }
            report_table(
                &out,
                tissue::accuracy::accuracy(&scene, horizon, replicas as usize, &out),
                tissue::accuracy::markdown,
            )
        }
        Command::Events {
            scene,
            out,
            set,
            kind,
            realisations,
            equilibrate,
            window,
            bin_width,
            angle_bins,
            map_spacing,
            sample_every,
            far_field,
        } => {
            let (scene, _) = match load(scene.as_deref(), &set) {
                Ok(s) => s,
                Err(e) => return input_error(e),
            };
            use tissue::cycling::SingleKind;
            let kinds = match kind.as_str() {
                "mitosis" => vec![SingleKind::Mitosis],
                "apoptosis" => vec![SingleKind::Apoptosis],
                _ => vec![SingleKind::Mitosis, SingleKind::Apoptosis],
            };
            let options = tissue::single_event::EventsOptions {
                kinds,
                realisations,
                equilibrate,
                window,
                bin_width,
                angle_bins,
                map_spacing,
                sample_every,
                far_field,
            };
            if let Err(e) = options.validate(&scene) {
                return input_error(e);
            }
            if let Err(e) = tissue::single_event::event_scene(&scene, &options) {
                return input_error(format!(
                    "{e} (the events of `tissue events` are cell-cycling events)"
                ));
            }
            let out = out.unwrap_or_else(|| default_out("events"));
            if let Err(e) = tissue::output::check_fresh_run_dir(&out) {
                return input_error(e);
            }
            report_table(
                &out,
                tissue::single_event::run_events(&scene, &options, &out),
                tissue::single_event::markdown,
            )
        }
        Command::Stability { out, large, case } => {
            let out = out.unwrap_or_else(|| default_out("stability"));
            if let Err(e) = tissue::output::check_fresh_run_dir(&out) {
                return input_error(e);
            }
            let cases = tissue::stability::cases(large, case.as_deref());
            if cases.is_empty() {
                return input_error(format!(
                    "--case {:?} matches no case; the cases are: {}",
                    case.unwrap_or_default(),
                    tissue::stability::cases(true, None)
                        .iter()
                        .map(|c| c.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            report_table(&out, tissue::stability::write(&out, &cases), |rows| {
                tissue::stability::markdown(rows)
            })
        }
        Command::Compare { scenes, out, set } => {
            let out = out.unwrap_or_else(|| default_out("compare"));
            if let Err(e) = tissue::output::check_fresh_run_dir(&out) {
                return input_error(e);
            }
            let mut runs = Vec::new();
            for path in &scenes {
                let scene = match Scene::from_file(path, &set) {
                    Ok(s) => tissue::compare::with_dynamics(s),
                    Err(e) => return input_error(e),
                };
                let sim = match Simulation::new(&scene) {
                    Ok(sim) => sim,
                    Err(e) => return input_error(format!("{}: {e}", path.display())),
                };
                let name = path
                    .file_stem()
                    .map_or("scene".into(), |s| s.to_string_lossy().to_string());
                runs.push((name, scene, sim));
            }
            match tissue::compare::compare(runs, &out) {
                Ok(rows) => {
                    print!("{}", tissue::compare::table(&rows));
                    println!("results in {}", out.display());
                    if rows.iter().any(|r| r.status != "complete") {
                        eprintln!("error: a run failed (see its summary.json)");
                        return ExitCode::from(1);
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(1)
                }
            }
        }
        Command::Analyze { run_dir, out } => {
            let out = out.unwrap_or_else(|| run_dir.join("analysis"));
            if let Err(e) = tissue::output::check_fresh_run_dir(&out) {
                return input_error(e);
            }
            match tissue::analyze::analyze(&run_dir, &out) {
                Ok(obs) => {
                    let s = &obs.summary;
                    println!(
                        "tau_alpha {}, D {}; results in {}",
                        s.tau_alpha
                            .flatten()
                            .map_or("not reached".into(), |t| format!("{t:.4e}")),
                        s.diffusion_fit
                            .as_ref()
                            .map_or("not fitted".into(), |f| format!("{:.4e}", f.diffusion)),
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => input_error(format!("{e:#}")),
            }
        }
        Command::Check { scene, set } => {
            let (scene, _) = match load(Some(&scene), &set) {
                Ok(s) => s,
                Err(e) => return input_error(e),
            };
            match Simulation::new(&scene) {
                Ok(sim) => {
                    let m = sim.model();
                    println!(
                        "ok: {} with {} cells, {} degrees of freedom, {} steps of dt = {}",
                        scene.model.kind.name(),
                        m.n_cells(),
                        m.n_dof(),
                        scene.steps(),
                        scene.run.dt
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => input_error(e),
            }
        }
        Command::Run {
            resume: Some(run_dir),
            stop_after,
            ..
        } => {
            let options = RunOptions {
                threads: None,
                stop_after,
            };
            match tissue::run::resume_run(&run_dir, options) {
                Ok((s, _)) => report(&s, &run_dir),
                Err(e) => input_error(format!("{e:#}")),
            }
        }
        Command::Run {
            scene,
            out,
            set,
            stop_after,
            ..
        } => {
            let (scene, source) = match load(scene.as_deref(), &set) {
                Ok(s) => s,
                Err(e) => return input_error(e),
            };
            let out = out.unwrap_or_else(|| default_out(scene.model.kind.name()));
            if let Err(e) = tissue::output::check_fresh_run_dir(&out) {
                return input_error(e);
            }
            if scene.run.replicas > 1 {
                return run_replicas(&scene, &out, &source);
            }
            let sim = match Simulation::new(&scene) {
                Ok(sim) => sim,
                Err(e) => return input_error(e),
            };
            let options = RunOptions {
                threads: None,
                stop_after,
            };
            match run_scene(&scene, sim, &out, &source, options) {
                Ok(s) => report(&s, &out),
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(1)
                }
            }
        }
    }
}

/// The short human summary of a run, and its exit status: 0 complete or
/// stopped as asked, 1 failed, 130 interrupted.
fn report(s: &Summary, out: &Path) -> ExitCode {
    println!(
        "{}: {} cells, {} steps of dt = {} in {:.2} s ({:.0} steps/s, {:.3} us per cell-step), {} T1s",
        s.model,
        s.n_cells,
        s.steps,
        s.dt,
        s.loop_seconds,
        s.steps_per_second,
        s.microseconds_per_cell_step,
        s.counters.get("t1_count").copied().unwrap_or(0)
    );
    println!(
        "end: energy per cell {:.5}, mean shape index {:.4}",
        s.energy_per_cell, s.mean_shape_index
    );
    println!("results in {}", out.display());
    match s.status {
        "failed" => {
            eprintln!(
                "error: the run failed: {}",
                s.error.as_deref().unwrap_or("?")
            );
            ExitCode::from(1)
        }
        "interrupted" => {
            eprintln!(
                "interrupted after step {}; continue with: tissue run --resume {}",
                s.steps,
                out.display()
            );
            ExitCode::from(130)
        }
        "incomplete" => {
            println!(
                "stopped after step {} as asked; continue with: tissue run --resume {}",
                s.steps,
                out.display()
            );
            ExitCode::SUCCESS
        }
        _ => ExitCode::SUCCESS,
    }
}

/// `tissue run` of a scene with `run.replicas > 1`.
fn run_replicas(scene: &Scene, out: &Path, source: &str) -> ExitCode {
    let sims = match replicas::build(scene) {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    match replicas::run_replicas(scene, sims, out, source) {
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
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
