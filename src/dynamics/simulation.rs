//! One run: build the initial tissue from a scene, then step it.
//!
//! Initial state: N centres uniform in the box (drawn per cell index from the
//! counter-based generator, so every model with the same seed starts from the
//! same centres), `model.lloyd_iterations` Lloyd steps (each centre moved to
//! its Voronoi cell's centroid), their periodic Delaunay triangulation, and
//! its dual Voronoi tessellation as the vertex mesh.
//!
//! Why Lloyd steps (default 2): the Voronoi tessellation of Poisson points has
//! many edges far below the T1 threshold and long thin cells at high tension;
//! from it, vertex dynamics at dt = 0.01 twist a short edge of some cell
//! within the first ten steps in every seed we tried, before any relaxation.
//! Two Lloyd steps remove those without making the tiling regular.
//!
//! Each step: velocities from the model (shape forces + self-propulsion),
//! Euler-Maruyama move, rotational diffusion of the polarities, topology
//! maintenance (T1s and fold repairs every `t_T1`), and a full sanity check
//! every `run.sanity_every` steps, deferred to the next step with settled
//! topology (see [`Tissue::after_step`]); a run ends on a settled topology.

use crate::cycling::{Cycling, SingleKind};
use crate::dynamics::bridge::{split, MAX_SUBSTEPS};
use crate::dynamics::drive::{ActiveDrive, ThermalDrive};
use crate::dynamics::integrator::{euler_displacement, heun_correction, Integrator};
use crate::dynamics::noise::{Purpose, Stream};
use crate::io::trajectory::TrajectoryWriter;
use crate::observe::{Observables, Observers};
use crate::scene::{CyclingSection, ModelKind, MotilityRule, Scene, SceneError};
use rand::Rng;
use std::path::Path;
use thiserror::Error;
use tissue_models::delaunay::PeriodicDelaunay;
use tissue_models::tissue::Snapshot;
use tissue_models::vertex_mesh::{Motility, ShapeParams, VertexMesh};
use tissue_models::vertex_model::{T1Protocol, VertexModel};
use tissue_models::voronoi_model::VoronoiModel;
use tissue_models::{ModelError, PeriodicBox, Tissue, Vec2};

/// A run stopped because the state became invalid.
#[derive(Debug, Error)]
#[error("{phase} step {step} (t = {time}): {source}")]
pub struct RunError {
    /// "relaxation" or "run".
    pub phase: &'static str,
    /// Step at which the check failed.
    pub step: u64,
    /// Simulated time of that step.
    pub time: f64,
    /// What broke.
    pub source: Failure,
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

/// The whole state of a run proper after some step: model, drive,
/// observers' accumulators, trajectory buffer, counters. The thermal drive
/// and the scene are stateless or stored beside it (`scene.toml`).
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    /// Steps of the run proper done.
    pub steps_done: u64,
    check_pending: bool,
    settled: bool,
    /// Steps split by the displacement cap and their sub-steps.
    split_steps: (u64, u64),
    relax_counters: Vec<(String, u64)>,
    model: tissue_models::tissue::ModelState,
    drive: Option<ActiveDrive>,
    observers: Observers,
    trajectory: Option<TrajectoryWriter>,
    cycling: Option<Cycling>,
    #[serde(default)]
    folds: FoldEpisodes,
}

/// Folds the vertex models' repair left, followed across steps
/// (`run.fold_grace`): most are undone by the motion within a few T1
/// passes (measured at tau_delta = 30: 13-27 per 1000 time units, the
/// longest 0.4 time units).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct FoldEpisodes {
    /// First step of the fold now open, if one is.
    since: Option<u64>,
    /// Episodes begun (a repair pass left a fold after one without).
    pub episodes: u64,
    /// Length of the longest episode so far (steps).
    pub longest_steps: u64,
}

impl FoldEpisodes {
    /// Takes the state after the topology maintenance of `step` and returns
    /// the age of the open episode (steps), if one is open.
    fn update(&mut self, step: u64, folded: bool) -> Option<u64> {
        match (folded, self.since) {
            (true, None) => {
                self.since = Some(step);
                self.episodes += 1;
            }
            (false, Some(_)) => self.since = None,
            _ => {}
        }
        let age = self.since.map(|s| step - s);
        self.longest_steps = self.longest_steps.max(age.unwrap_or(0));
        age
    }
}

