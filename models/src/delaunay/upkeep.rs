//! Keeping a periodic triangulation Delaunay while its points move: the
//! in-circle test (written once, with one tolerance, through the stored
//! circumcentres; the determinant for the rare circles too wide for
//! that), circumcentre updates, and Lawson's edge flips. The points are
//! the caller's (the Voronoi model's centres, in cell order); the
//! triangulation holds only their indices.

use super::upkeep_lanes::{Circumcentres, FailingEdges};
use super::{circumcentre, PeriodicDelaunay, Side};
use crate::par::first_map;
use crate::periodic_box::PeriodicBox;
use crate::polygon;
use crate::Vec2;
use rayon::prelude::*;

/// Triangles per parallel task of the per-triangle passes: small enough
/// that N = 3000 cells (6000 triangles) give both threads work, large
/// enough that a task costs more than handing it over.
pub(crate) const TRIANGLE_CHUNK: usize = 512;

/// Relative tolerance of the in-circle test on squared distances: a point
/// is inside a circumcircle of radius `r` when its squared distance to the
/// centre is below `r^2 (1 - IN_CIRCLE_TOLERANCE)`, so that cocircular
/// points (a regular lattice) do not flip back and forth on rounding.
pub const IN_CIRCLE_TOLERANCE: f64 = 2e-9;

impl PeriodicDelaunay {
    /// Corner positions of triangle `t` as one consistent periodic copy:
    /// corners 1 and 2 as minimum images relative to corner 0 (triangles are
    /// far smaller than half the box).
    #[inline]
    pub fn corners_of(&self, points: &[Vec2], t: usize) -> [Vec2; 3] {
        corners_at(self.periodic_box, points, self.triangles[t].corners)
    }

    /// Triangle `t`'s circumcentre from `points`, wrapped.
    #[inline]
    pub fn circumcentre_of(&self, points: &[Vec2], t: usize) -> Vec2 {
        circumcentre_at(self.periodic_box, points, self.triangles[t].corners)
    }

    /// Recomputes every circumcentre from `points` (in parallel; each
    /// triangle's from its own corners, so the result is the serial one).
    pub fn update_circumcentres(&mut self, points: &[Vec2]) {
        let bx = self.periodic_box;
        self.triangles
            .par_chunks_mut(TRIANGLE_CHUNK)
            .for_each(|triangles| {
                crate::lanes::dispatch(Circumcentres {
                    periodic_box: bx,
                    points,
                    triangles,
                })
            });
    }

    /// The squared circumradius of triangle `t` (from its stored
    /// circumcentre to its first corner).
    #[inline]
    pub(super) fn radius2(&self, points: &[Vec2], t: usize) -> f64 {
        let tri = &self.triangles[t];
        self.periodic_box
            .delta(tri.circumcentre, points[tri.corners[0] as usize])
            .norm_squared()
    }

    /// The in-circle test, the one of this module: whether `point` lies
    /// inside the circle of triangle `t` of squared radius `r2`, by
    /// [`IN_CIRCLE_TOLERANCE`].
    #[inline]
    pub(super) fn inside(&self, t: usize, r2: f64, point: Vec2) -> bool {
        let h = self.triangles[t].circumcentre;
        self.periodic_box.delta(h, point).norm_squared() < r2 * (1.0 - IN_CIRCLE_TOLERANCE)
    }

    /// Whether `point` lies inside the circumcircle of triangle `t` (its
    /// stored circumcentre).
    pub fn in_circumcircle(&self, points: &[Vec2], t: usize, point: Vec2) -> bool {
        self.inside(t, self.radius2(points, t), point)
    }

    /// The corner of the neighbouring triangle across edge `k` of `t`.
    #[inline]
    pub(super) fn opposite(&self, t: usize, k: usize) -> usize {
        let (nt, ne) = self.triangles[t].neighbours[k].get();
        self.triangles[nt as usize].corners[(ne as usize + 2) % 3] as usize
    }

