//! Writes the observables of a run: `observables/*.npy` (numpy reads them
//! alone) and `plots/*.png|svg`.
//!
//! Arrays: `lag`, `msd`, `msd_com_removed`, `overlap`, `overlap_com_removed`,
//! `origins` (time origins per lag), `alpha_time`, `alpha` (local exponent of
//! the drift-removed MSD), `stress` (samples x 4: t, xx, xy, yy), `c_sigma_lag`,
//! `c_sigma`. Only the arrays of the observers a scene asked for exist.

use super::Observables;
use crate::io::plot::{write_plot, Plot, Series};
use crate::io::run_dir::write_npy;
use anyhow::Result;
use std::path::Path;

/// `(log10 x, y)` or `(log10 x, log10 y)` of the points with positive
/// coordinates where a log is taken.
pub(crate) fn log10_points(x: &[f64], y: &[f64], log_y: bool) -> Vec<(f64, f64)> {
    x.iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && (!log_y || **b > 0.0))
        .map(|(a, b)| (a.log10(), if log_y { b.log10() } else { *b }))
        .collect()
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
        // Slope-one guide through the first drift-removed point.
        let guide = match (c.lag.first(), c.msd_com_removed.first()) {
            (Some(&t0), Some(&m0)) if t0 > 0.0 && m0 > 0.0 => c
                .lag
                .iter()
                .map(|&t| ((t).log10(), (m0 * t / t0).log10()))
                .collect(),
            _ => Vec::new(),
        };
        write_plot(
            &plots.join("msd"),
            &Plot {
                title: "mean square displacement".into(),
                x_label: "log10 t".into(),
                y_label: "log10 MSD".into(),
                series: vec![
                    Series {
                        label: "drift removed".into(),
                        points: log10_points(&c.lag, &c.msd_com_removed, true),
                        guide: false,
                    },
                    Series {
                        label: "raw".into(),
                        points: log10_points(&c.lag, &c.msd, true),
                        guide: false,
                    },
                    Series {
                        label: "slope 1".into(),
                        points: guide,
                        guide: true,
                    },
                ],
            },
        )?;
        let e = (-1.0f64).exp();
        let x = log10_points(&c.lag, &c.lag, false);
        let line = match (x.first(), x.last()) {
            (Some(a), Some(b)) => vec![(a.0, e), (b.0, e)],
            _ => Vec::new(),
        };
        write_plot(
            &plots.join("overlap"),
            &Plot {
                title: "self-overlap Q(t)".into(),
                x_label: "log10 t".into(),
                y_label: "Q".into(),
                series: vec![
                    Series {
                        label: "drift removed".into(),
                        points: log10_points(&c.lag, &c.overlap_com_removed, false),
                        guide: false,
                    },
                    Series {
                        label: "raw".into(),
                        points: log10_points(&c.lag, &c.overlap, false),
                        guide: false,
                    },
                    Series {
                        label: "1/e".into(),
                        points: line,
                        guide: true,
                    },
                ],
            },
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
