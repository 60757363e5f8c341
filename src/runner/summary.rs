//! `summary.json`: how a run ended, its sizes, timings, counters and the
//! scalars of its observers.

use crate::observe::ObservablesSummary;
use crate::scene::Scene;
use crate::simulation::{RunError, Simulation};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;
use tissue_models::{Counter, Tissue};

/// What the readers of a `summary.json` use of it (sweep tables, resume),
/// typed: a file whose fields are not of these types is refused, unknown
/// fields are ignored.
#[derive(Clone, Debug, Deserialize)]
pub struct SummaryRecord {
    /// How the run ended.
    pub status: Status,
    /// Why it failed.
    #[serde(default)]
    pub error: Option<String>,
    /// Cells of the scene (read as any JSON number).
    #[serde(default)]
    pub n_cells: Option<f64>,
    /// tau_alpha (drift removed), when reached.
    #[serde(default)]
    pub tau_alpha: Option<f64>,
    /// Raw tau_alpha, when reached.
    #[serde(default)]
    pub tau_alpha_raw: Option<f64>,
    /// tau_alpha D.
    #[serde(default)]
    pub tau_alpha_d: Option<f64>,
    /// Mean shape index at the end.
    #[serde(default)]
    pub mean_shape_index: Option<f64>,
    /// T1s per cell per time.
    #[serde(default)]
    pub t1_rate: Option<f64>,
    /// Wall seconds of the run.
    #[serde(default)]
    pub wall_seconds: Option<f64>,
    /// Wall seconds of the run proper (its steps).
    #[serde(default)]
    pub loop_seconds: Option<f64>,
    /// The run proper's cost per cell-step.
    #[serde(default)]
    pub microseconds_per_cell_step: Option<f64>,
    /// The diffusive fit, when made.
    #[serde(default)]
    pub diffusion_fit: Option<DiffusionRecord>,
    /// The cycling protocol's counts, when cycling.
    #[serde(default)]
    pub cycling: Option<CyclingRecord>,
    /// The stationarity verdict, when the run had dynamics observers.
    #[serde(default)]
    pub stationarity: Option<StationarityRecord>,
}

/// `summary.json`'s `stationarity`, as read back.
#[derive(Clone, Debug, Deserialize)]
pub struct StationarityRecord {
    /// `stationary`, `aging` or `too short to tell`.
    pub verdict: String,
}

/// `summary.json`'s `diffusion_fit`, as read back.
#[derive(Clone, Debug, Deserialize)]
pub struct DiffusionRecord {
    /// D.
    pub diffusion: Option<f64>,
    /// Long-time MSD exponent.
    pub long_time_alpha: Option<f64>,
    /// `long_time_alpha < 0.9`.
    pub subdiffusive: Option<bool>,
}

/// `summary.json`'s `cycling`, as read back.
#[derive(Clone, Debug, Deserialize)]
pub struct CyclingRecord {
    /// Events applied (read as any JSON number).
    pub events: Option<f64>,
}

/// The `summary.json` of the run directory `run` (any run: single,
/// replicated, or a sweep point's): `None` when there is none, an error
/// naming the file when it cannot be read or is not a run summary.
pub fn read_summary(run: &std::path::Path) -> anyhow::Result<Option<SummaryRecord>> {
    let path = run.join("summary.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(anyhow::anyhow!("cannot read {}: {e}", path.display())),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| anyhow::anyhow!("{} is not a run summary: {e}", path.display()))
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

/// The summary of `sim` (a run of `scene`) as it stands: sizes, timings
/// (`[relaxation, loop]` seconds, `threads`, the wall time since `wall`),
/// counters, the scalars `observables` of its observers and, when it
/// failed, `error`; the status is `complete` or `failed` (the caller sets
/// the others).
pub fn summarise(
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
        .map(|(k, v)| {
            let k = k.name();
            (k.to_string(), v - relaxation.get(k).copied().unwrap_or(0))
        })
        .collect();
    let t1 = counters.get(Counter::T1Count.name()).copied().unwrap_or(0);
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
