//! `tissue.Simulation`: the program's simulation, stepped from Python.
//!
//! Steps run in chunks of at most [`CHUNK`] of wall time with the GIL
//! released, on the simulation's own thread pool; between two chunks, on
//! the calling thread, Python's signals are checked (Ctrl-C, Jupyter's
//! interrupt: `KeyboardInterrupt`, the state left at a step boundary) and
//! a callback that is due is called. No signal handler is installed. A
//! chunk ends where the program's own loop would let a caller stop (its
//! `Control::Stop`), so a run done in pieces is the run done at once, step
//! for step.

use crate::convert::{
    arrays_dict, dir_error, from_json, override_of, run_error, scene_error, steps_of,
};
use crate::frame::Frame;
use crate::scene::Scene;
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tissue::observe::tau_alpha_bound;
use tissue::observe::write::observable_arrays;
use tissue::runner::{save_checkpoint, summarise, Resumable, Status};
use tissue::scene::{Scene as CoreScene, SceneError as CoreSceneError};
use tissue::simulation::{Control, Outcome, Simulation as CoreSimulation, State};
use tissue::trigger::Trigger;
use tissue_models::Tissue;

/// The longest stretch of steps between two looks at Python's signals (a
/// step of N = 100000 cells takes about 0.05 s more).
const CHUNK: Duration = Duration::from_millis(50);

/// A simulation of a scene: relax it, run it, change its parameters
/// between steps, read its state and observables, save, copy and pickle
/// it. `threads` sizes its own thread pool (default: `RAYON_NUM_THREADS`
/// or every core); results do not depend on it.
#[pyclass(module = "tissue._tissue")]
pub struct Simulation {
    sim: CoreSimulation,
    pool: Arc<rayon::ThreadPool>,
    threads: Option<usize>,
    /// Relaxation done (a checkpoint's state always is).
    relaxed: bool,
    /// Why a step failed; a failed simulation runs no more.
    failed: Option<String>,
    /// Wall seconds of relaxation and of the run proper so far.
    seconds: [f64; 2],
    /// Where its scene came from, for `meta.json`.
    source: String,
    created: Instant,
}

/// What a pickle holds: the scene's TOML and the state, as a checkpoint
/// holds it.
#[derive(serde::Serialize, serde::Deserialize)]
struct Pickled<S> {
    scene: String,
    source: String,
    relaxed: bool,
    seconds: [f64; 2],
    state: S,
}

fn pool(threads: Option<usize>) -> PyResult<Arc<rayon::ThreadPool>> {
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads = 0 is not allowed: must be None (every core) or a whole number >= 1",
        ));
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        builder = builder.num_threads(t);
    }
    builder
        .build()
        .map(Arc::new)
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the thread pool: {e}")))
}

impl Simulation {
    fn wrap(
        sim: CoreSimulation,
        threads: Option<usize>,
        relaxed: bool,
        seconds: [f64; 2],
        source: String,
    ) -> PyResult<Self> {
        Ok(Self {
            sim,
            pool: pool(threads)?,
            threads,
            relaxed,
            failed: None,
            seconds,
            source,
            created: Instant::now(),
        })
    }

    fn usable(&self) -> PyResult<()> {
        match &self.failed {
            Some(why) => Err(run_error(format!(
                "the simulation failed and runs no more: {why}"
            ))),
            None => Ok(()),
        }
    }

    /// Relaxes unless done, in chunks with the GIL released and Python's
    /// signals checked between them (an interrupted relaxation continues
    /// where it stopped at the next call).
    fn ensure_relaxed(&mut self, py: Python<'_>) -> PyResult<()> {
        self.usable()?;
        while !self.relaxed {
            let (pool, sim) = (self.pool.clone(), &mut self.sim);
            let start = Instant::now();
            let result = py.detach(|| {
                pool.install(|| {
                    sim.relax_until(&mut |_| match start.elapsed() >= CHUNK {
                        true => Control::Stop,
                        false => Control::Continue,
                    })
                })
            });
            self.seconds[0] += start.elapsed().as_secs_f64();
            match result {
                Ok(Outcome::Complete) => self.relaxed = true,
                Ok(Outcome::Stopped) => py.check_signals()?,
                Err(e) => {
                    self.failed = Some(e.to_string());
                    return Err(run_error(e));
                }
            }
        }
        Ok(())
    }

