//! One run's state and its step: setup, integrators, drives, noise, the
//! Brownian bridge of capped steps, the fold policy and triggers.

pub mod bridge;
pub mod drive;
pub mod integrator;
pub mod noise;
pub mod simulation;

pub use simulation::*;
