//! The snapshot of a run: `plots/tissue.png` and `.svg`, the last state
//! coloured by shape index with the scene's s0 marked. Drawn from the files
//! the run left (`final/` or `last_valid/`, `events.csv`), so a snapshot of
//! a run is the same whether the run just ended or is redrawn later.

use crate::io::colours::shape_fills;
use crate::io::frames::{last_frame, RunMarks, TissueFrame};
use crate::io::picture::{Picture, BOX_PIXELS};
use crate::io::plot::write_pictures;
use crate::scene::Scene;
use anyhow::{Context, Result};
use std::path::Path;

/// The title line of a picture of `scene` at `frame`: model, N, s0, the
/// drive (v0 or T), cycling rate and time.
pub fn title(scene: &Scene, frame: &TissueFrame) -> String {
    let m = &scene.model;
    let drive = if m.kind.is_active() {
        format!("v\u{2080} = {}", m.v0)
    } else {
        format!("T = {}", m.temperature)
    };
    let cycling = scene.cycling.as_ref().map_or(String::new(), |c| {
        format!("  \u{3c4}\u{3b4} = {}", c.tau_delta)
    });
    format!(
        "{}  N = {}  s\u{2080} = {}  {drive}{cycling}  t = {}",
        m.kind.name().to_uppercase(),
        frame.cells.len(),
        m.s0,
        frame.time
    )
}

/// The snapshot picture of `frame`: fills by shape index, tracers and
/// dying cells marked, no events.
pub fn snapshot_picture<'a>(scene: &Scene, frame: &'a TissueFrame) -> Picture<'a> {
    let (fills, legend) = shape_fills(frame, scene.model.s0);
    Picture {
        frame,
        title: title(scene, frame),
        fills,
        legend,
        events: Vec::new(),
        arrows: Vec::new(),
        box_pixels: BOX_PIXELS,
    }
}

/// The last frame of the run `scene` ran in `run_dir` (None when it left
/// no state: a failed run without a checked state).
pub fn run_last_frame(run_dir: &Path, scene: &Scene) -> Result<Option<TissueFrame>> {
    last_frame(run_dir, scene, &RunMarks::of_run(scene, run_dir)?)
}

/// Writes `run_dir/plots/tissue.png` and `.svg` (nothing when the run left
/// no state).
pub fn write_snapshot(run_dir: &Path, scene: &Scene) -> Result<()> {
    let Some(frame) = run_last_frame(run_dir, scene)? else {
        return Ok(());
    };
    let plots = run_dir.join("plots");
    std::fs::create_dir_all(&plots)
        .with_context(|| format!("cannot create {}", plots.display()))?;
    write_pictures(&plots.join("tissue"), &[snapshot_picture(scene, &frame)])
        .context("cannot draw the snapshot plots/tissue.png")
}
