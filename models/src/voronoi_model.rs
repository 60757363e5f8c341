//! The self-propelled Voronoi (SPV) geometry: cell centres are the degrees
//! of freedom, cells are their periodic Voronoi polygons.
//!
//! Forces go through the Voronoi vertices: each is the circumcentre `h` of a
//! Delaunay triangle `(i, j, k)`; `dE/dh` sums the polygon gradients of the
//! three cells that share `h`, and the force on centre `i` is
//! `-sum_h (dh/dr_i)^T dE/dh` with the 2 x 2 circumcentre Jacobian.
//!
//! Topology: after every move (in `displace`) the circumcentres are updated
//! and every edge is tested (the opposite corner of the neighbouring triangle must lie
//! outside the circumcircle). Failing edges are flipped (Lawson's algorithm,
//! `delaunay_flips`) until every edge passes; if a triangle is inverted, a
//! flip would make one, or the flips do not converge, the triangulation is
//! rebuilt through spade with ghost images instead (`delaunay_rebuilds`, the
//! rescue). Either way it is exactly Delaunay after every step. Divisions
//! and removals edit the triangulation around their cell (`events`), with
//! the same rescue when an edit refuses.

use crate::counter::Counter;
use crate::delaunay::{PeriodicDelaunay, TRIANGLE_CHUNK};
use crate::error::{check_finite, CyclingRefusal, FiniteMoves, MeshError, ModelError};
use crate::par::SharedVec2;
use crate::pass_clock::{timed, Pass};
use crate::polygon::{self, area_gradient, perimeter_gradient};
use crate::shape::{ShapeParams, Targets};
use crate::tissue::{Division, Snapshot, Tissue};
use crate::{PeriodicBox, Vec2};
use rayon::prelude::*;

mod events;
mod force_lanes;
mod local;
mod rings;

use rings::Rings;

use crate::lanes::V4;
use force_lanes::{CellGradients, TriangleTerms};

/// Cells per parallel task of the per-cell passes.
const CELL_CHUNK: usize = 256;

/// `dh/db` and `dh/dc` (row-major 2 x 2: `m[r][c] = d h_r / d x_c`) of the
/// circumcentre `h` of the triangle `(0, b, c)`: the lane formula
/// ([`force_lanes`]) in every lane of the portable lanes, lane 0 taken, so
/// that the one-triangle and the four-triangle passes share one formula.
pub fn circumcentre_jacobians(b: Vec2, c: Vec2) -> [[[f64; 2]; 2]; 2] {
    let lanes = crate::lanes::Portable;
    let (b, c) = (V4::from_fn(lanes, |_| b), V4::from_fn(lanes, |_| c));
    force_lanes::circumcentre_jacobians(b, c).map(|m| m.map(|row| row.map(|x| x.to_array()[0])))
}

/// The Voronoi model: centres, their triangulation, energy parameters.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct VoronoiModel {
    periodic_box: PeriodicBox,
    /// Centres, wrapped, in cell order.
    points: Vec<Vec2>,
    tags: Vec<u64>,
    shape: ShapeParams,
    targets: Targets,
    delaunay: PeriodicDelaunay,
    /// For each cell, its triangles counter-clockwise and its corner in each.
    rings: Rings,
    rebuilds: u64,
    flips: u64,
    /// Changes of the triangulation (flip repairs, triangulations,
    /// renumberings) since the model was made or read: the key of the
    /// block lists kept in `local`, which are not read back either.
    #[serde(skip)]
    topology_changes: u64,
    /// Distance between the two daughter centres of a division (the
    /// scene's `cycling.division_distance` times `sqrt(A0)`).
    division_distance: f64,
    /// Per triangle and corner `k`: the gradient of corner `k`'s cell
    /// energy with respect to the triangle's circumcentre (pass 1), then
    /// the force term `J_k^T dE/dh` on corner `k`'s cell (pass 2).
    #[serde(skip)]
    corner_gradients: CornerGradients,
    /// Per chunk of pass 1, its cells by number of sides (scratch).
    #[serde(skip)]
    cell_groups: Vec<crate::lanes::Groups>,
    /// Scratch of the Delaunay upkeep.
    #[serde(skip)]
    upkeep: Upkeep,
    /// Scratch of the moves of a few cells ([`local`]).
    #[serde(skip)]
    local: local::Local,
}

/// Scratch of the Delaunay upkeep after a move, kept so that a step
/// allocates nothing once the lists have grown.
#[derive(Clone, Debug, Default)]
struct Upkeep {
    /// Failing edges per chunk of triangles, and all of them in order.
    parts: Vec<Vec<(u32, u8)>>,
    queue: Vec<(u32, u8)>,
    /// The triangles of each flip.
    touched: Vec<u32>,
    /// The cells at their corners `(cell, triangle, corner)`, one each.
    corners: Vec<(u32, u32, u8)>,
    /// A ring traced again.
    ring: Vec<(u32, u8)>,
}

/// Scratch of the force passes, one [`SharedVec2`] per triangle corner;
/// not state (recomputed every evaluation), so a clone starts empty.
#[derive(Debug, Default)]
struct CornerGradients(Vec<[SharedVec2; 3]>);

