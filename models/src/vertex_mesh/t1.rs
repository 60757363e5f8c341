//! T1 neighbour exchanges.
//!
//! Edge `i -> j` with cell `A` on its left and `B` on its right, `C` the third
//! cell at `i` and `D` the third cell at `j`:
//!
//! ```text
//!   A: .. a i j e ..      A: .. a j e ..        (A loses i)
//!   B: .. c j i b ..  ->  B: .. c i b ..        (B loses j)
//!   C: .. b i a ..        C: .. b i j a ..      (C gains j)
//!   D: .. e j c ..        D: .. e j i c ..      (D gains i)
//! ```
//!
//! `A` and `B` stop touching, `C` and `D` gain the edge. Geometrically the edge
//! is rotated by `pi/2` about its midpoint (so `i` moves away from `A`, `j`
//! away from `B`) and its length is multiplied by `lambda`. A flip that would
//! leave one of the four cells non-simple or inverted is undone and counted.
//!
//! # Fold repair
//!
//! With t_T1 = 5 dt, an edge shorter than one step's move can pass through
//! zero length between two T1 passes (its ends cross), and in a floppy
//! tissue a vertex at the tip of a thin finger can cross the edge beside
//! it. Either way two edges of one cell cross: the cell has gone through a
//! neighbour exchange that the discrete protocol missed. After every T1
//! pass a repair pass looks for such folds and performs that exchange (a T1
//! on an edge in between, the shorter of two first, with the usual length
//! factor or, when that folds a neighbour, 1), counted as `t1_repairs`;
//! when one T1 is not enough (two vertices of a collapsing wedge crossed),
//! both middle edges are flipped together and kept if the cell is simple
//! again and no valid cell around was folded. Passes repeat, four at most,
//! while they repair something. The new edge is never shorter than the
//! old: shorter ones can make relaxation at dt = 0.05 invert a cell. What
//! the repair does for long runs is measured in
//! `benchmarks/results/extreme-cycling.md`.

use super::cell_lists::replace;
use super::sanity::self_intersection;
use super::scan_lanes::ShortEdges;
use super::VertexMesh;
use crate::par::first_index;
use crate::polygon::{self, cross};
use crate::Vec2;
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Vertices per parallel task of the searches of the T1 and fold passes
/// (cells: a quarter of it; a cell's fold test costs several vertex tests).
const SCAN_CHUNK: usize = 2048;

/// Why a T1 on a given edge was not performed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum T1Refusal {
    /// `i` and `j` are not joined by an edge.
    NotAnEdge,
    /// `A` or `B` would be left with fewer than three sides.
    TooFewSides,
    /// The four cells around the edge are not distinct (a tiny periodic
    /// system where a cell meets itself).
    DegenerateCells,
    /// The flipped edge would fold one of the four cells (make it non-simple
    /// or inverted), because a neighbouring edge is shorter than the new one;
    /// the flip was undone.
    WouldFold,
}

/// Counts of one T1 pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct T1Stats {
    /// T1s performed.
    pub performed: u64,
    /// Short edges left alone because a T1 would leave a cell with fewer
    /// than three sides (or the cells around the edge were not distinct).
    pub refused: u64,
    /// Short edges left alone because the flipped edge would fold a cell.
    pub would_fold: u64,
    /// Short edges skipped because a T1 on an edge sharing a vertex was
    /// already performed in this pass.
    pub deferred: u64,
}

impl std::ops::AddAssign for T1Stats {
    fn add_assign(&mut self, o: Self) {
        self.performed += o.performed;
        self.refused += o.refused;
        self.would_fold += o.would_fold;
        self.deferred += o.deferred;
    }
}

impl VertexMesh {
    /// Length of the edge `i - j` (minimum image).
    pub fn edge_length(&self, i: usize, j: usize) -> f64 {
        self.periodic_box
            .delta(self.positions[i], self.positions[j])
            .norm()
    }

    /// Performs a T1 on every edge shorter than `threshold`, scanning edges in
    /// vertex order; edges sharing a vertex with an edge already flipped in
    /// this pass wait for the next pass.
    ///
    /// A vertex without a short edge to a higher neighbour does nothing in
    /// the scan, so the scan visits only the vertices that may have one:
    /// those one parallel search finds at the start of the pass (short
    /// edges are rare: a few per pass at N = 3000), and those a visit may
    /// have given one. A visit to `i` moves `i` and a neighbour and rewires
    /// the neighbours of both, all within two edges of `i` before and
    /// after it, so only vertices there can gain or lose a short edge; they
    /// are tested again after each visit. Every vertex is tested again when
    /// its turn comes: the pass is the serial one, bit for bit (one search
    /// per pass where a search per visit made each visit wait on both
    /// threads).
    pub fn t1_pass(&mut self, threshold: f64, lambda: f64) -> T1Stats {
        let t2 = threshold * threshold;
        let mut pass = Pass::new(self.stride);
        let mut next = self.short_edge_vertices(t2).into_iter().peekable();
        let mut gained = BinaryHeap::new();
        let mut near = Vec::new();
        let mut from = 0;
        loop {
            while next.next_if(|&i| i < from).is_some() {}
            while gained.peek().is_some_and(|&Reverse(i)| i < from) {
                gained.pop();
            }
            let i = match (next.peek(), gained.peek()) {
                (Some(&i), Some(&Reverse(j))) => i.min(j),
                (Some(&i), None) | (None, Some(&Reverse(i))) => i,
                (None, None) => break,
            };
            from = i + 1;
            if !self.has_short_edge(i, t2) {
                continue;
            }
            near.clear();
            self.within_two_edges(i, &mut near);
            for k in 0..3 {
                let j = self.vertex_neighbours[i][k] as usize;
                if j > i {
                    self.pass_edge(i, j, threshold, lambda, &mut pass);
                }
            }
            self.within_two_edges(i, &mut near);
            gained.extend(
                near.iter()
                    .filter(|&&v| v > i && self.has_short_edge(v, t2))
                    .map(|&v| Reverse(v)),
            );
        }
        self.finish_pass(pass)
    }