    /// Whether the corner opposite edge `k` of triangle `t`, in the
    /// neighbouring triangle, lies inside `t`'s circumcircle: through the
    /// stored circumcentre ([`PeriodicDelaunay::in_circumcircle`]), or, for
    /// a triangle whose circle is wide ([`wide_circle`]: the minimum images
    /// around its wrapped centre are not the true vectors), by the
    /// in-circle determinant on the four corners as one periodic copy.
    #[inline]
    pub fn edge_fails(&self, points: &[Vec2], t: usize, k: usize) -> bool {
        let corners = self.corners_of(points, t);
        let [p0, p1, p2] = corners;
        if wide_circle(self.periodic_box, p1 - p0, p2 - p0) {
            // The opposite corner where the neighbour's own copy puts it
            // beside the edge (the minimum image from one corner can be
            // another copy when a triangle spans much of a small box).
            let (u, m) = self.triangles[t].neighbours[k].get();
            let q = self.corners_of(points, u as usize);
            let (m, a) = (m as usize, corners[k]);
            in_circle(p0, p1, p2, a + (q[(m + 2) % 3] - q[(m + 1) % 3]))
        } else {
            self.in_circumcircle(points, t, points[self.opposite(t, k)])
        }
    }

    /// The first edge whose neighbouring corner lies inside the triangle's
    /// circumcircle, as `(triangle, that corner)`.
    /// Searched in parallel; the first in triangle order is returned, as a
    /// serial scan would.
    pub fn first_non_delaunay(&self, points: &[Vec2]) -> Option<(usize, usize)> {
        first_map(
            0,
            self.triangles.len(),
            TRIANGLE_CHUNK,
            || (),
            |_, t| {
                (0..3)
                    .find(|&k| self.edge_fails(points, t, k))
                    .map(|k| (t, self.opposite(t, k)))
            },
        )
    }

    /// Twice the signed area of triangle `t` (positive: counter-clockwise).
    #[inline]
    pub fn orientation(&self, points: &[Vec2], t: usize) -> f64 {
        let [p0, p1, p2] = self.corners_of(points, t);
        polygon::cross(p1 - p0, p2 - p0)
    }

    /// The edges that fail the in-circle test, into `queue` (cleared
    /// first) in triangle order as `(t, k)` ([`PeriodicDelaunay::edge_fails`], the radius
    /// computed once), and whether some triangle is inverted or flat
    /// ([`PeriodicDelaunay::orientation`] `<= 0`, which the upkeep needs
    /// whenever an edge fails): one parallel pass over chunks of triangles,
    /// each chunk into its own list of `parts`, joined in order, so the
    /// list is the serial scan's. The caller keeps `parts` and `queue`, so
    /// that a step allocates nothing once they have grown.
    pub fn failing_edges(
        &self,
        points: &[Vec2],
        parts: &mut Vec<Vec<(u32, u8)>>,
        queue: &mut Vec<(u32, u8)>,
    ) -> bool {
        let nt = self.triangles.len();
        let chunk = TRIANGLE_CHUNK;
        parts.resize_with(nt.div_ceil(chunk), Vec::new);
        let inverted = parts
            .par_iter_mut()
            .enumerate()
            .map(|(c, part)| {
                part.clear();
                let first = c * chunk;
                crate::lanes::dispatch(FailingEdges {
                    delaunay: self,
                    points,
                    triangle: move |i| first + i,
                    count: chunk.min(nt - first),
                    part,
                })
            })
            .reduce(|| false, |a, b| a || b);
        queue.clear();
        for part in parts.iter() {
            queue.extend_from_slice(part);
        }
        inverted
    }

