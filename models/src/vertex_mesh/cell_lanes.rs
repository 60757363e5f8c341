//! The per-cell force pass of [`super::forces`] for four cells of the same
//! number of corners at once, one cell per lane of [`F4`].
//!
//! Each lane performs the operations of [`VertexMesh::cell_forces`] for
//! its cell in the same order (corners relative to the first one, the
//! edge loop summing twice the area, the perimeter and the centroid sum,
//! then the corner forces), so its results are those of the scalar pass
//! bit for bit (`lanes_are_the_scalar_pass` below, and the path test
//! `tests/lanes.rs`). Cells are grouped by their number of corners so that
//! every lane runs the same loop; cells left over, and cells of more than
//! [`MAX_GROUPED`] corners, take the scalar pass.

use super::forces::{CellScratch, Motility};
use super::sanity::strictly_convex;
use super::VertexMesh;
use crate::lanes::{cross, dot, each, Groups, Kernel, Lanes, Visit, F4, LANES, MAX_GROUPED, V4};
use crate::shape::{ShapeParams, Targets};
use crate::Vec2;

/// The per-cell pass over one chunk of cells ([`VertexMesh::chunk_forces`])
/// as a [`Kernel`], for [`crate::lanes::dispatch`].
pub(crate) struct ChunkForces<'a> {
    pub mesh: &'a VertexMesh,
    pub first: usize,
    pub shape: ShapeParams,
    pub targets: &'a Targets,
    pub propulsion: Option<(&'a [Vec2], Motility)>,
    pub groups: &'a mut Groups,
    pub scratch: &'a mut CellScratch,
    pub slots: &'a mut [Vec2],
    pub geometry: &'a mut [(f64, f64)],
}

/// Cells per parallel task of [`VertexMesh::fold_candidates`].
const FOLD_CHUNK: usize = 512;

/// The scratch lanes of one group of four cells, made once per chunk and
/// reused by its groups: zeroing them for every group cost a `memset` of
/// 1.5 KB per four cells, 3% of a step's instructions. Each group writes
/// the entries it reads (`rel[0..n + 2]`, `unit[0..n + 1]`); the rest hold
/// an earlier group's values and are not read.
struct GroupLanes<L: Lanes> {
    /// `rel[k + 1]`: corner `k` relative to corner 0 (see
    /// [`VertexMesh::four_corners`]).
    rel: [V4<L>; MAX_GROUPED + 2],
    /// Force pass: `unit[k + 1]`, the unit vector of the edge from corner
    /// `k` to `k + 1`; `unit[0] = unit[n]`.
    unit: [V4<L>; MAX_GROUPED + 1],
}

impl<L: Lanes> GroupLanes<L> {
    #[inline(always)]
    fn new(lanes: L) -> Self {
        GroupLanes {
            rel: [V4::zero(lanes); MAX_GROUPED + 2],
            unit: [V4::zero(lanes); MAX_GROUPED + 1],
        }
    }
}

impl VertexMesh {
    /// `out[a]`: whether cell `a` may be folded (at least four corners and
    /// not strictly convex, the pre-test of [`super::sanity`]'s
    /// `self_intersection`), for every cell: a cell marked false has no
    /// crossing edges. In parallel chunks, four cells per lane group.
    ///
    /// Each chunk first prefetches the corners of the next one
    /// ([`VertexMesh::prefetch_corners`], as the scatter does): the fold
    /// repair pass took 0.57-0.73 of its time with it at N = 100000 on one
    /// and two threads (in-process A/B, `benchmarks/results/speed.md`,
    /// session 34). A hint: the candidates are unchanged.
    pub(crate) fn fold_candidates(&self, out: &mut Vec<bool>) {
        use rayon::prelude::*;
        out.resize(self.n_cells(), false);
        out.par_chunks_mut(FOLD_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                let next = (c + 1) * FOLD_CHUNK;
                self.prefetch_corners(next..(next + FOLD_CHUNK).min(self.n_cells()), None);
                crate::lanes::dispatch(FoldCandidates {
                    mesh: self,
                    first: c * FOLD_CHUNK,
                    out,
                })
            });
    }
}

/// One chunk of [`VertexMesh::fold_candidates`] as a [`Kernel`].
struct FoldCandidates<'a> {
    mesh: &'a VertexMesh,
    first: usize,
    out: &'a mut [bool],
}

