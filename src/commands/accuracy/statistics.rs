//! Statistical error against run duration (`tissue accuracy --durations`).
//!
//! Each equilibrated replica runs on at the scene's own integrator and step
//! for the longest duration; its observers report at every requested
//! duration, so the estimate "after d time units" is exactly what a run of
//! length d gives (time origins in `[0, d - lag]`). The estimator is the
//! spread over independent replicas: the sample standard deviation of a
//! quantity over replicas at each duration is the error of one run of that
//! length, and `R` replicas have `sd / sqrt(R)`. Replicas rather than blocks
//! of one long run, because tau_alpha and D are nonlinear functionals of
//! the whole Q(t) and MSD curves: a block must itself be longer than the
//! largest lag to define them, and consecutive blocks share their
//! boundaries' configurations. The relative standard deviation against
//! duration is fitted as `a d^p` on the durations where every replica
//! defines the quantity (p = -1/2 for independent windows; measured, not
//! assumed, unless a single duration qualifies).

use super::config::Config;
use super::forks::{across_replicas, fork_scene, quantities, run_fork, time, Named};
use crate::scene::Scene;
use crate::simulation::State;
use crate::stats::{linear_fit, mean_se};
use anyhow::{anyhow, Result};
use serde::Serialize;

/// One quantity at one duration.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Quantity.
    pub quantity: String,
    /// Duration after equilibration.
    pub duration: f64,
    /// Replicas that define it.
    pub defined: usize,
    /// Mean over those replicas.
    pub mean: Option<f64>,
    /// Standard deviation over replicas (one run's error).
    pub sd: Option<f64>,
    /// `sd / |mean|`.
    pub relative_sd: Option<f64>,
}

/// The fitted scaling of one quantity's relative sd.
#[derive(Clone, Debug, Serialize)]
pub struct Scaling {
    /// Quantity.
    pub quantity: String,
    /// `p` of `a d^p`.
    pub exponent: f64,
    /// Its standard error, from the sampling error of a standard deviation
    /// over `R` replicas, `var(ln sd) = 1 / (2 (R - 1))` (the durations are
    /// prefixes of the same runs, so their errors are correlated and this
    /// is indicative); `None` when assumed.
    pub exponent_se: Option<f64>,
    /// `a`.
    pub prefactor: f64,
    /// Durations the fit used.
    pub durations: Vec<f64>,
    /// `p` was assumed (-1/2), not fitted: a single duration qualified.
    pub assumed: bool,
}

impl Scaling {
    /// The predicted relative sd of one run of duration `d`.
    pub fn relative_sd(&self, d: f64) -> f64 {
        self.prefactor * d.powf(self.exponent)
    }
}

/// The statistical errors.
#[derive(Clone, Debug, Serialize)]
pub struct Statistics {
    /// Replicas.
    pub replicas: usize,
    /// Seconds per cell-step of replica 0's run on one thread.
    pub seconds_per_cell_step: f64,
    /// One row per quantity and duration.
    pub rows: Vec<Row>,
    /// One fit per quantity that has one.
    pub scaling: Vec<Scaling>,
}

/// Runs the replicas of `starts` on for the longest duration.
pub fn measure(scene: &Scene, config: &Config, starts: &[State]) -> Result<Statistics> {
    let t0 = config.equilibrate;
    let longest = *config
        .durations
        .last()
        .ok_or_else(|| anyhow!("no durations"))?;
    let sc = fork_scene(
        scene,
        scene.run.integrator,
        scene.run.dt,
        scene.run.noise_substeps,
        t0 + longest,
        Some(&config.statistics_sampling),
    )?;
    let bar = super::super::count_bar(starts.len() as u64, "replicas");
    let runs = across_replicas(starts.len(), 1, &bar, |r, _| {
        run_fork(&sc, &starts[r], t0, &config.durations)
    })?;
    bar.finish_and_clear();
    let runs: Vec<_> = runs.into_iter().flatten().collect::<Result<_>>()?;
    let cost = runs[0].seconds / runs[0].cell_steps.max(1.0);
    let named: Vec<Vec<Named>> = runs
        .iter()
        .map(|r| {
            r.observations
                .iter()
                .map(|o| quantities(o, &config.lags))
                .collect()
        })
        .collect();
    let mut rows = Vec::new();
    let mut scaling = Vec::new();
    for q in 0..named[0][0].len() {
        let name = named[0][0][q].0.clone();
        let mut fit = (Vec::new(), Vec::new());
        for (k, &d) in config.durations.iter().enumerate() {
            let values: Vec<f64> = named.iter().filter_map(|r| r[k][q].1).collect();
            let m = mean_se(&values);
            let sd = m
                .as_ref()
                .filter(|m| m.n > 1)
                .map(|m| m.se * (m.n as f64).sqrt());
            let relative_sd = match (&m, sd) {
                (Some(m), Some(s)) if m.mean != 0.0 => Some(s / m.mean.abs()),
                _ => None,
            };
            if values.len() == runs.len() {
                if let Some(r) = relative_sd.filter(|r| *r > 0.0) {
                    fit.0.push(d);
                    fit.1.push(r);
                }
            }
            rows.push(Row {
                quantity: name.clone(),
                duration: d,
                defined: values.len(),
                mean: m.map(|m| m.mean),
                sd,
                relative_sd,
            });
        }
        if let Some(s) = fit_scaling(&name, &fit.0, &fit.1, runs.len()) {
            scaling.push(s);
        }
    }
    Ok(Statistics {
        replicas: runs.len(),
        seconds_per_cell_step: cost,
        rows,
        scaling,
    })
}

