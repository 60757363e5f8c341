//! One run: parameters (the scene and the triggers derived from it), the
//! [`State`] that evolves, scratch arrays, and the step loop.
//!
//! Each step: velocities from the model (shape forces + self-propulsion),
//! the integrator's move, rotational diffusion of the polarities, topology
//! maintenance (T1s and fold repairs every `t_T1`), the cell-cycling
//! protocol, and a full sanity check every `run.sanity_every` steps,
//! deferred to the next step with settled topology (see
//! [`Tissue::after_step`]); a run ends on a settled topology. Where a
//! check fails (or a fold outlasts `run.fold_grace`) the model's last
//! resort, [`Tissue::untangle`], is tried before the run stops.
//!
//! The state is its own checkpoint: everything that evolves is in
//! [`State`], which serialises whole, and the step is a function of the
//! parameters and that state. Scratch arrays hold nothing between steps.

mod change;
mod initial;
mod step;

use crate::cycling::Cycling;
use crate::dynamics::drive::{ActiveDrive, ThermalDrive};
use crate::dynamics::folds::FoldEpisodes;
use crate::dynamics::hilbert::hilbert_order;
use crate::dynamics::integrator::{cap_displacements, euler_displacement};
use crate::dynamics::setup::initial_model;
use crate::io::frames::{MarkedEvent, RunMarks, TissueFrame};
use crate::io::trajectory::TrajectoryWriter;
use crate::observe::{Observables, Observers};
use crate::scene::{Scene, SceneError};
use crate::trigger::Trigger;
pub use change::CHANGEABLE;
use std::path::Path;
use thiserror::Error;
use tissue_models::tissue::Snapshot;
use tissue_models::{Counter, Model, ModelError, Tissue, Vec2};

/// A run stopped because the state became invalid.
#[derive(Debug, Error)]
#[error("{phase} step {step} (t = {time}): {source}{}", .hint.as_ref().map_or(String::new(), |h| format!("; {h}")))]
pub struct RunError {
    /// Relaxation or the run proper.
    pub phase: Phase,
    /// Step at which the check failed.
    pub step: u64,
    /// Simulated time of that step.
    pub time: f64,
    /// What broke.
    pub source: Failure,
    /// What the user can change so that it does not, where that is known.
    pub hint: Option<String>,
}

/// The part of a run a step belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The descent at v0 = 0 before the run proper.
    Relaxation,
    /// The run proper.
    Run,
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Phase::Relaxation => "relaxation",
            Phase::Run => "run",
        })
    }
}

/// What stopped a run.
#[derive(Debug, Error)]
pub enum Failure {
    /// The model's state became invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An observer could not follow the state.
    #[error("observer: {0}")]
    Observer(String),
    /// The trajectory could not be written.
    #[error("trajectory output: {0}")]
    Output(String),
}

/// A state that passed the full sanity check, as arrays.
#[derive(Clone, Debug)]
pub struct ValidState {
    /// Step of the run proper (0: after relaxation).
    pub step: u64,
    /// The state.
    pub snapshot: Snapshot,
    /// Polarity angles, for active models.
    pub polarity: Option<Vec<f64>>,
}

/// What the caller of [`Simulation::run`] wants after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop here; the run can be resumed from [`Simulation::checkpoint`].
    Stop,
}

/// How [`Simulation::run`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every step done, the final state checked.
    Complete,
    /// Stopped by the caller before the last step.
    Stopped,
}

/// Steps split by the displacement cap (`run.max_move`).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct SplitCounts {
    /// Steps that were split.
    pub capped_steps: u64,
    /// Moves those took (the SPV's: each stiff block's, summed).
    pub substeps: u64,
}

/// Everything of a run proper that evolves: model, active drive, protocol,
/// observer accumulators, trajectory buffer, counters. A checkpoint is this
/// struct written out; cloning it forks the run. (The thermal drive and the
/// schedule are functions of the scene, stored beside it in `scene.toml`.)
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct State {
    /// Steps of the run proper done.
    pub steps_done: u64,
    /// A sanity check is due at the next step with settled topology.
    check_pending: bool,
    /// The topology was settled after the last step.
    settled: bool,
    /// Steps split by the displacement cap.
    split: SplitCounts,
    /// The model's counters when relaxation ended.
    relax_counters: Vec<(String, u64)>,
    /// The tissue.
    model: Model,
    /// Polarities, for active models.
    drive: Option<ActiveDrive>,
    /// The observers the scene asked for.
    observers: Observers,
    /// The trajectory writer, when the run writes one.
    trajectory: Option<TrajectoryWriter>,
    /// The cell-cycling protocol, when the scene has `[cycling]`.
    cycling: Option<Cycling>,
    /// Folds the repair left.
    folds: FoldEpisodes,
    /// Re-sorts of the cells along a Hilbert curve done (`run.sort_every`).
    #[serde(default)]
    sorts: u64,
    /// Relaxation steps done, while relaxation is under way (a relaxation
    /// stopped by its caller continues from here).
    #[serde(default)]
    relax_step: u64,
}