impl Kernel for FoldCandidates<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        let (mut groups, mut poly) = (Groups::default(), Vec::new());
        self.mesh
            .chunk_fold_candidates(lanes, self.first, &mut groups, &mut poly, self.out);
    }
}

impl Kernel for ChunkForces<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        self.mesh.chunk_forces(
            lanes,
            self.first,
            self.shape,
            self.targets,
            self.propulsion,
            self.groups,
            self.scratch,
            self.slots,
            self.geometry,
        );
    }
}

impl VertexMesh {
    /// The per-cell pass over cells `first..first + geometry.len()`: writes
    /// each cell's corner forces into `slots` (the chunk's slots, cell
    /// `first + i` at `i * stride`) and its (area, perimeter) into
    /// `geometry[i]`. Groups of four cells of equal size take the lanes,
    /// the others [`VertexMesh::cell_forces`].
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn chunk_forces<L: Lanes>(
        &self,
        lanes: L,
        first: usize,
        shape: ShapeParams,
        targets: &Targets,
        propulsion: Option<(&[Vec2], Motility)>,
        groups: &mut Groups,
        scratch: &mut CellScratch,
        slots: &mut [Vec2],
        geometry: &mut [(f64, f64)],
    ) {
        let stride = self.stride;
        let mut buffers = GroupLanes::new(lanes);
        groups.visit_lens(
            &self.cell_len[first..first + geometry.len()],
            #[inline(always)]
            |visit| match visit {
                Visit::Four(n, locals) => {
                    let results = self.four_cell_forces(
                        lanes,
                        first,
                        locals,
                        n,
                        shape,
                        targets,
                        propulsion,
                        &mut buffers,
                        slots,
                    );
                    for (l, r) in results.into_iter().enumerate() {
                        geometry[locals[l]] = r;
                    }
                }
                Visit::One(local) => {
                    let a = first + local;
                    let prop = propulsion.map(|(p, rule)| (p[a], rule));
                    geometry[local] = self.cell_forces(
                        a,
                        shape,
                        targets,
                        prop,
                        scratch,
                        &mut slots[local * stride..(local + 1) * stride],
                    );
                }
            },
        );
    }

    /// Whether each cell of `first..first + out.len()` may be folded: not
    /// strictly convex ([`strictly_convex`], the fold-repair pass's
    /// pre-test) with at least four corners; in lanes for groups of four.
    #[inline(always)]
    fn chunk_fold_candidates<L: Lanes>(
        &self,
        lanes: L,
        first: usize,
        groups: &mut Groups,
        poly: &mut Vec<Vec2>,
        out: &mut [bool],
    ) {
        let mut buffers = GroupLanes::new(lanes);
        groups.visit_lens(
            &self.cell_len[first..first + out.len()],
            #[inline(always)]
            |visit| match visit {
                Visit::Four(n, locals) if n >= 4 => {
                    let convex = self.four_strictly_convex(lanes, first, locals, n, &mut buffers);
                    for l in 0..LANES {
                        out[locals[l]] = !convex[l];
                    }
                }
                Visit::Four(_, locals) => {
                    for local in locals {
                        out[local] = false;
                    }
                }
                Visit::One(local) => {
                    let a = first + local;
                    out[local] = self.cell_len[a] >= 4 && {
                        self.cell_polygon(a, poly);
                        !strictly_convex(poly)
                    };
                }
            },
        );
    }