    /// Every vertex with an edge to a higher neighbour shorter than
    /// `sqrt(t2)` (the test of [`VertexMesh::pass_edge`]), in order: blocks
    /// of about [`SCAN_CHUNK`] vertices ([`crate::par::balanced_chunk`])
    /// searched in lanes
    /// ([`super::scan_lanes`]), in parallel.
    fn short_edge_vertices(&self, t2: f64) -> Vec<usize> {
        let n = self.n_vertices();
        let chunk = crate::par::balanced_chunk(n, SCAN_CHUNK);
        (0..n.div_ceil(chunk))
            .into_par_iter()
            .flat_map_iter(|b| {
                let (mut lo, hi) = (b * chunk, ((b + 1) * chunk).min(n));
                std::iter::from_fn(move || {
                    let hit = crate::lanes::dispatch(ShortEdges {
                        mesh: self,
                        lo,
                        hi,
                        t2,
                    })?;
                    lo = hit + 1;
                    Some(hit)
                })
            })
            .collect()
    }

    /// Vertex `i`, its neighbours and theirs, appended to `out`.
    fn within_two_edges(&self, i: usize, out: &mut Vec<usize>) {
        out.push(i);
        for &j in &self.vertex_neighbours[i] {
            out.push(j as usize);
            out.extend(
                self.vertex_neighbours[j as usize]
                    .iter()
                    .map(|&k| k as usize),
            );
        }
    }

    /// Whether vertex `i` has an edge to a higher neighbour shorter than
    /// `sqrt(t2)` (the scalar test of [`VertexMesh::short_edge_vertices`]).
    pub(super) fn has_short_edge(&self, i: usize, t2: f64) -> bool {
        self.vertex_neighbours[i]
            .iter()
            .any(|&j| j as usize > i && self.shorter(i, j as usize, t2))
    }

    /// Whether edge `(i, j)` is shorter than `sqrt(t2)` (squared lengths
    /// compared: the one test of the T1 pass).
    #[inline]
    fn shorter(&self, i: usize, j: usize, t2: f64) -> bool {
        self.periodic_box
            .delta(self.positions[i], self.positions[j])
            .norm_squared()
            < t2
    }

    /// [`VertexMesh::t1_pass`] restricted to the edges of `cells` (dying
    /// cells, which collapse within a few T1 intervals: their edges shrink
    /// by up to 0.05 per step at dt = 0.01 and would pass through zero
    /// length between two passes).
    pub fn t1_pass_cells(&mut self, cells: &[usize], threshold: f64, lambda: f64) -> T1Stats {
        let mut pass = Pass::new(self.stride);
        for &a in cells {
            let mut k = 0;
            while k < self.cell_len[a] as usize {
                let c = self.cell(a);
                let (i, j) = (c[k] as usize, c[(k + 1) % c.len()] as usize);
                k += 1;
                self.pass_edge(i, j, threshold, lambda, &mut pass);
            }
        }
        self.finish_pass(pass)
    }

    /// One edge of a T1 pass: flipped if shorter than `threshold`, unless
    /// an edge sharing a vertex was flipped earlier in the pass (deferred).
    fn pass_edge(&mut self, i: usize, j: usize, threshold: f64, lambda: f64, pass: &mut Pass) {
        if !self.shorter(i, j, threshold * threshold) {
            return;
        }
        if pass.touched.contains(&i) || pass.touched.contains(&j) {
            pass.stats.deferred += 1;
            return;
        }
        match self.flip_edge(i, j, lambda) {
            Ok(()) => {
                pass.stats.performed += 1;
                pass.touched.extend([i, j]);
            }
            Err(T1Refusal::WouldFold) => pass.stats.would_fold += 1,
            Err(_) => pass.stats.refused += 1,
        }
    }

    /// Brings the gather pattern up to date after the pass and returns its
    /// counts: for the cells around the flipped edges only (their lists
    /// are all a flip edits), or whole when the stride grew (every flat
    /// index moved).
    fn finish_pass(&mut self, pass: Pass) -> T1Stats {
        if self.stride != pass.stride {
            self.rebuild_vertex_slots();
        } else if pass.stats.performed > 0 {
            self.update_vertex_slots_around(&pass.touched);
        }
        pass.stats
    }

