//! Periodic Delaunay triangulation of points in a [`PeriodicBox`], built with
//! spade from ghost images of the points, and its dual (Voronoi) adjacency.
//!
//! Method: every point is inserted together with those of its eight periodic
//! images that lie within `margin` of the box. A triangle of the ghost
//! triangulation is a true periodic Delaunay triangle when its circumcircle
//! lies inside the region covered by the ghosts (circumcentre in the box and
//! circumradius below `margin`). Of the copies of one periodic triangle we keep
//! exactly one: the copy whose circumcentre falls in the box, decided by
//! integer image shifts so that floating-point rounding cannot keep two copies
//! or none. The result is validated (`F = 2N` on the torus, every directed edge
//! has its reverse); if the margin was too thin it is rebuilt with the full
//! 3 x 3 tiling.

use crate::{PeriodicBox, Vec2};

mod edit;
mod upkeep;
mod upkeep_lanes;

use rayon::prelude::*;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};
use std::collections::HashMap;
use thiserror::Error;
pub use upkeep::IN_CIRCLE_TOLERANCE;
pub(crate) use upkeep::TRIANGLE_CHUNK;

/// Failure to build a periodic triangulation.
#[derive(Debug, Error, PartialEq)]
pub enum DelaunayError {
    /// spade rejected a point (NaN or too large a coordinate).
    #[error("point {index} at ({x}, {y}) cannot be triangulated: {reason}")]
    BadPoint {
        /// Index of the offending point.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
        /// spade's reason.
        reason: String,
    },
    /// The points do not form a valid periodic triangulation (too few points,
    /// or points so sparse that a circumcircle exceeds the 3 x 3 tiling).
    #[error("no valid periodic Delaunay triangulation: {0}")]
    Invalid(String),
}

/// One triangle of a periodic triangulation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Triangle {
    /// Point indices of the three corners, counter-clockwise.
    pub corners: [u32; 3],
    /// The circumcentre, wrapped into the box.
    pub circumcentre: Vec2,
    /// For each edge `k` (corner `k` to corner `k+1`): the triangle on its
    /// other side and the index of the same edge (reversed) in that triangle.
    pub neighbours: [Side; 3],
}

/// An edge of a triangle named from across it: triangle `t`, edge `k`,
/// packed as `t << 2 | k` in 4 bytes where `(u32, u8)` takes 8 (a triangle
/// is 40 bytes instead of 56; the SPV's step reads every triangle several
/// times, and at N = 100000 its data no longer fits the cache). Written to
/// and read from checkpoints as the pair `(t, k)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Side(u32);

impl Side {
    /// Edge `k` (0, 1 or 2) of triangle `t` (below 2^30).
    #[inline]
    pub fn new(t: u32, k: u8) -> Self {
        debug_assert!(t < 1 << 30 && k < 3);
        Side(t << 2 | u32::from(k))
    }

    /// `(triangle, edge)`.
    #[inline]
    pub fn get(self) -> (u32, u8) {
        (self.0 >> 2, (self.0 & 3) as u8)
    }
}

impl serde::Serialize for Side {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.get().serialize(serializer)
    }
}

impl<'de> serde::Deserialize<'de> for Side {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let (t, k) = <(u32, u8)>::deserialize(deserializer)?;
        if t >= 1 << 30 || k > 2 {
            return Err(serde::de::Error::custom(format!(
                "triangle side ({t}, {k}): the triangle must be below 2^30, the edge 0, 1 or 2"
            )));
        }
        Ok(Side::new(t, k))
    }
}

/// A periodic Delaunay triangulation: `2 N` triangles for `N` points.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct PeriodicDelaunay {
    /// The box.
    pub periodic_box: PeriodicBox,
    /// The points (wrapped into the box).
    pub points: Vec<Vec2>,
    /// The triangles.
    pub triangles: Vec<Triangle>,
}

#[derive(Clone, Copy)]
struct Site {
    position: Point2<f64>,
    id: u32,
    shift: [i32; 2],
}

impl HasPosition for Site {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.position
    }
}

