//! Physics of one tissue state, independent of how it is driven or observed.
//!
//! Layers, bottom up (a module imports only those above it in this list;
//! none imports back, and this crate never depends on the shared layer, the
//! `tissue` crate):
//!
//! * [`par`]: parallel searches for the first index that satisfies a test
//!   and element-wise updates, returning what a serial loop would, and a
//!   view of a caller's 2-vectors for writes by index from several tasks
//!   (one of the crate's two `unsafe` blocks, a slice cast with its layout
//!   checked at compile time; imports nothing of this crate but `Vec2`).
//! * [`lanes`]: four `f64` lanes and the instruction set chosen at run
//!   time to run them (the other `unsafe` call, into a kernel
//!   compiled with AVX2 once the CPU said it has it; imports nothing of
//!   this crate).
//! * [`pass_clock`]: the wall-clock time of each pass of the step, behind
//!   the cargo feature `pass-clock` (imports nothing of this crate).
//! * [`order`]: renumberings of per-item arrays by a permutation (imports
//!   nothing of this crate).
//! * [`periodic_box`]: the periodic simulation box and minimum-image vectors.
//! * [`polygon`]: area, perimeter and centroid of a polygon with their
//!   analytic gradients.
//! * [`shape`]: the shape-energy moduli and per-cell targets every model
//!   shares.
//! * [`error`]: what can go wrong, as matchable types (broken invariants,
//!   non-finite moves, refused cycling edits).
//! * [`delaunay`]: the periodic Delaunay triangulation of cell centres
//!   (spade with ghost images), its dual Voronoi adjacency, and its upkeep
//!   under motion (in-circle test, flips).
//! * [`vertex_mesh`]: the vertex-model mesh: topology with stable cell tags,
//!   cell-list editing primitives, shape forces, centroid motility, T1
//!   transitions and fold repair, division and removal, stress, and a
//!   `sanity_check` of every invariant.
//! * [`tissue`]: the trait of the operations every model has.
//! * [`vertex_model`], [`voronoi_model`]: the two geometries as [`Tissue`]s.
//! * [`model`]: the closed set of models, [`Model`], which the shared layer
//!   holds, clones and checkpoints.
//!
//! Design notes. Topology is stored without geometry (as spade does): `u32`
//! handles into structure-of-arrays storage, positions beside them; the
//! only topology edits of the vertex mesh are T1 flips, divisions and
//! removals, each of which either keeps every invariant of `sanity_check`
//! or is refused with the mesh unchanged. The force pass computes per-cell
//! geometry first and gathers the three cells' contributions per vertex
//! (race-free, as cellGPU does), in parallel chunks whose results do not
//! depend on the thread count. Every parallel pass has one writer per
//! element and sums in a fixed order; scans that start topology edits (T1,
//! fold repair, Delaunay flips) search in parallel and edit serially, in
//! the serial scan's order, so results are bit-identical for any number of
//! threads.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod counter;
pub mod delaunay;
pub mod error;
pub mod lanes;
pub mod model;
pub mod order;
pub mod par;
pub mod pass_clock;
pub mod periodic_box;
pub mod polygon;
pub mod shape;
pub mod tissue;
pub mod vertex_mesh;
pub mod vertex_model;
pub mod voronoi_model;

/// A 2D vector of `f64` (positions, displacements, forces).
pub type Vec2 = nalgebra::Vector2<f64>;

pub use counter::Counter;
pub use error::{CyclingRefusal, FiniteMoves, MeshError, ModelError};
pub use model::Model;
pub use periodic_box::PeriodicBox;
pub use shape::ShapeParams;
pub use tissue::{Division, LocalMoves, Snapshot, Tissue};
