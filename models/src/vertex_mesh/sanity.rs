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

    /// The geometric invariants (assumes [`VertexMesh::check_topology`] holds).
    pub fn check_geometry(&self) -> Result<(), MeshError> {
        let bx = self.periodic_box;
        for (v, r) in self.positions.iter().enumerate() {
            if !bx.contains(*r) {
                return Err(MeshError::OutsideBox {
                    vertex: v,
                    x: r.x,
                    y: r.y,
                });
            }
        }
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
/// A strictly convex polygon (most cells) is answered in O(n); measured with
/// callgrind on the TVM at N = 3000, the all-pairs test made the fold-repair
/// pass cost four force evaluations.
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
fn strictly_convex(poly: &[Vec2]) -> bool {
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

    /// The random-sequence property below is not vacuous: on a fixed mesh
    /// a good share of flips of arbitrary edges is performed (99 of 200 here;
    /// the rest would fold a cell).
    #[test]
    fn most_arbitrary_flips_are_performed() {
        let mut mesh = voronoi_mesh(60, 11);
        let mut performed = 0;
        for step in 0..200usize {
            let i = (step * 7919) % mesh.n_vertices();
            let j = mesh.vertex_neighbours(i)[step % 3] as usize;
            if mesh.flip(i, j, 1.5).is_ok() {
                performed += 1;
            }
        }
        assert!(performed >= 60, "only {performed} of 200 flips performed");
        mesh.check_topology().unwrap();
    }

    /// An edge that passed through zero length between two T1 passes (its
    /// ends swapped sides) folds its cells; the fold repair undoes it with
    /// the T1 the protocol missed.
    #[test]
    fn fold_repair_undoes_an_inverted_edge() {
        let mut folded = 0;
        for seed in 0..20 {
            let mut mesh = voronoi_mesh(60, seed);
            let i = (seed as usize * 37) % mesh.n_vertices();
            let j = mesh.vertex_neighbours(i)[0] as usize;
            let before = mesh.clone();
            mesh.shrink_edge(i, j, 0.05);
            if mesh.check_geometry().is_err() {
                continue; // shrinking alone folded a neighbour
            }
            mesh = before;
            mesh.shrink_edge(i, j, -0.05);
            if mesh.check_geometry().is_ok() {
                continue;
            }
            folded += 1;
            let pass = mesh.fold_repair_pass(2.0, Some(&vec![1.0; mesh.n_cells()]));
            let (repaired, failed) = (pass.repaired, pass.failed);
            assert_eq!((repaired, failed), (1, 0), "seed {seed}");
            mesh.sanity_check().unwrap();
        }
        assert!(folded >= 10, "only {folded} meshes folded");
    }

    /// A four-sided cell one of whose edges passed through zero length is a
    /// bow-tie whose two opposite edges cross (what a thin daughter becomes
    /// within a few steps of its division at high division rates). The
    /// run's repair either leaves every cell valid, that one included, or
    /// says it failed and leaves the mesh as it found it: never a
    /// "repaired" cell that is still folded or inverted (a triangle, which
    /// no later repair can reach). Relaxation's repair, which accepts a
    /// flip when the cells valid before stay valid, does leave one (seed
    /// 13, cell 2: a triangle of area -0.00028): what failed the AVM at
    /// tau_delta = 30.
    #[test]
    fn fold_repair_of_a_four_sided_cell_leaves_it_valid_or_unchanged() {
        let (mut repaired, mut folded, mut partial) = (0, 0, 0);
        for seed in 0..40 {
            let base = voronoi_mesh(60, seed);
            for a in (0..base.n_cells()).filter(|&a| base.cell(a).len() == 4) {
                let c = base.cell(a).to_vec();
                for k in 0..4 {
                    let (i, j) = (c[k] as usize, c[(k + 1) % 4] as usize);
                    // A T1 on the edge must be possible (both its cells keep
                    // three sides): the exchange the protocol missed.
                    let triangle = (0..base.n_cells()).any(|x| {
                        let cx = base.cell(x);
                        cx.len() == 3 && cx.contains(&(i as u32)) && cx.contains(&(j as u32))
                    });
                    if triangle {
                        continue;
                    }
                    let mut mesh = base.clone();
                    mesh.shrink_edge(i, j, -0.05);
                    if mesh.check_geometry().is_ok() {
                        continue;
                    }
                    folded += 1;
                    let mut relaxation = mesh.clone();
                    if relaxation.fold_repair_pass(2.0, None).failed == 0
                        && relaxation.sanity_check().is_err()
                    {
                        partial += 1;
                    }
                    let before = mesh.clone();
                    let pass = mesh.fold_repair_pass(2.0, Some(&vec![1.0; mesh.n_cells()]));
                    let (r, failed) = (pass.repaired, pass.failed);
                    if failed == 0 {
                        assert!(
                            mesh.sanity_check().is_ok(),
                            "seed {seed} cell {a} edge {k}: {r} repaired but {:?}",
                            mesh.sanity_check()
                        );
                        repaired += 1;
                    } else if r == 0 {
                        assert_eq!(mesh.compressed_cells(), before.compressed_cells());
                        assert_eq!(mesh.positions(), before.positions());
                    }
                }
            }
        }
        // Measured: 990 of 1007 repaired, 17 refused unchanged; relaxation's
        // repair reported 2 repairs that left a cell invalid.
        assert!(
            folded >= 500 && 10 * repaired >= 9 * folded,
            "{repaired} of {folded}"
        );
        assert!(partial > 0, "relaxation's repair left no invalid cell");
    }

    /// A corner driven past the far end of the next edge of its cell (a
    /// needle corner crossed by the motion: its two edges cross the cell's
    /// edge after next, and the edge between is long). A repair that fails
    /// leaves the mesh as it found it, and the run's repair, which places
    /// the exchange at the crossing when the protocol's rotated flip folds
    /// a neighbour, makes more such cells valid than relaxation's (measured
    /// over seeds 0..10: 3197 and 2094 of 3350, 1009 of them by the
    /// exchange at the crossing).
    #[test]
    fn fold_repair_of_a_needle_corner_leaves_it_valid_or_unchanged() {
        let (mut folded, mut repaired, mut without, mut placed) = (0, 0, 0, 0);
        for seed in 0..10 {
            let base = voronoi_mesh(60, seed);
            for a in (0..base.n_cells()).filter(|&a| base.cell(a).len() >= 5) {
                let c = base.cell(a).to_vec();
                let n = c.len();
                for m in 0..n {
                    let [p, v, w, q] = [n - 1, 0, 1, 2].map(|d| c[(m + d) % n] as usize);
                    let bx = base.periodic_box();
                    let pos = |i: usize| base.positions()[i];
                    // The point a third of the way along w - q, and the
                    // corner v moved past it on the ray from p.
                    let x = pos(w) + bx.delta(pos(w), pos(q)) / 3.0;
                    let from_p = bx.delta(pos(p), x);
                    let mut moved = base.positions().to_vec();
                    moved[v] = bx.wrap(x + 0.3 * from_p);
                    let mut mesh = base.clone();
                    mesh.set_positions(&moved);
                    if mesh.check_geometry().is_ok() {
                        continue;
                    }
                    folded += 1;
                    let before = mesh.clone();
                    let mut plain = mesh.clone();
                    if plain.fold_repair_pass(2.0, None).failed == 0 && plain.sanity_check().is_ok()
                    {
                        without += 1;
                    }
                    let pass = mesh.fold_repair_pass(2.0, Some(&vec![1.0; mesh.n_cells()]));
                    let (r, failed) = (pass.repaired, pass.failed);
                    placed += pass.at_crossing;
                    if failed == 0 && mesh.sanity_check().is_ok() {
                        repaired += 1;
                    } else if r == 0 {
                        assert_eq!(mesh.compressed_cells(), before.compressed_cells());
                        assert_eq!(mesh.positions(), before.positions());
                    }
                }
            }
        }
        assert!(placed > 0 && placed <= repaired);
        assert!(
            folded >= 1000 && 10 * repaired >= 12 * without,
            "{repaired} ({without}) of {folded}"
        );
    }

    /// Signed area of every cell.
    fn signed_areas(mesh: &super::VertexMesh) -> Vec<f64> {
        let mut poly = Vec::new();
        (0..mesh.n_cells())
            .map(|a| {
                mesh.cell_polygon(a, &mut poly);
                crate::polygon::area(&poly)
            })
            .collect()
    }

    /// Two folds side by side, the state that failed the AVM and the TVM at
    /// tau_delta = 30 after the run's repair was made strict: a needle
    /// corner of cell `a` (as in the test above) and a second one on the
    /// neighbour across `a`'s edge after it. A partial repair of one fold,
    /// which may leave its cells folded, once turned the other folded cell
    /// inside out (a quadrilateral of area -0.006 in `tvm` seed 6: no T1
    /// reaches it again). The run's repair never makes a cell of positive
    /// signed area negative; relaxation's does (measured over seeds 0..6:
    /// in 505 of 1870 folded meshes), so the check is not vacuous; without
    /// the run's veto on the partial repair, or on the double flip, this
    /// test fails (checked for each).
    #[test]
    fn fold_repair_of_two_adjacent_folds_never_turns_a_cell_inside_out() {
        let (mut folded, mut inverted_by_relaxation) = (0, 0);
        for seed in 0..6 {
            let base = voronoi_mesh(60, seed);
            let bx = base.periodic_box();
            for a in (0..base.n_cells()).filter(|&a| base.cell(a).len() >= 5) {
                let c = base.cell(a).to_vec();
                let n = c.len();
                for m in 0..n {
                    let mut moved = base.positions().to_vec();
                    let needle = |cell: &[u32], m: usize, moved: &mut Vec<Vec2>| {
                        let n = cell.len();
                        let [p, v, w, q] = [n - 1, 0, 1, 2].map(|d| cell[(m + d) % n] as usize);
                        let x = moved[w] + bx.delta(moved[w], moved[q]) / 3.0;
                        let from_p = bx.delta(moved[p], x);
                        moved[v] = bx.wrap(x + 0.3 * from_p);
                    };
                    needle(&c, m, &mut moved);
                    // The neighbour across the edge after the moved corner.
                    let (w, q) = (c[(m + 1) % n], c[(m + 2) % n]);
                    let Some(b) = (0..base.n_cells()).find(|&x| {
                        let cx = base.cell(x);
                        x != a && cx.len() >= 5 && cx.contains(&w) && cx.contains(&q)
                    }) else {
                        continue;
                    };
                    let cb = base.cell(b).to_vec();
                    let mb = cb.iter().position(|&x| x == q).unwrap_or(0);
                    needle(&cb, mb, &mut moved);
                    let mut mesh = base.clone();
                    mesh.set_positions(&moved);
                    if mesh.check_geometry().is_ok() {
                        continue;
                    }
                    folded += 1;
                    let before = signed_areas(&mesh);
                    let mut relaxation = mesh.clone();
                    relaxation.fold_repair_pass(2.0, None);
                    let after = signed_areas(&relaxation);
                    if before
                        .iter()
                        .zip(&after)
                        .any(|(&x, &y)| x > 0.0 && y <= 0.0)
                    {
                        inverted_by_relaxation += 1;
                    }
                    mesh.fold_repair_pass(2.0, Some(&vec![1.0; mesh.n_cells()]));
                    for (x, (&s, &t)) in before.iter().zip(&signed_areas(&mesh)).enumerate() {
                        assert!(
                            s <= 0.0 || t > 0.0,
                            "seed {seed} cell {a} corner {m}: cell {x} turned inside out ({s} -> {t})"
                        );
                    }
                }
            }
        }
        assert!(
            folded >= 500 && inverted_by_relaxation > 0,
            "{inverted_by_relaxation} of {folded}"
        );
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

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Long random sequences of T1s on arbitrary edges keep every
        /// topological invariant. (A T1 on a long edge can fold the mesh
        /// geometrically, so the geometric invariants are checked after every
        /// step of dynamic runs instead, where T1s act on short edges.)
        #[test]
        fn random_t1_sequences_keep_topology(seed in 0u64..1000, picks in proptest::collection::vec((0usize..10_000, 0usize..3), 1..300)) {
            let mut mesh = voronoi_mesh(30 + (seed % 50) as usize, seed);
            for (v, k) in picks {
                let i = v % mesh.n_vertices();
                let j = mesh.vertex_neighbours(i)[k] as usize;
                let before = mesh.clone();
                if mesh.flip(i, j, 1.5).is_err() {
                    // A refused flip leaves the mesh exactly as it was.
                    prop_assert_eq!(mesh.compressed_cells(), before.compressed_cells());
                    prop_assert_eq!(mesh.positions(), before.positions());
                }
                prop_assert!(mesh.check_topology().is_ok(), "{:?}", mesh.check_topology());
            }
        }

        /// A T1 on a short edge of a valid mesh gives a valid mesh, geometry
        /// included; sequences of them too.
        #[test]
        fn t1_on_short_edges_keeps_geometry(seed in 0u64..1000, picks in proptest::collection::vec((0usize..10_000, 0usize..3), 1..60)) {
            let mut mesh = voronoi_mesh(60, seed);
            for (v, k) in picks {
                let i = v % mesh.n_vertices();
                let j = mesh.vertex_neighbours(i)[k] as usize;
                // Shrink the edge to 1/20 of its length about its midpoint,
                // as the dynamics would before a T1, then flip it.
                let before = mesh.clone();
                mesh.shrink_edge(i, j, 0.05);
                if mesh.check_geometry().is_err() {
                    // Shrinking alone folded a neighbour: not a T1 matter.
                    mesh = before;
                    continue;
                }
                // A flip that would fold a cell is refused and undone.
                let _ = mesh.flip(i, j, 2.0);
                prop_assert!(mesh.sanity_check().is_ok(), "{:?}", mesh.sanity_check());
            }
        }
    }
}