impl PeriodicDelaunay {
    /// Triangulates `points` (any finite coordinates; they are wrapped) in
    /// `periodic_box`. Needs at least 3 points; a handful of points in a large
    /// box may have no valid periodic triangulation and gets an error.
    pub fn new(periodic_box: PeriodicBox, points: &[Vec2]) -> Result<Self, DelaunayError> {
        if points.len() < 3 {
            return Err(DelaunayError::Invalid(format!(
                "{} points, need at least 3",
                points.len()
            )));
        }
        for (index, p) in points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(DelaunayError::BadPoint {
                    index,
                    x: p.x,
                    y: p.y,
                    reason: "not finite".into(),
                });
            }
        }
        let points: Vec<Vec2> = points.iter().map(|&p| periodic_box.wrap(p)).collect();
        let thin = 4.0 * (periodic_box.area() / points.len() as f64).sqrt();
        let full = periodic_box.lx().max(periodic_box.ly());
        match Self::with_margin(periodic_box, &points, thin.min(full)) {
            Ok(t) => Ok(t),
            Err(_) if thin < full => Self::with_margin(periodic_box, &points, full),
            Err(e) => Err(e),
        }
    }

    fn with_margin(bx: PeriodicBox, points: &[Vec2], margin: f64) -> Result<Self, DelaunayError> {
        let (lx, ly) = (bx.lx(), bx.ly());
        let mut sites = Vec::with_capacity(points.len() * 3);
        for (id, p) in points.iter().enumerate() {
            for sx in -1..=1 {
                for sy in -1..=1 {
                    let q = Vec2::new(p.x + sx as f64 * lx, p.y + sy as f64 * ly);
                    if q.x >= -margin && q.x < lx + margin && q.y >= -margin && q.y < ly + margin {
                        sites.push(Site {
                            position: Point2::new(q.x, q.y),
                            id: id as u32,
                            shift: [sx, sy],
                        });
                    }
                }
            }
        }
        let dt = DelaunayTriangulation::<Site>::bulk_load(sites).map_err(|e| {
            DelaunayError::BadPoint {
                index: 0,
                x: f64::NAN,
                y: f64::NAN,
                reason: format!("{e:?}"),
            }
        })?;

        let mut triangles = Vec::with_capacity(2 * points.len());
        let mut shifts = Vec::with_capacity(2 * points.len());
        for face in dt.inner_faces() {
            let s = face.vertices().map(|v| *v.data());
            // Canonical corner: the one with the smallest id, so both copies of
            // a periodic triangle compute the same numbers.
            let k0 = (0..3).min_by_key(|&k| s[k].id).unwrap_or(0);
            let [a, b, c] = [s[k0], s[(k0 + 1) % 3], s[(k0 + 2) % 3]];
            let ra = points[a.id as usize];
            let rel = |t: &Site| {
                points[t.id as usize] - ra
                    + Vec2::new(
                        (t.shift[0] - a.shift[0]) as f64 * lx,
                        (t.shift[1] - a.shift[1]) as f64 * ly,
                    )
            };
            let cc = circumcentre(rel(&b), rel(&c));
            let w = ra + cc;
            let want = [-(w.x / lx).floor() as i32, -(w.y / ly).floor() as i32];
            if a.shift != want {
                continue;
            }
            if cc.norm() >= margin {
                return Err(DelaunayError::Invalid(format!(
                    "circumradius {:.3} exceeds the ghost margin {margin:.3}",
                    cc.norm()
                )));
            }
            shifts.push(s.map(|t| t.shift));
            triangles.push(Triangle {
                corners: s.map(|t| t.id),
                circumcentre: bx.wrap(w),
                neighbours: [Side::new(0, 0); 3],
            });
        }
        if triangles.len() != 2 * points.len() {
            return Err(DelaunayError::Invalid(format!(
                "{} triangles for {} points (a torus needs exactly 2N)",
                triangles.len(),
                points.len()
            )));
        }
        link_neighbours(&mut triangles, &shifts)?;
        Ok(Self {
            periodic_box: bx,
            points: points.to_vec(),
            triangles,
        })
    }

    /// Renumbers the triangles in order of their smallest corner (stably),
    /// so that when the points are numbered along a space-filling curve a
    /// point's triangles lie near it and near its neighbours' in memory;
    /// spade's faces come in the order of its insertion sweep, which
    /// scatters them (the SPV at N = 100000 cost twice its per-cell cost
    /// at 3000 that way). The triangulation is the same.
    pub fn sort_by_corner(&mut self) {
        let mut order: Vec<u32> = (0..self.triangles.len() as u32).collect();
        order.sort_by_key(|&t| self.triangles[t as usize].corners.iter().min().copied());
        let mut number = vec![0u32; order.len()];
        for (new, &old) in order.iter().enumerate() {
            number[old as usize] = new as u32;
        }
        self.triangles = order
            .iter()
            .map(|&old| {
                let mut tri = self.triangles[old as usize].clone();
                for side in &mut tri.neighbours {
                    let (t, k) = side.get();
                    *side = Side::new(number[t as usize], k);
                }
                tri
            })
            .collect();
    }

    /// Renumbers the points (new point `i` is old point `order[i]`, a
    /// permutation) without triangulating again: the same triangles, their
    /// corners renamed (each keeps its counter-clockwise rotation, so edge
    /// `k` and the neighbours stay), then numbered by their smallest corner
    /// as [`PeriodicDelaunay::sort_by_corner`] does.
    pub fn reorder_points(&mut self, order: &[u32]) {
        let new = crate::order::inverse(order);
        self.points = crate::order::gather(&self.points, order);
        for tri in &mut self.triangles {
            tri.corners = tri.corners.map(|c| new[c as usize]);
        }
        self.sort_by_corner();
    }

    /// For each point, the triangles around it in counter-clockwise order
    /// (the vertices of its Voronoi cell, counter-clockwise).
    pub fn triangles_around_points(&self) -> Result<Vec<Vec<u32>>, DelaunayError> {
        Ok(self
            .corners_around_points()?
            .into_iter()
            .map(|ring| ring.into_iter().map(|(t, _)| t).collect())
            .collect())
    }

    /// [`PeriodicDelaunay::triangles_around_points`] with, for each triangle,
    /// which of its corners the point is.
    pub fn corners_around_points(&self) -> Result<Vec<Vec<(u32, u8)>>, DelaunayError> {
        let n = self.points.len();
        let mut first: Vec<Option<(u32, u8)>> = vec![None; n];
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                first[tri.corners[k] as usize].get_or_insert((t as u32, k as u8));
            }
        }
        // Each ring is traced alone: in parallel, collected in point order.
        first
            .into_par_iter()
            .enumerate()
            .with_min_len(256)
            .map(|(p, start)| {
                let start = start.ok_or_else(|| {
                    DelaunayError::Invalid(format!("point {p} is in no triangle"))
                })?;
                let mut ring = Vec::with_capacity(8);
                self.trace_ring(p, start, &mut ring)?;
                Ok(ring)
            })
            .collect()
    }

    /// The ring of point `p` (its triangles counter-clockwise and its corner
    /// in each) into `ring`, traced from `(triangle, corner)` `from` and
    /// started at the first of them in triangle order, as in
    /// [`PeriodicDelaunay::corners_around_points`], so that a ring traced
    /// again after flips is the one a full rebuild gives.
    pub fn trace_ring(
        &self,
        p: usize,
        from: (u32, u8),
        ring: &mut Vec<(u32, u8)>,
    ) -> Result<(), DelaunayError> {
        ring.clear();
        let (mut t, mut k) = from;
        loop {
            ring.push((t, k));
            // Next triangle counter-clockwise around corner k of t: across
            // the edge from corner k+2 to corner k; in the neighbour that
            // edge runs from our point, so our point is its start corner.
            (t, k) = self.triangles[t as usize].neighbours[(k as usize + 2) % 3].get();
            if (t, k) == from {
                break;
            }
            if ring.len() > 3 * self.points.len() {
                return Err(DelaunayError::Invalid(format!(
                    "the triangles around point {p} do not close"
                )));
            }
        }
        let first = (0..ring.len()).min_by_key(|&m| ring[m]).unwrap_or(0);
        ring.rotate_left(first);
        Ok(())
    }
}

