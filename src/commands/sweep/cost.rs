//! What a sweep's points cost, for `sweep plan` and the time limit of
//! `sweep slurm`: measured, not assumed. Each distinct scene of the sweep
//! (its points up to the seed) is run here for a short calibration, with
//! its own observers and cycling, on one thread as a point runs: its
//! relaxation whole, then the run proper for a wall-clock budget. A point
//! costs its setup, relaxation and analysis as measured plus its steps at
//! the measured cost per cell-step. A point already complete in the sweep
//! directory costs what it took (`summary.json`), and its cost per
//! cell-step serves the other replicas of its scene without a calibration.
//! With a budget of 0 the cost per cell-step is the bare benchmark's
//! ([`benchmark_cost`]), a lower bound.

use super::execute::{point_dir, status_of, PointStatus};
use super::file::{Point, Sweep};
use crate::io::meta::scene_hash;
use crate::runner::read_summary;
use crate::scene::{ModelKind, MotilityRule, Scene};
use crate::simulation::{Control, Simulation};
use anyhow::{anyhow, Result};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// Single-threaded cost of one cell-step (microseconds) of the bare model
/// `scene` runs, from `cargo bench --bench model_step` at N = 3000: the
/// figures of `benchmarks/results/speed.md` before the vector passes of
/// 2026-12-22 times the new / old ratios measured there for the current
/// code (two runs of session 27, of three and four rounds, old and new
/// alternately, the mean of the two runs' medians; the ratios are what a
/// shared machine measures reliably); the SPV with cycling by its ratio to
/// the bare SPV at N = 30000 and tau_delta = 3000, 1.3: 1.20 by
/// instructions since the upkeep tests wide circles exactly (no whole
/// re-triangulations left), the clock's median of 20 rounds 1.20 but
/// 0.66-1.70 between rounds, and the clock ran 0.06-0.14 above the
/// instructions before (`benchmarks/results/speed.md`, sessions 28-32).
/// No observers, no cycling elsewhere: a lower bound.
pub fn benchmark_cost(scene: &Scene) -> f64 {
    let spv = 0.29 * 0.57;
    match (scene.model.kind, scene.model.motility) {
        (ModelKind::Avm, MotilityRule::Centroid) => 0.122 * 0.42,
        (ModelKind::Avm, MotilityRule::VertexMean) => 0.104 * 0.43,
        (ModelKind::Tvm, _) => 0.105 * 0.46,
        (ModelKind::Spv, _) if scene.cycling.is_some() => spv * 1.3,
        (ModelKind::Spv, _) => spv,
    }
}

/// A scene's measured cost.
#[derive(Clone, Copy, Debug)]
pub struct Cost {
    /// Seconds that do not scale with the steps: setup, relaxation, the
    /// analysis at the end.
    pub fixed_seconds: f64,
    /// Microseconds per cell-step of the run proper.
    pub us_per_cell_step: f64,
    /// Where the figure comes from.
    pub source: Source,
}

/// Where a cost comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A calibration run made now.
    Calibrated,
    /// A complete point of the sweep directory.
    Completed,
    /// The bare benchmark's figure.
    Benchmark,
}

impl Cost {
    /// Estimated single-core seconds of a run of `scene`.
    pub fn seconds(&self, scene: &Scene) -> f64 {
        let cell_steps = scene.model.n_cells as f64 * scene.steps() as f64;
        self.fixed_seconds + cell_steps * self.us_per_cell_step * 1e-6
    }
}

/// Runs `scene` on one thread for its relaxation and then `budget` wall
/// seconds of its run proper (or to its end, if sooner), with its
/// observers and cycling, and reports what that cost.
pub fn calibrate(scene: &Scene, budget: f64) -> Result<Cost> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| {
        let start = Instant::now();
        let mut sim = Simulation::new(scene)?;
        sim.relax(&mut |_| {}).map_err(|e| anyhow!("{e}"))?;
        let fixed = start.elapsed().as_secs_f64();
        let clock = Instant::now();
        sim.run(&mut |_| {
            if clock.elapsed().as_secs_f64() > budget {
                Control::Stop
            } else {
                Control::Continue
            }
        })
        .map_err(|e| anyhow!("{e}"))?;
        let run_seconds = clock.elapsed().as_secs_f64();
        let cell_steps = (sim.steps_done().max(1) * scene.model.n_cells) as f64;
        let analysis = Instant::now();
        let _ = sim.observables();
        Ok(Cost {
            fixed_seconds: fixed + analysis.elapsed().as_secs_f64(),
            us_per_cell_step: 1e6 * run_seconds / cell_steps,
            source: Source::Calibrated,
        })
    })
}

/// The key of a point's scene up to its seed: replicas share a cost.
fn cost_key(scene: &Scene) -> String {
    let mut s = scene.clone();
    s.seed = 0;
    scene_hash(&s)
}

/// Every point's estimated single-core seconds and the source of its
/// cost: complete points of `dir` (when given) as they ran, the others
/// from the cost of their scene (a complete replica's, else a calibration
/// of `budget` seconds, else with `budget` 0 the benchmark's). `progress`
/// is told of each calibration as it starts.
pub fn estimate(
    sweep: &Sweep,
    dir: Option<&Path>,
    budget: f64,
    progress: &mut dyn FnMut(&Point),
) -> Result<Vec<(f64, Source)>> {
    let mut costs: BTreeMap<String, Cost> = BTreeMap::new();
    let mut done: BTreeMap<usize, f64> = BTreeMap::new();
    if let Some(dir) = dir.filter(|d| d.join("manifest.json").exists()) {
        for p in &sweep.points {
            let run = point_dir(dir, p);
            if status_of(&run)?.0 != PointStatus::Complete {
                continue;
            }
            let Some(s) = read_summary(&run)? else {
                continue;
            };
            if let Some(wall) = s.wall_seconds {
                done.insert(p.index, wall);
            }
            let scene = p.scene();
            if let (Some(us), Some(wall), Some(loop_s)) =
                (s.microseconds_per_cell_step, s.wall_seconds, s.loop_seconds)
            {
                costs.entry(cost_key(&scene)).or_insert(Cost {
                    fixed_seconds: wall - loop_s,
                    us_per_cell_step: us,
                    source: Source::Completed,
                });
            }
        }
    }
    let mut out = Vec::with_capacity(sweep.points.len());
    for p in &sweep.points {
        if let Some(&wall) = done.get(&p.index) {
            out.push((wall, Source::Completed));
            continue;
        }
        let scene = p.scene();
        let key = cost_key(&scene);
        let cost = match costs.get(&key) {
            Some(c) => *c,
            None => {
                let c = if budget > 0.0 {
                    progress(p);
                    calibrate(&scene, budget)
                        .map_err(|e| anyhow!("calibrating point {} ({}): {e:#}", p.index, p.name))?
                } else {
                    let us = benchmark_cost(&scene);
                    let relax = (scene.relax_steps() * scene.model.n_cells) as f64;
                    Cost {
                        fixed_seconds: relax * us * 1e-6,
                        us_per_cell_step: us,
                        source: Source::Benchmark,
                    }
                };
                costs.insert(key, c);
                c
            }
        };
        out.push((cost.seconds(&scene), cost.source));
    }
    Ok(out)
}