impl Clone for CornerGradients {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// The Jacobians of triangle `t`'s circumcentre with respect to its three
/// corners (the first from the other two: the three sum to the identity).
fn corner_jacobians(delaunay: &PeriodicDelaunay, points: &[Vec2], t: usize) -> [[[f64; 2]; 2]; 3] {
    let [p0, p1, p2] = delaunay.corners_of(points, t);
    let [jb, jc] = circumcentre_jacobians(p1 - p0, p2 - p0);
    let mut ja = [[0.0; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            ja[r][c] = f64::from(u8::from(r == c)) - jb[r][c] - jc[r][c];
        }
    }
    [ja, jb, jc]
}

/// Pass 2 for triangle `t`: `dE/dh` (the slots of its three corners
/// summed in ascending cell order, the order of a loop over cells, which
/// the one-threaded code of earlier versions had), the Jacobians `J_k` of
/// its circumcentre, and in each corner's slot the force term `J_k^T dE/dh`
/// of that corner's cell (so pass 3 reads one 2-vector per corner, where it
/// read `dE/dh` and a Jacobian kept per triangle: 112 bytes per triangle
/// less to write and read back).
fn triangle_terms(
    delaunay: &PeriodicDelaunay,
    points: &[Vec2],
    gradients: &[[SharedVec2; 3]],
    t: usize,
) {
    let c = delaunay.triangles[t].corners;
    let slots = &gradients[t];
    // The corners in ascending cell order (a sorting network).
    let mut o = [0, 1, 2];
    for (x, y) in [(0, 1), (1, 2), (0, 1)] {
        if c[o[x]] > c[o[y]] {
            o.swap(x, y);
        }
    }
    let [i, j, k] = o;
    let g = Vec2::zeros() + slots[i].load() + slots[j].load() + slots[k].load();
    for (slot, j) in slots.iter().zip(corner_jacobians(delaunay, points, t)) {
        slot.store(Vec2::new(
            j[0][0] * g.x + j[1][0] * g.y,
            j[0][1] * g.x + j[1][1] * g.y,
        ));
    }
}

/// The rings of `delaunay`'s points, traced.
fn rings_of(delaunay: &PeriodicDelaunay) -> Result<Rings, MeshError> {
    let pairs = delaunay
        .corners_around_points()
        .map_err(|e| MeshError::Triangulation(e.to_string()))?;
    Rings::from_pairs(&pairs).map_err(|e| MeshError::Triangulation(e.to_string()))
}

impl VoronoiModel {
    /// The Voronoi model of `points` with uniform targets `a0`, `p0`, whose
    /// divisions put the daughter centres `division_distance` apart.
    pub fn new(
        periodic_box: PeriodicBox,
        points: &[Vec2],
        shape: ShapeParams,
        [a0, p0]: [f64; 2],
        division_distance: f64,
    ) -> Result<Self, MeshError> {
        let n = points.len();
        let mut model = Self {
            periodic_box,
            points: points.iter().map(|p| periodic_box.wrap(*p)).collect(),
            tags: (0..n as u64).collect(),
            shape,
            targets: Targets {
                a0: vec![a0; n],
                p0: vec![p0; n],
            },
            delaunay: PeriodicDelaunay::new(periodic_box, points)
                .map_err(|e| MeshError::Triangulation(e.to_string()))?,
            rings: Rings::default(),
            rebuilds: 0,
            flips: 0,
            topology_changes: 0,
            division_distance,
            corner_gradients: CornerGradients::default(),
            cell_groups: Vec::new(),
            upkeep: Upkeep::default(),
            local: local::Local::default(),
        };
        model.delaunay.sort_by_corner();
        model.rings = rings_of(&model.delaunay)?;
        Ok(model)
    }

    /// The model with its cells tagged `tags` (in cell order) instead of
    /// `0..N`: a state read back from a run's `final/`.
    pub fn with_tags(mut self, tags: Vec<u64>) -> Result<Self, MeshError> {
        if tags.len() != self.tags.len() {
            return Err(MeshError::Topology(format!(
                "{} tags for {} cells",
                tags.len(),
                self.tags.len()
            )));
        }
        self.tags = tags;
        Ok(self)
    }

    /// Moves every centre by its (finite) displacement. The tessellation
    /// follows the centres at once (circumcentres, then Delaunay repair):
    /// it is a function of the positions, not an event of a protocol, and
    /// forces at an intermediate point (Heun's predictor) must be those of
    /// the Voronoi cells there.
    fn move_centres(&mut self, displacement: &[Vec2]) {
        let (bx, points) = (self.periodic_box, &mut self.points);
        timed(Pass::VoronoiWrap, || {
            bx.displace_wrapped(points, displacement)
        });
        timed(Pass::VoronoiCircumcentres, || {
            self.delaunay.update_circumcentres(&self.points)
        });
        timed(Pass::VoronoiUpkeep, || self.maintain_topology());
    }

    /// Rebuilds the triangulation of the current centres (the rescue of
    /// the flip repair and of an event whose local edit refused, counted as
    /// `delaunay_rebuilds`).
    fn rebuild(&mut self) -> Result<(), MeshError> {
        self.triangulate()?;
        self.rebuilds += 1;
        Ok(())
    }

