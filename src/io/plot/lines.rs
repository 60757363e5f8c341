//! Line plots: bands and error bars first, then guides, faint curves and
//! the data in the order given, and the legend in a corner no curve
//! crosses.

use super::axis::Scale;
use super::{chart, titled, Plot, Series, Style, PALETTE};
use crate::io::clip::clip_segment;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use tissue_models::Vec2;

/// Grey of guides and of the vertical marks' legend entry.
const GUIDE: RGBColor = RGBColor(110, 110, 110);

/// The scales of a plot's axes: fixed ones as given, the others spanning
/// the data series (with their error bands; guides and marks do not widen
/// an axis).
fn scales(plot: &Plot) -> (Scale, Scale) {
    let data: Vec<&Series> = plot
        .series
        .iter()
        .filter(|s| !matches!(s.style, Style::Guide | Style::Vertical))
        .collect();
    let x = Scale::spanning(
        data.iter().flat_map(|s| s.points.iter().map(|p| p.0)),
        plot.x.log,
        plot.x.fixed,
    );
    let y_values = data.iter().flat_map(|s| {
        s.points.iter().enumerate().flat_map(move |(i, p)| {
            let e = s.errors.get(i).copied().unwrap_or(0.0);
            [p.1, p.1 - e, p.1 + e]
        })
    });
    // A band's lower edge below zero does not drag a log axis down.
    let y = Scale::spanning(
        y_values.filter(|v| !plot.y.log || *v > 0.0),
        plot.y.log,
        plot.y.fixed,
    );
    (x, y)
}

/// Each series' colour: its own, grey for guides, else the next of the
/// palette.
fn colours(series: &[Series]) -> Vec<RGBColor> {
    let mut next = 0;
    series
        .iter()
        .map(|s| match (s.colour, s.style) {
            (Some(c), _) => c,
            (None, Style::Guide | Style::Vertical) => GUIDE,
            (None, _) => {
                next += 1;
                PALETTE[(next - 1) % PALETTE.len()]
            }
        })
        .collect()
}

