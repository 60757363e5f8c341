//! Pictures of the tissue itself: every cell of a [`TissueFrame`] drawn
//! whole across the periodic box (a cell across an edge appears in pieces
//! on both sides, clipped to the box, so the box is tiled exactly), filled
//! by a per-cell colour, with a colour bar or swatch legend beside it.
//! Tracers are outlined thick, dying cells hatched, events marked, and
//! displacement arrows drawn when given.
//!
//! The same drawing goes to PNG and SVG ([`crate::io::plot::write_pictures`])
//! and to an RGB buffer ([`render_rgb`]) for movie frames. Clipping is done
//! here in box coordinates (plotters draws what it is given, also outside
//! the axes).

use crate::io::clip::{box_images, clip_segment, clipped_edges, hatch};
use crate::io::colours::{viridis, Legend};
use crate::io::frames::{MarkedEvent, TissueFrame};
use crate::stats::trimmed;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use tissue_models::Vec2;

/// Pixels of the longer box side at scale 1.
pub const BOX_PIXELS: u32 = 600;
const TITLE: u32 = 40;
const MARGIN: u32 = 12;
const X_LABELS: u32 = 52;
const Y_LABELS: u32 = 64;
const LEGEND: u32 = 150;
/// Colour of the box where no cell is (a torn or partial tissue).
pub const BACKGROUND: RGBColor = WHITE;
const EDGE: RGBColor = RGBColor(45, 45, 45);
/// One picture: a frame, its cells' colours, and what is drawn on top.
pub struct Picture<'a> {
    /// The tissue.
    pub frame: &'a TissueFrame,
    /// Title line.
    pub title: String,
    /// Fill colour of each cell (frame order).
    pub fills: Vec<RGBColor>,
    /// Legend of the fills.
    pub legend: Legend,
    /// Events to mark (division, apoptosis, removal).
    pub events: Vec<MarkedEvent>,
    /// Arrows `(x, y, dx, dy)` ending at `(x, y)` (box coordinates).
    pub arrows: Vec<[f64; 4]>,
    /// Pixels of the longer box side.
    pub box_pixels: u32,
}

/// Pixel geometry of a picture: the whole image and where the box sits.
#[derive(Clone, Copy, Debug)]
pub struct Layout {
    /// Image width and height.
    pub size: (u32, u32),
    /// Left, top, right, bottom pixel of the box (right and bottom
    /// exclusive).
    pub box_px: [i32; 4],
    /// Box sides.
    pub box_sides: [f64; 2],
}

impl Layout {
    /// The layout of a frame with box `box_sides` drawn `box_pixels` wide on
    /// its longer side.
    pub fn new(box_sides: [f64; 2], box_pixels: u32) -> Self {
        let longer = box_sides[0].max(box_sides[1]);
        let w = ((box_pixels as f64 * box_sides[0] / longer).round() as u32).max(1);
        let h = ((box_pixels as f64 * box_sides[1] / longer).round() as u32).max(1);
        let left = (MARGIN + Y_LABELS) as i32;
        let top = (TITLE + MARGIN) as i32;
        Self {
            size: (
                w + 2 * MARGIN + Y_LABELS + LEGEND,
                h + TITLE + 2 * MARGIN + X_LABELS,
            ),
            box_px: [left, top, left + w as i32, top + h as i32],
            box_sides,
        }
    }

    /// The pixel of box point `(x, y)` (y up).
    pub fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let [l, t, r, b] = self.box_px;
        let px = l as f64 + x / self.box_sides[0] * (r - l) as f64;
        let py = b as f64 - y / self.box_sides[1] * (b - t) as f64;
        (px.floor() as i32, py.floor() as i32)
    }

    fn point(&self, p: Vec2) -> (i32, i32) {
        self.pixel(p.x, p.y)
    }
}

/// Draws pictures side by side into `root` (sized by [`panels_size`]).
pub fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pictures: &[Picture],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("picture: {e}"))?;
    let mut x = 0;
    for p in pictures {
        let layout = Layout::new(p.frame.box_sides, p.box_pixels);
        let area = root.clone().shrink((x, 0), layout.size);
        draw(&area, p, &layout)?;
        x += layout.size.0 as i32;
    }
    Ok(())
}

/// Width and height of pictures side by side.
pub fn panels_size(pictures: &[Picture]) -> (u32, u32) {
    pictures.iter().fold((0, 0), |(w, h), p| {
        let s = Layout::new(p.frame.box_sides, p.box_pixels).size;
        (w + s.0, h.max(s.1))
    })
}

/// One picture as RGB bytes (row-major, 3 per pixel) with its layout.
pub fn render_rgb(picture: &Picture) -> Result<(Layout, Vec<u8>)> {
    let layout = Layout::new(picture.frame.box_sides, picture.box_pixels);
    let (w, h) = layout.size;
    let mut buffer = vec![255u8; 3 * (w * h) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
        draw(&root, picture, &layout)?;
        root.present().map_err(|e| anyhow!("picture: {e}"))?;
    }
    Ok((layout, buffer))
}

