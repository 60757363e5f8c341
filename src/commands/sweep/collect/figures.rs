//! The figures of `sweep collect`: maps over two numeric axes, curve
//! families along the first axis, and the collapse.

use super::collapse::{C2Fit, CollapsePoint};
use super::rows::PointRow;
use crate::io::plot::{
    write_dynamics_plots, write_heatmap, write_heatmaps, write_plot, DynamicsCurve, HeatMap, Plot,
    Series,
};
use anyhow::Result;
use std::path::Path;

/// Indices of the first two axes whose values are all numbers, with more
/// than one value each.
pub(super) fn map_axes(points: &[PointRow]) -> Option<(usize, usize)> {
    let n = points.first()?.numbers.len();
    let numeric: Vec<usize> = (0..n)
        .filter(|&i| {
            points.iter().all(|p| p.numbers[i].is_finite())
                && points.iter().any(|p| p.numbers[i] != points[0].numbers[i])
        })
        .collect();
    Some((*numeric.first()?, *numeric.get(1)?))
}

/// The points grouped by the values of every axis but `skip`, with the
/// group's label (`-key=value...`, empty for one group).
pub(super) fn slices<'a>(
    keys: &[String],
    points: &'a [PointRow],
    skip: &[usize],
) -> Vec<(String, Vec<&'a PointRow>)> {
    let mut out: Vec<(String, Vec<&PointRow>)> = Vec::new();
    for p in points {
        let label: String = keys
            .iter()
            .zip(&p.values)
            .enumerate()
            .filter(|(i, _)| !skip.contains(i))
            .map(|(_, (k, v))| format!("-{}={v}", k.rsplit('.').next().unwrap_or(k)))
            .collect();
        match out.iter_mut().find(|(l, _)| *l == label) {
            Some((_, g)) => g.push(p),
            None => out.push((label, vec![p])),
        }
    }
    out
}

/// The points of each group of the axes other than s0 (axis `s0`), with
/// the group's label, in increasing s0, those whose replicas all resolved
/// tau_alpha only.
pub(super) fn along_s0<'a>(
    keys: &[String],
    points: &'a [PointRow],
    s0: usize,
) -> Vec<(String, Vec<&'a PointRow>)> {
    slices(keys, points, &[s0])
        .into_iter()
        .map(|(label, mut group)| {
            group.retain(|p| p.resolved_tau_alpha().is_some());
            group.sort_by(|a, b| a.numbers[s0].total_cmp(&b.numbers[s0]));
            (label.trim_start_matches('-').to_string(), group)
        })
        .collect()
}

