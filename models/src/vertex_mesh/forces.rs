//! Shape forces and self-propulsion on the vertices of a [`VertexMesh`].
//!
//! Energy `E = sum_a kA (A_a - A0_a)^2 + kP (P_a - P0_a)^2` (no factor 1/2).
//! The velocity of vertex `m` (friction 1) is
//! `-dE/dr_m + sum_{a around m} motility_a(m)`, where the motility term is
//! `(dC_a/dr_m)^T v0 n_a` for the paper's centroid rule and `v0 n_a / 3` for
//! cellGPU's vertex-mean rule.
//!
//! Work is split as in cellGPU: a per-cell pass writes each (cell, corner)
//! contribution into its own slot, then a per-vertex pass adds its three slots
//! in a fixed order. Both passes are race-free and their floating-point
//! results do not depend on the number of threads. Large meshes instead
//! add each chunk's slots to their vertices as soon as the chunk is done,
//! in the same order (the same bits, without the whole slot array going
//! through memory).

use super::cell_lanes::ChunkForces;
use super::VertexMesh;
use crate::lanes::Groups;
use crate::pass_clock::{timed, Pass};
use crate::polygon::{area_gradient, centroid_pull, cross};
use crate::shape::{ShapeParams, Targets};
use crate::Vec2;
use rayon::prelude::*;

/// Cells per parallel task in the per-cell pass.
const CELL_CHUNK: usize = 512;
/// Vertices per parallel task in the gather pass.
const VERTEX_CHUNK: usize = 1024;
/// Above this size of the slot array (all cells' corner forces) each
/// chunk's slots are added to their vertices at once
/// ([`VertexMesh::velocities_scatter`], in parts on several threads)
/// instead of gathered after the whole pass: on one thread of this
/// project's machine 5% slower at N = 3000 and
/// 10000 (0.6 and 2 MB of slots, in cache), even at N = 20000 (4 MB),
/// faster above (`benchmarks/results/speed.md`). The forces are the same
/// bit for bit either way.
const SCATTER_ABOVE_BYTES: usize = 4 << 20;
/// [`SCATTER_ABOVE_BYTES`] on several threads, where the gather's reads
/// are shared between the cores and the parallel scatter pays an owner
/// test per corner: on two threads the gather was 10-20% faster at
/// N = 30000 (7 MB of slots), the two even at 50000, the scatter faster at
/// 70000 and 100000 (`benchmarks/results/speed.md`).
const SCATTER_ABOVE_BYTES_PARALLEL: usize = 8 << 20;

/// What the per-cell pass needs besides the mesh: the moduli, the targets
/// and the propulsion with its rule (the arguments of
/// [`VertexMesh::velocities`]).
type Forces<'a> = (ShapeParams, &'a Targets, Option<(&'a [Vec2], Motility)>);

/// How a cell's self-propulsion `v0 n_a` reaches its vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Motility {
    /// The paper's rule: the force propels the cell centroid,
    /// `(dC_a/dr_m)^T v0 n_a` on vertex `m`; the forces on a cell's vertices
    /// sum to `v0 n_a`.
    Centroid,
    /// cellGPU's rule: each vertex moves with the mean of its three cells'
    /// `v0 n`, i.e. `v0 n_a / 3` from each cell.
    VertexMean,
}

/// Scratch memory for [`VertexMesh::velocities`], reused between steps so the
/// step loop does not allocate.
#[derive(Clone, Debug, Default)]
pub struct ForceWorkspace {
    /// The slots: every cell's for the two passes, one chunk's for the
    /// one-thread scatter.
    slot_force: Vec<Vec2>,
    /// Each cell's (area, perimeter) of the last evaluation.
    cell_geometry: Vec<(f64, f64)>,
    /// One corner scratch per parallel task of the per-cell pass.
    scratch: Vec<CellScratch>,
    /// The parallel scatter's sums and parts.
    scatter: ScatterScratch,
}

