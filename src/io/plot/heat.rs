//! Maps over two parameters: one rectangle per grid cell in viridis,
//! starred or framed where the caller says, and a colour bar with ticks
//! beside the map (logarithmic for quantities such as tau_alpha).

use super::axis::Scale;
use super::{chart, titled, HeatMap};
use crate::io::colours::viridis;
use crate::stats::trimmed;
use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;

/// Pixels the colour bar takes right of a map.
pub(super) const BAR: u32 = 130;

/// Cell edges of a grid of centres: midpoints (geometric on a log axis),
/// and half a spacing beyond the ends (a spacing of 1, or a factor of 2 on
/// a log axis, for a single value).
fn edges(c: &[f64], log: bool) -> Vec<f64> {
    let to = |v: f64| if log { v.log10() } else { v };
    let from = |v: f64| if log { 10f64.powf(v) } else { v };
    let c: Vec<f64> = c.iter().map(|&v| to(v)).collect();
    let n = c.len();
    let mut e = Vec::with_capacity(n + 1);
    if n == 1 {
        let half = if log { 0.15 } else { 0.5 };
        e.extend([c[0] - half, c[0] + half]);
    } else {
        e.push(c[0] - 0.5 * (c[1] - c[0]));
        e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    }
    e.into_iter().map(from).collect()
}

/// The colour bar's scale: the values' range (a log scale when the map
/// says so and every value is positive).
fn bar_scale(map: &HeatMap) -> Scale {
    if let Some([lo, hi]) = map.bar_range.filter(|[lo, hi]| hi > lo) {
        let log = map.log_values && lo > 0.0;
        return Scale { lo, hi, log };
    }
    let values = map.values.iter().flatten().copied();
    let log = map.log_values && values.clone().all(|v| v > 0.0);
    // No padding on a colour bar: its ends are the extreme values (a
    // single value gets the padded span around it).
    let (lo, hi) = values
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo.is_finite() && hi > lo {
        Scale { lo, hi, log }
    } else {
        Scale::spanning(values, log, None)
    }
}

/// A map's axis: its scale, ticked at the grid's own values (every k-th
/// when there are many), labelled as written.
struct Grid {
    scale: Scale,
    at: Vec<f64>,
}

impl Ranged for Grid {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.scale.map(v, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        let every = self.at.len().div_ceil(hint.max_num_points().max(1)).max(1);
        self.at.iter().copied().step_by(every).collect()
    }

    fn range(&self) -> Range<f64> {
        self.scale.range()
    }
}

impl ValueFormatter<f64> for Grid {
    fn format_ext(&self, v: &f64) -> String {
        trimmed(*v, 6)
    }
}

/// A five-pointed star of outer radius `r` pixels (the paper's mark of a
/// relaxation time beyond the runs), as offsets from its centre.
fn star(r: f64) -> Vec<(i32, i32)> {
    (0..10)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 5.0;
            let rad = if k % 2 == 0 { r } else { 0.42 * r };
            (
                (rad * a.cos()).round() as i32,
                (-rad * a.sin()).round() as i32,
            )
        })
        .collect()
}

