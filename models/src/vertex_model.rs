//! The vertex model as a [`Tissue`]: a [`VertexMesh`] with its shape energy,
//! motility rule and T1 protocol. Both the active (AVM) and the thermal (TVM)
//! vertex models are this type; they differ only in the drive.

use crate::counter::Counter;
use crate::error::{check_finite, CyclingRefusal, FiniteMoves, ModelError};
use crate::pass_clock::{timed, Pass};
use crate::polygon;
use crate::shape::{ShapeParams, Targets};
use crate::tissue::{Division, Snapshot, Tissue};
use crate::vertex_mesh::forces::ForceWorkspace;
use crate::vertex_mesh::t1::T1Stats;
use crate::vertex_mesh::{Motility, VertexMesh};
use crate::{PeriodicBox, Vec2};

/// The T1 protocol: at every topology pass (every `t_T1`, scheduled by the
/// shared layer), every edge shorter than `threshold` is flipped and its
/// new length is `lambda` times the old.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct T1Protocol {
    /// Edge length below which an edge is flipped (`l_c`, default 0.04).
    pub threshold: f64,
    /// Length factor of the flipped edge (`lambda_T1`, default 2).
    pub lambda: f64,
}

/// The smallest share of its parent's area a daughter of a vertex-model
/// division may get. The random edge pair of an irregular cell can cut off
/// a sliver (measured: a daughter of 6% of its parent, which was crushed
/// to an inverted triangle within one step); such a pair is skipped like
/// one that would fold a cell, and the next pair is tried. A regular
/// hexagon's smallest daughter has about a quarter.
pub const MIN_DAUGHTER_FRACTION: f64 = 0.1;

/// A vertex model: mesh, shape energy, motility rule, T1 protocol.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct VertexModel {
    mesh: VertexMesh,
    shape: ShapeParams,
    targets: Targets,
    motility: Motility,
    t1: T1Protocol,
    t1_stats: T1Stats,
    /// T1s that repaired a fold (see [`VertexMesh::fold_repair_pass`]).
    repairs: u64,
    /// Folds the repair could not undo.
    repair_failed: u64,
    /// Of the repairs, those by an exchange placed at the crossing of the
    /// folded cell's edges (the run proper only).
    #[serde(default)]
    crossing_repairs: u64,
    /// Folds left by the last repair pass (see [`Tissue::unresolved_folds`]).
    #[serde(default)]
    unresolved: u64,
    /// T1s that made dying cells triangles for their removal (or gave
    /// their triangular neighbours a fourth side).
    apoptosis_t1s: u64,
    /// Untanglings performed ([`VertexMesh::untangle`]: the last resort
    /// where a run would stop).
    #[serde(default)]
    untangles: u64,
    /// Invalid cells the untanglings made valid.
    #[serde(default)]
    untangled_cells: u64,
    /// Scratch memory, rebuilt on demand (not part of a checkpoint).
    #[serde(skip)]
    workspace: ForceWorkspace,
}

impl VertexModel {
    /// A model on `mesh` with uniform targets `a0`, `p0`. A first T1 pass
    /// runs at once: a random Voronoi start has edges far shorter than the
    /// threshold, which the first move could otherwise push through zero
    /// length before the first scheduled pass.
    pub fn new(
        mesh: VertexMesh,
        shape: ShapeParams,
        a0: f64,
        p0: f64,
        motility: Motility,
        t1: T1Protocol,
    ) -> Self {
        let n = mesh.n_cells();
        let mut mesh = mesh;
        let t1_stats = mesh.t1_pass(t1.threshold, t1.lambda);
        Self {
            mesh,
            shape,
            targets: Targets {
                a0: vec![a0; n],
                p0: vec![p0; n],
            },
            motility,
            t1,
            t1_stats,
            repairs: 0,
            repair_failed: 0,
            crossing_repairs: 0,
            unresolved: 0,
            apoptosis_t1s: 0,
            untangles: 0,
            untangled_cells: 0,
            workspace: ForceWorkspace::default(),
        }
    }

    /// The mesh.
    pub fn mesh(&self) -> &VertexMesh {
        &self.mesh
    }

    /// T1 counts so far.
    pub fn t1_stats(&self) -> T1Stats {
        self.t1_stats
    }