pub(super) fn write_maps(plots: &Path, keys: &[String], points: &[PointRow]) -> Result<()> {
    let Some((ix, iy)) = map_axes(points) else {
        return Ok(());
    };
    let groups = slices(keys, points, &[ix, iy]);
    let (mut tau_maps, mut alpha_maps) = (Vec::new(), Vec::new());
    for (label, group) in &groups {
        let mut xs: Vec<f64> = group.iter().map(|p| p.numbers[ix]).collect();
        let mut ys: Vec<f64> = group.iter().map(|p| p.numbers[iy]).collect();
        for v in [&mut xs, &mut ys] {
            v.sort_by(f64::total_cmp);
            v.dedup();
        }
        let cell = |x: f64, y: f64| {
            group
                .iter()
                .find(|p| p.numbers[ix] == x && p.numbers[iy] == y)
        };
        let mut tau = Vec::new();
        let mut alpha = Vec::new();
        let mut marks = Vec::new();
        let mut aging = Vec::new();
        for &y in &ys {
            for &x in &xs {
                let p = cell(x, y);
                let unresolved = p.is_some_and(|p| p.resolved < p.complete || p.complete == 0);
                let t = p.and_then(|p| {
                    p.tau_alpha
                        .as_ref()
                        .map(|m| m.mean)
                        .or(p.tau_alpha_lower_bound)
                });
                tau.push(t.filter(|t| *t > 0.0).map(f64::log10));
                marks.push(unresolved);
                aging.push(p.is_some_and(|p| p.aging > 0));
                alpha.push(
                    p.filter(|p| p.resolved > 0)
                        .and_then(|p| p.long_time_alpha.as_ref().map(|m| m.mean)),
                );
            }
        }
        // An axis spanning more than a decade of positive values is drawn in
        // log10 (a logspace axis).
        let logged = |v: &mut Vec<f64>, key: &String| {
            let (lo, hi) = (v[0], v[v.len() - 1]);
            if lo > 0.0 && hi / lo > 10.0 {
                v.iter_mut().for_each(|x| *x = x.log10());
                format!("log10 {key}")
            } else {
                key.clone()
            }
        };
        let (xl, yl) = (logged(&mut xs, &keys[ix]), logged(&mut ys, &keys[iy]));
        let tau_map = HeatMap {
            title: format!(
                "log10 tau_alpha{label} (x: not resolved, colour: lower bound; square: ageing)"
            ),
            x_label: xl.clone(),
            y_label: yl.clone(),
            xs: xs.clone(),
            ys: ys.clone(),
            values: tau,
            marks: marks.clone(),
            framed: aging.clone(),
        };
        let alpha_map = HeatMap {
            title: format!(
                "long-time MSD exponent{label} (blank: tau_alpha not resolved; square: ageing)"
            ),
            x_label: xl,
            y_label: yl,
            xs,
            ys,
            values: alpha,
            marks: vec![false; marks.len()],
            framed: aging,
        };
        write_heatmap(&plots.join(format!("tau_alpha_map{label}")), &tau_map)?;
        write_heatmap(&plots.join(format!("alpha_map{label}")), &alpha_map)?;
        tau_maps.push(tau_map);
        alpha_maps.push(alpha_map);
    }
    // The slices side by side (for example the AVM beside the SPV on a
    // model.kind axis), when there are a few.
    if (2..=4).contains(&groups.len()) {
        write_heatmaps(&plots.join("tau_alpha_maps"), &tau_maps)?;
        write_heatmaps(&plots.join("alpha_maps"), &alpha_maps)?;
    }
    Ok(())
}

/// The axes that vary together with the first (zipped with it, as the
/// points of a line in the plane are): those whose value changes exactly
/// when the first axis's does, over every pair of points. The first axis
/// is among them.
pub(super) fn zipped_with_first(points: &[PointRow]) -> Vec<usize> {
    let n = points.first().map_or(0, |p| p.values.len());
    (0..n)
        .filter(|&j| {
            j == 0
                || points.iter().all(|a| {
                    points
                        .iter()
                        .all(|b| (a.values[0] == b.values[0]) == (a.values[j] == b.values[j]))
                })
        })
        .collect()
}

/// Q(t) and MSD families along the first axis (with the axes zipped with
/// it: a family along a line of the plane), one per value of the others.
pub(super) fn write_families(plots: &Path, keys: &[String], points: &[PointRow]) -> Result<()> {
    if keys.is_empty() {
        return Ok(());
    }
    let along = zipped_with_first(points);
    for (label, group) in slices(keys, points, &along) {
        let curves: Vec<DynamicsCurve> = group
            .iter()
            .filter_map(|p| {
                let [lag, q, msd] = p.curves.as_ref()?;
                let at: Vec<String> = along
                    .iter()
                    .map(|&j| format!("{} = {}", keys[j], p.values[j]))
                    .collect();
                Some(DynamicsCurve {
                    label: at.join(", "),
                    lag,
                    msd,
                    overlap: q,
                })
            })
            .collect();
        if curves.is_empty() {
            continue;
        }
        write_dynamics_plots(
            &plots.join(format!("msd_family{label}")),
            &plots.join(format!("overlap_family{label}")),
            [
                &format!("MSD, drift removed{label}"),
                &format!("Q(t), drift removed{label}"),
            ],
            &curves,
            false,
        )?;
    }
    Ok(())
}

