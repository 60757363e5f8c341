//! Renumbering the mesh: cells in a given order, vertices in order of first
//! appearance along the cells (the rule of [`VertexMesh::from_delaunay`]),
//! so that a mesh whose cells are listed along a space-filling curve has
//! its vertices compact in memory too. Geometry and topology are untouched:
//! only the indices move.

use super::VertexMesh;
use crate::order::{gather, inverse};

impl VertexMesh {
    /// Renumbers the cells (new cell `i` is old cell `order[i]`, a
    /// permutation of `0..n_cells`) and the vertices by first appearance
    /// along the new cell lists. Each cell keeps its tag, its vertex cycle
    /// and the vertex it starts at.
    pub fn reorder_cells(&mut self, order: &[u32]) {
        let n_vertices = self.positions.len();
        let mut new_vertex = vec![u32::MAX; n_vertices];
        let mut vertex_order = Vec::with_capacity(n_vertices);
        for &a in order {
            for &v in self.cell(a as usize) {
                if new_vertex[v as usize] == u32::MAX {
                    new_vertex[v as usize] = vertex_order.len() as u32;
                    vertex_order.push(v);
                }
            }
        }
        // Every vertex of a valid mesh is in three cells; a vertex in none
        // (a broken mesh, which the sanity check names) keeps a place.
        for v in 0..n_vertices as u32 {
            if new_vertex[v as usize] == u32::MAX {
                new_vertex[v as usize] = vertex_order.len() as u32;
                vertex_order.push(v);
            }
        }
        let new_cell = inverse(order);
        let stride = self.stride;
        let mut cell_vertices = vec![u32::MAX; order.len() * stride];
        for (i, &a) in order.iter().enumerate() {
            for (slot, &v) in cell_vertices[i * stride..]
                .iter_mut()
                .zip(self.cell(a as usize))
            {
                *slot = new_vertex[v as usize];
            }
        }
        self.cell_vertices = cell_vertices;
        self.cell_len = gather(&self.cell_len, order);
        self.cell_tags = gather(&self.cell_tags, order);
        self.positions = gather(&self.positions, &vertex_order);
        self.vertex_cells = gather(&self.vertex_cells, &vertex_order)
            .into_iter()
            .map(|cells| cells.map(|c| new_cell[c as usize]))
            .collect();
        self.vertex_neighbours = gather(&self.vertex_neighbours, &vertex_order)
            .into_iter()
            .map(|nbrs| nbrs.map(|v| new_vertex[v as usize]))
            .collect();
        self.rebuild_vertex_slots();
    }
}

#[cfg(test)]
mod tests {
    use crate::vertex_mesh::test_support::voronoi_mesh;
    use crate::Vec2;
    use rand::seq::SliceRandom;
    use rand::SeedableRng;

    /// A random renumbering keeps every invariant, every cell (by tag) with
    /// the same polygon, area and perimeter, and the same vertex count;
    /// renumbering back by the sorted tags gives the cells back in order.
    #[test]
    fn a_renumbered_mesh_is_the_same_tiling() {
        let mut mesh = voronoi_mesh(120, 3);
        mesh.sanity_check().expect("valid before");
        let before = mesh.clone();
        let polygon = |m: &crate::vertex_mesh::VertexMesh, a: usize| -> Vec<Vec2> {
            m.cell(a)
                .iter()
                .map(|&v| m.positions()[v as usize])
                .collect()
        };
        let mut order: Vec<u32> = (0..mesh.n_cells() as u32).collect();
        order.shuffle(&mut rand::rngs::StdRng::seed_from_u64(7));
        mesh.reorder_cells(&order);
        mesh.sanity_check().expect("valid after renumbering");
        let (shapes, shapes_before) = (mesh.areas_perimeters(), before.areas_perimeters());
        assert_eq!(mesh.n_vertices(), before.n_vertices());
        for (i, &a) in order.iter().enumerate() {
            assert_eq!(mesh.cell_tags()[i], before.cell_tags()[a as usize]);
            assert_eq!(polygon(&mesh, i), polygon(&before, a as usize));
            assert_eq!(shapes[i], shapes_before[a as usize]);
        }
        // Vertices are numbered by first appearance along the new cells.
        assert_eq!(mesh.cell(0)[0], 0);
        let back = crate::order::inverse(&order);
        mesh.reorder_cells(&back);
        for a in 0..mesh.n_cells() {
            assert_eq!(mesh.cell_tags()[a], before.cell_tags()[a]);
            assert_eq!(polygon(&mesh, a), polygon(&before, a));
        }
    }
}
