//! The initial state of a run: N centres uniform in the box (drawn per cell
//! index from the counter-based generator, so every model with the same seed
//! starts from the same centres), `model.lloyd_iterations` Lloyd steps (each
//! centre moved to its Voronoi cell's centroid), their periodic Delaunay
//! triangulation, and its dual Voronoi tessellation as the vertex mesh.
//!
//! Why Lloyd steps (default 2): the Voronoi tessellation of Poisson points has
//! many edges far below the T1 threshold and long thin cells at high tension;
//! from it, vertex dynamics at dt = 0.01 can twist a short edge of a cell
//! within the first ten steps, before any relaxation. Two Lloyd steps remove
//! those edges and cells without making the tiling regular.

use crate::dynamics::hilbert::hilbert_order;
use crate::noise::{Purpose, Stream};
use crate::scene::{ModelKind, MotilityRule, Scene, SceneError};
use rand::Rng;
use tissue_models::delaunay::PeriodicDelaunay;
use tissue_models::shape::ShapeParams;
use tissue_models::vertex_mesh::{Motility, VertexMesh};
use tissue_models::vertex_model::{T1Protocol, VertexModel};
use tissue_models::voronoi_model::VoronoiModel;
use tissue_models::{Model, PeriodicBox, Tissue, Vec2};

/// The `N` initial cell centres for `seed`, uniform in the box, listed along
/// a Hilbert curve so that cells close in space are close in memory (the
/// force loops then stay in cache; the order is deterministic).
pub fn initial_centres(seed: u64, n: usize, bx: PeriodicBox) -> Vec<Vec2> {
    let centres: Vec<Vec2> = (0..n as u64)
        .map(|i| {
            let mut s = Stream::new(seed, 0, i, Purpose::InitialCentre);
            Vec2::new(s.random_range(0.0..bx.lx()), s.random_range(0.0..bx.ly()))
        })
        .collect();
    let order = hilbert_order(bx, &centres);
    order.iter().map(|&i| centres[i as usize]).collect()
}

/// The model of `scene` at its initial state, checked. Fails (as a scene
/// error naming `seed` and `model.n_cells`) when the random tissue is not a
/// valid mesh, which can happen for very small N.
pub fn initial_model(scene: &Scene) -> Result<Model, SceneError> {
    let (lx, ly) = scene.box_sides();
    let bx = PeriodicBox::new(lx, ly);
    let m = &scene.model;
    let mut centres = initial_centres(scene.seed, m.n_cells as usize, bx);
    let bad_start = |reason: String| {
        SceneError::Invalid {
        field: "seed",
        value: scene.seed.to_string(),
        allowed: format!(
            "a seed whose random tissue of model.n_cells = {} cells is valid ({reason}); try another seed or more cells",
            m.n_cells
        ),
    }
    };
    let voronoi = |centres: &[Vec2]| {
        let dt = PeriodicDelaunay::new(bx, centres).map_err(|e| bad_start(e.to_string()))?;
        VertexMesh::from_delaunay(&dt).map_err(|e| bad_start(e.to_string()))
    };
    let mut mesh = voronoi(&centres)?;
    // Lloyd iterations: move each centre to its Voronoi cell's centroid.
    for _ in 0..m.lloyd_iterations {
        mesh.centroids(&mut centres);
        mesh = voronoi(&centres)?;
    }
    let model: Model = match m.kind {
        ModelKind::Avm | ModelKind::Tvm => vertex_model(scene, mesh),
        ModelKind::Spv => {
            voronoi_model(scene, bx, &centres, None).map_err(|e| bad_start(e.to_string()))?
        }
    };
    model.sanity_check().map_err(|e| bad_start(e.to_string()))?;
    Ok(model)
}

/// The vertex model of `scene` on `mesh` (uniform targets, the scene's
/// moduli, motility rule and T1 protocol).
pub fn vertex_model(scene: &Scene, mesh: VertexMesh) -> Model {
    let m = &scene.model;
    let motility = match m.motility {
        MotilityRule::Centroid => Motility::Centroid,
        MotilityRule::VertexMean => Motility::VertexMean,
    };
    let t1 = T1Protocol {
        threshold: scene.t1.threshold,
        lambda: scene.t1.lambda,
    };
    let shape = ShapeParams { ka: m.ka, kp: m.kp };
    VertexModel::new(mesh, shape, m.a0, m.s0 * m.a0.sqrt(), motility, t1).into()
}

/// The Voronoi model of `scene` on the centres `centres` in `bx`, its
/// cells tagged `tags` (default `0..N`).
pub fn voronoi_model(
    scene: &Scene,
    bx: PeriodicBox,
    centres: &[Vec2],
    tags: Option<Vec<u64>>,
) -> Result<Model, tissue_models::MeshError> {
    let m = &scene.model;
    let shape = ShapeParams { ka: m.ka, kp: m.kp };
    let model = VoronoiModel::new(
        bx,
        centres,
        shape,
        [m.a0, m.s0 * m.a0.sqrt()],
        scene.division_distance() * m.a0.sqrt(),
    )?;
    match tags {
        Some(t) => model.with_tags(t).map(Into::into),
        None => Ok(model.into()),
    }
}
