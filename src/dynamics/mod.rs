//! One run's state and its step: setup, integrators and the capped step,
//! drives, counter-based noise, the Brownian bridge, the fold policy, the
//! Hilbert-curve order of the cells.

pub mod bridge;
pub mod drive;
pub mod folds;
pub mod hilbert;
pub mod integrator;
pub mod noise;
pub mod setup;
pub mod simulation;

pub use folds::FoldEpisodes;
pub use simulation::{
    Control, Failure, Outcome, Phase, RunError, Simulation, SplitCounts, State, ValidState,
};
