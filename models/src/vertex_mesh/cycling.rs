//! Division and removal of cells: with
//! the T1 flip the only topology edits of the mesh.
//!
//! * Division of cell `a` across its edges `k` and `l` (not adjacent): a new
//!   vertex `p` at the midpoint of edge `k`, `q` at the midpoint of edge `l`,
//!   and the new edge `p - q`. Cell `a` keeps the side `p, v_{k+1} .. v_l, q`
//!   (and its index and tag), the new cell, appended, takes the other side.
//!   The two neighbours across the split edges gain the midpoint vertex.
//! * Removal of a triangular cell: its three vertices merge into one at its
//!   centroid; each of its three neighbours loses one corner. The cell leaves
//!   by `swap_remove` (the last cell takes its index), as do the two vertices
//!   that disappear.
//!
//! Both are refused, leaving the mesh exactly as it was, when the result
//! would break an invariant (a folded cell, a neighbour left with two sides,
//! cells that meet themselves in a tiny periodic box). Events are rare (one
//! per `tau_delta / N` time units), so the undo is a copy of the mesh taken
//! before the edit.

use super::cell_lists::replace;
use super::VertexMesh;
use crate::error::CyclingRefusal;
use crate::polygon;
use crate::Vec2;

/// What one division did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Split {
    /// The midpoint vertices `p` (edge `k`) and `q` (edge `l`), wrapped.
    pub midpoints: [Vec2; 2],
    /// Index of the new cell (the last one).
    pub daughter: usize,
}

impl VertexMesh {
    /// The pairs `(k, l)`, `k < l`, of non-adjacent edges of cell `a` (edge
    /// `k` joins its corners `k` and `k + 1`); empty for a triangle.
    pub fn division_pairs(&self, a: usize) -> Vec<(usize, usize)> {
        let n = self.cell_len[a] as usize;
        let mut pairs = Vec::new();
        for k in 0..n {
            for l in k + 2..n {
                if !(k == 0 && l == n - 1) {
                    pairs.push((k, l));
                }
            }
        }
        pairs
    }

    /// The other cell on edge `u - v` besides `a`, if there is exactly one.
    fn across(&self, a: u32, u: u32, v: u32) -> Option<u32> {
        let shared: Vec<u32> = self.vertex_cells[u as usize]
            .iter()
            .copied()
            .filter(|c| self.vertex_cells[v as usize].contains(c))
            .collect();
        match shared.as_slice() {
            [x, y] if *x == a && *y != a => Some(*y),
            [x, y] if *y == a && *x != a => Some(*x),
            _ => None,
        }
    }