/// Scratch of [`VertexMesh::velocities_scatter_parallel`]: the parts'
/// buffers; not state (rewritten every evaluation, the parts' border cells
/// whenever the topology or the parts changed), so a clone starts empty.
#[derive(Debug, Default)]
struct ScatterScratch {
    parts: Vec<ScatterPart>,
    /// The mesh topology and the cells per part for which the parts'
    /// `border` lists are known.
    border_of: Option<(u64, usize)>,
}

impl Clone for ScatterScratch {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// One part of the parallel scatter: its chunk's slots, the slots it
/// holds for vertices of earlier parts, and its border cells.
#[derive(Debug, Default)]
struct ScatterPart {
    slots: Vec<Vec2>,
    late: Vec<(u32, Vec2)>,
    /// The part's cells, ascending, with a corner whose vertex belongs to
    /// an earlier part: only their corners need the owner test.
    border: Vec<u32>,
}

/// One cell's corners in its own frame and its edges' unit vectors, laid
/// out for windowed loops (see [`VertexMesh::cell_forces`]): scratch, one
/// per parallel task, grown to the largest cell met.
#[derive(Clone, Debug, Default)]
pub(crate) struct CellScratch {
    rel: Vec<Vec2>,
    unit: Vec<Vec2>,
    /// The chunk's cells by number of corners (the lanes' groups).
    groups: Groups,
}

impl CellScratch {
    /// Room for a cell of `n` corners.
    #[inline]
    fn fit(&mut self, n: usize) {
        if self.rel.len() < n + 2 {
            self.rel.resize(n + 2, Vec2::zeros());
            self.unit.resize(n + 1, Vec2::zeros());
        }
    }
}

impl ForceWorkspace {
    /// Area and perimeter of every cell as of the last force evaluation.
    pub fn areas_perimeters(&self) -> &[(f64, f64)] {
        &self.cell_geometry
    }

    /// Each (cell, corner) slot's force as of the last evaluation.
    #[cfg(test)]
    pub(crate) fn slot_forces(&self) -> &[Vec2] {
        &self.slot_force
    }
}

impl VertexMesh {
    /// Velocity of every vertex: shape forces plus, when `propulsion` is
    /// given, each cell's self-propulsion vector `v0 n_a` (in cell order)
    /// distributed by the motility rule. `out.len()` must equal
    /// [`VertexMesh::n_vertices`].
    pub fn velocities(
        &self,
        shape: ShapeParams,
        targets: &Targets,
        propulsion: Option<(&[Vec2], Motility)>,
        ws: &mut ForceWorkspace,
        out: &mut [Vec2],
    ) {
        let stride = self.stride;
        ws.cell_geometry.resize(self.n_cells(), (0.0, 0.0));
        ws.scratch
            .resize_with(self.n_cells().div_ceil(CELL_CHUNK), CellScratch::default);
        let slot_bytes = self.n_cells() * stride * std::mem::size_of::<Vec2>();
        let forces = (shape, targets, propulsion);
        if rayon::current_num_threads() == 1 {
            if slot_bytes > SCATTER_ABOVE_BYTES {
                let scatter = || self.velocities_scatter(forces, ws, out);
                return timed(Pass::VertexScatter, scatter);
            }
        } else if slot_bytes > SCATTER_ABOVE_BYTES_PARALLEL {
            let scatter = || self.velocities_scatter_parallel(forces, ws, out);
            return timed(Pass::VertexScatter, scatter);
        }
        ws.slot_force.resize(self.n_cells() * stride, Vec2::zeros());
        timed(Pass::VertexCells, || {
            ws.slot_force
                .par_chunks_mut(stride * CELL_CHUNK)
                .zip(ws.cell_geometry.par_chunks_mut(CELL_CHUNK))
                .zip(ws.scratch.par_iter_mut())
                .enumerate()
                .for_each(|(chunk, ((slots, geometry), scratch))| {
                    self.chunk_pass(chunk, shape, targets, propulsion, scratch, slots, geometry);
                })
        });
        let slot_force = &ws.slot_force;
        timed(Pass::VertexGather, || {
            crate::par::zip_apply(out, &self.vertex_slots, VERTEX_CHUNK, |v, s| {
                *v = slot_force[s[0] as usize]
                    + slot_force[s[1] as usize]
                    + slot_force[s[2] as usize];
            })
        });
    }