pub(super) fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &Plot,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot {}: {e}", plot.title);
    let (x, mut y) = scales(plot);
    let visible = |s: &Series| -> Vec<(usize, (f64, f64))> {
        s.points
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, p)| {
                x.admits(p.0)
                    && (s.style == Style::Vertical || y.admits(p.1))
                    && (0.0..=1.0).contains(&x.fraction(p.0))
            })
            .collect()
    };
    // The legend's corner, in the axes' fractions of the data.
    let scaled: Vec<(String, Vec<(f64, f64)>)> = plot
        .series
        .iter()
        .filter(|s| s.style != Style::Vertical)
        .map(|s| {
            let pts = visible(s)
                .into_iter()
                .map(|(_, p)| (x.fraction(p.0), y.fraction(p.1)))
                .collect();
            (s.label.clone(), pts)
        })
        .collect();
    let labels = plot.series.iter().filter(|s| !s.label.is_empty()).count();
    let (corner, raise) = legend_place(&scaled, labels);
    if raise > 1.0 && plot.y.fixed.is_none() {
        y = Scale {
            hi: y.at(raise),
            ..y
        };
    }
    let area = titled(root, &plot.title)?;
    let mut chart = chart(&area, [&plot.x.label, &plot.y.label], x, y)?;
    let colours = colours(&plot.series);
    // Bands behind everything, clamped to the y range.
    for (s, &c) in plot.series.iter().zip(&colours) {
        if s.style != Style::Line || s.errors.is_empty() {
            continue;
        }
        let pts: Vec<(f64, f64, f64)> = s
            .points
            .iter()
            .zip(&s.errors)
            .filter(|(p, _)| {
                x.admits(p.0) && y.admits(p.1) && (0.0..=1.0).contains(&x.fraction(p.0))
            })
            .map(|(p, e)| (p.0, p.1, *e))
            .collect();
        let clamp = |v: f64| {
            if y.admits(v) {
                v.clamp(y.lo, y.hi)
            } else {
                y.lo
            }
        };
        let mut outline: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, clamp(p.1 + p.2))).collect();
        outline.extend(pts.iter().rev().map(|p| (p.0, clamp(p.1 - p.2))));
        if outline.len() >= 3 {
            chart
                .draw_series([Polygon::new(outline, c.mix(0.22).filled())])
                .map_err(err)?;
        }
    }
    for (s, &c) in plot.series.iter().zip(&colours) {
        let style = match s.style {
            Style::Line => c.stroke_width(2),
            Style::Faint => c.mix(0.45).stroke_width(1),
            Style::Markers | Style::Guide => c.stroke_width(1),
            Style::Vertical => c.mix(0.8).stroke_width(1),
        };
        match s.style {
            Style::Line | Style::Faint | Style::Guide => {
                for run in clipped_runs(&s.points, x, y) {
                    if s.style == Style::Guide {
                        chart
                            .draw_series(DashedLineSeries::new(run, 8, 5, style))
                            .map_err(err)?;
                    } else {
                        chart
                            .draw_series(LineSeries::new(run, style))
                            .map_err(err)?;
                    }
                }
            }
            Style::Vertical => {
                for p in s
                    .points
                    .iter()
                    .filter(|p| x.admits(p.0) && (0.0..=1.0).contains(&x.fraction(p.0)))
                {
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(p.0, y.lo), (p.0, y.hi)],
                            3,
                            4,
                            style,
                        ))
                        .map_err(err)?;
                }
            }
            Style::Markers => {
                for run in clipped_runs(&s.points, x, y) {
                    chart
                        .draw_series(LineSeries::new(run, c.mix(0.6).stroke_width(1)))
                        .map_err(err)?;
                }
                let shown = |p: &(f64, f64)| {
                    x.admits(p.0)
                        && y.admits(p.1)
                        && (0.0..=1.0).contains(&x.fraction(p.0))
                        && (0.0..=1.0).contains(&y.fraction(p.1))
                };
                for (i, p) in s.points.iter().enumerate().filter(|(_, p)| shown(p)) {
                    let e = s.errors.get(i).copied().unwrap_or(0.0);
                    if e > 0.0 {
                        let lo = if y.admits(p.1 - e) {
                            (p.1 - e).max(y.lo)
                        } else {
                            y.lo
                        };
                        chart
                            .draw_series([ErrorBar::new_vertical(
                                p.0,
                                lo,
                                p.1,
                                (p.1 + e).min(y.hi),
                                c.stroke_width(1),
                                8,
                            )])
                            .map_err(err)?;
                    }
                }
                let outline = s.marker.outline(4.5);
                chart
                    .draw_series(
                        s.points.iter().filter(|p| shown(p)).map(|&p| {
                            EmptyElement::at(p) + Polygon::new(outline.clone(), c.filled())
                        }),
                    )
                    .map_err(err)?;
            }
        }
        if s.label.is_empty() {
            continue;
        }
        // The legend entry, through an empty series.
        let entry = chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(err)?
            .label(s.label.clone());
        match s.style {
            Style::Markers => {
                let outline = s.marker.outline(4.5);
                entry.legend(move |(px, py)| {
                    EmptyElement::at((px + 9, py)) + Polygon::new(outline.clone(), c.filled())
                });
            }
            // Dashed and dotted entries for the dashed and dotted lines.
            Style::Guide | Style::Vertical => {
                let pieces: [(i32, i32); 3] = if s.style == Style::Guide {
                    [(0, 5), (7, 12), (14, 18)]
                } else {
                    [(0, 2), (8, 10), (16, 18)]
                };
                entry.legend(move |(px, py)| {
                    let piece = |k: usize| {
                        PathElement::new(vec![(pieces[k].0, 0), (pieces[k].1, 0)], style)
                    };
                    EmptyElement::at((px, py)) + piece(0) + piece(1) + piece(2)
                });
            }
            Style::Line | Style::Faint => {
                entry
                    .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 18, py)], style));
            }
        }
    }
    if labels > 0 {
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// The pieces of the polyline through `points` inside the axes' ranges
/// (each segment clipped to the plotting area; points an axis cannot draw
/// break the line), in the quantities' units.
fn clipped_runs(points: &[(f64, f64)], x: Scale, y: Scale) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let frac = |p: &(f64, f64)| Vec2::new(x.fraction(p.0), y.fraction(p.1));
    let back = |v: Vec2| (x.at(v.x), y.at(v.y));
    let mut flush = |current: &mut Vec<(f64, f64)>| {
        if current.len() >= 2 {
            runs.push(std::mem::take(current));
        } else {
            current.clear();
        }
    };
    for w in points.windows(2) {
        if !(x.admits(w[0].0) && y.admits(w[0].1) && x.admits(w[1].0) && y.admits(w[1].1)) {
            flush(&mut current);
            continue;
        }
        match clip_segment([frac(&w[0]), frac(&w[1])], [0.0, 0.0, 1.0, 1.0]) {
            Some([a, b]) => {
                let (a, b) = (back(a), back(b));
                if current.last() != Some(&a) {
                    flush(&mut current);
                    current.push(a);
                }
                current.push(b);
            }
            None => flush(&mut current),
        }
    }
    flush(&mut current);
    runs
}

