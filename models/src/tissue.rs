//! The trait through which the shared layer drives a tissue model.
//!
//! A model owns its degrees of freedom (vertices for the vertex models, cell
//! centres for Voronoi models) and its topology. The shared layer gives it
//! self-propulsion vectors per cell, asks for deterministic velocities of the
//! degrees of freedom, moves them, and lets the model repair its topology.

use crate::counter::Counter;
use crate::error::{CyclingRefusal, FiniteMoves, ModelError};
use crate::shape::ShapeParams;
use crate::{PeriodicBox, Vec2};

/// What one division did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Division {
    /// The parent's centre (centroid or generator), wrapped.
    pub centre: Vec2,
    /// Unit vector along the division line: the new boundary between the
    /// daughters (vertex models: through the two edge midpoints; Voronoi
    /// models: perpendicular to the displacement of the two centres).
    pub axis: Vec2,
    /// Edge pairs (vertex models) tried and refused before this one.
    pub retries: u32,
}

/// Arrays describing one state, for writing out (compressed-row polygons).
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    /// Polygon corner positions (vertices, or Voronoi vertices), wrapped.
    pub vertices: Vec<Vec2>,
    /// `cell_offsets[a]..cell_offsets[a+1]` indexes `cell_vertices` for cell `a`.
    pub cell_offsets: Vec<u64>,
    /// Concatenated counter-clockwise corner indices of all cells.
    pub cell_vertices: Vec<u64>,
    /// Cell centres (centroids or Voronoi generators), wrapped.
    pub centres: Vec<Vec2>,
    /// Stable cell tags.
    pub tags: Vec<u64>,
}