    /// Repairs the folds a single T1 undoes and returns how many it repaired
    /// and how many it could not.
    ///
    /// Between two T1 passes an edge shorter than one step's move can pass
    /// through zero length (its ends cross), and in a floppy tissue a vertex
    /// at the tip of a thin finger can cross the edge beside it. Either way a
    /// cell's two edges on both sides of one edge cross: the cell went through
    /// a neighbour exchange that the discrete protocol missed. The repair is
    /// that exchange: a T1 on the middle edge (length factor `lambda`, both
    /// rotation senses tried, refused if it would fold a valid cell).
    ///
    /// Cells without a fold are skipped without effect in the loop over
    /// cells, so the loop jumps from one folded cell to the next, each found
    /// by a parallel search on the current state: the pass is the serial
    /// one, bit for bit.
    ///
    /// `in_run` (the scheduled passes of the run proper, with the cells'
    /// target areas, zero for a dying cell) prefers whole
    /// repairs: flips that leave all four of their cells valid, the folded
    /// one among them, are tried first, in the order of the partial ones (so
    /// that where the first acceptable flip was whole, it is still the one
    /// taken); then, for a quadrilateral whose opposite edges cross, the far
    /// way's edge; then, for a fold with one middle edge, the same exchange
    /// with its new edge placed at the point where the two edges cross,
    /// short (0.06 or 0.1): a corner driven past the far end of the next
    /// edge, whose long middle edge (0.19 measured) folds a neighbour when
    /// rotated. Partial repairs come last and never leave a triangle
    /// invalid or a cell that is not dying inverted (a folded quadrilateral
    /// turned into an inverted triangle, or a folded neighbour turned inside
    /// out, is a cell no T1 can reach); the double flip keeps the same rule.
    /// Relaxation's passes (`in_run` None) take partial repairs first and
    /// accept a flip when the cells valid before it stay valid.
    ///
    /// The fold candidates (the cells that are not strictly convex,
    /// [`VertexMesh::fold_candidates`]) are in `candidates`: the ones of
    /// the current state, as the previous pass left them with nothing
    /// moved since, or empty (computed here). They are left up to date for
    /// the state the pass leaves, so a pass that follows at once takes them
    /// instead of a scan of every cell (the scans the later passes skip
    /// were 27% of a young tissue's repair instructions at N = 30000,
    /// `benchmarks/results/speed.md`, session 31).
    pub fn fold_repair_pass(
        &mut self,
        lambda: f64,
        in_run: Option<&[f64]>,
        candidates: &mut Vec<bool>,
    ) -> FoldRepairs {
        let (mut repaired, mut failed, mut at_crossing) = (0, 0, 0);
        let stride = self.stride;
        let mut poly = Vec::new();
        let mut from = 0;
        // The cells that may be folded, for the state the pass has reached
        // (refreshed after every fold met, which may have edited it).
        if candidates.len() != self.n_cells() {
            self.fold_candidates(candidates);
        }
        // The regions of the repairs made: every vertex whose cells' lists
        // a kept flip edited is in one.
        let mut touched = Vec::new();
        while let Some(a) = self.next_fold(from, candidates) {
            from = a + 1;
            let n = self.cell_len[a] as usize;
            if n < 4 {
                continue;
            }
            let origin = self.cell_polygon(a, &mut poly);
            let Some((k, l)) = self_intersection(&poly) else {
                continue;
            };
            // The edges strictly between the two crossing ones, along the
            // shorter way round the cell.
            let (first, count) = if l - k <= n - (l - k) {
                (k + 1, l - k - 1)
            } else {
                (l + 1, n - (l - k) - 1)
            };
            if count == 0 || count > 2 {
                failed += 1;
                continue;
            }
            // What the repair can edit, taken before it edits anything.
            let region = self.fold_region(a);
            let c = self.cell(a);
            let edge = |e: usize| (c[e % n] as usize, c[(e + 1) % n] as usize);
            let mut middle: Vec<(usize, usize)> = (first..first + count).map(edge).collect();
            middle.sort_by(|&(a1, b1), &(a2, b2)| {
                self.edge_length(a1, b1)
                    .total_cmp(&self.edge_length(a2, b2))
            });
            // The shorter middle edge first, with a new edge as long as the
            // old one when twice as long would fold a neighbour (a thin
            // wedge beside the fold). Shorter still was measured to make
            // things worse: with factors 0.5 and 0.25 among those tried,
            // relaxation at dt = 0.05 inverted a cell.
            let rotated = |mesh: &mut Self, edges: &[(usize, usize)], veto: Veto| {
                edges.iter().any(|&(i, j)| {
                    [lambda, 1.0].into_iter().any(|l| {
                        mesh.flip_edge_as(i, j, Placement::Rotated(l), &[1.0, -1.0], veto)
                            .is_ok()
                    })
                })
            };
            let done = if let Some(a0) = in_run {
                // Whole repairs first, in the order of the partial ones
                // (so that where the first partial one was whole, it is
                // the one taken), then the far edge and the exchange at the
                // crossing; partial repairs last, never to an invalid
                // triangle or an inverted cell.
                let far = (2 * (l - k) == n && count == 1).then(|| edge(l + 1));
                // Where the two edges cross (they do: `self_intersection`).
                let crossing = {
                    let (p, q) = (poly[k], poly[(k + 1) % n]);
                    let (r, t) = (poly[l], poly[(l + 1) % n]);
                    let u = cross(r - p, t - r) / cross(q - p, t - r);
                    self.periodic_box.wrap(origin + p + u * (q - p))
                };
                let whole: Vec<(usize, usize)> = middle.iter().copied().chain(far).collect();
                rotated(self, &whole, Veto::LeavesAnInvalidCell)
                    || (count == 1 && {
                        let (i, j) = middle[0];
                        let placed = [0.03, 0.05].into_iter().any(|half_length| {
                            let at = Placement::At {
                                mid: crossing,
                                half_length,
                            };
                            self.flip_edge_as(i, j, at, &[1.0, -1.0], Veto::LeavesAnInvalidCell)
                                .is_ok()
                        });
                        at_crossing += u64::from(placed);
                        placed
                    })
                    || rotated(self, &middle, Veto::FoldsAValidCellOrInvertsOne(a0))
            } else {
                rotated(self, &middle, Veto::FoldsAValidCell)
            };
            if done || (middle.len() == 2 && self.double_flip(a, &middle, lambda, in_run)) {
                repaired += 1;
                touched.extend_from_slice(&region);
            } else {
                failed += 1;
            }
            self.refresh_fold_candidates(&region, candidates);
        }
        // The gather pattern for the cells around the repairs only (a
        // refused flip is undone exactly, lists included), or whole when
        // the stride grew: at N = 30000 the whole rebuild after every pass
        // that repaired something was 15% of the pass (callgrind,
        // `benchmarks/results/speed.md`, session 31).
        if self.stride != stride {
            self.rebuild_vertex_slots();
        } else if repaired > 0 {
            self.update_vertex_slots_around(&touched);
        }
        FoldRepairs {
            repaired,
            failed,
            at_crossing,
        }
    }

