//! The trait through which the shared layer drives a tissue model.
//!
//! A model owns its degrees of freedom (vertices for the vertex models, cell
//! centres for Voronoi models) and its topology. The shared layer gives it
//! self-propulsion vectors per cell, asks for deterministic velocities of the
//! degrees of freedom, moves them, and lets the model repair its topology.

use crate::{PeriodicBox, Vec2};
use thiserror::Error;

/// A model's state became invalid; the message names the cell, edge or
/// vertex and the cause.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// An invariant of the mesh or triangulation broke.
    #[error(transparent)]
    Mesh(#[from] crate::vertex_mesh::MeshError),
    /// A degree of freedom was moved to a non-finite position.
    #[error("degree of freedom {index} moved to a non-finite position ({x}, {y})")]
    NonFinite {
        /// Index of the degree of freedom.
        index: usize,
        /// x after the move.
        x: f64,
        /// y after the move.
        y: f64,
    },
}

/// The error for the first degree of freedom whose move in `displacement`
/// is not finite (from `positions`), if any: every model's `displace` checks
/// this before it moves anything.
pub(crate) fn check_finite(positions: &[Vec2], displacement: &[Vec2]) -> Result<(), ModelError> {
    match displacement
        .iter()
        .enumerate()
        .find(|(_, d)| !(d.x.is_finite() && d.y.is_finite()))
    {
        Some((index, d)) => {
            let r = positions[index] + d;
            Err(ModelError::NonFinite {
                index,
                x: r.x,
                y: r.y,
            })
        }
        None => Ok(()),
    }
}

/// Why a cell-cycling operation was not performed; the state is unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum CyclingRefusal {
    /// A vertex-model triangle has no two non-adjacent edges to divide across.
    #[error("the cell is a triangle: it has no two non-adjacent edges")]
    TooFewSides,
    /// The two edges chosen for a division share a vertex.
    #[error("the two division edges are adjacent")]
    AdjacentEdges,
    /// The cells around the edit are not distinct (a tiny periodic box).
    #[error("the cells around the cell are not distinct")]
    DegenerateCells,
    /// The edit would fold (invert or make non-simple) a cell.
    #[error("the edit would fold a cell")]
    WouldFold,
    /// Every edge pair would give a daughter less than
    /// `MIN_DAUGHTER_FRACTION` of the parent's area.
    #[error("every division would cut off a sliver")]
    Sliver,
    /// Only triangles are removed from a vertex mesh.
    #[error("the cell is not a triangle")]
    NotATriangle,
    /// A neighbour of the removed triangle is itself a triangle and would be
    /// left with two sides.
    #[error("a neighbour is a triangle")]
    NeighbourTooSmall,
    /// No edge of a dying vertex-model cell could be flipped to make it a
    /// triangle (each T1 would fold a cell or leave a neighbour with two
    /// sides).
    #[error("no edge of the cell can be flipped to make it a triangle")]
    NoT1,
    /// The triangulation of the new centres could not be built.
    #[error("the new centres could not be triangulated")]
    Triangulation,
}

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
    /// Called after every step (`step` counts from 1); keeps the topology
    /// valid (T1s when due, triangulation repair). Returns whether the
    /// topology is settled now: a vertex model maintains it every `t_T1`
    /// only, and between two passes an edge may be shorter than the
    /// threshold or have passed through zero length (a neighbour exchange
    /// not yet performed), so its full checks are meaningful only on the
    /// steps where this returns `true`.
    fn after_step(&mut self, step: u64) -> bool;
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
    /// Named event counters (for example `t1_count`).
    fn counters(&self) -> Vec<(&'static str, u64)>;
    /// The tissue stress `[sigma_xx, sigma_xy, sigma_yy]`, when the model
    /// defines one (computed only when an observer asks).
    fn stress(&self) -> Option<[f64; 3]>;
    /// Validates every invariant of the state.
    fn sanity_check(&self) -> Result<(), ModelError>;
    /// Cells left self-intersecting by the last topology maintenance (the
    /// vertex models' fold repair could not undo them yet; most are undone
    /// by the motion within a few passes). 0 for models without folds.
    fn unresolved_folds(&self) -> u64 {
        0
    }
    /// The state as arrays, for output.
    fn snapshot(&self) -> Snapshot;
    /// The whole state, for a checkpoint ([`ModelState::into_tissue`]
    /// gives the model back, bit for bit).
    fn state(&self) -> ModelState;

    // Cell cycling (`MODEL_SPEC.md`, "Cell cycling"): the protocol lives in
    // the shared layer, these are the geometry's operations. Cell indices
    // change: a division appends the daughter as the last cell; a removal
    // moves the last cell into the removed one's index (`Vec::swap_remove`),
    // and the caller reorders its per-cell arrays the same way.

    /// Target area and perimeter `(A0_a, P0_a)` of cell `cell`.
    fn targets(&self, cell: usize) -> (f64, f64);
    /// Sets the target area and perimeter of cell `cell`.
    fn set_targets(&mut self, cell: usize, a0: f64, p0: f64);
    /// Divides cell `cell`; the daughter (appended, tag `new_tag`) and the
    /// parent (which keeps its index and tag) both take the parent's
    /// targets. `choice` in `[0, 1)` is the random choice: the edge pair
    /// (vertex models; the next pairs in order are tried when one would
    /// fold a cell) or the axis angle `2 pi choice` (Voronoi models, whose
    /// centres move `separation / 2` either way along it).
    fn divide(
        &mut self,
        cell: usize,
        choice: f64,
        separation: f64,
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

/// The whole state of a model, serialisable, for checkpoints.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub enum ModelState {
    /// A vertex model (AVM, TVM).
    Vertex(crate::vertex_model::VertexModel),
    /// A Voronoi model (SPV).
    Voronoi(crate::voronoi_model::VoronoiModel),
}

impl ModelState {
    /// The model again.
    pub fn into_tissue(self) -> Box<dyn Tissue> {
        match self {
            ModelState::Vertex(m) => Box::new(m),
            ModelState::Voronoi(m) => Box::new(m),
        }
    }
}
