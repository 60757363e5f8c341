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
pub mod stationary;
pub mod statistics;
pub mod theory;
pub mod transient;

use super::{fresh_out, input_error, report_table};
use crate::dynamics::integrator::Integrator;
use crate::scene::{DynamicsSection, Scene};
use anyhow::Result;
use std::process::ExitCode;

/// Builds the scene of one fork: `scene` with another integrator, step,
/// noise grid and duration, without outputs and without re-sorts of the
/// cells (they fall on other steps at another `dt`, and a renumbering gives
/// the TVM's vertices other noise streams, so the forks would leave their
/// shared Brownian path); the T1 interval is kept at least one step.
pub(crate) fn fork_scene(
    scene: &Scene,
    integrator: Integrator,
    dt: f64,
    substeps: u64,
    duration: f64,
    sampling: Option<&DynamicsSection>,
) -> Result<Scene> {
    let mut s = scene.clone();
    s.run.integrator = integrator;
    s.run.dt = dt;
    s.run.noise_substeps = substeps;
    s.run.duration = duration;
    s.run.sort_every = 0;
    s.t1.interval = s.t1.interval.max(dt);
    s.observe = Default::default();
    s.observe.dynamics = sampling.cloned();
    s.trajectory = None;
    s.validate()?;
    Ok(s)
}

/// Mean and standard error of the paired differences `values - reference`,
/// relative to the mean of the reference values (NaN when empty).
pub(crate) fn relative_difference(values: &[f64], reference: &[f64]) -> (f64, f64) {
    let d: Vec<f64> = values.iter().zip(reference).map(|(a, b)| a - b).collect();
    let scale = reference.iter().sum::<f64>() / reference.len() as f64;
    crate::stats::mean_se(&d).map_or((f64::NAN, f64::NAN), |m| (m.mean / scale, m.se / scale))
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
        let out = match fresh_out(args.scene.out, "accuracy") {
            Ok(o) => o,
            Err(code) => return code,
        };
        return report_table(
            &out,
            transient::report(&scene, horizon, args.replicas as usize, &out),
            transient::markdown,
        );
    }
    let config = match stationary::Config::new(
        &scene,
        stationary::Request {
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
    let out = match fresh_out(args.scene.out, "accuracy") {
        Ok(o) => o,
        Err(code) => return code,
    };
    report_table(
        &out,
        stationary::report(&scene, &config, &out),
        stationary::markdown,
    )
}
