//! `tissue`: the shared layer of the simulator. It reads scenes, builds the
//! initial tissue, drives any model of `tissue_models` through its
//! [`Tissue`](tissue_models::Tissue) trait, and writes run directories.
//!
//! * [`scene`]: scene files, `--set` overrides, validation.
//! * [`accuracy`]: work-precision report of the integrators.
//! * [`analyze`]: observables recomputed from a saved trajectory.
//! * [`bridge`]: Brownian-bridge splitting of a step (displacement cap).
//! * [`cycling`]: the shared mitosis/apoptosis protocol and its event log.
//! * [`compare`]: several scenes side by side, one table and overlaid plots.
//! * [`noise`]: counter-based random numbers keyed by (seed, step, tag, purpose).
//! * [`drive`]: the active drive (polarity with rotational diffusion).
//! * [`integrator`]: time stepping of the degrees of freedom.
//! * [`observe`]: observers (unwrapped trajectories, MSD, Q, tau_alpha, D,
//!   stress, multiple-tau correlator), built only when a scene asks.
//! * [`simulation`]: initial state and the step loop.
//! * [`plot`]: PNG and SVG plots with an embedded font.
//! * [`single_event`]: one division or death at a time, its displacement
//!   field and the cycling diffusion it predicts (`tissue events`).
//! * [`stability`]: largest stable dt per model, integrator and extreme case.
//! * [`trajectory`]: chunked trajectory files and their reader.
//! * [`output`]: the run directory (`.npy` arrays, JSON, atomic writes).
//! * [`replicas`]: independent replicas in parallel and their averages.
//! * [`run`]: one whole run from scene to run directory (what `tissue run` does).
#![deny(unsafe_code)]

pub mod accuracy;
pub mod analyze;
pub mod bridge;
pub mod compare;
pub mod cycling;
pub mod drive;
pub mod integrator;
pub mod noise;
pub mod observe;
pub mod output;
pub mod plot;
pub mod replicas;
pub mod run;
pub mod scene;
pub mod simulation;
pub mod single_event;
pub mod stability;
pub mod trajectory;
