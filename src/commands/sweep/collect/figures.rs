//! The figures of `sweep collect`: maps over two numeric axes, curve
//! families along the first axis, and the collapse.

use super::collapse::{C2Fit, CollapsePoint};
use super::rows::PointRow;
use crate::io::plot::{
    along, axis_name, symbol, write_dynamics_plots, write_heatmap, write_heatmaps, write_plot,
    Axis, DynamicsCurve, DynamicsFigures, HeatMap, Marker, Plot, Series, PALETTE,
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

/// A slice's caption from its label (`-kind=avm-v0=0.1`, the axes' last
/// key parts): the axes' symbols and values (`avm, v₀ = 0.1`); a model's
/// name stands alone.
pub(super) fn caption(keys: &[String], label: &str) -> String {
    label
        .trim_start_matches('-')
        .split('-')
        .filter(|part| !part.is_empty())
        .map(|part| match part.split_once('=') {
            Some((short, value)) => {
                let key = keys
                    .iter()
                    .find(|k| k.rsplit('.').next() == Some(short))
                    .map_or(short, |k| k.as_str());
                if key == "model.kind" {
                    value.to_string()
                } else {
                    format!("{} = {value}", symbol(key))
                }
            }
            None => part.to_string(),
        })
        .collect::<Vec<_>>()
        .join(", ")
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
        let mut starred = Vec::new();
        let mut aging = Vec::new();
        for &y in &ys {
            for &x in &xs {
                let p = cell(x, y);
                // Beyond the run: a complete replica that did not reach
                // tau_alpha (a point not yet run is left blank).
                let unresolved = p.is_some_and(|p| p.complete > 0 && p.resolved < p.complete);
                let t = p.and_then(|p| {
                    p.tau_alpha
                        .as_ref()
                        .map(|m| m.mean)
                        .or(p.tau_alpha_lower_bound)
                });
                tau.push(t.filter(|t| *t > 0.0));
                starred.push(unresolved);
                aging.push(p.is_some_and(|p| p.aging > 0));
                // As the paper leaves them: no exponent where tau_alpha was
                // not resolved.
                alpha.push(
                    p.filter(|p| p.resolved > 0 && !unresolved)
                        .and_then(|p| p.long_time_alpha.as_ref().map(|m| m.mean)),
                );
            }
        }
        // An axis spanning more than a decade of positive values is a log
        // axis (a logspace axis).
        let logged = |v: &[f64]| v[0] > 0.0 && v[v.len() - 1] / v[0] > 10.0;
        let log_axes = [logged(&xs), logged(&ys)];
        let (xl, yl) = (axis_name(&keys[ix]), axis_name(&keys[iy]));
        let at = caption(keys, label);
        let of = if at.is_empty() {
            String::new()
        } else {
            format!(", {at}")
        };
        let tau_map = HeatMap {
            title: format!(
                "relaxation time τ_α{of} (★ beyond the run: colour its lower bound; □ ageing)"
            ),
            x_label: xl.clone(),
            y_label: yl.clone(),
            xs: xs.clone(),
            ys: ys.clone(),
            log_axes,
            values: tau,
            log_values: true,
            bar_label: "τ_α".into(),
            bar_range: None,
            starred,
            framed: aging.clone(),
        };
        let alpha_map = HeatMap {
            title: format!("long-time MSD exponent α{of} (blank: τ_α beyond the run; □ ageing)"),
            x_label: xl,
            y_label: yl,
            xs,
            ys,
            log_axes,
            values: alpha,
            log_values: false,
            bar_label: "α".into(),
            bar_range: None,
            starred: Vec::new(),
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
        // On one colour scale, so that the panels compare.
        for maps in [&mut tau_maps, &mut alpha_maps] {
            let (lo, hi) = maps
                .iter()
                .flat_map(|m| m.values.iter().flatten().copied())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
            if lo.is_finite() && hi > lo {
                maps.iter_mut().for_each(|m| m.bar_range = Some([lo, hi]));
            }
        }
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

/// Q(t), MSD and local-exponent families along the first axis (with the
/// axes zipped with it: a family along a line of the plane), one per value
/// of the others, coloured along the axis (viridis, dark to light), with
/// the replicas' standard errors as bands and tau_alpha marked.
pub(super) fn write_families(plots: &Path, keys: &[String], points: &[PointRow]) -> Result<()> {
    if keys.is_empty() {
        return Ok(());
    }
    let zipped = zipped_with_first(points);
    for (label, group) in slices(keys, points, &zipped) {
        let members: Vec<&PointRow> = group
            .iter()
            .copied()
            .filter(|p| p.curves.is_some())
            .collect();
        let curves: Vec<DynamicsCurve> = members
            .iter()
            .enumerate()
            .filter_map(|(k, p)| {
                let [lag, q, msd] = p.curves.as_ref()?;
                let at: Vec<String> = zipped
                    .iter()
                    .map(|&j| format!("{} = {}", symbol(&keys[j]), p.values[j]))
                    .collect();
                let mut c = DynamicsCurve::new(at.join(", "), lag, msd, q);
                c.se = p
                    .curves_se
                    .as_ref()
                    .map(|[q, m]| [m.as_slice(), q.as_slice()]);
                c.tau_alpha = p.resolved_tau_alpha();
                c.colour = Some(along(k, members.len()));
                Some(c)
            })
            .collect();
        if curves.is_empty() {
            continue;
        }
        let at = caption(keys, &label);
        let of = if at.is_empty() {
            String::new()
        } else {
            format!(", {at}")
        };
        write_dynamics_plots(
            &DynamicsFigures {
                msd: plots.join(format!("msd_family{label}")),
                overlap: plots.join(format!("overlap_family{label}")),
                exponent: Some(plots.join(format!("exponent_family{label}"))),
                titles: [
                    format!("MSD (drift removed){of}"),
                    format!("self-overlap Q(t) (drift removed){of}"),
                    format!("local MSD exponent{of}"),
                ],
                time: "time t".into(),
                slope_one: false,
            },
            &curves,
        )?;
    }
    Ok(())
}

/// The value of the axis whose values are not numbers (the model), or "".
pub(super) fn model_of(keys: &[String], p: &PointRow) -> String {
    (0..keys.len())
        .find(|&i| p.numbers.get(i).is_some_and(|n| n.is_nan()))
        .map_or(String::new(), |i| p.values[i].clone())
}

/// Long-time alpha against tau_alpha0 for every point whose replicas all
/// resolved tau_alpha and were fitted: markers with the replicas' standard
/// errors, one colour per model and one marker shape per value of the
/// other axes (v0 or T), joined along s0, on a log tau axis, with guides at
/// alpha = 1 and the subdiffusive 0.9: a band of alpha < 1 at finite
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
    let mut models: Vec<String> = Vec::new();
    let mut shapes: Vec<String> = Vec::new();
    for (label, group) in along_s0(keys, points, s0) {
        let (line, errors): (Vec<(f64, f64)>, Vec<f64>) = group
            .iter()
            .filter_map(|p| {
                let alpha = p.long_time_alpha.as_ref()?;
                Some(((p.resolved_tau_alpha()?, alpha.mean), alpha.se))
            })
            .unzip();
        let Some(first) = group.first() else { continue };
        if line.is_empty() {
            continue;
        }
        let model = model_of(keys, first);
        let full = caption(keys, &format!("-{label}"));
        let rest: String = full
            .split(", ")
            .filter(|part| *part != model)
            .collect::<Vec<_>>()
            .join(", ");
        let index = |list: &mut Vec<String>, v: &String| match list.iter().position(|m| m == v) {
            Some(k) => k,
            None => {
                list.push(v.clone());
                list.len() - 1
            }
        };
        let (m, k) = (index(&mut models, &model), index(&mut shapes, &rest));
        let mut s = Series::markers(full, line)
            .with_errors(errors)
            .coloured(PALETTE[m % PALETTE.len()]);
        s.marker = Marker::ALL[k % Marker::ALL.len()];
        series.push(s);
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
    for (alpha, label) in [(1.0, "α = 1 (diffusive)"), (0.9, "α = 0.9")] {
        series.insert(0, Series::guide(label, vec![(lo, alpha), (hi, alpha)]));
    }
    // The y range holds the data with their errors and both guides.
    let (y_lo, y_hi) = series
        .iter()
        .flat_map(|s| {
            s.points.iter().enumerate().flat_map(|(i, p)| {
                let e = s.errors.get(i).copied().unwrap_or(0.0);
                [p.1 - e, p.1 + e]
            })
        })
        .fold((0.85f64, 1.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let pad = 0.05 * (y_hi - y_lo);
    write_plot(
        &plots.join("alpha_against_tau_alpha"),
        &Plot {
            title: "long-time MSD exponent against relaxation time (points along s₀)".into(),
            x: Axis::log("relaxation time τ_α0"),
            y: Axis::linear("long-time MSD exponent α").fixed(y_lo - pad, y_hi + pad),
            series,
        },
    )
}

/// The collapse: tau_alpha / tau_alpha0 against tau_delta / tau_alpha0 on
/// log axes, one colour per group along its other axes (s0), markers with
/// standard errors, and the pooled ansatz x / (x + C2) as a dashed line.
pub(super) fn write_collapse(plots: &Path, fits: &[C2Fit], rows: &[CollapsePoint]) -> Result<()> {
    let pooled = fits.last().map_or(f64::NAN, |f| f.c2);
    let groups: Vec<&C2Fit> = fits.iter().filter(|f| f.group != "pooled").collect();
    let mut series: Vec<Series> = Vec::new();
    for (k, f) in groups.iter().enumerate() {
        let mut pts: Vec<&CollapsePoint> = rows
            .iter()
            .filter(|r| r.group == f.group && r.x > 0.0 && r.y > 0.0)
            .collect();
        pts.sort_by(|a, b| a.x.total_cmp(&b.x));
        series.push(
            Series::markers(
                format!("{} (C₂ = {:.2})", f.group, f.c2),
                pts.iter().map(|r| (r.x, r.y)).collect(),
            )
            .with_errors(pts.iter().map(|r| r.y_se).collect())
            .coloured(along(k, groups.len())),
        );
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
                (x, x / (x + pooled))
            })
            .collect();
        series.insert(
            0,
            Series::guide(format!("x / (x + C₂), C₂ = {pooled:.2} (pooled)"), curve),
        );
    }
    write_plot(
        &plots.join("collapse"),
        &Plot {
            title: "relaxation time with cycling, rescaled by the bare one".into(),
            x: Axis::log("τ_δ / τ_α0"),
            y: Axis::log("τ_α / τ_α0"),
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
