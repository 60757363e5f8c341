//! The two per-triangle passes of the Delaunay upkeep after every move, in
//! lanes of four triangles: the circumcentres
//! ([`PeriodicDelaunay::update_circumcentres`]) and the in-circle test of
//! every edge ([`PeriodicDelaunay::failing_edges`]).
//!
//! Each lane performs the scalar pass's operations for its triangle in the
//! same order (the comparisons and the wrap into the box are then made on
//! each lane's value as the scalar code makes them), so the results are
//! the scalar ones bit for bit (`lanes_are_the_scalar_upkeep` below and
//! `tests/lanes.rs`); triangles left over take the scalar pass.

use super::upkeep::{circumcentre_at, quarter_squared, wide_from, IN_CIRCLE_TOLERANCE};
use super::{PeriodicDelaunay, Triangle};
use crate::lanes::{each, Kernel, Lanes, F4, LANES, V4};
use crate::periodic_box::PeriodicBox;
use crate::Vec2;

/// Circumcentres of the triangles of one chunk, as a [`Kernel`].
pub(super) struct Circumcentres<'a> {
    pub periodic_box: PeriodicBox,
    pub points: &'a [Vec2],
    pub triangles: &'a mut [Triangle],
}

impl Kernel for Circumcentres<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let (bx, points) = (self.periodic_box, self.points);
        let mut four = self.triangles.chunks_exact_mut(LANES);
        for tris in &mut four {
            let corner = |i: usize| V4::from_fn(lanes, |l| points[tris[l].corners[i] as usize]);
            // corners_at: corners 1 and 2 unwrapped around corner 0.
            let p0 = corner(0);
            let p1 = p0.plus(corner(1).minus(p0).min_image(bx));
            let p2 = p0.plus(corner(2).minus(p0).min_image(bx));
            let (b, c) = (p1.minus(p0), p2.minus(p0));
            // circumcentre(b, c)
            let d = 2.0 * (b.x * c.y - b.y * c.x);
            let (b2, c2) = (b.norm_squared(), c.norm_squared());
            let h = V4 {
                x: c.y * b2 - b.y * c2,
                y: b.x * c2 - c.x * b2,
            }
            .over(d);
            let unwrapped = p0.plus(h).to_array();
            for (tri, h) in tris.iter_mut().zip(unwrapped) {
                tri.circumcentre = bx.wrap(h);
            }
        }
        for tri in four.into_remainder() {
            tri.circumcentre = circumcentre_at(bx, points, tri.corners);
        }
    }
}

/// The failing edges of the triangles `triangle(i)`, `i` in `0..count`
/// (a chunk of the global pass, `first + i`, or the triangles around a
/// block of cells that moved alone), as a [`Kernel`]: appended to `part` as
/// `(t, k)` in that order; returns whether one of the triangles is
/// inverted or flat ([`PeriodicDelaunay::orientation`] `<= 0`), which the
/// upkeep needs whenever an edge fails (a pass of its own before).
pub(super) struct FailingEdges<'a, T: Fn(usize) -> usize> {
    pub delaunay: &'a PeriodicDelaunay,
    pub points: &'a [Vec2],
    pub triangle: T,
    pub count: usize,
    pub part: &'a mut Vec<(u32, u8)>,
}

impl<T: Fn(usize) -> usize> Kernel for FailingEdges<'_, T> {
    type Output = bool;
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) -> bool {
        let (dt, points) = (self.delaunay, self.points);
        let bx = dt.periodic_box;
        let q2 = quarter_squared(bx);
        let mut inverted = false;
        let mut i = 0;
        while i + LANES <= self.count {
            let t = |l: usize| (self.triangle)(i + l);
            let h = V4::from_fn(lanes, |l| dt.triangles[t(l)].circumcentre);
            let corner =
                |k: usize| V4::from_fn(lanes, |l| points[dt.triangles[t(l)].corners[k] as usize]);
            let p0 = corner(0);
            // radius2: from the circumcentre to corner 0.
            let r2 = p0.minus(h).min_image(bx).norm_squared();
            // orientation: corners 1 and 2 unwrapped around corner 0.
            let b = p0.plus(corner(1).minus(p0).min_image(bx)).minus(p0);
            let c = p0.plus(corner(2).minus(p0).min_image(bx)).minus(p0);
            let area = b.x * c.y - b.y * c.x;
            let twice_area = area.to_array();
            // wide_circle, as the scalar test computes it; one comparison
            // of the four lanes first, since a wide circle is rare.
            let (b2, c2, bc2) = (
                b.norm_squared(),
                c.norm_squared(),
                b.minus(c).norm_squared(),
            );
            let spread = b2 * c2 * bc2;
            let bound = F4::splat(lanes, 4.0 * q2) * area * area;
            let wide = if spread.any_outside(bound) {
                let (b2, c2, bc2) = (b2.to_array(), c2.to_array(), bc2.to_array());
                each(|l| wide_from(twice_area[l], [b2[l], c2[l], bc2[l]], q2))
            } else {
                [false; LANES]
            };
            inverted |= twice_area.iter().any(|&a| a <= 0.0);
            let threshold = (r2 * (1.0 - IN_CIRCLE_TOLERANCE)).to_array();
            let mut distances = [[0.0; LANES]; 3];
            for (k, d) in distances.iter_mut().enumerate() {
                *d = V4::from_fn(lanes, |l| points[dt.opposite(t(l), k)])
                    .minus(h)
                    .min_image(bx)
                    .norm_squared()
                    .to_array();
            }
            for l in 0..LANES {
                if wide[l] {
                    for k in 0..3 {
                        if dt.edge_fails(points, t(l), k) {
                            self.part.push((t(l) as u32, k as u8));
                        }
                    }
                    continue;
                }
                for (k, d) in distances.iter().enumerate() {
                    if d[l] < threshold[l] {
                        self.part.push((t(l) as u32, k as u8));
                    }
                }
            }
            i += LANES;
        }
        for i in i..self.count {
            let t = (self.triangle)(i);
            for k in 0..3 {
                if dt.edge_fails(points, t, k) {
                    self.part.push((t as u32, k as u8));
                }
            }
            inverted |= dt.orientation(points, t) <= 0.0;
        }
        inverted
    }
}

