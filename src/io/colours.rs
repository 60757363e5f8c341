//! How cells are coloured: the one colour map (viridis), colour bars and
//! swatches, and the fills of each colouring a picture offers (shape index,
//! area, tracers, neighbour count).

use crate::io::frames::TissueFrame;
use plotters::style::RGBColor;

/// The fill of a cell whose value is not a number.
pub const NAN_FILL: RGBColor = RGBColor(170, 170, 170);

/// How cells are coloured and what the legend says.
#[derive(Clone, Debug)]
pub enum Legend {
    /// A colour bar of [`viridis`] from `lo` to `hi`, titled `label`, with an
    /// optional marked value (the target shape index s0).
    Bar {
        /// Smallest value (dark end).
        lo: f64,
        /// Largest value (bright end).
        hi: f64,
        /// What the colours are.
        label: String,
        /// A value marked on the bar, with its name.
        mark: Option<(f64, String)>,
    },
    /// Named swatches.
    Swatches(Vec<(String, RGBColor)>),
}

/// The viridis colour map at `f` in [0, 1] (clamped), from matplotlib's
/// table at nine points, linearly interpolated.
pub fn viridis(f: f64) -> RGBColor {
    const TABLE: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = f * 8.0;
    let i = (x.floor() as usize).min(7);
    let t = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + t * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (TABLE[i], TABLE[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour of `value` on a bar from `lo` to `hi` (grey for NaN).
pub fn bar_colour(value: f64, lo: f64, hi: f64) -> RGBColor {
    if value.is_finite() {
        viridis((value - lo) / (hi - lo))
    } else {
        NAN_FILL
    }
}

/// Fills and legend for per-cell `values` on a bar from `lo` to `hi`.
pub fn bar_fills(
    values: &[f64],
    lo: f64,
    hi: f64,
    label: &str,
    mark: Option<(f64, String)>,
) -> (Vec<RGBColor>, Legend) {
    (
        values.iter().map(|&v| bar_colour(v, lo, hi)).collect(),
        Legend::Bar {
            lo,
            hi,
            label: label.to_string(),
            mark,
        },
    )
}

/// The shape index's bar: 3.7 (just below the regular hexagon's 3.722, the
/// least a hexagon can have) to 4.3 (the shapes of a fluid tissue lie
/// between; squares are 4, triangles 4.56 and clamp to the top), fixed so
/// that pictures of different runs and frames compare; s0 marked.
pub const SHAPE_RANGE: (f64, f64) = (3.7, 4.3);

/// Fills by shape index p = P / sqrt(A), with s0 marked.
pub fn shape_fills(frame: &TissueFrame, s0: f64) -> (Vec<RGBColor>, Legend) {
    let p: Vec<f64> = frame.cells.iter().map(|c| c.shape_index()).collect();
    bar_fills(
        &p,
        SHAPE_RANGE.0,
        SHAPE_RANGE.1,
        "shape index P/\u{221a}A",
        Some((s0, format!("s\u{2080} = {s0}"))),
    )
}

/// Fills by area on a bar from 0 to twice the mean area.
pub fn area_fills(frame: &TissueFrame) -> (Vec<RGBColor>, Legend) {
    let a: Vec<f64> = frame.cells.iter().map(|c| c.area()).collect();
    let mean = frame.box_sides[0] * frame.box_sides[1] / a.len().max(1) as f64;
    bar_fills(&a, 0.0, 2.0 * mean, "area", None)
}

/// Tracers in orange; every other cell a pale tint fixed by its tag, so a
/// cell keeps its colour from frame to frame and the flow shows.
pub fn tracer_fills(frame: &TissueFrame) -> (Vec<RGBColor>, Legend) {
    const TRACER: RGBColor = RGBColor(230, 110, 20);
    const TINTS: [RGBColor; 5] = [
        RGBColor(200, 215, 235),
        RGBColor(215, 235, 205),
        RGBColor(235, 220, 235),
        RGBColor(240, 235, 200),
        RGBColor(210, 230, 230),
    ];
    let fills = frame
        .cells
        .iter()
        .map(|c| {
            if c.tracer {
                TRACER
            } else {
                // A multiplicative hash spreads neighbouring tags.
                TINTS[(c.tag.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 61) as usize % TINTS.len()]
            }
        })
        .collect();
    let legend = Legend::Swatches(vec![
        ("tracer".into(), TRACER),
        ("other (by tag)".into(), TINTS[0]),
    ]);
    (fills, legend)
}

/// Fills by number of neighbours (polygon sides): 4 or fewer, 5, 6, 7, 8 or
/// more.
pub fn neighbour_fills(frame: &TissueFrame) -> (Vec<RGBColor>, Legend) {
    let classes: [(&str, RGBColor); 5] = [
        ("\u{2264}4", RGBColor(120, 40, 140)),
        ("5", RGBColor(220, 60, 50)),
        ("6", RGBColor(235, 235, 235)),
        ("7", RGBColor(60, 110, 220)),
        ("\u{2265}8", RGBColor(30, 160, 80)),
    ];
    let fills = frame
        .cells
        .iter()
        .map(|c| classes[c.corners.len().clamp(4, 8) - 4].1)
        .collect();
    let legend = Legend::Swatches(
        classes
            .iter()
            .map(|(n, c)| (format!("{n} sides"), *c))
            .collect(),
    );
    (fills, legend)
}