    /// The edges of `triangles` that fail the in-circle test, into `queue`
    /// (cleared first) as `(t, k)` in the order of `triangles`, then of `k`
    /// ([`PeriodicDelaunay::edge_fails`], in lanes as the global pass), and
    /// whether one of `triangles` is inverted or flat.
    pub fn failing_edges_of(
        &self,
        points: &[Vec2],
        triangles: &[u32],
        queue: &mut Vec<(u32, u8)>,
    ) -> bool {
        queue.clear();
        crate::lanes::dispatch(FailingEdges {
            delaunay: self,
            points,
            triangle: move |i| triangles[i] as usize,
            count: triangles.len(),
            part: queue,
        })
    }

    /// Lawson's flips, starting from the failing edges `queue` (in the
    /// order of [`PeriodicDelaunay::failing_edges`]; used up), until every
    /// edge they reach is locally Delaunay; returns the number of flips and
    /// appends the two triangles of each flip to `touched`. `None` (and a triangulation
    /// that the caller must rebuild) when a flip would invert a triangle, a
    /// flip would touch a triangle twice (tiny periodic systems), or it
    /// does not converge. The caller refuses inverted triangles before.
    pub fn repair_by_flips(
        &mut self,
        points: &[Vec2],
        queue: &mut Vec<(u32, u8)>,
        touched: &mut Vec<u32>,
    ) -> Option<u64> {
        let nt = self.triangles.len();
        let mut flips = 0;
        while let Some((t, k)) = queue.pop() {
            let (t, k) = (t as usize, k as usize);
            if !self.edge_fails(points, t, k) {
                continue;
            }
            if flips > 10 * nt || !self.flip(points, t, k) {
                return None;
            }
            flips += 1;
            let u = self.triangles[t].neighbours[2].get().0 as usize;
            touched.extend([t as u32, u as u32]);
            for x in [t, u] {
                for e in 0..3 {
                    queue.push((x as u32, e as u8));
                }
            }
        }
        Some(flips as u64)
    }

    /// Whether every edge is locally Delaunay after flips that changed only
    /// the triangles `touched`, the rest having passed
    /// [`PeriodicDelaunay::failing_edges`]: only the edges of the touched triangles
    /// can fail, tested from both sides. An edge of an untouched triangle
    /// whose neighbour is untouched has its scanned result, and a failing
    /// one would have been flipped, so this equals a full scan's answer.
    pub fn locally_delaunay(&self, points: &[Vec2], touched: &[u32]) -> bool {
        touched.iter().all(|&t| {
            let t = t as usize;
            (0..3).all(|k| {
                let (u, m) = self.triangles[t].neighbours[k].get();
                !self.edge_fails(points, t, k) && !self.edge_fails(points, u as usize, m as usize)
            })
        })
    }