/// Where the legend goes: the first corner (upper right, upper left, lower
/// right, lower left) whose legend box no curve crosses; when every corner
/// is crossed, the upper right, with the fraction of the y axis its top
/// must be raised to (above 1) so that the band the legend takes holds no
/// data. `series` are the curves' labels and points in the axes' fractions
/// ([0, 1] across the data), `rows` the legend's entries. The legend's size
/// is estimated from the labels in the plot's pixels (about 712 x 460 for
/// 800 x 560: 8 px per character at 15 px, 20 px per row).
pub(super) fn legend_place(
    series: &[(String, Vec<(f64, f64)>)],
    rows: usize,
) -> (SeriesLabelPosition, f64) {
    let chars = series
        .iter()
        .map(|s| s.0.chars().count())
        .max()
        .unwrap_or(0);
    let w = ((8 * chars + 50) as f64 / 712.0).min(0.9);
    let h = ((20 * rows + 20) as f64 / 460.0).min(0.9);
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            [1.0 - w, 1.0 - h, 1.0, 1.0],
        ),
        (SeriesLabelPosition::UpperLeft, [0.0, 1.0 - h, w, 1.0]),
        (SeriesLabelPosition::LowerRight, [1.0 - w, 0.0, 1.0, h]),
        (SeriesLabelPosition::LowerLeft, [0.0, 0.0, w, h]),
    ];
    let crossed = |b: [f64; 4]| {
        series.iter().any(|(_, pts)| {
            pts.iter().any(|p| inside(*p, b))
                || pts.windows(2).any(|w| segment_meets_box(w[0], w[1], b))
        })
    };
    for (corner, b) in corners {
        if !crossed(b) {
            return (corner, 1.0);
        }
    }
    // The data's top (the highest fraction drawn, at most 1) must end
    // below the band of height h.
    let top = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(0.0f64, f64::max)
        .min(1.0);
    (SeriesLabelPosition::UpperRight, top / (1.0 - h))
}

fn inside((px, py): (f64, f64), [x0, y0, x1, y1]: [f64; 4]) -> bool {
    px >= x0 && px <= x1 && py >= y0 && py <= y1
}

