//! `tissue compare SCENE...`: several scenes (typically the same tissue in
//! different models) run one after the other, each single-threaded so that
//! their speeds compare, into `OUT/NN-<scene name>/`, then one table
//! (`compare.json`, `compare.md`), overlaid drift-removed MSD and Q(t)
//! plots, and the runs' final states side by side (`plots/tissues.png`). A scene without `[observe.dynamics]` gets the default one: the
//! table is about those observables.

use super::{failure, fresh_out, input_error};
use crate::io::plot::{write_dynamics_plots, write_pictures, DynamicsCurve, DynamicsFigures};
use crate::io::run_dir::{create_run_dir, write_atomic, write_json};
use crate::io::snapshot::{run_last_frame, snapshot_picture};
use crate::runner::{run_scene_with, RunOptions, Status};
use crate::scene::{DynamicsSection, Scene};
use crate::simulation::Simulation;
use anyhow::Result;
use serde::Serialize;
use std::path::Path;
use std::path::PathBuf;
use std::process::ExitCode;

/// One row of the comparison table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Scene name (file stem) and its run directory.
    pub name: String,
    /// Run directory, relative to the comparison directory.
    pub dir: String,
    /// Model.
    pub model: &'static str,
    /// `complete` or `failed`.
    pub status: Status,
    /// tau_alpha (drift removed), when reached.
    pub tau_alpha: Option<f64>,
    /// D (drift removed), when fitted.
    pub diffusion: Option<f64>,
    /// Long-time MSD exponent.
    pub long_time_alpha: Option<f64>,
    /// Mean shape index at the end.
    pub mean_shape_index: f64,
    /// Steps per second of the loop, one thread.
    pub steps_per_second: f64,
}

/// Adds the default dynamics observer to a scene that has none.
pub fn with_dynamics(mut scene: Scene) -> Scene {
    if scene.observe.dynamics.is_none() {
        scene.observe.dynamics = Some(DynamicsSection::default());
    }
    scene
}

/// Runs `scenes` (name, scene, initial state) into `out`; returns the rows.
pub fn compare(scenes: Vec<(String, Scene, Simulation)>, out: &Path) -> Result<Vec<Row>> {
    create_run_dir(out)?;
    let mut rows = Vec::new();
    let mut finals = Vec::new();
    // (label, curves, tau_alpha) of every run with dynamics observers.
    let mut dynamics = Vec::new();
    for (i, (name, scene, sim)) in scenes.into_iter().enumerate() {
        let dir = format!("{i:02}-{name}");
        let (s, obs) = run_scene_with(
            &scene,
            sim,
            &out.join(&dir),
            &name,
            RunOptions {
                threads: Some(1),
                ..Default::default()
            },
        )?;
        if let Some(frame) = run_last_frame(&out.join(&dir), &scene)? {
            finals.push((scene.clone(), frame));
        }
        let fit = s.observables.diffusion_fit.as_ref();
        if let Some(c) = obs.dynamics {
            let tau = s.observables.tau_alpha.flatten();
            dynamics.push((format!("{} ({})", name, s.model), c, tau));
        }
        rows.push(Row {
            name,
            dir,
            model: s.model,
            status: s.status,
            tau_alpha: s.observables.tau_alpha.flatten(),
            diffusion: fit.map(|f| f.diffusion),
            long_time_alpha: fit.map(|f| f.long_time_alpha),
            mean_shape_index: s.mean_shape_index,
            steps_per_second: s.steps_per_second,
        });
    }
    write_json(&out.join("compare.json"), &rows)?;
    write_atomic(&out.join("compare.md"), table(&rows).as_bytes())?;
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots)?;
    let curves: Vec<DynamicsCurve> = dynamics
        .iter()
        .map(|(label, c, tau)| {
            let mut curve = DynamicsCurve::new(
                label.clone(),
                &c.lag,
                &c.msd_com_removed,
                &c.overlap_com_removed,
            );
            curve.tau_alpha = *tau;
            curve
        })
        .collect();
    write_dynamics_plots(
        &DynamicsFigures {
            msd: plots.join("msd"),
            overlap: plots.join("overlap"),
            exponent: None,
            titles: [
                "MSD (drift removed)".into(),
                "Q(t) (drift removed)".into(),
                String::new(),
            ],
            time: "time t".into(),
            slope_one: false,
        },
        &curves,
    )?;
    // The runs' last states side by side, each coloured by shape index on
    // the same fixed bar.
    let pictures: Vec<_> = finals
        .iter()
        .map(|(scene, frame)| snapshot_picture(scene, frame))
        .collect();
    if !pictures.is_empty() {
        write_pictures(&plots.join("tissues"), &pictures)?;
    }
    Ok(rows)
}

/// The rows as a Markdown table.
pub fn table(rows: &[Row]) -> String {
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.4e}"));
    let mut t = String::from(
        "| scene | model | status | tau_alpha | D | long-time alpha | mean shape index | steps/s (1 thread) |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        t.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.4} | {:.0} |\n",
            r.name,
            r.model,
            r.status,
            opt(r.tau_alpha),
            opt(r.diffusion),
            r.long_time_alpha.map_or("-".into(), |a| format!("{a:.3}")),
            r.mean_shape_index,
            r.steps_per_second
        ));
    }
    t
}

/// Arguments of `tissue compare`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene files (TOML), at least one.
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Output directory (must not exist or be empty); default runs/compare-<UTC time>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override a field in every scene (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Replace the output of an earlier `tissue compare` in --out.
    #[arg(long)]
    force: bool,
}

/// What `tissue compare` writes into its directory (for `--force`): its
/// table, plots and the numbered runs (`00-avm`).
fn owns(name: &str) -> bool {
    let b = name.as_bytes();
    matches!(name, "compare.json" | "compare.md" | "plots")
        || name.contains(".partial.")
        || (b.len() > 3 && b[0].is_ascii_digit() && b[1].is_ascii_digit() && b[2] == b'-')
}

/// Runs `tissue compare`.
pub fn main(args: Args) -> ExitCode {
    let mut runs = Vec::new();
    for path in &args.scenes {
        let scene = match Scene::from_file(path, &args.set) {
            Ok(s) => with_dynamics(s),
            Err(e) => return input_error(e),
        };
        let sim = match Simulation::new(&scene) {
            Ok(sim) => sim,
            Err(e) => return input_error(format!("{}: {e}", path.display())),
        };
        let name = path
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().to_string());
        runs.push((name, scene, sim));
    }
    let out = match fresh_out(args.out, "compare", args.force, owns) {
        Ok(o) => o,
        Err(code) => return code,
    };
    match compare(runs, &out) {
        Ok(rows) => {
            print!("{}", table(&rows));
            println!("results in {}", out.display());
            if rows.iter().any(|r| r.status != Status::Complete) {
                eprintln!("error: a run failed (see its summary.json)");
                return ExitCode::from(1);
            }
            ExitCode::SUCCESS
        }
        Err(e) => failure(e),
    }
}
