//! Scenes: the TOML description of one run, with a default for every field.
//!
//! Parsing goes text -> TOML table -> `--set` overrides applied to the table
//! -> typed [`Scene`] (unknown fields rejected, with the dotted path of the
//! offending field) -> range validation. Every error is one line that names
//! the field, the value and what is allowed.

use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

mod defaults;
mod messages;
mod overrides;
mod validate;
mod warnings;

pub use overrides::override_argument;
use overrides::{apply_override, line_column};

/// The default scene (`configs/avm.toml`), embedded so that `tissue run`
/// needs no file.
pub const DEFAULT_SCENE: &str = include_str!("../../configs/avm.toml");

/// Smallest tissue accepted. Random Voronoi cells at unit density reach a
/// diameter of about 2, and a cell must stay within half a box of its first
/// vertex for minimum images to be unambiguous, so the box side must be 4 or
/// more.
pub const MIN_CELLS: u64 = 16;
/// Smallest box side accepted (see [`MIN_CELLS`]).
pub const MIN_BOX_SIDE: f64 = 4.0;

/// A bad scene: the message names the field, the value and what is allowed.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("cannot read scene file {path}: {reason}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's reason.
        reason: String,
    },
    /// The text is not valid TOML.
    #[error("{source_name}: TOML syntax error at line {line}, column {column}: {message}")]
    Syntax {
        /// File name (or "embedded default scene").
        source_name: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A field is unknown or has the wrong type.
    #[error("{source_name}: field `{field}`: {message}")]
    Field {
        /// File name.
        source_name: String,
        /// Dotted path of the field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("field `{field}` = {value} is not allowed: must be {allowed}")]
    Invalid {
        /// Dotted path of the field.
        field: &'static str,
        /// The value given.
        value: String,
        /// The allowed range.
        allowed: String,
    },
    /// A `--set` argument is malformed.
    #[error("--set `{argument}`: {message}")]
    Override {
        /// The argument as given.
        argument: String,
        /// What is wrong.
        message: String,
    },
    /// An error caused by a `--set` argument (the field it set, or one
    /// whose relation to it fails).
    #[error("{argument}: {source}")]
    Set {
        /// `--set KEY=VALUE` as given.
        argument: String,
        /// The error.
        source: Box<SceneError>,
    },
    /// A field a running simulation cannot take a new value of.
    #[error("field `{field}` cannot change during a run: {reason}")]
    FixedDuringRun {
        /// Dotted path of the field.
        field: String,
        /// Why, and what may change.
        reason: String,
    },
}

/// Which model a scene runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Active vertex model: vertex mesh, self-propelled cells.
    Avm,
    /// Thermal vertex model: vertex mesh, Brownian vertices (`v0` must be 0).
    Tvm,
    /// Self-propelled Voronoi model: Voronoi cells of self-propelled centres
    /// (the `[t1]` table does not apply).
    Spv,
}

impl ModelKind {
    /// Every model, in the order of the tables.
    pub const ALL: [ModelKind; 3] = [ModelKind::Avm, ModelKind::Tvm, ModelKind::Spv];

    /// Whether the model has an active drive (self-propulsion): all but
    /// the thermal vertex model.
    pub fn is_active(self) -> bool {
        self != ModelKind::Tvm
    }

    /// Whether the model's cells are a vertex mesh (AVM, TVM) rather than
    /// the Voronoi polygons of their centres (SPV).
    pub fn is_vertex(self) -> bool {
        self != ModelKind::Spv
    }

    /// The name used in scenes and outputs.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Avm => "avm",
            ModelKind::Tvm => "tvm",
            ModelKind::Spv => "spv",
        }
    }
}

/// The time-stepping scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Euler-Maruyama.
    Euler,
    /// Stochastic Heun predictor-corrector.
    Heun,
}

impl Integrator {
    /// Both schemes, Euler first.
    pub const ALL: [Integrator; 2] = [Integrator::Euler, Integrator::Heun];