/// A tissue model as the shared layer sees it.
pub trait Tissue: Send {
    /// The periodic box.
    fn periodic_box(&self) -> PeriodicBox;
    /// Number of cells.
    fn n_cells(&self) -> usize;
    /// Stable tags of the cells, in the model's cell order.
    fn cell_tags(&self) -> &[u64];
    /// Number of degrees of freedom (2D points).
    fn n_dof(&self) -> usize;
    /// Velocity of every degree of freedom (friction 1): shape forces plus,
    /// when given, each cell's self-propulsion vector `v0 n_a` (cell order).
    fn velocities(&mut self, propulsion: Option<&[Vec2]>, out: &mut [Vec2]);
    /// Moves every degree of freedom; fails if a position is not finite.
    fn displace(&mut self, displacement: &[Vec2]) -> Result<(), ModelError>;
    /// [`Tissue::displace`] by moves already found finite: the same move,
    /// without the scan.
    fn displace_finite(&mut self, moves: FiniteMoves<'_>);
    /// Called after every step; `pass_due` says whether the scheduled
    /// topology pass (the vertex models' T1 pass every `t_T1`, a trigger of
    /// the shared layer) falls on this step. Returns whether the topology
    /// is settled now: between two passes of a vertex model an edge may be
    /// shorter than the threshold or have passed through zero length (a
    /// neighbour exchange not yet performed), so its full checks are
    /// meaningful only on the steps where this returns `true`. A Voronoi
    /// model repairs its triangulation at every move and is always settled.
    fn after_step(&mut self, pass_due: bool) -> bool;
    /// Topology maintenance now, whatever the schedule (relaxation runs it
    /// every step).
    fn maintain_topology(&mut self);
    /// Cell centres, wrapped into the box, in cell order.
    fn cell_centres(&self, out: &mut Vec<Vec2>);
    /// The centre of cell `cell` alone, wrapped.
    fn cell_centre(&self, cell: usize) -> Vec2;
    /// The shape energy `sum_a kA (A_a - A0_a)^2 + kP (P_a - P0_a)^2`.
    fn shape_energy(&self) -> f64;
    /// Mean over cells of `P_a / sqrt(A_a)`.
    fn mean_shape_index(&self) -> f64;
    /// The model's event counters, each with its count so far.
    fn counters(&self) -> Vec<(Counter, u64)>;
    /// The tissue stress `[sigma_xx, sigma_xy, sigma_yy]`, when the model
    /// defines one (computed only when an observer asks).
    fn stress(&self) -> Option<[f64; 3]>;
    /// Validates every invariant of the state.
    fn sanity_check(&self) -> Result<(), ModelError>;
    /// Validates the invariants that hold after every step, settled or not
    /// (see [`Tissue::after_step`]): what a state read back from between
    /// two topology passes, or with a fold open, is checked against. The
    /// vertex models check their topology and that every vertex lies in
    /// the box; a model that is always settled runs its full check.
    fn structure_check(&self) -> Result<(), ModelError> {
        self.sanity_check()
    }
    /// Cells left self-intersecting by the last topology maintenance (the
    /// vertex models' fold repair could not undo them yet; most are undone
    /// by the motion within a few passes). 0 for models without folds.
    fn unresolved_folds(&self) -> u64 {
        0
    }
    /// The last resort for an invalid state, called only where a run would
    /// otherwise stop (a fold older than `run.fold_grace`, a failed check):
    /// the vertex models re-place the vertices around every invalid cell
    /// (`VertexMesh::untangle`), counted. Returns whether every invariant
    /// of [`Tissue::sanity_check`] holds now; when not, the state is
    /// unchanged. Models whose states cannot tangle: `false`.
    fn untangle(&mut self) -> bool {
        false
    }
    /// The state as arrays, for output.
    fn snapshot(&self) -> Snapshot;
    /// Renumbers the cells: new cell `i` is old cell `order[i]` (`order` a
    /// permutation of `0..n_cells`); the model's other arrays follow in an
    /// order derived from it (the vertex models' vertices by first
    /// appearance along the cells, the Voronoi model's triangles by their
    /// smallest corner), so that cells listed along a space-filling curve
    /// keep what a step touches compact in memory as they move (the shared
    /// layer's `run.sort_every`). Positions, tags, targets and topology are
    /// unchanged, only indices move; the caller renumbers its per-cell
    /// arrays the same way. Returns `false`, nothing changed, when the
    /// model cannot (the Voronoi model's rings cannot be traced in a
    /// broken triangulation).
    fn reorder_cells(&mut self, order: &[u32]) -> bool;

    // Cell cycling: the protocol lives in
    // the shared layer, these are the geometry's operations. Cell indices
    // change: a division appends the daughter as the last cell; a removal
    // moves the last cell into the removed one's index (`Vec::swap_remove`),
    // and the caller reorders its per-cell arrays the same way.

    /// Target area and perimeter `(A0_a, P0_a)` of cell `cell`.
    fn targets(&self, cell: usize) -> (f64, f64);
    /// Sets the target area and perimeter of cell `cell`.
    fn set_targets(&mut self, cell: usize, a0: f64, p0: f64);
    /// The moduli `kA`, `kP` shared by every cell.
    fn moduli(&self) -> ShapeParams;
    /// Sets the moduli `kA`, `kP` of every cell (a change of the scene's
    /// `model.ka` or `model.kp` between two steps; nothing is cached
    /// across steps that depends on them).
    fn set_moduli(&mut self, shape: ShapeParams);
    /// Divides cell `cell`; the daughter (appended, tag `new_tag`) and the
    /// parent (which keeps its index and tag) both take the parent's
    /// targets. `choice` in `[0, 1)` is the random choice: the edge pair
    /// (vertex models; the next pairs in order are tried when one would
    /// fold a cell) or the axis angle `2 pi choice` (Voronoi models, whose
    /// centres move half their division distance either way along it).
    fn divide(
        &mut self,
        cell: usize,
        choice: f64,
        new_tag: u64,
    ) -> Result<Division, CyclingRefusal>;
    /// Topology maintenance of the cells `cells` alone, called every step
    /// for the dying cells (vertex models: T1s on their short edges, which
    /// shrink too fast for the T1 schedule; Voronoi models: nothing, their
    /// topology follows every move).
    fn maintain_cells(&mut self, cells: &[usize]);
    /// Whether the dying cell `cell` is ready to be removed: its area is
    /// below `a_min`.
    fn removable(&self, cell: usize, a_min: f64) -> bool;
    /// Removes cell `cell` and returns its centre; the last cell takes
    /// index `cell`. A vertex model first makes the cell a triangle by T1s
    /// on its shortest edges, then merges its three vertices.
    fn remove(&mut self, cell: usize) -> Result<Vec2, CyclingRefusal>;
}

/// Moves of a few cells at a time, for a model whose step can be cut
/// where only a few cells are stiff (the SPV's dying cells): the shared
/// layer moves the rest of the tissue once and these cells in short moves.
/// Everything here touches only the cells named and what is around them.
pub trait LocalMoves: Tissue {
    /// The blocks of the cells `fast` into `out`: each fast cell with its
    /// neighbours (the cells sharing an edge with it), joined where they
    /// meet, so that the blocks share no cell; each sorted and distinct,
    /// in the order of their first fast cell.
    fn blocks(&mut self, fast: &[usize], out: &mut Vec<Vec<usize>>);
    /// The velocities of `cells` (sorted, distinct) into their entries of
    /// `out` (indexed by cell; the others untouched), equal bit for bit to
    /// those of [`Tissue::velocities`] in the same state.
    fn velocities_of(&mut self, cells: &[usize], propulsion: Option<&[Vec2]>, out: &mut [Vec2]);
    /// Moves `cells` (sorted, distinct) by their entries of `displacement`
    /// (indexed by cell), the others not, and restores the topology's
    /// invariants; `Ok(false)`, nothing moved, when the move would turn a
    /// triangle over and `may_rebuild` is false (a shorter move needs only
    /// flips: a rebuild costs a whole triangulation). Fails if a position
    /// is not finite.
    fn displace_cells(
        &mut self,
        cells: &[usize],
        displacement: &[Vec2],
        may_rebuild: bool,
    ) -> Result<bool, ModelError>;
}