impl State {
    /// The tissue.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The trajectory writer, when the run writes one.
    pub fn trajectory(&self) -> Option<&TrajectoryWriter> {
        self.trajectory.as_ref()
    }

    /// Stops writing the trajectory (a state continued where its run
    /// directory is not: the Python module); returns whether there was one.
    /// The frames written so far stay in the run directory.
    pub fn drop_trajectory(&mut self) -> bool {
        self.trajectory.take().is_some()
    }

    /// Whether this state (read back from a checkpoint) can be a state of a
    /// run of `scene`: the model's geometry, box and drive, the protocol,
    /// observers and trajectory the scene asks for, a step within the run,
    /// and the model's full sanity check where the topology is settled and
    /// no fold is open (a run's check would wait for both), else the checks
    /// that hold after every step ([`Tissue::structure_check`]). The
    /// message says what does not fit.
    pub fn check_against(&self, scene: &Scene) -> Result<(), String> {
        let m = &scene.model;
        let vertex = matches!(self.model, Model::Vertex(_));
        if vertex != m.kind.is_vertex() {
            return Err(format!(
                "it holds a {} model, the scene a {} one",
                if vertex { "vertex" } else { "Voronoi" },
                m.kind.name()
            ));
        }
        let bx = self.model.periodic_box();
        let (lx, ly) = scene.box_sides();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        if !close(bx.lx(), lx) || !close(bx.ly(), ly) {
            return Err(format!(
                "its box is {} x {}, the scene's {lx} x {ly} ({} cells)",
                bx.lx(),
                bx.ly(),
                m.n_cells
            ));
        }
        if self.drive.is_some() != m.has_polarity() {
            return Err("its polarities do not fit the scene's drive".into());
        }
        if let Some(d) = &self.drive {
            if d.angles().len() != self.model.n_cells() {
                return Err(format!(
                    "it holds {} polarities for {} cells",
                    d.angles().len(),
                    self.model.n_cells()
                ));
            }
        }
        let parts = [
            ("[cycling]", self.cycling.is_some(), scene.cycling.is_some()),
            (
                "[trajectory]",
                self.trajectory.is_some(),
                scene.trajectory.is_some(),
            ),
        ];
        if let Some((name, _, wanted)) = parts.iter().find(|(_, has, wanted)| has != wanted) {
            return Err(format!(
                "the scene {} {name} and the state {}",
                if *wanted { "has" } else { "has no" },
                if *wanted { "none" } else { "one" }
            ));
        }
        if self.steps_done > scene.steps() {
            return Err(format!(
                "it is at step {}, after the run's last ({})",
                self.steps_done,
                scene.steps()
            ));
        }
        // The full check holds only on a settled topology with no fold
        // open (where a run's own checks fall); between two topology
        // passes a cell may be folded or an edge have passed through zero,
        // so such a state gets the checks that hold after every step.
        let checked = if self.settled && self.model.unresolved_folds() == 0 {
            self.model.sanity_check()
        } else {
            self.model.structure_check()
        };
        checked.map_err(|e| format!("its tissue is invalid: {e}"))
    }

    /// Lists the cells along a Hilbert curve of their centres (the model's
    /// arrays and the polarities alike; everything else follows cells by
    /// tag), unless they already are or the model refuses.
    fn sort_cells(&mut self) {
        let mut centres = Vec::new();
        self.model.cell_centres(&mut centres);
        let order = hilbert_order(self.model.periodic_box(), &centres);
        if order.iter().enumerate().all(|(i, &o)| i == o as usize) {
            return;
        }
        if self.model.reorder_cells(&order) {
            if let Some(d) = self.drive.as_mut() {
                d.reorder(&order);
            }
            self.sorts += 1;
        }
    }
}