    /// Divides cell `a` across its non-adjacent edges `k < l` (see the
    /// module doc); the new cell gets tag `new_tag`. Refused as a
    /// [`CyclingRefusal::Sliver`] when a daughter would get less than
    /// `min_fraction` of the parent's area.
    pub fn divide_cell(
        &mut self,
        a: usize,
        k: usize,
        l: usize,
        new_tag: u64,
        min_fraction: f64,
    ) -> Result<Split, CyclingRefusal> {
        let n = self.cell_len[a] as usize;
        if n < 4 {
            return Err(CyclingRefusal::TooFewSides);
        }
        if !(k < l && l < n && l - k >= 2 && !(k == 0 && l == n - 1)) {
            return Err(CyclingRefusal::AdjacentEdges);
        }
        let c = self.cell(a).to_vec();
        let (vk, vk1, vl, vl1) = (c[k], c[k + 1], c[l], c[(l + 1) % n]);
        let au = a as u32;
        let (Some(x), Some(y)) = (self.across(au, vk, vk1), self.across(au, vl, vl1)) else {
            return Err(CyclingRefusal::DegenerateCells);
        };
        let saved = self.clone();
        let bx = self.periodic_box;
        let midpoint = |s: &Self, u: u32, v: u32| {
            let (ru, rv) = (s.positions[u as usize], s.positions[v as usize]);
            bx.wrap(ru + 0.5 * bx.delta(ru, rv))
        };
        let (rp, rq) = (midpoint(self, vk, vk1), midpoint(self, vl, vl1));
        let (p, q) = (self.n_vertices() as u32, self.n_vertices() as u32 + 1);
        let d = self.n_cells() as u32;

        let mut first = vec![p];
        first.extend_from_slice(&c[k + 1..=l]);
        first.push(q);
        let mut second = vec![q];
        second.extend_from_slice(&c[l + 1..]);
        second.extend_from_slice(&c[..=k]);
        second.push(p);

        let extra = if x == y { 2 } else { 1 };
        let need = first
            .len()
            .max(second.len())
            .max(self.cell_len[x as usize] as usize + extra)
            .max(self.cell_len[y as usize] as usize + extra);
        if need > self.stride {
            self.grow_stride(need);
        }
        // Neighbours across the split edges list them the other way round.
        self.insert_after(x as usize, vk1, p);
        self.insert_after(y as usize, vl1, q);

        self.positions.extend([rp, rq]);
        self.vertex_cells.extend([[au, d, x], [au, d, y]]);
        self.vertex_neighbours.extend([[vk, vk1, q], [vl, vl1, p]]);
        replace(&mut self.vertex_neighbours[vk as usize], vk1, p);
        replace(&mut self.vertex_neighbours[vk1 as usize], vk, p);
        replace(&mut self.vertex_neighbours[vl as usize], vl1, q);
        replace(&mut self.vertex_neighbours[vl1 as usize], vl, q);
        for &v in &second[1..second.len() - 1] {
            replace(&mut self.vertex_cells[v as usize], au, d);
        }

        let stride = self.stride;
        let row = &mut self.cell_vertices[a * stride..(a + 1) * stride];
        row.fill(u32::MAX);
        row[..first.len()].copy_from_slice(&first);
        self.cell_len[a] = first.len() as u32;
        let start = self.cell_vertices.len();
        self.cell_vertices.resize(start + stride, u32::MAX);
        self.cell_vertices[start..start + second.len()].copy_from_slice(&second);
        self.cell_len.push(second.len() as u32);
        self.cell_tags.push(new_tag);

        let mut poly = Vec::new();
        let areas: Result<Vec<f64>, _> = [au, d, x, y]
            .iter()
            .map(|&z| self.check_cell(z as usize, &mut poly))
            .collect();
        let refusal = match areas {
            Err(_) => Some(CyclingRefusal::WouldFold),
            // Both daughters simple leaves one way for the new edge to meet another:
            // a corner on it within rounding, which repeated divisions without
            // relaxation make (each midpoint is collinear with its edge, so a
            // chain of midpoints is straight and a chord between two of its
            // edges runs along it; found by the proptest below).
            Ok(_) if self.new_edges_meet_others(&[(p, q)], &c) => Some(CyclingRefusal::WouldFold),
            // The two daughters' areas sum to the parent's.
            Ok(v) if v[0].min(v[1]) < min_fraction * (v[0] + v[1]) => Some(CyclingRefusal::Sliver),
            Ok(_) => None,
        };
        if let Some(r) = refusal {
            *self = saved;
            return Err(r);
        }
        self.rebuild_vertex_slots();
        Ok(Split {
            midpoints: [rp, rq],
            daughter: d as usize,
        })
    }

