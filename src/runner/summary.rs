//! `summary.json`: how a run ended, its sizes, timings, counters and the
//! scalars of its observers.

use crate::observe::ObservablesSummary;
use crate::scene::Scene;
use crate::simulation::{RunError, Simulation};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;
use tissue_models::Tissue;

/// The `summary.json` of the run directory `run`, if it has a readable one
/// (any run: single, replicated, or a sweep point's).
pub fn read_summary(run: &std::path::Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(run.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The status a `summary.json` records, if it records one.
pub fn status_in(summary: &serde_json::Value) -> Option<Status> {
    serde_json::from_value(summary["status"].clone()).ok()
}

/// How a run ended (`summary.json`'s `status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every step done, the final state checked.
    Complete,
    /// The state became invalid; `error` says why, `last_valid/` holds the
    /// last checked state.
    Failed,
    /// Stopped at `--stop-after`, checkpointed for `tissue run --resume`.
    Incomplete,
    /// Stopped by SIGINT or SIGTERM, checkpointed for `tissue run --resume`.
    Interrupted,
}

impl Status {
    /// Whether the run can be continued from its checkpoint.
    pub fn resumable(self) -> bool {
        matches!(self, Status::Incomplete | Status::Interrupted)
    }

    /// The word `summary.json` uses.
    pub fn name(self) -> &'static str {
        match self {
            Status::Complete => "complete",
            Status::Failed => "failed",
            Status::Incomplete => "incomplete",
            Status::Interrupted => "interrupted",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// How the run ended.
    pub status: Status,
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
    /// Moves of the capped steps (whole-tissue sub-steps; for the SPV the
    /// moves of each stiff block, summed over blocks).
    pub substeps: u64,
    /// Re-sorts of the cells along a Hilbert curve (`run.sort_every`).
    #[serde(default)]
    pub cell_sorts: u64,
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

pub(crate) fn summarise(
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
            Status::Failed
        } else {
            Status::Complete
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
        capped_steps: sim.split_steps().capped_steps,
        substeps: sim.split_steps().substeps,
        cell_sorts: sim.cell_sorts(),
        fold_episodes: sim.fold_episodes().episodes,
        longest_fold: sim.fold_episodes().longest_steps as f64 * scene.run.dt,
        t1_rate: per_step(t1 as f64 / (n as f64 * scene.run.dt)),
        energy_per_cell: model.shape_energy() / n as f64,
        mean_shape_index: model.mean_shape_index(),
        observables,
        cycling: sim.cycling().map(|c| c.summary(duration, model)),
    }
}