/// The periodic actions of a run, from its scene.
#[derive(Clone, Copy, Debug)]
struct Schedule {
    /// The vertex models' topology pass (`t1.interval`).
    topology: Trigger,
    /// Full sanity checks (`run.sanity_every`).
    sanity: Trigger,
    /// `run.fold_grace` in steps.
    fold_grace: u64,
    /// `run.untangle`: whether a failed check may be met by
    /// [`Tissue::untangle`].
    untangle: bool,
    /// Re-sorts of the cells along a Hilbert curve (`run.sort_every`).
    sort: Trigger,
}

impl Schedule {
    fn of(scene: &Scene) -> Self {
        Self {
            topology: Trigger::every_time(scene.t1.interval, scene.run.dt),
            sanity: Trigger::every_steps(scene.run.sanity_every),
            fold_grace: (scene.run.fold_grace / scene.run.dt).round() as u64,
            untangle: scene.run.untangle,
            sort: Trigger::every_steps(scene.run.sort_every),
        }
    }
}

/// Arrays the step fills and uses within itself, sized to the degrees of
/// freedom (kept to avoid allocation in the step loop).
#[derive(Clone, Default)]
struct Scratch {
    velocity: Vec<Vec2>,
    /// Heun's velocities at the predicted point; a stiff block's moves.
    predicted: Vec<Vec2>,
    displacement: Vec<Vec2>,
    /// The cells moving faster than the cap, and their blocks (with their
    /// neighbours: [`super::integrator`]'s capped step).
    fast: Vec<usize>,
    blocks: Vec<Vec<usize>>,
}

impl Scratch {
    fn sized(n: usize) -> Self {
        let mut s = Self::default();
        s.resize(n);
        s
    }

    fn resize(&mut self, n: usize) {
        for v in [
            &mut self.velocity,
            &mut self.predicted,
            &mut self.displacement,
        ] {
            v.resize(n, Vec2::zeros());
        }
    }
}

/// A model being stepped: parameters, state, scratch.
#[derive(Clone)]
pub struct Simulation {
    scene: Scene,
    schedule: Schedule,
    /// The thermal drive, when `model.temperature > 0` (stateless).
    thermal: Option<ThermalDrive>,
    state: State,
    scratch: Scratch,
    /// The last state that passed a full check (after relaxation, then at
    /// every check), written out instead of an invalid one when a run
    /// fails. A record, not part of the dynamics: a resumed run starts
    /// without one.
    last_valid: Option<ValidState>,
}

