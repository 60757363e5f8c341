//! A run that starts from another run's saved state (`run.initial`): the
//! cells of its `final/` (vertices and corner lists, or centres), their
//! tags and polarities, checked against the new scene, with the new
//! scene's parameters (targets, moduli, drive).

use crate::dynamics::setup::{vertex_model, voronoi_model};
use crate::io::frames::read_state;
use crate::scene::{Scene, SceneError};
use std::path::Path;
use tissue_models::vertex_mesh::VertexMesh;
use tissue_models::{Model, PeriodicBox, Tissue};

/// The model of the state in `dir/final/` and its polarity angles (when
/// the saved run had polarities), for a run of `scene`. Refused, naming
/// `run.initial` and what does not fit: no complete run there, another
/// model family (vertex or Voronoi), cell count or box, a cycled state
/// (tags other than 0..N-1) for a scene with `[cycling]`, an invalid mesh.
pub fn saved_state(scene: &Scene, dir: &str) -> Result<(Model, Option<Vec<f64>>), SceneError> {
    let refuse = |allowed: String| SceneError::Invalid {
        field: "run.initial",
        value: format!("{dir:?}"),
        allowed,
    };
    let run = Path::new(dir);
    let saved = Scene::from_file(&run.join("scene.toml"), &[])
        .map_err(|e| refuse(format!("a run directory (its scene.toml: {e})")))?;
    let family = |vertex: bool| if vertex { "vertex" } else { "Voronoi" };
    let vertex = scene.model.kind.is_vertex();
    if saved.model.kind.is_vertex() != vertex {
        return Err(refuse(format!(
            "the state of a {} model, as this scene's model.kind = \"{}\" is (it holds a {} run's)",
            family(vertex),
            scene.model.kind.name(),
            saved.model.kind.name()
        )));
    }
    let (snap, box_sides, polarity) = read_state(&run.join("final")).map_err(|e| {
        refuse(format!(
            "a run directory with a final/ state (a complete run): {e:#}"
        ))
    })?;
    if scene.cycling.is_some() {
        let mut tags = snap.tags.clone();
        tags.sort_unstable();
        if tags.iter().enumerate().any(|(i, &t)| t != i as u64) {
            return Err(refuse(
                "a state whose cells are tagged 0 to N-1 for a scene with [cycling] (its tracers \
                 are drawn from those tags); this one comes from a cycling run"
                    .into(),
            ));
        }
    }
    let n = scene.model.n_cells as usize;
    if snap.tags.len() != n {
        return Err(refuse(format!(
            "a state of model.n_cells = {n} cells (it holds {})",
            snap.tags.len()
        )));
    }
    let (lx, ly) = scene.box_sides();
    let off = |a: f64, b: f64| (a - b).abs() > 1e-9 * b;
    if off(box_sides[0], lx) || off(box_sides[1], ly) {
        return Err(refuse(format!(
            "a state in this scene's box {lx} x {ly} (it holds {} x {}: another model.aspect)",
            box_sides[0], box_sides[1]
        )));
    }
    let bx = PeriodicBox::try_new(box_sides[0], box_sides[1]).map_err(|e| refuse(e.to_string()))?;
    let bad = |e: String| refuse(format!("a valid state: {e}"));
    let model = if vertex {
        let cells = (0..n)
            .map(|a| {
                let (lo, hi) = (snap.cell_offsets.get(a), snap.cell_offsets.get(a + 1));
                lo.zip(hi)
                    .and_then(|(&lo, &hi)| snap.cell_vertices.get(lo as usize..hi as usize))
                    .ok_or_else(|| bad(format!("cell {a}'s corners lie outside cell_vertices.npy")))
            })
            .collect::<Result<Vec<&[u64]>, _>>()?;
        let mesh = VertexMesh::from_polygons(bx, snap.vertices.clone(), &cells, snap.tags.clone())
            .map_err(|e| bad(e.to_string()))?;
        vertex_model(scene, mesh)
    } else {
        voronoi_model(scene, bx, &snap.centres, Some(snap.tags.clone()))
            .map_err(|e| bad(e.to_string()))?
    };
    model.sanity_check().map_err(|e| bad(e.to_string()))?;
    if polarity.as_ref().is_some_and(|p| p.len() != n) {
        return Err(bad("polarity.npy does not hold one angle per cell".into()));
    }
    Ok((model, polarity))
}
