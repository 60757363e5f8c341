//! Untangling: the last resort for cells that no exchange repairs.
//!
//! The fold repair ([`super::t1`]) undoes a fold by the neighbour exchange
//! the discrete protocol missed. Some invalid cells are not one missed
//! exchange away from a valid mesh: a daughter twisted into a bow-tie
//! quadrilateral whose opposite edges cross (the AVM at tau_delta = 30,
//! seed 4, t = 570), or a cell turned inside out. Their topology is sound
//! (every edit keeps it so); only the positions are tangled. So the
//! untangling keeps the topology and re-places the vertices of a patch of
//! cells around the invalid ones at Tutte's barycentric embedding: every
//! vertex inside the patch at the mean of its three neighbours, the
//! patch's rim fixed (only the rim's positions enter: a blow-up can fling
//! a tangled vertex across the box, as in the AVM cycling at
//! tau_delta = 30, seed 24). For a convex rim Tutte's theorem makes every cell of
//! the patch convex and the patch a tiling; a vertex-mesh rim is a zigzag,
//! not convex, so the result is checked: patches of one, two and three
//! rings of neighbours are tried in turn, and one is kept only if the
//! whole mesh then passes [`VertexMesh::sanity_check`]. When no patch
//! around all the invalid cells at once does, each tangle is mended in
//! turn with its own patch (the smallest that leaves the patch's cells
//! valid), and the result is kept if the whole mesh then passes: tangles
//! far apart may need patches of different sizes (the AVM's relaxation of
//! a random start at N = 30000, s0 = 3.8, `run.relax` = 0.5: five invalid
//! cells, each mended alone by one, two or three rings, no ring count
//! mending all five). Otherwise the mesh is left as it was.
//!
//! The re-placement is not dynamics: vertices jump (by up to a cell size)
//! and the energy changes. It is meant only where a run would otherwise
//! stop (a fold older than `run.fold_grace`, or a failed check), so a run
//! that never meets such a state is unchanged, and every use is counted.

use super::VertexMesh;
use crate::Vec2;
use nalgebra::DMatrix;
use std::collections::HashMap;

/// Rings of neighbouring cells around the invalid ones, tried in order:
/// each larger patch moves its rim farther from the tangle (on the
/// module tests' hand-built tangles one ring mends most, two the rest).
const RINGS: [usize; 3] = [1, 2, 3];

/// What one untangling did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Untangled {
    /// Invalid cells made valid.
    pub cells: u64,
    /// Vertices re-placed.
    pub vertices: u64,
    /// The largest distance a vertex was moved.
    pub largest_move: f64,
}

/// Why an untangling was refused (the mesh is unchanged).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UntangleRefusal {
    /// The mesh's topology is broken: positions cannot mend it.
    Topology,
    /// No patch tried gave a valid mesh.
    NoPatch,
}

impl VertexMesh {
    /// The cells that fail [`VertexMesh::check_cell`] (not simple, not
    /// counter-clockwise, or wider than half the box), in index order.
    pub fn invalid_cells(&self) -> Vec<usize> {
        let mut poly = Vec::new();
        (0..self.n_cells())
            .filter(|&a| self.check_cell(a, &mut poly).is_err())
            .collect()
    }

    /// Re-places the vertices around every invalid cell (module docs).
    /// On success every invariant of [`VertexMesh::sanity_check`] holds;
    /// a refusal leaves the mesh unchanged. A valid mesh is left alone
    /// (`cells` 0). Only positions change, so the gather pattern stays.
    pub fn untangle(&mut self) -> Result<Untangled, UntangleRefusal> {
        self.check_topology()
            .map_err(|_| UntangleRefusal::Topology)?;
        let bad = self.invalid_cells();
        if bad.is_empty() && self.check_geometry().is_ok() {
            return Ok(Untangled {
                cells: 0,
                vertices: 0,
                largest_move: 0.0,
            });
        }
        // One patch around every invalid cell, kept when the whole mesh
        // passes.
        for rings in RINGS {
            let patch = self.patch(&bad, rings);
            let placed = self.place_patch(&patch, |mesh, _| mesh.check_geometry().is_ok());
            if let Some((vertices, largest_move)) = placed {
                return Ok(Untangled {
                    cells: bad.len() as u64,
                    vertices,
                    largest_move,
                });
            }
        }
        self.untangle_each(bad)
    }

