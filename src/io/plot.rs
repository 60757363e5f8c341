//! PNG and SVG line plots of the observables, with plotters and an embedded
//! DejaVu Sans font (no system font or graphics library is needed).
//!
//! Axes marked "log10" are plotted in log10 coordinates, which keeps one
//! simple coordinate system for every plot.

use crate::io::clip::clip_segment;
use crate::io::picture::{draw_panels, panels_size, Picture};
use anyhow::{anyhow, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use tissue_models::Vec2;

/// One curve: legend label and points.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points `(x, y)` in plot coordinates.
    pub points: Vec<(f64, f64)>,
    /// Dashed guide lines are drawn thin and grey.
    pub guide: bool,
}

/// A plot: title, axis labels and curves.
pub struct Plot {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
}

/// `(log10 x, y)` or `(log10 x, log10 y)` of the points with positive
/// coordinates where a log is taken.
pub fn log10_points(x: &[f64], y: &[f64], log_y: bool) -> Vec<(f64, f64)> {
    x.iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && (!log_y || **b > 0.0))
        .map(|(a, b)| (a.log10(), if log_y { b.log10() } else { *b }))
        .collect()
}

/// One curve of a pair of MSD and Q(t) figures, on its lags.
pub struct DynamicsCurve<'a> {
    /// Legend entry.
    pub label: String,
    /// Lags.
    pub lag: &'a [f64],
    /// MSD at the lags.
    pub msd: &'a [f64],
    /// Q at the lags.
    pub overlap: &'a [f64],
}

/// The MSD figure (log-log) as `msd_stem` and the Q(t) figure (log t) as
/// `overlap_stem` of `curves`, with `titles` [MSD, Q]; with `guides`, a
/// slope-one line through the first curve's first point and the 1/e line
/// across its lags. Every run, replica set, comparison and sweep family
/// draws its dynamics through this one function.
pub fn write_dynamics_plots(
    msd_stem: &Path,
    overlap_stem: &Path,
    titles: [&str; 2],
    curves: &[DynamicsCurve],
    guides: bool,
) -> Result<()> {
    let series = |log: bool| -> Vec<Series> {
        curves
            .iter()
            .map(|c| Series {
                label: c.label.clone(),
                points: log10_points(c.lag, if log { c.msd } else { c.overlap }, log),
                guide: false,
            })
            .collect()
    };
    let (mut msd, mut overlap) = (series(true), series(false));
    if let (true, Some(c)) = (guides, curves.first()) {
        // Slope-one guide through the first point.
        let slope_one = match (c.lag.first(), c.msd.first()) {
            (Some(&t0), Some(&m0)) if t0 > 0.0 && m0 > 0.0 => c
                .lag
                .iter()
                .map(|&t| (t.log10(), (m0 * t / t0).log10()))
                .collect(),
            _ => Vec::new(),
        };
        msd.push(Series {
            label: "slope 1".into(),
            points: slope_one,
            guide: true,
        });
        let e = (-1.0f64).exp();
        let x = log10_points(c.lag, c.lag, false);
        let line = match (x.first(), x.last()) {
            (Some(a), Some(b)) => vec![(a.0, e), (b.0, e)],
            _ => Vec::new(),
        };
        overlap.push(Series {
            label: "1/e".into(),
            points: line,
            guide: true,
        });
    }
    write_plot(
        msd_stem,
        &Plot {
            title: titles[0].into(),
            x_label: "log10 t".into(),
            y_label: "log10 MSD".into(),
            series: msd,
        },
    )?;
    write_plot(
        overlap_stem,
        &Plot {
            title: titles[1].into(),
            x_label: "log10 t".into(),
            y_label: "Q".into(),
            series: overlap,
        },
    )
}

/// An arrow map: title, axis labels, arrows `(x, y, dx, dy)` centred at
/// `(x, y)` in plot coordinates (drawn as given: the caller scales them),
/// and the square region shown, `[-half, half]^2`.
pub struct ArrowPlot {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Arrows.
    pub arrows: Vec<[f64; 4]>,
    /// Half the side of the square shown.
    pub half: f64,
}

/// A map of values over a grid of two parameters: cell `(i, j)` is
/// `values[j * xs.len() + i]` at `(xs[i], ys[j])`, drawn in a colour from
/// blue (smallest) to yellow (largest), white when `None`, crossed when
/// `marks` says so and framed when `framed` does.
pub struct HeatMap {
    /// Title (say what the colours and crosses mean).
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Grid values along x, increasing.
    pub xs: Vec<f64>,
    /// Grid values along y, increasing.
    pub ys: Vec<f64>,
    /// Row-major values (rows are y).
    pub values: Vec<Option<f64>>,
    /// Cells to cross.
    pub marks: Vec<bool>,
    /// Cells to frame (a black square inside the cell).
    pub framed: Vec<bool>,
}

