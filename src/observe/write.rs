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
use crate::io::run_dir::write_npy;
use anyhow::Result;
use std::path::Path;

/// Writes the arrays and plots of `obs` under `dir`.
pub fn write_observables(dir: &Path, obs: &Observables) -> Result<()> {
    if obs.dynamics.is_none() && obs.stress.is_empty() {
        return Ok(());
    }
    let arrays = dir.join("observables");
    let plots = dir.join("plots");
    std::fs::create_dir_all(&arrays)?;
    std::fs::create_dir_all(&plots)?;
    let vector =
        |name: &str, v: &[f64]| write_npy(&arrays.join(format!("{name}.npy")), &[v.len()], v);
    if let Some(c) = &obs.dynamics {
        vector("lag", &c.lag)?;
        vector("msd", &c.msd)?;
        vector("msd_com_removed", &c.msd_com_removed)?;
        vector("overlap", &c.overlap)?;
        vector("overlap_com_removed", &c.overlap_com_removed)?;
        write_npy(&arrays.join("origins.npy"), &[c.origins.len()], &c.origins)?;
        vector("alpha_time", &obs.alpha.0)?;
        vector("alpha", &obs.alpha.1)?;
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
        let flat: Vec<f64> = obs.stress.iter().flatten().copied().collect();
        write_npy(&arrays.join("stress.npy"), &[obs.stress.len(), 4], &flat)?;
        let (lag, c): (Vec<f64>, Vec<f64>) = obs.c_sigma.iter().copied().unzip();
        vector("c_sigma_lag", &lag)?;
        vector("c_sigma", &c)?;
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