pub(super) fn draw_heat<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &HeatMap,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", map.title);
    if map.xs.is_empty() || map.ys.is_empty() {
        return Ok(());
    }
    let area = titled(root, &map.title)?;
    let (w, _) = area.dim_in_pixel();
    let (left, right) = area.split_horizontally(w.saturating_sub(BAR));
    let (ex, ey) = (
        edges(&map.xs, map.log_axes[0]),
        edges(&map.ys, map.log_axes[1]),
    );
    let grid = |e: &[f64], at: &[f64], log: bool| Grid {
        scale: Scale {
            lo: e[0],
            hi: e[e.len() - 1],
            log,
        },
        at: at.to_vec(),
    };
    let mut chart = chart(
        &left,
        [&map.x_label, &map.y_label],
        grid(&ex, &map.xs, map.log_axes[0]),
        grid(&ey, &map.ys, map.log_axes[1]),
    )?;
    let bar = bar_scale(map);
    let nx = map.xs.len();
    for (k, v) in map.values.iter().enumerate() {
        let (i, j) = (k % nx, k / nx);
        if j + 1 >= ey.len() {
            break;
        }
        let colour = v.map_or(WHITE, |v| viridis(bar.fraction(v)));
        let rect = [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])];
        chart
            .draw_series([Rectangle::new(rect, colour.filled())])
            .map_err(err)?;
        // Marks sit at the grid point (the tick), inside its cell.
        let centre = (map.xs[i], map.ys[j]);
        // Marks in pixels: a fraction of the smaller side of the cell.
        let (p0, p1) = (
            chart.backend_coord(&(ex[i], ey[j])),
            chart.backend_coord(&(ex[i + 1], ey[j + 1])),
        );
        let side = f64::from((p1.0 - p0.0).abs().min((p1.1 - p0.1).abs()));
        if map.framed.get(k).copied().unwrap_or(false) {
            let h = (0.36 * side).round() as i32;
            chart
                .draw_series([EmptyElement::at(centre)
                    + Rectangle::new([(-h, -h), (h, h)], BLACK.stroke_width(2))])
                .map_err(err)?;
        }
        if map.starred.get(k).copied().unwrap_or(false) {
            let r = (0.22 * side).clamp(4.0, 12.0);
            chart
                .draw_series([EmptyElement::at(centre) + Polygon::new(star(r), BLACK.filled())])
                .map_err(err)?;
        }
    }
    draw_bar(&right, &map.bar_label, bar)
}

/// The colour bar in `area` (beside a [`chart`] of the same height, its
/// ends level with the chart's): viridis from the bar's low end to its
/// high end, ticked on the right, labelled with what the colours are.
pub(super) fn draw_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    label: &str,
    bar: Scale,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("colour bar {label}: {e}");
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_left(4)
        .x_label_area_size(48)
        .right_y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, bar)
        .map_err(err)?;
    let rows = 200;
    chart
        .draw_series((0..rows).map(|k| {
            let (f0, f1) = (k as f64 / rows as f64, (k + 1) as f64 / rows as f64);
            Rectangle::new(
                [(0.0, bar.at(f0)), (1.0, bar.at(f1))],
                viridis(0.5 * (f0 + f1)).filled(),
            )
        }))
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    chart
        .draw_series([Rectangle::new(
            [(0.0, bar.lo), (1.0, bar.hi)],
            BLACK.stroke_width(1),
        )])
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_meet_halfway_between_centres_in_the_axis_own_scale() {
        assert_eq!(edges(&[1.0, 2.0, 4.0], false), vec![0.5, 1.5, 3.0, 5.0]);
        let log = edges(&[1.0, 100.0], true);
        let want = [0.1, 10.0, 1000.0];
        assert!(
            log.iter()
                .zip(want)
                .all(|(a, b)| (a / b - 1.0).abs() < 1e-12),
            "{log:?}"
        );
        assert_eq!(edges(&[3.0], false), vec![2.5, 3.5]);
    }

    #[test]
    fn a_colour_bar_spans_exactly_the_values_and_is_log_only_for_positive_ones() {
        let map = |values: Vec<Option<f64>>| HeatMap {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            xs: vec![1.0, 2.0],
            ys: vec![1.0],
            log_axes: [false, false],
            values,
            log_values: true,
            bar_label: String::new(),
            bar_range: None,
            starred: vec![],
            framed: vec![],
        };
        let s = bar_scale(&map(vec![Some(10.0), Some(1000.0)]));
        assert_eq!((s.lo, s.hi, s.log), (10.0, 1000.0, true));
        let s = bar_scale(&map(vec![Some(-1.0), None]));
        assert!(!s.log && s.lo < -1.0, "{s:?}");
    }
}