    /// The scene's word for the scheme.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Heun => "heun",
        }
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The motility rule of the vertex models (see `tissue_models::vertex_mesh::Motility`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotilityRule {
    /// The paper's rule: self-propulsion acts on the centroid.
    Centroid,
    /// cellGPU's rule: each vertex moves with the mean of its cells' `v0 n`.
    VertexMean,
}

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Seed of every random number of the run (default 1).
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    /// The model and its parameters.
    #[serde(default)]
    pub model: ModelSection,
    /// The T1 protocol of the vertex models.
    #[serde(default)]
    pub t1: T1Section,
    /// Time stepping.
    #[serde(default)]
    pub run: RunSection,
    /// What to measure; nothing by default.
    #[serde(default)]
    pub observe: ObserveSection,
    /// `[trajectory]`: write frames to disk (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<TrajectorySection>,
    /// `[cycling]`: cell division and death (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycling: Option<CyclingSection>,
    /// `[output]`: what the run directory gets besides the arrays.
    #[serde(default, skip_serializing_if = "OutputSection::is_default")]
    pub output: OutputSection,
}

/// `[output]`: optional outputs of a run. Written out only when it differs
/// from the default, so scene files (and their hashes) of runs that leave it
/// out stay as they were.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// `plots/tissue.png` and `.svg`: a picture of the final state (of
    /// `last_valid/` for a failed run), drawn once the run has ended
    /// (default true).
    #[serde(default = "defaults::yes")]
    pub snapshot: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self { snapshot: true }
    }
}

impl OutputSection {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// `[cycling]`: the mitosis/apoptosis protocol (see `tissue::cycling`).
/// Lengths and areas are in units where
/// `model.a0 = 1` (scaled by `sqrt(a0)` and `a0`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CyclingSection {
    /// Cycle time per cell `tau_delta` (> 0, required): events (one death
    /// and one division each) come at the global rate `N / tau_delta`.
    pub tau_delta: f64,
    /// Fraction of cells that never cycle and carry the dynamics
    /// observables (0 to 0.5, default 0.1).
    #[serde(default = "defaults::tracer_fraction")]
    pub tracer_fraction: f64,
    /// Area below which a dying cell is removed (> 0, < 0.5, default 0.01).
    #[serde(default = "defaults::a_min")]
    pub a_min: f64,
    /// Distance between the two daughter centres of a Voronoi division
    /// (> 0, < 0.5, default 0.1).
    #[serde(default = "defaults::division_distance")]
    pub division_distance: f64,
}

impl CyclingSection {
    /// The table with `tau_delta` and every other field at its default.
    pub fn with_tau_delta(tau_delta: f64) -> Self {
        Self {
            tau_delta,
            tracer_fraction: defaults::tracer_fraction(),
            a_min: defaults::a_min(),
            division_distance: defaults::division_distance(),
        }
    }
}

/// `[trajectory]`: frames written in chunks (see `tissue::io::trajectory`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySection {
    /// Time between frames (> 0, default 1; rounded to whole steps).
    #[serde(default = "defaults::one")]
    pub every: f64,
    /// Frames per chunk file set (1 to 1000000, default 100): a killed run
    /// loses at most the chunk in progress.
    #[serde(default = "defaults::chunk_frames")]
    pub chunk_frames: u32,
}

/// `[observe]`: the observers of the run. A sub-table switches its observer
/// on; an absent one costs nothing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserveSection {
    /// `[observe.dynamics]`: MSD, Q(t), tau_alpha, alpha, D.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicsSection>,
    /// `[observe.stress]`: tissue stress series and C_sigma(t).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress: Option<StressSection>,
}