/// `a d^p` through the points `(d, rsd)`; p = -1/2 through a single point.
/// `replicas` is the number of runs each sd comes from.
fn fit_scaling(name: &str, d: &[f64], rsd: &[f64], replicas: usize) -> Option<Scaling> {
    let (exponent, exponent_se, prefactor, assumed) = match d.len() {
        0 => return None,
        1 => (-0.5, None, rsd[0] * d[0].sqrt(), true),
        _ => {
            let ld: Vec<f64> = d.iter().map(|v| v.ln()).collect();
            let lr: Vec<f64> = rsd.iter().map(|v| v.ln()).collect();
            let (p, c) = linear_fit(&ld, &lr)?;
            let mean = ld.iter().sum::<f64>() / ld.len() as f64;
            let spread: f64 = ld.iter().map(|x| (x - mean).powi(2)).sum();
            let var = 1.0 / (2.0 * (replicas.max(2) - 1) as f64);
            (p, Some((var / spread).sqrt()), c.exp(), false)
        }
    };
    Some(Scaling {
        quantity: name.into(),
        exponent,
        exponent_se,
        prefactor,
        durations: d.to_vec(),
        assumed,
    })
}

/// The statistics as Markdown.
pub fn markdown(s: &Statistics) -> String {
    let mut t = format!(
        "\nstatistical error of one run against its duration, over {} replicas at the scene's \
         step ({:.3} us per cell-step, one thread): mean, sd over replicas (one run's error), \
         sd / mean\n\n| quantity | duration | replicas defining it | mean | sd | sd / mean |\n\
         | --- | --- | --- | --- | --- | --- |\n",
        s.replicas,
        1e6 * s.seconds_per_cell_step
    );
    let num = |v: Option<f64>| v.map_or("n/a".into(), |v| format!("{v:.4e}"));
    for r in &s.rows {
        t.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.quantity,
            time(r.duration),
            r.defined,
            num(r.mean),
            num(r.sd),
            r.relative_sd
                .map_or("n/a".into(), |v| format!("{:.2}%", 100.0 * v))
        ));
    }
    t.push_str("\nscaling of sd / mean with duration d: a d^p\n\n| quantity | p | a | durations |\n| --- | --- | --- | --- |\n");
    for f in &s.scaling {
        t.push_str(&format!(
            "| {} | {:.3}{} | {:.4e} | {} |\n",
            f.quantity,
            f.exponent,
            match f.exponent_se {
                Some(se) => format!(" +- {se:.2}"),
                None => " (assumed)".into(),
            },
            f.prefactor,
            f.durations
                .iter()
                .map(|&d| time(d))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scaling_of_an_exact_power_law() {
        let d = [100.0, 400.0, 1600.0];
        let r: Vec<f64> = d.iter().map(|d: &f64| 2.0 * d.powf(-0.5)).collect();
        let s = fit_scaling("x", &d, &r, 8).unwrap();
        assert!((s.exponent + 0.5).abs() < 1e-12 && (s.prefactor - 2.0).abs() < 1e-9);
        assert!((s.relative_sd(900.0) - 2.0 / 30.0).abs() < 1e-12);
        let one = fit_scaling("x", &d[..1], &r[..1], 8).unwrap();
        assert!(one.assumed && (one.relative_sd(400.0) - r[1]).abs() < 1e-12);
    }
}
