//! `tissue sweep plan|run|slurm|collect SWEEP`: many runs of one scene over
//! axes of its parameters, on this machine (worker processes) or on a Slurm
//! cluster (a job array whose tasks each run one point), and their tables
//! and figures. A sweep directory is a manifest plus one ordinary run
//! directory per point, the same whichever machine ran it.

mod collect;
mod cost;
mod execute;
mod file;
mod slurm;
mod status;

use super::{failure, input_error, read_or_write_error};
use cost::Source;
use execute::{prepare, run_all, run_point, PointStatus, Workers};
pub use file::{Point, Sweep, SweepFile};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `tissue sweep`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand)]
enum Action {
    /// Validate every point, print the points and their estimated cost; run
    /// nothing, write nothing.
    Plan {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// A sweep directory of this sweep: its complete points count at
        /// what they took, and their cost serves their scene's replicas.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Wall seconds of the calibration run of each distinct scene (0:
        /// no runs, the bare benchmark's cost, a lower bound).
        #[arg(long, default_value_t = 1.0)]
        calibrate: f64,
    },
    /// Run the points not complete yet (all of them, or one with --index).
    Run {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Sweep directory (made by this sweep, or new).
        #[arg(long)]
        out: PathBuf,
        /// Worker processes, each running one point single-threaded
        /// (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run point K alone (what one Slurm array task runs).
        #[arg(long, value_name = "K")]
        index: Option<usize>,
        /// Run failed points again from their start.
        #[arg(long)]
        retry_failed: bool,
    },
    /// Write DIR/submit.sbatch, a Slurm job array of one task per point,
    /// and print the command that submits it.
    Slurm {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Sweep directory (made by this sweep, or new).
        #[arg(long)]
        out: PathBuf,
        /// Slurm partition (default: the cluster's).
        #[arg(long)]
        partition: Option<String>,
        /// Memory per task, as sbatch takes it (500M, 4G).
        #[arg(long)]
        mem: Option<String>,
        /// Slurm account to charge.
        #[arg(long)]
        account: Option<String>,
        /// Slurm quality of service.
        #[arg(long)]
        qos: Option<String>,
        /// Another sbatch option for the script, written as `#SBATCH LINE`
        /// (repeatable), for example --sbatch-line=--constraint=avx512.
        #[arg(long = "sbatch-line", value_name = "LINE", allow_hyphen_values = true)]
        sbatch_line: Vec<String>,
        /// Time limit of a task: the costliest point's estimate times this.
        #[arg(long, default_value_t = 3.0)]
        time_margin: f64,
        /// Tasks running at once (the array's %M).
        #[arg(long, default_value_t = 100)]
        max_parallel: usize,
        /// Wall seconds of the calibration run of each distinct scene, as
        /// for `plan` (0: the bare benchmark's cost).
        #[arg(long, default_value_t = 1.0)]
        calibrate: f64,
    },
    /// Tables (table.csv, points.csv) and figures of a sweep directory.
    Collect {
        /// Sweep directory.
        dir: PathBuf,
    },
    /// How far a sweep directory is: points complete, failed, interrupted,
    /// started, pending, and the time the rest should take.
    Status {
        /// Sweep directory.
        dir: PathBuf,
    },
}