    /// The T1 pass and the fold repair passes; `in_run`: the scheduled
    /// passes of the run proper, whose fold repair must leave the cells it
    /// touches valid ([`VertexMesh::fold_repair_pass`]); relaxation and the
    /// settling of a run's last state take relaxation's repair.
    fn topology_pass(&mut self, in_run: bool) {
        let (threshold, lambda) = (self.t1.threshold, self.t1.lambda);
        self.t1_stats += timed(Pass::T1, || self.mesh.t1_pass(threshold, lambda));
        // A fold can need two exchanges (two vertices of a collapsing wedge
        // crossed): passes go on while they repair something, four at most.
        timed(Pass::FoldRepair, || {
            // Each pass leaves the candidates of the state it leaves.
            let mut candidates = Vec::new();
            for _ in 0..4 {
                let a0 = in_run.then_some(self.targets.a0.as_slice());
                let pass = self.mesh.fold_repair_pass(lambda, a0, &mut candidates);
                self.repairs += pass.repaired;
                self.crossing_repairs += pass.at_crossing;
                self.unresolved = pass.failed;
                if pass.repaired == 0 {
                    self.repair_failed += pass.failed;
                    break;
                }
            }
        });
    }
}

impl Tissue for VertexModel {
    fn periodic_box(&self) -> PeriodicBox {
        self.mesh.periodic_box()
    }

    fn n_cells(&self) -> usize {
        self.mesh.n_cells()
    }

    fn cell_tags(&self) -> &[u64] {
        self.mesh.cell_tags()
    }

    fn n_dof(&self) -> usize {
        self.mesh.n_vertices()
    }

    fn velocities(&mut self, propulsion: Option<&[Vec2]>, out: &mut [Vec2]) {
        let prop = propulsion.map(|p| (p, self.motility));
        self.mesh
            .velocities(self.shape, &self.targets, prop, &mut self.workspace, out);
    }

    fn displace(&mut self, displacement: &[Vec2]) -> Result<(), ModelError> {
        check_finite(self.mesh.positions(), displacement)?;
        self.mesh.displace(displacement);
        Ok(())
    }

    fn displace_finite(&mut self, moves: FiniteMoves<'_>) {
        self.mesh.displace(moves.as_slice());
    }

    fn after_step(&mut self, pass_due: bool) -> bool {
        if pass_due {
            self.topology_pass(true);
        }
        pass_due
    }

    fn maintain_topology(&mut self) {
        self.topology_pass(false);
    }

    fn unresolved_folds(&self) -> u64 {
        self.unresolved
    }

    fn untangle(&mut self) -> bool {
        match self.mesh.untangle() {
            Ok(done) => {
                self.untangles += u64::from(done.cells > 0);
                self.untangled_cells += done.cells;
                // Valid now: no fold is left.
                self.unresolved = 0;
                true
            }
            Err(_) => false,
        }
    }

    fn reorder_cells(&mut self, order: &[u32]) -> bool {
        self.mesh.reorder_cells(order);
        self.targets.reorder(order);
        true
    }

    fn cell_centres(&self, out: &mut Vec<Vec2>) {
        self.mesh.centroids(out);
    }

    fn cell_centre(&self, cell: usize) -> Vec2 {
        self.mesh.centroid(cell)
    }

    fn shape_energy(&self) -> f64 {
        self.mesh.shape_energy(self.shape, &self.targets)
    }

    fn mean_shape_index(&self) -> f64 {
        let ap = self.mesh.areas_perimeters();
        ap.iter().map(|&(a, p)| p / a.sqrt()).sum::<f64>() / ap.len() as f64
    }

    fn counters(&self) -> Vec<(Counter, u64)> {
        vec![
            (Counter::T1Count, self.t1_stats.performed),
            (Counter::T1Refused, self.t1_stats.refused),
            (Counter::T1Deferred, self.t1_stats.deferred),
            (Counter::T1WouldFold, self.t1_stats.would_fold),
            (Counter::T1Repairs, self.repairs),
            (Counter::T1RepairFailed, self.repair_failed),
            (Counter::T1CrossingRepairs, self.crossing_repairs),
            (Counter::T1Apoptosis, self.apoptosis_t1s),
            (Counter::Untangles, self.untangles),
            (Counter::UntangledCells, self.untangled_cells),
        ]
    }