    /// Each tangle of `bad` (the invalid cells) in turn, with the smallest
    /// patch that leaves its own cells valid; a tangle whose patches all
    /// meet another tangle still invalid waits until another is mended.
    /// Kept when every tangle is mended and the whole mesh then passes,
    /// else every position is put back.
    fn untangle_each(&mut self, mut bad: Vec<usize>) -> Result<Untangled, UntangleRefusal> {
        let before = self.positions.clone();
        let mut done = Untangled {
            cells: 0,
            vertices: 0,
            largest_move: 0.0,
        };
        // The cells of tangles tried since the last one mended.
        let mut waiting: Vec<usize> = Vec::new();
        while let Some(&first) = bad.iter().find(|a| !waiting.contains(a)) {
            // The tangle's invalid cells, of the last patch tried.
            let mut seeds = Vec::new();
            let mended = RINGS.iter().find_map(|&rings| {
                let patch;
                (seeds, patch) = self.tangle_patch(first, &bad, rings);
                let valid = |mesh: &Self, free: &[usize]| mesh.patch_is_valid(&patch, free);
                self.place_patch(&patch, valid)
            });
            let Some((vertices, largest_move)) = mended else {
                waiting.extend(seeds);
                continue;
            };
            done.cells += seeds.len() as u64;
            done.vertices += vertices;
            done.largest_move = done.largest_move.max(largest_move);
            // Only the patch's cells moved, and they are valid now: the
            // list loses at least this tangle's cells.
            bad = self.invalid_cells();
            waiting.clear();
        }
        if bad.is_empty() && self.check_geometry().is_ok() {
            Ok(done)
        } else {
            self.positions = before;
            Err(UntangleRefusal::NoPatch)
        }
    }

    /// The invalid cells of the tangle of invalid cell `first` and its
    /// patch of `rings`: the tangle is `first` and
    /// every cell of `bad` within two rings of it or of another of the
    /// tangle's cells (or within `rings`, if more), so that a tangle that
    /// left valid cells between its invalid ones is one tangle and no
    /// invalid cell lies on the patch's rim.
    fn tangle_patch(&self, first: usize, bad: &[usize], rings: usize) -> (Vec<usize>, Vec<usize>) {
        let mut seeds = vec![first];
        loop {
            let reach = self.patch(&seeds, rings.max(2));
            let reached: Vec<usize> = bad
                .iter()
                .copied()
                .filter(|a| reach.binary_search(a).is_ok() && !seeds.contains(a))
                .collect();
            if reached.is_empty() {
                let patch = self.patch(&seeds, rings);
                return (seeds, patch);
            }
            seeds.extend(reached);
            seeds.sort_unstable();
        }
    }

    /// Whether the cells of `patch` are valid ([`VertexMesh::check_cell`])
    /// and no edge at one of its `free` vertices (the moved ones) crosses
    /// another edge of the patch's vertices: what the whole mesh's check
    /// would find in the patch, where other tangles may still be invalid.
    fn patch_is_valid(&self, patch: &[usize], free: &[usize]) -> bool {
        let mut poly = Vec::new();
        if !patch.iter().all(|&a| self.check_cell(a, &mut poly).is_ok()) {
            return false;
        }
        let moved: Vec<(u32, u32)> = free
            .iter()
            .flat_map(|&v| self.vertex_neighbours[v].map(|w| (v as u32, w)))
            .collect();
        let mut near: Vec<u32> = patch
            .iter()
            .flat_map(|&a| self.cell(a).iter().copied())
            .collect();
        near.sort_unstable();
        near.dedup();
        !self.new_edges_cross_others(&moved, &near)
    }

