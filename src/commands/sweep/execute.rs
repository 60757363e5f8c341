//! Running a sweep's points: the manifest, the state of each point read
//! from its own run directory, one point (`--index`, what a Slurm array
//! task runs) and a pool of workers over the points left.
//!
//! Files: `DIR/manifest.json` (the resolved points, each with its scene
//! hash; written by whichever process comes first, atomically, and then
//! only by `sweep run` without `--index`, which refreshes the statuses) and
//! `DIR/points/NAME/` (an ordinary run directory per point, written by the
//! one process that holds `DIR/locks/NAME.lock`). A point's status is its own
//! `summary.json`; the manifest's copy is a convenience.

use super::file::{Point, Sweep};
use crate::commands::count_bar;
use crate::io::run_dir::{write_atomic, write_json};
use crate::runner::{
    continue_from_checkpoint, read_summary, run_scene_with, RunOptions, Status, INTERRUPTED,
};
use crate::simulation::Simulation;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The layout of `manifest.json`.
const MANIFEST_FORMAT: u32 = 1;

/// `manifest.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: u32,
    /// The axis keys, in file order.
    pub keys: Vec<String>,
    /// Every point with its last known state.
    pub points: Vec<Entry>,
}

impl Manifest {
    /// The `manifest.json` of the sweep directory `dir`, whatever sweep made
    /// it; the error names the directory or the file.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "{} is not a sweep directory (no manifest.json; tissue sweep run or sweep slurm \
                 makes one)",
                dir.display()
            )
        })?;
        serde_json::from_str(&text)
            .with_context(|| format!("{} is not a sweep manifest", path.display()))
    }
}

/// A point and its state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Entry {
    /// The point.
    #[serde(flatten)]
    pub point: Point,
    /// Its state when the manifest was last written.
    pub status: PointStatus,
    /// Why it failed, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Where a point stands, read from its run directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointStatus {
    /// Not started.
    Pending,
    /// Started, stopped or killed: continued from its checkpoint, or
    /// started again when it has none.
    Unfinished,
    /// Done.
    Complete,
    /// The run failed; left as it is unless `--retry-failed`.
    Failed,
}

/// The directory of point `p` of the sweep in `dir`.
pub fn point_dir(dir: &Path, p: &Point) -> PathBuf {
    dir.join("points").join(&p.name)
}

/// The status (and error) of the point whose run directory is `run`.
pub fn status_of(run: &Path) -> Result<(PointStatus, Option<String>)> {
    Ok(match read_summary(run)? {
        None if run.join("final").exists() || run.join("last_valid").exists() => {
            anyhow::bail!(
                "{} is missing: {} holds a finished run's state but no summary; remove the \
                 directory to run the point again",
                run.join("summary.json").display(),
                run.display()
            )
        }
        None if run.exists() => (PointStatus::Unfinished, None),
        None => (PointStatus::Pending, None),
        Some(s) => match s.status {
            Status::Complete => (PointStatus::Complete, None),
            Status::Failed => (PointStatus::Failed, s.error),
            _ => (PointStatus::Unfinished, None),
        },
    })
}

/// Reads `dir/manifest.json`, or writes it for `sweep` if there is none.
/// A manifest of another sweep (a point count or a scene hash that differs)
/// is refused with the first point that differs, and nothing is written.
pub fn prepare(dir: &Path, sweep: &Sweep) -> Result<Manifest, String> {
    let path = dir.join("manifest.json");
    if let Some(m) = read_manifest(dir, sweep)? {
        return Ok(m);
    }
    // Empty, or being prepared by another task at this moment (its folders,
    // its temporary manifest, or the manifest it has just renamed into
    // place, which is then read again).
    let foreign = |e: std::fs::DirEntry| {
        let n = e.file_name().to_string_lossy().to_string();
        !(n == "points"
            || n == "slurm"
            || n == "locks"
            || n == "manifest.json"
            || n.starts_with("manifest.json.partial"))
    };
    if dir.exists()
        && std::fs::read_dir(dir).map_or(true, |d| d.filter_map(|e| e.ok()).any(foreign))
    {
        return Err(format!(
            "{} is missing: {} exists and is not empty, and without its manifest it is no \
             sweep directory; choose another --out",
            path.display(),
            dir.display()
        ));
    }
    if let Some(m) = read_manifest(dir, sweep)? {
        return Ok(m);
    }
    let m = Manifest {
        format: MANIFEST_FORMAT,
        keys: sweep.keys.clone(),
        points: sweep
            .points
            .iter()
            .map(|p| Entry {
                point: p.clone(),
                status: PointStatus::Pending,
                error: None,
            })
            .collect(),
    };
    std::fs::create_dir_all(dir.join("points"))
        .and_then(|()| std::fs::create_dir_all(dir.join("slurm")))
        .and_then(|()| std::fs::create_dir_all(dir.join("locks")))
        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    // Two tasks that both got here write the same text; the rename of
    // either leaves a whole manifest.
    write_json(&path, &m).map_err(|e| format!("{e:#}"))?;
    Ok(m)
}