    /// Flips edge `k` of triangle `t`: `t = (a, b, c)` and its neighbour
    /// `u = (b, a, d)` become `t = (c, a, d)` and `u = (d, b, c)`, their
    /// shared edge `c - d` being edge 2 of both. Refused (nothing changed)
    /// when a new triangle would not be counter-clockwise or the outer
    /// neighbours include `t` or `u`.
    pub fn flip(&mut self, points: &[Vec2], t: usize, k: usize) -> bool {
        let tri = self.triangles[t].clone();
        let (u, m) = tri.neighbours[k].get();
        let (u, m) = (u as usize, m as usize);
        if u == t {
            return false;
        }
        let other = self.triangles[u].clone();
        let (a, b, c) = (
            tri.corners[k],
            tri.corners[(k + 1) % 3],
            tri.corners[(k + 2) % 3],
        );
        let d = other.corners[(m + 2) % 3];
        let n_bc = tri.neighbours[(k + 1) % 3];
        let n_ca = tri.neighbours[(k + 2) % 3];
        let n_ad = other.neighbours[(m + 1) % 3];
        let n_db = other.neighbours[(m + 2) % 3];
        if [n_bc, n_ca, n_ad, n_db]
            .iter()
            .any(|side| [t, u].contains(&(side.get().0 as usize)))
        {
            return false;
        }
        let bx = self.periodic_box;
        let (pa, pb, pc, pd) = (
            points[a as usize],
            points[b as usize],
            points[c as usize],
            points[d as usize],
        );
        // Orientation of the new triangles from minimum images around c.
        let (ra, rb, rd) = (bx.delta(pc, pa), bx.delta(pc, pb), bx.delta(pc, pd));
        if polygon::cross(ra, rd) <= 0.0 || polygon::cross(rb - rd, -rd) <= 0.0 {
            return false;
        }
        {
            let t_new = &mut self.triangles[t];
            t_new.corners = [c, a, d];
            t_new.neighbours = [n_ca, n_ad, Side::new(u as u32, 2)];
        }
        {
            let u_new = &mut self.triangles[u];
            u_new.corners = [d, b, c];
            u_new.neighbours = [n_db, n_bc, Side::new(t as u32, 2)];
        }
        for (owner, edge, side) in [(t, 0u8, n_ca), (t, 1, n_ad), (u, 0, n_db), (u, 1, n_bc)] {
            let (x, e) = side.get();
            self.triangles[x as usize].neighbours[e as usize] = Side::new(owner as u32, edge);
        }
        for x in [t, u] {
            self.triangles[x].circumcentre = self.circumcentre_of(points, x);
        }
        true
    }
}

/// Whether the counter-clockwise triangle with corners `0`, `b`, `c`
/// (relative to its first corner) is a needle with a wide circle: every
/// edge shorter than a quarter `q` of the box's shorter side, the
/// circumradius at least `q` (from `R^2 = |b|^2 |c|^2 |b - c|^2 / (2 b x
/// c)^2`, with no division). Such a circle is wider than minimum images
/// can measure from its wrapped centre (a distance past half the box folds
/// back), so the distance test would call corners far outside it inside
/// (a dying cell's needle, whose circle spans the box, failed edges that
/// were Delaunay, the flip was refused, and the whole triangulation was
/// made again: 463 times in a cycling SPV of N = 300 over 60000 steps),
/// while its short edges keep the minimum images of its corners and its
/// neighbours' true. A Delaunay triangle of a tissue of more than a few
/// dozen cells is never wide; a triangle with a longer edge (a box of a
/// few cells, where no minimum image is safe) or one turned over or
/// flattened (`b x c <= 0`, which the upkeep rebuilds anyway) is not
/// called wide, so the distance test stays theirs.
#[inline]
pub(super) fn wide_circle(bx: PeriodicBox, b: Vec2, c: Vec2) -> bool {
    let (b2, c2, bc2) = (b.norm_squared(), c.norm_squared(), (b - c).norm_squared());
    wide_from(polygon::cross(b, c), [b2, c2, bc2], quarter_squared(bx))
}

/// [`wide_circle`] from the triangle's twice signed area, its squared edges
/// `[|b|^2, |c|^2, |b - c|^2]` and `q^2` ([`quarter_squared`]): the one
/// predicate, which the lanes apply lane by lane.
#[inline]
pub(super) fn wide_from(twice_area: f64, [b2, c2, bc2]: [f64; 3], q2: f64) -> bool {
    twice_area > 0.0
        && b2 < q2
        && c2 < q2
        && bc2 < q2
        && b2 * c2 * bc2 >= 4.0 * q2 * twice_area * twice_area
}

/// `(L / 4)^2` for the box's shorter side `L`: [`wide_circle`]'s bound,
/// written once for the lanes, which test four triangles against it.
#[inline]
pub(super) fn quarter_squared(bx: PeriodicBox) -> f64 {
    let quarter = 0.25 * bx.lx().min(bx.ly());
    quarter * quarter
}