    fn stress(&self) -> Option<[f64; 3]> {
        Some(self.mesh.stress(self.shape, &self.targets))
    }

    fn sanity_check(&self) -> Result<(), ModelError> {
        Ok(self.mesh.sanity_check()?)
    }

    fn structure_check(&self) -> Result<(), ModelError> {
        self.mesh.check_topology()?;
        Ok(self.mesh.check_in_box()?)
    }

    fn snapshot(&self) -> Snapshot {
        let (cell_offsets, cell_vertices) = self.mesh.compressed_cells();
        let mut centres = Vec::new();
        self.mesh.centroids(&mut centres);
        Snapshot {
            vertices: self.mesh.positions().to_vec(),
            cell_offsets,
            cell_vertices,
            centres,
            tags: self.mesh.cell_tags().to_vec(),
        }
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
        let pairs = self.mesh.division_pairs(cell);
        if pairs.is_empty() {
            return Err(CyclingRefusal::TooFewSides);
        }
        let bx = self.mesh.periodic_box();
        let centre = self.mesh.centroid(cell);
        let start = ((choice * pairs.len() as f64) as usize).min(pairs.len() - 1);
        let mut sliver = false;
        for retries in 0..pairs.len() {
            let (k, l) = pairs[(start + retries) % pairs.len()];
            match self
                .mesh
                .divide_cell(cell, k, l, new_tag, MIN_DAUGHTER_FRACTION)
            {
                Ok(split) => {
                    self.targets.push_copy_of(cell);
                    let [p, q] = split.midpoints;
                    return Ok(Division {
                        centre,
                        axis: bx.delta(p, q).normalize(),
                        retries: retries as u32,
                    });
                }
                Err(CyclingRefusal::WouldFold) => continue,
                Err(CyclingRefusal::Sliver) => sliver = true,
                Err(e) => return Err(e),
            }
        }
        Err(if sliver {
            CyclingRefusal::Sliver
        } else {
            CyclingRefusal::WouldFold
        })
    }

    fn maintain_cells(&mut self, cells: &[usize]) {
        self.t1_stats += self
            .mesh
            .t1_pass_cells(cells, self.t1.threshold, self.t1.lambda);
    }

    fn removable(&self, cell: usize, a_min: f64) -> bool {
        let mut poly = Vec::new();
        self.mesh.cell_polygon(cell, &mut poly);
        polygon::area(&poly) < a_min
    }

    /// A dying cell collapses faster than the T1 schedule can reduce it
    /// (measured: a quadrilateral went from area 0.01 to inverted between
    /// two passes, all its edges above the threshold at the first), so the
    /// T1s that make it a triangle are done here, shortest edge first, and
    /// counted as `t1_apoptosis`.
    fn remove(&mut self, cell: usize) -> Result<Vec2, CyclingRefusal> {
        let saved = self.mesh.clone();
        let mut flips = 0;
        while self.mesh.cell(cell).len() > 3 {
            let c = self.mesh.cell(cell).to_vec();
            let mut edges: Vec<(usize, usize)> = (0..c.len())
                .map(|k| (c[k] as usize, c[(k + 1) % c.len()] as usize))
                .collect();
            edges.sort_by(|&(a, b), &(x, y)| {
                self.mesh
                    .edge_length(a, b)
                    .total_cmp(&self.mesh.edge_length(x, y))
            });
            if !edges
                .into_iter()
                .any(|(i, j)| self.mesh.flip(i, j, self.t1.lambda).is_ok())
            {
                self.mesh = saved;
                return Err(CyclingRefusal::NoT1);
            }
            flips += 1;
        }
        let mut removed = self.mesh.remove_triangle(cell);
        if removed == Err(CyclingRefusal::NeighbourTooSmall)
            && self.mesh.grow_triangular_neighbours(cell, self.t1.lambda)
        {
            // The merge would have left a triangular neighbour two sides.
            flips += 1;
            removed = self.mesh.remove_triangle(cell);
        }
        let centre = match removed {
            Ok(c) => c,
            Err(e) => {
                self.mesh = saved;
                return Err(e);
            }
        };
        self.apoptosis_t1s += flips;
        self.targets.swap_remove(cell);
        Ok(centre)
    }
}
