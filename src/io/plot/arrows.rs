//! Arrow fields (the mean displacement around one division or death): one
//! arrow per grid point, coloured in viridis by the length it stands for,
//! with a colour bar, on axes of equal scale so that directions are true.

use super::axis::Scale;
use super::heat::{draw_bar, BAR};
use super::{chart, titled, ArrowPlot, CHART_FRAME};
use crate::io::colours::viridis;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The y half-range that gives a plotting area of `w` x `h` pixels the
/// same scale on both axes when x spans `[-half, half]`.
fn equal_scale_half(half: f64, (w, h): (u32, u32)) -> f64 {
    half * f64::from(h.max(1)) / f64::from(w.max(1))
}

pub(super) fn draw_arrows<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &ArrowPlot,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", map.title);
    let area = titled(root, &map.title)?;
    let (w, h) = area.dim_in_pixel();
    let (left, right) = area.split_horizontally(w.saturating_sub(BAR));
    let plot_px = (
        left.dim_in_pixel().0.saturating_sub(CHART_FRAME.0),
        h.saturating_sub(CHART_FRAME.1),
    );
    let (hx, hy) = (map.half, equal_scale_half(map.half, plot_px));
    let lin = |lo: f64, hi: f64| Scale { lo, hi, log: false };
    let mut chart = chart(
        &left,
        [&map.x_label, &map.y_label],
        lin(-hx, hx),
        lin(-hy, hy),
    )?;
    let longest = map.lengths.iter().copied().fold(0.0, f64::max);
    let bar = lin(0.0, if longest > 0.0 { longest } else { 1.0 });
    for (a, &len) in map.arrows.iter().zip(&map.lengths) {
        let style = ShapeStyle::from(&viridis(bar.fraction(len))).stroke_width(2);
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
    draw_bar(&right, &map.bar_label, bar)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wide_area_gets_a_narrower_y_range_for_equal_scales() {
        // 600 px across [-3, 3]: 100 px per unit; 450 px tall spans 4.5.
        let hy = equal_scale_half(3.0, (600, 450));
        assert!((2.0 * hy - 4.5).abs() < 1e-12);
        assert_eq!(equal_scale_half(3.0, (500, 500)), 3.0);
    }
}
