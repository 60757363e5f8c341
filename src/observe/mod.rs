//! The observation layer, shared by every model: it sees cell centres,
//! stable tags and, where a model defines it, the tissue stress, through the
//! [`Tissue`] trait only.
//!
//! Observers are built only for what the scene's `[observe]` table asks for:
//! without `[observe.dynamics]` no centre is computed for observation,
//! without `[observe.stress]` no stress is computed.

pub mod analysis;
pub mod correlator;
pub mod dynamics;
pub mod stationarity;
pub mod unwrap;
pub mod write;

use crate::scene::{DynamicsSection, Scene, StressSection};
use crate::stats::local_exponent;
use crate::trigger::Trigger;
use analysis::{brownian_tau_d, diffusion, tau_alpha, Diffusion};
use correlator::Correlator;
use dynamics::{DynamicsAccumulator, DynamicsCurves};
use serde::Serialize;
use tissue_models::{Tissue, Vec2};
use unwrap::TrackedCells;

#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct DynamicsObserver {
    trigger: Trigger,
    config: DynamicsSection,
    tracked: TrackedCells,
    accumulator: DynamicsAccumulator,
    /// Shape energy per cell at each sample, for the stationarity test
    /// (absent from checkpoints of older versions).
    #[serde(default)]
    energy: Vec<f64>,
}

#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct StressObserver {
    trigger: Trigger,
    /// `(t, sigma_xx, sigma_xy, sigma_yy)` per sample.
    series: Vec<[f64; 4]>,
    correlator: Correlator,
}

/// The observers a scene asked for.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct Observers {
    dt: f64,
    dynamics: Option<DynamicsObserver>,
    stress: Option<StressObserver>,
    /// Scratch for the centres of one sample.
    #[serde(skip)]
    centres: Vec<Vec2>,
}

/// Everything measured, ready to be written.
#[derive(Default)]
pub struct Observables {
    /// MSD and Q curves, when asked for.
    pub dynamics: Option<DynamicsCurves>,
    /// Local exponent of the drift-removed MSD: `(times, alpha)`.
    pub alpha: (Vec<f64>, Vec<f64>),
    /// Stress samples `(t, xx, xy, yy)`.
    pub stress: Vec<[f64; 4]>,
    /// Normalised `C_sigma(t)` as `(lag, value)`.
    pub c_sigma: Vec<(f64, f64)>,
    /// The scalars for `summary.json`.
    pub summary: ObservablesSummary,
}

/// Scalar observables in `summary.json`. Headline values are measured with
/// the centre-of-mass drift removed (`headline`); `_raw` ones without.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ObservablesSummary {
    /// `"com_removed"`: which displacements the headline values use.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub headline: Option<&'static str>,
    /// tau_alpha (drift removed); null when Q never crossed 1/e.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_alpha: Option<Option<f64>>,
    /// tau_alpha of the raw displacements.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_alpha_raw: Option<Option<f64>>,
    /// Why tau_alpha is null, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_alpha_note: Option<String>,
    /// Diffusive tail of the drift-removed MSD.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusion_fit: Option<Diffusion>,
    /// Why there is no `diffusion_fit`, when there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusion_fit_note: Option<String>,
    /// Diffusive tail of the raw MSD.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffusion_fit_raw: Option<Diffusion>,
    /// `tau_alpha * D` (drift removed), beside `brownian_tau_alpha_d`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_alpha_d: Option<f64>,
    /// `-b^2 / (4 ln(1 - 1/e))`, the Brownian value (0.13626 for b = 0.5).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub brownian_tau_alpha_d: Option<f64>,
    /// Mean of sigma_xy over the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_stress_xy: Option<f64>,
    /// Stress samples taken.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stress_samples: Option<usize>,
    /// Whether the run was stationary (see [`stationarity`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stationarity: Option<stationarity::Stationarity>,
}