impl Simulation {
    /// Builds the initial state: a random tissue of the seed, or the saved
    /// state `run.initial` names. Fails (as a scene error naming `seed` and
    /// `model.n_cells`) when the random tissue is not a valid mesh, which can
    /// happen for very small N, or (naming `run.initial`) when the saved
    /// state does not fit the scene.
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        let (model, saved_polarity) = match &scene.run.initial {
            Some(dir) => initial::saved_state(scene, dir)?,
            None => (initial_model(scene)?, None),
        };
        let m = &scene.model;
        let drive = m.has_polarity().then(|| match &saved_polarity {
            Some(angles) => ActiveDrive::from_angles(m.v0, m.dr, scene.seed, angles),
            None => ActiveDrive::new(m.v0, m.dr, scene.seed, model.cell_tags()),
        });
        let cycling = scene
            .cycling
            .as_ref()
            .map(|c| Cycling::new(c, scene.seed, &model, m.a0));
        let state = State {
            steps_done: 0,
            check_pending: false,
            settled: true,
            split: SplitCounts::default(),
            relax_counters: Vec::new(),
            model,
            drive,
            observers: Observers::new(scene),
            trajectory: None,
            cycling,
            folds: FoldEpisodes::default(),
            sorts: 0,
            relax_step: 0,
        };
        Ok(Self::resume(scene, state, None))
    }

    /// The simulation of `scene` continued from `state`; its trajectory (if
    /// any) goes on in `run_dir`. The scene gives the parameters: a state
    /// may be continued under another step or integrator (`tissue
    /// accuracy` does).
    pub fn resume(scene: &Scene, mut state: State, run_dir: Option<&Path>) -> Self {
        if let (Some(w), Some(dir)) = (state.trajectory.as_mut(), run_dir) {
            w.set_run_dir(dir);
        }
        let m = &scene.model;
        Self {
            scene: scene.clone(),
            schedule: Schedule::of(scene),
            thermal: (m.temperature > 0.0).then(|| ThermalDrive::new(m.temperature, scene.seed)),
            scratch: Scratch::sized(state.model.n_dof()),
            state,
            last_valid: None,
        }
    }

    /// The scene whose parameters drive the simulation now (with the
    /// changes [`Simulation::set`] made and `run.duration` extended by
    /// [`Simulation::run_until`]).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.state.model
    }

    /// Polarity angles, when the model is active.
    pub fn polarity(&self) -> Option<Vec<f64>> {
        self.state.drive.as_ref().map(|d| d.angles())
    }

    /// Relaxes at v0 = 0 (no polarity noise) for `run.relax`, with a T1 pass
    /// and a fold repair after every step and every move capped at a quarter
    /// of the T1 threshold, so that no edge can shrink through zero length
    /// between two passes (a random Voronoi start has vertex speeds near 10).
    ///
    /// Relaxation is preparation, not dynamics: on the way down from a
    /// random start, thin fingers of cells can fold for a few steps and
    /// unfold again. So the mesh is checked at the end; if it is invalid
    /// then, relaxation goes on, one more `run.relax` at most, until it is.
    pub fn relax(&mut self, progress: &mut dyn FnMut(u64)) -> Result<(), RunError> {
        self.relax_until(&mut |step| {
            progress(step);
            Control::Continue
        })
        .map(|_| ())
    }

    /// [`Simulation::relax`], calling `after_step` with the step after every
    /// step; it may stop the relaxation there (`Outcome::Stopped`), and a
    /// later call continues it from that step, exactly (the Python module
    /// stops it for Ctrl-C).
    pub fn relax_until(
        &mut self,
        after_step: &mut dyn FnMut(u64) -> Control,
    ) -> Result<Outcome, RunError> {
        let result = self.descend(after_step);
        if !matches!(result, Ok(Outcome::Stopped)) {
            // The relaxation is over, done or failed: what it counted (its
            // T1s, its repairs) is not the run proper's.
            self.state.relax_counters = self
                .state
                .model
                .counters()
                .into_iter()
                .map(|(k, v)| (k.name().to_string(), v))
                .collect();
        }
        result
    }

    /// The steps of [`Simulation::relax_until`], from where it stopped.
    fn descend(&mut self, after_step: &mut dyn FnMut(u64) -> Control) -> Result<Outcome, RunError> {
        let cap = 0.25 * self.scene.t1.threshold.max(0.01);
        let steps = self.scene.relax_steps();
        let (model, scratch) = (&mut self.state.model, &mut self.scratch);
        for step in self.state.relax_step + 1..=2 * steps {
            model.velocities(None, &mut scratch.velocity);
            euler_displacement(
                &scratch.velocity,
                self.scene.run.dt,
                &mut scratch.displacement,
            );
            cap_displacements(&mut scratch.displacement, cap);
            model
                .displace(&scratch.displacement)
                .map_err(|source| error(&self.scene, Phase::Relaxation, step, source))?;
            model.maintain_topology();
            let control = after_step(step.min(steps));
            // A fold the repair left fails the check anyway: while one is
            // open the check (a quarter second at N = 100000) waits, as the
            // run's checks do, but for the last step's verdict.
            if step >= steps && (model.unresolved_folds() == 0 || step == 2 * steps) {
                match model.sanity_check() {
                    Ok(()) => break,
                    Err(source) if step == 2 * steps => {
                        if self.schedule.untangle && model.untangle() {
                            break;
                        }
                        let mut e = error(&self.scene, Phase::Relaxation, step, source);
                        e.hint = Some(relaxation_hint(&self.scene, self.schedule.untangle));
                        return Err(e);
                    }
                    Err(_) => {}
                }
            }
            self.state.relax_step = step;
            if control == Control::Stop {
                return Ok(Outcome::Stopped);
            }
        }
        self.state.relax_step = 0;
        self.last_valid = Some(self.valid_state(0));
        Ok(Outcome::Complete)
    }

    /// Writes a trajectory frame into `writer` every time it is due, from
    /// the state the run starts from on.
    pub fn set_trajectory(&mut self, writer: TrajectoryWriter) {
        self.state.trajectory = Some(writer);
    }

    /// Observers and the trajectory at `step`, when they are due.
    fn observe(&mut self, step: u64) -> Result<(), RunError> {
        let s = &mut self.state;
        if s.observers.any() {
            s.observers
                .sample(step, &s.model)
                .map_err(|e| error(&self.scene, Phase::Run, step, Failure::Observer(e)))?;
        }
        let Some(w) = s.trajectory.as_mut().filter(|w| w.due(step)) else {
            return Ok(());
        };
        let time = step as f64 * self.scene.run.dt;
        let polarity = s.drive.as_ref().map(|d| d.angles());
        w.sample(step, time, &s.model, polarity.as_deref())
            .map_err(|e| {
                error(
                    &self.scene,
                    Phase::Run,
                    step,
                    Failure::Output(format!("{e:#}")),
                )
            })
    }

    fn valid_state(&self, step: u64) -> ValidState {
        ValidState {
            step,
            snapshot: self.state.model.snapshot(),
            polarity: self.polarity(),
        }
    }

    /// The last state that passed a full check, if any.
    pub fn last_valid(&self) -> Option<&ValidState> {
        self.last_valid.as_ref()
    }

    /// The model's counters when relaxation ended (empty before).
    pub fn relax_counters(&self) -> &[(String, u64)] {
        &self.state.relax_counters
    }

    /// Steps of the run proper completed (all of them after a complete run,
    /// the last valid one after a failed run).
    pub fn steps_done(&self) -> u64 {
        self.state.steps_done
    }

    /// Runs the steps of `run.duration` not done yet, calling `after_step`
    /// after every step but the last; it may stop the run there (to
    /// checkpoint it, or on a signal).
    pub fn run(
        &mut self,
        after_step: &mut dyn FnMut(&Simulation) -> Control,
    ) -> Result<Outcome, RunError> {
        self.run_until(self.scene.steps(), after_step)
    }

    /// Runs up to step `until` of the run proper (`run.duration` extended
    /// to it when it lies beyond), calling `after_step` after every step
    /// but the run's last, and stops (`Outcome::Stopped`) after step
    /// `until` when that is not the run's last step. The run's end (the
    /// trajectory flushed, the topology settled, the full check) comes
    /// only at its last step, so a run done in pieces is the run done in
    /// one call, step for step.
    pub fn run_until(
        &mut self,
        until: u64,
        after_step: &mut dyn FnMut(&Simulation) -> Control,
    ) -> Result<Outcome, RunError> {
        if until > self.scene.steps() {
            self.scene.run.duration = until as f64 * self.scene.run.dt;
        }
        let last = self.scene.steps();
        if self.state.steps_done >= until.min(last) {
            return Ok(Outcome::Stopped);
        }
        if self.state.steps_done == 0 {
            self.observe(0)?;
        }
        for step in self.state.steps_done + 1..=until {
            self.advance(step)
                .map_err(|source| error(&self.scene, Phase::Run, step, source))?;
            self.observe(step)?;
            if step < last && (step == until || after_step(self) == Control::Stop) {
                return Ok(Outcome::Stopped);
            }
        }
        if let Some(w) = self.state.trajectory.as_mut() {
            w.flush().map_err(|e| {
                error(
                    &self.scene,
                    Phase::Run,
                    last,
                    Failure::Output(format!("{e:#}")),
                )
            })?;
        }
        // End on a settled topology, so that the state written out is valid.
        if !self.state.settled {
            self.state.model.maintain_topology();
        }
        check_or_untangle(&mut self.state.model, self.schedule.untangle)
            .map_err(|source| error(&self.scene, Phase::Run, last, source))?;
        Ok(Outcome::Complete)
    }

    /// The whole state of the run proper after the last step: what a
    /// checkpoint holds, for [`Simulation::resume`].
    pub fn checkpoint(&self) -> &State {
        &self.state
    }

    /// Topology maintenance, the cell-cycling protocol and the sanity check
    /// when due, after the moves of step `step`.
    fn finish_step(&mut self, step: u64) -> Result<(), ModelError> {
        let s = &mut self.state;
        let settled = s.model.after_step(self.schedule.topology.fires(step));
        if let Some(c) = s.cycling.as_mut() {
            let time = step as f64 * self.scene.run.dt;
            if c.apply(step, time, &mut s.model, s.drive.as_mut()) {
                self.scratch.resize(s.model.n_dof());
            }
        }
        if self.schedule.sort.fires(step) {
            s.sort_cells();
        }
        s.check_pending |= self.schedule.sanity.fires(step);
        if settled {
            let folded = s.model.unresolved_folds() > 0;
            if s.folds
                .update(step, folded)
                .is_some_and(|age| age >= self.schedule.fold_grace)
            {
                // Older than the grace: untangled, or the full check
                // names the fold.
                check_or_untangle(&mut s.model, self.schedule.untangle)?;
                s.folds.close();
            }
        }
        // A check due while a fold is open waits for it to close (or to
        // outlast the grace, above).
        if settled && s.check_pending && s.folds.since.is_none() {
            check_or_untangle(&mut s.model, self.schedule.untangle)?;
            s.check_pending = false;
            self.last_valid = Some(self.valid_state(step));
        }
        self.state.steps_done = step;
        self.state.settled = settled;
        Ok(())
    }

    /// The cell-cycling protocol, when the scene has one.
    pub fn cycling(&self) -> Option<&Cycling> {
        self.state.cycling.as_ref()
    }

    /// Replaces the cell-cycling protocol (`tissue events` puts a single
    /// event in place of the scene's schedule).
    pub fn replace_cycling(&mut self, cycling: Cycling) {
        self.state.cycling = Some(cycling);
    }

    /// Folds the repair left, so far.
    pub fn fold_episodes(&self) -> FoldEpisodes {
        self.state.folds
    }

    /// Re-sorts of the cells along a Hilbert curve so far
    /// (`run.sort_every`).
    pub fn cell_sorts(&self) -> u64 {
        self.state.sorts
    }

    /// The model's event counter `which` (see [`Tissue::counters`]), so
    /// far, relaxation included; `None` if the model has no such counter.
    pub fn counter(&self, which: Counter) -> Option<u64> {
        self.state
            .model
            .counters()
            .into_iter()
            .find(|(k, _)| *k == which)
            .map(|(_, v)| v)
    }

    /// Steps split by the displacement cap, and the sub-steps they took.
    pub fn split_steps(&self) -> SplitCounts {
        self.state.split
    }

    /// One step of the run proper, for benchmarks and tests that drive the
    /// loop themselves (`step` counts from 1).
    pub fn step(&mut self, step: u64) -> Result<(), ModelError> {
        self.advance(step)
    }

    /// What the observers measured so far.
    pub fn observables(&self) -> Observables {
        self.state.observers.finish()
    }

    /// Gives up the simulation, keeping its model.
    pub fn into_model(self) -> Model {
        self.state.model
    }

    /// The current state as arrays.
    pub fn snapshot(&self) -> Snapshot {
        self.state.model.snapshot()
    }

    /// The time of the run proper reached (`steps_done x dt`).
    pub fn time(&self) -> f64 {
        self.state.steps_done as f64 * self.scene.run.dt
    }

    /// The current state `snap` (this simulation's [`Simulation::snapshot`])
    /// as a frame: every cell a whole polygon with its tag and polarity,
    /// tracers and dying cells marked as a run's pictures mark them.
    /// Errors only where the arrays do not fit together (an invalid state).
    pub fn frame(&self, snap: &Snapshot) -> anyhow::Result<TissueFrame> {
        let marks = self
            .state
            .cycling
            .as_ref()
            .map_or_else(RunMarks::default, |c| {
                let events = c
                    .log()
                    .iter()
                    .filter_map(|r| {
                        let (tag, [x, y]) = (r.tag?, r.position?);
                        Some(MarkedEvent {
                            time: r.time,
                            kind: r.kind.name().to_string(),
                            tag,
                            position: Vec2::new(x, y),
                        })
                    })
                    .collect();
                RunMarks {
                    tracers: c.tracers().to_vec(),
                    events,
                }
            });
        let bx = self.state.model.periodic_box();
        TissueFrame::new(
            self.time(),
            [bx.lx(), bx.ly()],
            snap,
            self.polarity().as_deref(),
            &marks,
        )
    }
}