/// Whether `d` lies strictly inside the circle through the
/// counter-clockwise `a`, `b`, `c` (the in-circle determinant, on
/// coordinates relative to `d`): the test of wide circles and of the
/// local edits' ears, which have no stored circumcentre.
pub(super) fn in_circle(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let (a, b, c) = (a - d, b - d, c - d);
    let lift = |v: Vec2| v.norm_squared();
    lift(a) * polygon::cross(b, c) + lift(b) * polygon::cross(c, a) + lift(c) * polygon::cross(a, b)
        > 0.0
}

/// The corners `corners` of a triangle as one periodic copy: corners 1 and
/// 2 as minimum images relative to corner 0.
#[inline]
fn corners_at(bx: PeriodicBox, points: &[Vec2], corners: [u32; 3]) -> [Vec2; 3] {
    let c = corners.map(|i| points[i as usize]);
    [
        c[0],
        c[0] + bx.delta(c[0], c[1]),
        c[0] + bx.delta(c[0], c[2]),
    ]
}

/// The circumcentre of the triangle with corners `corners`, wrapped.
#[inline]
pub(super) fn circumcentre_at(bx: PeriodicBox, points: &[Vec2], corners: [u32; 3]) -> Vec2 {
    let [p0, p1, p2] = corners_at(bx, points, corners);
    bx.wrap(p0 + circumcentre(p1 - p0, p2 - p0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A needle met in a cycling SPV (N = 300, seed 11, a dying cell's
    /// triangle `(a, b, c)` and the corner `d` across its edge `a - b`):
    /// its true circumradius is about 13.6, past half the box (8.66), so
    /// the distance test through the wrapped centre calls `d` inside;
    /// exact rational arithmetic puts `d` outside (the in-circle
    /// determinant is -4.76e-5, a sum of terms of order 7e-3, far above
    /// their rounding). The circle is wide, and the determinant in floating
    /// point gives the exact answer.
    #[test]
    fn a_wide_circle_is_tested_by_the_determinant() {
        let l = 300f64.sqrt();
        let bx = PeriodicBox::new(l, l);
        let points = [
            Vec2::new(0.31126565869064127, 12.249145199115572),
            Vec2::new(0.34890137113704406, 12.257798052438131),
            Vec2::new(0.2762717505810842, 12.241201216891879),
            Vec2::new(0.38888603539886824, 11.80181445921253),
        ];
        let [a, b, c] = corners_at(bx, &points, [0, 1, 2]);
        let d = a + bx.delta(a, points[3]);
        assert!(polygon::cross(b - a, c - a) > 0.0);
        let h = circumcentre_at(bx, &points, [0, 1, 2]);
        let r2 = bx.delta(h, a).norm_squared();
        assert!(bx.delta(h, d).norm_squared() < r2 * (1.0 - IN_CIRCLE_TOLERANCE));
        assert!(wide_circle(bx, b - a, c - a));
        assert!(!in_circle(a, b, c, d));
        // A fat triangle of the same tissue is not wide, and the
        // determinant agrees with the distance test on it.
        let fat = [a, a + Vec2::new(1.0, 0.1), a + Vec2::new(0.4, 0.9)];
        assert!(!wide_circle(bx, fat[1] - a, fat[2] - a));
        assert!(in_circle(fat[0], fat[1], fat[2], a + Vec2::new(0.5, 0.4)));
        assert!(!in_circle(fat[0], fat[1], fat[2], a + Vec2::new(1.5, 1.5)));
        // A triangle of a box of a few cells (40 cells thinned by removals,
        // `random_insertions_and_removals_keep_it_delaunay`) with a circle
        // of radius 8.6 and an edge of 6 in a box of 6.3: no minimum image
        // is safe there, and it keeps the distance test (the determinant
        // on the images it would take called a Delaunay edge failing).
        let small = PeriodicBox::new(40f64.sqrt(), 40f64.sqrt());
        let (b, c) = (Vec2::new(2.2376, -0.5334), Vec2::new(-3.1355, 2.0901));
        assert!(!wide_circle(small, b, c));
    }
}