    /// The first cell from `from` on whose polygon crosses itself (cells of
    /// three sides cannot). Only the `candidates` (cells that are not
    /// strictly convex, kept up to date by the pass:
    /// [`VertexMesh::refresh_fold_candidates`]) are tested, so the search
    /// sees what the serial scan of every cell would.
    fn next_fold(&self, from: usize, candidates: &[bool]) -> Option<usize> {
        first_index(from, self.n_cells(), SCAN_CHUNK / 4, Vec::new, |poly, a| {
            candidates[a] && {
                self.cell_polygon(a, poly);
                self_intersection(poly).is_some()
            }
        })
    }

    /// The vertices a repair of cell `a`'s fold can move or re-link: every
    /// flip it tries is of an edge of `a` (its middle edges, the far edge),
    /// which moves the edge's ends and edits their neighbours' lists; so
    /// `a`'s vertices and their neighbours, sorted.
    fn fold_region(&self, a: usize) -> Vec<usize> {
        let mut region: Vec<usize> = self
            .cell(a)
            .iter()
            .flat_map(|&v| self.vertex_neighbours[v as usize].into_iter().chain([v]))
            .map(|v| v as usize)
            .collect();
        region.sort_unstable();
        region.dedup();
        region
    }

    /// The fold candidates ([`VertexMesh::fold_candidates`]) after a repair
    /// of a fold whose [`VertexMesh::fold_region`] was `region`: again for
    /// every cell at a vertex of it (the only cells whose polygons the
    /// repair can change: a flip edits the lists of the four cells at its
    /// edge's ends, and moves those ends), or for every cell when the
    /// number of cells changed: whole either way, since the next pass of
    /// the same topology pass takes them as they are.
    fn refresh_fold_candidates(&self, region: &[usize], candidates: &mut Vec<bool>) {
        if candidates.len() != self.n_cells() {
            return self.fold_candidates(candidates);
        }
        let mut poly = Vec::new();
        for &v in region {
            for c in self.vertex_cells[v] {
                let c = c as usize;
                candidates[c] = self.cell_len[c] >= 4 && {
                    self.cell_polygon(c, &mut poly);
                    !super::sanity::strictly_convex(&poly)
                };
            }
        }
    }

