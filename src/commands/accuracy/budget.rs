//! The error budget (`tissue accuracy --target 5%`): the cheapest step,
//! duration and replica count whose total relative error reaches the
//! target, per quantity.
//!
//! For each ladder point (integrator, dt) the bias is taken at one standard
//! error above its measured magnitude, `b = |bias| + se`; points with
//! `b >= target` are out. The statistical error then allowed is
//! `s = sqrt(target^2 - b^2)` (the two add in quadrature). A run of
//! duration `d` has the relative sd `a d^p` of [`super::statistics`]
//! (measured at the scene's step, assumed the same at the others), so `R`
//! replicas need `R >= (a d^p / s)^2`, and at least `--min-replicas`. The
//! cost of a replica is its steps (relaxation, equilibration, `d`) times
//! the cells times the point's measured seconds per cell-step on one
//! thread; the budget searches `d` from the shortest duration that defines
//! the quantity up to four times the longest measured one (no further:
//! the fit is not trusted far outside its data) and keeps the cheapest.
//! The wall time assumes the replicas run side by side, one per core.
//!
//! When the weak-error horizon is too short to define tau_alpha or D (the
//! usual case: the reference runs eight times the scene's steps), their
//! biases are taken from the MSD's at the largest lag: `D` has the MSD's
//! relative bias, and tau_alpha `-bias / alpha` with `alpha` the MSD's
//! local exponent there (a time shift that keeps Q's crossing of 1/e in
//! place). The budget says which source it used.

use super::config::Config;
use super::stationary::Weak;
use super::statistics::Statistics;
use crate::scene::Integrator;
use crate::scene::Scene;
use serde::Serialize;

/// The largest replica count the budget proposes.
const MAX_REPLICAS: usize = 1000;
/// How far past the longest measured duration the budget extrapolates.
const EXTRAPOLATION: f64 = 4.0;

/// The cheapest run for one quantity.
#[derive(Clone, Debug, Serialize)]
pub struct Choice {
    /// Integrator.
    pub integrator: Integrator,
    /// Step.
    pub dt: f64,
    /// Relative bias used (one standard error above the measured magnitude).
    pub bias: f64,
    /// Where the bias comes from.
    pub bias_source: String,
    /// Duration after equilibration.
    pub duration: f64,
    /// Replicas.
    pub replicas: usize,
    /// Predicted relative standard error of the mean over the replicas.
    pub standard_error: f64,
    /// CPU time (s) on this machine, one thread per replica.
    pub cpu_seconds: f64,
    /// Wall time (s) with the replicas side by side on this machine's cores.
    pub wall_seconds: f64,
}

/// The budget of one quantity.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// Quantity.
    pub quantity: String,
    /// The cheapest run, if any reaches the target.
    pub choice: Option<Choice>,
    /// Why none does.
    pub note: Option<String>,
}

/// The whole budget.
#[derive(Clone, Debug, Serialize)]
pub struct Budget {
    /// Target relative error.
    pub target: f64,
    /// Fewest replicas proposed.
    pub min_replicas: usize,
    /// Cores the wall times assume.
    pub cores: usize,
    /// One plan per quantity with a fitted statistical error.
    pub plans: Vec<Plan>,
}

/// The relative bias of `quantity` at `point` of `weak`, and its source.
fn bias(weak: &Weak, config: &Config, point: usize, quantity: &str) -> Option<(f64, String)> {
    let errors = &weak.points[point].errors;
    let find = |name: &str| errors.iter().find(|e| e.quantity == name);
    if let Some(e) = find(quantity) {
        if let Some(v) = e.relative {
            return Some((v.abs() + e.se.unwrap_or(0.0), "measured".into()));
        }
    }
    if quantity != "tau_alpha" && quantity != "D" {
        return None;
    }
    // Proxy from the MSD at the largest lag.
    let mut lags = config.lags.clone();
    lags.sort_by(f64::total_cmp);
    let (&last, &before) = (lags.last()?, lags.get(lags.len().checked_sub(2)?)?);
    let e = find(&format!("MSD({last})"))?;
    let b = e.relative?.abs() + e.se.unwrap_or(0.0);
    if quantity == "D" {
        return Some((b, format!("MSD({last})")));
    }
    let msd = |l: f64| {
        weak.reference
            .iter()
            .find(|q| q.0 == format!("MSD({l})"))
            .and_then(|q| q.1)
    };
    let alpha = (msd(last)? / msd(before)?).ln() / (last / before).ln();
    (alpha > 0.0).then(|| (b / alpha, format!("MSD({last}) / alpha = {alpha:.2}")))
}

