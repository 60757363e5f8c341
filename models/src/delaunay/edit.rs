//! Local edits of a periodic triangulation, for the SPV's divisions and
//! removals: a point is inserted by splitting the triangle that holds it
//! into three and flipping the edges across from it while it lies in the
//! circle beyond (Lawson); a point is taken out by flipping away its
//! edges at ears of its ring that are triangles of the triangulation
//! without it, until three triangles are left around it, and merging
//! those into one. The cost is that of the few triangles around the
//! point, where a fresh triangulation costs the whole tissue (the SPV at
//! N = 30000 with cycling spent most of its step re-triangulating).
//!
//! An edit that meets anything unusual (a point on an edge, a flip that
//! would invert a triangle, a triangle not far smaller than the box, a
//! triangle that is its own neighbour) returns `None`, leaving a
//! triangulation that the caller must replace by a fresh one
//! ([`PeriodicDelaunay::new`]); an edit that returns `Some` has checked
//! every edge it made locally Delaunay, so it never leaves a
//! triangulation that is wrong and believed right.
//!
//! Triangle numbers: an insertion appends two triangles; taking a point
//! out removes two, the last triangles taking their numbers. `touched`
//! lists every triangle whose corners, neighbours or number changed, so
//! that the caller can trace again the rings of their corners (the only
//! rings that changed).

use super::upkeep::{in_circle, wide_circle};
use super::{PeriodicDelaunay, Side, Triangle};
use crate::polygon::cross;
use crate::Vec2;

impl PeriodicDelaunay {
    /// The triangle that holds `point` strictly inside, walked to from
    /// triangle `start` across the edges that have `point` on their right
    /// (corners as minimum images around `point`: the walk is short next
    /// to the box). `None` when the point lies on an edge or the walk does
    /// not end.
    fn locate(&self, points: &[Vec2], start: usize, point: Vec2) -> Option<usize> {
        let bx = self.periodic_box;
        let mut t = start;
        for _ in 0..self.triangles.len() {
            let r = self.triangles[t]
                .corners
                .map(|c| bx.delta(point, points[c as usize]));
            // cross(r_k, r_k+1) > 0: `point` is left of edge k.
            let side = [0, 1, 2].map(|k| cross(r[k], r[(k + 1) % 3]));
            let (k, worst) = (0..3)
                .map(|k| (k, side[k]))
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            if worst > 0.0 {
                return Some(t);
            }
            if worst == 0.0 || worst.is_nan() {
                return None;
            }
            t = self.triangles[t].neighbours[k].get().0 as usize;
        }
        None
    }

    /// Inserts point `p` (in no triangle: new, the last of `points`, or
    /// taken out by [`PeriodicDelaunay::take_point`]) into the triangle
    /// that holds it, found by a walk from triangle `start` (one near the
    /// point), then flips until every edge is locally Delaunay. Returns
    /// the number of flips; every triangle changed is appended to
    /// `touched`. `None`: the caller must triangulate afresh.
    pub fn insert_point(
        &mut self,
        points: &[Vec2],
        p: usize,
        start: usize,
        touched: &mut Vec<u32>,
    ) -> Option<u64> {
        match p.cmp(&self.points.len()) {
            std::cmp::Ordering::Less => self.points[p] = points[p],
            std::cmp::Ordering::Equal => self.points.push(points[p]),
            std::cmp::Ordering::Greater => return None,
        }
        let t = self.locate(points, start, points[p])?;
        let Triangle {
            corners: [a, b, c],
            neighbours: [n_ab, n_bc, n_ca],
            ..
        } = self.triangles[t].clone();
        if [n_ab, n_bc, n_ca].iter().any(|s| s.get().0 as usize == t) {
            return None;
        }
        let nt = self.triangles.len();
        let (t1, t2) = (nt, nt + 1);
        let side = |x: usize, k: u8| Side::new(x as u32, k);
        let pu = p as u32;
        let placeholder = Vec2::zeros();
        self.triangles[t] = Triangle {
            corners: [a, b, pu],
            circumcentre: placeholder,
            neighbours: [n_ab, side(t1, 2), side(t2, 1)],
        };
        self.triangles.push(Triangle {
            corners: [b, c, pu],
            circumcentre: placeholder,
            neighbours: [n_bc, side(t2, 2), side(t, 1)],
        });
        self.triangles.push(Triangle {
            corners: [c, a, pu],
            circumcentre: placeholder,
            neighbours: [n_ca, side(t, 2), side(t1, 1)],
        });
        for (owner, outer) in [(t1, n_bc), (t2, n_ca)] {
            let (x, e) = outer.get();
            self.triangles[x as usize].neighbours[e as usize] = side(owner, 0);
        }
        let new = [t, t1, t2];
        self.refresh_new(points, &new)?;
        touched.extend(new.map(|x| x as u32));
        let flips = self.flip_towards(points, new.map(|x| (x as u32, 0)).to_vec(), touched)?;
        self.verified(points, touched).then_some(flips)
    }