    /// Steps towards step `target`, with the GIL released, for at most
    /// [`CHUNK`] or until `trigger` fires; returns the step reached.
    fn chunk(&mut self, py: Python<'_>, target: u64, trigger: Trigger) -> PyResult<u64> {
        let (pool, sim) = (self.pool.clone(), &mut self.sim);
        let start = Instant::now();
        let result = py.detach(|| {
            pool.install(|| {
                sim.run_until(target, &mut |s| {
                    if trigger.fires(s.steps_done()) || start.elapsed() >= CHUNK {
                        Control::Stop
                    } else {
                        Control::Continue
                    }
                })
            })
        });
        self.seconds[1] += start.elapsed().as_secs_f64();
        if let Err(e) = result {
            self.failed = Some(e.to_string());
            return Err(run_error(e));
        }
        Ok(self.sim.steps_done())
    }

    /// `n` steps, with the callback every `every` time units.
    fn advance(
        slf: &Bound<'_, Self>,
        n: u64,
        every: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let py = slf.py();
        if every.is_some() != callback.is_some() {
            return Err(PyTypeError::new_err(
                "every and callback go together: run(duration, every=t, callback=f)",
            ));
        }
        let (target, trigger) = {
            let mut this = slf.borrow_mut();
            this.ensure_relaxed(py)?;
            let dt = this.sim.scene().run.dt;
            let trigger = match every {
                Some(e) => match steps_of("every", e, dt)? {
                    0 => {
                        return Err(PyValueError::new_err(format!(
                            "every = {e} is not allowed: must be at least one step (dt = {dt})"
                        )))
                    }
                    k => Trigger::every_steps(k),
                },
                None => Trigger::Never,
            };
            (this.sim.steps_done() + n, trigger)
        };
        loop {
            let step = {
                let mut this = slf.borrow_mut();
                if this.sim.steps_done() >= target {
                    return Ok(true);
                }
                this.chunk(py, target, trigger)?
            };
            py.check_signals()?;
            if let Some(f) = callback.as_ref().filter(|_| trigger.fires(step)) {
                let answer = f.call1((slf,))?;
                let stop = if answer.is_none() {
                    false
                } else {
                    answer.extract::<bool>().map_err(|_| {
                        PyTypeError::new_err(format!(
                            "the callback returned {answer}: return True to stop the run, \
                             None or False to go on"
                        ))
                    })?
                };
                if stop {
                    return Ok(false);
                }
            }
        }
    }

    fn frame(&self) -> PyResult<Frame> {
        let snap = self.sim.snapshot();
        let shapes = self.sim.frame(&snap).map_err(run_error)?;
        Ok(Frame::new(
            snap,
            self.sim.polarity(),
            shapes,
            self.sim.scene().clone(),
        ))
    }

    fn pickled(&self) -> PyResult<Vec<u8>> {
        serde_json::to_vec(&Pickled {
            scene: self.sim.scene().to_toml(),
            source: self.source.clone(),
            relaxed: self.relaxed,
            seconds: self.seconds,
            state: self.sim.checkpoint(),
        })
        .map_err(run_error)
    }
}

/// Whether `state`, read back, fits `scene`: a message saying what does not.
fn check(state: &State, scene: &CoreScene, what: &str) -> PyResult<()> {
    state
        .check_against(scene)
        .map_err(|why| crate::RunDirError::new_err(format!("{what} does not fit its scene: {why}")))
}

#[pymethods]
impl Simulation {
    /// Builds the initial tissue of `scene` (a random Voronoi tissue of its
    /// seed). A scene with a `[trajectory]` table is refused: a simulation
    /// keeps its state in memory (`tissue.run` writes trajectories; a
    /// callback can record frames).
    #[new]
    #[pyo3(signature = (scene, threads = None))]
    fn new(scene: &Scene, threads: Option<usize>) -> PyResult<Self> {
        let s = &scene.inner;
        if s.trajectory.is_some() {
            return Err(scene_error(CoreSceneError::FixedDuringRun {
                field: "trajectory".into(),
                reason: "a Simulation writes no run directory; tissue.run(scene, out) writes \
                         trajectories, or remove the table with scene.set(\"trajectory\", None)"
                    .into(),
            }));
        }
        let sim = CoreSimulation::new(s).map_err(scene_error)?;
        Self::wrap(sim, threads, false, [0.0; 2], scene.source.clone())
    }

    /// Relaxes the random start at v0 = 0 for `run.relax` (what `tissue run`
    /// does first). `run` and `step` relax first when this was not called.
    fn relax(&mut self, py: Python<'_>) -> PyResult<()> {
        if self.relaxed {
            return Err(PyRuntimeError::new_err(
                "the simulation is relaxed already (relaxation comes once, before the run)",
            ));
        }
        self.ensure_relaxed(py)
    }

