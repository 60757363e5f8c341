//! The pieces of a step that know nothing of cycling, observers or files:
//! the initial state, the integrators' kernels and the capped step's block
//! moves, the drives, the Brownian bridge, the fold policy, the
//! Hilbert-curve order of the cells. [`crate::simulation`] puts them
//! together.

pub mod bridge;
pub mod drive;
pub mod folds;
pub mod hilbert;
pub mod integrator;
pub mod setup;

pub use folds::FoldEpisodes;
