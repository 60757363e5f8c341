//! PNG and SVG figures of the observables, with plotters and an embedded
//! DejaVu Sans font (no system font or graphics library is needed).
//!
//! One drawing for every figure the program makes, in the conventions of
//! the paper's figures: quantities in their own units on linear or log
//! axes (decade ticks labelled 10ⁿ, [`axis`]); data as lines with bands or
//! markers with error bars (standard errors over replicas), guides and
//! fits thin and dashed, raw curves faint beneath the headline; maps and
//! arrow fields in viridis with a colour bar ([`heat`], [`arrows`]); axes
//! named by quantity and symbol ([`axis_name`]); legends placed where no
//! data is ([`lines`]).

pub mod arrows;
pub mod axis;
pub mod dynamics;
pub mod heat;
pub mod lines;

use crate::io::colours::viridis;
use crate::io::picture::{draw_panels, panels_size, Picture};
use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

pub use dynamics::{write_dynamics_plots, DynamicsCurve, DynamicsFigures};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// A line (a band of +-1 standard error behind it when errors are
    /// given): data on a dense grid, such as the MSD at every lag.
    Line,
    /// A thin, light line beneath the others: a raw curve beside its
    /// headline.
    Faint,
    /// Markers joined by a thin line (error bars when errors are given):
    /// data at a few points, such as one value per sweep point.
    Markers,
    /// A thin dashed grey line: a guide (slope one, 1/e) or a model.
    Guide,
    /// A thin dotted vertical line at each point's x, full height (a time
    /// marked on the axis, such as tau_alpha); the y values are ignored.
    Vertical,
}

/// One series of a line plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label (no legend entry when empty).
    pub label: String,
    /// Points `(x, y)` in the quantity's units.
    pub points: Vec<(f64, f64)>,
    /// One standard error per point, or none.
    pub errors: Vec<f64>,
    /// How it is drawn.
    pub style: Style,
    /// Its colour; `None` takes the next colour of [`PALETTE`] (guides are
    /// grey).
    pub colour: Option<RGBColor>,
    /// The marker's shape ([`Style::Markers`]).
    pub marker: Marker,
}

/// Marker shapes, to tell apart series of one colour.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Marker {
    /// A disc.
    #[default]
    Circle,
    /// A triangle pointing up.
    Triangle,
    /// A square.
    Square,
    /// A diamond.
    Diamond,
}

impl Marker {
    /// The shapes in turn.
    pub const ALL: [Marker; 4] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Diamond,
    ];

    /// The outline as pixel offsets from the centre, about `r` pixels out.
    pub fn outline(self, r: f64) -> Vec<(i32, i32)> {
        let corners: Vec<(f64, f64)> = match self {
            Marker::Circle => (0..12)
                .map(|k| {
                    let a = std::f64::consts::PI * k as f64 / 6.0;
                    (r * a.cos(), r * a.sin())
                })
                .collect(),
            Marker::Triangle => vec![(0.0, -1.2 * r), (1.1 * r, 0.8 * r), (-1.1 * r, 0.8 * r)],
            Marker::Square => vec![
                (-0.9 * r, -0.9 * r),
                (0.9 * r, -0.9 * r),
                (0.9 * r, 0.9 * r),
                (-0.9 * r, 0.9 * r),
            ],
            Marker::Diamond => vec![
                (0.0, -1.2 * r),
                (1.2 * r, 0.0),
                (0.0, 1.2 * r),
                (-1.2 * r, 0.0),
            ],
        };
        corners
            .into_iter()
            .map(|(x, y)| (x.round() as i32, y.round() as i32))
            .collect()
    }
}

impl Series {
    /// A series of `style`.
    pub fn new(style: Style, label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            errors: Vec::new(),
            style,
            colour: None,
            marker: Marker::Circle,
        }
    }

    /// A data line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(Style::Line, label, points)
    }

    /// Data markers.
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(Style::Markers, label, points)
    }

    /// A dashed guide.
    pub fn guide(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self::new(Style::Guide, label, points)
    }

    /// Standard errors of the points (a band or error bars).
    pub fn with_errors(mut self, errors: Vec<f64>) -> Self {
        self.errors = errors;
        self
    }

    /// In colour `c`.
    pub fn coloured(mut self, c: RGBColor) -> Self {
        self.colour = Some(c);
        self
    }
}

