//! Writes the observables of a run: `observables/*.npy` (numpy reads them
//! alone) and `plots/*.png|svg`.
//!
//! Arrays: `lag`, `msd`, `msd_com_removed`, `overlap`, `overlap_com_removed`,
//! `origins` (time origins per lag), `alpha_time`, `alpha` (local exponent of
//! the drift-removed MSD), `stress` (samples x 4: t, xx, xy, yy), `c_sigma_lag`,
//! `c_sigma`. Only the arrays of the observers a scene asked for exist.

use super::Observables;
use crate::io::plot::{
    write_dynamics_plots, write_plot, Axis, DynamicsCurve, DynamicsFigures, Plot, Series,
};
use crate::io::run_dir::{NamedArray, Values};
use anyhow::Result;
use std::path::Path;

/// The arrays of `obs` (the list in the module's header), as
/// `observables/` holds them: only those of the observers a scene asked
/// for.
pub fn observable_arrays(obs: &Observables) -> Vec<NamedArray> {
    let mut arrays = Vec::new();
    if let Some(c) = &obs.dynamics {
        arrays.extend([
            NamedArray::vector("lag", &c.lag),
            NamedArray::vector("msd", &c.msd),
            NamedArray::vector("msd_com_removed", &c.msd_com_removed),
            NamedArray::vector("overlap", &c.overlap),
            NamedArray::vector("overlap_com_removed", &c.overlap_com_removed),
            NamedArray::indices("origins", &c.origins),
            NamedArray::vector("alpha_time", &obs.alpha.0),
            NamedArray::vector("alpha", &obs.alpha.1),
        ]);
    }
    if !obs.stress.is_empty() {
        let (lag, c): (Vec<f64>, Vec<f64>) = obs.c_sigma.iter().copied().unzip();
        arrays.extend([
            NamedArray {
                name: "stress",
                shape: vec![obs.stress.len(), 4],
                values: Values::F64(obs.stress.iter().flatten().copied().collect()),
            },
            NamedArray::vector("c_sigma_lag", &lag),
            NamedArray::vector("c_sigma", &c),
        ]);
    }
    arrays
}

/// Writes the arrays and plots of `obs` under `dir`.
pub fn write_observables(dir: &Path, obs: &Observables) -> Result<()> {
    if obs.dynamics.is_none() && obs.stress.is_empty() {
        return Ok(());
    }
    let arrays = dir.join("observables");
    let plots = dir.join("plots");
    std::fs::create_dir_all(&arrays)?;
    std::fs::create_dir_all(&plots)?;
    for a in observable_arrays(obs) {
        a.write(&arrays)?;
    }
    if let Some(c) = &obs.dynamics {
        // The raw curve faint beneath the drift-removed headline.
        let mut raw = DynamicsCurve::new("raw", &c.lag, &c.msd, &c.overlap);
        raw.faint = true;
        let mut headline = DynamicsCurve::new(
            "drift removed",
            &c.lag,
            &c.msd_com_removed,
            &c.overlap_com_removed,
        );
        headline.tau_alpha = obs.summary.tau_alpha.flatten();
        write_dynamics_plots(
            &DynamicsFigures {
                msd: plots.join("msd"),
                overlap: plots.join("overlap"),
                exponent: None,
                titles: [
                    "mean square displacement".into(),
                    "self-overlap Q(t)".into(),
                    String::new(),
                ],
                time: "time t".into(),
                slope_one: true,
            },
            &[raw, headline],
        )?;
    }
    if !obs.stress.is_empty() {
        let points: Vec<(f64, f64)> = obs.c_sigma.iter().copied().filter(|p| p.0 > 0.0).collect();
        write_plot(
            &plots.join("c_sigma"),
            &Plot {
                title: "shear-stress autocorrelation".into(),
                x: Axis::log("time t"),
                y: Axis::linear("C_σ(t) = ⟨σ_xy(t₀ + t) σ_xy(t₀)⟩ / ⟨σ_xy²⟩"),
                series: vec![Series::line("C_σ(t)", points)],
            },
        )?;
    }
    Ok(())
}
