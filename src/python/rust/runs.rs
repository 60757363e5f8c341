//! Run directories from Python: `tissue.run` (what `tissue run` does),
//! `tissue.open_run` (any run directory read back, trusting nothing in
//! it) and `tissue.open_sweep` (a collected sweep's tables).

use crate::convert::{dir_error, from_json, read_array, run_error, scene_error};
use crate::frame::Frame;
use crate::scene::Scene;
use anyhow::Context;
use pyo3::exceptions::{PyFileExistsError, PyFileNotFoundError, PyIndexError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;
use tissue::io::frames::{read_state, RunMarks, RunTrajectory, TissueFrame};
use tissue::io::run_dir::{check_fresh_run_dir, read_npy};
use tissue::io::trajectory::ShapeFrame;
use tissue::runner::{replicas, run_scene, RunOptions, Status};
use tissue::scene::Scene as CoreScene;
use tissue::simulation::Simulation as CoreSimulation;

/// How often the calling thread looks at Python's signals while a run
/// goes on in its own thread.
const POLL: Duration = Duration::from_millis(50);

/// Runs a scene (or its replicas) into `out` as `tissue run` does; the
/// failure message, if the run (or a replica) failed.
fn execute(
    scene: &CoreScene,
    sim: Option<CoreSimulation>,
    out: &Path,
    source: &str,
    options: RunOptions,
) -> anyhow::Result<Option<String>> {
    match sim {
        Some(sim) => {
            let s = run_scene(scene, sim, out, source, options)?;
            Ok((s.status == Status::Failed).then(|| s.error.unwrap_or_default()))
        }
        None => {
            let sims = replicas::build(scene)?;
            let failed = replicas::run_replicas(scene, sims, out, source, options.interrupt)?;
            Ok((failed > 0).then(|| format!("{failed} replicas failed (see their summary.json)")))
        }
    }
}

/// Runs `scene` into the run directory `out` (which must not exist or be
/// empty), as `tissue run` does: relaxation, the run, every output, the
/// replicas of `run.replicas` in parallel; returns `open_run(out)`. The
/// GIL is released meanwhile. Ctrl-C stops the run at the next step with
/// a checkpoint (status `interrupted`, continued by `tissue run --resume
/// out`) and raises KeyboardInterrupt. A run that fails raises
/// `tissue.RunError` (its directory records why).
#[pyfunction]
#[pyo3(signature = (scene, out, threads = None))]
pub fn run(py: Python<'_>, scene: &Scene, out: PathBuf, threads: Option<usize>) -> PyResult<Run> {
    let s = scene.inner.clone();
    check_fresh_run_dir(&out).map_err(PyFileExistsError::new_err)?;
    let sim = match s.run.replicas {
        1 => Some(py.detach(|| CoreSimulation::new(&s)).map_err(scene_error)?),
        _ => None,
    };
    let flag = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        threads,
        stop_after: None,
        quiet: true,
        interrupt: Some(flag.clone()),
    };
    let (tx, rx) = channel();
    // Waited on from the calling thread with the GIL released (a closure
    // that crosses `detach` must be Send: the receiver goes behind a lock).
    let rx = std::sync::Mutex::new(rx);
    let mut interrupt: Option<PyErr> = None;
    let (scene_ref, out_ref, source) = (&s, out.as_path(), scene.source.as_str());
    let result = std::thread::scope(|scope| {
        scope.spawn(move || {
            let _ = tx.send(execute(scene_ref, sim, out_ref, source, options));
        });
        loop {
            let received = py.detach(|| match rx.lock() {
                Ok(r) => r.recv_timeout(POLL),
                Err(_) => Err(RecvTimeoutError::Disconnected),
            });
            match received {
                Ok(r) => return r,
                Err(RecvTimeoutError::Timeout) => {
                    if interrupt.is_none() {
                        if let Err(e) = py.check_signals() {
                            flag.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                        }
                    }
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(anyhow::anyhow!("the run's thread ended without a result"))
                }
            }
        }
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match result.map_err(run_error)? {
        Some(why) => Err(run_error(format!(
            "the run failed: {why}; its directory is {}",
            out.display()
        ))),
        None => open_dir(&out),
    }
}

/// Opens the run directory `path` (a single run, a replicated one, a
/// sweep point's, or one `Simulation.save` wrote) for reading. Every file
/// is read when asked for, and one that is missing, damaged or not what
/// it should be raises `tissue.RunDirError` naming it.
#[pyfunction]
pub fn open_run(path: PathBuf) -> PyResult<Run> {
    open_dir(&path)
}

fn open_dir(path: &Path) -> PyResult<Run> {
    if !path.is_dir() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{} does not exist or is not a directory",
            path.display()
        )));
    }
    let scene_file = path.join("scene.toml");
    if !scene_file.is_file() {
        return Err(crate::RunDirError::new_err(format!(
            "{} is not a run directory (no scene.toml)",
            path.display()
        )));
    }
    let scene = CoreScene::from_file(&scene_file, &[]).map_err(|e| {
        crate::RunDirError::new_err(format!("{} is not a run directory: {e}", path.display()))
    })?;
    Ok(Run {
        path: path.to_path_buf(),
        scene,
    })
}