/// One axis of a line plot: its label (quantity and symbol), linear or
/// logarithmic, and a fixed range or one spanning the data.
#[derive(Clone, Debug)]
pub struct Axis {
    /// Label.
    pub label: String,
    /// Logarithmic.
    pub log: bool,
    /// A fixed range `[lo, hi]` instead of the data's.
    pub fixed: Option<[f64; 2]>,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            log: false,
            fixed: None,
        }
    }

    /// A logarithmic axis.
    pub fn log(label: impl Into<String>) -> Self {
        Axis {
            log: true,
            ..Self::linear(label)
        }
    }

    /// With the fixed range `[lo, hi]`.
    pub fn fixed(mut self, lo: f64, hi: f64) -> Self {
        self.fixed = Some([lo, hi]);
        self
    }
}

/// A line plot: title, axes and series (drawn in order, so the headline
/// goes last).
#[derive(Clone, Debug)]
pub struct Plot {
    /// Title.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Series.
    pub series: Vec<Series>,
}

/// Colours of distinct series (models, runs): the Okabe-Ito palette, which
/// readers with colour-vision deficiencies tell apart.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// The colour of member `k` of `n` of a family ordered along an axis:
/// viridis from its dark end to 0.85 (the last yellow is too pale for a
/// line on white).
pub fn along(k: usize, n: usize) -> RGBColor {
    let f = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        0.0
    };
    viridis(0.85 * f)
}

/// The symbol of a scene key, as the paper writes it (`model.s0` is s₀,
/// `cycling.tau_delta` τ_δ); the key's last part otherwise.
pub fn symbol(key: &str) -> String {
    match key {
        "model.s0" => "s₀".into(),
        "model.v0" => "v₀".into(),
        "model.temperature" => "T".into(),
        "model.dr" => "D_r".into(),
        "cycling.tau_delta" => "τ_δ".into(),
        "model.kind" => "model".into(),
        _ => key.rsplit('.').next().unwrap_or(key).to_string(),
    }
}

/// An axis label for a scene key: the quantity's name and its symbol
/// (`target shape index s₀`); the key itself for keys without a name.
pub fn axis_name(key: &str) -> String {
    let name = match key {
        "model.s0" => "target shape index",
        "model.v0" => "self-propulsion speed",
        "model.temperature" => "temperature",
        "model.dr" => "rotational diffusion",
        "cycling.tau_delta" => "cycle time",
        _ => return key.to_string(),
    };
    format!("{name} {}", symbol(key))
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
    /// What the arrows' colours are (the colour bar's label): their
    /// lengths in these units are `lengths`.
    pub bar_label: String,
    /// The length each arrow stands for (its colour), one per arrow.
    pub lengths: Vec<f64>,
    /// Half the side of the square shown.
    pub half: f64,
}

/// A map of values over a grid of two parameters: cell `(i, j)` is
/// `values[j * xs.len() + i]` at `(xs[i], ys[j])`, in viridis on a colour
/// bar (logarithmic when `log_values`), white when `None`, starred when
/// `starred` says so (the paper's mark of a value beyond the runs) and
/// framed when `framed` does.
pub struct HeatMap {
    /// Title (say what the colours, stars and frames mean).
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Grid values along x, increasing.
    pub xs: Vec<f64>,
    /// Grid values along y, increasing.
    pub ys: Vec<f64>,
    /// The grid axes are logarithmic (x, y).
    pub log_axes: [bool; 2],
    /// Row-major values (rows are y).
    pub values: Vec<Option<f64>>,
    /// The colour bar is logarithmic (values positive).
    pub log_values: bool,
    /// What the colours are (the colour bar's label).
    pub bar_label: String,
    /// The colour bar's range, when it is not the values' own (maps side
    /// by side share one).
    pub bar_range: Option<[f64; 2]>,
    /// Cells to star.
    pub starred: Vec<bool>,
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