/// `[observe.dynamics]`: displacements of cell centres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsSection {
    /// Time between samples (> 0, default 0.1; rounded to whole steps). No
    /// cell may move a quarter box between two samples.
    #[serde(default = "defaults::sample_every")]
    pub every: f64,
    /// Time between time origins (> 0, default 10).
    #[serde(default = "defaults::origin_every")]
    pub origin_every: f64,
    /// Largest lag (>= 0, default 0 = half the run).
    #[serde(default)]
    pub max_lag: f64,
    /// Lags per decade (1 to 100, default 10).
    #[serde(default = "defaults::lags_per_decade")]
    pub lags_per_decade: u32,
    /// Cage size b of the overlap Q(t) (> 0, default 0.5).
    #[serde(default = "defaults::overlap_b")]
    pub overlap_b: f64,
    /// Fewest time origins a lag needs to enter the diffusion fit (>= 1, default 10).
    #[serde(default = "defaults::min_origins")]
    pub min_origins: u64,
}

/// `[observe.stress]`: the tissue stress (vertex models).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StressSection {
    /// Time between samples (> 0, default 0.1; rounded to whole steps).
    #[serde(default = "defaults::sample_every")]
    pub every: f64,
    /// Lags per level of the multiple-tau correlator (even, 2 to 1024, default 16).
    #[serde(default = "defaults::correlator_p")]
    pub p: u32,
    /// Averaging factor between levels (>= 2, divides p, default 2).
    #[serde(default = "defaults::correlator_m")]
    pub m: u32,
}

/// `[model]`: which model, how many cells, the energy and the drive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    /// `"avm"` (default).
    #[serde(default = "defaults::kind")]
    pub kind: ModelKind,
    /// Number of cells N (>= 16, default 300). The box area is N (unit density).
    #[serde(default = "defaults::n_cells")]
    pub n_cells: u64,
    /// Box aspect ratio Lx / Ly (default 1): Lx = sqrt(N aspect), Ly = sqrt(N / aspect).
    #[serde(default = "defaults::one")]
    pub aspect: f64,
    /// Target shape index s0 = P0 / sqrt(A0) (default 3.95: at v0 = 0.05 the AVM relaxes
    /// in a few thousand time units there; at 3.85 it is still caged after 1000).
    #[serde(default = "defaults::s0")]
    pub s0: f64,
    /// Area modulus kA (> 0, default 1).
    #[serde(default = "defaults::one")]
    pub ka: f64,
    /// Perimeter modulus kP (>= 0, default 1).
    #[serde(default = "defaults::one")]
    pub kp: f64,
    /// Target area A0 (> 0, default 1).
    #[serde(default = "defaults::one")]
    pub a0: f64,
    /// Self-propulsion speed v0 (>= 0, default 0.05).
    #[serde(default = "defaults::v0")]
    pub v0: f64,
    /// Temperature T of the Brownian noise on the degrees of freedom (>= 0,
    /// default 0; the thermal vertex model's drive, added to any model).
    #[serde(default)]
    pub temperature: f64,
    /// Rotational diffusion constant Dr of the polarities (>= 0, default 1).
    #[serde(default = "defaults::one")]
    pub dr: f64,
    /// Lloyd iterations applied to the random initial centres (0 to 100,
    /// default 2): each moves every centre to its Voronoi cell's centroid.
    #[serde(default = "defaults::lloyd")]
    pub lloyd_iterations: u32,
    /// `"centroid"` (default, the paper's) or `"vertex-mean"` (cellGPU's).
    #[serde(default = "defaults::motility")]
    pub motility: MotilityRule,
}

impl ModelSection {
    /// Whether the cells carry polarities (an active drive): an active
    /// model with self-propulsion or rotational noise.
    pub fn has_polarity(&self) -> bool {
        self.kind.is_active() && (self.v0 > 0.0 || self.dr > 0.0)
    }
}