    /// A fold whose two middle edges each need an exchange (a vertex went
    /// through a non-adjacent edge of its cell, two edges away): both T1s,
    /// in either order, each rotation sense and a few length factors, with
    /// the cells around checked only at the end. Accepted when cell `a` is
    /// repaired and every cell around that was valid still is; `in_run`
    /// (the target areas): and every cell around of positive signed area
    /// still has one, but for dying cells (removed at once when inverted).
    fn double_flip(
        &mut self,
        a: usize,
        middle: &[(usize, usize)],
        lambda: f64,
        in_run: Option<&[f64]>,
    ) -> bool {
        // Everything two flips here can change: the ends of both edges and
        // their neighbours (the only vertices whose lists or positions a
        // flip edits), and every cell of those: a local copy, not the whole
        // mesh, which would make the repair pass cost several force
        // evaluations.
        let mut vertices: Vec<u32> = middle
            .iter()
            .flat_map(|&(i, j)| [i, j])
            .flat_map(|v| self.vertex_neighbours[v].into_iter().chain([v as u32]))
            .collect();
        vertices.sort_unstable();
        vertices.dedup();
        let mut around: Vec<u32> = vertices
            .iter()
            .flat_map(|&v| self.vertex_cells[v as usize])
            .collect();
        around.sort_unstable();
        around.dedup();
        let mut poly = Vec::new();
        // Each cell around: valid before, and (in the run) of positive
        // signed area before, which it must keep.
        let valid: Vec<(u32, bool, bool)> = around
            .iter()
            .map(|&x| {
                let was = self.check_cell(x as usize, &mut poly).is_ok();
                (
                    x,
                    was,
                    keeps_positive(in_run, x) && self.positive_area(x as usize, &mut poly),
                )
            })
            .collect();
        for order in [[0, 1], [1, 0]] {
            for s1 in [1.0, -1.0] {
                for s2 in [1.0, -1.0] {
                    for l in [lambda, 1.0] {
                        let saved = self.save_local(&around, &vertices);
                        let (i1, j1) = middle[order[0]];
                        let (i2, j2) = middle[order[1]];
                        let rotated = Placement::Rotated(l);
                        let ok = self
                            .flip_edge_as(i1, j1, rotated, &[s1], Veto::Nothing)
                            .is_ok()
                            && self
                                .flip_edge_as(i2, j2, rotated, &[s2], Veto::Nothing)
                                .is_ok()
                            && self.check_cell(a, &mut poly).is_ok()
                            && valid.iter().all(|&(x, was, keeps)| {
                                (!was || self.check_cell(x as usize, &mut poly).is_ok())
                                    && (!keeps || self.positive_area(x as usize, &mut poly))
                            });
                        if ok {
                            return true;
                        }
                        self.restore_local(saved);
                    }
                }
            }
        }
        false
    }

    /// T1 on the edge `i - j` with length factor `lambda`. On success the
    /// mesh is valid again except for `vertex_slots`, which the caller must
    /// rebuild ([`VertexMesh::t1_pass`] does; so does [`VertexMesh::flip`]).
    pub(crate) fn flip_edge(&mut self, i: usize, j: usize, lambda: f64) -> Result<(), T1Refusal> {
        self.flip_edge_as(
            i,
            j,
            Placement::Rotated(lambda),
            &[1.0, -1.0],
            Veto::FoldsAValidCell,
        )
    }

    /// [`VertexMesh::flip_edge`] with where the new edge goes, the rotation
    /// senses to try in order and which of them are refused (`veto`).
    fn flip_edge_as(
        &mut self,
        i: usize,
        j: usize,
        placement: Placement,
        senses: &[f64],
        veto: Veto,
    ) -> Result<(), T1Refusal> {
        if !self.vertex_neighbours[i].contains(&(j as u32)) {
            return Err(T1Refusal::NotAnEdge);
        }
        let (iu, ju) = (i as u32, j as u32);
        let shared: Vec<u32> = self.vertex_cells[i]
            .iter()
            .copied()
            .filter(|c| self.vertex_cells[j].contains(c))
            .collect();
        if shared.len() != 2 {
            return Err(T1Refusal::DegenerateCells);
        }
        let (cell_a, cell_b) = if self.next_in_cell(shared[0] as usize, iu) == Some(ju) {
            (shared[0], shared[1])
        } else {
            (shared[1], shared[0])
        };
        let other = |v: usize| {
            self.vertex_cells[v]
                .iter()
                .copied()
                .find(|c| !shared.contains(c))
        };
        let (Some(cell_c), Some(cell_d)) = (other(i), other(j)) else {
            return Err(T1Refusal::DegenerateCells);
        };
        if cell_c == cell_d
            || self.next_in_cell(cell_a as usize, iu) != Some(ju)
            || self.next_in_cell(cell_b as usize, ju) != Some(iu)
        {
            return Err(T1Refusal::DegenerateCells);
        }
        if self.cell_len[cell_a as usize] <= 3 || self.cell_len[cell_b as usize] <= 3 {
            return Err(T1Refusal::TooFewSides);
        }
        let (Some(a), Some(c)) = (
            self.prev_in_cell(cell_a as usize, iu),
            self.prev_in_cell(cell_b as usize, ju),
        ) else {
            return Err(T1Refusal::DegenerateCells);
        };

        let cells = [cell_a, cell_b, cell_c, cell_d];
        let mut poly = Vec::new();
        // Cells already folded before the flip (an inverted edge nearby)
        // must not veto it: the flip may be what repairs them.
        let was_valid = cells.map(|x| self.check_cell(x as usize, &mut poly).is_ok());
        let saved = self.save_local(&cells, &[iu, ju, a, c]);
        // Make room before inserting into C and D.
        let need = self.cell_len[cell_c as usize].max(self.cell_len[cell_d as usize]) as usize + 1;
        if need > self.stride {
            self.grow_stride(need);
        }
        self.remove_from_cell(cell_a as usize, iu);
        self.remove_from_cell(cell_b as usize, ju);
        self.insert_after(cell_c as usize, iu, ju);
        self.insert_after(cell_d as usize, ju, iu);

        replace(&mut self.vertex_neighbours[i], a, c);
        replace(&mut self.vertex_neighbours[j], c, a);
        replace(&mut self.vertex_neighbours[a as usize], iu, ju);
        replace(&mut self.vertex_neighbours[c as usize], ju, iu);
        replace(&mut self.vertex_cells[i], cell_a, cell_d);
        replace(&mut self.vertex_cells[j], cell_b, cell_c);

        // The new edge is perpendicular to the old one, with `i` on B's side
        // and `j` on A's. For an edge that shrank through zero length between
        // T1 passes (its ends crossed) that is the opposite rotation, so the
        // other sense is tried when the first folds a cell.
        let bx = self.periodic_box;
        let d = bx.delta(self.positions[i], self.positions[j]);
        let perpendicular = Vec2::new(-d.y, d.x);
        let (mid, half_new) = match placement {
            Placement::Rotated(lambda) => {
                (self.positions[i] + 0.5 * d, perpendicular * (0.5 * lambda))
            }
            Placement::At { mid, half_length } => (
                mid,
                perpendicular * (half_length / d.norm().max(f64::MIN_POSITIVE)),
            ),
        };
        for &sense in senses {
            self.positions[i] = bx.wrap(mid - sense * half_new);
            self.positions[j] = bx.wrap(mid + sense * half_new);
            let accepted = match veto {
                Veto::Nothing => true,
                Veto::FoldsAValidCell => cells
                    .iter()
                    .zip(was_valid)
                    .all(|(&x, valid)| !valid || self.check_cell(x as usize, &mut poly).is_ok()),
                Veto::LeavesAnInvalidCell => cells
                    .iter()
                    .all(|&x| self.check_cell(x as usize, &mut poly).is_ok()),
                Veto::FoldsAValidCellOrInvertsOne(a0) => {
                    cells.iter().zip(was_valid).all(|(&x, valid)| {
                        if valid || self.cell_len[x as usize] == 3 {
                            self.check_cell(x as usize, &mut poly).is_ok()
                        } else {
                            !keeps_positive(Some(a0), x)
                                || self.positive_area(x as usize, &mut poly)
                        }
                    })
                }
            };
            if accepted {
                return Ok(());
            }
        }
        self.restore_local(saved);
        Err(T1Refusal::WouldFold)
    }