    /// [`VertexMesh::velocities`] on one thread for large meshes: each
    /// chunk's slots go into one small buffer and are added to their
    /// vertices straight away, so the slots of all cells (about 20 MB at
    /// N = 100000) are never written to memory and read back; the step at
    /// N = 100000 took about 0.74 of its time with the two passes
    /// (`benchmarks/results/speed.md`). Every vertex starts at `-0.0`, the
    /// exact identity of IEEE addition (`-0.0 + x` is `x` for every `x`,
    /// zeros of both signs included), and gets its three slots added in
    /// ascending order of their flat indices (cells ascending), as the
    /// gather adds them: `((-0.0 + f0) + f1) + f2` is `(f0 + f1) + f2` bit
    /// for bit. (A broken mesh with a vertex in more than three cells,
    /// which the sanity check reports, would sum them all where the gather
    /// takes its first three.)
    fn velocities_scatter(&self, forces: Forces, ws: &mut ForceWorkspace, out: &mut [Vec2]) {
        out.fill(Vec2::new(-0.0, -0.0));
        let (geometry, scratch) = (&mut ws.cell_geometry[..], &mut ws.scratch[..]);
        let sums_at = out.as_ptr();
        self.scatter_chunks(
            0,
            forces,
            geometry,
            scratch,
            &mut ws.slot_force,
            sums_at,
            |_, vs, fs| {
                for (&v, &f) in vs.iter().zip(fs) {
                    out[v as usize] += f;
                }
            },
        );
    }

    /// [`VertexMesh::velocities_scatter`] on several threads: the chunks
    /// in contiguous parts, about two per thread. A vertex belongs to the part
    /// of its lowest cell, which adds its cells' slots to the vertex's
    /// velocity (`out` viewed as shared 2-vectors, [`crate::par::shared_view`],
    /// each entry written by one part); a slot of a later
    /// part's cell for it is kept in that part's list and added after all
    /// parts, in the parts' order. So every vertex again gets its slots in
    /// ascending order, and the forces are the same bit for bit for any
    /// number of threads and parts. The lists hold the vertices along the
    /// parts' borders only.
    ///
    /// The owner test (each corner reads its vertex's lowest slot) is paid
    /// only in the part's border cells, the cells with a corner of an
    /// earlier part's vertex. Which cells those are depends on the topology
    /// and the parts alone: an evaluation that does not know them tests
    /// every corner and notes them, the next ones with the same topology
    /// and parts test their corners only (the T1 pass changes the topology
    /// at most every fifth step). At N = 100000 on two threads the test of
    /// every corner cost up to about 10% of the pass; with the border
    /// cells (1.5% of the cells in a sorted mesh) the pass took 0.92 (AVM)
    /// and 0.97 (TVM) of its time (`benchmarks/results/speed.md`, session
    /// 30).
    fn velocities_scatter_parallel(
        &self,
        forces: Forces,
        ws: &mut ForceWorkspace,
        out: &mut [Vec2],
    ) {
        let stride = self.stride;
        // Parts of `per_part` whole chunks each, about two per thread.
        let chunks = ws.scratch.len();
        let per_part = chunks.div_ceil(2 * rayon::current_num_threads()).max(1);
        let scatter = &mut ws.scatter;
        scatter
            .parts
            .resize_with(chunks.div_ceil(per_part), ScatterPart::default);
        out.par_chunks_mut(VERTEX_CHUNK)
            .for_each(|c| c.fill(Vec2::new(-0.0, -0.0)));
        let sums = crate::par::shared_view(out);
        let add_to_sum = |v: u32, f: Vec2| {
            let sum = &sums[v as usize];
            sum.store(sum.load() + f);
        };
        let border_of = Some((self.topology, per_part));
        let border_known = scatter.border_of == border_of;
        ws.cell_geometry
            .par_chunks_mut(per_part * CELL_CHUNK)
            .zip(ws.scratch.par_chunks_mut(per_part))
            .zip(scatter.parts.par_iter_mut())
            .enumerate()
            .for_each(|(p, ((geometry, scratch), part))| {
                let c0 = p * per_part;
                let owned_from = (c0 * CELL_CHUNK * stride) as u32;
                let ScatterPart {
                    slots,
                    late,
                    border,
                } = part;
                late.clear();
                if !border_known {
                    border.clear();
                }
                // The next border cell's place in `border` (when known).
                let mut next_border = 0;
                let sums_at = sums.as_ptr().cast::<Vec2>();
                self.scatter_chunks(
                    c0,
                    forces,
                    geometry,
                    scratch,
                    slots,
                    sums_at,
                    |cell, vs, fs| {
                        let corners = vs.iter().zip(fs);
                        let test_corners = !border_known || {
                            let at_border = border.get(next_border) == Some(&(cell as u32));
                            next_border += usize::from(at_border);
                            at_border
                        };
                        if !test_corners {
                            corners.for_each(|(&v, &f)| add_to_sum(v, f));
                            return;
                        }
                        let late_before = late.len();
                        for (&v, &f) in corners {
                            if self.vertex_slots[v as usize][0] >= owned_from {
                                add_to_sum(v, f);
                            } else {
                                late.push((v, f));
                            }
                        }
                        if !border_known && late.len() > late_before {
                            border.push(cell as u32);
                        }
                    },
                );
            });
        scatter.border_of = border_of;
        for &(v, f) in scatter.parts.iter().flat_map(|p| &p.late) {
            out[v as usize] += f;
        }
    }