/// Long-time alpha against log10 tau_alpha0 for every point whose
/// replicas all resolved tau_alpha and were fitted, one line per group of
/// the axes other than s0 (a model at one v0 or T, along s0), with guides
/// at alpha = 1 and the subdiffusive 0.9: a band of alpha < 1 at finite
/// tau_alpha0 in one model and not the other shows here. For sweeps that
/// `iso_tau.csv` is written for.
pub(super) fn write_alpha_against_tau(
    plots: &Path,
    keys: &[String],
    points: &[PointRow],
) -> Result<()> {
    let Some(s0) = keys.iter().position(|k| k == "model.s0") else {
        return Ok(());
    };
    let mut series: Vec<Series> = Vec::new();
    for (label, group) in along_s0(keys, points, s0) {
        let line: Vec<(f64, f64)> = group
            .iter()
            .filter_map(|p| {
                let alpha = p.long_time_alpha.as_ref()?.mean;
                Some((p.resolved_tau_alpha()?.log10(), alpha))
            })
            .collect();
        if !line.is_empty() {
            series.push(Series {
                label,
                points: line,
                guide: false,
            });
        }
    }
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return Ok(());
    }
    for (alpha, label) in [(1.0, "alpha = 1"), (0.9, "alpha = 0.9")] {
        series.push(Series {
            label: label.into(),
            points: vec![(lo, alpha), (hi, alpha)],
            guide: true,
        });
    }
    write_plot(
        &plots.join("alpha_against_tau_alpha"),
        &Plot {
            title: "long-time MSD exponent against tau_alpha0 (along s0)".into(),
            x_label: "log10 tau_alpha0".into(),
            y_label: "long-time alpha".into(),
            series,
        },
    )
}

pub(super) fn write_collapse(plots: &Path, fits: &[C2Fit], rows: &[CollapsePoint]) -> Result<()> {
    let pooled = fits.last().map_or(f64::NAN, |f| f.c2);
    let mut series: Vec<Series> = Vec::new();
    for f in fits.iter().filter(|f| f.group != "pooled") {
        let mut pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.group == f.group && r.x > 0.0 && r.y > 0.0)
            .map(|r| (r.x.log10(), r.y.log10()))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(Series {
            label: format!("{} (C2 = {:.2})", f.group, f.c2),
            points: pts,
            guide: false,
        });
    }
    let (lo, hi) = rows
        .iter()
        .filter(|r| r.x > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.x), b.max(r.x))
        });
    if lo.is_finite() && pooled.is_finite() {
        let n = 50;
        let curve = (0..=n)
            .map(|i| {
                let x = (lo.ln() + (hi / lo).ln() * f64::from(i) / f64::from(n)).exp();
                (x.log10(), (x / (x + pooled)).log10())
            })
            .collect();
        series.push(Series {
            label: format!("x / (x + C2), C2 = {pooled:.2}"),
            points: curve,
            guide: true,
        });
    }
    write_plot(
        &plots.join("collapse"),
        &Plot {
            title: "tau_alpha / tau_alpha0 against tau_delta / tau_alpha0".into(),
            x_label: "log10 tau_delta / tau_alpha0".into(),
            y_label: "log10 tau_alpha / tau_alpha0".into(),
            series,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(values: &[&str]) -> PointRow {
        PointRow {
            values: values.iter().map(|v| v.to_string()).collect(),
            ..Default::default()
        }
    }

    /// A zipped (s0, v0) line crossed with a model axis: s0 and v0 vary
    /// together, the model does not go with them; a product of axes zips
    /// nothing.
    #[test]
    fn axes_zipped_with_the_first_are_found() {
        let mut line = Vec::new();
        for model in ["avm", "spv"] {
            for (s0, v0) in [("3.8", "0.1"), ("3.9", "0.05"), ("4.0", "0.02")] {
                line.push(point(&[s0, model, v0]));
            }
        }
        assert_eq!(zipped_with_first(&line), vec![0, 2]);
        let mut grid = Vec::new();
        for s0 in ["3.8", "3.9"] {
            for v0 in ["0.1", "0.2"] {
                grid.push(point(&[s0, v0]));
            }
        }
        assert_eq!(zipped_with_first(&grid), vec![0]);
    }
}