/// `h:mm:ss` of `seconds`.
fn clock(seconds: f64) -> String {
    let s = seconds.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

/// Runs `tissue sweep`.
pub fn main(args: Args) -> ExitCode {
    match args.action {
        Action::Plan {
            sweep,
            out,
            calibrate,
        } => plan(&sweep, out.as_deref(), calibrate),
        Action::Run {
            sweep,
            out,
            jobs,
            index,
            retry_failed,
        } => run(&sweep, &out, jobs, index, retry_failed),
        Action::Slurm {
            sweep,
            out,
            partition,
            mem,
            account,
            qos,
            sbatch_line,
            time_margin,
            max_parallel,
            calibrate,
        } => slurm(
            &sweep,
            &out,
            slurm::Job {
                partition,
                mem,
                account,
                qos,
                extra: sbatch_line,
                time_margin,
                max_parallel,
                longest: 0.0,
            },
            calibrate,
        ),
        Action::Collect { dir } => collect_dir(&dir),
        Action::Status { dir } => match status::counts(&dir) {
            Ok(c) => {
                print!("{}", status::report(&c));
                ExitCode::SUCCESS
            }
            Err(e) => read_or_write_error(e),
        },
    }
}

/// `tissue sweep plan`.
fn plan(sweep: &Path, out: Option<&Path>, calibrate: f64) -> ExitCode {
    let s = match Sweep::from_file(sweep) {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    if let Err(e) = check_budget(calibrate) {
        return input_error(e);
    }
    match estimates(&s, out, calibrate) {
        Ok(costs) => {
            print!("{}", plan_table(&s, &costs));
            ExitCode::SUCCESS
        }
        Err(e) => read_or_write_error(e),
    }
}

/// `tissue sweep run`.
fn run(
    sweep: &Path,
    out: &Path,
    jobs: Option<usize>,
    index: Option<usize>,
    retry_failed: bool,
) -> ExitCode {
    let s = match Sweep::from_file(sweep) {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    if let Some(k) = index {
        if k >= s.points.len() {
            return input_error(format!(
                "--index {k} is out of range: the sweep has points 0 to {}",
                s.points.len() - 1
            ));
        }
    }
    let manifest = match prepare(out, &s) {
        Ok(m) => m,
        Err(e) => return input_error(e),
    };
    if let Some(k) = index {
        execute::watch_parent();
        return match run_point(out, &s.points[k], retry_failed) {
            Ok(PointStatus::Failed) => {
                eprintln!(
                    "error: point {k} ({}) failed (see its summary.json)",
                    s.points[k].name
                );
                ExitCode::from(1)
            }
            Ok(status) => {
                println!("point {k} ({}): {status:?}", s.points[k].name);
                ExitCode::SUCCESS
            }
            Err(e) => read_or_write_error(e),
        };
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let workers = if jobs > 1 {
        Workers::Processes { sweep, jobs }
    } else {
        Workers::InProcess
    };
    match run_all(out, manifest, workers, retry_failed) {
        Ok(o) => {
            println!(
                "{} points: {} run now, {} already complete, {} failed, {} unfinished; results in {}",
                s.points.len(),
                o.ran,
                o.skipped,
                o.failed.len(),
                o.unfinished,
                out.display()
            );
            for (k, name, e) in &o.failed {
                eprintln!("failed: point {k} ({name}): {e}");
            }
            if o.unfinished > 0 {
                eprintln!("interrupted: run the same command again to continue");
                ExitCode::from(130)
            } else if o.failed.is_empty() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => read_or_write_error(e),
    }
}

/// `tissue sweep slurm`: `job` with the time limit of its costliest point
/// filled in.
fn slurm(sweep: &Path, out: &Path, mut job: slurm::Job, calibrate: f64) -> ExitCode {
    if let Err(e) = check_budget(calibrate) {
        return input_error(e);
    }
    let time_margin = job.time_margin;
    if !(time_margin.is_finite() && time_margin > 0.0) {
        return input_error(format!(
            "--time-margin {time_margin} is not allowed: must be a finite number > 0"
        ));
    }
    if job.max_parallel == 0 {
        return input_error("--max-parallel 0 is not allowed: at least 1");
    }
    if let Err(e) = job.check() {
        return input_error(e);
    }
    let s = match Sweep::from_file(sweep) {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    if let Err(e) = prepare(out, &s) {
        return input_error(e);
    }
    job.longest = match estimates(&s, Some(out), calibrate) {
        Ok(costs) => costs.iter().map(|c| c.0).fold(0.0, f64::max),
        Err(e) => return read_or_write_error(e),
    };
    match slurm::write(sweep, out, &s, &job) {
        Ok(script) => {
            println!("sbatch {}", script.display());
            ExitCode::SUCCESS
        }
        Err(e) => failure(e),
    }
}

/// `tissue sweep collect`.
fn collect_dir(dir: &Path) -> ExitCode {
    match collect::collect(dir) {
        Ok(report) => {
            print!("{report}");
            println!("results in {}", dir.display());
            ExitCode::SUCCESS
        }
        Err(e) => read_or_write_error(e),
    }
}

/// `--calibrate SECONDS` must be a finite number >= 0.
fn check_budget(seconds: f64) -> Result<(), String> {
    if seconds.is_finite() && seconds >= 0.0 {
        Ok(())
    } else {
        Err(format!(
            "--calibrate {seconds} is not allowed: must be a finite number of seconds >= 0"
        ))
    }
}

/// Every point's estimated seconds ([`cost::estimate`]), saying on stderr
/// which scene is being calibrated.
fn estimates(
    s: &Sweep,
    dir: Option<&std::path::Path>,
    budget: f64,
) -> anyhow::Result<Vec<(f64, Source)>> {
    cost::estimate(s, dir, budget, &mut |p| {
        eprintln!("calibrating the scene of point {} ({})", p.index, p.name);
    })
}

/// The points of `s` and their estimated cost, as a table.
fn plan_table(s: &Sweep, costs: &[(f64, Source)]) -> String {
    let mut t = String::from(
        "| index | point | seed | cells | steps | estimate | from |\n\
         | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let mut total = 0.0;
    for (p, &(secs, source)) in s.points.iter().zip(costs) {
        let scene = p.scene();
        total += secs;
        let from = match source {
            Source::Calibrated => "calibration",
            Source::Completed => "completed",
            Source::Benchmark => "benchmark",
        };
        t.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {from} |\n",
            p.index,
            p.name,
            p.seed,
            scene.model.n_cells,
            scene.steps() + scene.relax_steps(),
            clock(secs)
        ));
    }
    t.push_str(&format!(
        "\n{} points, estimated {} of single-core time ({:.2} core-hours)\n",
        s.points.len(),
        clock(total),
        total / 3600.0
    ));
    t
}