/// The manifest in `dir`, checked against `sweep`, if there is one.
fn read_manifest(dir: &Path, sweep: &Sweep) -> Result<Option<Manifest>, String> {
    let path = dir.join("manifest.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("cannot read {}: {e}", path.display())),
    };
    {
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| format!("{} is not a sweep manifest: {e}", path.display()))?;
        if m.points.len() != sweep.points.len() {
            return Err(format!(
                "{} was made by another sweep: it has {} points, this sweep {}",
                path.display(),
                m.points.len(),
                sweep.points.len()
            ));
        }
        if let Some((old, new)) = m
            .points
            .iter()
            .zip(&sweep.points)
            .find(|(o, n)| o.point.scene_hash != n.scene_hash)
        {
            return Err(format!(
                "{} was made by another sweep: point {} ({}) has scene hash {} there, {} here",
                path.display(),
                new.index,
                new.name,
                old.point.scene_hash,
                new.scene_hash
            ));
        }
        Ok(Some(m))
    }
}

/// The manifest with every point's status read again from its directory,
/// written back atomically.
pub fn refresh(dir: &Path, mut m: Manifest) -> Result<Manifest> {
    for e in &mut m.points {
        (e.status, e.error) = status_of(&point_dir(dir, &e.point))?;
    }
    write_json(&dir.join("manifest.json"), &m)?;
    Ok(m)
}

/// Runs point `p` of the sweep in `dir` to its end, single-threaded:
/// nothing for a complete point, nothing for a failed one unless `retry`,
/// a continuation from its checkpoint for an unfinished one that has one,
/// and a fresh run otherwise. Returns its status afterwards.
pub fn run_point(dir: &Path, p: &Point, retry: bool) -> Result<PointStatus> {
    let run = point_dir(dir, p);
    // One process at a time per point: a second task on the same index (a
    // resubmitted array task, or a worker orphaned by a killed `sweep run`
    // still checkpointing) waits here for the first to finish.
    let lock_path = dir.join("locks").join(format!("{}.lock", p.name));
    let lock = std::fs::File::create(&lock_path)
        .with_context(|| format!("cannot create {}", lock_path.display()))?;
    lock.lock()
        .with_context(|| format!("cannot lock {}", lock_path.display()))?;
    let options = RunOptions {
        threads: Some(1),
        quiet: true,
        interrupt: None,
        ..Default::default()
    };
    let (status, _) = status_of(&run)?;
    match status {
        PointStatus::Complete => return Ok(status),
        PointStatus::Failed if !retry => return Ok(status),
        PointStatus::Unfinished if run.join("checkpoint.json").exists() => {
            continue_from_checkpoint(&run, options)
                .with_context(|| format!("point {} ({})", p.index, p.name))?;
            return Ok(status_of(&run)?.0);
        }
        _ => {}
    }
    if run.exists() {
        std::fs::remove_dir_all(&run).with_context(|| format!("cannot clear {}", run.display()))?;
    }
    let scene = p.scene();
    match Simulation::new(&scene) {
        Ok(sim) => {
            run_scene_with(&scene, sim, &run, &p.name, options)
                .with_context(|| format!("point {} ({})", p.index, p.name))?;
        }
        Err(e) => {
            // A start that cannot be built is this point's failure, not
            // the sweep's.
            std::fs::create_dir_all(&run)?;
            let summary =
                serde_json::json!({"status": "failed", "error": format!("initial state: {e}")});
            write_atomic(
                &run.join("summary.json"),
                format!("{summary:#}\n").as_bytes(),
            )?;
        }
    }
    Ok(status_of(&run)?.0)
}

/// What a pool of workers did.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Points run in this call.
    pub ran: usize,
    /// Points already complete before it.
    pub skipped: usize,
    /// Failed points (index, name, error) after it.
    pub failed: Vec<(usize, String, String)>,
    /// Points left unfinished (interrupted).
    pub unfinished: usize,
}

/// Set for a worker process to the pid of the `sweep run` that started it.
pub const PARENT_VAR: &str = "TISSUE_SWEEP_PARENT";