/// A model being stepped, with its drive and scratch arrays.
pub struct Simulation {
    scene: Scene,
    model: Box<dyn Tissue>,
    drive: Option<ActiveDrive>,
    /// The thermal drive, when `model.temperature > 0`.
    thermal: Option<ThermalDrive>,
    /// The last state that passed a full check (after relaxation, then at
    /// every check), written out instead of an invalid one when a run fails.
    last_valid: Option<ValidState>,
    velocity: Vec<Vec2>,
    /// Heun's velocities at the predicted point.
    predicted: Vec<Vec2>,
    displacement: Vec<Vec2>,
    /// Steps of the run proper completed.
    steps_done: u64,
    /// The model's counters when relaxation ended.
    relax_counters: Vec<(String, u64)>,
    /// The observers the scene asked for.
    observers: Observers,
    /// The trajectory writer, when the run writes one.
    trajectory: Option<TrajectoryWriter>,
    /// A sanity check is due at the next step with settled topology.
    check_pending: bool,
    /// The topology was settled after the last step.
    settled: bool,
    /// Steps split by the displacement cap.
    capped_steps: u64,
    /// Sub-steps those took.
    substeps: u64,
    /// The cell-cycling protocol, when the scene has `[cycling]`.
    cycling: Option<Cycling>,
    /// Folds the repair left.
    folds: FoldEpisodes,
}

/// Scales every displacement longer than `cap` down to length `cap`.
/// Relaxation only: it is a descent, not dynamics, so the cap changes where
/// the descent goes only through which T1s it meets.
fn cap_displacements(displacement: &mut [Vec2], cap: f64) {
    for d in displacement {
        let len = d.norm();
        if len > cap {
            *d *= cap / len;
        }
    }
}

/// The `N` initial cell centres for `seed`, uniform in the box, listed along
/// a Hilbert curve so that cells close in space are close in memory (the
/// force loops then stay in cache; the order is deterministic).
pub fn initial_centres(seed: u64, n: usize, bx: PeriodicBox) -> Vec<Vec2> {
    let mut centres: Vec<Vec2> = (0..n as u64)
        .map(|i| {
            let mut s = Stream::new(seed, 0, i, Purpose::InitialCentre);
            Vec2::new(s.random_range(0.0..bx.lx()), s.random_range(0.0..bx.ly()))
        })
        .collect();
    centres.sort_by_cached_key(|p| hilbert_index(p.x / bx.lx(), p.y / bx.ly()));
    centres
}