/// What one figure file shows.
enum Figure<'a> {
    Lines(&'a Plot),
    Arrows(&'a ArrowPlot),
    Heat(&'a HeatMap),
    /// Heat maps side by side, one panel each.
    Panels(&'a [HeatMap]),
    /// Tissue pictures side by side.
    Pictures(&'a [Picture<'a>]),
}

impl Figure<'_> {
    fn title(&self) -> &str {
        match self {
            Figure::Lines(p) => &p.title,
            Figure::Arrows(p) => &p.title,
            Figure::Heat(p) => &p.title,
            Figure::Panels(p) => p.first().map_or("", |m| m.title.as_str()),
            Figure::Pictures(p) => p.first().map_or("", |m| m.title.as_str()),
        }
    }

    /// Pixel size: 800 x 560, wider for panels.
    fn size(&self) -> (u32, u32) {
        match self {
            Figure::Panels(p) => (640 * p.len().max(1) as u32, 560),
            Figure::Pictures(p) => panels_size(p),
            _ => (800, 560),
        }
    }
}

/// Writes `stem.png` and `stem.svg`.
pub fn write_plot(stem: &Path, plot: &Plot) -> Result<()> {
    write_figure(stem, &Figure::Lines(plot))
}

/// Writes the arrow map as `stem.png` and `stem.svg`.
pub fn write_arrows(stem: &Path, plot: &ArrowPlot) -> Result<()> {
    write_figure(stem, &Figure::Arrows(plot))
}

/// Writes the heat map as `stem.png` and `stem.svg`.
pub fn write_heatmap(stem: &Path, map: &HeatMap) -> Result<()> {
    write_figure(stem, &Figure::Heat(map))
}

/// Writes heat maps side by side (one panel each, in order) as `stem.png`
/// and `stem.svg`.
pub fn write_heatmaps(stem: &Path, maps: &[HeatMap]) -> Result<()> {
    write_figure(stem, &Figure::Panels(maps))
}

/// Writes tissue pictures side by side (one is a snapshot) as `stem.png`
/// and `stem.svg`.
pub fn write_pictures(stem: &Path, pictures: &[Picture]) -> Result<()> {
    write_figure(stem, &Figure::Pictures(pictures))
}

fn write_figure(stem: &Path, figure: &Figure) -> Result<()> {
    crate::io::font::register_font();
    // Names are `stem` plus an extension, never a replaced one (a stem may
    // hold a dot: `msd_family-v0=0.02`). Temporary names keep the
    // extension: the bitmap encoder picks the format from it.
    let name = stem
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().to_string());
    let with = |ext: &str| stem.with_file_name(format!("{name}.{ext}"));
    let (png, svg) = (with("png"), with("svg"));
    let (png_partial, svg_partial) = (with("partial.png"), with("partial.svg"));
    {
        let root = BitMapBackend::new(&png_partial, figure.size()).into_drawing_area();
        draw(&root, figure)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    {
        let root = SVGBackend::new(&svg_partial, figure.size()).into_drawing_area();
        draw(&root, figure)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    std::fs::rename(&png_partial, &png)?;
    std::fs::rename(&svg_partial, &svg)?;
    Ok(())
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", figure.title());
    root.fill(&WHITE).map_err(err)?;
    let plot = match figure {
        Figure::Lines(plot) => plot,
        Figure::Arrows(map) => return draw_arrows(root, map),
        Figure::Heat(map) => return draw_heat(root, map),
        Figure::Pictures(pictures) => return draw_panels(root, pictures),
        Figure::Panels(maps) => {
            for (area, map) in root.split_evenly((1, maps.len().max(1))).iter().zip(*maps) {
                draw_heat(area, map)?;
            }
            return Ok(());
        }
    };
    let data = plot
        .series
        .iter()
        .filter(|s| !s.guide)
        .flat_map(|s| s.points.iter());
    let (x0, x1) = range(data.clone().map(|p| p.0));
    let (y0, y1) = range(data.map(|p| p.1));
    let (corner, y1) = legend_place(&plot.series, [x0, x1], [y0, y1]);
    let mut chart = axes(
        root,
        plot.title.as_str(),
        [&plot.x_label, &plot.y_label],
        x0..x1,
        y0..y1,
    )?;
    let colours = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    for (k, s) in plot.series.iter().enumerate() {
        let style = if s.guide {
            ShapeStyle::from(&RGBColor(140, 140, 140)).stroke_width(1)
        } else {
            ShapeStyle::from(&colours[k % colours.len()]).stroke_width(2)
        };
        let inside = s
            .points
            .iter()
            .copied()
            .filter(|&(x, y)| x >= x0 && x <= x1 && y >= y0 && y <= y1);
        chart
            .draw_series(LineSeries::new(inside, style))
            .map_err(err)?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
    }
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Where the legend of a line plot goes: the first corner (upper right,
/// upper left, lower right, lower left) whose legend box no curve crosses;
/// when every corner is crossed, the upper right with the y range raised so
/// that the band the legend takes holds no data. Returns the corner and the
/// (possibly raised) top of the y range. The legend's size is estimated
/// from the labels in the plot's pixels (about 712 x 460 for 800 x 560:
/// 8 px per character at 15 px, 20 px per row).
fn legend_place(series: &[Series], x: [f64; 2], y: [f64; 2]) -> (SeriesLabelPosition, f64) {
    let chars = series
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(0);
    let w = ((8 * chars + 50) as f64 / 712.0).min(0.9);
    let h = ((20 * series.len() + 20) as f64 / 460.0).min(0.9);
    // Corner boxes in coordinates scaled to [0, 1]^2.
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            [1.0 - w, 1.0 - h, 1.0, 1.0],
        ),
        (SeriesLabelPosition::UpperLeft, [0.0, 1.0 - h, w, 1.0]),
        (SeriesLabelPosition::LowerRight, [1.0 - w, 0.0, 1.0, h]),
        (SeriesLabelPosition::LowerLeft, [0.0, 0.0, w, h]),
    ];
    let scale = |p: &(f64, f64)| ((p.0 - x[0]) / (x[1] - x[0]), (p.1 - y[0]) / (y[1] - y[0]));
    let crossed = |b: [f64; 4]| {
        series.iter().any(|s| {
            let pts: Vec<(f64, f64)> = s.points.iter().map(scale).collect();
            pts.iter().any(|p| inside(*p, b))
                || pts.windows(2).any(|w| segment_meets_box(w[0], w[1], b))
        })
    };
    for (corner, b) in corners {
        if !crossed(b) {
            return (corner, y[1]);
        }
    }
    // Raise the top so that the data end below the band of height h.
    (
        SeriesLabelPosition::UpperRight,
        y[1] + (y[1] - y[0]) * h / (1.0 - h),
    )
}

fn inside((px, py): (f64, f64), [x0, y0, x1, y1]: [f64; 4]) -> bool {
    px >= x0 && px <= x1 && py >= y0 && py <= y1
}

/// True when the segment from `a` to `b` meets the box `[x0, y0, x1, y1]`.
fn segment_meets_box(a: (f64, f64), b: (f64, f64), rect: [f64; 4]) -> bool {
    clip_segment([Vec2::new(a.0, a.1), Vec2::new(b.0, b.1)], rect).is_some()
}

/// The titled, labelled axes every figure draws on.
fn axes<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    [x_label, y_label]: [&String; 2],
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {title}: {e}");
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// Arrows coloured from blue (shortest) to red (longest), each with a head
/// of a quarter of its length.
fn draw_arrows<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, map: &ArrowPlot) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", map.title);
    let h = map.half;
    let mut chart = axes(
        root,
        map.title.as_str(),
        [&map.x_label, &map.y_label],
        -h..h,
        -h..h,
    )?;
    let length = |a: &[f64; 4]| a[2].hypot(a[3]);
    let longest = map.arrows.iter().map(length).fold(0.0, f64::max);
    for a in &map.arrows {
        let f = if longest > 0.0 {
            length(a) / longest
        } else {
            0.0
        };
        let colour = RGBColor((255.0 * f) as u8, 0, (255.0 * (1.0 - f)) as u8);
        let style = ShapeStyle::from(&colour).stroke_width(2);
        let (tail, tip) = (
            (a[0] - 0.5 * a[2], a[1] - 0.5 * a[3]),
            (a[0] + 0.5 * a[2], a[1] + 0.5 * a[3]),
        );
        // Head: the shaft turned by +-150 degrees, a quarter as long.
        let (c, s) = (0.25 * (-0.866), 0.25 * 0.5);
        let barb = |sign: f64| {
            (
                tip.0 + c * a[2] - sign * s * a[3],
                tip.1 + sign * s * a[2] + c * a[3],
            )
        };
        chart
            .draw_series([
                PathElement::new(vec![tail, tip], style),
                PathElement::new(vec![barb(1.0), tip, barb(-1.0)], style),
            ])
            .map_err(err)?;
    }
    Ok(())
}

