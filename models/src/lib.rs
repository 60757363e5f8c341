//! Physics of one tissue state, independent of how it is driven or observed.
//!
//! * [`periodic_box`]: the periodic simulation box and minimum-image vectors.
//! * [`polygon`]: area, perimeter and centroid of a polygon with their analytic
//!   gradients (the formulas of `MODEL_SPEC.md`).
//! * [`delaunay`]: the periodic Delaunay triangulation of cell centres (spade with
//!   ghost images) and its dual Voronoi tessellation.
//! * [`vertex_mesh`]: the vertex-model mesh: topology with stable cell tags,
//!   shape forces, centroid motility, T1 transitions and a `sanity_check`.
//! * [`tissue`]: the trait through which the shared layer drives a model.
//!
//! This crate never depends on the shared layer (the `tissue` crate).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod delaunay;
pub mod periodic_box;
pub mod polygon;
pub mod tissue;
pub mod vertex_mesh;
pub mod vertex_model;
pub mod voronoi_model;

/// A 2D vector of `f64` (positions, displacements, forces).
pub type Vec2 = nalgebra::Vector2<f64>;

pub use periodic_box::PeriodicBox;
pub use tissue::{CyclingRefusal, Division, ModelError, Tissue};