#[cfg(test)]
mod tests {
    use super::super::upkeep::wide_circle;
    use crate::delaunay::PeriodicDelaunay;
    use crate::lanes::{force, Path};
    use crate::{PeriodicBox, Vec2};
    use rand::{Rng, SeedableRng};

    /// Circumcentres, failing edges and the inverted-triangle flag of the
    /// lanes (over the whole triangulation and over a list) are the scalar
    /// ones, bit for bit, on every path, after moves that leave many edges
    /// failing, some triangles turned over and some needles whose circles
    /// are wide (so the test sees hits in every lane and corner, and both
    /// in-circle tests).
    #[test]
    fn lanes_are_the_scalar_upkeep() {
        let (mut inversions, mut wide) = (0, 0);
        for (n, seed) in [(300, 3), (301, 4)] {
            let l = (n as f64).sqrt();
            let bx = PeriodicBox::new(l, l);
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            let mut points: Vec<Vec2> = (0..n)
                .map(|_| Vec2::new(rng.random_range(0.0..l), rng.random_range(0.0..l)))
                .collect();
            let mut dt = PeriodicDelaunay::new(bx, &points).unwrap();
            // A fresh triangulation: nothing fails, nothing is inverted.
            let (mut parts, mut queue) = (Vec::new(), Vec::new());
            assert!(!dt.failing_edges(&points, &mut parts, &mut queue));
            assert!(queue.is_empty());
            for p in &mut points {
                *p = bx
                    .wrap(*p + Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)));
            }
            let scalar_centres: Vec<Vec2> = (0..dt.triangles.len())
                .map(|t| dt.circumcentre_of(&points, t))
                .collect();
            for path in Path::available() {
                force(path).unwrap();
                dt.update_circumcentres(&points);
                for (t, h) in scalar_centres.iter().enumerate() {
                    let lanes = dt.triangles[t].circumcentre;
                    assert_eq!(
                        (lanes.x.to_bits(), lanes.y.to_bits()),
                        (h.x.to_bits(), h.y.to_bits()),
                        "{path:?}: triangle {t}"
                    );
                }
                let mut scalar = Vec::new();
                for t in 0..dt.triangles.len() {
                    for k in 0..3 {
                        if dt.edge_fails(&points, t, k) {
                            scalar.push((t as u32, k as u8));
                        }
                    }
                }
                wide += (0..dt.triangles.len())
                    .filter(|&t| {
                        let [p0, p1, p2] = dt.corners_of(&points, t);
                        wide_circle(bx, p1 - p0, p2 - p0)
                    })
                    .count();
                let scalar_inverted =
                    |ts: &[usize]| ts.iter().any(|&t| dt.orientation(&points, t) <= 0.0);
                let inverted = dt.failing_edges(&points, &mut parts, &mut queue);
                assert_eq!(queue, scalar, "{path:?}");
                let all: Vec<usize> = (0..dt.triangles.len()).collect();
                assert_eq!(inverted, scalar_inverted(&all));
                assert!(scalar.len() > 20, "too few failing edges: {}", scalar.len());
                // Over a list (every third triangle, backwards, and one
                // more than a multiple of four): the list's order kept.
                let list: Vec<u32> = (0..dt.triangles.len() as u32).rev().step_by(3).collect();
                let listed: Vec<(u32, u8)> = list
                    .iter()
                    .flat_map(|&t| (0..3u8).map(move |k| (t, k)))
                    .filter(|&(t, k)| dt.edge_fails(&points, t as usize, k as usize))
                    .collect();
                let inverted = dt.failing_edges_of(&points, &list, &mut queue);
                assert_eq!(queue, listed, "{path:?}, listed");
                assert!(listed.len() > 5, "too few listed failing edges");
                let in_list: Vec<usize> = list.iter().map(|&t| t as usize).collect();
                assert_eq!(inverted, scalar_inverted(&in_list));
                // Lane by lane: every group of four alone.
                for four in (0..dt.triangles.len() as u32)
                    .collect::<Vec<_>>()
                    .chunks_exact(4)
                {
                    let inverted = dt.failing_edges_of(&points, four, &mut queue);
                    let four: Vec<usize> = four.iter().map(|&t| t as usize).collect();
                    assert_eq!(inverted, scalar_inverted(&four), "{path:?}, {four:?}");
                    inversions += usize::from(inverted);
                }
            }
        }
        assert!(inversions > 0, "no inverted triangle in any group");
        assert!(wide > 0, "no wide circle: the lanes' other branch untested");
    }
}
