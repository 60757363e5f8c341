//! `tissue check [SCENE]`: validate a scene and build its initial state;
//! run nothing, write nothing. `--print` shows the resolved scene.

use super::{input_error, SceneArgs};
use crate::scene::{CyclingSection, Scene};
use crate::simulation::Simulation;
use std::process::ExitCode;
use tissue_models::Tissue;

/// Arguments of `tissue check`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: SceneArgs,
    /// Print the resolved scene: every key with its value, and the
    /// default beside each value that differs from it.
    #[arg(long)]
    print: bool,
}

/// Runs `tissue check`.
pub fn main(args: Args) -> ExitCode {
    if args.scene.out.is_some() || args.scene.force {
        return input_error("tissue check writes nothing: --out and --force do not apply");
    }
    let (scene, _) = match args.scene.load() {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    if args.print {
        print!("{}", resolved(&scene));
    }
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

/// `key = value` lines of a scene's TOML (dotted keys, in the order the
/// scene writes them).
fn dotted(text: &str) -> Vec<(String, String)> {
    let mut table = String::new();
    let mut out = Vec::new();
    for line in text.lines().map(str::trim) {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            table = format!("{name}.");
        } else if let Some((k, v)) = line.split_once(" = ") {
            out.push((format!("{table}{k}"), v.to_string()));
        }
    }
    out
}

/// The resolved scene, one `key = value` per line, `# default: D` beside
/// a value that differs from the default (`required` for a field without
/// one).
fn resolved(scene: &Scene) -> String {
    let mut defaults = Scene::from_text("", "defaults", &[]).expect("the empty scene is valid");
    defaults.observe.dynamics = scene.observe.dynamics.as_ref().map(|_| Default::default());
    defaults.observe.stress = scene.observe.stress.as_ref().map(|_| Default::default());
    defaults.trajectory = scene.trajectory.as_ref().map(|_| Default::default());
    defaults.cycling = scene
        .cycling
        .as_ref()
        .map(|c| CyclingSection::with_tau_delta(c.tau_delta));
    let default_of: Vec<(String, String)> = dotted(&defaults.to_toml());
    let lines = dotted(&scene.to_toml());
    let width = lines
        .iter()
        .map(|(k, v)| k.len() + v.len())
        .max()
        .unwrap_or(0)
        + 3;
    let mut out = String::new();
    for (k, v) in lines {
        let d = match k.as_str() {
            "cycling.tau_delta" => Some("required".to_string()),
            _ => default_of
                .iter()
                .find(|(dk, _)| *dk == k)
                .map(|(_, d)| d.clone()),
        };
        let line = format!("{k} = {v}");
        match d {
            Some(d) if d != v => out.push_str(&format!("{line:width$}# default: {d}\n")),
            _ => out.push_str(&format!("{line}\n")),
        }
    }
    out
}