/// The full check, and where it fails the model's last resort
/// ([`Tissue::untangle`], when `allowed`: `run.untangle`): the error
/// stands only if that is refused. Used only where a run would otherwise
/// stop, so a run that never fails a check is what it was without it.
fn check_or_untangle(model: &mut Model, allowed: bool) -> Result<(), ModelError> {
    match model.sanity_check() {
        Err(e) if !(allowed && model.untangle()) => Err(e),
        _ => Ok(()),
    }
}

/// The error of `phase` at `step` of `scene`'s run.
fn error(scene: &Scene, phase: Phase, step: u64, source: impl Into<Failure>) -> RunError {
    RunError {
        phase,
        step,
        time: step as f64 * scene.run.dt,
        source: source.into(),
        hint: None,
    }
}

/// What to change when the relaxation ends on an invalid mesh: its
/// descent from the random start had `2 run.relax` (time units) and, where
/// it was on, the untangling could not mend what was left.
fn relaxation_hint(scene: &Scene, untangle: bool) -> String {
    let relax = scene.run.relax;
    let longer = format!(
        "the mesh was still invalid after the relaxation's {} time units (twice run.relax = {relax}); \
         a longer run.relax gives the descent from the random start time to finish",
        2.0 * relax,
    );
    if untangle {
        longer
    } else {
        format!("{longer}, or run.untangle = true (the default) mends what is left where it can")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DEFAULT_SCENE;

    /// A scene whose tissue does not move: no drive, no noise, and a shape
    /// energy of negligible stiffness, so that a fold made by hand stays
    /// as long as the repair leaves it.
    fn frozen(grace: f64, untangle: bool) -> Scene {
        let o: Vec<String> = [
            "model.n_cells=64".to_string(),
            "model.v0=0".into(),
            "model.dr=0".into(),
            "model.ka=1e-12".into(),
            "model.kp=0".into(),
            "run.relax=0".into(),
            "run.duration=2".into(),
            "run.sanity_every=0".into(),
            format!("run.fold_grace={grace}"),
            format!("run.untangle={untangle}"),
        ]
        .into();
        unobserved(&o)
    }

    /// The default scene with overrides `o`, without observers.
    fn unobserved(o: &[String]) -> Scene {
        let mut scene = Scene::from_text(DEFAULT_SCENE, "test", o).unwrap();
        scene.observe = Default::default();
        scene
    }

    /// A relaxation too short for its random start (found by trying sizes
    /// and lengths: at N = 1000, s0 = 3.8 a cell is still inverted after
    /// 0.2 time units) fails with the phase, the step and what to change;
    /// the untangling, when on, mends the same mesh.
    #[test]
    fn a_relaxation_that_ends_invalid_says_to_relax_longer() {
        let scene = |untangle: bool| {
            let o: Vec<String> = [
                "model.n_cells=1000".to_string(),
                "model.s0=3.8".into(),
                "run.relax=0.1".into(),
                "run.duration=0.01".into(),
                format!("run.untangle={untangle}"),
            ]
            .into();
            unobserved(&o)
        };
        let mut failed = Simulation::new(&scene(false)).unwrap();
        let e = failed
            .relax(&mut |_| {})
            .expect_err("an inverted cell after 0.2 time units");
        assert_eq!((e.phase, e.step), (Phase::Relaxation, 20));
        // Its T1s are the relaxation's, not the run proper's.
        let t1s = |counters: &[(String, u64)]| {
            let name = tissue_models::Counter::T1Count.name();
            counters.iter().find(|(k, _)| k == name).map(|&(_, n)| n)
        };
        let now = failed.model().counters();
        let now: Vec<(String, u64)> = now.iter().map(|(k, v)| (k.name().into(), *v)).collect();
        assert!(t1s(&now).is_some_and(|n| n > 0));
        assert_eq!(t1s(failed.relax_counters()), t1s(&now));
        let message = e.to_string();
        for part in [
            "twice run.relax = 0.1",
            "a longer run.relax",
            "run.untangle = true",
        ] {
            assert!(message.contains(part), "{part:?} not in {message:?}");
        }
        let mut mended = Simulation::new(&scene(true)).unwrap();
        assert!(mended.relax(&mut |_| {}).is_ok());
    }

    /// The frozen tissue with one vertex moved so far that a cell folds
    /// in a way the repair cannot undo (found by trying vertices and
    /// displacements in turn).
    fn with_lasting_fold(scene: &Scene) -> Simulation {
        let base = Simulation::new(scene).unwrap();
        let n = base.model().n_dof();
        for v in 0..n {
            for d in [
                Vec2::new(0.6, 0.0),
                Vec2::new(0.9, 0.3),
                Vec2::new(1.2, 0.0),
            ] {
                let mut sim = base.clone();
                let mut moves = vec![Vec2::zeros(); n];
                moves[v] = d;
                sim.state.model.displace(&moves).unwrap();
                // The run's own pass (its repair does more than
                // relaxation's `maintain_topology`).
                let mut probe = sim.state.model.clone();
                probe.after_step(true);
                if probe.unresolved_folds() > 0 {
                    return sim;
                }
            }
        }
        panic!("no displacement of one vertex leaves a fold the repair cannot undo");
    }

    /// `run.fold_grace`: a fold that the repair leaves opens an episode at
    /// the first topology pass (step 5: t_T1 = 0.05, dt = 0.01) and, once
    /// it is `grace` old, is untangled (counted) and the episode closed;
    /// stopped one step earlier, the fold is still there and nothing was
    /// untangled;
    /// nothing else touches the run (no sanity checks are scheduled).
    /// Grace 0 untangles at the first pass, 0.5 and 1 time units 50 and
    /// 100 steps later.
    #[test]
    fn a_lasting_fold_is_untangled_when_it_outlasts_the_grace() {
        let untangles = |sim: &Simulation| sim.counter(Counter::Untangles);
        for (grace, step) in [(0.0, 5), (0.5, 55), (1.0, 105)] {
            let scene = frozen(grace, true);
            let mut sim = with_lasting_fold(&scene);
            let stop_before = |sim: &Simulation| match sim.steps_done() + 1 < step {
                true => Control::Continue,
                false => Control::Stop,
            };
            assert_eq!(sim.run(&mut { stop_before }).unwrap(), Outcome::Stopped);
            assert_eq!(sim.steps_done(), step - 1, "grace {grace}");
            assert_eq!(untangles(&sim), Some(0), "grace {grace}");
            assert!(sim.model().sanity_check().is_err(), "grace {grace}");

            let mut sim = with_lasting_fold(&scene);
            sim.run(&mut |_| Control::Continue).unwrap();
            assert_eq!(untangles(&sim), Some(1), "grace {grace}");
            sim.model().sanity_check().unwrap();
            let folds = sim.fold_episodes();
            assert_eq!(folds.episodes, 1, "grace {grace}");
            assert_eq!(folds.longest_steps, step - 5, "grace {grace}");
            assert!(folds.since.is_none(), "grace {grace}");
        }
    }

    /// A state stopped between two topology passes, a cell folded (as a
    /// run may leave one until its next pass), fits its scene: the full
    /// check is for settled states only. The same state marked settled does
    /// not, and neither does an unsettled one with a vertex outside the box.
    #[test]
    fn a_state_between_topology_passes_gets_the_checks_of_every_step() {
        let scene = frozen(1.0, false);
        let mut sim = with_lasting_fold(&scene);
        let one_step = |sim: &Simulation| match sim.steps_done() {
            0 => Control::Continue,
            _ => Control::Stop,
        };
        assert_eq!(sim.run(&mut { one_step }).unwrap(), Outcome::Stopped);
        assert_eq!(sim.steps_done(), 1);
        assert!(!sim.state.settled, "no pass at step 1");
        assert!(sim.model().sanity_check().is_err(), "the fold is there");
        sim.state.check_against(&scene).unwrap();

        let mut settled = sim.state.clone();
        settled.settled = true;
        let why = settled.check_against(&scene).unwrap_err();
        assert!(why.contains("not simple"), "{why}");

        let mut outside = serde_json::to_value(&sim.state).unwrap();
        let position = outside
            .pointer_mut("/model/Vertex/mesh/positions/0/0")
            .expect("the first vertex's x in the saved state");
        *position = serde_json::json!(-1.0);
        let outside: State = serde_json::from_value(outside).unwrap();
        let why = outside.check_against(&scene).unwrap_err();
        assert!(why.contains("not a finite position in the box"), "{why}");
    }

    /// `run.untangle = false`: the same fold fails the run, naming the
    /// fold, once it is `grace` old.
    #[test]
    fn without_untangling_a_lasting_fold_fails_the_run_when_it_outlasts_the_grace() {
        for (grace, fail_step) in [(0.0, 5), (0.5, 55), (1.0, 105)] {
            let mut sim = with_lasting_fold(&frozen(grace, false));
            let err = sim
                .run(&mut |_| Control::Continue)
                .expect_err("the fold lasts the whole run");
            assert_eq!(err.step, fail_step, "grace {grace}: {err}");
            assert!(
                matches!(
                    err.source,
                    Failure::Model(ModelError::Mesh(tissue_models::MeshError::NotSimple { .. }))
                ),
                "grace {grace}: {err}"
            );
            let folds = sim.fold_episodes();
            assert_eq!(folds.episodes, 1, "grace {grace}");
            assert_eq!(folds.longest_steps, fail_step - 5, "grace {grace}");
        }
    }
}