    /// Triangulates the current centres afresh; on failure the old
    /// triangulation is kept.
    fn triangulate(&mut self) -> Result<(), MeshError> {
        let mut delaunay = PeriodicDelaunay::new(self.periodic_box, &self.points)
            .map_err(|e| MeshError::Triangulation(e.to_string()))?;
        delaunay.sort_by_corner();
        self.rings = rings_of(&delaunay)?;
        self.delaunay = delaunay;
        self.topology_changes += 1;
        Ok(())
    }

    /// Lawson's flips from the failing edges in `upkeep.queue` until every
    /// edge is locally Delaunay (counted as `delaunay_flips`), and the rings
    /// of the cells at the corners of the flipped triangles traced again
    /// (the only rings a flip changes). `false` (and a triangulation that
    /// must be rebuilt) when the flips cannot repair it.
    fn repair_by_flips(&mut self) -> bool {
        // Counted first: a repair that fails part-way has flipped too.
        self.topology_changes += 1;
        let u = &mut self.upkeep;
        u.touched.clear();
        let Some(flips) = self
            .delaunay
            .repair_by_flips(&self.points, &mut u.queue, &mut u.touched)
        else {
            return false;
        };
        self.flips += flips;
        let touched = std::mem::take(&mut u.touched);
        let repaired =
            self.retrace_rings(&touched) && self.delaunay.locally_delaunay(&self.points, &touched);
        self.upkeep.touched = touched;
        repaired
    }

    /// Traces again the rings of the cells at the corners of `touched`
    /// (triangles whose corners, neighbours or numbers changed: the only
    /// rings that can have changed), each started at its first triangle
    /// in triangle order as a full rebuild starts it. `false` when a ring
    /// does not close.
    fn retrace_rings(&mut self, touched: &[u32]) -> bool {
        let corners = &mut self.upkeep.corners;
        corners.clear();
        for &t in touched {
            let c = self.delaunay.triangles[t as usize].corners;
            corners.extend((0..3).map(|k| (c[k], t, k as u8)));
        }
        corners.sort_unstable_by_key(|c| c.0);
        corners.dedup_by_key(|c| c.0);
        let ring = &mut self.upkeep.ring;
        for &(p, t, k) in corners.iter() {
            let p = p as usize;
            if self.delaunay.trace_ring(p, (t, k), ring).is_err()
                || self.rings.set(p, ring).is_err()
            {
                return false;
            }
        }
        true
    }

    /// Each cell's velocity from the force terms pass 2 left in its corner
    /// slots, plus its self-propulsion (in parallel, one cell per element).
    fn forces_through_triangles(&self, propulsion: Option<&[Vec2]>, out: &mut [Vec2]) {
        out.par_chunks_mut(CELL_CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                for (k, v) in chunk.iter_mut().enumerate() {
                    *v = self.velocity_of(c * CELL_CHUNK + k, propulsion);
                }
            });
    }

    /// Pass 3 for cell `a`: its force through its triangles (the terms pass
    /// 2 left in its corner slots, current), plus its self-propulsion.
    fn velocity_of(&self, a: usize, propulsion: Option<&[Vec2]>) -> Vec2 {
        let mut f = Vec2::zeros();
        let slots = self.corner_gradients.0.as_flattened();
        for c in self.rings.ring(a) {
            f -= slots[c.slot()].load();
        }
        f + propulsion.map_or(Vec2::zeros(), |p| p[a])
    }

    /// Pass 1 for cell `a`: its polygon, pressure and tension, and the
    /// gradient of its energy with respect to each of its vertices, written
    /// to that triangle corner's slot. `stack` holds the polygon; a cell
    /// with more sides than it has uses `heap`.
    fn write_corner_gradients(&self, a: usize, stack: &mut [Vec2; 32], heap: &mut Vec<Vec2>) {
        let ring = self.rings.ring(a);
        let len = ring.len();
        let poly: &mut [Vec2] = if len <= stack.len() {
            &mut stack[..len]
        } else {
            heap.resize(len, Vec2::zeros());
            heap
        };
        for (v, c) in poly.iter_mut().zip(ring) {
            *v = self.periodic_box.delta(
                self.points[a],
                self.delaunay.triangles[c.triangle()].circumcentre,
            );
        }
        let area = polygon::area(poly);
        let perimeter = polygon::perimeter(poly);
        let ta = 2.0 * self.shape.ka * (area - self.targets.a0[a]);
        let tp = 2.0 * self.shape.kp * (perimeter - self.targets.p0[a]);
        let gradients = self.corner_gradients.0.as_flattened();
        for (m, c) in ring.iter().enumerate() {
            let prev = poly[if m == 0 { len - 1 } else { m - 1 }];
            let next = poly[if m + 1 == len { 0 } else { m + 1 }];
            gradients[c.slot()].store(
                ta * area_gradient(prev, next) + tp * perimeter_gradient(prev, poly[m], next),
            );
        }
    }

    /// Sizes the per-triangle scratch of the force passes.
    fn size_force_scratch(&mut self) {
        let nt = self.delaunay.triangles.len();
        self.corner_gradients.0.resize_with(nt, Default::default);
    }

    /// Area of cell `a`'s Voronoi polygon.
    fn cell_area(&self, a: usize) -> f64 {
        let mut poly = Vec::new();
        self.polygon(a, &mut poly);
        polygon::area(&poly)
    }