    /// The per-cell pass over the chunks from `first_chunk` on (`geometry`
    /// and `scratch` their parts of the workspace), each chunk's slots in
    /// `slots` (grown to one chunk), then `add(cell, its vertices, their
    /// slot forces)` for every cell, in ascending order; `sums_at` is where
    /// the vertices' sums that `add` updates lie (read by no one here).
    ///
    /// Before each chunk the positions and sums of the next chunk's corners
    /// are prefetched ([`VertexMesh::prefetch_corners`]): at N = 100000 the
    /// gather of those positions and the update of those sums waited on
    /// memory (the pass streams a few GB/s there, far below the core's
    /// bandwidth). With the prefetch the pass took 0.77-0.90 of its time
    /// on one thread and 0.87-0.90 on two in a quiet hour, 0.66-0.81 on a
    /// loaded machine (in-process A/B, `benchmarks/results/speed.md`,
    /// session 33). A prefetch is a hint with no effect on any value, so
    /// the forces are unchanged.
    #[allow(clippy::too_many_arguments)]
    fn scatter_chunks(
        &self,
        first_chunk: usize,
        (shape, targets, propulsion): Forces,
        geometry: &mut [(f64, f64)],
        scratch: &mut [CellScratch],
        slots: &mut Vec<Vec2>,
        sums_at: *const Vec2,
        mut add: impl FnMut(usize, &[u32], &[Vec2]),
    ) {
        let stride = self.stride;
        slots.resize(stride * CELL_CHUNK, Vec2::zeros());
        // The cells of the next chunk of this call, if any.
        let end = first_chunk * CELL_CHUNK + geometry.len();
        let pieces = geometry.chunks_mut(CELL_CHUNK).zip(scratch);
        for (i, (geometry, scratch)) in pieces.enumerate() {
            let chunk = first_chunk + i;
            let next = (chunk + 1) * CELL_CHUNK;
            self.prefetch_corners(next..(next + CELL_CHUNK).min(end), Some(sums_at));
            let slots = &mut slots[..geometry.len() * stride];
            self.chunk_pass(chunk, shape, targets, propulsion, scratch, slots, geometry);
            let first = chunk * CELL_CHUNK;
            for (local, cell_slots) in slots.chunks(stride).enumerate() {
                let cell = first + local;
                add(cell, self.cell(cell), cell_slots);
            }
        }
    }