/// `[t1]`: T1 transitions of the vertex models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct T1Section {
    /// Edges shorter than this are flipped (l_c, >= 0, default 0.04; 0 disables T1s).
    #[serde(default = "defaults::threshold")]
    pub threshold: f64,
    /// New edge length = lambda x old (lambda_T1, > 0, default 2).
    #[serde(default = "defaults::lambda")]
    pub lambda: f64,
    /// Time between T1 passes (t_T1 >= dt, default 0.05); rounded to whole steps.
    #[serde(default = "defaults::interval")]
    pub interval: f64,
}

/// `[run]`: time stepping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Time step dt (> 0, default 0.01).
    #[serde(default = "defaults::dt")]
    pub dt: f64,
    /// Simulated time after relaxation (> 0, default 2000); steps = round(duration / dt).
    #[serde(default = "defaults::duration")]
    pub duration: f64,
    /// Relaxation at v0 = 0 before the run (>= 0, default 0; not counted in steps).
    #[serde(default)]
    pub relax: f64,
    /// Steps between full sanity checks of the state (0 = only at the end; default 1000).
    #[serde(default = "defaults::sanity_every")]
    pub sanity_every: u64,
    /// `"euler"` (Euler-Maruyama, default) or `"heun"` (stochastic Heun);
    /// see `tissue::dynamics::integrator`.
    #[serde(default = "defaults::integrator")]
    pub integrator: Integrator,
    /// Largest move of a degree of freedom in one step (>= 0, default 0 =
    /// no cap): a step whose moves exceed it is split into equal Euler
    /// sub-steps, its noise increments by a Brownian bridge (for stiff
    /// phases; Euler only).
    #[serde(default)]
    pub max_move: f64,
    /// Noise increments as sums of this many increments of a finer grid
    /// (>= 1, default 1), so that runs at different dt share one Brownian
    /// path; `tissue accuracy` sets it.
    #[serde(default = "defaults::noise_substeps")]
    pub noise_substeps: u64,
    /// How long a fold the vertex models' repair has not undone may last
    /// (time units, >= 0, default 0.5): a fold that lasts longer is
    /// untangled or, if that is refused, fails the run at once, and sanity
    /// checks due while one lasts wait for it (see `tissue::dynamics`). 0
    /// acts at the first repair pass that leaves a fold.
    #[serde(default = "defaults::fold_grace")]
    pub fold_grace: f64,
    /// Whether the vertex models may untangle where the run would stop
    /// (default true): a fold older than `fold_grace` or a failed check is
    /// first met by re-placing the vertices around the invalid cells
    /// (counted as `untangles`); false stops the run there, as
    /// `tissue stability` does (its trials judge the integrator, not the
    /// rescue).
    #[serde(default = "defaults::yes")]
    pub untangle: bool,
    /// Steps between re-sorts of the cells along a Hilbert curve (0 =
    /// never, default 0): renumbers cells and what follows them (vertices,
    /// triangles) so that a step's memory stays compact as cells move far
    /// from their first neighbours. Changes the order of sums, so
    /// trajectories change at rounding level and then part as any two
    /// nearby chaotic runs do; thermal noise, keyed by the index of a
    /// degree of freedom, takes other streams. Statistics do not change.
    #[serde(default)]
    pub sort_every: u64,
    /// Steps between checkpoints (0 = none by count, default 0).
    #[serde(default)]
    pub checkpoint_every: u64,
    /// Wall seconds between checkpoints (0 = none by time, default 600).
    /// A checkpoint is also written when the run is stopped or interrupted.
    #[serde(default = "defaults::checkpoint_seconds")]
    pub checkpoint_seconds: f64,
    /// Independent replicas (1 to 1000, default 1), run in parallel; replica 0
    /// uses `seed`, the others seeds derived from it.
    #[serde(default = "defaults::replicas")]
    pub replicas: u32,
    /// A run directory whose `final/` state the run starts from (cells,
    /// vertices or centres, tags, polarity) instead of a random tissue of
    /// the seed; a path relative to the working directory. Its model family
    /// (vertex or Voronoi), box and cell count must be this scene's;
    /// `run.relax` still applies (0: start from exactly that state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<String>,
}

