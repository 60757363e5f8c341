//! The arrays and plots of one event kind's field (`KIND/` of the output).

use super::field::FieldReport;
use crate::cycling::SingleKind;
use crate::io::plot::{write_arrows, write_plot, ArrowPlot, Axis, Plot, Series};
use crate::io::run_dir::{create_run_dir, write_npy};
use anyhow::{Context, Result};
use std::path::Path;

/// Writes `f` into the fresh directory `dir`: its arrays, the map of the
/// mean field and the radial profiles.
pub fn write_field(dir: &Path, kind: SingleKind, f: &FieldReport) -> Result<()> {
    create_run_dir(dir)?;
    write_arrays(dir, f)?;
    write_map(dir, kind, f)?;
    write_profiles(dir, kind, f)
}

/// The `.npy` arrays of `f`: bins, profiles and the Cartesian map.
fn write_arrays(dir: &Path, f: &FieldReport) -> Result<()> {
    let (nr, nt) = (f.radial_bins, f.angle_bins);
    let flat: Vec<f64> = f.mean.iter().flat_map(|m| m.iter().copied()).collect();
    write_npy(&dir.join("r.npy"), &[nr], &f.r)?;
    write_npy(&dir.join("count.npy"), &[nr, nt], &f.count)?;
    write_npy(&dir.join("u.npy"), &[nr, nt, 2], &flat)?;
    write_npy(&dir.join("w2.npy"), &[nr, nt], &f.w2)?;
    write_npy(&dir.join("u_abs.npy"), &[nr], &f.u_abs)?;
    write_npy(&dir.join("u_radial.npy"), &[nr], &f.u_radial)?;
    write_npy(&dir.join("w2_r.npy"), &[nr], &f.w2_r)?;
    write_npy(&dir.join("du2.npy"), &[nr], &f.du2)?;
    let side = f.map_x.len();
    let map_flat: Vec<f64> = f.map_mean.iter().flat_map(|m| m.iter().copied()).collect();
    write_npy(&dir.join("map_x.npy"), &[side], &f.map_x)?;
    write_npy(&dir.join("map_count.npy"), &[side, side], &f.map_count)?;
    write_npy(&dir.join("map_u.npy"), &[side, side, 2], &map_flat)
}

/// The mean field on the Cartesian map as arrows (`map_u`), the longest
/// arrow 0.9 of a map cell.
fn write_map(dir: &Path, kind: SingleKind, f: &FieldReport) -> Result<()> {
    let side = f.map_x.len();
    let spacing = f.map_spacing;
    let longest = f
        .map_mean
        .iter()
        .map(|m| m[0].hypot(m[1]))
        .filter(|l| l.is_finite())
        .fold(0.0, f64::max);
    let scale = if longest > 0.0 {
        0.9 * spacing / longest
    } else {
        0.0
    };
    let shown: Vec<usize> = (0..side * side)
        .filter(|&m| f.map_mean[m][0].is_finite())
        .collect();
    let arrows = shown
        .iter()
        .map(|&m| {
            let u = f.map_mean[m];
            [
                f.map_x[m % side],
                f.map_x[m / side],
                scale * u[0],
                scale * u[1],
            ]
        })
        .collect();
    let lengths = shown
        .iter()
        .map(|&m| f.map_mean[m][0].hypot(f.map_mean[m][1]))
        .collect();
    let frame = match kind {
        SingleKind::Mitosis => "division line along x",
        SingleKind::Apoptosis => "lab frame",
    };
    write_arrows(
        &dir.join("map_u"),
        &ArrowPlot {
            title: format!("{}: mean displacement u ({frame})", kind.name()),
            x_label: "x (from the event)".into(),
            y_label: "y (from the event)".into(),
            arrows,
            bar_label: "mean displacement |u|".into(),
            lengths,
            half: 0.5 * side as f64 * spacing,
        },
    )
    .context("plot map_u")
}

/// The radial profiles: `|u|(r)` on log axes with a 1/r guide (`u_abs`),
/// and `du^2(r)` (`du2`).
fn write_profiles(dir: &Path, kind: SingleKind, f: &FieldReport) -> Result<()> {
    let points: Vec<(f64, f64)> =
        f.r.iter()
            .zip(&f.u_abs)
            .filter(|(r, u)| **r > 0.0 && u.is_finite() && **u > 0.0)
            .map(|(&r, &u)| (r, u))
            .collect();
    let mut series = Vec::new();
    if let (Some(&(r0, u0)), Some(&r1)) = (points.first(), f.r.last()) {
        series.push(Series::guide("∝ 1/r", vec![(r0, u0), (r1, u0 * r0 / r1)]));
    }
    series.push(Series::markers("|u|(r)", points));
    write_plot(
        &dir.join("u_abs"),
        &Plot {
            title: format!("{}: mean displacement", kind.name()),
            x: Axis::log("distance from the event r"),
            y: Axis::log("mean displacement |u|(r)"),
            series,
        },
    )
    .context("plot u_abs")?;
    let du2 =
        f.r.iter()
            .zip(&f.du2)
            .filter(|(_, y)| y.is_finite())
            .map(|(&r, &y)| (r, y))
            .collect();
    write_plot(
        &dir.join("du2"),
        &Plot {
            title: format!("{}: fluctuating displacement", kind.name()),
            x: Axis::linear("distance from the event r"),
            y: Axis::linear("δu²(r) = w²(r) − w²(far)"),
            series: vec![Series::markers("δu²(r)", du2)],
        },
    )
    .context("plot du2")?;
    Ok(())
}