    /// Asks the CPU to bring the positions of the corners of `cells` (and,
    /// given `sums_at`, the same vertices' entries of the array there) into
    /// its L2 cache ([`crate::lanes::prefetch`]: a hint, no value read or
    /// changed). For a pass over cells in order, a chunk ahead: a cell's
    /// corners shared with cells across the Hilbert curve's folds were
    /// last met far back along the order, out of L2 at N = 100000.
    pub(super) fn prefetch_corners(
        &self,
        cells: std::ops::Range<usize>,
        sums_at: Option<*const Vec2>,
    ) {
        for cell in cells {
            for &v in self.cell(cell) {
                let v = v as usize;
                crate::lanes::prefetch(self.positions.as_ptr().wrapping_add(v));
                if let Some(sums) = sums_at {
                    crate::lanes::prefetch(sums.wrapping_add(v));
                }
            }
        }
    }

    /// The per-cell pass over chunk `chunk` of the cells (`slots` and
    /// `geometry` its parts of the workspace, cell `chunk * CELL_CHUNK + i`
    /// at `i * stride` and `i`), in lanes where the CPU has them.
    #[allow(clippy::too_many_arguments)]
    fn chunk_pass(
        &self,
        chunk: usize,
        shape: ShapeParams,
        targets: &Targets,
        propulsion: Option<(&[Vec2], Motility)>,
        scratch: &mut CellScratch,
        slots: &mut [Vec2],
        geometry: &mut [(f64, f64)],
    ) {
        let mut groups = std::mem::take(&mut scratch.groups);
        crate::lanes::dispatch(ChunkForces {
            mesh: self,
            first: chunk * CELL_CHUNK,
            shape,
            targets,
            propulsion,
            groups: &mut groups,
            scratch,
            slots,
            geometry,
        });
        scratch.groups = groups;
    }