macro_rules! section_default {
    ($t:ty) => {
        impl Default for $t {
            fn default() -> Self {
                toml::from_str("").expect("every field has a default")
            }
        }
    };
}
section_default!(ModelSection);
section_default!(T1Section);
section_default!(RunSection);
section_default!(DynamicsSection);
section_default!(StressSection);
section_default!(TrajectorySection);

impl Scene {
    /// Reads a scene file, applies `--set` overrides and validates.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_text(&text, &path.display().to_string(), overrides)
    }

    /// Parses scene text (named `source_name` in errors), applies overrides
    /// and validates. An error about a field an override set, or about a
    /// relation that names it, names the `--set` argument.
    pub fn from_text(
        text: &str,
        source_name: &str,
        overrides: &[String],
    ) -> Result<Self, SceneError> {
        Self::from_text_as(text, source_name, overrides, "--set")
    }

    /// [`Scene::from_text`], the overrides named `label` in errors (an
    /// empty label: errors are not wrapped, for callers that name the
    /// override themselves, as a sweep names its point).
    pub fn from_text_as(
        text: &str,
        source_name: &str,
        overrides: &[String],
        label: &str,
    ) -> Result<Self, SceneError> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let (line, column) = e
                .span()
                .map(|s| line_column(text, s.start))
                .unwrap_or((1, 1));
            SceneError::Syntax {
                source_name: source_name.to_string(),
                line,
                column,
                message: e.message().replace('\n', " "),
            }
        })?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let scene: Scene =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let field = e.path().to_string();
                SceneError::Field {
                    source_name: match messages::override_of(overrides, &field) {
                        Some(o) if !label.is_empty() => format!("{label} {o}"),
                        _ => source_name.to_string(),
                    },
                    message: messages::field_message(
                        &e.inner().message().replace('\n', " "),
                        &field,
                    ),
                    field,
                }
            })?;
        scene.validate().map_err(|e| match &e {
            SceneError::Invalid { field, allowed, .. } => {
                match messages::override_of(overrides, field)
                    .or_else(|| messages::override_named_in(overrides, allowed))
                {
                    Some(o) if !label.is_empty() => SceneError::Set {
                        argument: format!("{label} {o}"),
                        source: Box::new(e),
                    },
                    _ => e,
                }
            }
            _ => e,
        })?;
        Ok(scene)
    }

    /// This scene with `argument` (`key.path=value`, as `--set` takes it)
    /// applied, validated as a scene file is (`source_name`, say
    /// `scene.set`, names the argument in errors).
    pub fn with_override(&self, source_name: &str, argument: &str) -> Result<Self, SceneError> {
        Self::from_text_as(
            &self.to_toml(),
            "the scene",
            &[argument.to_string()],
            source_name,
        )
    }

    /// This scene without the field or table `key` (a dotted path), which
    /// takes its default again (a table: the scene goes without it),
    /// validated as a scene file is. A key the scene does not hold is an
    /// error naming it.
    pub fn without(&self, source_name: &str, key: &str) -> Result<Self, SceneError> {
        let text = self.to_toml();
        let mut table: toml::Table = text.parse().expect("a scene's own TOML parses");
        let path: Vec<&str> = key.split('.').collect();
        let (last, parents) = path.split_last().expect("split yields one part");
        let missing = || SceneError::Field {
            source_name: source_name.to_string(),
            field: key.to_string(),
            message: "the scene has no such field or table to remove".into(),
        };
        let mut cur = &mut table;
        for p in parents {
            cur = cur
                .get_mut(*p)
                .and_then(toml::Value::as_table_mut)
                .ok_or_else(missing)?;
        }
        cur.remove(*last).ok_or_else(missing)?;
        let text = toml::to_string(&table).expect("a table serialises");
        Self::from_text(&text, source_name, &[])
    }

    /// The scene as TOML with every default filled in.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises")
    }

    /// Number of time steps of the run proper.
    pub fn steps(&self) -> u64 {
        (self.run.duration / self.run.dt).round() as u64
    }

    /// Number of relaxation steps.
    pub fn relax_steps(&self) -> u64 {
        (self.run.relax / self.run.dt).round() as u64
    }

    /// A time interval in whole steps of `run.dt` (at least 1): how T1
    /// passes, samples and frames are scheduled.
    pub fn interval_steps(&self, time: f64) -> u64 {
        crate::trigger::steps_of(time, self.run.dt)
    }

    /// Distance between the daughter centres of a Voronoi-model division,
    /// in units of sqrt(A0): `cycling.division_distance`, or its default
    /// when the scene has no `[cycling]`.
    pub fn division_distance(&self) -> f64 {
        self.cycling
            .as_ref()
            .map_or(defaults::division_distance(), |c| c.division_distance)
    }

    /// Box sides (Lx, Ly) at unit density.
    pub fn box_sides(&self) -> (f64, f64) {
        let n = self.model.n_cells as f64;
        (
            (n * self.model.aspect).sqrt(),
            (n / self.model.aspect).sqrt(),
        )
    }
}