/// The cheapest run per quantity for `target`.
pub fn plan(
    scene: &Scene,
    config: &Config,
    target: f64,
    weak: &Weak,
    stats: &Statistics,
) -> Budget {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let n = scene.model.n_cells as f64;
    let longest = config.durations.last().copied().unwrap_or(0.0);
    let mut names: Vec<&str> = Vec::new();
    for r in &stats.rows {
        if !names.contains(&r.quantity.as_str()) {
            names.push(&r.quantity);
        }
    }
    let plans = names
        .into_iter()
        .map(|name| {
            let Some(fit) = stats.scaling.iter().find(|f| f.quantity == name) else {
                return Plan {
                    quantity: name.into(),
                    choice: None,
                    note: Some(format!(
                        "no measured duration defines it on every replica with a spread \
                         (longest {}): measure longer --durations",
                        super::forks::time(longest)
                    )),
                };
            };
            let mut best: Option<Choice> = None;
            for (j, p) in weak.points.iter().enumerate() {
                if p.failed.is_some() || !p.seconds_per_cell_step.is_finite() {
                    continue;
                }
                let Some((b, source)) = bias(weak, config, j, &fit.quantity) else {
                    continue;
                };
                if b >= target {
                    continue;
                }
                let allowed = (target * target - b * b).sqrt();
                let shortest = fit.durations[0];
                let steps = 200;
                for i in 0..=steps {
                    let d = shortest
                        * (EXTRAPOLATION * longest / shortest).powf(i as f64 / steps as f64);
                    let need = (fit.relative_sd(d) / allowed).powi(2).ceil() as usize;
                    let replicas = need.max(config.min_replicas);
                    if replicas > MAX_REPLICAS {
                        continue;
                    }
                    let time = scene.run.relax + config.equilibrate + d;
                    let one = time / p.dt * n * p.seconds_per_cell_step;
                    let cpu = one * replicas as f64;
                    if best.as_ref().is_none_or(|c| cpu < c.cpu_seconds) {
                        best = Some(Choice {
                            integrator: p.integrator,
                            dt: p.dt,
                            bias: b,
                            bias_source: source.clone(),
                            duration: d,
                            replicas,
                            standard_error: fit.relative_sd(d) / (replicas as f64).sqrt(),
                            cpu_seconds: cpu,
                            wall_seconds: one * replicas.div_ceil(cores) as f64,
                        });
                    }
                }
            }
            let note = best.is_none().then(|| {
                format!(
                    "no ladder point has a bias below the target, or the target needs more than \
                     {MAX_REPLICAS} replicas within {EXTRAPOLATION} times the longest duration"
                )
            });
            Plan {
                quantity: fit.quantity.clone(),
                choice: best,
                note,
            }
        })
        .collect();
    Budget {
        target,
        min_replicas: config.min_replicas,
        cores,
        plans,
    }
}

/// Seconds as a short human duration.
fn human(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s => format!("{:.1} h", s / 3600.0),
    }
}

/// The budget as Markdown.
pub fn markdown(b: &Budget) -> String {
    let mut t = format!(
        "\nbudget for a relative error of {:.1}% (bias + statistical error in quadrature, at \
         least {} replicas, durations from the shortest that defines the quantity to {} times \
         the longest measured, wall time with {} cores)\n\n\
         | quantity | integrator | dt | bias (source) | duration | replicas | standard error | CPU | wall |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        100.0 * b.target,
        b.min_replicas,
        EXTRAPOLATION,
        b.cores
    );
    for p in &b.plans {
        match &p.choice {
            Some(c) => t.push_str(&format!(
                "| {} | {} | {:.5} | {:.2}% ({}) | {:.0} | {} | {:.2}% | {} | {} |\n",
                p.quantity,
                c.integrator,
                c.dt,
                100.0 * c.bias,
                c.bias_source,
                c.duration,
                c.replicas,
                100.0 * c.standard_error,
                human(c.cpu_seconds),
                human(c.wall_seconds)
            )),
            None => t.push_str(&format!(
                "| {} | {} | | | | | | | |\n",
                p.quantity,
                p.note.as_deref().unwrap_or("")
            )),
        }
    }
    t
}