    /// Writes the force of cell `a` on each of its vertices into `out[k]`
    /// (`k` = position in the cell) and returns the cell's (area, perimeter).
    ///
    /// The corners' minimum-image positions and the edges' unit vectors are
    /// computed once into `scratch`; the perimeter gradient at corner `k` is
    /// then `u_{k-1} - u_k`, bit-for-bit what
    /// [`crate::polygon::perimeter_gradient`] computes from the three corners
    /// (`cur - next` is exactly `-(next - cur)`), at no extra square root.
    #[inline]
    pub(crate) fn cell_forces(
        &self,
        a: usize,
        shape: ShapeParams,
        targets: &Targets,
        propulsion: Option<(Vec2, Motility)>,
        scratch: &mut CellScratch,
        out: &mut [Vec2],
    ) -> (f64, f64) {
        let idx = self.cell(a);
        let n = idx.len();
        let bx = self.periodic_box;
        let pos = &self.positions;
        let origin = pos[idx[0] as usize];
        // rel: corner n-1, corner 0 (the origin), corners 1..n-1, corner 0
        // again; windows of three are (prev, cur, next) of corners 0..n-1.
        scratch.fit(n);
        let rel = &mut scratch.rel[..n + 2];
        rel[1] = Vec2::zeros();
        for (r, &v) in rel[2..=n].iter_mut().zip(&idx[1..]) {
            *r = bx.min_image(pos[v as usize] - origin);
        }
        rel[n + 1] = Vec2::zeros();
        rel[0] = rel[n];
        let rel = &*rel;

        // unit[1 + k]: edge from corner k to k + 1; unit[0] = unit[n] (edge
        // n-1), so windows of two are (u_{k-1}, u_k).
        let unit = &mut scratch.unit[..n + 1];
        // The centroid sum S only for the centroid rule.
        let centroid_rule = matches!(propulsion, Some((_, Motility::Centroid)));
        let (mut twice_area, mut perimeter, mut s) = (0.0, 0.0, Vec2::zeros());
        for (w, u) in rel[1..].windows(2).zip(&mut unit[1..]) {
            let (cur, next) = (w[0], w[1]);
            let c = cross(cur, next);
            twice_area += c;
            let edge = next - cur;
            let length = edge.norm();
            perimeter += length;
            *u = edge / length;
            if centroid_rule {
                s += (cur + next) * c;
            }
        }
        unit[0] = unit[n];
        let unit = &*unit;
        let area = 0.5 * twice_area;
        let pressure_term = 2.0 * shape.ka * (area - targets.a0[a]);
        let tension = 2.0 * shape.kp * (perimeter - targets.p0[a]);
        let corners = rel.windows(3).zip(unit.windows(2)).zip(&mut out[..n]);
        let shape_force = |r: &[Vec2], u: &[Vec2]| {
            -(area_gradient(r[0], r[2]) * pressure_term + (u[0] - u[1]) * tension)
        };
        // The motility rule is chosen once per cell, not per corner.
        match propulsion {
            None => {
                for ((r, u), f) in corners {
                    *f = shape_force(r, u);
                }
            }
            Some((p, Motility::VertexMean)) => {
                let share = p / 3.0;
                for ((r, u), f) in corners {
                    *f = shape_force(r, u) + share;
                }
            }
            Some((p, Motility::Centroid)) => {
                let centroid = s / (3.0 * twice_area);
                for ((r, u), f) in corners {
                    *f = shape_force(r, u) + centroid_pull(r[0], r[1], r[2], area, centroid, p);
                }
            }
        }
        (area, perimeter)
    }

