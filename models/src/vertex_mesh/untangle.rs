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
//! patch's rim fixed. For a convex rim Tutte's theorem makes every cell of
//! the patch convex and the patch a tiling; a vertex-mesh rim is a zigzag,
//! not convex, so the result is checked: patches of one, two and three
//! rings of neighbours are tried in turn, and one is kept only if the
//! whole mesh then passes [`VertexMesh::sanity_check`]. Otherwise the mesh
//! is left as it was.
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
        for rings in RINGS {
            let patch = self.patch(&bad, rings);
            let free = self.free_vertices(&patch);
            let Some(placed) = self.barycentric(&free) else {
                continue;
            };
            let old: Vec<Vec2> = free.iter().map(|&v| self.positions[v]).collect();
            let bx = self.periodic_box;
            let mut largest_move: f64 = 0.0;
            for (&v, &p) in free.iter().zip(&placed) {
                largest_move = largest_move.max(bx.delta(self.positions[v], p).norm());
                self.positions[v] = bx.wrap(p);
            }
            if self.check_geometry().is_ok() {
                return Ok(Untangled {
                    cells: bad.len() as u64,
                    vertices: free.len() as u64,
                    largest_move,
                });
            }
            for (&v, &p) in free.iter().zip(&old) {
                self.positions[v] = p;
            }
        }
        Err(UntangleRefusal::NoPatch)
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

    /// Tutte's embedding of `free` (sorted): each at the mean of its three
    /// neighbours, the others fixed. Positions are unwrapped along the
    /// edges from each connected part's first vertex (edges are short where
    /// cells are not: a frame around one point would misplace the far side
    /// of a wide patch). `None` when there is nothing to place, a vertex
    /// is reached at two different unwrapped places (the patch wraps the
    /// torus), or no fixed vertex holds a part.
    fn barycentric(&self, free: &[usize]) -> Option<Vec<Vec2>> {
        let bx = self.periodic_box;
        let index = |v: usize| free.binary_search(&v).ok();
        let m = free.len();
        if m == 0 {
            return None;
        }
        // Unwrapped positions of the free vertices, part by part, and the
        // equations: row `v`: 3 x_v - (free neighbours) = (fixed ones).
        let mut unwrapped: Vec<Option<Vec2>> = vec![None; m];
        let mut laplacian = DMatrix::<f64>::zeros(m, m);
        let mut rhs = DMatrix::<f64>::zeros(m, 2);
        // A part's fixed vertices where it first reached them (cleared per
        // part: two parts may sit on either side of the box's edge).
        let mut fixed: HashMap<u32, Vec2> = HashMap::new();
        let mut stack = Vec::new();
        let half = 0.5 * bx.lx().min(bx.ly());
        for start in 0..m {
            if unwrapped[start].is_some() {
                continue;
            }
            fixed.clear();
            unwrapped[start] = Some(self.positions[free[start]]);
            stack.push(start);
            while let Some(row) = stack.pop() {
                let v = free[row];
                let here = unwrapped[row]?;
                laplacian[(row, row)] = 3.0;
                for &u in &self.vertex_neighbours[v] {
                    let there = here + bx.delta(self.positions[v], self.positions[u as usize]);
                    let seen = match index(u as usize) {
                        Some(col) => {
                            laplacian[(row, col)] -= 1.0;
                            match unwrapped[col] {
                                Some(seen) => seen,
                                None => {
                                    unwrapped[col] = Some(there);
                                    stack.push(col);
                                    there
                                }
                            }
                        }
                        None => {
                            let seen = *fixed.entry(u).or_insert(there);
                            rhs[(row, 0)] += seen.x;
                            rhs[(row, 1)] += seen.y;
                            seen
                        }
                    };
                    // Reached again by another path: the same place, or
                    // the part wraps the torus.
                    if (seen - there).norm() > 1e-9 * half {
                        return None;
                    }
                }
            }
        }
        // Symmetric, and positive definite exactly when every connected
        // part of `free` touches a fixed vertex.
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

    /// Each hand-built tangle, on every cell of a 100-cell mesh (those it
    /// leaves valid skipped): whatever the outcome, the discipline holds
    /// (valid, or unchanged); and nearly all are mended: measured 100 of
    /// 100 inverted, 100 of 100 twisted, 99 of 99 and 100 of 100 corners
    /// driven 1.3 and 2 times through, so the bounds (90) fail if the
    /// operation stops mending these states.
    #[test]
    fn untangling_mends_hand_built_tangles_or_leaves_the_mesh_unchanged() {
        type Tangle = fn(&mut VertexMesh, usize);
        let tangles: [(&str, Tangle); 4] = [
            ("inverted", invert_cell),
            ("twisted", twist_cell),
            ("corner through", |m, a| drive_corner_through(m, a, 1.3)),
            ("corner far through", |m, a| drive_corner_through(m, a, 2.0)),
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
                tangled >= 90 && mended >= 90,
                "{name}: {mended} of {tangled} mended"
            );
        }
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