    /// [`strictly_convex`] of the polygons ([`VertexMesh::cell_polygon`])
    /// of the four cells `first + locals[l]` of `n` corners each: the edge
    /// vectors and their cross products in lanes, the tests on them as in
    /// the scalar function, with `buffers` as scratch.
    #[inline(always)]
    fn four_strictly_convex<L: Lanes>(
        &self,
        lanes: L,
        first: usize,
        locals: [usize; LANES],
        n: usize,
        buffers: &mut GroupLanes<L>,
    ) -> [bool; LANES] {
        // Groups hold at most MAX_GROUPED corners; saying so lets the
        // compiler drop the loops' bounds checks on the scratch arrays.
        assert!(n <= MAX_GROUPED);
        let GroupLanes { rel, .. } = buffers;
        self.four_corners(lanes, first, locals, n, rel);
        // edge[k] = poly[k + 1] - poly[k] (cyclic), corner k at rel[k + 1].
        let edge = |k: usize| V4 {
            x: rel[k + 2].x - rel[k + 1].x,
            y: rel[k + 2].y - rel[k + 1].y,
        };
        // The scalar tests as flags (1.0 or 0.0): `left` the product of
        // "turn k > 0" (NaN: not), `winds` the count of edges `k` with
        // `y < 0` followed by one with `y >= 0`; sums and products of
        // these are exact.
        let zero = F4::splat(lanes, 0.0);
        let (mut left, mut winds) = (F4::splat(lanes, 1.0), zero);
        let first_edge = edge(0);
        let mut d0 = first_edge;
        for k in 0..n {
            let d1 = if k + 1 < n { edge(k + 1) } else { first_edge };
            left = left * zero.lt_flag(cross(d0, d1));
            winds = winds + d0.y.lt_flag(zero) * zero.le_flag(d1.y);
            d0 = d1;
        }
        let (left, winds) = (left.to_array(), winds.to_array());
        each(|l| left[l] == 1.0 && winds[l] == 1.0)
    }

    /// The corners of the four cells `first + locals[l]` (`n` each)
    /// relative to their first corner by minimum image, as
    /// [`VertexMesh::cell_polygon`] computes them, into `rel[0..n + 2]`:
    /// corner `k` at `k + 1`; entry 0 is corner `n - 1` and entry `n + 1`
    /// corner 0 again.
    #[inline(always)]
    fn four_corners<L: Lanes>(
        &self,
        lanes: L,
        first: usize,
        locals: [usize; LANES],
        n: usize,
        rel: &mut [V4<L>; MAX_GROUPED + 2],
    ) {
        // Cut to `n` so that the loop's reads need no bounds checks.
        assert!(n <= MAX_GROUPED);
        let corners: [&[u32]; LANES] = each(|l| &self.cell(first + locals[l])[..n]);
        let pos = &self.positions;
        let origin = V4::from_fn(lanes, |l| pos[corners[l][0] as usize]);
        rel[1] = V4::zero(lanes);
        rel[n + 1] = rel[1];
        for k in 1..n {
            rel[k + 1] = V4::from_fn(lanes, |l| pos[corners[l][k] as usize])
                .minus(origin)
                .min_image(self.periodic_box);
        }
        rel[0] = rel[n];
    }

