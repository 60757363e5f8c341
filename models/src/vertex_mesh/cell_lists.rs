//! Editing primitives of the cell lists and vertex tables of a
//! [`VertexMesh`]: the only code that writes `cell_vertices`, `cell_len`,
//! the stride and the per-vertex tables directly. T1s, divisions and
//! removals are built from these.

use super::VertexMesh;

impl VertexMesh {
    /// Where vertex `v` stands in cell `cell`'s list.
    pub(super) fn position_in_cell(&self, cell: usize, v: u32) -> Option<usize> {
        self.cell(cell).iter().position(|&x| x == v)
    }

    /// The vertex after `v` in cell `cell` (counter-clockwise).
    pub(super) fn next_in_cell(&self, cell: usize, v: u32) -> Option<u32> {
        let c = self.cell(cell);
        self.position_in_cell(cell, v).map(|p| c[(p + 1) % c.len()])
    }

    /// The vertex before `v` in cell `cell`.
    pub(super) fn prev_in_cell(&self, cell: usize, v: u32) -> Option<u32> {
        let c = self.cell(cell);
        self.position_in_cell(cell, v)
            .map(|p| c[(p + c.len() - 1) % c.len()])
    }

    /// Drops vertex `v` from cell `cell`'s list.
    pub(super) fn remove_from_cell(&mut self, cell: usize, v: u32) {
        if let Some(p) = self.position_in_cell(cell, v) {
            let base = cell * self.stride;
            let len = self.cell_len[cell] as usize;
            self.cell_vertices
                .copy_within(base + p + 1..base + len, base + p);
            self.cell_vertices[base + len - 1] = u32::MAX;
            self.cell_len[cell] -= 1;
        }
    }

    /// Inserts vertex `v` after `after` in cell `cell`'s list (the stride
    /// must have room).
    pub(super) fn insert_after(&mut self, cell: usize, after: u32, v: u32) {
        if let Some(p) = self.position_in_cell(cell, after) {
            let base = cell * self.stride;
            let len = self.cell_len[cell] as usize;
            self.cell_vertices
                .copy_within(base + p + 1..base + len, base + p + 2);
            self.cell_vertices[base + p + 1] = v;
            self.cell_len[cell] += 1;
        }
    }

    /// Re-packs the cell lists with a larger stride (`need` plus headroom).
    pub(super) fn grow_stride(&mut self, need: usize) {
        let stride = need + 2;
        let mut packed = vec![u32::MAX; self.n_cells() * stride];
        for a in 0..self.n_cells() {
            let len = self.cell_len[a] as usize;
            packed[a * stride..a * stride + len].copy_from_slice(self.cell(a));
        }
        self.cell_vertices = packed;
        self.stride = stride;
    }

    /// In cell `x`'s list, replaces the corners of `merged` by `keep` and
    /// drops the repeats this makes (they are adjacent).
    pub(super) fn merge_in_cell(&mut self, x: usize, merged: &[u32; 3], keep: u32) {
        let list: Vec<u32> = self
            .cell(x)
            .iter()
            .map(|&v| if merged.contains(&v) { keep } else { v })
            .collect();
        let n = list.len();
        let mut out: Vec<u32> = Vec::with_capacity(n);
        for (i, &v) in list.iter().enumerate() {
            if v == keep && list[(i + n - 1) % n] == keep {
                continue;
            }
            out.push(v);
        }
        let base = x * self.stride;
        self.cell_vertices[base..base + self.stride].fill(u32::MAX);
        self.cell_vertices[base..base + out.len()].copy_from_slice(&out);
        self.cell_len[x] = out.len() as u32;
    }

    /// Removes cell `a` (no vertex may still list it); the last cell takes
    /// index `a`.
    pub(super) fn swap_remove_cell(&mut self, a: usize) {
        let last = self.n_cells() - 1;
        let stride = self.stride;
        if a != last {
            self.cell_vertices
                .copy_within(last * stride..(last + 1) * stride, a * stride);
            self.cell_len[a] = self.cell_len[last];
            self.cell_tags[a] = self.cell_tags[last];
            for k in 0..self.cell_len[a] as usize {
                let v = self.cell_vertices[a * stride + k] as usize;
                replace(&mut self.vertex_cells[v], last as u32, a as u32);
            }
        }
        self.cell_vertices.truncate(last * stride);
        self.cell_len.pop();
        self.cell_tags.pop();
    }

    /// Removes vertex `v` (no cell or vertex may still list it); the last
    /// vertex takes index `v`.
    pub(super) fn swap_remove_vertex(&mut self, v: usize) {
        let last = self.n_vertices() - 1;
        if v != last {
            self.positions[v] = self.positions[last];
            self.vertex_cells[v] = self.vertex_cells[last];
            self.vertex_neighbours[v] = self.vertex_neighbours[last];
            let (lu, vu) = (last as u32, v as u32);
            for x in self.vertex_cells[v] {
                let base = x as usize * self.stride;
                let len = self.cell_len[x as usize] as usize;
                for slot in &mut self.cell_vertices[base..base + len] {
                    if *slot == lu {
                        *slot = vu;
                    }
                }
            }
            for u in self.vertex_neighbours[v] {
                replace(&mut self.vertex_neighbours[u as usize], lu, vu);
            }
        }
        self.positions.pop();
        self.vertex_cells.pop();
        self.vertex_neighbours.pop();
    }
}

/// Replaces `old` by `new` in a vertex's three-slot table (cells or
/// neighbours), if it is there.
pub(super) fn replace(list: &mut [u32; 3], old: u32, new: u32) {
    if let Some(x) = list.iter_mut().find(|x| **x == old) {
        *x = new;
    }
}