    /// Removes the triangular cell `a`, merging its three vertices into one
    /// at its centroid (returned, wrapped). The last cell takes index `a`.
    pub fn remove_triangle(&mut self, a: usize) -> Result<Vec2, CyclingRefusal> {
        if self.cell_len[a] != 3 {
            return Err(CyclingRefusal::NotATriangle);
        }
        let c: [u32; 3] = [0, 1, 2].map(|k| self.cell(a)[k]);
        let au = a as u32;
        // Neighbour across edge c[k] -> c[k+1], and the outer neighbour of
        // each corner.
        let mut around = [0u32; 3];
        let mut outer = [0u32; 3];
        for k in 0..3 {
            around[k] = self
                .across(au, c[k], c[(k + 1) % 3])
                .ok_or(CyclingRefusal::DegenerateCells)?;
            outer[k] = self.vertex_neighbours[c[k] as usize]
                .iter()
                .copied()
                .find(|w| !c.contains(w))
                .ok_or(CyclingRefusal::DegenerateCells)?;
        }
        if around.iter().any(|&x| self.cell_len[x as usize] < 4) {
            return Err(CyclingRefusal::NeighbourTooSmall);
        }
        let distinct = |s: [u32; 3]| s[0] != s[1] && s[1] != s[2] && s[0] != s[2];
        if !distinct(around) || !distinct(outer) {
            return Err(CyclingRefusal::DegenerateCells);
        }
        let saved = self.clone();
        let mut poly = Vec::new();
        let origin = self.cell_polygon(a, &mut poly);
        let centroid = self.periodic_box.wrap(origin + polygon::centroid(&poly));
        let keep = c[0];
        for &x in &around {
            self.merge_in_cell(x as usize, &c, keep);
        }
        self.vertex_cells[keep as usize] = around;
        self.vertex_neighbours[keep as usize] = outer;
        for k in 1..3 {
            replace(&mut self.vertex_neighbours[outer[k] as usize], c[k], keep);
        }
        // The merged vertex goes to the centroid or, when that folds a
        // neighbour (a thin one), to one of the three corners.
        let places = [
            centroid,
            saved.positions[c[0] as usize],
            saved.positions[c[1] as usize],
            saved.positions[c[2] as usize],
        ];
        // The three edges at the merged vertex are the only ones made or
        // moved; what they can sweep over is the corners of the cells around
        // (the neighbours stay simple one by one, yet one can overlap the
        // next: found by the proptest below).
        let spokes = self.vertex_neighbours[keep as usize].map(|w| (keep, w));
        let mut corners: Vec<u32> = around
            .iter()
            .flat_map(|&x| self.cell(x as usize).to_vec())
            .collect();
        corners.sort_unstable();
        corners.dedup();
        let Some(centre) = places.into_iter().find(|&r| {
            self.positions[keep as usize] = r;
            around
                .iter()
                .all(|&x| self.check_cell(x as usize, &mut poly).is_ok())
                && !self.new_edges_meet_others(&spokes, &corners)
        }) else {
            *self = saved;
            return Err(CyclingRefusal::WouldFold);
        };
        self.swap_remove_cell(a);
        let (hi, lo) = (c[1].max(c[2]), c[1].min(c[2]));
        self.swap_remove_vertex(hi as usize);
        self.swap_remove_vertex(lo as usize);
        self.rebuild_vertex_slots();
        Ok(centre)
    }

