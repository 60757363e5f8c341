//! `tissue`: the shared layer of the simulator. It reads scenes, builds the
//! initial tissue, drives either model of `tissue_models` through one step
//! loop, observes it, and writes run directories.
//!
//! # Layers
//!
//! Data flows one way: scene -> initial state -> steps -> run directory.
//! Each layer below imports only the layers above it in this list
//! (`tests/layering.rs` checks it, and that no folder's files import one
//! another in a circle):
//!
//! * [`noise`], [`trigger`]: leaves (Philox4x32-10 streams; "every N steps /
//!   t time / s seconds").
//! * [`stats`], [`tracers`]: mean and standard error, the least-squares
//!   line, replica seeds; which cells are a cycling run's tracers.
//! * [`scene`]: the TOML description of one run (types, defaults,
//!   validation, `--set`).
//! * [`dynamics`]: the pieces of a step: setup, the integrators' kernels,
//!   drives, the Brownian bridge, the fold policy, the Hilbert order.
//! * [`cycling`]: the mitosis/apoptosis protocol shared by every model.
//! * [`io`]: the formats a run leaves on disk (run directory, `.npy`,
//!   `meta.json`, trajectory, plots, pictures, ParaView).
//! * [`observe`]: observers built only when a scene asks (unwrapping,
//!   MSD/Q, tau_alpha, D, stress, the multiple-tau correlator).
//! * [`simulation`]: one run's [`simulation::State`] (its own checkpoint)
//!   and its step loop, which puts the layers above together.
//! * [`runner`]: one run from scene to run directory (the loop with
//!   checkpoints and signals, the summary), and replicas.
//! * [`commands`]: one module per command of the program.
//!
//! Rules: commands never import each other; `tissue_models` never imports
//! this crate; the step loop reaches a model only through
//! [`tissue_models::Model`] and its trait.
//!
//! # Design notes
//!
//! * Noise: Philox4x32-10 streams keyed by (seed, step, id, purpose), so
//!   results do not depend on thread count, visiting order or where a run
//!   was resumed; every purpose has its own key (a test draws every stream
//!   one capped step uses and finds no two alike). The first blocks of four
//!   streams are computed together in SSE2 registers on x86-64: the crate's
//!   one `unsafe` block, the call into that function, whose one requirement
//!   (SSE2) is part of the x86-64 baseline.
//! * The displacement cap splits a stiff step into Euler sub-steps whose
//!   noise increments come from a Brownian bridge, so sums and statistics
//!   are those of the unsplit step.
//! * Fold policy: a fold that the vertex models' repair could not undo at a
//!   T1 pass is followed across passes; a check due while one is open
//!   waits, and one older than `run.fold_grace` fails the run (how many and
//!   how long they are: `benchmarks/results/extreme-cycling.md`) unless the
//!   model's last resort untangles it (`run.untangle`; also tried where a
//!   check fails).
//! * A run's evolving state is one serialisable struct; a checkpoint is that
//!   struct written out, and cloning a simulation forks it.
#![deny(unsafe_code)]

pub mod commands;
pub mod cycling;
pub mod dynamics;
pub mod io;
pub mod noise;
pub mod observe;
pub mod runner;
pub mod scene;
pub mod simulation;
pub mod stats;
pub mod tracers;
pub mod trigger;
