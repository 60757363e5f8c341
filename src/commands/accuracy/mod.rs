//! `tissue accuracy [SCENE]`: numerical and statistical error against run
//! time, for the quantities users report.
//!
//! - [`stationary`] (the default): replicas equilibrated at the scene's own
//!   drive, then forked into a ladder of steps on one Brownian path; weak
//!   errors of time-averaged stationary observables (energy, MSD and Q at
//!   lags, tau_alpha and D), with the Euler-Maruyama and Heun theory for the
//!   energy bias ([`theory`]).
//! - [`statistics`] (`--durations`): the standard error of the same
//!   quantities against run duration and replica count, and its scaling.
//! - [`budget`] (`--target`): the cheapest step, duration and replica count
//!   that reach a target relative error, with its cost on this machine.
//! - [`transient`] (`--transient`): the older report from the relaxed
//!   minimum, with strong errors before the first topology change.

pub mod budget;
pub mod config;
pub mod forks;
pub mod stationary;
pub mod statistics;
pub mod theory;
pub mod transient;

use super::{fresh_out, input_error, report_table};

/// What `tissue accuracy` writes into its directory (for `--force`).
fn owns(name: &str) -> bool {
    matches!(name, "accuracy.json" | "accuracy.md" | "plots") || name.contains(".partial.")
}
use crate::io::run_dir::{create_run_dir, write_atomic, write_json};
use crate::scene::{Integrator, Scene};
use anyhow::Result;
use config::Config;
use forks::time;
use serde::Serialize;
use stationary::Weak;
use std::path::Path;
use std::process::ExitCode;

/// The weak errors with the harmonic theory of their energy bias.
#[derive(Clone, Debug, Serialize)]
pub struct WeakReport {
    /// The ladder's errors.
    #[serde(flatten)]
    pub weak: Weak,
    /// The harmonic theory of the energy bias, when the scene is thermal.
    pub theory: Option<theory::EnergyBias>,
}

/// The whole stationary report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The settings.
    pub config: Config,
    /// Cells.
    pub n_cells: usize,
    /// The scene's own integrator and step (what the statistics use).
    pub scene_integrator: Integrator,
    /// The scene's step.
    pub scene_dt: f64,
    /// Weak errors (unless skipped).
    pub weak: Option<WeakReport>,
    /// Statistical errors (with `--durations`).
    pub statistics: Option<statistics::Statistics>,
    /// The budget (with `--target`).
    pub budget: Option<budget::Budget>,
}

/// The stationary report for `scene`, written into `out`.
pub fn report(scene: &Scene, config: &Config, out: &Path) -> Result<Report> {
    let starts = forks::equilibrated(scene, config.replicas, config.equilibrate)?;
    let weak = if config.horizon > 0.0 {
        let weak = stationary::weak(scene, config, &starts)?;
        let theory = if scene.model.temperature > 0.0 {
            Some(theory::energy_bias(scene, config, &starts, &weak)?)
        } else {
            None
        };
        Some(WeakReport { weak, theory })
    } else {
        None
    };
    let statistics = if config.durations.is_empty() {
        None
    } else {
        Some(statistics::measure(scene, config, &starts)?)
    };
    let budget = match (config.target, &weak, &statistics) {
        (Some(target), Some(w), Some(s)) => Some(budget::plan(scene, config, target, &w.weak, s)),
        _ => None,
    };
    let report = Report {
        config: config.clone(),
        n_cells: scene.model.n_cells as usize,
        scene_integrator: scene.run.integrator,
        scene_dt: scene.run.dt,
        weak,
        statistics,
        budget,
    };
    create_run_dir(out)?;
    write_json(&out.join("accuracy.json"), &report)?;
    write_atomic(&out.join("accuracy.md"), markdown(&report).as_bytes())?;
    Ok(report)
}

/// The report as Markdown tables.
pub fn markdown(r: &Report) -> String {
    let c = &r.config;
    let mut t = format!(
        "stationary report: {} replicas relaxed, then {} time units at the scene's drive \
         (dt = {}, {}); samples every {}, time origins every {}\n",
        c.replicas,
        time(c.equilibrate),
        r.scene_dt,
        r.scene_integrator,
        c.weak_sampling.every,
        c.weak_sampling.origin_every
    );
    if let Some(w) = &r.weak {
        t.push_str(&stationary::markdown(&w.weak, c));
        if let Some(th) = &w.theory {
            t.push_str(&theory::markdown(th));
        }
    }
    if let Some(s) = &r.statistics {
        t.push_str(&statistics::markdown(s));
    }
    if let Some(b) = &r.budget {
        t.push_str(&budget::markdown(b));
    }
    t
}

