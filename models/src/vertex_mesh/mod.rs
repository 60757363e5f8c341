//! The vertex-model mesh: a periodic tiling of the plane by polygonal cells
//! whose corners (vertices) are each shared by exactly three cells.
//!
//! Storage follows spade's idea of topology without geometry: vertices and
//! cells are `u32` indices into structure-of-arrays storage, positions sit in
//! one array beside the topology. Each cell's vertices are stored
//! counter-clockwise in a flat array with a fixed stride (grown when a cell
//! outgrows it), so the force loop walks contiguous memory.
//!
//! The only topology edits are T1 flips ([`t1`]) and the division and
//! removal of cells ([`cycling`]); every edit keeps the invariants that
//! [`VertexMesh::sanity_check`] validates.
//!
//! Submodules: [`cycling`] (division, removal), [`forces`] (shape and
//! motility forces), [`t1`] (neighbour exchanges), [`untangle`] (the last
//! resort for tangled positions), [`sanity`] (invariant checks), [`stress`]
//! (tissue stress); `reorder` renumbers cells and vertices (the shared
//! layer's periodic spatial sort).

mod cell_lanes;
mod cell_lists;
pub mod cycling;
pub mod forces;
mod reorder;
pub mod sanity;
mod scan_lanes;
pub mod stress;
pub mod t1;
pub mod untangle;

use crate::delaunay::{DelaunayError, PeriodicDelaunay};
use crate::error::MeshError;
use crate::polygon;
use crate::{PeriodicBox, Vec2};

pub use forces::Motility;

/// A periodic vertex mesh with stable cell tags.
///
/// Invariants (checked by [`VertexMesh::sanity_check`]): every vertex is in
/// exactly three distinct cells and has three distinct neighbours; every cell
/// has at least three vertices, listed counter-clockwise; every edge is shared
/// by exactly two cells with opposite orientations; `V - E + F = 0`; cell
/// areas are positive and sum to the box area; no two edges cross; positions
/// lie in the box.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct VertexMesh {
    periodic_box: PeriodicBox,
    /// Vertex positions, wrapped into the box.
    positions: Vec<Vec2>,
    /// The three cells around each vertex (no particular order).
    vertex_cells: Vec<[u32; 3]>,
    /// The three vertices joined to each vertex by an edge.
    vertex_neighbours: Vec<[u32; 3]>,
    /// Cell `a`'s vertices, counter-clockwise, at `a * stride ..`.
    cell_vertices: Vec<u32>,
    /// Number of vertices of each cell.
    cell_len: Vec<u32>,
    /// Capacity per cell in `cell_vertices`.
    stride: usize,
    /// Stable identity of each cell (survives reordering of the arrays).
    cell_tags: Vec<u64>,
    /// For each vertex, the three flat indices into `cell_vertices` where it
    /// appears, ascending: the gather pattern of the force loop. Derived from
    /// the cell lists; rebuilt after topology edits.
    vertex_slots: Vec<[u32; 3]>,
    /// Which topology this is: a number no other topology had, taken
    /// whenever `vertex_slots` is rebuilt or updated (so after every
    /// topology edit); a clone shares it, being the same topology. What is
    /// derived from the topology alone may be kept under it between force
    /// evaluations ([`forces::ForceWorkspace`]'s border cells).
    #[serde(skip, default = "next_topology")]
    topology: u64,
}