    /// Gives the triangular neighbours of cell `a` a fourth side, so that
    /// `a` can be removed: for a triangle `N` sharing the edge `u - v` with
    /// `a`, a T1 on the edge from its third corner `w` away from `N` (whose
    /// two cells lose a side, while `N` gains one). Returns whether every
    /// triangular neighbour gained a side.
    pub fn grow_triangular_neighbours(&mut self, a: usize, lambda: f64) -> bool {
        let own: Vec<u32> = self.cell(a).to_vec();
        let mut all = true;
        for k in 0..own.len() {
            let (u, v) = (own[k], own[(k + 1) % own.len()]);
            let Some(x) = self.across(a as u32, u, v) else {
                continue;
            };
            if self.cell_len[x as usize] != 3 {
                continue;
            }
            let corners: Vec<u32> = self.cell(x as usize).to_vec();
            let Some(&w) = corners.iter().find(|&&w| w != u && w != v) else {
                continue;
            };
            let Some(out) = self.vertex_neighbours[w as usize]
                .iter()
                .copied()
                .find(|z| !corners.contains(z))
            else {
                all = false;
                continue;
            };
            if self.flip(w as usize, out as usize, lambda).is_err() {
                all = false;
            }
        }
        all
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::voronoi_mesh;
    use super::*;
    use proptest::prelude::*;

    /// T1s on cell `a`'s edges (each shrunk first, as the dynamics would)
    /// until it is a triangle; `false` when no edge can be flipped.
    fn make_triangle(mesh: &mut VertexMesh, a: usize) -> bool {
        while mesh.cell(a).len() > 3 {
            let c = mesh.cell(a).to_vec();
            let flipped = (0..c.len()).any(|k| {
                let (i, j) = (c[k] as usize, c[(k + 1) % c.len()] as usize);
                let before = mesh.clone();
                mesh.shrink_edge(i, j, 0.05);
                let ok = mesh.check_geometry().is_ok() && mesh.flip(i, j, 1.0).is_ok();
                if !ok || mesh.sanity_check().is_err() {
                    *mesh = before;
                    return false;
                }
                true
            });
            if !flipped {
                return false;
            }
        }
        true
    }

    /// The mesh as comparable arrays.
    fn arrays(mesh: &VertexMesh) -> (Vec<u64>, Vec<u64>, Vec<Vec2>, Vec<u64>) {
        let (o, v) = mesh.compressed_cells();
        (o, v, mesh.positions().to_vec(), mesh.cell_tags().to_vec())
    }

    /// Applies `ops` (division, T1 or removal, with their random picks) to
    /// a random mesh, checking every invariant after every edit; returns
    /// the divisions and removals performed.
    fn run_ops(seed: u64, ops: &[(u8, usize, usize)]) -> Result<(usize, usize), TestCaseError> {
        let mut mesh = voronoi_mesh(40 + (seed % 40) as usize, seed);
        let n0 = mesh.n_cells();
        let (mut divisions, mut removals) = (0usize, 0usize);
        let mut next_tag = 1_000_000u64;
        for &(op, pick, pick2) in ops {
            let before = arrays(&mesh);
            match op {
                0 => {
                    let a = pick % mesh.n_cells();
                    let pairs = mesh.division_pairs(a);
                    if pairs.is_empty() {
                        continue;
                    }
                    let (k, l) = pairs[pick2 % pairs.len()];
                    match mesh.divide_cell(a, k, l, next_tag, 0.0) {
                        Ok(_) => {
                            divisions += 1;
                            next_tag += 1;
                        }
                        Err(_) => prop_assert_eq!(arrays(&mesh), before),
                    }
                }
                1 => {
                    let i = pick % mesh.n_vertices();
                    let j = mesh.vertex_neighbours(i)[pick2 % 3] as usize;
                    let saved = mesh.clone();
                    mesh.shrink_edge(i, j, 0.05);
                    if mesh.check_geometry().is_err() {
                        mesh = saved;
                        continue;
                    }
                    let _ = mesh.flip(i, j, 2.0);
                }
                _ => {
                    let a = pick % mesh.n_cells();
                    if !make_triangle(&mut mesh, a) {
                        continue;
                    }
                    let before = arrays(&mesh);
                    match mesh.remove_triangle(a) {
                        Ok(_) => removals += 1,
                        Err(_) => prop_assert_eq!(arrays(&mesh), before),
                    }
                }
            }
            prop_assert!(mesh.sanity_check().is_ok(), "{:?}", mesh.sanity_check());
            prop_assert_eq!(mesh.n_cells(), n0 + divisions - removals);
        }
        Ok((divisions, removals))
    }

    #[test]
    fn the_random_sequences_do_divide_and_remove() {
        let mut x = 12345u64;
        let ops: Vec<(u8, usize, usize)> = (0..200)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (
                    (x >> 60) as u8 % 3,
                    (x >> 20) as usize % 100_000,
                    (x >> 8) as usize % 100,
                )
            })
            .collect();
        let (divisions, removals) = run_ops(7, &ops).unwrap();
        assert!(
            divisions > 20 && removals > 5,
            "{divisions} divisions, {removals} removals"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// Long random sequences of divisions (random cell, random edge
        /// pair), T1s on short edges and removals of cells first reduced to
        /// triangles keep every invariant after every edit; a refused edit
        /// changes nothing; the cell count is the initial one plus divisions
        /// minus removals, and tags stay unique (the sanity check).
        #[test]
        fn random_divisions_removals_and_t1s_keep_the_mesh_valid(
            seed in 0u64..1000,
            ops in proptest::collection::vec((0u8..3, 0usize..100_000, 0usize..100), 1..80),
        ) {
            run_ops(seed, &ops)?;
        }
    }

