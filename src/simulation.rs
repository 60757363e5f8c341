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
//! maintenance (T1s when due), and a full sanity check every
//! `run.sanity_every` steps.

use crate::drive::ActiveDrive;
use crate::integrator::euler_displacement;
use crate::noise::{Purpose, Stream};
use crate::scene::{ModelKind, MotilityRule, Scene, SceneError};
use rand::Rng;
use thiserror::Error;
use tissue_models::delaunay::PeriodicDelaunay;
use tissue_models::tissue::Snapshot;
use tissue_models::vertex_mesh::{Motility, ShapeParams, VertexMesh};
use tissue_models::vertex_model::{T1Protocol, VertexModel};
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
    pub source: ModelError,
}

/// A model being stepped, with its drive and scratch arrays.
pub struct Simulation {
    scene: Scene,
    model: Box<dyn Tissue>,
    drive: Option<ActiveDrive>,
    velocity: Vec<Vec2>,
    displacement: Vec<Vec2>,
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
            ModelKind::Avm => {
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
        };
        model.sanity_check().map_err(|e| bad_start(e.to_string()))?;
        let drive = (m.v0 > 0.0 || m.dr > 0.0)
            .then(|| ActiveDrive::new(m.v0, m.dr, scene.seed, model.cell_tags()));
        let n_dof = model.n_dof();
        Ok(Self {
            scene: scene.clone(),
            model,
            drive,
            velocity: vec![Vec2::zeros(); n_dof],
            displacement: vec![Vec2::zeros(); n_dof],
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
    /// after every step and capped moves (see `relax_cap`).
    pub fn relax(&mut self, progress: &mut dyn FnMut(u64)) -> Result<(), RunError> {
        for step in 1..=self.scene.relax_steps() {
            self.advance(step, false)
                .map_err(|source| self.error("relaxation", step, source))?;
            progress(step);
        }
        Ok(())
    }

    /// Runs `run.duration`, calling `progress` with the step number.
    pub fn run(&mut self, progress: &mut dyn FnMut(u64)) -> Result<(), RunError> {
        for step in 1..=self.scene.steps() {
            self.advance(step, true)
                .map_err(|source| self.error("run", step, source))?;
            progress(step);
        }
        self.model
            .sanity_check()
            .map_err(|source| self.error("run", self.scene.steps(), source))
    }

    fn error(&self, phase: &'static str, step: u64, source: ModelError) -> RunError {
        RunError {
            phase,
            step,
            time: step as f64 * self.scene.run.dt,
            source,
        }
    }

    /// One step. `active` switches self-propulsion and polarity noise on.
    fn advance(&mut self, step: u64, active: bool) -> Result<(), ModelError> {
        let dt = self.scene.run.dt;
        let propulsion = if active {
            self.drive.as_ref().map(|d| d.propulsion())
        } else {
            None
        };
        self.model.velocities(propulsion, &mut self.velocity);
        euler_displacement(&self.velocity, dt, &mut self.displacement);
        if !active {
            let cap = self.relax_cap();
            cap_displacements(&mut self.displacement, cap);
        }
        self.model.displace(&self.displacement)?;
        if active {
            if let Some(d) = self.drive.as_mut() {
                d.advance(step, dt, self.model.cell_tags());
            }
        }
        if active {
            self.model.after_step(step);
        } else {
            self.model.maintain_topology();
        }
        let every = self.scene.run.sanity_every;
        if every > 0 && step % every == 0 {
            self.model.sanity_check()?;
        }
        Ok(())
    }

    /// Largest move of a degree of freedom in one relaxation step: a quarter
    /// of the T1 threshold, with a T1 pass after every relaxation step, so
    /// that no edge can shrink through zero length between two passes. A
    /// random Voronoi start has vertex speeds near 10 (cells far from their
    /// targets), which at dt = 0.01 twist cells within the first steps.
    fn relax_cap(&self) -> f64 {
        0.25 * self.scene.t1.threshold.max(0.01)
    }

    /// One step of the run proper, for benchmarks and tests that drive the
    /// loop themselves (`step` counts from 1).
    pub fn step(&mut self, step: u64) -> Result<(), ModelError> {
        self.advance(step, true)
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