    /// Lawson's flips after an insertion: `stack` holds edges `(t, k)` of
    /// triangles that hold the new point opposite edge `k`; while the new
    /// point lies in the circle of the triangle across such an edge, the
    /// edge is flipped, which makes two more such edges. Only circles of
    /// triangles without the new point are tested (the old triangulation's,
    /// small ones): the new point's own triangles can be needles whose
    /// circles reach across the box.
    fn flip_towards(
        &mut self,
        points: &[Vec2],
        mut stack: Vec<(u32, u8)>,
        touched: &mut Vec<u32>,
    ) -> Option<u64> {
        let mut flips = 0;
        while let Some((t, k)) = stack.pop() {
            let (u, m) = self.triangles[t as usize].neighbours[k as usize].get();
            if !self.edge_fails(points, u as usize, m as usize) {
                continue;
            }
            if flips > self.triangles.len() || !self.flip(points, u as usize, m as usize) {
                return None;
            }
            flips += 1;
            // `u` is now (c, a, new), `t` (new, b, c): edges 0 and 1 are
            // the ones opposite the new point.
            touched.extend([u, t]);
            stack.extend([(u, 0), (t, 1)]);
        }
        Some(flips as u64)
    }

    /// Takes point `p` out of the triangles (its ring `ring`, `(triangle,
    /// corner)` counter-clockwise as [`PeriodicDelaunay::trace_ring`]
    /// gives it): its edges are flipped away until three triangles remain
    /// around it, those are merged into one, and flips make the rest
    /// locally Delaunay. The point keeps its number, in no triangle, until
    /// it is inserted again or [`PeriodicDelaunay::renumber_last_point`]
    /// gives its number to the last point. The two last triangles take
    /// the numbers of the two removed. Returns the number of flips and the
    /// triangle made where the point was (a start for
    /// [`PeriodicDelaunay::insert_point`] nearby); `touched` as there.
    pub fn take_point(
        &mut self,
        points: &[Vec2],
        p: usize,
        ring: &[(u32, u8)],
        touched: &mut Vec<u32>,
    ) -> Option<(u64, usize)> {
        let mut ring = ring.to_vec();
        let mut flips = 0;
        while ring.len() > 3 {
            let t = self.flip_delaunay_ear(points, p, &ring)?;
            // After the flip `t` is (c, p, d): the point at corner 1.
            flips += 1;
            let u = self.triangles[t].neighbours[2].get().0;
            touched.extend([t as u32, u]);
            self.trace_ring(p, (t as u32, 1), &mut ring).ok()?;
        }
        let [(t0, k0), (t1, k1), (t2, k2)] = [ring[0], ring[1], ring[2]];
        let star = [t0, t1, t2];
        // In t_i the point is corner k_i; its outer edge x_i -> x_i+1 is
        // edge k_i + 1, and x_i+1 is t_i+1's x (the next triangle
        // counter-clockwise), so the outer corners are x_0, x_1, x_2.
        let outer = [(t0, k0), (t1, k1), (t2, k2)].map(|(t, k)| {
            let tri = &self.triangles[t as usize];
            let e = (k as usize + 1) % 3;
            (tri.corners[e], tri.neighbours[e])
        });
        if outer.iter().any(|(_, s)| star.contains(&s.get().0)) {
            return None;
        }
        let merged = t0 as usize;
        self.triangles[merged].corners = outer.map(|(x, _)| x);
        self.triangles[merged].neighbours = outer.map(|(_, s)| s);
        for (e, (_, s)) in outer.iter().enumerate() {
            let (x, m) = s.get();
            self.triangles[x as usize].neighbours[m as usize] = Side::new(t0, e as u8);
        }
        touched.push(t0);
        let mut gone = [t1, t2];
        gone.sort_unstable();
        let mut merged = merged as u32;
        for &x in gone.iter().rev() {
            let moved = self.swap_remove_triangle(x as usize, touched);
            if moved == Some(merged) {
                merged = x;
            }
        }
        self.refresh_new(points, &[merged as usize])?;
        let mut edited: Vec<usize> = touched.iter().map(|&t| t as usize).collect();
        edited.sort_unstable();
        edited.dedup();
        flips += self.lawson(points, &edited, touched)?;
        Some((flips, merged as usize))
    }

