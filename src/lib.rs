//! `tissue`: the shared layer of the simulator. It reads scenes, builds the
//! initial tissue, drives any model of `tissue_models`, and writes run
//! directories.
#![deny(unsafe_code)]

pub mod commands;
pub mod cycling;
pub mod dynamics;
pub mod io;
pub mod observe;
pub mod runner;
pub mod scene;
pub mod stats;
pub mod trigger;