    /// Pixel size: 800 x 560 for a line plot, 760 x 640 for a map (room
    /// for its colour bar), 700 x 700 for arrows (equal scales on both
    /// axes), maps side by side for panels.
    fn size(&self) -> (u32, u32) {
        match self {
            Figure::Panels(p) => (720 * p.len().max(1) as u32, 640),
            Figure::Pictures(p) => panels_size(p),
            Figure::Heat(_) => (760, 640),
            Figure::Arrows(_) => (760, 680),
            Figure::Lines(_) => (800, 560),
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

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", figure.title());
    root.fill(&WHITE).map_err(err)?;
    match figure {
        Figure::Lines(plot) => lines::draw_lines(root, plot),
        Figure::Arrows(map) => arrows::draw_arrows(root, map),
        Figure::Heat(map) => heat::draw_heat(root, map),
        Figure::Pictures(pictures) => draw_panels(root, pictures),
        Figure::Panels(maps) => {
            for (area, map) in root.split_evenly((1, maps.len().max(1))).iter().zip(*maps) {
                heat::draw_heat(area, map)?;
            }
            Ok(())
        }
    }
}

/// The title of a figure, shrunk to fit `width` pixels (about 0.55 of the
/// font size per character) so that side-by-side titles never meet: from
/// 22 px down to 13 px, then cut with an ellipsis.
pub(crate) fn fitted_title(title: &str, width: u32) -> (String, u32) {
    let chars = title.chars().count().max(1) as f64;
    let size = ((f64::from(width) - 24.0) / (0.55 * chars)).floor();
    if size >= 13.0 {
        return (title.to_string(), size.min(22.0) as u32);
    }
    let keep = ((f64::from(width) - 24.0) / (0.55 * 13.0)) as usize;
    let cut: String = title.chars().take(keep.saturating_sub(1)).collect();
    (format!("{cut}…"), 13)
}

/// `root` below its title (fitted to its width, centred at the top).
pub(crate) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    let (text, size) = fitted_title(title, root.dim_in_pixel().0);
    root.titled(&text, ("sans-serif", size))
        .map_err(|e| anyhow!("plot {title}: {e}"))
}

/// Pixels a [`chart`] takes around its plotting area: margins and label
/// areas, horizontally and vertically.
pub(crate) const CHART_FRAME: (u32, u32) = (12 + 70 + 12, 12 + 48 + 12);

/// The labelled chart on `area` over scales `x` and `y`, with its mesh
/// (decade ticks on log axes): its plotting area is `area` less
/// [`CHART_FRAME`].
pub(crate) fn chart<'a, DB, X, Y>(
    area: &'a DrawingArea<DB, Shift>,
    [x_label, y_label]: [&str; 2],
    x: X,
    y: Y,
) -> Result<ChartContext<'a, DB, Cartesian2d<X, Y>>>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err =
        |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot axes {x_label}, {y_label}: {e}");
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_titles_shrink_and_then_are_cut_to_their_width() {
        let (t, size) = fitted_title("short", 800);
        assert_eq!((t.as_str(), size), ("short", 22));
        let long = "x".repeat(80);
        let (t, size) = fitted_title(&long, 720);
        assert_eq!(t, long);
        assert!((13..22).contains(&size), "{size}");
        assert!(0.55 * size as f64 * 80.0 <= 720.0 - 24.0);
        let (t, size) = fitted_title(&"y".repeat(200), 500);
        assert_eq!(size, 13);
        assert!(t.ends_with('…') && 0.55 * 13.0 * t.chars().count() as f64 <= 500.0);
    }

    #[test]
    fn keys_read_as_quantities_with_their_symbols() {
        assert_eq!(axis_name("model.s0"), "target shape index s₀");
        assert_eq!(symbol("cycling.tau_delta"), "τ_δ");
        assert_eq!(axis_name("model.gamma"), "model.gamma");
        assert_eq!(symbol("model.gamma"), "gamma");
    }
}