impl Observers {
    /// The observers `scene` asks for (possibly none).
    pub fn new(scene: &Scene) -> Self {
        let dt = scene.run.dt;
        let dynamics = scene.observe.dynamics.as_ref().map(|d| {
            let every_steps = scene.interval_steps(d.every);
            let interval = every_steps as f64 * dt;
            let total_samples = scene.steps() / every_steps;
            DynamicsObserver {
                trigger: Trigger::Steps(every_steps),
                config: d.clone(),
                tracked: tracked_cells(scene),
                accumulator: accumulator_for(d, interval, total_samples),
                energy: Vec::with_capacity(total_samples as usize + 1),
            }
        });
        let stress = scene.observe.stress.as_ref().map(|s: &StressSection| {
            let every_steps = scene.interval_steps(s.every);
            StressObserver {
                trigger: Trigger::Steps(every_steps),
                series: Vec::new(),
                correlator: Correlator::new(s.p as usize, s.m as usize, every_steps as f64 * dt),
            }
        });
        Self {
            dt,
            dynamics,
            stress,
            centres: Vec::new(),
        }
    }

    /// Whether any observer is active.
    pub fn any(&self) -> bool {
        self.dynamics.is_some() || self.stress.is_some()
    }

    /// Samples the model after `step` (0: the state the run starts from)
    /// for every observer whose interval divides `step`.
    pub fn sample(&mut self, step: u64, model: &dyn Tissue) -> Result<(), String> {
        if let Some(d) = self.dynamics.as_mut() {
            if d.trigger.fires(step) {
                model.cell_centres(&mut self.centres);
                d.tracked.sample(
                    model.periodic_box(),
                    model.cell_tags(),
                    &self.centres,
                    &mut d.accumulator,
                )?;
                d.energy
                    .push(model.shape_energy() / model.n_cells().max(1) as f64);
            }
        }
        if let Some(s) = self.stress.as_mut() {
            if s.trigger.fires(step) {
                if let Some(sigma) = model.stress() {
                    s.series
                        .push([step as f64 * self.dt, sigma[0], sigma[1], sigma[2]]);
                    s.correlator.add(sigma[1]);
                }
            }
        }
        Ok(())
    }

    /// What was measured, with its scalars.
    pub fn finish(&self) -> Observables {
        let mut out = Observables::default();
        if let Some(d) = &self.dynamics {
            summarise_dynamics(d.accumulator.curves(), &d.config, &mut out);
            // A series resumed from an older checkpoint lacks its start.
            let energy =
                (d.energy.len() as u64 == d.accumulator.samples()).then_some(d.energy.as_slice());
            out.summary.stationarity = stationarity_of(&d.accumulator, energy, &out.summary);
        }
        if let Some(st) = &self.stress {
            out.c_sigma = st.correlator.normalised();
            out.stress = st.series.clone();
            out.summary.stress_samples = Some(st.series.len());
            if !st.series.is_empty() {
                out.summary.mean_stress_xy =
                    Some(st.series.iter().map(|s| s[2]).sum::<f64>() / st.series.len() as f64);
            }
        }
        out
    }
}

/// The cells `scene`'s dynamics observables follow: every cell, or the
/// tracers when it has `[cycling]`.
pub fn tracked_cells(scene: &Scene) -> TrackedCells {
    TrackedCells::new(
        scene.cycling.as_ref().map(|c| {
            crate::tracers::tracer_tags(scene.seed, scene.model.n_cells, c.tracer_fraction)
        }),
    )
}

