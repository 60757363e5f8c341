//! Periodic polygons in the box: the pieces of a cell and its images
//! clipped to `[0, lx] x [0, ly]`, segments clipped to a rectangle, and the
//! hatching of a polygon.

use tissue_models::Vec2;

/// The pieces of a polygon inside the box `[0, lx] x [0, ly]`: it and its
/// periodic images, each clipped to the box (empty pieces dropped).
pub fn box_images(corners: &[Vec2], [lx, ly]: [f64; 2]) -> Vec<Vec<Vec2>> {
    let mut pieces = Vec::new();
    for (i, j) in shifts(corners, [lx, ly]) {
        let shift = Vec2::new(i as f64 * lx, j as f64 * ly);
        let moved: Vec<Vec2> = corners.iter().map(|&c| c + shift).collect();
        let piece = clip_polygon(&moved, [lx, ly]);
        if piece.len() >= 3 {
            pieces.push(piece);
        }
    }
    pieces
}

/// The image shifts `(i, j)` (in box sides) whose bounding box meets the box.
fn shifts(corners: &[Vec2], [lx, ly]: [f64; 2]) -> Vec<(i32, i32)> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for c in corners {
        (x0, x1, y0, y1) = (x0.min(c.x), x1.max(c.x), y0.min(c.y), y1.max(c.y));
    }
    let range = |lo: f64, hi: f64, l: f64| {
        let first = (-hi / l).floor() as i32;
        let last = ((l - lo) / l).ceil() as i32;
        (first.max(-2)..=last.min(2))
            .filter(move |&k| hi + k as f64 * l > 0.0 && lo + k as f64 * l < l)
    };
    range(x0, x1, lx)
        .flat_map(|i| range(y0, y1, ly).map(move |j| (i, j)))
        .collect()
}

/// Sutherland-Hodgman clip of a polygon against the box (a convex clip
/// region, so any polygon clips correctly for filling).
fn clip_polygon(poly: &[Vec2], [lx, ly]: [f64; 2]) -> Vec<Vec2> {
    let mut out = poly.to_vec();
    // (axis, limit, keep below)
    for (axis, limit, below) in [
        (0, 0.0, false),
        (0, lx, true),
        (1, 0.0, false),
        (1, ly, true),
    ] {
        let inside = |p: &Vec2| {
            let v = if axis == 0 { p.x } else { p.y };
            if below {
                v <= limit
            } else {
                v >= limit
            }
        };
        let cut = |a: Vec2, b: Vec2| {
            let (va, vb) = if axis == 0 { (a.x, b.x) } else { (a.y, b.y) };
            a + (b - a) * ((limit - va) / (vb - va))
        };
        let input = std::mem::take(&mut out);
        for k in 0..input.len() {
            let (a, b) = (input[k], input[(k + 1) % input.len()]);
            match (inside(&a), inside(&b)) {
                (true, true) => out.push(b),
                (true, false) => out.push(cut(a, b)),
                (false, true) => {
                    out.push(cut(a, b));
                    out.push(b);
                }
                (false, false) => {}
            }
        }
    }
    out
}

/// Liang-Barsky clip of the segment `[a, b]` to the rectangle
/// `[x0, y0, x1, y1]`: the part inside, or None when it misses.
pub fn clip_segment([a, b]: [Vec2; 2], [x0, y0, x1, y1]: [f64; 4]) -> Option<[Vec2; 2]> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - x0),
        (d.x, x1 - a.x),
        (-d.y, a.y - y0),
        (d.y, y1 - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then(|| [a + d * t0, a + d * t1])
}

/// The visible pieces of a cell's edges: each edge of the cell and of its
/// periodic images, clipped to the box.
pub fn clipped_edges(corners: &[Vec2], sides: [f64; 2]) -> Vec<[Vec2; 2]> {
    let mut segments = Vec::new();
    for (i, j) in shifts(corners, sides) {
        let shift = Vec2::new(i as f64 * sides[0], j as f64 * sides[1]);
        for k in 0..corners.len() {
            let seg = [corners[k] + shift, corners[(k + 1) % corners.len()] + shift];
            segments.extend(clip_segment(seg, [0.0, 0.0, sides[0], sides[1]]));
        }
    }
    segments
}

/// Hatch lines at 45 degrees, `spacing` apart, inside a polygon (even-odd
/// rule on the lines' crossings with its edges).
pub fn hatch(poly: &[Vec2], spacing: f64) -> Vec<[Vec2; 2]> {
    // Lines x - y = c; along each, crossings sorted by x + y.
    let key = |p: &Vec2| p.x - p.y;
    let (lo, hi) = poly.iter().fold((f64::MAX, f64::MIN), |(a, b), p| {
        (a.min(key(p)), b.max(key(p)))
    });
    let mut lines = Vec::new();
    let mut c = (lo / spacing).ceil() * spacing;
    while c < hi {
        let mut hits: Vec<Vec2> = Vec::new();
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let (ka, kb) = (key(&a), key(&b));
            if (ka < c) != (kb < c) {
                hits.push(a + (b - a) * ((c - ka) / (kb - ka)));
            }
        }
        hits.sort_by(|p, q| (p.x + p.y).total_cmp(&(q.x + q.y)));
        lines.extend(hits.chunks_exact(2).map(|h| [h[0], h[1]]));
        c += spacing;
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_area_inside_the_box() {
        // A unit square centred on the corner of a 4 x 4 box: four quarter
        // pieces, one at each corner, of total area 1.
        let sq = [
            Vec2::new(-0.5, -0.5),
            Vec2::new(0.5, -0.5),
            Vec2::new(0.5, 0.5),
            Vec2::new(-0.5, 0.5),
        ];
        let pieces = box_images(&sq, [4.0, 4.0]);
        assert_eq!(pieces.len(), 4);
        let total: f64 = pieces.iter().map(|p| tissue_models::polygon::area(p)).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        // Its edges: each quarter shows two half edges.
        let edges = clipped_edges(&sq, [4.0, 4.0]);
        let length: f64 = edges.iter().map(|[a, b]| (b - a).norm()).sum();
        assert!((length - 4.0).abs() < 1e-12, "{length}");
    }

    #[test]
    fn hatching_stays_inside() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        let lines = hatch(&sq, 0.1);
        assert!(lines.len() >= 18);
        for [a, b] in lines {
            for p in [a, b] {
                assert!(
                    (-1e-12..=1.0 + 1e-12).contains(&p.x) && (-1e-12..=1.0 + 1e-12).contains(&p.y)
                );
            }
        }
    }
}
