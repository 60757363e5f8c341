//! The stationary report's settings: what the user asked for
//! ([`Request`], unchecked) and the checked [`Config`], every time rounded
//! to whole sample intervals, with the ladder of steps the weak errors
//! compare.

use crate::scene::{DynamicsSection, Integrator, Scene};
use serde::Serialize;

/// Ratios of the ladder's steps to the reference step: dt / 4, dt / 2, dt,
/// 2 dt for the scene's dt.
pub const LADDER: [u64; 4] = [2, 4, 8, 16];
/// The reference step is the scene's `dt` divided by this.
pub const REFINE: u64 = 8;

/// What the user asked for (command-line values, unchecked).
pub struct Request {
    /// Horizon of the weak errors (time units).
    pub horizon: f64,
    /// Replicas.
    pub replicas: usize,
    /// Time at the scene's own drive before the forks.
    pub equilibrate: f64,
    /// Lags of the MSD and Q (empty: the defaults).
    pub lags: Vec<f64>,
    /// Integrators of the ladder (empty: both).
    pub integrators: Vec<Integrator>,
    /// Durations of the statistical errors (empty: none).
    pub durations: Vec<f64>,
    /// Measure the weak errors.
    pub weak: bool,
    /// Target relative error of the budget.
    pub target: Option<f64>,
    /// Fewest replicas the budget recommends.
    pub min_replicas: usize,
}

/// The checked settings, every time rounded to whole sample intervals.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    /// Horizon of the weak errors (0 when they are skipped).
    pub horizon: f64,
    /// Replicas.
    pub replicas: usize,
    /// Equilibration after relaxation.
    pub equilibrate: f64,
    /// Lags of the MSD and Q.
    pub lags: Vec<f64>,
    /// Integrators of the ladder.
    pub integrators: Vec<Integrator>,
    /// Durations of the statistical errors, increasing.
    pub durations: Vec<f64>,
    /// Target relative error of the budget.
    pub target: Option<f64>,
    /// Fewest replicas the budget recommends.
    pub min_replicas: usize,
    /// Reference step (Heun).
    pub dt_ref: f64,
    /// The observers of the weak-error forks (largest lag: half the horizon).
    pub weak_sampling: DynamicsSection,
    /// The observers of the statistics runs (the scene's largest lag, or
    /// half the shortest duration).
    pub statistics_sampling: DynamicsSection,
}

/// `value` rounded to the nearest positive multiple of `unit`.
fn whole(value: f64, unit: f64) -> f64 {
    (value / unit).round().max(1.0) * unit
}

impl Config {
    /// Checks `r` against `scene`: names the option, its value and what is
    /// allowed.
    pub fn new(scene: &Scene, r: Request) -> Result<Self, String> {
        let finite_positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{name} {v} is not allowed: must be a finite number > 0"
                ))
            }
        };
        if r.weak {
            finite_positive("--horizon", r.horizon)?;
        }
        if !(r.equilibrate.is_finite() && r.equilibrate >= 0.0) {
            return Err(format!(
                "--equilibrate {} is not allowed: must be a finite number >= 0",
                r.equilibrate
            ));
        }
        for &d in &r.durations {
            finite_positive("--durations", d)?;
        }
        for &l in &r.lags {
            finite_positive("--lags", l)?;
        }
        if !r.weak && r.durations.is_empty() {
            return Err("--skip-weak leaves nothing to do: give --durations".into());
        }
        if r.target.is_some() && (r.durations.is_empty() || !r.weak) {
            return Err(
                "--target needs both parts of the report: --durations, and no --skip-weak".into(),
            );
        }
        let dt_ref = scene.run.dt / REFINE as f64;
        let coarsest = dt_ref * LADDER[LADDER.len() - 1] as f64;
        let mut sampling = match &scene.observe.dynamics {
            Some(d) => d.clone(),
            None => toml::from_str::<DynamicsSection>("").map_err(|e| e.to_string())?,
        };
        sampling.every = (sampling.every / coarsest - 1e-9).ceil().max(1.0) * coarsest;
        let every = sampling.every;
        let horizon = if r.weak { whole(r.horizon, every) } else { 0.0 };
        let mut durations: Vec<f64> = r.durations.iter().map(|&d| whole(d, every)).collect();
        durations.sort_by(f64::total_cmp);
        durations.dedup();
        let lags = if r.lags.is_empty() {
            let base = if r.weak { horizon } else { durations[0] };
            let mut l: Vec<f64> = [200.0, 40.0, 10.0, 4.0]
                .iter()
                .map(|f| whole(base / f, every))
                .collect();
            l.dedup();
            l
        } else {
            r.lags.clone()
        };
        if let Some(&l) = lags.iter().find(|&&l| l < every * (1.0 - 1e-9)) {
            return Err(format!(
                "--lags {l} is not allowed: the lags must be at least the sample interval \
                 {every} (observe.dynamics.every, rounded up to whole steps of 2 dt)"
            ));
        }
        let mut weak_sampling = sampling.clone();
        weak_sampling.max_lag = horizon / 2.0;
        let mut statistics_sampling = sampling;
        if statistics_sampling.max_lag <= 0.0 {
            statistics_sampling.max_lag = durations.first().map_or(0.0, |d| d / 2.0);
        }
        let largest = lags.iter().copied().fold(0.0, f64::max);
        if r.weak && largest > weak_sampling.max_lag {
            return Err(format!(
                "--lags {largest} is not allowed: the lags must be at most half the horizon ({})",
                weak_sampling.max_lag
            ));
        }
        if let Some(&d) = durations.first() {
            let max_lag = statistics_sampling.max_lag;
            if d <= max_lag {
                return Err(format!(
                    "--durations {d} is not allowed: every duration must exceed the largest lag \
                     {max_lag} (observe.dynamics.max_lag, or half the shortest duration)"
                ));
            }
            if largest > max_lag {
                return Err(format!(
                    "--lags {largest} is not allowed: the lags must be at most the statistics' \
                     largest lag {max_lag}"
                ));
            }
        }
        let mut integrators = if r.integrators.is_empty() {
            Integrator::ALL.to_vec()
        } else {
            r.integrators
        };
        integrators.dedup();
        Ok(Self {
            horizon,
            replicas: r.replicas.max(1),
            equilibrate: if r.equilibrate > 0.0 {
                whole(r.equilibrate, every)
            } else {
                0.0
            },
            lags,
            integrators,
            durations,
            target: r.target,
            min_replicas: r.min_replicas.max(1),
            dt_ref,
            weak_sampling,
            statistics_sampling,
        })
    }
}
