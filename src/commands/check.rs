//! `tissue check SCENE`: validate a scene and build its initial state; run
//! nothing, write nothing.

use super::{input_error, load};
use crate::simulation::Simulation;
use std::path::PathBuf;
use std::process::ExitCode;
use tissue_models::Tissue;

/// Arguments of `tissue check`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Override a scene field (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Runs `tissue check`.
pub fn main(args: Args) -> ExitCode {
    let (scene, _) = match load(Some(&args.scene), &args.set) {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    match Simulation::new(&scene) {
        Ok(sim) => {
            let m = sim.model();
            println!(
                "ok: {} with {} cells, {} degrees of freedom, {} steps of dt = {}",
                scene.model.kind.name(),
                m.n_cells(),
                m.n_dof(),
                scene.steps(),
                scene.run.dt
            );
            ExitCode::SUCCESS
        }
        Err(e) => input_error(e),
    }
}