    /// After [`PeriodicDelaunay::take_point`] of point `p`: the last point
    /// takes number `p` (in the triangles and the points), as the caller's
    /// `swap_remove` of `p` renumbers its own arrays.
    pub fn renumber_last_point(&mut self, p: usize) {
        let last = (self.points.len() - 1) as u32;
        if p as u32 != last {
            for tri in &mut self.triangles {
                for c in &mut tri.corners {
                    if *c == last {
                        *c = p as u32;
                    }
                }
            }
        }
        self.points.swap_remove(p);
    }

    /// One step of taking point `p` out: among the corners `q_i` of its
    /// ring (counter-clockwise), an ear `(q_i-1, q_i, q_i+1)` that turns
    /// left and whose circle holds no other corner of the ring is a
    /// triangle of the triangulation without `p`; flipping the edge
    /// `p - q_i` makes it, and leaves `p` one edge fewer. Returns the
    /// triangle that keeps `p` (the first of the flip); `None` when no ear
    /// can be flipped. A ring has at least two such ears, and `p` lies
    /// inside at most one, so one flip is allowed.
    fn flip_delaunay_ear(
        &mut self,
        points: &[Vec2],
        p: usize,
        ring: &[(u32, u8)],
    ) -> Option<usize> {
        let bx = self.periodic_box;
        let q: Vec<Vec2> = ring
            .iter()
            .map(|&(t, k)| {
                let c = self.triangles[t as usize].corners[(k as usize + 1) % 3];
                bx.delta(points[p], points[c as usize])
            })
            .collect();
        let d = q.len();
        for i in 0..d {
            let (a, b, c) = (q[(i + d - 1) % d], q[i], q[(i + 1) % d]);
            if cross(b - a, c - a) <= 0.0 {
                continue;
            }
            let empty = (2..d - 1).all(|j| !in_circle(a, b, c, q[(i + j) % d]));
            let (t, k) = (ring[i].0 as usize, ring[i].1 as usize);
            if empty && self.flip(points, t, k) {
                return Some(t);
            }
        }
        None
    }

    /// Drops triangle `x`, which nothing may still name as a neighbour;
    /// the last triangle takes number `x` (its neighbours and `touched`
    /// follow, and `x` is listed in `touched`). Returns the old number of
    /// the triangle that moved.
    fn swap_remove_triangle(&mut self, x: usize, touched: &mut Vec<u32>) -> Option<u32> {
        let last = self.triangles.len() - 1;
        touched.retain(|&t| t as usize != x);
        self.triangles.swap_remove(x);
        if x == last {
            return None;
        }
        for e in 0..3 {
            let (n, m) = self.triangles[x].neighbours[e].get();
            self.triangles[n as usize].neighbours[m as usize] = Side::new(x as u32, e as u8);
        }
        for t in touched.iter_mut() {
            if *t as usize == last {
                *t = x as u32;
            }
        }
        touched.push(x as u32);
        Some(last as u32)
    }

    /// The circumcentres of `triangles`, new or re-cornered, from `points`;
    /// `None` when one of them is not counter-clockwise.
    fn refresh_new(&mut self, points: &[Vec2], triangles: &[usize]) -> Option<()> {
        for &t in triangles {
            if self.orientation(points, t) <= 0.0 {
                return None;
            }
            self.triangles[t].circumcentre = self.circumcentre_of(points, t);
        }
        Some(())
    }

    /// The check every edit ends with: its triangles `touched` far smaller
    /// than the box ([`PeriodicDelaunay::compact`]) and locally Delaunay.
    fn verified(&self, points: &[Vec2], touched: &[u32]) -> bool {
        self.compact(points, touched) && self.locally_delaunay(points, touched)
    }

    /// Whether every triangle of `touched` is far smaller than the box:
    /// edges and circumradius (through the stored centre, and the true one:
    /// not [`wide_circle`]) below a quarter of its shorter side. The
    /// edits compute with minimum images, which are the true vectors only
    /// for such triangles (a fresh triangulation tracks the images and has
    /// no such limit); a larger one, which only boxes of a few dozen
    /// cells have (or a needle whose circle is wide, which no Delaunay
    /// triangle of a larger tissue is), sends the caller to a fresh
    /// triangulation.
    fn compact(&self, points: &[Vec2], touched: &[u32]) -> bool {
        let bx = self.periodic_box;
        let limit = 0.25 * bx.lx().min(bx.ly());
        touched.iter().all(|&t| {
            let [a, b, c] = self.corners_of(points, t as usize);
            let r2 = self.radius2(points, t as usize);
            [a - b, b - c, c - a].iter().all(|e| e.norm() < limit)
                && r2 < limit * limit
                && !wide_circle(bx, b - a, c - a)
        })
    }