    /// Moves the free vertices of `patch` to their barycentric places and
    /// keeps them there when `accept(mesh, free vertices)` says so
    /// (returning how many moved and the largest move); otherwise puts them
    /// back.
    fn place_patch(
        &mut self,
        patch: &[usize],
        accept: impl FnOnce(&Self, &[usize]) -> bool,
    ) -> Option<(u64, f64)> {
        let free = self.free_vertices(patch);
        let placed = self.barycentric(patch, &free)?;
        let old: Vec<Vec2> = free.iter().map(|&v| self.positions[v]).collect();
        let bx = self.periodic_box;
        let mut largest_move: f64 = 0.0;
        for (&v, &p) in free.iter().zip(&placed) {
            largest_move = largest_move.max(bx.delta(self.positions[v], p).norm());
            self.positions[v] = bx.wrap(p);
        }
        if accept(self, &free) {
            return Some((free.len() as u64, largest_move));
        }
        for (&v, &p) in free.iter().zip(&old) {
            self.positions[v] = p;
        }
        None
    }

    /// `seeds` and every cell within `rings` steps of one (a step: to the
    /// cells around one of a cell's vertices), sorted.
    fn patch(&self, seeds: &[usize], rings: usize) -> Vec<usize> {
        let mut patch = seeds.to_vec();
        for _ in 0..rings {
            let grown: Vec<usize> = patch
                .iter()
                .flat_map(|&a| self.cell(a).iter())
                .flat_map(|&v| self.vertex_cells[v as usize])
                .map(|c| c as usize)
                .collect();
            patch.extend(grown);
            patch.sort_unstable();
            patch.dedup();
        }
        patch
    }

    /// The vertices of `patch` (sorted cells) whose three cells all lie in
    /// it, sorted: those a re-placement may move without touching a cell
    /// outside.
    fn free_vertices(&self, patch: &[usize]) -> Vec<usize> {
        let inside = |c: u32| patch.binary_search(&(c as usize)).is_ok();
        let mut free: Vec<usize> = patch
            .iter()
            .flat_map(|&a| self.cell(a).iter())
            .map(|&v| v as usize)
            .filter(|&v| self.vertex_cells[v].iter().all(|&c| inside(c)))
            .collect();
        free.sort_unstable();
        free.dedup();
        free
    }