/// Draws one picture into `area` (pixel coordinates from its top left).
fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Picture,
    layout: &Layout,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("picture {}: {e}", p.title);
    crate::io::font::register_font();
    area.fill(&WHITE).map_err(err)?;
    let [l, t, r, b] = layout.box_px;
    let [lx, ly] = p.frame.box_sides;
    // The title centred over the whole picture, in a font small enough to fit.
    let mut size = 20.0;
    while size > 9.0
        && area
            .estimate_text_size(&p.title, &("sans-serif", size).into_font().into())
            .map_err(err)?
            .0
            + 8
            > layout.size.0
    {
        size -= 1.0;
    }
    area.draw_text(
        &p.title,
        &("sans-serif", size)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center)),
        ((layout.size.0 / 2) as i32, (TITLE / 2) as i32 + 4),
    )
    .map_err(err)?;
    area.draw(&Rectangle::new([(l, t), (r, b)], BACKGROUND.filled()))
        .map_err(err)?;
    let cells = &p.frame.cells;
    let images: Vec<Vec<Vec<Vec2>>> = cells
        .iter()
        .map(|c| box_images(&c.corners, [lx, ly]))
        .collect();
    for (pieces, fill) in images.iter().zip(&p.fills) {
        for piece in pieces {
            let px: Vec<(i32, i32)> = piece.iter().map(|&q| layout.point(q)).collect();
            area.draw(&Polygon::new(px, fill.filled())).map_err(err)?;
        }
    }
    let spacing = 0.15 * (lx * ly / cells.len().max(1) as f64).sqrt();
    for (c, pieces) in cells.iter().zip(&images) {
        if c.dying {
            for piece in pieces {
                for [a, q] in hatch(piece, spacing) {
                    let s = vec![layout.point(a), layout.point(q)];
                    area.draw(&PathElement::new(s, RGBColor(200, 0, 0).stroke_width(1)))
                        .map_err(err)?;
                }
            }
        }
    }
    // Edges: thin for every cell, then thick for tracers on top.
    for pass in [false, true] {
        for c in cells.iter().filter(|c| !pass || c.tracer) {
            let style = if pass {
                BLACK.stroke_width(3)
            } else {
                EDGE.stroke_width(1)
            };
            for seg in clipped_edges(&c.corners, [lx, ly]) {
                let s = vec![layout.point(seg[0]), layout.point(seg[1])];
                area.draw(&PathElement::new(s, style)).map_err(err)?;
            }
        }
    }
    for a in &p.arrows {
        let tip = Vec2::new(a[0], a[1]);
        let d = Vec2::new(a[2], a[3]);
        let tail = tip - d;
        let barb = |sign: f64| tip - 0.3 * d + 0.15 * sign * Vec2::new(-d.y, d.x);
        // Black: red is the apoptosis markers' colour.
        let style = BLACK.stroke_width(2);
        for seg in [[tail, tip], [barb(1.0), tip], [barb(-1.0), tip]] {
            if let Some([u, v]) = clip_segment(seg, [0.0, 0.0, lx, ly]) {
                let s = vec![layout.point(u), layout.point(v)];
                area.draw(&PathElement::new(s, style)).map_err(err)?;
            }
        }
    }
    let marker = (p.box_pixels / 100).clamp(3, 8) as i32;
    for e in &p.events {
        draw_marker(area, &e.kind, layout.point(e.position), marker).map_err(err)?;
    }
    area.draw(&Rectangle::new([(l, t), (r, b)], BLACK.stroke_width(1)))
        .map_err(err)?;
    draw_axes(area, layout).map_err(err)?;
    draw_legend(area, p, layout).map_err(err)?;
    Ok(())
}

/// Tick labels along the box's bottom and left sides.
fn draw_axes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    layout: &Layout,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let [l, _, _, b] = layout.box_px;
    let [lx, ly] = layout.box_sides;
    let step = nice_step(lx.max(ly) / 4.0);
    let font = ("sans-serif", 14).into_font().color(&BLACK);
    let mut x = 0.0;
    while x <= lx + 1e-9 {
        let (px, _) = layout.pixel(x, 0.0);
        area.draw(&PathElement::new(vec![(px, b), (px, b + 5)], BLACK))?;
        area.draw_text(
            &tick(x),
            &font.pos(Pos::new(HPos::Center, VPos::Top)),
            (px, b + 7),
        )?;
        x += step;
    }
    let mut y = 0.0;
    while y <= ly + 1e-9 {
        let (_, py) = layout.pixel(0.0, y);
        area.draw(&PathElement::new(vec![(l - 5, py), (l, py)], BLACK))?;
        area.draw_text(
            &tick(y),
            &font.pos(Pos::new(HPos::Right, VPos::Center)),
            (l - 7, py),
        )?;
        y += step;
    }
    // Axis titles: box coordinates, in units of the mean cell's side.
    let title = ("sans-serif", 16).into_font().color(&BLACK);
    let t = layout.box_px[1];
    let (cx, cy) = ((l + layout.box_px[2]) / 2, (t + b) / 2);
    area.draw_text(
        "x",
        &title.pos(Pos::new(HPos::Center, VPos::Top)),
        (cx, b + 28),
    )?;
    area.draw_text(
        "y",
        &title.pos(Pos::new(HPos::Right, VPos::Center)),
        (l - 40, cy),
    )?;
    Ok(())
}