/// `5%` or `0.05` as a fraction in (0, 1).
fn parse_target(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let value = match t.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().map(|v| v / 100.0),
        None => t.parse::<f64>(),
    };
    match value {
        Ok(v) if v > 0.0 && v < 1.0 => Ok(v),
        _ => Err(format!(
            "--target {text} is not allowed: must be a relative error such as 5% or 0.05, between 0 and 100%"
        )),
    }
}

fn parse_integrator(text: &str) -> Result<Integrator, String> {
    Integrator::ALL
        .into_iter()
        .find(|i| i.name() == text)
        .ok_or_else(|| format!("unknown integrator {text:?}: allowed are euler, heun"))
}

/// Arguments of `tissue accuracy`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: super::SceneArgs,
    /// The transient report instead: forks from the relaxed minimum, strong
    /// errors before the first topology change, weak errors at the horizon.
    #[arg(long)]
    transient: bool,
    /// Horizon of the weak errors (time units; stationary default 200,
    /// transient default 1).
    #[arg(long)]
    horizon: Option<f64>,
    /// Independent replicas (1 to 1000).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..=1000))]
    replicas: u64,
    /// Time at the scene's own drive (v0, T, cycling) before the forks
    /// (stationary only).
    #[arg(long, default_value_t = 100.0)]
    equilibrate: f64,
    /// Lags of the MSD and Q (time units, comma-separated; default the
    /// horizon times 1/200, 1/40, 1/10, 1/4).
    #[arg(long, value_delimiter = ',')]
    lags: Vec<f64>,
    /// Integrators of the ladder (comma-separated; default euler,heun).
    #[arg(long, value_delimiter = ',', value_parser = parse_integrator)]
    integrators: Vec<Integrator>,
    /// Run durations of the statistical errors (time units after the
    /// equilibration, comma-separated), each run at the scene's own step.
    #[arg(long, value_delimiter = ',')]
    durations: Vec<f64>,
    /// Only the statistical errors of --durations, no weak errors.
    #[arg(long)]
    skip_weak: bool,
    /// Target relative error of the budget (5% or 0.05); needs --durations.
    #[arg(long, value_parser = parse_target)]
    target: Option<f64>,
    /// Fewest replicas the budget recommends (an error bar needs a few).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=1000))]
    min_replicas: u64,
}

/// Runs `tissue accuracy`.
pub fn main(args: Args) -> ExitCode {
    let (scene, _) = match args.scene.load() {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    if args.transient {
        let stationary_only = [
            (!args.lags.is_empty(), "--lags"),
            (!args.integrators.is_empty(), "--integrators"),
            (!args.durations.is_empty(), "--durations"),
            (args.skip_weak, "--skip-weak"),
            (args.target.is_some(), "--target"),
        ];
        if let Some((_, name)) = stationary_only.iter().find(|(given, _)| *given) {
            return input_error(format!(
                "{name} is not allowed with --transient: it belongs to the stationary report"
            ));
        }
        let horizon = args.horizon.unwrap_or(1.0);
        if !(horizon.is_finite() && horizon > 0.0) {
            return input_error(format!(
                "--horizon {horizon} is not allowed: must be a finite number > 0"
            ));
        }
        let out = match fresh_out(args.scene.out, "accuracy", args.scene.force, owns) {
            Ok(o) => o,
            Err(code) => return code,
        };
        return report_table(
            &out,
            transient::report(&scene, horizon, args.replicas as usize, &out),
            transient::markdown,
        );
    }
    let config = match Config::new(
        &scene,
        config::Request {
            horizon: args.horizon.unwrap_or(200.0),
            replicas: args.replicas as usize,
            equilibrate: args.equilibrate,
            lags: args.lags,
            integrators: args.integrators,
            durations: args.durations,
            weak: !args.skip_weak,
            target: args.target,
            min_replicas: args.min_replicas as usize,
        },
    ) {
        Ok(c) => c,
        Err(e) => return input_error(e),
    };
    let out = match fresh_out(args.scene.out, "accuracy", args.scene.force, owns) {
        Ok(o) => o,
        Err(code) => return code,
    };
    report_table(&out, report(&scene, &config, &out), markdown)
}