#[cfg(test)]
mod tests {
    /// An override written by `override_argument` reads back as the
    /// value it was made of: a string stays a string, a table a table.
    #[test]
    fn override_arguments_read_back_as_their_values() {
        let table: toml::Table = "tau_delta = 30.0\ntracer_fraction = 0.2".parse().unwrap();
        let o = [
            override_argument("model.kind", &toml::Value::String("spv".into())),
            override_argument("cycling", &toml::Value::Table(table)),
            override_argument("model.s0", &toml::Value::Float(3.9)),
            override_argument("run.max_move", &toml::Value::Float(0.01)),
        ];
        assert_eq!(o[0], "model.kind=\"spv\"");
        let s = Scene::from_text(DEFAULT_SCENE, "test", &o).unwrap();
        assert_eq!((s.model.kind, s.model.s0), (ModelKind::Spv, 3.9));
        let c = s.cycling.unwrap();
        assert_eq!((c.tau_delta, c.tracer_fraction), (30.0, 0.2));
        let text = override_argument("seed", &toml::Value::String("7".into()));
        let e = Scene::from_text(DEFAULT_SCENE, "test", &[text]).unwrap_err();
        assert!(e.to_string().contains("invalid type: string \"7\""), "{e}");
    }

    use super::*;
    use proptest::prelude::*;

    /// Values that are out of range, of the wrong type or not TOML.
    const BAD_VALUES: [&str; 14] = [
        "nan",
        "-1",
        "1e400",
        "-0.0",
        "\"x\"",
        "[",
        "true",
        "0",
        "18446744073709551616",
        "{}",
        "[1, 2]",
        "inf",
        "\"\"",
        "1979-05-27",
    ];