/// Circumcentre of the triangle `(0, b, c)`.
pub(crate) fn circumcentre(b: Vec2, c: Vec2) -> Vec2 {
    let d = 2.0 * (b.x * c.y - b.y * c.x);
    let (b2, c2) = (b.norm_squared(), c.norm_squared());
    Vec2::new(c.y * b2 - b.y * c2, b.x * c2 - c.x * b2) / d
}

type EdgeKey = (u32, u32, [i32; 2]);

/// Links each triangle edge to its reverse; `shifts[t]` are the image
/// shifts of triangle `t`'s corners in the copy that was kept, which tell
/// apart edges between the same two points through different images.
fn link_neighbours(
    triangles: &mut [Triangle],
    shifts: &[[[i32; 2]; 3]],
) -> Result<(), DelaunayError> {
    let key = |t: usize, tri: &Triangle, k: usize| -> EdgeKey {
        let (i, j) = (k, (k + 1) % 3);
        let sh = &shifts[t];
        let d = [sh[j][0] - sh[i][0], sh[j][1] - sh[i][1]];
        (tri.corners[i], tri.corners[j], d)
    };
    let mut edges: HashMap<EdgeKey, Side> = HashMap::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            if edges
                .insert(key(t, tri, k), Side::new(t as u32, k as u8))
                .is_some()
            {
                return Err(DelaunayError::Invalid(format!(
                    "directed edge {:?} appears twice",
                    key(t, tri, k)
                )));
            }
        }
    }
    for (t, tri) in triangles.iter_mut().enumerate() {
        for k in 0..3 {
            let (i, j, d) = key(t, tri, k);
            let reverse = (j, i, [-d[0], -d[1]]);
            let other = edges
                .get(&reverse)
                .ok_or_else(|| DelaunayError::Invalid(format!("edge {i}->{j} has no reverse")))?;
            tri.neighbours[k] = *other;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    pub(super) fn random_points(n: usize, l: f64, seed: u64) -> Vec<Vec2> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        (0..n)
            .map(|_| Vec2::new(rng.random_range(0.0..l), rng.random_range(0.0..l)))
            .collect()
    }

    #[test]
    fn triangulation_is_periodic_delaunay() {
        for (n, seed) in [(16, 1), (50, 2), (300, 3)] {
            let l = (n as f64).sqrt();
            let bx = PeriodicBox::new(l, l);
            let pts = random_points(n, l, seed);
            let dt = PeriodicDelaunay::new(bx, &pts).unwrap();
            assert_eq!(dt.triangles.len(), 2 * n);
            // Empty circumcircles, tested by brute force over all images.
            for tri in &dt.triangles {
                let c = tri.circumcentre;
                let r = bx.delta(c, pts[tri.corners[0] as usize]).norm();
                for (i, p) in pts.iter().enumerate() {
                    if tri.corners.contains(&(i as u32)) {
                        continue;
                    }
                    assert!(
                        bx.delta(c, *p).norm() > r - 1e-9,
                        "point {i} inside circumcircle"
                    );
                }
            }
            // Voronoi areas sum to the box area.
            let rings = dt.triangles_around_points().unwrap();
            let total: f64 = rings
                .iter()
                .enumerate()
                .map(|(p, ring)| {
                    let poly: Vec<Vec2> = ring
                        .iter()
                        .map(|&t| bx.delta(pts[p], dt.triangles[t as usize].circumcentre))
                        .collect();
                    crate::polygon::area(&poly)
                })
                .sum();
            assert!(
                (total - bx.area()).abs() < 1e-9 * bx.area(),
                "{total} vs {}",
                bx.area()
            );
        }
    }

    #[test]
    fn a_side_is_written_as_its_pair_and_a_bad_one_is_refused() {
        let side = Side::new(123_456, 2);
        assert_eq!(side.get(), (123_456, 2));
        let text = serde_json::to_string(&side).unwrap();
        assert_eq!(text, "[123456,2]");
        assert_eq!(serde_json::from_str::<Side>(&text).unwrap(), side);
        for bad in ["[1073741824,0]", "[5,3]"] {
            let e = serde_json::from_str::<Side>(bad).unwrap_err().to_string();
            assert!(e.contains("triangle side"), "{bad}: {e}");
        }
    }

    #[test]
    fn rectangular_box() {
        let bx = PeriodicBox::new(20.0, 5.0);
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let pts: Vec<Vec2> = (0..100)
            .map(|_| Vec2::new(rng.random_range(0.0..20.0), rng.random_range(0.0..5.0)))
            .collect();
        let dt = PeriodicDelaunay::new(bx, &pts).unwrap();
        assert_eq!(dt.triangles.len(), 200);
    }

    #[test]
    fn rejects_nan() {
        let bx = PeriodicBox::new(4.0, 4.0);
        let mut pts = random_points(16, 4.0, 5);
        pts[3].x = f64::NAN;
        assert!(matches!(
            PeriodicDelaunay::new(bx, &pts),
            Err(DelaunayError::BadPoint { index: 3, .. })
        ));
    }
}