/// The colour bar (or swatches) right of the box, and the event markers'
/// key below it when there are events.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Picture,
    layout: &Layout,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let [_, t, r, b] = layout.box_px;
    let x0 = r + 22;
    let font = ("sans-serif", 14).into_font().color(&BLACK);
    let left = font.pos(Pos::new(HPos::Left, VPos::Center));
    // The event key takes the bottom of the column when there are events.
    let key_height = if p.events.is_empty() { 0 } else { 80 };
    match &p.legend {
        Legend::Bar {
            lo,
            hi,
            label,
            mark,
        } => {
            // The label on one or two lines above the bar (split at " (").
            let lines: Vec<&str> = match label.split_once(" (") {
                Some((a, _)) => vec![a, &label[a.len() + 1..]],
                None => vec![label],
            };
            for (k, line) in lines.iter().enumerate() {
                let y = t + 2 + 16 * k as i32;
                area.draw_text(line, &font.pos(Pos::new(HPos::Left, VPos::Top)), (r + 8, y))?;
            }
            let (top, bot) = (t + 10 + 16 * lines.len() as i32, b - key_height);
            let rows = (bot - top).max(1);
            for k in 0..rows {
                let f = 1.0 - (k as f64 + 0.5) / rows as f64;
                area.draw(&Rectangle::new(
                    [(x0, top + k), (x0 + 22, top + k + 1)],
                    viridis(f).filled(),
                ))?;
            }
            area.draw(&Rectangle::new(
                [(x0, top), (x0 + 22, bot)],
                BLACK.stroke_width(1),
            ))?;
            let at = |v: f64| bot - ((v - lo) / (hi - lo) * rows as f64).round() as i32;
            // The ends are always labelled; interior ticks too close to an
            // end (under 0.4 of a step) give way to it.
            let step = nice_step((hi - lo) / 5.0);
            let mut ticks = vec![*lo];
            let mut v = (lo / step).ceil() * step;
            while v <= hi + 1e-9 * step {
                if v - lo > 0.4 * step && hi - v > 0.4 * step {
                    ticks.push(v);
                }
                v += step;
            }
            ticks.push(*hi);
            for v in ticks {
                let y = at(v);
                area.draw(&PathElement::new(vec![(x0 + 22, y), (x0 + 27, y)], BLACK))?;
                area.draw_text(&tick(v), &left, (x0 + 30, y))?;
            }
            if let Some((m, name)) = mark.as_ref().filter(|(m, _)| *m >= *lo && *m <= *hi) {
                let y = at(*m);
                area.draw(&PathElement::new(
                    vec![(x0 - 6, y), (x0 + 28, y)],
                    RGBColor(220, 0, 0).stroke_width(2),
                ))?;
                area.draw_text(
                    name,
                    &("sans-serif", 14)
                        .into_font()
                        .color(&RGBColor(200, 0, 0))
                        .pos(Pos::new(HPos::Left, VPos::Top)),
                    (x0 + 30, y + 2),
                )?;
            }
        }
        Legend::Swatches(entries) => {
            for (k, (name, colour)) in entries.iter().enumerate() {
                let y = t + 10 + 24 * k as i32;
                area.draw(&Rectangle::new(
                    [(r + 12, y - 8), (r + 28, y + 8)],
                    colour.filled(),
                ))?;
                area.draw(&Rectangle::new(
                    [(r + 12, y - 8), (r + 28, y + 8)],
                    BLACK.stroke_width(1),
                ))?;
                area.draw_text(name, &left, (r + 34, y))?;
            }
        }
    }
    if p.events.is_empty() {
        return Ok(());
    }
    let kinds = ["division", "apoptosis", "removal"];
    for (k, kind) in kinds.iter().enumerate() {
        let y = b - 60 + 22 * k as i32;
        draw_marker(area, kind, (r + 20, y), 6)?;
        area.draw_text(kind, &left, (r + 34, y))?;
    }
    Ok(())
}

/// An event's marker of radius `size` pixels: a green dot for a division,
/// a red cross for a removal, a red triangle for an apoptosis.
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: &str,
    at: (i32, i32),
    size: i32,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const RED: RGBColor = RGBColor(210, 0, 0);
    match kind {
        "division" => {
            area.draw(&Circle::new(at, size, RGBColor(0, 170, 60).filled()))?;
            area.draw(&Circle::new(at, size, BLACK.stroke_width(1)))
        }
        "removal" => area.draw(&Cross::new(at, size, RED.stroke_width(2))),
        _ => area.draw(&TriangleMarker::new(at, size, RED.filled())),
    }
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    if raw <= 0.0 || !raw.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// A tick label: as few digits as the value needs (up to three decimals).
fn tick(v: f64) -> String {
    trimmed(v, 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_and_ticks_are_round() {
        assert_eq!(nice_step(3.3), 5.0);
        assert_eq!(nice_step(0.17), 0.2);
        assert_eq!(tick(4.0), "4");
        assert_eq!(tick(3.95), "3.95");
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
    }
}