    /// Cell `a`'s Voronoi polygon relative to its centre.
    fn polygon(&self, a: usize, out: &mut Vec<Vec2>) {
        out.clear();
        let c = self.points[a];
        out.extend(self.rings.triangles(a).map(|t| {
            self.periodic_box
                .delta(c, self.delaunay.triangles[t as usize].circumcentre)
        }));
    }

    /// Whether every index holds: one tag, target pair, ring and
    /// triangulated point per centre;
    /// triangle corners naming centres; each neighbour naming a triangle
    /// that names this one back across the same edge; each ring entry
    /// naming a triangle whose corner it says the cell is. A state read
    /// back (a checkpoint) may break any of these; the rest of the model
    /// indexes without checking.
    fn check_indices(&self) -> Result<(), MeshError> {
        let bad = |what: String| Err(MeshError::Topology(what));
        let (n, triangles) = (self.points.len(), &self.delaunay.triangles);
        let lengths = [
            self.tags.len(),
            self.targets.a0.len(),
            self.targets.p0.len(),
            self.rings.len(),
            self.delaunay.points.len(),
        ];
        if lengths.iter().any(|&l| l != n) {
            return bad(format!(
                "{n} centres but {} tags, {} and {} targets, {} rings, {} triangulated points",
                lengths[0], lengths[1], lengths[2], lengths[3], lengths[4]
            ));
        }
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(c) = tri.corners.iter().find(|&&c| c as usize >= n) {
                return bad(format!("triangle {t} has corner {c}, past the {n} centres"));
            }
            for (k, side) in tri.neighbours.iter().enumerate() {
                let (u, e) = side.get();
                let back = triangles
                    .get(u as usize)
                    .map(|o| o.neighbours[e as usize].get());
                if back != Some((t as u32, k as u8)) {
                    return bad(format!(
                        "triangle {t}'s neighbour across edge {k} is ({u}, {e}), which does not name it back"
                    ));
                }
            }
        }
        for p in 0..n {
            if self.rings.ring(p).len() < 3 {
                return bad(format!("cell {p}'s ring has fewer than three triangles"));
            }
            for c in self.rings.ring(p) {
                let (t, k) = c.get();
                if triangles.get(t as usize).map(|tri| tri.corners[k as usize]) != Some(p as u32) {
                    return bad(format!(
                        "cell {p}'s ring names corner {k} of triangle {t}, which is not the cell"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Delaunay rebuilds so far.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Checks that no centre lies inside the circumcircle of any triangle,
    /// by brute force over all centres within reach of each circumcircle
    /// (O(N^2), independent of the code that builds the triangulation).
    pub fn check_delaunay_brute_force(&self) -> Result<(), MeshError> {
        for (t, tri) in self.delaunay.triangles.iter().enumerate() {
            for (i, p) in self.points.iter().enumerate() {
                if !tri.corners.contains(&(i as u32))
                    && self.delaunay.in_circumcircle(&self.points, t, *p)
                {
                    return Err(MeshError::NotDelaunay {
                        triangle: t,
                        centre: i,
                    });
                }
            }
        }
        Ok(())
    }
}

impl Tissue for VoronoiModel {
    fn periodic_box(&self) -> PeriodicBox {
        self.periodic_box
    }

    fn n_cells(&self) -> usize {
        self.points.len()
    }

    fn cell_tags(&self) -> &[u64] {
        &self.tags
    }

    fn n_dof(&self) -> usize {
        self.points.len()
    }

    fn velocities(&mut self, propulsion: Option<&[Vec2]>, out: &mut [Vec2]) {
        // Three parallel passes, each element written by one task, so the
        // result does not depend on the thread count: (1) per cell, its
        // polygon, pressure and tension, and the gradient of its energy
        // with respect to each of its vertices, written to that triangle
        // corner's slot; (2) per triangle, dE/dh, the slots of its three
        // corners summed in ascending cell order (the order of a loop over
        // cells, which the one-threaded code of earlier versions had), and
        // in each slot the force term J_k^T dE/dh of that corner's cell;
        // (3) per cell, the sum of the terms in its slots.
        let n = self.points.len();
        self.size_force_scratch();
        let mut groups = std::mem::take(&mut self.cell_groups);
        groups.resize_with(n.div_ceil(CELL_CHUNK), Default::default);
        let model = &*self;
        // The kernels' index closures take `first` by value (`move`): one
        // holding a reference to it reloaded it after every store through
        // the slots: 3% more instructions in the forces (callgrind).
        timed(Pass::VoronoiCells, || {
            groups
                .par_iter_mut()
                .enumerate()
                .for_each(|(chunk, groups)| {
                    let first = chunk * CELL_CHUNK;
                    crate::lanes::dispatch(CellGradients {
                        model,
                        cell: move |i| first + i,
                        count: CELL_CHUNK.min(n - first),
                        groups,
                    })
                })
        });
        self.cell_groups = groups;
        let (delaunay, points, gradients) =
            (&self.delaunay, &self.points, &self.corner_gradients.0);
        let nt = gradients.len();
        timed(Pass::VoronoiTriangles, || {
            (0..nt.div_ceil(TRIANGLE_CHUNK))
                .into_par_iter()
                .for_each(|chunk| {
                    let first = chunk * TRIANGLE_CHUNK;
                    crate::lanes::dispatch(TriangleTerms {
                        delaunay,
                        points,
                        gradients,
                        triangle: move |i| first + i,
                        count: TRIANGLE_CHUNK.min(nt - first),
                    })
                })
        });
        timed(Pass::VoronoiSums, || {
            self.forces_through_triangles(propulsion, out)
        });
    }

    fn displace(&mut self, displacement: &[Vec2]) -> Result<(), ModelError> {
        check_finite(&self.points, displacement)?;
        self.move_centres(displacement);
        Ok(())
    }

    fn displace_finite(&mut self, moves: FiniteMoves<'_>) {
        self.move_centres(moves.as_slice());
    }

    fn after_step(&mut self, _pass_due: bool) -> bool {
        // Already repaired by `displace`.
        true
    }

    fn maintain_topology(&mut self) {
        let u = &mut self.upkeep;
        let inverted = self
            .delaunay
            .failing_edges(&self.points, &mut u.parts, &mut u.queue);
        if u.queue.is_empty() || (!inverted && self.repair_by_flips()) {
            return;
        }
        // A failed rebuild keeps the old triangulation; the sanity check
        // then reports the state (it is not Delaunay).
        let _ = self.rebuild();
    }

    fn cell_centres(&self, out: &mut Vec<Vec2>) {
        out.clear();
        out.extend_from_slice(&self.points);
    }

    fn cell_centre(&self, cell: usize) -> Vec2 {
        self.points[cell]
    }

    fn shape_energy(&self) -> f64 {
        let mut poly = Vec::new();
        (0..self.points.len())
            .map(|a| {
                self.polygon(a, &mut poly);
                self.shape.ka * (polygon::area(&poly) - self.targets.a0[a]).powi(2)
                    + self.shape.kp * (polygon::perimeter(&poly) - self.targets.p0[a]).powi(2)
            })
            .sum()
    }

    fn mean_shape_index(&self) -> f64 {
        let mut poly = Vec::new();
        let n = self.points.len();
        (0..n)
            .map(|a| {
                self.polygon(a, &mut poly);
                polygon::perimeter(&poly) / polygon::area(&poly).sqrt()
            })
            .sum::<f64>()
            / n as f64
    }

    fn counters(&self) -> Vec<(Counter, u64)> {
        vec![
            (Counter::DelaunayRebuilds, self.rebuilds),
            (Counter::DelaunayFlips, self.flips),
        ]
    }

    fn stress(&self) -> Option<[f64; 3]> {
        // The per-cell formula on the Voronoi polygons (the usual cell-shape
        // stress; not the affine derivative, since Voronoi cells do not
        // deform affinely with their centres).
        let mut poly = Vec::new();
        let mut total = [0.0; 3];
        for a in 0..self.points.len() {
            self.polygon(a, &mut poly);
            let area = polygon::area(&poly);
            let perimeter = polygon::perimeter(&poly);
            let tension = 2.0 * self.shape.kp * (perimeter - self.targets.p0[a]);
            let pressure = -2.0 * self.shape.ka * (area - self.targets.a0[a]);
            let s = polygon::area_weighted_stress(&poly, tension, pressure);
            for k in 0..3 {
                total[k] += s[k];
            }
        }
        Some(total.map(|s| s / self.periodic_box.area()))
    }

    fn sanity_check(&self) -> Result<(), ModelError> {
        // Every index in range first (a state read back is checked here
        // before anything indexes with it); then every cell positive, areas
        // summing to the box area, and the local Delaunay test on every edge
        // (for a triangulation, locally Delaunay everywhere is Delaunay; the
        // brute-force test is in the tests).
        self.check_indices()?;
        let mut total = 0.0;
        let mut poly = Vec::new();
        for a in 0..self.points.len() {
            self.polygon(a, &mut poly);
            let area = polygon::area(&poly);
            if area.is_nan() || area <= 0.0 {
                return Err(MeshError::NonPositiveArea {
                    cell: a,
                    tag: self.tags[a],
                    area,
                }
                .into());
            }
            total += area;
        }
        let box_area = self.periodic_box.area();
        if (total - box_area).abs() > 1e-8 * box_area {
            return Err(MeshError::AreaSum { total, box_area }.into());
        }
        if let Some((triangle, centre)) = self.delaunay.first_non_delaunay(&self.points) {
            return Err(MeshError::NotDelaunay { triangle, centre }.into());
        }
        Ok(())
    }

    fn targets(&self, cell: usize) -> (f64, f64) {
        self.targets.of(cell)
    }

    fn set_targets(&mut self, cell: usize, a0: f64, p0: f64) {
        self.targets.set(cell, a0, p0);
    }

    fn moduli(&self) -> ShapeParams {
        self.shape
    }

    fn set_moduli(&mut self, shape: ShapeParams) {
        self.shape = shape;
    }

    fn divide(
        &mut self,
        cell: usize,
        choice: f64,
        new_tag: u64,
    ) -> Result<Division, CyclingRefusal> {
        let (s, c) = (std::f64::consts::TAU * choice).sin_cos();
        let offset = Vec2::new(c, s) * (0.5 * self.division_distance);
        let centre = self.points[cell];
        let (mother, daughter) = (
            self.periodic_box.wrap(centre + offset),
            self.periodic_box.wrap(centre - offset),
        );
        if !self.split_locally(cell, mother, daughter) && self.rebuild().is_err() {
            self.points.truncate(self.tags.len());
            self.points[cell] = centre;
            let _ = self.triangulate();
            return Err(CyclingRefusal::Triangulation);
        }
        self.tags.push(new_tag);
        self.targets.push_copy_of(cell);
        Ok(Division {
            centre,
            axis: Vec2::new(-s, c),
            retries: 0,
        })
    }

    fn maintain_cells(&mut self, _cells: &[usize]) {}

    fn removable(&self, cell: usize, a_min: f64) -> bool {
        self.cell_area(cell) < a_min
    }

    fn remove(&mut self, cell: usize) -> Result<Vec2, CyclingRefusal> {
        let centre = self.points[cell];
        if !self.remove_locally(cell) && self.rebuild().is_err() {
            self.points.push(centre);
            let last = self.points.len() - 1;
            self.points.swap(cell, last);
            let _ = self.triangulate();
            return Err(CyclingRefusal::Triangulation);
        }
        self.tags.swap_remove(cell);
        self.targets.swap_remove(cell);
        Ok(centre)
    }

    fn reorder_cells(&mut self, order: &[u32]) -> bool {
        // The same triangulation, renamed: no new triangulation, so no
        // choice among cocircular ones and nothing that can fail but the
        // rings' tracing of a broken one.
        let mut delaunay = self.delaunay.clone();
        delaunay.reorder_points(order);
        let Ok(rings) = rings_of(&delaunay) else {
            return false;
        };
        self.delaunay = delaunay;
        self.rings = rings;
        self.topology_changes += 1;
        self.points = crate::order::gather(&self.points, order);
        self.tags = crate::order::gather(&self.tags, order);
        self.targets.reorder(order);
        true
    }

    fn snapshot(&self) -> Snapshot {
        let mut offsets = vec![0u64];
        let mut cells = Vec::new();
        for a in 0..self.rings.len() {
            cells.extend(self.rings.triangles(a).map(u64::from));
            offsets.push(cells.len() as u64);
        }
        Snapshot {
            vertices: self
                .delaunay
                .triangles
                .iter()
                .map(|t| t.circumcentre)
                .collect(),
            cell_offsets: offsets,
            cell_vertices: cells,
            centres: self.points.clone(),
            tags: self.tags.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delaunay::circumcentre;
    use rand::{Rng, SeedableRng};

    pub(super) fn random_points(n: usize, seed: u64) -> (PeriodicBox, Vec<Vec2>) {
        let l = (n as f64).sqrt();
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let pts = (0..n)
            .map(|_| Vec2::new(rng.random_range(0.0..l), rng.random_range(0.0..l)))
            .collect();
        (PeriodicBox::new(l, l), pts)
    }

    #[test]
    fn circumcentre_jacobians_match_finite_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for _ in 0..50 {
            let b = Vec2::new(rng.random_range(0.2..1.5), rng.random_range(-1.0..1.0));
            let c = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(0.3..1.5));
            let [jb, jc] = circumcentre_jacobians(b, c);
            let h = 1e-6;
            for col in 0..2 {
                let mut e = Vec2::zeros();
                e[col] = h;
                let db = (circumcentre(b + e, c) - circumcentre(b - e, c)) / (2.0 * h);
                let dc = (circumcentre(b, c + e) - circumcentre(b, c - e)) / (2.0 * h);
                for r in 0..2 {
                    assert!((jb[r][col] - db[r]).abs() < 1e-6 * (1.0 + db[r].abs()));
                    assert!((jc[r][col] - dc[r]).abs() < 1e-6 * (1.0 + dc[r].abs()));
                }
            }
        }
    }

    /// Forces equal minus the finite-difference gradient of the energy with
    /// respect to each centre (the triangulation rebuilt for each
    /// perturbation), on random point sets, centres near the box edge
    /// included.
    #[test]
    fn forces_are_minus_energy_gradient() {
        let shape = ShapeParams { ka: 1.0, kp: 1.0 };
        for (n, seed) in [(30, 1), (60, 2)] {
            let (bx, mut pts) = random_points(n, seed);
            // Put a few centres within 0.01 of the box edges.
            pts[0].x = 0.004;
            pts[1].y = bx.ly() - 0.006;
            pts[2] = Vec2::new(bx.lx() - 0.003, 0.002);
            let mut model = VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap();
            let mut f = vec![Vec2::zeros(); n];
            model.velocities(None, &mut f);
            let energy = |p: &[Vec2]| {
                VoronoiModel::new(bx, p, shape, [1.0, 3.8], 0.1)
                    .unwrap()
                    .shape_energy()
            };
            let h = 1e-6;
            for i in [0, 1, 2, 5, n / 2, n - 1] {
                for k in 0..2 {
                    let mut plus = pts.clone();
                    let mut minus = pts.clone();
                    plus[i][k] += h;
                    minus[i][k] -= h;
                    let fd = -(energy(&plus) - energy(&minus)) / (2.0 * h);
                    assert!(
                        (f[i][k] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                        "N = {n}, centre {i}, component {k}: force {} vs {fd}",
                        f[i][k]
                    );
                }
            }
        }
    }

    /// `n` moves with components uniform in `[-amplitude, amplitude)`.
    pub(super) fn random_moves(rng: &mut impl Rng, n: usize, amplitude: f64) -> Vec<Vec2> {
        let mut component = || rng.random_range(-amplitude..amplitude);
        (0..n)
            .map(|_| Vec2::new(component(), component()))
            .collect()
    }

    /// Canonical corner triples of a triangulation (each rotated to start at
    /// its smallest corner), sorted.
    pub(super) fn triples(d: &PeriodicDelaunay) -> Vec<[u32; 3]> {
        let mut v: Vec<[u32; 3]> = d
            .triangles
            .iter()
            .map(|t| {
                let c = t.corners;
                let k = (0..3).min_by_key(|&k| c[k]).unwrap();
                [c[k], c[(k + 1) % 3], c[(k + 2) % 3]]
            })
            .collect();
        v.sort();
        v
    }

    /// A model read back with an index out of range or inconsistent (a
    /// hand-edited checkpoint) fails its check with the index named,
    /// instead of indexing with it.
    #[test]
    fn a_state_read_back_with_a_bad_index_is_refused() {
        let (bx, pts) = random_points(100, 4);
        let shape = ShapeParams { ka: 1.0, kp: 1.0 };
        let model = VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap();
        model.sanity_check().unwrap();
        let text = serde_json::to_value(&model).unwrap();
        type Edit = fn(&mut serde_json::Value);
        let edits: [(Edit, &str); 6] = [
            (
                |m| m["rings"][3][0] = serde_json::json!([999999, 0]),
                "cell 3's ring",
            ),
            (
                |m| m["rings"][5] = serde_json::json!([]),
                "cell 5's ring has fewer",
            ),
            (|m| m["tags"] = serde_json::json!([1, 2]), "but 2 tags"),
            (
                |m| m["delaunay"]["points"] = serde_json::json!([[1.0, 1.0]]),
                "1 triangulated points",
            ),
            (
                |m| m["delaunay"]["triangles"][7]["corners"][1] = serde_json::json!(100),
                "triangle 7 has corner 100",
            ),
            (
                |m| m["delaunay"]["triangles"][2]["neighbours"][0] = serde_json::json!([2, 0]),
                "which does not name it back",
            ),
        ];
        for (edit, why) in edits {
            let mut bad = text.clone();
            edit(&mut bad);
            let bad: VoronoiModel = serde_json::from_value(bad).unwrap();
            let e = bad.sanity_check().unwrap_err().to_string();
            assert!(e.contains(why), "{why}: {e}");
        }
    }

    /// Renumbering the cells renames the triangulation and nothing else:
    /// every invariant holds, each cell (by tag) keeps its targets, its
    /// Delaunay triangles and its force (to rounding: a ring may start at
    /// another triangle, so its sums run in another order), and the
    /// energy is the same to rounding.
    #[test]
    fn a_renumbered_model_has_the_same_cells_and_forces() {
        use rand::seq::SliceRandom;
        let shape = ShapeParams { ka: 1.0, kp: 1.0 };
        let (bx, pts) = random_points(200, 5);
        let mut model = VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap();
        model.set_targets(17, 0.0, 0.0);
        model.set_targets(120, 0.5, 3.0);
        let before = model.clone();
        let mut f0 = vec![Vec2::zeros(); 200];
        model.velocities(None, &mut f0);
        let mut order: Vec<u32> = (0..200).collect();
        order.shuffle(&mut rand::rngs::StdRng::seed_from_u64(9));
        assert!(model.reorder_cells(&order));
        model.sanity_check().unwrap();
        model.check_delaunay_brute_force().unwrap();
        assert_eq!(
            model.rings.to_pairs(),
            model.delaunay.corners_around_points().unwrap()
        );
        let by_tag = |m: &VoronoiModel| {
            let mut t: Vec<[u64; 3]> = triples(&m.delaunay)
                .into_iter()
                .map(|c| {
                    let mut c = c.map(|a| m.tags[a as usize]);
                    c.sort();
                    c
                })
                .collect();
            t.sort();
            t
        };
        assert_eq!(by_tag(&model), by_tag(&before));
        let mut f1 = vec![Vec2::zeros(); 200];
        model.velocities(None, &mut f1);
        for (i, &o) in order.iter().enumerate() {
            let o = o as usize;
            assert_eq!(model.tags[i], before.tags[o]);
            assert_eq!(model.points[i], before.points[o]);
            assert_eq!(model.targets(i), before.targets(o));
            assert!(
                (f1[i] - f0[o]).norm() < 1e-12,
                "cell {i}: {} vs {}",
                f1[i],
                f0[o]
            );
        }
        let (e0, e1) = (before.shape_energy(), model.shape_energy());
        assert!((e0 - e1).abs() < 1e-12 * e0, "{e0} vs {e1}");
    }

    /// After random moves, the repaired triangulation is the one spade
    /// builds from scratch, mostly reached by Lawson's flips.
    #[test]
    fn flip_repair_gives_the_rebuilt_triangulation() {
        let shape = ShapeParams { ka: 1.0, kp: 1.0 };
        let mut rng = rand::rngs::StdRng::seed_from_u64(8);
        for (n, seed) in [(50, 1), (200, 2)] {
            let (bx, pts) = random_points(n, seed);
            let mut model = VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap();
            for _ in 0..20 {
                let d = random_moves(&mut rng, n, 0.01);
                model.displace(&d).unwrap();
                model.maintain_topology();
                let fresh = PeriodicDelaunay::new(bx, &model.points).unwrap();
                assert_eq!(triples(&model.delaunay), triples(&fresh));
                // The rings traced again only around flipped triangles are
                // those of a full rebuild, starting triangles included.
                assert_eq!(
                    model.rings.to_pairs(),
                    model.delaunay.corners_around_points().unwrap()
                );
                model.sanity_check().unwrap();
                model.check_delaunay_brute_force().unwrap();
            }
            // Uncorrelated moves invert a nearly flat triangle of these
            // Poisson points now and then, and then the rebuild rescues;
            // most steps are repaired by flips alone.
            assert!(
                model.rebuilds <= 5,
                "N = {n}: {} rebuilds in 20 steps",
                model.rebuilds
            );
            assert!(model.flips > 10, "N = {n}: only {} flips", model.flips);
        }
    }

    #[test]
    fn local_and_brute_force_delaunay_checks_agree_on_a_fresh_triangulation() {
        let (bx, pts) = random_points(200, 3);
        let model =
            VoronoiModel::new(bx, &pts, ShapeParams { ka: 1.0, kp: 1.0 }, [1.0, 3.8], 0.1).unwrap();
        model.sanity_check().unwrap();
        model.check_delaunay_brute_force().unwrap();
    }

    /// Divisions and removals of a tissue of 300 cells are local edits:
    /// none needs the fresh triangulation (`rebuilds` counts those), and
    /// the model stays the triangulation of its centres.
    #[test]
    fn divisions_and_removals_edit_the_triangulation_locally() {
        let (bx, pts) = random_points(300, 11);
        let shape = ShapeParams { ka: 1.0, kp: 1.0 };
        let mut model = VoronoiModel::new(bx, &pts, shape, [1.0, 3.8], 0.1).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        for event in 0..200u64 {
            let a = rng.random_range(0..model.n_cells());
            if event % 2 == 0 {
                model.divide(a, rng.random(), 1000 + event).unwrap();
            } else {
                model.remove(a).unwrap();
            }
            model.sanity_check().unwrap();
        }
        model.check_delaunay_brute_force().unwrap();
        let fresh = PeriodicDelaunay::new(bx, &model.points).unwrap();
        assert_eq!(triples(&model.delaunay), triples(&fresh));
        assert_eq!(model.rebuilds, 0);
        assert!(model.flips > 200, "{} flips", model.flips);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]
        /// Random sequences of divisions (random cell and axis) and removals
        /// (random cell) keep the triangulation Delaunay (brute force) with
        /// areas summing to the box; the count and the targets follow; a
        /// dying cell (targets 0) is removable once below `a_min` only.
        #[test]
        fn random_insertions_and_removals_keep_it_delaunay(
            seed in 0u64..1000,
            ops in proptest::collection::vec((proptest::bool::ANY, 0usize..100_000, 0.0f64..1.0), 1..40),
        ) {
            let (bx, pts) = random_points(40, seed);
            let mut model =
                VoronoiModel::new(bx, &pts, ShapeParams { ka: 1.0, kp: 1.0 }, [1.0, 3.8], 0.1).unwrap();
            let mut next_tag = 1000;
            for (divide, pick, u) in ops {
                let n = model.n_cells();
                let a = pick % n;
                let targets: f64 = model.targets.a0.iter().sum();
                if divide {
                    model.divide(a, u, next_tag).unwrap();
                    next_tag += 1;
                    proptest::prop_assert_eq!(model.n_cells(), n + 1);
                    proptest::prop_assert_eq!(model.targets(n), model.targets(a));
                    proptest::prop_assert_eq!(*model.cell_tags().last().unwrap(), next_tag - 1);
                } else {
                    let gone = model.targets(a).0;
                    let tag = model.cell_tags()[a];
                    model.remove(a).unwrap();
                    proptest::prop_assert_eq!(model.n_cells(), n - 1);
                    proptest::prop_assert!(!model.cell_tags().contains(&tag));
                    proptest::prop_assert!((model.targets.a0.iter().sum::<f64>() - (targets - gone)).abs() < 1e-9);
                }
                proptest::prop_assert!(model.sanity_check().is_ok(), "{:?}", model.sanity_check());
                proptest::prop_assert!(model.check_delaunay_brute_force().is_ok());
                // The local edit's triangles are a fresh triangulation's,
                // and the rings traced again are those of a full trace.
                let fresh = PeriodicDelaunay::new(bx, &model.points).unwrap();
                proptest::prop_assert_eq!(triples(&model.delaunay), triples(&fresh));
                proptest::prop_assert_eq!(model.rings.to_pairs(), model.delaunay.corners_around_points().unwrap());
                let a = pick % model.n_cells();
                let area = model.cell_area(a);
                proptest::prop_assert_eq!(model.removable(a, area * 1.01), true);
                proptest::prop_assert_eq!(model.removable(a, area * 0.99), false);
            }
        }
    }
}