/// A topology number not given before (see `VertexMesh::topology`).
fn next_topology() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl VertexMesh {
    /// The dual of a periodic Delaunay triangulation: one vertex per triangle
    /// (at its circumcentre), one cell per point, so this is the Voronoi
    /// tessellation of the points. Cell `i` gets tag `i`. Vertices are
    /// numbered in order of first appearance along the cells, so spatially
    /// sorted points give a cache-friendly mesh.
    pub fn from_delaunay(dt: &PeriodicDelaunay) -> Result<Self, DelaunayError> {
        let mut rings = dt.triangles_around_points()?;
        let mut number = vec![u32::MAX; dt.triangles.len()];
        let mut order = Vec::with_capacity(dt.triangles.len());
        for ring in &mut rings {
            for t in ring.iter_mut() {
                if number[*t as usize] == u32::MAX {
                    number[*t as usize] = order.len() as u32;
                    order.push(*t as usize);
                }
                *t = number[*t as usize];
            }
        }
        let tri = |v: usize| &dt.triangles[order[v]];
        let stride = rings.iter().map(Vec::len).max().unwrap_or(3) + 2;
        let n = rings.len();
        let mut cell_vertices = vec![u32::MAX; n * stride];
        let mut cell_len = Vec::with_capacity(n);
        for (a, ring) in rings.iter().enumerate() {
            cell_vertices[a * stride..a * stride + ring.len()].copy_from_slice(ring);
            cell_len.push(ring.len() as u32);
        }
        let mut mesh = Self {
            periodic_box: dt.periodic_box,
            positions: (0..order.len()).map(|v| tri(v).circumcentre).collect(),
            vertex_cells: (0..order.len()).map(|v| tri(v).corners).collect(),
            vertex_neighbours: (0..order.len())
                .map(|v| tri(v).neighbours.map(|side| number[side.get().0 as usize]))
                .collect(),
            cell_vertices,
            cell_len,
            stride,
            cell_tags: (0..n as u64).collect(),
            vertex_slots: Vec::new(),
            topology: next_topology(),
        };
        mesh.rebuild_vertex_slots();
        Ok(mesh)
    }

    /// The mesh of saved arrays (a run's `final/`): vertex `positions`,
    /// each cell's vertices counter-clockwise (`cells[a]`), its `tags`.
    /// Numbering is kept as given. The combinatorics are derived (each
    /// vertex's three cells and three neighbours) and refused, naming what
    /// does not hold, when they are not those of a vertex mesh; the caller
    /// runs the full [`VertexMesh::sanity_check`] on the result.
    pub fn from_polygons(
        periodic_box: PeriodicBox,
        positions: Vec<Vec2>,
        cells: &[&[u64]],
        tags: Vec<u64>,
    ) -> Result<Self, MeshError> {
        let (nv, n) = (positions.len(), cells.len());
        let bad = |why: String| MeshError::Topology(why);
        if tags.len() != n {
            return Err(bad(format!("{} tags for {n} cells", tags.len())));
        }
        let stride = cells.iter().map(|c| c.len()).max().unwrap_or(3) + 2;
        let mut cell_vertices = vec![u32::MAX; n * stride];
        let mut cell_len = Vec::with_capacity(n);
        let mut vertex_cells: Vec<Vec<u32>> = vec![Vec::new(); nv];
        let mut vertex_neighbours: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for (a, c) in cells.iter().enumerate() {
            if c.len() < 3 {
                return Err(bad(format!("cell {a} has {} vertices", c.len())));
            }
            for (k, &v) in c.iter().enumerate() {
                if v as usize >= nv {
                    return Err(bad(format!("cell {a} names vertex {v} of {nv}")));
                }
                cell_vertices[a * stride + k] = v as u32;
                vertex_cells[v as usize].push(a as u32);
                let next = c[(k + 1) % c.len()] as u32;
                for (from, to) in [(v as u32, next), (next, v as u32)] {
                    let list = &mut vertex_neighbours[from as usize];
                    if !list.contains(&to) {
                        list.push(to);
                    }
                }
            }
            cell_len.push(c.len() as u32);
        }
        let three = |v: usize, list: &[u32], what: &str| -> Result<[u32; 3], MeshError> {
            <[u32; 3]>::try_from(list)
                .map_err(|_| bad(format!("vertex {v} has {} {what}, not 3", list.len())))
        };
        let mut mesh = Self {
            periodic_box,
            vertex_cells: (0..nv)
                .map(|v| three(v, &vertex_cells[v], "cells"))
                .collect::<Result<_, _>>()?,
            vertex_neighbours: (0..nv)
                .map(|v| three(v, &vertex_neighbours[v], "neighbours"))
                .collect::<Result<_, _>>()?,
            positions,
            cell_vertices,
            cell_len,
            stride,
            cell_tags: tags,
            vertex_slots: Vec::new(),
            topology: next_topology(),
        };
        mesh.rebuild_vertex_slots();
        Ok(mesh)
    }

    /// The box.
    pub fn periodic_box(&self) -> PeriodicBox {
        self.periodic_box
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.cell_len.len()
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Vertex positions (wrapped into the box).
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }

    /// Stable tags of the cells, in array order.
    pub fn cell_tags(&self) -> &[u64] {
        &self.cell_tags
    }

    /// The vertices of cell `a`, counter-clockwise.
    pub fn cell(&self, a: usize) -> &[u32] {
        &self.cell_vertices[a * self.stride..a * self.stride + self.cell_len[a] as usize]
    }

    /// The three cells around vertex `v`.
    pub fn vertex_cells(&self, v: usize) -> [u32; 3] {
        self.vertex_cells[v]
    }

    /// The three neighbours of vertex `v`.
    pub fn vertex_neighbours(&self, v: usize) -> [u32; 3] {
        self.vertex_neighbours[v]
    }

    /// Cell `a`'s vertices as minimum-image vectors relative to its first
    /// vertex, followed by that vertex's absolute position.
    pub fn cell_polygon(&self, a: usize, out: &mut Vec<Vec2>) -> Vec2 {
        let idx = self.cell(a);
        let origin = self.positions[idx[0] as usize];
        out.clear();
        out.extend(
            idx.iter()
                .map(|&v| self.periodic_box.delta(origin, self.positions[v as usize])),
        );
        origin
    }

    /// Area and perimeter of every cell.
    pub fn areas_perimeters(&self) -> Vec<(f64, f64)> {
        let mut poly = Vec::new();
        (0..self.n_cells())
            .map(|a| {
                self.cell_polygon(a, &mut poly);
                (polygon::area(&poly), polygon::perimeter(&poly))
            })
            .collect()
    }

    /// Centroid of cell `a`, wrapped into the box (`poly` is scratch).
    fn centroid_with(&self, a: usize, poly: &mut Vec<Vec2>) -> Vec2 {
        let origin = self.cell_polygon(a, poly);
        self.periodic_box.wrap(origin + polygon::centroid(poly))
    }

    /// Centroid of cell `a`, wrapped into the box.
    pub fn centroid(&self, a: usize) -> Vec2 {
        self.centroid_with(a, &mut Vec::new())
    }

    /// Centroid of every cell, wrapped into the box.
    pub fn centroids(&self, out: &mut Vec<Vec2>) {
        let mut poly = Vec::new();
        out.clear();
        for a in 0..self.n_cells() {
            out.push(self.centroid_with(a, &mut poly));
        }
    }

    /// Moves every vertex by `displacement[v]` and wraps it into the box.
    pub fn displace(&mut self, displacement: &[Vec2]) {
        self.periodic_box
            .displace_wrapped(&mut self.positions, displacement);
    }

    /// Overwrites the vertex positions (wrapped into the box).
    pub fn set_positions(&mut self, positions: &[Vec2]) {
        let bx = self.periodic_box;
        for (r, p) in self.positions.iter_mut().zip(positions) {
            *r = bx.wrap(*p);
        }
    }

    /// Cell lists as compressed rows: `offsets` (length `n_cells + 1`) and the
    /// concatenated vertex indices, for output.
    pub fn compressed_cells(&self) -> (Vec<u64>, Vec<u64>) {
        let mut offsets = Vec::with_capacity(self.n_cells() + 1);
        let mut indices = Vec::new();
        offsets.push(0);
        for a in 0..self.n_cells() {
            indices.extend(self.cell(a).iter().map(|&v| v as u64));
            offsets.push(indices.len() as u64);
        }
        (offsets, indices)
    }

    /// [`VertexMesh::rebuild_vertex_slots`] for the vertices of the cells
    /// around `vertices` only: a T1 flip edits the lists of the four cells
    /// around its edge and nothing else, so the other vertices' slots stand.
    /// Each vertex's slots are its places in its three cells, ascending, as
    /// the full rebuild finds them; where a vertex is not in each of its
    /// cells once (a broken mesh, which the sanity check reports), the full
    /// rebuild runs instead, so the pattern is always the full rebuild's.
    pub(crate) fn update_vertex_slots_around(&mut self, vertices: &[usize]) {
        self.topology = next_topology();
        let mut cells: Vec<u32> = vertices
            .iter()
            .flat_map(|&v| self.vertex_cells[v])
            .collect();
        cells.sort_unstable();
        cells.dedup();
        for &c in &cells {
            for k in 0..self.cell_len[c as usize] as usize {
                let v = self.cell_vertices[c as usize * self.stride + k] as usize;
                match self.slots_of(v) {
                    Some(slots) => self.vertex_slots[v] = slots,
                    None => return self.rebuild_vertex_slots(),
                }
            }
        }
    }

    /// The flat indices of vertex `v` in its three cells, ascending, when it
    /// appears in each (and they are three distinct places).
    fn slots_of(&self, v: usize) -> Option<[u32; 3]> {
        let mut slots = [0u32; 3];
        for (s, &c) in slots.iter_mut().zip(&self.vertex_cells[v]) {
            let c = c as usize;
            let k = self.cell(c).iter().position(|&u| u as usize == v)?;
            *s = (c * self.stride + k) as u32;
        }
        slots.sort_unstable();
        (slots[0] < slots[1] && slots[1] < slots[2]).then_some(slots)
    }

    pub(crate) fn rebuild_vertex_slots(&mut self) {
        let mut slots = vec![[u32::MAX; 3]; self.positions.len()];
        let mut filled = vec![0u8; self.positions.len()];
        for a in 0..self.n_cells() {
            for k in 0..self.cell_len[a] as usize {
                let flat = a * self.stride + k;
                let v = self.cell_vertices[flat] as usize;
                // A vertex in more than three slots is a broken mesh; the
                // sanity check reports it, here we only avoid overflowing.
                if let Some(f) = filled.get_mut(v).filter(|f| **f < 3) {
                    slots[v][*f as usize] = flat as u32;
                    *f += 1;
                }
            }
        }
        self.vertex_slots = slots;
        self.topology = next_topology();
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::VertexMesh;
    use crate::delaunay::PeriodicDelaunay;
    use crate::{PeriodicBox, Vec2};
    use rand::{Rng, SeedableRng};

    /// The Voronoi mesh of `n` random points at unit density.
    pub(crate) fn voronoi_mesh(n: usize, seed: u64) -> VertexMesh {
        let l = (n as f64).sqrt();
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let pts: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.random_range(0.0..l), rng.random_range(0.0..l)))
            .collect();
        let dt = PeriodicDelaunay::new(PeriodicBox::new(l, l), &pts).expect("triangulation");
        VertexMesh::from_delaunay(&dt).expect("mesh")
    }

    /// [`voronoi_mesh`] with every vertex then moved by up to 0.03, so the
    /// mesh is no longer a Voronoi tessellation (energy tests need generic
    /// shapes, not its special ones).
    pub(crate) fn random_mesh(n: usize, seed: u64) -> VertexMesh {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5eed);
        let mut mesh = voronoi_mesh(n, seed);
        kick(&mut mesh, 0.03, &mut rng);
        mesh
    }

    /// Moves every vertex of `mesh` by a uniform random vector of
    /// `[-size, size)^2`.
    pub(crate) fn kick(mesh: &mut VertexMesh, size: f64, rng: &mut impl rand::Rng) {
        let moved: Vec<Vec2> = mesh
            .positions()
            .iter()
            .map(|p| p + Vec2::new(rng.random_range(-size..size), rng.random_range(-size..size)))
            .collect();
        mesh.set_positions(&moved);
    }
}
