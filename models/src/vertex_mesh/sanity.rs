//! Invariant checks of a [`VertexMesh`]: topology first, then geometry.
//!
//! The geometric part checks that every cell is a simple counter-clockwise
//! polygon of positive area that is smaller than half the box (so minimum
//! images are unambiguous), that the areas sum to the box area, and that no
//! two edges of the whole mesh cross (a uniform grid makes that `O(E)`).

use super::VertexMesh;
use crate::error::MeshError;
use crate::polygon::{self, cross};
use crate::Vec2;
use std::collections::HashMap;

fn topo(msg: String) -> Result<(), MeshError> {
    Err(MeshError::Topology(msg))
}

impl VertexMesh {
    /// Validates every invariant; the first violation found is returned.
    pub fn sanity_check(&self) -> Result<(), MeshError> {
        self.check_topology()?;
        self.check_geometry()
    }

    /// The combinatorial invariants alone (valid whatever the positions).
    pub fn check_topology(&self) -> Result<(), MeshError> {
        let (nv, nc) = (self.n_vertices(), self.n_cells());
        if self.vertex_cells.len() != nv
            || self.vertex_neighbours.len() != nv
            || self.vertex_slots.len() != nv
        {
            return topo("per-vertex arrays have different lengths".into());
        }
        if self.cell_tags.len() != nc || self.cell_vertices.len() != nc * self.stride {
            return topo("per-cell arrays have different lengths".into());
        }
        // Cells: at least three distinct, valid vertices.
        let mut seen = vec![0u8; nv];
        let mut slot_of = vec![Vec::with_capacity(3); nv];
        for a in 0..nc {
            let c = self.cell(a);
            if c.len() < 3 || c.len() > self.stride {
                return topo(format!(
                    "cell {a} (tag {}) has {} vertices",
                    self.cell_tags[a],
                    c.len()
                ));
            }
            for (k, &v) in c.iter().enumerate() {
                if v as usize >= nv {
                    return topo(format!("cell {a} lists vertex {v}, only {nv} exist"));
                }
                if c[..k].contains(&v) {
                    return topo(format!("cell {a} lists vertex {v} twice"));
                }
                seen[v as usize] += 1;
                slot_of[v as usize].push((a * self.stride + k) as u32);
            }
        }
        for v in 0..nv {
            if seen[v] != 3 {
                return topo(format!("vertex {v} is in {} cells, must be in 3", seen[v]));
            }
            let mut cells = self.vertex_cells[v];
            cells.sort_unstable();
            if cells[0] == cells[1] || cells[1] == cells[2] {
                return topo(format!(
                    "vertex {v} lists a cell twice: {:?}",
                    self.vertex_cells[v]
                ));
            }
            for &c in &cells {
                if c as usize >= nc || !self.cell(c as usize).contains(&(v as u32)) {
                    return topo(format!(
                        "vertex {v} claims cell {c}, which does not list it"
                    ));
                }
            }
            if self.vertex_slots[v] != slot_of[v].as_slice() {
                return topo(format!("vertex {v}: stale gather slots"));
            }
            let nb = self.vertex_neighbours[v];
            if nb[0] == nb[1] || nb[1] == nb[2] || nb[0] == nb[2] || nb.contains(&(v as u32)) {
                return topo(format!("vertex {v} has neighbours {nb:?}"));
            }
            for &w in &nb {
                if w as usize >= nv || !self.vertex_neighbours[w as usize].contains(&(v as u32)) {
                    return topo(format!("edge {v}-{w} is not symmetric"));
                }
            }
        }
        // Edges: each directed edge of a cell once, with its reverse in
        // another cell; each is a neighbour pair.
        let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * nv);
        for a in 0..nc {
            let c = self.cell(a);
            for k in 0..c.len() {
                let (u, w) = (c[k], c[(k + 1) % c.len()]);
                if !self.vertex_neighbours[u as usize].contains(&w) {
                    return topo(format!("cell {a} joins {u}-{w}, which are not neighbours"));
                }
                if let Some(b) = directed.insert((u, w), a) {
                    return topo(format!("directed edge {u}->{w} in cells {b} and {a}"));
                }
            }
        }
        for (&(u, w), &a) in &directed {
            match directed.get(&(w, u)) {
                Some(&b) if b != a => {}
                _ => {
                    return topo(format!(
                        "edge {u}->{w} of cell {a} has no opposite in another cell"
                    ))
                }
            }
        }
        let edges = directed.len() / 2;
        if nv + nc != edges {
            return topo(format!(
                "Euler characteristic V - E + F = {nv} - {edges} + {nc} != 0"
            ));
        }
        let mut tags = self.cell_tags.clone();
        tags.sort_unstable();
        if tags.windows(2).any(|w| w[0] == w[1]) {
            return topo("two cells share a tag".into());
        }
        Ok(())
    }

    /// Every vertex inside the box `[0, lx) x [0, ly)` (as every move leaves
    /// it: the part of the geometry that holds between topology passes too).
    pub fn check_in_box(&self) -> Result<(), MeshError> {
        let bx = self.periodic_box;
        match self.positions.iter().position(|r| !bx.contains(*r)) {
            Some(vertex) => {
                let r = self.positions[vertex];
                Err(MeshError::OutsideBox {
                    vertex,
                    x: r.x,
                    y: r.y,
                })
            }
            None => Ok(()),
        }
    }

    /// The geometric invariants (assumes [`VertexMesh::check_topology`] holds).
    pub fn check_geometry(&self) -> Result<(), MeshError> {
        self.check_in_box()?;
        let bx = self.periodic_box;
        let mut poly = Vec::new();
        let mut total = 0.0;
        for a in 0..self.n_cells() {
            total += self.check_cell(a, &mut poly)?;
        }
        if (total - bx.area()).abs() > 1e-8 * bx.area() {
            return Err(MeshError::AreaSum {
                total,
                box_area: bx.area(),
            });
        }
        self.check_no_crossing_edges()
    }

    /// Checks that cell `a` is a simple counter-clockwise polygon of positive
    /// area whose vertices are within half a box of its first vertex (so its
    /// minimum-image frame is unambiguous); returns its area.
    pub(crate) fn check_cell(&self, a: usize, poly: &mut Vec<Vec2>) -> Result<f64, MeshError> {
        let bx = self.periodic_box;
        let (hx, hy) = (0.5 * bx.lx(), 0.5 * bx.ly());
        self.cell_polygon(a, poly);
        let c = self.cell(a);
        let tag = self.cell_tags[a];
        for k in 0..poly.len() {
            let edge = bx.delta(
                self.positions[c[k] as usize],
                self.positions[c[(k + 1) % c.len()] as usize],
            );
            let through_frame = poly[(k + 1) % poly.len()] - poly[k];
            if poly[k].x.abs() >= hx
                || poly[k].y.abs() >= hy
                || (edge - through_frame).norm() > 1e-9 * hx
            {
                return Err(MeshError::SpansHalfBox { cell: a, tag });
            }
        }
        let area = polygon::area(poly);
        if area.is_nan() || area <= 0.0 {
            return Err(MeshError::NonPositiveArea { cell: a, tag, area });
        }
        if let Some((k, l)) = self_intersection(poly) {
            return Err(MeshError::NotSimple {
                cell: a,
                tag,
                from_a: c[k],
                from_b: c[l],
            });
        }
        Ok(area)
    }

    /// No two edges of the mesh cross (edges sharing a vertex excepted).
    fn check_no_crossing_edges(&self) -> Result<(), MeshError> {
        let bx = self.periodic_box;
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(3 * self.n_vertices() / 2);
        let mut longest: f64 = 0.0;
        for (u, nb) in self.vertex_neighbours.iter().enumerate() {
            for &w in nb {
                if (u as u32) < w {
                    edges.push((u as u32, w));
                    longest = longest.max(self.edge_length(u, w as usize));
                }
            }
        }
        // Grid with bins no smaller than the longest edge: two crossing edges
        // have midpoints within one edge length, so in adjacent bins.
        let nx = ((bx.lx() / longest.max(1e-12)).floor() as usize).clamp(1, 1 << 12);
        let ny = ((bx.ly() / longest.max(1e-12)).floor() as usize).clamp(1, 1 << 12);
        let bin_of = |r: Vec2| {
            let i = ((r.x / bx.lx() * nx as f64) as usize).min(nx - 1);
            let j = ((r.y / bx.ly() * ny as f64) as usize).min(ny - 1);
            (i, j)
        };
        let midpoint = |&(u, w): &(u32, u32)| {
            let p = self.positions[u as usize];
            bx.wrap(p + 0.5 * bx.delta(p, self.positions[w as usize]))
        };
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (e, edge) in edges.iter().enumerate() {
            let (i, j) = bin_of(midpoint(edge));
            bins[j * nx + i].push(e as u32);
        }
        for (e, &(u, w)) in edges.iter().enumerate() {
            let p = self.positions[u as usize];
            let d = bx.delta(p, self.positions[w as usize]);
            let (i, j) = bin_of(midpoint(&(u, w)));
            for dj in [ny - 1, 0, 1] {
                for di in [nx - 1, 0, 1] {
                    for &f in &bins[((j + dj) % ny) * nx + (i + di) % nx] {
                        let (s, t) = edges[f as usize];
                        if f as usize <= e || s == u || s == w || t == u || t == w {
                            continue;
                        }
                        let q = bx.delta(p, self.positions[s as usize]);
                        let q2 =
                            q + bx.delta(self.positions[s as usize], self.positions[t as usize]);
                        if segments_cross(Vec2::zeros(), d, q, q2) {
                            return Err(MeshError::EdgesCross {
                                first: [u, w],
                                second: [s, t],
                            });
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// Relative distance below which [`VertexMesh::new_edges_meet_others`]
/// counts an end point as touching the other segment: far above the
/// ~1e-16 relative rounding of positions (so a touch that rounding might
/// turn into a crossing in another frame is caught), far below any
/// distance of a relaxed mesh.
const TOUCH: f64 = 1e-9;

impl VertexMesh {
    /// Whether one of the edges `new` (vertex pairs) crosses or touches,
    /// within [`TOUCH`] of its length, an edge at one of the vertices
    /// `near` (edges sharing a vertex with it excepted). Local check of a
    /// topology edit: when the mesh was valid before and only the edges
    /// `new` were made or moved, and every vertex they could sweep over is
    /// in `near`, this finds every crossing the edit made; the full
    /// [`check_no_crossing_edges`](Self::check_no_crossing_edges) tests
    /// every pair in fixed frames, so a touch within rounding is refused
    /// here rather than left for it to see or not.
    pub(crate) fn new_edges_meet_others(&self, new: &[(u32, u32)], near: &[u32]) -> bool {
        self.edges_near(new, near, segments_meet)
    }

    /// Whether one of the edges `new` crosses an edge at one of the
    /// vertices `near` (edges sharing a vertex with it excepted), by the
    /// full check's strict test ([`check_no_crossing_edges`](Self::check_no_crossing_edges)):
    /// what that check would find among them.
    pub(crate) fn new_edges_cross_others(&self, new: &[(u32, u32)], near: &[u32]) -> bool {
        self.edges_near(new, near, |d, q1, q2| {
            segments_cross(Vec2::zeros(), d, q1, q2)
        })
    }

    /// Whether `meets(d, q1, q2)` for one of the edges `new` (from its
    /// first vertex, `0-d`) and an edge at one of the vertices `near`
    /// (`q1-q2` in the same frame), edges sharing a vertex excepted.
    fn edges_near(
        &self,
        new: &[(u32, u32)],
        near: &[u32],
        meets: impl Fn(Vec2, Vec2, Vec2) -> bool,
    ) -> bool {
        let bx = self.periodic_box;
        let at = |v: u32| self.positions[v as usize];
        new.iter().any(|&(u, w)| {
            let d = bx.delta(at(u), at(w));
            near.iter().any(|&v| {
                let rv = bx.delta(at(u), at(v));
                self.vertex_neighbours[v as usize].iter().any(|&z| {
                    let rz = rv + bx.delta(at(v), at(z));
                    ![u, w].contains(&v) && ![u, w].contains(&z) && meets(d, rv, rz)
                })
            })
        })
    }
}

/// Whether segment `0-d` and segment `q1-q2` cross, or an end point of one
/// lies within [`TOUCH`] of its length from the other.
fn segments_meet(d: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let o = Vec2::zeros();
    let near = |a: Vec2, b: Vec2, x: Vec2| {
        let ab = b - a;
        let length2 = ab.norm_squared();
        let along = (x - a).dot(&ab) / length2;
        (0.0..=1.0).contains(&along) && cross(ab, x - a).abs() <= TOUCH * length2
    };
    segments_cross(o, d, q1, q2)
        || near(o, d, q1)
        || near(o, d, q2)
        || near(q1, q2, o)
        || near(q1, q2, d)
}

/// Proper crossing of segments `p1-p2` and `q1-q2` (touching at an end point
/// does not count).
fn segments_cross(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let d1 = cross(p2 - p1, q1 - p1);
    let d2 = cross(p2 - p1, q2 - p1);
    let d3 = cross(q2 - q1, p1 - q1);
    let d4 = cross(q2 - q1, p2 - q1);
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// First pair of non-adjacent edges (by start index) of a polygon that cross.
/// A strictly convex polygon (most cells) is answered in O(n), so the
/// fold-repair pass does not pay the all-pairs test for every cell.
pub(crate) fn self_intersection(poly: &[Vec2]) -> Option<(usize, usize)> {
    if strictly_convex(poly) {
        return None;
    }
    first_crossing(poly)
}

/// Whether `poly` turns left at every corner and its edge directions go
/// round exactly once (counted as the times they pass from the lower to the
/// upper half-plane, which a left turn of less than pi does through +x):
/// then it is strictly convex and no two of its edges cross.
pub(crate) fn strictly_convex(poly: &[Vec2]) -> bool {
    let n = poly.len();
    let mut turns = 0;
    for k in 0..n {
        let d0 = poly[(k + 1) % n] - poly[k];
        let d1 = poly[(k + 2) % n] - poly[(k + 1) % n];
        if cross(d0, d1) <= 0.0 {
            return false;
        }
        if d0.y < 0.0 && d1.y >= 0.0 {
            turns += 1;
        }
    }
    turns == 1
}

/// [`self_intersection`] by testing every pair of non-adjacent edges.
fn first_crossing(poly: &[Vec2]) -> Option<(usize, usize)> {
    let n = poly.len();
    for k in 0..n {
        for l in k + 2..n {
            if k == 0 && l == n - 1 {
                continue;
            }
            if segments_cross(poly[k], poly[(k + 1) % n], poly[l], poly[(l + 1) % n]) {
                return Some((k, l));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::{first_crossing, self_intersection, strictly_convex};
    use crate::vertex_mesh::test_support::voronoi_mesh;
    use crate::Vec2;
    use proptest::prelude::*;

    #[test]
    fn voronoi_meshes_are_valid() {
        for (n, seed) in [(16, 2), (36, 1), (100, 2), (1000, 3)] {
            let mesh = voronoi_mesh(n, seed);
            mesh.sanity_check().unwrap();
            assert_eq!(mesh.n_vertices(), 2 * n);
        }
    }

    #[test]
    fn detects_an_inverted_cell() {
        let mut mesh = voronoi_mesh(50, 4);
        let cell = mesh.cell(7).to_vec();
        let mut p = mesh.positions().to_vec();
        // Swap two vertices of cell 7: its boundary becomes a bow-tie.
        p.swap(cell[0] as usize, cell[1] as usize);
        mesh.set_positions(&p);
        assert!(mesh.check_topology().is_ok());
        assert!(mesh.check_geometry().is_err());
    }

    proptest! {
        /// The convex shortcut never changes the answer: random polygons
        /// (random corners in random order, often self-intersecting) and
        /// perturbed regular ones (convex, or nearly) alike.
        #[test]
        fn convex_shortcut_agrees_with_all_pairs(
            corners in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 3..12),
            regular in proptest::bool::ANY,
            noise in 0.0f64..0.3,
        ) {
            let n = corners.len();
            let poly: Vec<Vec2> = corners
                .iter()
                .enumerate()
                .map(|(k, &(x, y))| {
                    if regular {
                        let a = std::f64::consts::TAU * k as f64 / n as f64;
                        Vec2::new(a.cos() + noise * x, a.sin() + noise * y)
                    } else {
                        Vec2::new(x, y)
                    }
                })
                .collect();
            prop_assert_eq!(self_intersection(&poly), first_crossing(&poly));
        }
    }

    /// A pentagram turns left at every corner but winds twice: not convex,
    /// and its edges cross.
    #[test]
    fn a_pentagram_is_not_taken_for_convex() {
        let star: Vec<Vec2> = (0..5)
            .map(|k| {
                let a = std::f64::consts::TAU * (2 * k) as f64 / 5.0;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        assert!(!strictly_convex(&star));
        assert!(self_intersection(&star).is_some());
        let pentagon: Vec<Vec2> = (0..5)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 5.0;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        assert!(strictly_convex(&pentagon));
    }
}