    /// [`VertexMesh::cell_forces`] of the four cells `first + locals[l]`,
    /// each of `n` corners, in lanes, with `buffers` as scratch; returns
    /// their (area, perimeter).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn four_cell_forces<L: Lanes>(
        &self,
        lanes: L,
        first: usize,
        locals: [usize; LANES],
        n: usize,
        shape: ShapeParams,
        targets: &Targets,
        propulsion: Option<(&[Vec2], Motility)>,
        buffers: &mut GroupLanes<L>,
        slots: &mut [Vec2],
    ) -> [(f64, f64); LANES] {
        assert!(n <= MAX_GROUPED);
        let stride = self.stride;
        let cells: [usize; LANES] = each(|l| first + locals[l]);
        // rel[k + 1] = corner k relative to corner 0 (minimum image);
        // rel[0] = corner n - 1, rel[n + 1] = corner 0: windows of three
        // are (prev, cur, next), as in the scalar pass.
        let GroupLanes { rel, unit, .. } = buffers;
        self.four_corners(lanes, first, locals, n, rel);

        // unit[k + 1]: edge from corner k to k + 1; unit[0] = unit[n].
        let centroid_rule = matches!(propulsion, Some((_, Motility::Centroid)));
        let zero = F4::splat(lanes, 0.0);
        let (mut twice_area, mut perimeter) = (zero, zero);
        let mut s = V4::zero(lanes);
        for k in 0..n {
            let (cur, next) = (rel[k + 1], rel[k + 2]);
            let c = cross(cur, next);
            twice_area = twice_area + c;
            let edge = V4 {
                x: next.x - cur.x,
                y: next.y - cur.y,
            };
            let length = (edge.x * edge.x + edge.y * edge.y).sqrt();
            perimeter = perimeter + length;
            unit[k + 1] = V4 {
                x: edge.x / length,
                y: edge.y / length,
            };
            if centroid_rule {
                let sum = cur.plus(next);
                s = V4 {
                    x: s.x + sum.x * c,
                    y: s.y + sum.y * c,
                };
            }
        }
        unit[0] = unit[n];
        let area = 0.5 * twice_area;
        let a0 = F4::from_fn(lanes, |l| targets.a0[cells[l]]);
        let p0 = F4::from_fn(lanes, |l| targets.p0[cells[l]]);
        let pressure = 2.0 * shape.ka * (area - a0);
        let tension = 2.0 * shape.kp * (perimeter - p0);

        let (areas, perimeters) = (area.to_array(), perimeter.to_array());
        let geometry = each(|l| (areas[l], perimeters[l]));
        // The four cells' rows of slots (distinct cells: disjoint), cut to
        // `n` so that the loop's writes need no bounds checks.
        let rows = slots.get_disjoint_mut(each(|l| locals[l] * stride..locals[l] * stride + n));
        let mut rows = rows.expect("the slots of four distinct cells of the chunk");
        let corners = (n, &*rel, &*unit, pressure, tension);
        let Some((p, rule)) = propulsion else {
            // The shape forces alone. Computed before the corner loop for
            // every group, the rules' values (the centroid, the share
            // `p / 3`, the pull) made the thermal step wait on their five
            // divisions too: without them its forces take 5% fewer
            // instructions and its step 0.88 of the time
            // (`benchmarks/results/speed.md`, session 25).
            write_corner_forces(
                corners,
                &mut rows,
                #[inline(always)]
                |f, _| f,
            );
            return geometry;
        };
        // The propulsion of each lane and what the rule needs of it.
        let p = V4 {
            x: F4::from_fn(lanes, |l| p[cells[l]].x),
            y: F4::from_fn(lanes, |l| p[cells[l]].y),
        };
        let centroid = V4 {
            x: s.x / (3.0 * twice_area),
            y: s.y / (3.0 * twice_area),
        };
        write_corner_forces(
            corners,
            &mut rows,
            #[inline(always)]
            |f, [prev, cur, next, grad]| match rule {
                Motility::VertexMean => V4 {
                    x: f.x + p.x / 3.0,
                    y: f.y + p.y / 3.0,
                },
                Motility::Centroid => {
                    // centroid_pull(prev, cur, next, area, centroid, p)
                    let c_prev = cross(prev, cur);
                    let c_cur = cross(cur, next);
                    let along = c_prev + c_cur;
                    let d_prev = dot(p, prev.plus(cur));
                    let d_cur = dot(p, cur.plus(next));
                    let ds = V4 {
                        x: p.x * along + (-prev.y) * d_prev + next.y * d_cur,
                        y: p.y * along + prev.x * d_prev + (-next.x) * d_cur,
                    };
                    let six_area = 6.0 * area;
                    let pull = dot(p, centroid) / area;
                    V4 {
                        x: f.x + (ds.x / six_area - grad.x * pull),
                        y: f.y + (ds.y / six_area - grad.y * pull),
                    }
                }
            },
        );
        geometry
    }
}

/// The corner loop of [`VertexMesh::four_cell_forces`]: for corners
/// `k < n` (`rel`, `unit` as there), the shape force
/// `-(grad A pressure + (u_{k-1} - u_k) tension)` and then
/// `rule(force, [prev, cur, next, grad A])`, the motility rule's sum,
/// written to slot `k` of each lane's row.
#[inline(always)]
fn write_corner_forces<L: Lanes>(
    (n, rel, unit, pressure, tension): Corners<'_, L>,
    rows: &mut [&mut [Vec2]; LANES],
    rule: impl Fn(V4<L>, [V4<L>; 4]) -> V4<L>,
) {
    assert!(n <= MAX_GROUPED);
    for k in 0..n {
        let (prev, cur, next) = (rel[k], rel[k + 1], rel[k + 2]);
        let (u0, u1) = (unit[k], unit[k + 1]);
        // area_gradient(prev, next)
        let grad = V4 {
            x: 0.5 * (next.y - prev.y),
            y: 0.5 * (prev.x - next.x),
        };
        let f = V4 {
            x: -(grad.x * pressure + (u0.x - u1.x) * tension),
            y: -(grad.y * pressure + (u0.y - u1.y) * tension),
        };
        let f = rule(f, [prev, cur, next, grad]);
        for (row, f) in rows.iter_mut().zip(f.to_array()) {
            row[k] = f;
        }
    }
}