/// A run directory, read back.
#[pyclass(module = "tissue._tissue", frozen)]
pub struct Run {
    path: PathBuf,
    scene: CoreScene,
}

impl Run {
    fn marks(&self) -> PyResult<RunMarks> {
        RunMarks::of_run(&self.scene, &self.path).map_err(dir_error)
    }

    fn state(&self, dir: &str, time: f64) -> PyResult<Option<Frame>> {
        let dir = self.path.join(dir);
        if !dir.is_dir() {
            return Ok(None);
        }
        let (snap, box_sides, polarity) = read_state(&dir).map_err(dir_error)?;
        let shapes = TissueFrame::new(time, box_sides, &snap, polarity.as_deref(), &self.marks()?)
            .with_context(|| dir.display().to_string())
            .map_err(dir_error)?;
        Ok(Some(Frame::new(snap, polarity, shapes, self.scene.clone())))
    }

    fn json_file<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let path = self.path.join(name);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => {
                return Err(dir_error(anyhow::anyhow!(
                    "cannot read {}: {e}",
                    path.display()
                )))
            }
        };
        serde_json::from_str::<serde_json::Value>(&text).map_err(|e| {
            crate::RunDirError::new_err(format!("{} is not JSON: {e}", path.display()))
        })?;
        from_json(py, &text).map(Some)
    }
}

#[pymethods]
impl Run {
    /// The directory.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The scene it ran (`scene.toml`).
    #[getter]
    fn scene(&self) -> Scene {
        Scene::of(
            self.scene.clone(),
            &self.path.join("scene.toml").display().to_string(),
        )
    }

    /// `summary.json` as a dict; None when the run wrote none (killed, or
    /// a directory `Simulation.save` wrote).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.json_file(py, "summary.json")
    }

    /// `meta.json` as a dict (program, version, seed, command line, ...).
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.json_file(py, "meta.json")
    }

    /// The arrays of `observables/` by name (empty when the scene observed
    /// nothing or the run did not end).
    #[getter]
    fn observables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let dir = self.path.join("observables");
        if !dir.is_dir() {
            return Ok(d);
        }
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("cannot read {}", dir.display()))
            .map_err(dir_error)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "npy"))
            .collect();
        files.sort();
        for f in files {
            let name = f.file_stem().map(|s| s.to_string_lossy().to_string());
            d.set_item(name.unwrap_or_default(), read_array(py, &f)?)?;
        }
        Ok(d)
    }

    /// The final state (`final/`) as a `Frame`; None when the run did not
    /// complete.
    #[getter(r#final)]
    fn final_state(&self) -> PyResult<Option<Frame>> {
        self.state("final", self.scene.run.duration)
    }

    /// A failed run's last checked state (`last_valid/`), or None.
    #[getter]
    fn last_valid(&self) -> PyResult<Option<Frame>> {
        let step_file = self.path.join("last_valid").join("step.npy");
        let step = match step_file.is_file() {
            true => read_npy::<u64>(&step_file)
                .map_err(dir_error)?
                .1
                .first()
                .copied()
                .unwrap_or(0),
            false => 0,
        };
        self.state("last_valid", step as f64 * self.scene.run.dt)
    }

    /// `events.csv` of a cycling run as a dict of columns (numbers as
    /// float arrays, NaN where a row has none; `kind` as strings); None
    /// without cycling.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let path = self.path.join("events.csv");
        if !path.is_file() {
            return Ok(None);
        }
        read_csv(py, &path).map(Some)
    }

    /// The trajectory's frames, read one chunk at a time as they are
    /// iterated (`len()` reads only the chunks' times).
    fn frames(&self) -> PyResult<Frames> {
        let run = RunTrajectory::open(&self.path, "`open_run(...).frames()`")
            .map_err(crate::RunDirError::new_err)?;
        Ok(Frames {
            run,
            counts: None,
            chunk: 0,
            buffer: std::collections::VecDeque::new(),
        })
    }

    /// The replicas of a replicated run (`replicas/rNNN`), each a `Run`.
    #[getter]
    fn replicas(&self) -> PyResult<Vec<Run>> {
        let dir = self.path.join("replicas");
        if !dir.is_dir() {
            return Ok(Vec::new());
        }
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("cannot read {}", dir.display()))
            .map_err(dir_error)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        dirs.sort();
        dirs.iter().map(|d| open_dir(d)).collect()
    }

    fn __repr__(&self) -> String {
        format!("Run({})", self.path.display())
    }
}