    /// Whether cell `a`'s signed area is positive (a folded cell may be
    /// valid again once the motion unfolds it; an inverted one is not).
    fn positive_area(&self, a: usize, poly: &mut Vec<Vec2>) -> bool {
        self.cell_polygon(a, poly);
        polygon::area(poly) > 0.0
    }

    /// Copies of the cell lists of `cells` and the per-vertex data of
    /// `vertices`, enough to undo one flip.
    fn save_local(&self, cells: &[u32], vertices: &[u32]) -> LocalState {
        LocalState {
            cells: cells
                .iter()
                .map(|&x| (x, self.cell(x as usize).to_vec()))
                .collect(),
            vertices: vertices
                .iter()
                .map(|&v| {
                    let v = v as usize;
                    (
                        v as u32,
                        self.vertex_cells[v],
                        self.vertex_neighbours[v],
                        self.positions[v],
                    )
                })
                .collect(),
        }
    }

    fn restore_local(&mut self, saved: LocalState) {
        for (x, list) in saved.cells {
            let base = x as usize * self.stride;
            self.cell_vertices[base..base + list.len()].copy_from_slice(&list);
            self.cell_vertices[base + list.len()..base + self.stride].fill(u32::MAX);
            self.cell_len[x as usize] = list.len() as u32;
        }
        for (v, cells, neighbours, position) in saved.vertices {
            let v = v as usize;
            self.vertex_cells[v] = cells;
            self.vertex_neighbours[v] = neighbours;
            self.positions[v] = position;
        }
    }

    /// Public single T1 (used by tests and tools): flips edge `i - j` and
    /// rebuilds the derived gather pattern.
    pub fn flip(&mut self, i: usize, j: usize, lambda: f64) -> Result<(), T1Refusal> {
        let result = self.flip_edge(i, j, lambda);
        // Also after a refusal: the stride may have grown before the undo.
        self.rebuild_vertex_slots();
        result
    }
}

/// Counts of one fold repair pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FoldRepairs {
    /// Folded cells repaired.
    pub repaired: u64,
    /// Folded cells left folded.
    pub failed: u64,
    /// Of the repaired, those by an exchange placed at the crossing.
    pub at_crossing: u64,
}

/// Where a flip puts its new edge.
#[derive(Clone, Copy)]
enum Placement {
    /// About the old edge's midpoint, perpendicular to it, `lambda` times
    /// its length (the protocol's T1).
    Rotated(f64),
    /// About `mid`, perpendicular to the old edge, `2 half_length` long.
    At { mid: Vec2, half_length: f64 },
}

/// Whether the run's repair must keep cell `x`'s signed area positive:
/// in the run (`a0`, the target areas), unless the cell is dying.
fn keeps_positive(a0: Option<&[f64]>, x: u32) -> bool {
    a0.is_some_and(|a0| a0[x as usize] != 0.0)
}

