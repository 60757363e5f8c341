//! PNG and SVG line plots of the observables, with plotters and an embedded
//! DejaVu Sans font (no system font or graphics library is needed).
//!
//! Axes marked "log10" are plotted in log10 coordinates, which keeps one
//! simple coordinate system for every plot.

use anyhow::{anyhow, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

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

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The embedded font always parses; a failure would only lose text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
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
/// blue (smallest) to yellow (largest), white when `None`, and crossed when
/// `marks` says so.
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
}

/// What one figure file shows.
enum Figure<'a> {
    Lines(&'a Plot),
    Arrows(&'a ArrowPlot),
    Heat(&'a HeatMap),
    /// Heat maps side by side, one panel each.
    Panels(&'a [HeatMap]),
}

impl Figure<'_> {
    fn title(&self) -> &str {
        match self {
            Figure::Lines(p) => &p.title,
            Figure::Arrows(p) => &p.title,
            Figure::Heat(p) => &p.title,
            Figure::Panels(p) => p.first().map_or("", |m| m.title.as_str()),
        }
    }

    /// Pixel size: 800 x 560, wider for panels.
    fn size(&self) -> (u32, u32) {
        match self {
            Figure::Panels(p) => (640 * p.len().max(1) as u32, 560),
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

fn write_figure(stem: &Path, figure: &Figure) -> Result<()> {
    register_font();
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
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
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
        if map.marks.get(k).copied().unwrap_or(false) {
            let (cx, cy) = (0.5 * (ex[i] + ex[i + 1]), 0.5 * (ey[j] + ey[j + 1]));
            let (hx, hy) = (0.2 * (ex[i + 1] - ex[i]), 0.2 * (ey[j + 1] - ey[j]));
            let style = ShapeStyle::from(&BLACK).stroke_width(2);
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