    /// The shape energy `sum_a kA (A_a - A0_a)^2 + kP (P_a - P0_a)^2`, summed
    /// in cell order (deterministic).
    pub fn shape_energy(&self, shape: ShapeParams, targets: &Targets) -> f64 {
        self.areas_perimeters()
            .iter()
            .enumerate()
            .map(|(a, &(area, p))| {
                shape.ka * (area - targets.a0[a]).powi(2) + shape.kp * (p - targets.p0[a]).powi(2)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polygon;
    use crate::vertex_mesh::test_support::random_mesh;

    fn targets(n: usize, p0: f64) -> Targets {
        Targets {
            a0: vec![1.0; n],
            p0: vec![p0; n],
        }
    }

    /// The scatter, on one thread and in parts on two and three, gives the
    /// gather's velocities bit for bit (mesh of three chunks, so slots of
    /// later chunks and parts go to vertices of earlier ones), for every
    /// motility rule, and with targets
    /// at each cell's own area and perimeter, where every slot is a zero of
    /// either sign and only the sum's sign bit can differ.
    #[test]
    fn scatter_is_the_gather_bit_for_bit() {
        let mesh = random_mesh(1500, 7);
        let (n, nv) = (mesh.n_cells(), mesh.n_vertices());
        assert!(n > 2 * CELL_CHUNK);
        let shape = ShapeParams { ka: 1.0, kp: 0.7 };
        let p: Vec<Vec2> = (0..n)
            .map(|a| Vec2::new((0.1 * a as f64).cos(), (0.1 * a as f64).sin()) * 0.05)
            .collect();
        let bits = |v: &[Vec2]| -> Vec<u64> {
            v.iter()
                .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                .collect()
        };
        let both = |targets: &Targets, propulsion| {
            let (mut gathered, mut scattered) = (vec![Vec2::zeros(); nv], vec![Vec2::zeros(); nv]);
            let mut ws = ForceWorkspace::default();
            mesh.velocities(shape, targets, propulsion, &mut ws, &mut gathered);
            mesh.velocities_scatter((shape, targets, propulsion), &mut ws, &mut scattered);
            assert_eq!(bits(&gathered), bits(&scattered), "{propulsion:?}");
            for threads in [2, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("pool");
                let mut parallel = vec![Vec2::new(1.0, 1.0); nv];
                pool.install(|| {
                    let forces = (shape, targets, propulsion);
                    mesh.velocities_scatter_parallel(forces, &mut ws, &mut parallel);
                });
                let late: usize = ws.scatter.parts.iter().map(|p| p.late.len()).sum();
                assert!(
                    late > 0,
                    "no slot of a later part: the case is not exercised"
                );
                assert_eq!(bits(&gathered), bits(&parallel), "{threads} threads");
            }
            (ws.areas_perimeters().to_vec(), gathered)
        };
        let mut geometry = Vec::new();
        for propulsion in [
            None,
            Some((&p[..], Motility::Centroid)),
            Some((&p[..], Motility::VertexMean)),
        ] {
            geometry = both(&targets(n, 3.8), propulsion).0;
        }
        let at_rest = Targets {
            a0: geometry.iter().map(|g| g.0).collect(),
            p0: geometry.iter().map(|g| g.1).collect(),
        };
        let (_, rest) = both(&at_rest, None);
        let negative_zeros = rest
            .iter()
            .flat_map(|v| [v.x, v.y])
            .filter(|c| *c == 0.0 && c.is_sign_negative())
            .count();
        assert!(rest.iter().all(|v| v.x == 0.0 && v.y == 0.0));
        assert!(negative_zeros > 0, "no -0.0 sum: the case is not exercised");
    }

    /// The parallel scatter's border cells, noted by one evaluation, serve
    /// the next ones of the same topology and parts, and are found again
    /// after a T1 pass (a new topology) and for other parts: every
    /// evaluation gives the gather's velocities bit for bit, from a
    /// workspace kept throughout, and a known list is in use (the owner
    /// test of every corner skipped) where it should be.
    #[test]
    fn border_cells_are_found_again_after_a_topology_edit() {
        let mut mesh = random_mesh(2500, 3);
        let n = mesh.n_cells();
        let shape = ShapeParams { ka: 1.0, kp: 0.7 };
        let t = targets(n, 3.8);
        let bits = |v: &[Vec2]| -> Vec<u64> {
            v.iter()
                .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                .collect()
        };
        let pools = [2, 3].map(|threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
        });
        let mut ws = ForceWorkspace::default();
        let mut known = 0;
        for round in 0..3 {
            if round > 0 {
                let stats = mesh.t1_pass(0.25, 1.5);
                assert!(stats.performed > 20, "{stats:?}");
            }
            let nv = mesh.n_vertices();
            let mut gathered = vec![Vec2::zeros(); nv];
            // (The gather, below the scatter's size, also sizes `ws`.)
            mesh.velocities(shape, &t, None, &mut ws, &mut gathered);
            // Each round begins with the parts the last one ended with, so
            // only the topology tells the lists are stale.
            let order = if round % 2 == 0 { [0, 1] } else { [1, 0] };
            for pool in order.map(|i| &pools[i]) {
                for _ in 0..2 {
                    let before = ws.scatter.border_of;
                    let mut parallel = vec![Vec2::new(1.0, 1.0); nv];
                    pool.install(|| {
                        mesh.velocities_scatter_parallel((shape, &t, None), &mut ws, &mut parallel)
                    });
                    let border_known = before.is_some() && before == ws.scatter.border_of;
                    known += usize::from(border_known);
                    assert_eq!(
                        bits(&gathered),
                        bits(&parallel),
                        "round {round} threads {} known {border_known}",
                        pool.current_num_threads()
                    );
                    let border: usize = ws.scatter.parts.iter().map(|p| p.border.len()).sum();
                    // Some cells on each side of the test (this mesh is not sorted).
                    assert!(border > 0 && border < n, "{border} border cells");
                }
            }
        }
        // Per round: the second evaluation on each pool knew the lists
        // (two threads have parts of two chunks, three of one).
        assert_eq!(known, 6);
    }

    #[test]
    fn forces_are_minus_energy_gradient() {
        for seed in 0..4 {
            let mesh = random_mesh(40, seed);
            let n = mesh.n_cells();
            let shape = ShapeParams { ka: 1.3, kp: 0.7 };
            let t = targets(n, 3.7);
            let prop: Vec<Vec2> = (0..n)
                .map(|a| Vec2::new((a as f64 * 1.7).cos(), (a as f64 * 1.7).sin()) * 0.3)
                .collect();
            let mut ws = ForceWorkspace::default();
            let mut vel = vec![Vec2::zeros(); mesh.n_vertices()];
            mesh.velocities(
                shape,
                &t,
                Some((&prop, Motility::Centroid)),
                &mut ws,
                &mut vel,
            );
            let h = 1e-6;
            for v in (0..mesh.n_vertices()).step_by(7) {
                for i in 0..2 {
                    // Effective energy E_shape - sum_a p_a . C_a at vertex v
                    // moved by dx; its negative gradient is the centroid-rule
                    // velocity. Centroids are made absolute (unwrapped against
                    // the unperturbed mesh) so that moving a cell's first
                    // vertex, which shifts its frame, is accounted for.
                    let energy_at = |dx: f64| {
                        let mut m = mesh.clone();
                        let mut p = m.positions().to_vec();
                        p[v][i] += dx;
                        m.set_positions(&p);
                        let mut poly = Vec::new();
                        let drive: f64 = (0..n)
                            .map(|a| {
                                let origin = m.cell_polygon(a, &mut poly);
                                let reference = mesh.positions()[mesh.cell(a)[0] as usize];
                                let o = reference + mesh.periodic_box().delta(reference, origin);
                                prop[a].dot(&(o + polygon::centroid(&poly)))
                            })
                            .sum();
                        m.shape_energy(shape, &t) - drive
                    };
                    let fd = -(energy_at(h) - energy_at(-h)) / (2.0 * h);
                    assert!(
                        (vel[v][i] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                        "vertex {v} comp {i}: {} vs {fd}",
                        vel[v][i]
                    );
                }
            }
        }
    }

    #[test]
    fn motility_on_a_cell_sums_to_v0_n() {
        let mesh = random_mesh(60, 3);
        let shape = ShapeParams { ka: 0.0, kp: 0.0 };
        let t = targets(mesh.n_cells(), 0.0);
        let mut out = vec![Vec2::zeros(); 64];
        let mut scratch = CellScratch::default();
        for rule in [Motility::Centroid, Motility::VertexMean] {
            for a in 0..mesh.n_cells() {
                let p = Vec2::new(0.03 * a as f64, -0.05);
                mesh.cell_forces(a, shape, &t, Some((p, rule)), &mut scratch, &mut out);
                let sum: Vec2 = out[..mesh.cell(a).len()].iter().sum();
                let expected = match rule {
                    Motility::Centroid => p,
                    Motility::VertexMean => p * mesh.cell(a).len() as f64 / 3.0,
                };
                assert!(
                    (sum - expected).norm() < 1e-12,
                    "cell {a}: {sum:?} vs {expected:?}"
                );
            }
        }
    }

    #[test]
    fn shape_forces_sum_to_zero() {
        let mesh = random_mesh(80, 5);
        let t = targets(mesh.n_cells(), 3.8);
        let mut ws = ForceWorkspace::default();
        let mut vel = vec![Vec2::zeros(); mesh.n_vertices()];
        mesh.velocities(
            ShapeParams { ka: 1.0, kp: 1.0 },
            &t,
            None,
            &mut ws,
            &mut vel,
        );
        let total: Vec2 = vel.iter().sum();
        assert!(total.norm() < 1e-10, "{total:?}");
    }
}
