//! Writes the observables of a run: `observables/*.npy` (numpy reads them
//! alone) and `plots/*.png|svg`.
//!
//! Arrays: `lag`, `msd`, `msd_com_removed`, `overlap`, `overlap_com_removed`,
//! `origins` (time origins per lag), `alpha_time`, `alpha` (local exponent of
//! the drift-removed MSD), `stress` (samples x 4: t, xx, xy, yy), `c_sigma_lag`,
//! `c_sigma`. Only the arrays of the observers a scene asked for exist.

use super::Observables;
use crate::io::plot::{
    log10_points, write_dynamics_plots, write_plot, DynamicsCurve, Plot, Series,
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
        write_dynamics_plots(
            &plots.join("msd"),
            &plots.join("overlap"),
            ["mean square displacement", "self-overlap Q(t)"],
            &[
                DynamicsCurve {
                    label: "drift removed".into(),
                    lag: &c.lag,
                    msd: &c.msd_com_removed,
                    overlap: &c.overlap_com_removed,
                },
                DynamicsCurve {
                    label: "raw".into(),
                    lag: &c.lag,
                    msd: &c.msd,
                    overlap: &c.overlap,
                },
            ],
            true,
        )?;
    }
    if !obs.stress.is_empty() {
        let (lag, c): (Vec<f64>, Vec<f64>) = obs.c_sigma.iter().copied().unzip();
        write_plot(
            &plots.join("c_sigma"),
            &Plot {
                title: "shear-stress autocorrelation".into(),
                x_label: "log10 t".into(),
                y_label: "C_sigma".into(),
                series: vec![Series {
                    label: "C_sigma(t)".into(),
                    points: log10_points(&lag, &c, false),
                    guide: false,
                }],
            },
        )?;
    }
    Ok(())
}