    /// Whatever the input, parsing returns: a valid scene that serialises and
    /// parses back to itself, or one error line naming what is wrong.
    fn check_outcome(text: &str, overrides: &[String]) -> Result<(), TestCaseError> {
        match Scene::from_text(text, "fuzz.toml", overrides) {
            Ok(scene) => {
                prop_assert!(scene.validate().is_ok());
                let again = Scene::from_text(&scene.to_toml(), "resolved", &[]);
                prop_assert_eq!(again.ok(), Some(scene));
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!m.is_empty() && !m.contains('\n'), "message: {:?}", m);
            }
        }
        Ok(())
    }

    proptest! {
        // 4 x 2000 inputs per run of the suite (about a second in release).
        #![proptest_config(ProptestConfig::with_cases(2000))]

        #[test]
        fn random_text_never_panics(text in "\\PC{0,300}") {
            check_outcome(&text, &[])?;
        }

        #[test]
        fn truncated_default_scene_never_panics(cut in 0usize..2000) {
            let mut end = cut.min(DEFAULT_SCENE.len());
            while !DEFAULT_SCENE.is_char_boundary(end) {
                end -= 1;
            }
            check_outcome(&DEFAULT_SCENE[..end], &[])?;
        }

        #[test]
        fn bad_values_in_the_default_scene_never_panic(line in 0usize..60, value in 0usize..BAD_VALUES.len()) {
            let lines: Vec<String> = DEFAULT_SCENE
                .lines()
                .enumerate()
                .map(|(i, l)| match (i == line, l.split_once('=')) {
                    (true, Some((k, _))) => format!("{k}= {}", BAD_VALUES[value]),
                    _ => l.to_string(),
                })
                .collect();
            check_outcome(&lines.join("\n"), &[])?;
        }

        #[test]
        fn random_overrides_never_panic(
            key in "[a-z_.]{0,24}",
            sep in prop_oneof![Just("="), Just(""), Just("==")],
            value in prop_oneof!["\\PC{0,20}", (0usize..BAD_VALUES.len()).prop_map(|i| BAD_VALUES[i].to_string())],
        ) {
            check_outcome(DEFAULT_SCENE, &[format!("{key}{sep}{value}")])?;
        }
    }

    fn parse(text: &str, overrides: &[&str]) -> Result<Scene, SceneError> {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scene::from_text(text, "test.toml", &o)
    }

    #[test]
    fn embedded_default_is_valid_and_complete() {
        let s = parse(DEFAULT_SCENE, &[]).unwrap();
        assert_eq!(s.model.n_cells, 300);
        assert_eq!(s.model.v0, 0.05);
        assert_eq!(s.run.dt, 0.01);
        // The resolved scene parses back to itself.
        assert_eq!(parse(&s.to_toml(), &[]).unwrap(), s);
    }

    #[test]
    fn overrides_apply_and_validate() {
        let s = parse(
            "",
            &["model.s0=3.9", "seed=7", "model.motility=vertex-mean"],
        )
        .unwrap();
        assert_eq!(
            (s.model.s0, s.seed, s.model.motility),
            (3.9, 7, MotilityRule::VertexMean)
        );
        let e = parse("", &["model.ka=-1"]).unwrap_err().to_string();
        assert!(
            e.contains("model.ka") && e.contains("-1") && e.contains("> 0"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_field_value_and_range() {
        let cases: &[(&str, &[&str], &[&str])] = &[
            ("[model]\nfoo = 1\n", &[], &["model.foo", "unknown field"]),
            ("[run]\ndt = 0\n", &[], &["run.dt", "0", "> 0"]),
            ("[run]\ndt = -0.1\n", &[], &["run.dt", "-0.1"]),
            ("[model]\nn_cells = 5\n", &[], &["model.n_cells", "5", "16"]),
            ("[model]\ns0 = nan\n", &[], &["model.s0", "NaN", "finite"]),
            ("[model]\nkp = \"x\"\n", &[], &["model.kp", "invalid type"]),
            ("[model\n", &[], &["line 1"]),
            ("", &["model.s0"], &["--set", "KEY=VALUE"]),
            ("", &["model..s0=1"], &["--set", "dotted"]),
            ("seed = 3", &["seed.x=1"], &["--set", "not a table"]),
            ("", &["seed.x=1"], &["seed", "invalid type"]),
            ("", &["model.bogus=1"], &["model.bogus", "unknown field"]),
        ];
        for (text, overrides, needles) in cases {
            let e = parse(text, overrides).unwrap_err().to_string();
            assert!(!e.contains('\n'), "multi-line error: {e}");
            for n in *needles {
                assert!(e.contains(n), "error `{e}` lacks `{n}`");
            }
        }
    }
}