/// Fills `out` with the curves `c` and their scalars (tau_alpha, alpha(t),
/// the diffusive fit), raw and drift-removed.
pub fn summarise_dynamics(c: DynamicsCurves, config: &DynamicsSection, out: &mut Observables) {
    let tau = tau_alpha(&c.lag, &c.overlap_com_removed);
    let tau_raw = tau_alpha(&c.lag, &c.overlap);
    let fit = diffusion(&c.lag, &c.msd_com_removed, &c.origins, config.min_origins);
    let fit_raw = diffusion(&c.lag, &c.msd, &c.origins, config.min_origins);
    let s = &mut out.summary;
    s.headline = Some("com_removed");
    s.tau_alpha = Some(tau);
    s.tau_alpha_raw = Some(tau_raw);
    if tau.is_none() {
        let last = c.overlap_com_removed.last().copied().unwrap_or(f64::NAN);
        s.tau_alpha_note = Some(match tau_alpha_bound(&c) {
            None => {
                "Q(t) is below 1/e at the first lag: sample more often (observe.dynamics.every)"
                    .into()
            }
            Some(bound) => format!(
                "not reached: Q(t) = {last:.3} > 1/e at the largest lag {}; run longer",
                crate::stats::plain(bound)
            ),
        });
    }
    s.tau_alpha_d = match (tau, &fit) {
        (Some(t), Some(f)) => Some(t * f.diffusion),
        _ => None,
    };
    s.brownian_tau_alpha_d = Some(brownian_tau_d(config.overlap_b));
    if fit.is_none() {
        s.diffusion_fit_note =
            Some(format!(
            "not fitted: the fit needs 3 lags with MSD > 0 from a tenth of the largest lag with \
             at least observe.dynamics.min_origins = {} time origins up to it ({} lags here); \
             run longer or lower observe.dynamics.min_origins",
            config.min_origins,
            c.origins.iter().filter(|&&o| o >= config.min_origins).count()
        ));
    }
    s.diffusion_fit = fit;
    s.diffusion_fit_raw = fit_raw;
    out.alpha = local_exponent(&c.lag, &c.msd_com_removed);
    out.dynamics = Some(c);
}

/// The stationarity block of a run whose dynamics `accumulator` and energy
/// per cell at each sample (`energy`, when sampled) are given, its other
/// scalars `summary` already filled (tau_alpha); None when the accumulator
/// kept no two-time values (a checkpoint of an older version).
pub fn stationarity_of(
    accumulator: &DynamicsAccumulator,
    energy: Option<&[f64]>,
    summary: &ObservablesSummary,
) -> Option<stationarity::Stationarity> {
    let interval = accumulator.interval();
    let two_time = stationarity::two_time(accumulator.two_time()?, interval);
    let duration = accumulator.samples().saturating_sub(1) as f64 * interval;
    let trend = energy.and_then(|e| stationarity::energy_trend(e, interval));
    let tau = summary.tau_alpha.flatten();
    Some(stationarity::assess(trend, two_time, tau, duration))
}

/// When tau_alpha (drift removed) is not reached because Q(t) stays above
/// 1/e: the largest lag, below which tau_alpha cannot lie. None when it was
/// reached, or when Q(t) is below 1/e from the first lag on (tau_alpha is
/// then below the first lag, not above the last).
pub fn tau_alpha_bound(c: &DynamicsCurves) -> Option<f64> {
    if tau_alpha(&c.lag, &c.overlap_com_removed).is_some()
        || c.overlap_com_removed
            .first()
            .is_some_and(|&q| q < (-1.0f64).exp())
    {
        return None;
    }
    Some(c.lag.last().copied().unwrap_or(0.0))
}

/// The accumulator `config` asks for, for samples `interval` apart of which
/// there will be `total_samples` (the default largest lag is half of them).
pub fn accumulator_for(
    config: &DynamicsSection,
    interval: f64,
    total_samples: u64,
) -> DynamicsAccumulator {
    let max_lag = if config.max_lag > 0.0 {
        (config.max_lag / interval).round() as u64
    } else {
        total_samples / 2
    };
    let origin_every = ((config.origin_every / interval).round() as u64).max(1);
    DynamicsAccumulator::new(
        interval,
        max_lag,
        config.lags_per_decade,
        origin_every,
        config.overlap_b,
    )
    .with_two_time(total_samples)
}
