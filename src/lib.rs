//! `tissue`: the shared layer of the simulator. It reads scenes, builds the
//! initial tissue, drives any model of `tissue_models` through its
//! [`Tissue`](tissue_models::Tissue) trait, and writes run directories.
//!
//! * [`scene`]: scene files, `--set` overrides, validation.
//! * [`noise`]: counter-based random numbers keyed by (seed, step, tag, purpose).
//! * [`drive`]: the active drive (polarity with rotational diffusion).
//! * [`integrator`]: time stepping of the degrees of freedom.
//! * [`simulation`]: initial state and the step loop.
//! * [`output`]: the run directory (`.npy` arrays, JSON, atomic writes).
//! * [`run`]: one whole run from scene to run directory (what `tissue run` does).
#![forbid(unsafe_code)]

pub mod drive;
pub mod integrator;
pub mod noise;
pub mod output;
pub mod run;
pub mod scene;
pub mod simulation;