/// A group's corners for [`write_corner_forces`]: their number, the
/// corners and edge units of [`GroupLanes`], the pressure and the tension.
type Corners<'a, L> = (
    usize,
    &'a [V4<L>; MAX_GROUPED + 2],
    &'a [V4<L>; MAX_GROUPED + 1],
    F4<L>,
    F4<L>,
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vertex_mesh::forces::ForceWorkspace;
    use crate::vertex_mesh::test_support::random_mesh;

    /// The lanes against the scalar pass, bit for bit, for every motility
    /// rule, on meshes with cells of four to nine corners (random, so the
    /// groups have remainders), with targets that differ per cell.
    #[test]
    fn lanes_are_the_scalar_pass() {
        for seed in 0..3 {
            let mesh = random_mesh(300, seed);
            let n = mesh.n_cells();
            let targets = Targets {
                a0: (0..n).map(|a| 1.0 + 0.01 * (a % 7) as f64).collect(),
                p0: (0..n).map(|a| 3.7 + 0.02 * (a % 5) as f64).collect(),
            };
            let shape = ShapeParams { ka: 1.3, kp: 0.7 };
            let prop: Vec<Vec2> = (0..n)
                .map(|a| Vec2::new((a as f64 * 1.7).cos(), (a as f64 * 1.7).sin()) * 0.3)
                .collect();
            for rule in [None, Some(Motility::Centroid), Some(Motility::VertexMean)] {
                let propulsion = rule.map(|r| (&prop[..], r));
                let stride = mesh.stride;
                let mut scratch = CellScratch::default();
                let mut scalar = vec![Vec2::zeros(); n * stride];
                let mut scalar_geometry = vec![(0.0, 0.0); n];
                for a in 0..n {
                    scalar_geometry[a] = mesh.cell_forces(
                        a,
                        shape,
                        &targets,
                        propulsion.map(|(p, r)| (p[a], r)),
                        &mut scratch,
                        &mut scalar[a * stride..(a + 1) * stride],
                    );
                }
                let mut ws = ForceWorkspace::default();
                let mut vel = vec![Vec2::zeros(); mesh.n_vertices()];
                mesh.velocities(shape, &targets, propulsion, &mut ws, &mut vel);
                let bits = |v: &[Vec2]| -> Vec<u64> {
                    v.iter()
                        .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                        .collect()
                };
                for (a, s) in scalar_geometry.iter().enumerate() {
                    let k = mesh.cell(a).len();
                    let range = a * stride..a * stride + k;
                    assert_eq!(
                        bits(&ws.slot_forces()[range.clone()]),
                        bits(&scalar[range]),
                        "cell {a} ({k} corners), rule {rule:?}"
                    );
                    let g = ws.areas_perimeters()[a];
                    assert_eq!(
                        (g.0.to_bits(), g.1.to_bits()),
                        (s.0.to_bits(), s.1.to_bits())
                    );
                }
            }
        }
    }

    /// The fold candidates in lanes are the scalar pre-test's answer for
    /// every cell, on meshes whose vertices were moved far enough to make
    /// cells non-convex and some fold; a cell not marked has no crossing.
    #[test]
    fn fold_candidates_are_the_scalar_pretest() {
        use crate::vertex_mesh::sanity::self_intersection;
        use crate::vertex_mesh::test_support::kick;
        use rand::SeedableRng;
        for (seed, size) in [(1, 0.05), (2, 0.15), (3, 0.3)] {
            let mut mesh = random_mesh(300, seed);
            kick(
                &mut mesh,
                size,
                &mut rand::rngs::StdRng::seed_from_u64(seed),
            );
            let mut candidates = Vec::new();
            mesh.fold_candidates(&mut candidates);
            let mut poly = Vec::new();
            let (mut marked, mut folded) = (0, 0);
            for (a, &marked_a) in candidates.iter().enumerate() {
                mesh.cell_polygon(a, &mut poly);
                let scalar = poly.len() >= 4 && !strictly_convex(&poly);
                assert_eq!(marked_a, scalar, "cell {a}, kick {size}");
                let crossing = self_intersection(&poly).is_some();
                assert!(marked_a || !crossing, "cell {a} folds unmarked");
                marked += usize::from(scalar);
                folded += usize::from(crossing);
            }
            // The cases are not trivial: some cells are marked, some fold.
            assert!(marked > 0, "kick {size}: no candidate");
            if size > 0.2 {
                assert!(folded > 0, "kick {size}: no fold");
            }
        }
    }
}