/// Which rotation senses of a flip are refused.
#[derive(Clone, Copy)]
enum Veto<'a> {
    /// None: the first sense is taken whatever it does.
    Nothing,
    /// A sense that folds one of the four cells that was valid before
    /// (cells folded already may stay so: the flip may be on the way to
    /// their repair).
    FoldsAValidCell,
    /// A sense that leaves any of the four cells invalid.
    LeavesAnInvalidCell,
    /// [`Veto::FoldsAValidCell`], or leaves a triangle invalid or any of the
    /// four cells but a dying one (target area zero in the slice of target
    /// areas) inverted (negative signed area): no T1 can reach an inverted
    /// triangle again, and a folded cell turned inside out by a repair of
    /// its neighbour is what failed the AVM and the TVM at tau_delta = 30
    /// (seed 6 of each) once triangles were protected. A dying cell that a repair inverts is removed at
    /// once (its area is below `a_min`); refusing those flips leaves folds
    /// open, which lowers the stable step of cycling runs
    /// (`benchmarks/results/stability.md`).
    FoldsAValidCellOrInvertsOne(&'a [f64]),
}

/// The bookkeeping of one T1 pass.
struct Pass {
    stats: T1Stats,
    /// Ends of the edges flipped so far.
    touched: Vec<usize>,
    /// The stride when the pass began.
    stride: usize,
}

impl Pass {
    fn new(stride: usize) -> Self {
        Self {
            stats: T1Stats::default(),
            touched: Vec::new(),
            stride,
        }
    }
}

/// What [`VertexMesh::save_local`] keeps: cell lists and, per vertex, its
/// cells, neighbours and position.
struct LocalState {
    cells: Vec<(u32, Vec<u32>)>,
    vertices: Vec<(u32, [u32; 3], [u32; 3], Vec2)>,
}

#[cfg(test)]
impl VertexMesh {
    /// Moves the ends of edge `i - j` towards its midpoint so that its length
    /// becomes `factor` times the old one (test helper: what the dynamics do
    /// before a T1).
    pub(crate) fn shrink_edge(&mut self, i: usize, j: usize, factor: f64) {
        let bx = self.periodic_box;
        let d = bx.delta(self.positions[i], self.positions[j]);
        let mid = self.positions[i] + 0.5 * d;
        self.positions[i] = bx.wrap(mid - 0.5 * factor * d);
        self.positions[j] = bx.wrap(mid + 0.5 * factor * d);
    }
}

#[cfg(test)]
mod tests {
    use crate::vertex_mesh::test_support::voronoi_mesh;
    use crate::Vec2;
    use proptest::prelude::*;

    /// The gather pattern after a T1 pass, updated around the flipped edges
    /// only, is the full rebuild's: passes with a threshold that flips many
    /// edges, on meshes of several seeds.
    #[test]
    fn slots_updated_around_the_flips_are_the_full_rebuilds() {
        for seed in 0..4 {
            let mut mesh = crate::vertex_mesh::test_support::random_mesh(200, seed);
            for threshold in [0.2, 0.3] {
                let stats = mesh.t1_pass(threshold, 1.5);
                assert!(stats.performed > 5, "seed {seed}: {stats:?}");
                let mut rebuilt = mesh.clone();
                rebuilt.rebuild_vertex_slots();
                assert_eq!(mesh.vertex_slots, rebuilt.vertex_slots, "seed {seed}");
            }
        }
    }

    /// Meshes of 300 cells kicked hard enough (0.3) to fold many of them,
    /// each with the run's repair (target areas 1) and relaxation's
    /// (`None`): (seed, mesh, target areas).
    fn folded_meshes() -> Vec<(u64, crate::vertex_mesh::VertexMesh, Option<Vec<f64>>)> {
        use crate::vertex_mesh::test_support::{kick, random_mesh};
        use rand::SeedableRng;
        let mut cases = Vec::new();
        for seed in 0..4 {
            let mut mesh = random_mesh(300, seed);
            kick(&mut mesh, 0.3, &mut rand::rngs::StdRng::seed_from_u64(seed));
            let a0 = vec![1.0; mesh.n_cells()];
            cases.push((seed, mesh.clone(), Some(a0)));
            cases.push((seed, mesh, None));
        }
        cases
    }

    /// The fold repair's gather pattern, updated around its repairs only,
    /// is the full rebuild's: the run's and relaxation's repairs on meshes
    /// kicked hard enough to fold many cells.
    #[test]
    fn slots_updated_around_the_fold_repairs_are_the_full_rebuilds() {
        let mut repaired = 0;
        for (seed, mut mesh, a0) in folded_meshes() {
            repaired += mesh
                .fold_repair_pass(1.5, a0.as_deref(), &mut Vec::new())
                .repaired;
            let mut rebuilt = mesh.clone();
            rebuilt.rebuild_vertex_slots();
            assert_eq!(mesh.vertex_slots, rebuilt.vertex_slots, "seed {seed}");
        }
        assert!(repaired > 20, "only {repaired} repairs");
    }

    /// Passes that take the candidates the previous one left do what
    /// passes that scan every cell do: the same counts and the same mesh
    /// after each, and the candidates left are a fresh scan's.
    #[test]
    fn fold_passes_on_the_candidates_left_are_the_fresh_passes() {
        let mut repeated = 0;
        for (seed, mut fresh, a0) in folded_meshes() {
            let a0 = a0.as_deref();
            let (mut kept, mut candidates) = (fresh.clone(), Vec::new());
            for pass in 0..4 {
                let a = fresh.fold_repair_pass(1.5, a0, &mut Vec::new());
                let b = kept.fold_repair_pass(1.5, a0, &mut candidates);
                assert_eq!(a, b, "seed {seed}, pass {pass}");
                assert_eq!(fresh.positions, kept.positions);
                assert_eq!(fresh.cell_vertices, kept.cell_vertices);
                let mut scanned = Vec::new();
                kept.fold_candidates(&mut scanned);
                assert_eq!(candidates, scanned, "seed {seed}, pass {pass}");
                if a.repaired == 0 {
                    break;
                }
                repeated += 1;
            }
        }
        assert!(
            repeated >= 8,
            "only {repeated} passes after one that repaired"
        );
    }