    /// Runs `duration` time units (rounded to whole steps of `run.dt`),
    /// relaxing first if needed. With `every` and `callback`, calls
    /// `callback(sim)` every `every` time units of the run proper; it may
    /// read the state, call `sim.set(...)`, and return True to stop the
    /// run there (None or False go on); an exception in it stops the run
    /// at that step and propagates. Returns True when every step was done,
    /// False when the callback stopped it. Ctrl-C raises KeyboardInterrupt
    /// within a chunk (about 0.05 s), the state at a step boundary:
    /// `sim.run(remaining)` continues it exactly. `run.duration` of the
    /// scene grows when the run goes beyond it (the lags of MSD and Q were
    /// laid out for the scene's run.duration when it was built).
    #[pyo3(signature = (duration, every = None, callback = None))]
    fn run(
        slf: &Bound<'_, Self>,
        duration: f64,
        every: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let n = steps_of("duration", duration, slf.borrow().sim.scene().run.dt)?;
        Self::advance(slf, n, every, callback)
    }

    /// Runs `n` steps; otherwise as `run`.
    #[pyo3(signature = (n = 1, every = None, callback = None))]
    fn step(
        slf: &Bound<'_, Self>,
        n: u64,
        every: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        Self::advance(slf, n, every, callback)
    }