/// In a worker process: stops the point (checkpointed, as on SIGTERM) when
/// the `sweep run` that started it is gone, so that a killed sweep leaves
/// no orphan running.
pub fn watch_parent() {
    #[cfg(unix)]
    if let Some(parent) = std::env::var(PARENT_VAR)
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
    {
        std::thread::spawn(move || loop {
            if std::os::unix::process::parent_id() != parent {
                INTERRUPTED.store(true, Ordering::Relaxed);
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        });
    }
}

/// How the points of `run_all` are run.
pub enum Workers<'a> {
    /// One after the other in this process.
    InProcess,
    /// In `jobs` child processes at a time, each `tissue sweep run SWEEP
    /// --out DIR --index K` (what an array task runs). Processes, not
    /// threads: two threads of one process running one point each were
    /// seen to share one core, two processes take a core each
    /// (`benchmarks/results/sweeps.md`).
    Processes {
        /// The sweep file, for the children.
        sweep: &'a Path,
        /// Children at a time.
        jobs: usize,
    },
}

/// Runs every point of the sweep in `dir` that is not complete (nor
/// failed, unless `retry`) with `workers`, with one progress bar over
/// points, then refreshes the manifest.
pub fn run_all(dir: &Path, manifest: Manifest, workers: Workers, retry: bool) -> Result<Outcome> {
    let mut todo: Vec<Point> = Vec::new();
    for e in &manifest.points {
        let wanted = match status_of(&point_dir(dir, &e.point))?.0 {
            PointStatus::Complete => false,
            PointStatus::Failed => retry,
            _ => true,
        };
        if wanted {
            todo.push(e.point.clone());
        }
    }
    let skipped = manifest.points.len() - todo.len();
    let bar = count_bar(todo.len() as u64, "points");
    let started = std::time::Instant::now();
    let finished = AtomicUsize::new(0);
    let next = AtomicUsize::new(0);
    let errors: Mutex<Vec<anyhow::Error>> = Mutex::new(Vec::new());
    let jobs = match workers {
        Workers::InProcess => 1,
        Workers::Processes { jobs, .. } => jobs.max(1),
    };
    let run = |p: &Point| -> Result<()> {
        let Workers::Processes { sweep, .. } = workers else {
            return run_point(dir, p, retry).map(|_| ());
        };
        let exe = std::env::current_exe().context("the path of this program")?;
        let mut cmd = std::process::Command::new(exe);
        cmd.arg("sweep").arg("run").arg(sweep).arg("--out").arg(dir);
        cmd.arg("--index").arg(p.index.to_string());
        if retry {
            cmd.arg("--retry-failed");
        }
        let out = cmd
            .env("RAYON_NUM_THREADS", "1")
            .env(PARENT_VAR, std::process::id().to_string())
            .stdout(std::process::Stdio::null())
            .output()
            .context("cannot start a worker process")?;
        // Exit 1 is a failed point (recorded in its own directory), 130 an
        // interrupted one; anything else is the sweep's error.
        match out.status.code() {
            Some(0 | 1 | 130) => Ok(()),
            _ => anyhow::bail!(
                "worker for point {}: {}",
                p.index,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        }
    };
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                if INTERRUPTED.load(Ordering::Relaxed) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(p) = todo.get(k) else { break };
                let t = std::time::Instant::now();
                if let Err(e) = run(p) {
                    errors.lock().unwrap_or_else(|e| e.into_inner()).push(e);
                }
                let done = finished.fetch_add(1, Ordering::Relaxed) + 1;
                // A line per finished point, with the time the rest should
                // take at the pace so far.
                let status = status_of(&point_dir(dir, p))
                    .map_or("?".into(), |s| format!("{:?}", s.0).to_lowercase());
                let left = todo.len() - done;
                let eta = started.elapsed().as_secs_f64() / done as f64 * left as f64;
                bar.suspend(|| {
                    println!(
                        "point {} ({}): {status} in {} s; {done} of {} done, about {} s left",
                        p.index,
                        p.name,
                        crate::stats::plain(t.elapsed().as_secs_f64()),
                        todo.len(),
                        crate::stats::plain(eta)
                    )
                });
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = errors.into_inner().unwrap_or_else(|e| e.into_inner()).pop() {
        return Err(e);
    }
    let m = refresh(dir, manifest)?;
    Ok(Outcome {
        ran: todo.len(),
        skipped,
        failed: m
            .points
            .iter()
            .filter(|e| e.status == PointStatus::Failed)
            .map(|e| {
                (
                    e.point.index,
                    e.point.name.clone(),
                    e.error.clone().unwrap_or_default(),
                )
            })
            .collect(),
        unfinished: m
            .points
            .iter()
            .filter(|e| matches!(e.status, PointStatus::Unfinished | PointStatus::Pending))
            .count(),
    })
}