/// Cell edges of a grid of centres: midpoints, and half a spacing beyond
/// the ends (a spacing of 1 for a single value).
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    let mut e = vec![c[0] - 0.5 * (c[1] - c[0])];
    e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

/// The heat map: one rectangle per cell, its value's colour, a cross on
/// marked cells, and the range of the values in the x label.
fn draw_heat<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, map: &HeatMap) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", map.title);
    let (ex, ey) = (edges(&map.xs), edges(&map.ys));
    let (lo, hi) = map
        .values
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let x_label = if lo.is_finite() {
        format!("{}   (colour: {lo:.3} blue to {hi:.3} yellow)", map.x_label)
    } else {
        map.x_label.clone()
    };
    let mut chart = axes(
        root,
        map.title.as_str(),
        [&x_label, &map.y_label],
        ex[0]..ex[ex.len() - 1],
        ey[0]..ey[ey.len() - 1],
    )?;
    let nx = map.xs.len();
    for (k, v) in map.values.iter().enumerate() {
        let (i, j) = (k % nx, k / nx);
        let f = v.map(|v| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 });
        let colour = f.map_or(WHITE, |f| {
            RGBColor(
                (40.0 + 215.0 * f) as u8,
                (40.0 + 190.0 * f) as u8,
                (160.0 * (1.0 - f)) as u8,
            )
        });
        let rect = [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])];
        chart
            .draw_series([Rectangle::new(rect, colour.filled())])
            .map_err(err)?;
        let (cx, cy) = (0.5 * (ex[i] + ex[i + 1]), 0.5 * (ey[j] + ey[j + 1]));
        let style = ShapeStyle::from(&BLACK).stroke_width(2);
        if map.framed.get(k).copied().unwrap_or(false) {
            let (hx, hy) = (0.35 * (ex[i + 1] - ex[i]), 0.35 * (ey[j + 1] - ey[j]));
            let frame = [(cx - hx, cy - hy), (cx + hx, cy + hy)];
            chart
                .draw_series([Rectangle::new(frame, style)])
                .map_err(err)?;
        }
        if map.marks.get(k).copied().unwrap_or(false) {
            let (hx, hy) = (0.2 * (ex[i + 1] - ex[i]), 0.2 * (ey[j + 1] - ey[j]));
            chart
                .draw_series([
                    PathElement::new(vec![(cx - hx, cy - hy), (cx + hx, cy + hy)], style),
                    PathElement::new(vec![(cx - hx, cy + hy), (cx + hx, cy - hy)], style),
                ])
                .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(points: Vec<(f64, f64)>) -> Series {
        Series {
            label: "curve".into(),
            points,
            guide: false,
        }
    }

    #[test]
    fn the_legend_takes_a_free_corner() {
        // A curve falling from the upper left to the lower right leaves the
        // upper right free.
        let s = [line(vec![(0.0, 1.0), (0.5, 0.5), (1.0, 0.0)])];
        let (corner, top) = legend_place(&s, [0.0, 1.0], [0.0, 1.0]);
        assert!(matches!(corner, SeriesLabelPosition::UpperRight));
        assert_eq!(top, 1.0);
        // Rising: the upper right is crossed, the upper left is free.
        let s = [line(vec![(0.0, 0.0), (1.0, 1.0)])];
        let (corner, _) = legend_place(&s, [0.0, 1.0], [0.0, 1.0]);
        assert!(matches!(corner, SeriesLabelPosition::UpperLeft));
    }

    #[test]
    fn with_no_free_corner_the_top_is_raised_above_the_data() {
        // Two segments through all four corners.
        let s = [
            line(vec![(0.0, 0.0), (1.0, 1.0)]),
            line(vec![(0.0, 1.0), (1.0, 0.0)]),
        ];
        let (corner, top) = legend_place(&s, [0.0, 1.0], [0.0, 1.0]);
        assert!(matches!(corner, SeriesLabelPosition::UpperRight));
        // In the raised range the data's top (1) sits at or below 1 - h.
        let h = (20.0 * 2.0 + 20.0) / 460.0;
        assert!((1.0 / top - (1.0 - h)).abs() < 1e-12, "{top}");
        let s2: Vec<Series> = s
            .iter()
            .map(|c| line(c.points.iter().map(|&(x, y)| (x, y / top)).collect()))
            .collect();
        let band = [0.0, 1.0 - h + 1e-9, 1.0, 1.0];
        assert!(!s2.iter().any(|c| c
            .points
            .windows(2)
            .any(|w| segment_meets_box(w[0], w[1], band))));
    }
}
