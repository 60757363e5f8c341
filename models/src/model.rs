//! The closed set of models: [`Model`] is either the vertex model (AVM,
//! TVM) or the Voronoi model (SPV, thermal Voronoi). It is what the shared
//! layer holds, clones and checkpoints; every operation is the [`Tissue`]
//! trait's, forwarded to the model inside.

use crate::error::{CyclingRefusal, FiniteMoves, ModelError};
use crate::shape::ShapeParams;
use crate::tissue::{Division, LocalMoves, Snapshot, Tissue};
use crate::vertex_model::VertexModel;
use crate::voronoi_model::VoronoiModel;
use crate::{PeriodicBox, Vec2};

/// A tissue model of either geometry.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub enum Model {
    /// A vertex model (AVM, TVM): vertices are the degrees of freedom.
    Vertex(VertexModel),
    /// A Voronoi model (SPV): cell centres are the degrees of freedom.
    Voronoi(VoronoiModel),
}

/// `$body` with `$m` bound to the model inside `$model`, whichever it is.
macro_rules! each {
    ($model:expr, $m:ident => $body:expr) => {
        match $model {
            Model::Vertex($m) => $body,
            Model::Voronoi($m) => $body,
        }
    };
}

impl From<VertexModel> for Model {
    fn from(m: VertexModel) -> Self {
        Model::Vertex(m)
    }
}

impl From<VoronoiModel> for Model {
    fn from(m: VoronoiModel) -> Self {
        Model::Voronoi(m)
    }
}

impl Model {
    /// The model's moves of a few cells at a time, when it has them (the
    /// Voronoi model; the vertex models' cells share vertices, and their
    /// stiff moments are handled by the T1 protocol, not the step).
    pub fn local_moves(&mut self) -> Option<&mut dyn LocalMoves> {
        match self {
            Model::Vertex(_) => None,
            Model::Voronoi(m) => Some(m),
        }
    }
}

impl Tissue for Model {
    fn periodic_box(&self) -> PeriodicBox {
        each!(self, m => m.periodic_box())
    }

    fn n_cells(&self) -> usize {
        each!(self, m => m.n_cells())
    }

    fn cell_tags(&self) -> &[u64] {
        each!(self, m => m.cell_tags())
    }

    fn n_dof(&self) -> usize {
        each!(self, m => m.n_dof())
    }

    fn velocities(&mut self, propulsion: Option<&[Vec2]>, out: &mut [Vec2]) {
        each!(self, m => m.velocities(propulsion, out))
    }

    fn displace(&mut self, displacement: &[Vec2]) -> Result<(), ModelError> {
        each!(self, m => m.displace(displacement))
    }

    fn displace_finite(&mut self, moves: FiniteMoves<'_>) {
        each!(self, m => m.displace_finite(moves))
    }

    fn after_step(&mut self, pass_due: bool) -> bool {
        each!(self, m => m.after_step(pass_due))
    }

    fn maintain_topology(&mut self) {
        each!(self, m => m.maintain_topology())
    }

    fn cell_centres(&self, out: &mut Vec<Vec2>) {
        each!(self, m => m.cell_centres(out))
    }

    fn cell_centre(&self, cell: usize) -> Vec2 {
        each!(self, m => m.cell_centre(cell))
    }

    fn shape_energy(&self) -> f64 {
        each!(self, m => m.shape_energy())
    }

    fn mean_shape_index(&self) -> f64 {
        each!(self, m => m.mean_shape_index())
    }

    fn counters(&self) -> Vec<(crate::Counter, u64)> {
        each!(self, m => m.counters())
    }

    fn stress(&self) -> Option<[f64; 3]> {
        each!(self, m => m.stress())
    }

    fn sanity_check(&self) -> Result<(), ModelError> {
        each!(self, m => m.sanity_check())
    }

    fn structure_check(&self) -> Result<(), ModelError> {
        each!(self, m => m.structure_check())
    }

    fn unresolved_folds(&self) -> u64 {
        each!(self, m => m.unresolved_folds())
    }

    fn untangle(&mut self) -> bool {
        each!(self, m => m.untangle())
    }

    fn reorder_cells(&mut self, order: &[u32]) -> bool {
        each!(self, m => m.reorder_cells(order))
    }

    fn snapshot(&self) -> Snapshot {
        each!(self, m => m.snapshot())
    }

    fn targets(&self, cell: usize) -> (f64, f64) {
        each!(self, m => m.targets(cell))
    }

    fn set_targets(&mut self, cell: usize, a0: f64, p0: f64) {
        each!(self, m => m.set_targets(cell, a0, p0))
    }

    fn moduli(&self) -> ShapeParams {
        each!(self, m => m.moduli())
    }

    fn set_moduli(&mut self, shape: ShapeParams) {
        each!(self, m => m.set_moduli(shape))
    }

    fn divide(
        &mut self,
        cell: usize,
        choice: f64,
        new_tag: u64,
    ) -> Result<Division, CyclingRefusal> {
        each!(self, m => m.divide(cell, choice, new_tag))
    }

    fn maintain_cells(&mut self, cells: &[usize]) {
        each!(self, m => m.maintain_cells(cells))
    }

    fn removable(&self, cell: usize, a_min: f64) -> bool {
        each!(self, m => m.removable(cell, a_min))
    }

    fn remove(&mut self, cell: usize) -> Result<Vec2, CyclingRefusal> {
        each!(self, m => m.remove(cell))
    }
}