    /// Lawson's flips from every edge of `triangles`, tested from both
    /// sides, then [`PeriodicDelaunay::verified`]. The flipped triangles
    /// join `touched`.
    fn lawson(
        &mut self,
        points: &[Vec2],
        triangles: &[usize],
        touched: &mut Vec<u32>,
    ) -> Option<u64> {
        let mut queue = Vec::with_capacity(6 * triangles.len());
        for &t in triangles {
            for k in 0..3 {
                let (u, m) = self.triangles[t].neighbours[k].get();
                queue.extend([(t as u32, k as u8), (u, m)]);
            }
        }
        let flips = self.repair_by_flips(points, &mut queue, touched)?;
        self.verified(points, touched).then_some(flips)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PeriodicBox;
    use rand::{Rng, SeedableRng};
    use std::collections::BTreeSet;

    /// The triangles as sets of corners, each rotated to start at its
    /// smallest (counter-clockwise kept), so two numberings compare equal.
    fn canonical(dt: &PeriodicDelaunay) -> BTreeSet<[u32; 3]> {
        dt.triangles
            .iter()
            .map(|t| {
                let c = t.corners;
                let k = (0..3).min_by_key(|&k| c[k]).unwrap_or(0);
                [c[k], c[(k + 1) % 3], c[(k + 2) % 3]]
            })
            .collect()
    }

    /// Every side names its reverse, and every ring closes.
    fn assert_linked(dt: &PeriodicDelaunay) {
        for (t, tri) in dt.triangles.iter().enumerate() {
            for k in 0..3 {
                let (u, m) = tri.neighbours[k].get();
                let back = dt.triangles[u as usize].neighbours[m as usize].get();
                assert_eq!(back, (t as u32, k as u8), "triangle {t} edge {k}");
                let other = &dt.triangles[u as usize];
                assert_eq!(other.corners[m as usize], tri.corners[(k + 1) % 3]);
                assert_eq!(other.corners[(m as usize + 1) % 3], tri.corners[k]);
            }
        }
        dt.corners_around_points().expect("rings close");
    }

    /// Random insertions and removals, each by a local edit, leave the
    /// triangulation a fresh one gives (the same triangles, numbered
    /// otherwise), linked both ways, with the circumcentres recomputed.
    #[test]
    fn local_edits_give_the_fresh_triangulation() {
        let (mut local, mut refused) = (0, 0);
        for seed in 0..6u64 {
            let n = 200 + 100 * seed as usize;
            let l = (n as f64).sqrt();
            let bx = PeriodicBox::new(l, l);
            let mut points = super::super::tests::random_points(n, l, seed);
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed + 100);
            let mut dt = PeriodicDelaunay::new(bx, &points).expect("triangulation");
            for _ in 0..40 {
                let mut touched = Vec::new();
                let done = if rng.random_bool(0.5) {
                    let near = rng.random_range(0..points.len());
                    let angle = rng.random_range(0.0..std::f64::consts::TAU);
                    let at = bx.wrap(points[near] + 0.05 * Vec2::new(angle.cos(), angle.sin()));
                    points.push(at);
                    let rings = dt.corners_around_points().expect("rings");
                    let p = points.len() - 1;
                    dt.insert_point(&points, p, rings[near][0].0 as usize, &mut touched)
                } else {
                    let p = rng.random_range(0..points.len());
                    let rings = dt.corners_around_points().expect("rings");
                    let out = dt
                        .take_point(&points, p, &rings[p], &mut touched)
                        .map(|(f, _)| f);
                    if out.is_some() {
                        dt.renumber_last_point(p);
                    }
                    points.swap_remove(p);
                    out
                };
                if done.is_none() {
                    refused += 1;
                    dt = PeriodicDelaunay::new(bx, &points).expect("triangulation");
                    continue;
                }
                local += 1;
                assert_linked(&dt);
                assert_eq!(dt.points.len(), points.len());
                let fresh = PeriodicDelaunay::new(bx, &points).expect("triangulation");
                assert_eq!(canonical(&dt), canonical(&fresh), "seed {seed}");
                for t in 0..dt.triangles.len() {
                    assert!(dt.orientation(&points, t) > 0.0);
                    // A fresh triangulation computes from the corner of
                    // smallest number, an edit from corner 0: rounding.
                    let c = dt.circumcentre_of(&points, t);
                    assert!(bx.delta(dt.triangles[t].circumcentre, c).norm() < 1e-12);
                }
                assert!(dt.first_non_delaunay(&points).is_none());
            }
        }
        // A refusal is allowed (it costs a fresh triangulation), but they
        // must be the exception.
        assert!(
            refused * 20 <= local,
            "{local} local edits, {refused} refused"
        );
    }
}