    /// A pass visits the vertices one search found and those a flip gave a
    /// short edge, and is the plain serial scan (every edge in vertex order
    /// through `pass_edge`) bit for bit: same counts, same mesh, on meshes
    /// where flips make new short edges beside them (thresholds up to 0.4).
    #[test]
    fn a_pass_is_the_serial_scan() {
        for seed in 0..6 {
            for threshold in [0.2, 0.3, 0.4] {
                let mut mesh = crate::vertex_mesh::test_support::random_mesh(200, seed);
                let mut serial = mesh.clone();
                let stats = mesh.t1_pass(threshold, 1.5);
                let mut pass = super::Pass::new(serial.stride);
                for i in 0..serial.n_vertices() {
                    for k in 0..3 {
                        let j = serial.vertex_neighbours[i][k] as usize;
                        if j > i {
                            serial.pass_edge(i, j, threshold, 1.5, &mut pass);
                        }
                    }
                }
                assert_eq!(stats, serial.finish_pass(pass), "seed {seed}, {threshold}");
                assert!(stats.performed > 3, "seed {seed}: {stats:?}");
                let text = |m: &super::VertexMesh| serde_json::to_string(m).unwrap();
                assert_eq!(text(&mesh), text(&serial), "seed {seed}, {threshold}");
            }
        }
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
            let pass =
                mesh.fold_repair_pass(2.0, Some(&vec![1.0; mesh.n_cells()]), &mut Vec::new());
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
                    if relaxation
                        .fold_repair_pass(2.0, None, &mut Vec::new())
                        .failed
                        == 0
                        && relaxation.sanity_check().is_err()
                    {
                        partial += 1;
                    }
                    let before = mesh.clone();
                    let pass = mesh.fold_repair_pass(
                        2.0,
                        Some(&vec![1.0; mesh.n_cells()]),
                        &mut Vec::new(),
                    );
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
                    } else {
                        assert_partial_repair(&before, &mesh, r);
                    }
                }
            }
        }
        // At least nine in ten folded states are repaired, and relaxation's
        // repair leaves at least one cell invalid (so the run's is needed).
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
                    if plain.fold_repair_pass(2.0, None, &mut Vec::new()).failed == 0
                        && plain.sanity_check().is_ok()
                    {
                        without += 1;
                    }
                    let pass = mesh.fold_repair_pass(
                        2.0,
                        Some(&vec![1.0; mesh.n_cells()]),
                        &mut Vec::new(),
                    );
                    let (r, failed) = (pass.repaired, pass.failed);
                    placed += pass.at_crossing;
                    if failed == 0 && mesh.sanity_check().is_ok() {
                        repaired += 1;
                    } else if r == 0 {
                        assert_eq!(mesh.compressed_cells(), before.compressed_cells());
                        assert_eq!(mesh.positions(), before.positions());
                    } else {
                        assert_partial_repair(&before, &mesh, r);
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

    /// A pass that repaired `r > 0` cells and failed others keeps the
    /// partial repairs' contract: the topology stays valid, the mesh
    /// changed, no triangle is left invalid and no cell of positive signed
    /// area is turned inside out (none is dying here).
    fn assert_partial_repair(before: &super::VertexMesh, after: &super::VertexMesh, r: u64) {
        after.check_topology().unwrap();
        assert!(
            after.compressed_cells() != before.compressed_cells()
                || after.positions() != before.positions(),
            "{r} repairs reported, the mesh unchanged"
        );
        let mut poly = Vec::new();
        for a in (0..after.n_cells()).filter(|&a| after.cell(a).len() == 3) {
            assert!(
                after.check_cell(a, &mut poly).is_ok(),
                "triangle {a} left invalid"
            );
        }
        // Cells keep their indices through flips.
        for (a, (x, y)) in signed_areas(before)
            .iter()
            .zip(signed_areas(after))
            .enumerate()
        {
            assert!(
                !(*x > 0.0 && y < 0.0),
                "cell {a} turned inside out: {x} -> {y}"
            );
        }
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
    /// tau_delta = 30 under a strict repair: a needle
    /// corner of cell `a` (as in the test above) and a second one on the
    /// neighbour across `a`'s edge after it. A partial repair of one fold,
    /// which may leave its cells folded, can turn the other folded cell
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
                    relaxation.fold_repair_pass(2.0, None, &mut Vec::new());
                    let after = signed_areas(&relaxation);
                    if before
                        .iter()
                        .zip(&after)
                        .any(|(&x, &y)| x > 0.0 && y <= 0.0)
                    {
                        inverted_by_relaxation += 1;
                    }
                    mesh.fold_repair_pass(2.0, Some(&vec![1.0; mesh.n_cells()]), &mut Vec::new());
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