    /// Sets a parameter between two steps, validated with the whole scene:
    /// one of `tissue.CHANGEABLE` (model.v0, model.dr, model.s0,
    /// model.temperature, model.ka, model.kp, cycling.tau_delta,
    /// run.duration). Any other key raises `tissue.SceneError` saying it
    /// cannot change during a run; the state is then unchanged.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.usable()?;
        if value.is_none() {
            return Err(scene_error(CoreSceneError::FixedDuringRun {
                field: key.into(),
                reason: "a running simulation takes new values, it cannot remove a field".into(),
            }));
        }
        self.sim.set(&override_of(key, value)?).map_err(scene_error)
    }

    /// Time of the run proper reached.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Steps of the run proper done.
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.steps_done()
    }

    /// The time step.
    #[getter]
    fn dt(&self) -> f64 {
        self.sim.scene().run.dt
    }

    /// Cells now.
    #[getter]
    fn n_cells(&self) -> usize {
        self.sim.model().n_cells()
    }

    /// Whether relaxation is done.
    #[getter]
    fn relaxed(&self) -> bool {
        self.relaxed
    }

    /// The thread count asked for (None: the default).
    #[getter]
    fn threads(&self) -> Option<usize> {
        self.threads
    }

    /// A copy of the scene as it drives the simulation now (with the
    /// changes `set` made).
    #[getter]
    fn scene(&self) -> Scene {
        Scene::of(self.sim.scene().clone(), &self.source)
    }

    /// A copy of the state now, as a `Frame` of numpy arrays.
    fn snapshot(&self) -> PyResult<Frame> {
        self.frame()
    }

    /// What the observers measured so far: the arrays of a run's
    /// `observables/` (lag, msd, msd_com_removed, overlap,
    /// overlap_com_removed, origins, alpha_time, alpha, stress,
    /// c_sigma_lag, c_sigma: those the scene asked for) and the scalars of
    /// its `summary.json` (tau_alpha and tau_alpha_raw, None when not
    /// reached, tau_alpha_note, diffusion_fit, ...), plus
    /// `tau_alpha_lower_bound`: the largest lag when Q(t) stays above 1/e.
    fn observables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let obs = self.sim.observables();
        let d = arrays_dict(py, &observable_arrays(&obs))?;
        let scalars = serde_json::to_string(&obs.summary).map_err(run_error)?;
        d.update(from_json(py, &scalars)?.cast::<pyo3::types::PyMapping>()?)?;
        if let Some(c) = &obs.dynamics {
            d.set_item("tau_alpha_lower_bound", tau_alpha_bound(c))?;
        }
        Ok(d)
    }

    /// The `summary.json` a run of this simulation would write now (status
    /// `incomplete` before the scene's run.duration, `complete` at it,
    /// `failed` after a failure): sizes, timings, counters (T1s,
    /// untangles, ...), cycling counts and the observers' scalars.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let obs = self.sim.observables();
        let threads = self.pool.current_num_threads();
        let scene = self.sim.scene();
        let mut s = summarise(
            scene,
            &self.sim,
            obs.summary,
            None,
            self.seconds,
            threads,
            self.created,
        );
        s.status = match (&self.failed, self.sim.steps_done() >= scene.steps()) {
            (Some(_), _) => Status::Failed,
            (None, true) => Status::Complete,
            (None, false) => Status::Incomplete,
        };
        s.error = self.failed.clone();
        from_json(py, &serde_json::to_string(&s).map_err(run_error)?)
    }

    /// Writes the simulation as a stopped run directory `path` (which must
    /// not exist or be empty): `scene.toml` (the scene as it is now),
    /// `meta.json` and `checkpoint.json`, in the format of run directories,
    /// so that `tissue run --resume path` continues it to the scene's
    /// run.duration and `Simulation.load(path)` reads it back. Nothing is
    /// written half: the directory appears whole or not at all.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.usable()?;
        if !self.relaxed {
            return Err(PyRuntimeError::new_err(
                "save a relaxed simulation (call relax() or run() first): a checkpoint is a \
                 state of the run proper",
            ));
        }
        save_checkpoint(&path, self.sim.scene(), self.sim.checkpoint(), self.seconds)
            .map_err(dir_error)
    }

    /// The simulation saved in `path`: a directory `sim.save` wrote, or a
    /// stopped run's (`tissue run --stop-after`, an interrupted one). A
    /// trajectory that run was writing is not continued (its frames stay
    /// in the directory), with a warning.
    #[staticmethod]
    #[pyo3(signature = (path, threads = None))]
    fn load(py: Python<'_>, path: PathBuf, threads: Option<usize>) -> PyResult<Self> {
        if !path.is_dir() {
            return Err(PyFileNotFoundError::new_err(format!(
                "{} does not exist or is not a directory: load takes the directory sim.save or \
                 a stopped run wrote",
                path.display()
            )));
        }
        let (mut scene, mut state) = Resumable::open_checkpoint(&path)
            .map_err(dir_error)?
            .into_parts();
        if state.drop_trajectory() {
            scene.trajectory = None;
            PyErr::warn(
                py,
                &py.get_type::<pyo3::exceptions::PyUserWarning>(),
                &std::ffi::CString::new(format!(
                    "{}: the trajectory of this run is not continued (its frames stay there)",
                    path.display()
                ))
                .unwrap_or_default(),
                1,
            )?;
        }
        let sim = CoreSimulation::resume(&scene, state, None);
        Self::wrap(
            sim,
            threads,
            true,
            [0.0; 2],
            format!("checkpoint {}", path.display()),
        )
    }

    /// A fork: the same state, stepped on from here independently (the
    /// same steps as this one would take). Its own thread pool.
    fn copy(&self) -> PyResult<Self> {
        let mut c = Self::wrap(
            self.sim.clone(),
            self.threads,
            self.relaxed,
            self.seconds,
            self.source.clone(),
        )?;
        c.failed = self.failed.clone();
        Ok(c)
    }

    fn __copy__(&self) -> PyResult<Self> {
        self.copy()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.copy()
    }

    /// Pickles as its scene and state (a checkpoint's content).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.borrow();
        this.usable()?;
        let restore = py.get_type::<Self>().getattr("_restore")?;
        let args = (PyBytes::new(py, &this.pickled()?), this.threads).into_pyobject(py)?;
        PyTuple::new(py, [restore, args.into_any()])
    }

    /// The inverse of `__reduce__`.
    #[staticmethod]
    fn _restore(data: &[u8], threads: Option<usize>) -> PyResult<Self> {
        let p: Pickled<State> = serde_json::from_slice(data)
            .map_err(|e| crate::RunDirError::new_err(format!("not a pickled simulation: {e}")))?;
        let scene = CoreScene::from_text(&p.scene, "pickled scene", &[]).map_err(scene_error)?;
        check(&p.state, &scene, "the pickled state")?;
        let sim = CoreSimulation::resume(&scene, p.state, None);
        Self::wrap(sim, threads, p.relaxed, p.seconds, p.source)
    }

    /// The snapshot picture of the state now (`plots/tissue.png`'s drawing).
    fn _repr_png_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        self.frame()?._repr_png_(py)
    }

    fn __repr__(&self) -> String {
        let s = self.sim.scene();
        format!(
            "Simulation({}, n_cells={}, t={}, steps={}, relaxed={})",
            s.model.kind.name(),
            self.sim.model().n_cells(),
            self.sim.time(),
            self.sim.steps_done(),
            self.relaxed
        )
    }
}