/// True when the segment from `a` to `b` meets the box `[x0, y0, x1, y1]`.
fn segment_meets_box(a: (f64, f64), b: (f64, f64), rect: [f64; 4]) -> bool {
    clip_segment([Vec2::new(a.0, a.1), Vec2::new(b.0, b.1)], rect).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::plot::Axis;

    fn line(points: Vec<(f64, f64)>) -> (String, Vec<(f64, f64)>) {
        ("curve".into(), points)
    }

    #[test]
    fn the_legend_takes_a_free_corner() {
        // A curve falling from the upper left to the lower right leaves the
        // upper right free.
        let s = [line(vec![(0.0, 1.0), (0.5, 0.5), (1.0, 0.0)])];
        let (corner, top) = legend_place(&s, 1);
        assert!(matches!(corner, SeriesLabelPosition::UpperRight));
        assert_eq!(top, 1.0);
        // Rising: the upper right is crossed, the upper left is free.
        let s = [line(vec![(0.0, 0.0), (1.0, 1.0)])];
        let (corner, _) = legend_place(&s, 1);
        assert!(matches!(corner, SeriesLabelPosition::UpperLeft));
    }

    #[test]
    fn with_no_free_corner_the_top_is_raised_above_the_data() {
        // Two segments through all four corners.
        let s = [
            line(vec![(0.0, 0.0), (1.0, 1.0)]),
            line(vec![(0.0, 1.0), (1.0, 0.0)]),
        ];
        let (corner, top) = legend_place(&s, 2);
        assert!(matches!(corner, SeriesLabelPosition::UpperRight));
        // In the raised range the data's top (1) sits at or below 1 - h.
        let h = (20.0 * 2.0 + 20.0) / 460.0;
        assert!((1.0 / top - (1.0 - h)).abs() < 1e-12, "{top}");
        let rescaled: Vec<Vec<(f64, f64)>> = s
            .iter()
            .map(|c| c.1.iter().map(|&(x, y)| (x, y / top)).collect())
            .collect();
        let band = [0.0, 1.0 - h + 1e-9, 1.0, 1.0];
        assert!(!rescaled
            .iter()
            .any(|c| c.windows(2).any(|w| segment_meets_box(w[0], w[1], band))));
    }

    /// Bands widen a linear axis to mean +- error; on a log axis a lower
    /// edge at or below zero is left out, and guides never widen an axis.
    #[test]
    fn axes_span_the_data_with_their_bands_and_not_the_guides() {
        let plot = |log: bool| Plot {
            title: String::new(),
            x: Axis::log("t"),
            y: if log {
                Axis::log("m")
            } else {
                Axis::linear("m")
            },
            series: vec![
                Series::line("a", vec![(1.0, 1.0), (10.0, 2.0)]).with_errors(vec![1.5, 0.5]),
                Series::guide("g", vec![(0.01, 100.0), (1000.0, 1000.0)]),
            ],
        };
        let (x, y) = scales(&plot(false));
        assert!(x.lo > 0.5 && x.hi < 20.0, "{x:?}");
        assert!(y.lo < -0.5 && y.hi > 2.5 && y.hi < 3.0, "{y:?}");
        let (_, y) = scales(&plot(true));
        assert!(y.lo > 0.5 && y.hi < 3.0, "{y:?}");
    }

    #[test]
    fn lines_are_clipped_to_the_axes_and_broken_where_they_cannot_be_drawn() {
        let lin = |lo: f64, hi: f64| Scale { lo, hi, log: false };
        // A line leaving the top at x = 0.5 and coming back at x = 1.5.
        let pts = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)];
        let runs = clipped_runs(&pts, lin(0.0, 2.0), lin(0.0, 1.0));
        assert_eq!(runs.len(), 2, "{runs:?}");
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12;
        assert!(
            close(runs[0][1], (0.5, 1.0)) && close(runs[1][0], (1.5, 1.0)),
            "{runs:?}"
        );
        // A zero on a log axis breaks the line.
        let log = Scale {
            lo: 0.1,
            hi: 10.0,
            log: true,
        };
        let runs = clipped_runs(
            &[(1.0, 1.0), (2.0, 0.0), (3.0, 1.0), (4.0, 2.0)],
            lin(0.0, 5.0),
            log,
        );
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].len(), 2);
    }
}