    #[test]
    fn division_adds_one_cell_two_vertices_and_keeps_the_mesh_valid() {
        let mut mesh = voronoi_mesh(60, 3);
        let (nc, nv) = (mesh.n_cells(), mesh.n_vertices());
        let a = (0..nc).find(|&a| mesh.cell(a).len() >= 5).unwrap();
        let area_before: f64 = mesh.areas_perimeters()[a].0;
        let split = mesh.divide_cell(a, 0, 2, 1000, 0.0).unwrap();
        assert_eq!((mesh.n_cells(), mesh.n_vertices()), (nc + 1, nv + 2));
        assert_eq!(split.daughter, nc);
        assert_eq!(mesh.cell_tags()[nc], 1000);
        mesh.sanity_check().unwrap();
        let ap = mesh.areas_perimeters();
        assert!((ap[a].0 + ap[nc].0 - area_before).abs() < 1e-12);
    }

    #[test]
    fn adjacent_edges_are_refused() {
        let mut mesh = voronoi_mesh(60, 3);
        let a = (0..mesh.n_cells())
            .find(|&a| mesh.cell(a).len() >= 5)
            .unwrap();
        assert_eq!(
            mesh.divide_cell(a, 0, 1, 7, 0.0),
            Err(CyclingRefusal::AdjacentEdges)
        );
        assert!(mesh.division_pairs(a).iter().all(|&(k, l)| l - k >= 2));
    }

    #[test]
    fn removing_a_triangle_merges_its_vertices() {
        let mut mesh = voronoi_mesh(60, 5);
        // Make a triangle by T1s on the edges of a small cell.
        let a = (0..mesh.n_cells())
            .min_by(|&x, &y| mesh.cell(x).len().cmp(&mesh.cell(y).len()))
            .unwrap();
        let tag = mesh.cell_tags()[a];
        while mesh.cell(a).len() > 3 {
            let c = mesh.cell(a).to_vec();
            let flipped = (0..c.len()).any(|k| {
                let (i, j) = (c[k] as usize, c[(k + 1) % c.len()] as usize);
                mesh.shrink_edge(i, j, 0.01);
                mesh.flip(i, j, 1.0).is_ok()
            });
            assert!(flipped, "no edge of cell {a} could be flipped");
        }
        mesh.sanity_check().unwrap();
        // A triangle has no two non-adjacent edges.
        assert!(mesh.division_pairs(a).is_empty());
        assert_eq!(
            mesh.divide_cell(a, 0, 2, 7, 0.0),
            Err(CyclingRefusal::TooFewSides)
        );
        let (nc, nv) = (mesh.n_cells(), mesh.n_vertices());
        mesh.remove_triangle(a).unwrap();
        assert_eq!((mesh.n_cells(), mesh.n_vertices()), (nc - 1, nv - 2));
        assert!(!mesh.cell_tags().contains(&tag));
        mesh.sanity_check().unwrap();
    }
}