    /// Tutte's embedding of `free` (sorted; the free vertices of `patch`):
    /// each at the mean of its three neighbours, the rim (the patch's
    /// other vertices) fixed. Only the rim's positions enter, unwrapped
    /// along the rim's own edges: every cell at a rim vertex is valid (an
    /// invalid cell's vertices are all free), so those edges are short and
    /// their minimum images true, whereas a tangle may have flung a free
    /// vertex across the box. `None` when there is nothing to place, a rim
    /// vertex is reached at two different places (the patch wraps the
    /// torus), or there is no rim or a part of `free` does not touch it.
    fn barycentric(&self, patch: &[usize], free: &[usize]) -> Option<Vec<Vec2>> {
        let bx = self.periodic_box;
        let index = |v: usize| free.binary_search(&v).ok();
        let m = free.len();
        if m == 0 {
            return None;
        }
        let mut rim: Vec<u32> = patch
            .iter()
            .flat_map(|&a| self.cell(a).iter().copied())
            .filter(|&v| index(v as usize).is_none())
            .collect();
        rim.sort_unstable();
        rim.dedup();
        // Each part of the rim unwrapped from its first vertex; a part
        // after the first (the rim of a hole) placed by the minimum image
        // from the first's start (the patch is far smaller than the box:
        // the final check decides).
        let on_rim = |v: u32| rim.binary_search(&v).is_ok();
        let mut at: HashMap<u32, Vec2> = HashMap::with_capacity(rim.len());
        let origin = self.positions[*rim.first()? as usize];
        let half = 0.5 * bx.lx().min(bx.ly());
        let mut stack = Vec::new();
        for &start in &rim {
            if at.contains_key(&start) {
                continue;
            }
            at.insert(
                start,
                origin + bx.delta(origin, self.positions[start as usize]),
            );
            stack.push(start);
            while let Some(v) = stack.pop() {
                let here = at[&v];
                for &u in &self.vertex_neighbours[v as usize] {
                    if !on_rim(u) {
                        continue;
                    }
                    let there =
                        here + bx.delta(self.positions[v as usize], self.positions[u as usize]);
                    let seen = *at.entry(u).or_insert_with(|| {
                        stack.push(u);
                        there
                    });
                    // Reached again by another path: the same place, or
                    // the patch wraps the torus.
                    if (seen - there).norm() > 1e-9 * half {
                        return None;
                    }
                }
            }
        }
        // Row `v`: 3 x_v - (free neighbours) = (rim neighbours).
        let mut laplacian = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DMatrix::<f64>::zeros(m, 2);
        for (row, &v) in free.iter().enumerate() {
            laplacian[(row, row)] = 3.0;
            for &u in &self.vertex_neighbours[v] {
                match index(u as usize) {
                    Some(col) => laplacian[(row, col)] -= 1.0,
                    None => {
                        // A free vertex's neighbours are vertices of its
                        // cells, all in the patch: free or on the rim.
                        let p = at.get(&u)?;
                        rhs[(row, 0)] += p.x;
                        rhs[(row, 1)] += p.y;
                    }
                }
            }
        }
        // Symmetric, and positive definite exactly when every connected
        // part of `free` touches the rim.
        let solution = laplacian.cholesky()?.solve(&rhs);
        Some(
            (0..m)
                .map(|row| Vec2::new(solution[(row, 0)], solution[(row, 1)]))
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::{UntangleRefusal, Untangled};
    use crate::polygon;
    use crate::vertex_mesh::test_support::voronoi_mesh;
    use crate::vertex_mesh::VertexMesh;
    use crate::Vec2;

    /// Untangles `mesh` and checks the discipline: valid afterwards, or
    /// refused with every position as it was. Returns the outcome.
    fn untangle_checked(mesh: &mut VertexMesh) -> Result<Untangled, UntangleRefusal> {
        let before = mesh.clone();
        let outcome = mesh.untangle();
        match &outcome {
            Ok(_) => mesh
                .sanity_check()
                .expect("an accepted untangling is valid"),
            Err(_) => assert_eq!(
                mesh.positions(),
                before.positions(),
                "a refused untangling changed the mesh"
            ),
        }
        // Topology is never touched.
        for a in 0..mesh.n_cells() {
            assert_eq!(mesh.cell(a), before.cell(a));
        }
        outcome
    }

    /// Cell `a` turned inside out: its vertices mirrored in the vertical
    /// line through its centroid (signed area negated, its neighbours
    /// folded across it).
    fn invert_cell(mesh: &mut VertexMesh, a: usize) {
        let bx = mesh.periodic_box();
        let centre = mesh.centroid(a);
        let mut p = mesh.positions().to_vec();
        for &v in mesh.cell(a) {
            let d = bx.delta(centre, p[v as usize]);
            p[v as usize] = centre + Vec2::new(-d.x, d.y);
        }
        mesh.set_positions(&p);
    }

    /// A daughter twisted into a bow-tie: two neighbouring vertices of a
    /// quadrilateral (or any cell) swapped, so that its edges on both sides
    /// of them cross (the state of the AVM at tau_delta = 30, seed 4).
    fn twist_cell(mesh: &mut VertexMesh, a: usize) {
        let c = mesh.cell(a).to_vec();
        let mut p = mesh.positions().to_vec();
        p.swap(c[0] as usize, c[1] as usize);
        mesh.set_positions(&p);
    }

    /// A needle corner crossed by the motion: one vertex of cell `a` driven
    /// through the cell to beyond its opposite side (`reach` times the
    /// distance to the centroid past it).
    fn drive_corner_through(mesh: &mut VertexMesh, a: usize, reach: f64) {
        let bx = mesh.periodic_box();
        let v = mesh.cell(a)[0] as usize;
        let centre = mesh.centroid(a);
        let mut p = mesh.positions().to_vec();
        p[v] = centre - reach * bx.delta(centre, p[v]);
        mesh.set_positions(&p);
    }

    /// A daughter folded across its neighbour: cell `a` divided across its
    /// first pair of edges, then the daughter's first new corner (the
    /// midpoint of the parent's cut edge) mirrored through the centroid of
    /// the neighbour across that edge, to its far side (a triangle parent,
    /// which cannot divide, is left valid and skipped by the test).
    fn fold_daughter(mesh: &mut VertexMesh, a: usize) {
        let Some(&(k, l)) = mesh.division_pairs(a).first() else {
            return;
        };
        let tag = mesh.cell_tags().iter().max().map_or(0, |t| t + 1);
        let Ok(split) = mesh.divide_cell(a, k, l, tag, 0.0) else {
            return;
        };
        let bx = mesh.periodic_box();
        let d = split.daughter;
        let Some(&v) = mesh.cell(d).iter().find(|&&v| {
            bx.delta(mesh.positions()[v as usize], split.midpoints[0])
                .norm()
                < 1e-12
        }) else {
            return;
        };
        let v = v as usize;
        let Some(&n) = mesh
            .vertex_cells(v)
            .iter()
            .find(|&&c| c as usize != a && c as usize != d)
        else {
            return;
        };
        let centre = mesh.centroid(n as usize);
        let mut p = mesh.positions().to_vec();
        p[v] = centre + bx.delta(p[v], centre);
        mesh.set_positions(&p);
    }

    /// One vertex of cell `a` flung across the box (by 0.6 box lengths:
    /// its edges' minimum images now point the wrong way round the torus,
    /// as after a blow-up).
    fn fling_corner(mesh: &mut VertexMesh, a: usize) {
        let v = mesh.cell(a)[0] as usize;
        let mut p = mesh.positions().to_vec();
        p[v] += Vec2::new(0.6 * mesh.periodic_box().lx(), 0.1);
        mesh.set_positions(&p);
    }

    /// Each hand-built tangle, on every cell of a 100-cell mesh (those it
    /// leaves valid skipped): whatever the outcome, the discipline holds
    /// (valid, or unchanged); and nearly all are mended: measured 100 of
    /// 100 inverted, 99 of 100 twisted, 98 of 99 and 99 of 100 corners
    /// driven 1.3 and 2 times through, 98 of 100 flung across the box, 72
    /// of 72 daughters folded across their neighbour (the misses: in this
    /// small box a patch of two rings has a rim too wide to unwrap), so
    /// the bounds (60 tangled, 90% mended) fail if the operation stops
    /// mending these states.
    #[test]
    fn untangling_mends_hand_built_tangles_or_leaves_the_mesh_unchanged() {
        type Tangle = fn(&mut VertexMesh, usize);
        let tangles: [(&str, Tangle); 6] = [
            ("inverted", invert_cell),
            ("twisted", twist_cell),
            ("corner through", |m, a| drive_corner_through(m, a, 1.3)),
            ("corner far through", |m, a| drive_corner_through(m, a, 2.0)),
            ("flung across the box", fling_corner),
            ("daughter folded across its neighbour", fold_daughter),
        ];
        let mesh = voronoi_mesh(100, 7);
        for (name, tangle) in tangles {
            let (mut tangled, mut mended) = (0, 0);
            for a in 0..mesh.n_cells() {
                let mut m = mesh.clone();
                tangle(&mut m, a);
                if m.sanity_check().is_ok() {
                    continue;
                }
                tangled += 1;
                if let Ok(u) = untangle_checked(&mut m) {
                    assert!(u.cells >= 1 && u.vertices >= 3, "{name} {a}: {u:?}");
                    mended += 1;
                }
            }
            assert!(
                tangled >= 60 && 10 * mended >= 9 * tangled,
                "{name}: {mended} of {tangled} mended"
            );
        }
    }

    /// The ring counts whose one patch around the invalid cells mends
    /// `mesh` (the first attempt of the untangling, ring by ring).
    fn rings_that_mend(mesh: &VertexMesh) -> Vec<usize> {
        let bad = mesh.invalid_cells();
        super::RINGS
            .into_iter()
            .filter(|&rings| {
                let mut m = mesh.clone();
                let patch = m.patch(&bad, rings);
                m.place_patch(&patch, |m, _| m.check_geometry().is_ok())
                    .is_some()
            })
            .collect()
    }

    /// Two tangles far apart that no one ring count mends together (each
    /// mended alone by patches of other sizes, so that one patch around
    /// both, the first attempt, fails) are mended each with its own patch
    /// (without that second attempt every pair here would be refused):
    /// pairs of hand-built tangles (inverted, twisted, a corner driven 2
    /// and 3 times through) on every third cell of a 400-cell mesh, at
    /// least a third of the box apart (their patches may still meet: one
    /// tangle then waits for the other).
    #[test]
    fn tangles_far_apart_that_need_patches_of_different_sizes_are_mended() {
        type Tangle = fn(&mut VertexMesh, usize);
        let tangles: [Tangle; 4] = [
            invert_cell,
            twist_cell,
            |m, a| drive_corner_through(m, a, 2.0),
            |m, a| drive_corner_through(m, a, 3.0),
        ];
        // The first pairs (of 3373 on every cell).
        const PAIRS: usize = 60;
        let mesh = voronoi_mesh(400, 11);
        let bx = mesh.periodic_box();
        // Each tangle on each cell, with the ring counts that mend it.
        let mut mended_by = Vec::new();
        for (k, tangle) in tangles.iter().enumerate() {
            for a in (0..mesh.n_cells()).step_by(3) {
                let mut m = mesh.clone();
                tangle(&mut m, a);
                if m.sanity_check().is_ok() {
                    continue;
                }
                let rings = rings_that_mend(&m);
                if !rings.is_empty() {
                    mended_by.push((k, a, rings));
                }
            }
        }
        let mut pairs = 0;
        for (i, (ka, a, ra)) in mended_by.iter().enumerate() {
            for (kb, b, rb) in &mended_by[i + 1..] {
                let apart = bx.delta(mesh.centroid(*a), mesh.centroid(*b)).norm();
                if apart < bx.lx() / 3.0 || ra.iter().any(|r| rb.contains(r)) {
                    continue;
                }
                let mut both = mesh.clone();
                tangles[*ka](&mut both, *a);
                tangles[*kb](&mut both, *b);
                // (Rarely one patch around both mends them after all: the
                // two parts are solved together, at other rounding.)
                if !rings_that_mend(&both).is_empty() {
                    continue;
                }
                let outcome = untangle_checked(&mut both);
                assert!(
                    outcome.is_ok_and(|u| u.cells >= 2),
                    "cells {a} ({ra:?}) and {b} ({rb:?})"
                );
                pairs += 1;
                if pairs == PAIRS {
                    return;
                }
            }
        }
        assert_eq!(pairs, PAIRS);
    }

    /// The mended inverted cell is counter-clockwise again, with the same
    /// vertices in the same order (only positions moved).
    #[test]
    fn an_inverted_cell_is_mended_with_its_topology() {
        let mut mesh = voronoi_mesh(64, 3);
        invert_cell(&mut mesh, 10);
        let mut poly = Vec::new();
        mesh.cell_polygon(10, &mut poly);
        assert!(polygon::area(&poly) < 0.0);
        assert_eq!(mesh.invalid_cells().first(), Some(&10));
        let u = untangle_checked(&mut mesh).expect("mended");
        mesh.cell_polygon(10, &mut poly);
        assert!(polygon::area(&poly) > 0.0);
        assert!(u.largest_move > 0.0 && u.largest_move < 2.0, "{u:?}");
    }

    /// A valid mesh is left alone; a broken topology is refused unchanged.
    #[test]
    fn a_valid_mesh_is_untouched_and_a_broken_topology_refused() {
        let mut mesh = voronoi_mesh(64, 5);
        let before = mesh.positions().to_vec();
        let u = mesh.untangle().expect("valid");
        assert_eq!((u.cells, u.vertices), (0, 0));
        assert_eq!(mesh.positions(), before.as_slice());
        // A vertex listing a cell twice: no placement mends that.
        mesh.vertex_cells[0][1] = mesh.vertex_cells[0][0];
        invert_cell(&mut mesh, 3);
        let moved = mesh.positions().to_vec();
        assert_eq!(mesh.untangle(), Err(UntangleRefusal::Topology));
        assert_eq!(mesh.positions(), moved.as_slice());
    }

    /// A tangle wider than any patch's frame (a cell spread over half the
    /// box of a tiny mesh) is refused with the mesh unchanged.
    #[test]
    fn a_tangle_across_the_whole_box_is_refused_unchanged() {
        let mut mesh = voronoi_mesh(9, 2);
        let mut p = mesh.positions().to_vec();
        let v = mesh.cell(0)[0] as usize;
        p[v] += Vec2::new(0.5 * mesh.periodic_box().lx(), 0.3);
        mesh.set_positions(&p);
        assert!(mesh.sanity_check().is_err());
        assert!(untangle_checked(&mut mesh).is_err());
    }
}