/// Position along a Hilbert curve of order 16 of a point of the unit square.
fn hilbert_index(x: f64, y: f64) -> u64 {
    const SIDE: u64 = 1 << 16;
    let cell = |u: f64| ((u * SIDE as f64) as u64).min(SIDE - 1);
    let (mut x, mut y) = (cell(x), cell(y));
    let mut d = 0;
    let mut s = SIDE / 2;
    while s > 0 {
        let rx = u64::from(x & s > 0);
        let ry = u64::from(y & s > 0);
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = SIDE - 1 - x;
                y = SIDE - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

impl Simulation {
    /// Builds the initial state. Fails (as a scene error naming `seed` and
    /// `model.n_cells`) when the random tissue is not a valid mesh, which can
    /// happen for very small N.
    pub fn new(scene: &Scene) -> Result<Self, SceneError> {
        let (lx, ly) = scene.box_sides();
        let bx = PeriodicBox::new(lx, ly);
        let m = &scene.model;
        let mut centres = initial_centres(scene.seed, m.n_cells as usize, bx);
        let bad_start = |reason: String| {
            SceneError::Invalid {
            field: "seed",
            value: scene.seed.to_string(),
            allowed: format!(
                "a seed whose random tissue of model.n_cells = {} cells is valid ({reason}); try another seed or more cells",
                m.n_cells
            ),
        }
        };
        let voronoi = |centres: &[Vec2]| {
            let dt = PeriodicDelaunay::new(bx, centres).map_err(|e| bad_start(e.to_string()))?;
            VertexMesh::from_delaunay(&dt).map_err(|e| bad_start(e.to_string()))
        };
        let mut mesh = voronoi(&centres)?;
        // Lloyd iterations: move each centre to its Voronoi cell's centroid.
        for _ in 0..m.lloyd_iterations {
            mesh.centroids(&mut centres);
            mesh = voronoi(&centres)?;
        }
        let model: Box<dyn Tissue> = match m.kind {
            ModelKind::Avm | ModelKind::Tvm => {
                let motility = match m.motility {
                    MotilityRule::Centroid => Motility::Centroid,
                    MotilityRule::VertexMean => Motility::VertexMean,
                };
                let t1 = T1Protocol {
                    threshold: scene.t1.threshold,
                    lambda: scene.t1.lambda,
                    interval_steps: scene.t1_interval_steps(),
                };
                let shape = ShapeParams { ka: m.ka, kp: m.kp };
                Box::new(VertexModel::new(
                    mesh,
                    shape,
                    m.a0,
                    m.s0 * m.a0.sqrt(),
                    motility,
                    t1,
                ))
            }
            ModelKind::Spv => {
                let shape = ShapeParams { ka: m.ka, kp: m.kp };
                Box::new(
                    VoronoiModel::new(bx, &centres, shape, m.a0, m.s0 * m.a0.sqrt())
                        .map_err(|e| bad_start(e.to_string()))?,
                )
            }
        };
        model.sanity_check().map_err(|e| bad_start(e.to_string()))?;
        let drive = (m.kind != ModelKind::Tvm && (m.v0 > 0.0 || m.dr > 0.0))
            .then(|| ActiveDrive::new(m.v0, m.dr, scene.seed, model.cell_tags()));
        let thermal = (m.temperature > 0.0).then(|| ThermalDrive::new(m.temperature, scene.seed));
        let cycling = scene
            .cycling
            .as_ref()
            .map(|c| Cycling::new(c, scene.seed, model.as_ref(), m.a0));
        let n_dof = model.n_dof();
        Ok(Self {
            scene: scene.clone(),
            model,
            drive,
            thermal,
            last_valid: None,
            velocity: vec![Vec2::zeros(); n_dof],
            predicted: vec![Vec2::zeros(); n_dof],
            displacement: vec![Vec2::zeros(); n_dof],
            steps_done: 0,
            relax_counters: Vec::new(),
            observers: Observers::new(scene),
            trajectory: None,
            check_pending: false,
            settled: true,
            capped_steps: 0,
            substeps: 0,
            cycling,
            folds: FoldEpisodes::default(),
        })
    }

    /// The model.
    pub fn model(&self) -> &dyn Tissue {
        self.model.as_ref()
    }

    /// Polarity angles, when the model is active.
    pub fn polarity(&self) -> Option<Vec<f64>> {
        self.drive.as_ref().map(|d| d.angles())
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
        let cap = 0.25 * self.scene.t1.threshold.max(0.01);
        let steps = self.scene.relax_steps();
        for step in 1..=2 * steps {
            self.model.velocities(None, &mut self.velocity);
            euler_displacement(&self.velocity, self.scene.run.dt, &mut self.displacement);
            cap_displacements(&mut self.displacement, cap);
            self.model
                .displace(&self.displacement)
                .map_err(|source| self.error("relaxation", step, source))?;
            self.model.maintain_topology();
            progress(step.min(steps));
            if step >= steps {
                match self.model.sanity_check() {
                    Ok(()) => break,
                    Err(source) if step == 2 * steps => {
                        return Err(self.error("relaxation", step, source))
                    }
                    Err(_) => {}
                }
            }
        }
        self.last_valid = Some(self.valid_state(0));
        self.relax_counters = self
            .model
            .counters()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        Ok(())
    }

    /// Writes a trajectory frame into `writer` every time it is due, from
    /// the state the run starts from on.
    pub fn set_trajectory(&mut self, writer: TrajectoryWriter) {
        self.trajectory = Some(writer);
    }

    fn write_frame(&mut self, step: u64) -> Result<(), RunError> {
        let Some(w) = self.trajectory.as_mut() else {
            return Ok(());
        };
        let time = step as f64 * self.scene.run.dt;
        let polarity = self.drive.as_ref().map(|d| d.angles());
        w.sample(step, time, self.model.as_ref(), polarity.as_deref())
            .map_err(|e| RunError {
                phase: "run",
                step,
                time,
                source: Failure::Output(format!("{e:#}")),
            })
    }

    fn valid_state(&self, step: u64) -> ValidState {
        ValidState {
            step,
            snapshot: self.model.snapshot(),
            polarity: self.polarity(),
        }
    }

    /// The last state that passed a full check, if any.
    pub fn last_valid(&self) -> Option<&ValidState> {
        self.last_valid.as_ref()
    }

    /// The model's counters when relaxation ended (empty before).
    pub fn relax_counters(&self) -> &[(String, u64)] {
        &self.relax_counters
    }

    /// Steps of the run proper completed (all of them after a complete run,
    /// the last valid one after a failed run).
    pub fn steps_done(&self) -> u64 {
        self.steps_done
    }

    /// Runs the steps of `run.duration` not done yet, calling `after_step`
    /// after every step but the last; it may stop the run there (to
    /// checkpoint it, or on a signal).
    pub fn run(
        &mut self,
        after_step: &mut dyn FnMut(&Simulation) -> Control,
    ) -> Result<Outcome, RunError> {
        if self.steps_done == 0 {
            if self.observers.any() {
                self.observers
                    .sample(0, self.model.as_ref())
                    .map_err(|e| self.error("run", 0, Failure::Observer(e)))?;
            }
            self.write_frame(0)?;
        }
        for step in self.steps_done + 1..=self.scene.steps() {
            self.advance(step)
                .map_err(|source| self.error("run", step, source))?;
            if self.observers.any() {
                self.observers
                    .sample(step, self.model.as_ref())
                    .map_err(|e| self.error("run", step, Failure::Observer(e)))?;
            }
            self.write_frame(step)?;
            if step < self.scene.steps() && after_step(self) == Control::Stop {
                return Ok(Outcome::Stopped);
            }
        }
        if let Some(w) = self.trajectory.as_mut() {
            let last = self.scene.steps();
            w.flush().map_err(|e| RunError {
                phase: "run",
                step: last,
                time: last as f64 * self.scene.run.dt,
                source: Failure::Output(format!("{e:#}")),
            })?;
        }
        // End on a settled topology, so that the state written out is valid.
        let last = self.scene.steps();
        if !self.settled {
            self.model.maintain_topology();
        }
        self.model
            .sanity_check()
            .map_err(|source| self.error("run", last, source))?;
        Ok(Outcome::Complete)
    }

    /// The whole state of the run proper after the last step, for
    /// [`Simulation::resume`].
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            steps_done: self.steps_done,
            check_pending: self.check_pending,
            settled: self.settled,
            split_steps: (self.capped_steps, self.substeps),
            relax_counters: self.relax_counters.clone(),
            model: self.model.state(),
            drive: self.drive.clone(),
            observers: self.observers.clone(),
            trajectory: self.trajectory.clone(),
            cycling: self.cycling.clone(),
            folds: self.folds,
        }
    }

    /// The simulation of `scene` continued from `checkpoint`; its trajectory
    /// (if any) goes on in `run_dir`.
    pub fn resume(scene: &Scene, checkpoint: Checkpoint, run_dir: &Path) -> Self {
        let model = checkpoint.model.into_tissue();
        let n_dof = model.n_dof();
        let m = &scene.model;
        Self {
            scene: scene.clone(),
            model,
            drive: checkpoint.drive,
            thermal: (m.temperature > 0.0).then(|| ThermalDrive::new(m.temperature, scene.seed)),
            last_valid: None,
            velocity: vec![Vec2::zeros(); n_dof],
            predicted: vec![Vec2::zeros(); n_dof],
            displacement: vec![Vec2::zeros(); n_dof],
            steps_done: checkpoint.steps_done,
            relax_counters: checkpoint.relax_counters,
            observers: checkpoint.observers,
            trajectory: checkpoint.trajectory.map(|w| w.in_run_dir(run_dir)),
            check_pending: checkpoint.check_pending,
            settled: checkpoint.settled,
            capped_steps: checkpoint.split_steps.0,
            substeps: checkpoint.split_steps.1,
            cycling: checkpoint.cycling,
            folds: checkpoint.folds,
        }
    }

    fn error(&self, phase: &'static str, step: u64, source: impl Into<Failure>) -> RunError {
        RunError {
            phase,
            step,
            time: step as f64 * self.scene.run.dt,
            source: source.into(),
        }
    }

    /// One step of the dynamics: velocities (shape forces and
    /// self-propulsion), Euler-Maruyama move, polarity update, topology
    /// maintenance, and the sanity check when due.
    fn advance(&mut self, step: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let propulsion = self.drive.as_ref().map(|d| d.propulsion());
        self.model.velocities(propulsion, &mut self.velocity);
        euler_displacement(&self.velocity, dt, &mut self.displacement);
        if let Some(t) = &self.thermal {
            t.add_noise(
                step,
                dt,
                self.scene.run.noise_substeps,
                &mut self.displacement,
            );
        }
        let max_move = self.scene.run.max_move;
        if max_move > 0.0 {
            let largest = self
                .displacement
                .iter()
                .map(|d| d.norm())
                .fold(0.0, f64::max);
            let m = ((largest / max_move).ceil() as u64).clamp(1, MAX_SUBSTEPS);
            if m > 1 {
                return self.advance_split(step, m);
            }
        }
        self.model.displace(&self.displacement)?;
        if let Some(d) = self.drive.as_mut() {
            d.advance(
                step,
                dt,
                self.scene.run.noise_substeps,
                self.model.cell_tags(),
            );
        }
        if self.scene.run.integrator == Integrator::Heun {
            // Corrector: forces at the predicted point with the polarities
            // at the end of the step; the noise increment is already in.
            let propulsion = self.drive.as_ref().map(|d| d.propulsion());
            self.model.velocities(propulsion, &mut self.predicted);
            heun_correction(&self.velocity, &self.predicted, dt, &mut self.displacement);
            self.model.displace(&self.displacement)?;
        }
        self.finish_step(step)
    }

    /// Topology maintenance and the sanity check when due, after the moves
    /// of step `step`.
    fn finish_step(&mut self, step: u64) -> Result<(), ModelError> {
        let settled = self.model.after_step(step);
        if let Some(c) = self.cycling.as_mut() {
            let time = step as f64 * self.scene.run.dt;
            if c.apply(step, time, self.model.as_mut(), self.drive.as_mut()) {
                let n = self.model.n_dof();
                for v in [
                    &mut self.velocity,
                    &mut self.predicted,
                    &mut self.displacement,
                ] {
                    v.resize(n, Vec2::zeros());
                }
            }
        }
        let every = self.scene.run.sanity_every;
        self.check_pending |= every > 0 && step % every == 0;
        if settled {
            let folded = self.model.unresolved_folds() > 0;
            let grace = (self.scene.run.fold_grace / self.scene.run.dt).round() as u64;
            if self
                .folds
                .update(step, folded)
                .is_some_and(|age| age >= grace)
            {
                // Older than the grace: the full check names the fold.
                self.model.sanity_check()?;
            }
        }
        // A check due while a fold is open waits for it to close (or to
        // outlast the grace, above).
        if settled && self.check_pending && self.folds.since.is_none() {
            self.model.sanity_check()?;
            self.check_pending = false;
            self.last_valid = Some(self.valid_state(step));
        }
        self.steps_done = step;
        self.settled = settled;
        Ok(())
    }

    /// Step `step` as `m` sub-steps of `dt / m` (the displacement cap): the
    /// step's thermal and polarity increments are split by a Brownian
    /// bridge ([`crate::dynamics::bridge`]), so their sums, and the noise statistics,
    /// are those of the unsplit step. Within a sub-step the move is cut
    /// further where the velocities grow (at most [`MAX_SUBSTEPS`] moves
    /// per sub-step), the sub-step's noise shared in proportion to time: a
    /// linear path between the bridge points, exact in sum.
    /// `self.velocity` holds the forces at the start of the step.
    fn advance_split(&mut self, step: u64, m: u64) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let h = dt / m as f64;
        let seed = self.scene.seed;
        let k = self.scene.run.noise_substeps;
        // The step's thermal increments, split per degree of freedom. They
        // are drawn again here (they are keyed by step and id, so these are
        // the ones already in `self.displacement`): only split steps, which
        // are rare, pay for it, not every step.
        let thermal: Option<Vec<[Vec<f64>; 2]>> = self.thermal.as_ref().map(|t| {
            let mut xi = vec![Vec2::zeros(); self.model.n_dof()];
            t.add_noise(step, dt, k, &mut xi);
            let sigma = (2.0 * self.scene.model.temperature * h).sqrt();
            xi.iter()
                .enumerate()
                .map(|(i, x)| {
                    [0u64, 1].map(|c| split(seed, step, i as u64, c, x[c as usize], sigma, m))
                })
                .collect()
        });
        // The step's polarity increments, split per cell.
        let angles: Option<Vec<Vec<f64>>> = self.drive.as_ref().map(|d| {
            let tags = self.model.cell_tags();
            let sigma = (2.0 * d.dr() * h).sqrt();
            d.increments(step, dt, k, tags)
                .iter()
                .zip(tags)
                .map(|(&a, &tag)| split(seed, step, tag, 2, a, sigma, m))
                .collect()
        });
        let mut sub_angles = vec![0.0; self.model.n_cells()];
        let max_move = self.scene.run.max_move;
        let mut moves = 0;
        for j in 0..m as usize {
            // Bridge sub-step j, itself cut into Euler moves none of which
            // goes further than the cap at the velocities it starts from
            // (they can grow within the step: a collapsing cell), each
            // taking its share of the sub-step's noise increment.
            let mut left = h;
            let mut inner = 0;
            while left > 0.0 {
                if j > 0 || inner > 0 {
                    let propulsion = self.drive.as_ref().map(|d| d.propulsion());
                    self.model.velocities(propulsion, &mut self.velocity);
                }
                let fastest = self.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
                let tau = if fastest * left > max_move && inner + 1 < MAX_SUBSTEPS {
                    (max_move / fastest).max(h / MAX_SUBSTEPS as f64)
                } else {
                    left
                };
                euler_displacement(&self.velocity, tau, &mut self.displacement);
                if let Some(th) = &thermal {
                    let share = tau / h;
                    for (d, parts) in self.displacement.iter_mut().zip(th) {
                        *d += share * Vec2::new(parts[0][j], parts[1][j]);
                    }
                }
                self.model.displace(&self.displacement)?;
                left -= tau;
                inner += 1;
            }
            moves += inner;
            if let (Some(d), Some(a)) = (self.drive.as_mut(), &angles) {
                for (s, parts) in sub_angles.iter_mut().zip(a) {
                    *s = parts[j];
                }
                d.rotate(&sub_angles);
            }
        }
        self.capped_steps += 1;
        self.substeps += moves;
        self.finish_step(step)
    }

    /// The cell-cycling protocol, when the scene has one.
    pub fn cycling(&self) -> Option<&Cycling> {
        self.cycling.as_ref()
    }

    /// Replaces the cell-cycling protocol (if any) by a single `kind` event
    /// at `time` of the run proper, with the removal threshold and division
    /// distance of `config` (`tissue events`).
    pub fn schedule_single_event(&mut self, config: &CyclingSection, kind: SingleKind, time: f64) {
        self.cycling = Some(Cycling::single(
            config,
            self.scene.seed,
            self.model.as_ref(),
            self.scene.model.a0,
            kind,
            time,
        ));
    }

    /// Folds the repair left, so far.
    pub fn fold_episodes(&self) -> FoldEpisodes {
        self.folds
    }

    /// Steps split by the displacement cap, and the sub-steps they took.
    pub fn split_steps(&self) -> (u64, u64) {
        (self.capped_steps, self.substeps)
    }

    /// One step of the run proper, for benchmarks and tests that drive the
    /// loop themselves (`step` counts from 1).
    pub fn step(&mut self, step: u64) -> Result<(), ModelError> {
        self.advance(step)
    }

    /// What the observers measured so far.
    pub fn observables(&self) -> Observables {
        self.observers.finish()
    }

    /// Gives up the simulation, keeping its model.
    pub fn into_model(self) -> Box<dyn Tissue> {
        self.model
    }

    /// The current state as arrays.
    pub fn snapshot(&self) -> Snapshot {
        self.model.snapshot()
    }
}

#[cfg(test)]
mod tests {
    use super::FoldEpisodes;

    /// An episode opens at the first pass that leaves a fold, ages with
    /// the steps, closes at the first pass without one, and the longest
    /// age is kept.
    #[test]
    fn fold_episodes_open_age_and_close() {
        let mut f = FoldEpisodes::default();
        assert_eq!(f.update(5, false), None);
        assert_eq!(f.update(10, true), Some(0));
        assert_eq!(f.update(15, true), Some(5));
        assert_eq!(f.update(20, true), Some(10));
        assert_eq!(f.update(25, false), None);
        assert_eq!(f.update(30, true), Some(0));
        assert_eq!(f.update(35, false), None);
        assert_eq!((f.episodes, f.longest_steps), (2, 10));
    }
}