/// A trajectory's frames: an iterator that holds one chunk at a time, and
/// a sequence (`len`, `frames[i]`) that reads the chunk holding frame i.
#[pyclass(module = "tissue._tissue")]
pub struct Frames {
    run: RunTrajectory,
    /// Frames per chunk, once counted.
    counts: Option<Vec<usize>>,
    /// Next chunk to read when iterating.
    chunk: usize,
    buffer: std::collections::VecDeque<(ShapeFrame, TissueFrame)>,
}

impl Frames {
    fn read(&self, k: usize) -> PyResult<Vec<(ShapeFrame, TissueFrame)>> {
        self.run.chunk_frames(k).map_err(dir_error)
    }

    fn frame(&self, (f, shapes): (ShapeFrame, TissueFrame)) -> Frame {
        Frame::new(f.snapshot, f.polarity, shapes, self.run.scene.clone())
    }

    fn counts(&mut self) -> PyResult<&[usize]> {
        if self.counts.is_none() {
            let mut counts = Vec::with_capacity(self.run.chunks.len());
            for c in &self.run.chunks {
                let times = read_npy::<f64>(&c.join("time.npy")).map_err(dir_error)?;
                counts.push(times.1.len());
            }
            self.counts = Some(counts);
        }
        Ok(self.counts.as_deref().unwrap_or_default())
    }
}

#[pymethods]
impl Frames {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self) -> PyResult<Option<Frame>> {
        while self.buffer.is_empty() {
            if self.chunk >= self.run.chunks.len() {
                return Ok(None);
            }
            self.buffer = self.read(self.chunk)?.into();
            self.chunk += 1;
        }
        Ok(self.buffer.pop_front().map(|f| self.frame(f)))
    }

    fn __len__(&mut self) -> PyResult<usize> {
        Ok(self.counts()?.iter().sum())
    }

    fn __getitem__(&mut self, index: isize) -> PyResult<Frame> {
        let n: usize = self.counts()?.iter().sum();
        let i = if index < 0 { index + n as isize } else { index };
        if i < 0 || i as usize >= n {
            return Err(PyIndexError::new_err(format!(
                "frame {index} of a trajectory of {n} frames"
            )));
        }
        let (mut i, mut k) = (i as usize, 0);
        while i >= self.counts()?[k] {
            i -= self.counts()?[k];
            k += 1;
        }
        let mut frames = self.read(k)?;
        if i >= frames.len() {
            return Err(crate::RunDirError::new_err(format!(
                "{}: fewer frames than its time.npy lists",
                self.run.chunks[k].display()
            )));
        }
        Ok(self.frame(frames.swap_remove(i)))
    }
}

/// A CSV file the program wrote, as a dict of columns: a column whose
/// every non-empty cell is a number becomes a float array (NaN for empty
/// cells), any other an array of strings.
fn read_csv<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyDict>> {
    let bad = |e: csv::Error| crate::RunDirError::new_err(format!("{}: {e}", path.display()));
    let mut reader = csv::Reader::from_path(path).map_err(bad)?;
    let header: Vec<String> = reader
        .headers()
        .map_err(bad)?
        .iter()
        .map(String::from)
        .collect();
    let mut columns: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for record in reader.records() {
        let record = record.map_err(bad)?;
        for (c, field) in columns.iter_mut().zip(record.iter()) {
            c.push(field.to_string());
        }
    }
    let numpy = py.import("numpy")?;
    let d = PyDict::new(py);
    for (name, cells) in header.iter().zip(columns) {
        let numbers: Option<Vec<f64>> = cells
            .iter()
            .map(|c| match c.trim() {
                "" => Some(f64::NAN),
                t => t.parse().ok(),
            })
            .collect();
        let value = match numbers {
            Some(v) if !cells.is_empty() => numpy::PyArray1::from_vec(py, v).into_any(),
            _ => numpy.call_method1("array", (PyList::new(py, cells)?,))?,
        };
        d.set_item(name, value)?;
    }
    Ok(d)
}

/// The tables `tissue sweep collect` wrote into the sweep directory
/// `path`: `{"table": columns of table.csv (one row per run), "points":
/// columns of points.csv (one row per parameter point)}`, each a dict of
/// numpy arrays.
#[pyfunction]
pub fn open_sweep(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    if !path.is_dir() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{} does not exist or is not a directory",
            path.display()
        )));
    }
    let d = PyDict::new(py);
    for name in ["table", "points"] {
        let file = path.join(format!("{name}.csv"));
        if !file.is_file() {
            return Err(crate::RunDirError::new_err(format!(
                "{} is missing: `tissue sweep collect {}` writes it",
                file.display(),
                path.display()
            )));
        }
        d.set_item(name, read_csv(py, &file)?)?;
    }
    Ok(d)
}
