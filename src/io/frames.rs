//! Tissue frames for pictures and exports: every cell as one whole polygon
//! (its corners unwrapped around its centre, so a cell across the box edge
//! is not torn), with the marks a picture shows (tracer, dying, polarity).
//!
//! A frame is built from a [`Snapshot`] (the model's arrays, as written to
//! `final/`, `last_valid/` and the trajectory) plus the run's [`RunMarks`]:
//! the tracer tags (fixed at the start, drawn from the scene's seed) and the
//! event log, from which "dying at time t" follows (an `apoptosis` row at or
//! before t and no `removal` of the same tag at or before t).

use crate::io::run_dir::{read_npy, unflatten};
use crate::io::trajectory::{chunk_dirs, read_chunk_shapes, ShapeFrame};
use crate::scene::Scene;
use crate::tracers::tracer_tags;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tissue_models::{polygon, PeriodicBox, Snapshot, Vec2};

/// One cell of a frame.
#[derive(Clone, Debug)]
pub struct CellShape {
    /// Stable tag.
    pub tag: u64,
    /// Centre (centroid or Voronoi generator), wrapped into the box.
    pub centre: Vec2,
    /// Corners, counter-clockwise, in one unwrapped frame near `centre`
    /// (consecutive corners are minimum images of each other).
    pub corners: Vec<Vec2>,
    /// Index of each corner in the frame's vertex block (the mesh vertex;
    /// for the SPV the Voronoi vertex).
    pub corner_ids: Vec<u64>,
    /// A tracer (never divides or dies).
    pub tracer: bool,
    /// Started dying and not yet removed.
    pub dying: bool,
    /// Polarity angle (active models only), radians.
    pub polarity: Option<f64>,
}

impl CellShape {
    /// Area (positive for a counter-clockwise cell).
    pub fn area(&self) -> f64 {
        polygon::area(&self.corners)
    }

    /// Perimeter.
    pub fn perimeter(&self) -> f64 {
        polygon::perimeter(&self.corners)
    }

    /// Shape index p = P / sqrt(A) (NaN for a cell of non-positive area).
    pub fn shape_index(&self) -> f64 {
        let a = self.area();
        if a > 0.0 {
            self.perimeter() / a.sqrt()
        } else {
            f64::NAN
        }
    }

    /// Centroid of the unwrapped polygon (may lie outside the box).
    pub fn centroid(&self) -> Vec2 {
        polygon::centroid(&self.corners)
    }
}

/// One frame: time, box and cells.
#[derive(Clone, Debug)]
pub struct TissueFrame {
    /// Time of the frame.
    pub time: f64,
    /// Box sides `[lx, ly]`.
    pub box_sides: [f64; 2],
    /// Cells, in the model's order.
    pub cells: Vec<CellShape>,
}

impl TissueFrame {
    /// The frame of `snap` at `time`, marked by `marks`; `polarity` is one
    /// angle per cell when given. Errors when the arrays do not fit together
    /// (a damaged file), never panics.
    pub fn new(
        time: f64,
        box_sides: [f64; 2],
        snap: &Snapshot,
        polarity: Option<&[f64]>,
        marks: &RunMarks,
    ) -> Result<Self> {
        let n = snap.tags.len();
        if snap.centres.len() != n
            || snap.cell_offsets.len() != n + 1
            || polarity.is_some_and(|p| p.len() != n)
        {
            bail!(
                "frame at t = {time}: tags.npy, centres.npy, cell_offsets.npy and polarity.npy \
                 do not hold one entry per cell"
            );
        }
        let bx = PeriodicBox::try_new(box_sides[0], box_sides[1])
            .map_err(|e| anyhow::anyhow!("frame at t = {time}: {e}"))?;
        let dying = marks.dying_at(time);
        let mut cells = Vec::with_capacity(n);
        for a in 0..n {
            let (lo, hi) = (
                snap.cell_offsets[a] as usize,
                snap.cell_offsets[a + 1] as usize,
            );
            let ids = snap
                .cell_vertices
                .get(lo..hi)
                .filter(|ids| ids.len() >= 3)
                .with_context(|| {
                    format!(
                        "frame at t = {time}: cell {a}'s corners in cell_offsets.npy are fewer \
                         than 3 or outside cell_vertices.npy"
                    )
                })?;
            let centre = snap.centres[a];
            let mut corners = Vec::with_capacity(ids.len());
            for &v in ids {
                let p = *snap.vertices.get(v as usize).with_context(|| {
                    format!(
                        "frame at t = {time}: cell_vertices.npy names corner {v} of cell {a}, \
                         which vertices.npy (in a trajectory: the frame's block of it, by \
                         frame_vertices.npy) does not hold"
                    )
                })?;
                let q = match corners.last() {
                    None => centre + bx.delta(centre, p),
                    Some(&prev) => prev + bx.delta(prev, p),
                };
                corners.push(q);
            }
            let tag = snap.tags[a];
            cells.push(CellShape {
                tag,
                centre,
                corners,
                corner_ids: ids.to_vec(),
                tracer: marks.tracers.binary_search(&tag).is_ok(),
                dying: dying.binary_search(&tag).is_ok(),
                polarity: polarity.map(|p| p[a]),
            });
        }
        Ok(Self {
            time,
            box_sides,
            cells,
        })
    }

    /// Sum of the cell areas (the box area for a valid tissue).
    pub fn total_area(&self) -> f64 {
        self.cells.iter().map(CellShape::area).sum()
    }
}

/// One row of `events.csv` as a picture uses it.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkedEvent {
    /// Time it was applied.
    pub time: f64,
    /// `apoptosis`, `division` or `removal` (the skipped kinds are dropped).
    pub kind: String,
    /// The cell.
    pub tag: u64,
    /// Where it happened (wrapped).
    pub position: Vec2,
}

/// What a run's pictures mark besides the geometry: tracer tags and events.
#[derive(Clone, Debug, Default)]
pub struct RunMarks {
    /// Tracer tags, sorted.
    pub tracers: Vec<u64>,
    /// Events with a cell, in time order.
    pub events: Vec<MarkedEvent>,
}

impl RunMarks {
    /// The marks of the run `scene` ran in `run_dir` (tracers only with
    /// `[cycling]`; events from `events.csv` when present).
    pub fn of_run(scene: &Scene, run_dir: &Path) -> Result<Self> {
        let Some(c) = &scene.cycling else {
            return Ok(Self::default());
        };
        let tracers = tracer_tags(scene.seed, scene.model.n_cells, c.tracer_fraction);
        let path = run_dir.join("events.csv");
        // A cycling run always writes its event log.
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {} of a cycling run", path.display()))?;
        let events = parse_events(&text).with_context(|| format!("{}", path.display()))?;
        Ok(Self { tracers, events })
    }

    /// Tags dying at `time`, sorted.
    pub fn dying_at(&self, time: f64) -> Vec<u64> {
        let mut dying: Vec<u64> = Vec::new();
        for e in self.events.iter().take_while(|e| e.time <= time) {
            match e.kind.as_str() {
                "apoptosis" => dying.push(e.tag),
                "removal" => dying.retain(|&t| t != e.tag),
                _ => {}
            }
        }
        dying.sort_unstable();
        dying
    }

    /// Events applied in `(after, until]`.
    pub fn between(&self, after: f64, until: f64) -> impl Iterator<Item = &MarkedEvent> {
        self.events
            .iter()
            .filter(move |e| e.time > after && e.time <= until)
    }
}

/// The rows of an `events.csv` that name a cell and a position.
fn parse_events(text: &str) -> Result<Vec<MarkedEvent>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("no column {name}"))
    };
    let (time, kind, tag, x, y) = (
        column("time")?,
        column("kind")?,
        column("tag")?,
        column("x")?,
        column("y")?,
    );
    let mut events = Vec::new();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let field = |i: usize| f.get(i).copied().unwrap_or("");
        if field(tag).is_empty() || field(x).is_empty() {
            continue;
        }
        let bad = || format!("row {} is not an event: {line}", k + 2);
        events.push(MarkedEvent {
            time: field(time).parse().with_context(bad)?,
            kind: field(kind).to_string(),
            tag: field(tag).parse().with_context(bad)?,
            position: Vec2::new(
                field(x).parse().with_context(bad)?,
                field(y).parse().with_context(bad)?,
            ),
        });
    }
    Ok(events)
}

/// A state directory (`final/`, `last_valid/`) read back: the snapshot, the
/// box and the polarity when the run had one.
pub fn read_state(dir: &Path) -> Result<(Snapshot, [f64; 2], Option<Vec<f64>>)> {
    let read_f = |name: &str| read_npy::<f64>(&dir.join(format!("{name}.npy"))).map(|r| r.1);
    let read_u = |name: &str| read_npy::<u64>(&dir.join(format!("{name}.npy"))).map(|r| r.1);
    let b = read_f("box")?;
    if b.len() != 2 {
        bail!("{}: box.npy does not hold two sides", dir.display());
    }
    let snap = Snapshot {
        vertices: unflatten(&read_f("vertices")?),
        cell_offsets: read_u("cell_offsets")?,
        cell_vertices: read_u("cell_vertices")?,
        centres: unflatten(&read_f("centres")?),
        tags: read_u("tags")?,
    };
    let polarity = dir
        .join("polarity.npy")
        .exists()
        .then(|| read_f("polarity"))
        .transpose()?;
    Ok((snap, [b[0], b[1]], polarity))
}

/// The picture-ready last state of a finished run: `final/` when it
/// completed, `last_valid/` when it failed, with the time of that state;
/// None when it has neither (a run stopped early, or failed before its
/// first check).
pub fn last_frame(run_dir: &Path, scene: &Scene, marks: &RunMarks) -> Result<Option<TissueFrame>> {
    let (dir, time) = if run_dir.join("final").is_dir() {
        (run_dir.join("final"), scene.run.duration)
    } else if run_dir.join("last_valid").is_dir() {
        let dir = run_dir.join("last_valid");
        let step = read_npy::<u64>(&dir.join("step.npy"))?.1;
        let step = step.first().copied().unwrap_or(0);
        (dir, step as f64 * scene.run.dt)
    } else {
        return Ok(None);
    };
    let (snap, box_sides, polarity) = read_state(&dir)?;
    TissueFrame::new(time, box_sides, &snap, polarity.as_deref(), marks).map(Some)
}

/// A run directory opened for its trajectory: the scene it ran, its marks
/// and its complete chunks.
pub struct RunTrajectory {
    /// The run's scene (`scene.toml`).
    pub scene: Scene,
    /// Tracers and events.
    pub marks: RunMarks,
    /// Complete chunk directories, in order.
    pub chunks: Vec<PathBuf>,
}

impl RunTrajectory {
    /// Opens `run_dir` for `reader` (named in the messages: `` `tissue
    /// render` ``). The error is
    /// one line for the user: not a run directory, or no trajectory and how
    /// to ask for one.
    pub fn open(run_dir: &Path, reader: &str) -> std::result::Result<Self, String> {
        let scene_file = run_dir.join("scene.toml");
        if !scene_file.is_file() {
            return Err(format!(
                "{} is not a run directory (no scene.toml); {reader} reads the \
                 directory a `tissue run` wrote",
                run_dir.display()
            ));
        }
        let scene = Scene::from_file(&scene_file, &[])
            .map_err(|e| format!("{} is not a run directory: {e}", run_dir.display()))?;
        let chunks = if run_dir.join("trajectory").is_dir() {
            chunk_dirs(run_dir).map_err(|e| format!("{e:#}"))?
        } else {
            Vec::new()
        };
        if chunks.is_empty() {
            return Err(format!(
                "{} has no trajectory: {reader} needs frames, which a run writes \
                 with a [trajectory] table (for example `tissue run --set trajectory.every=1`)",
                run_dir.display()
            ));
        }
        let marks = RunMarks::of_run(&scene, run_dir).map_err(|e| format!("{e:#}"))?;
        Ok(Self {
            scene,
            marks,
            chunks,
        })
    }

    /// Number of frames (reads only the chunks' times).
    pub fn frame_count(&self) -> Result<usize> {
        let mut n = 0;
        for c in &self.chunks {
            n += read_npy::<f64>(&c.join("time.npy"))?.1.len();
        }
        Ok(n)
    }

    /// Calls `visit(index, frame)` for every frame in order, one chunk in
    /// memory at a time.
    pub fn for_each(&self, mut visit: impl FnMut(usize, TissueFrame) -> Result<()>) -> Result<()> {
        let mut index = 0;
        for k in 0..self.chunks.len() {
            for (_, frame) in self.chunk_frames(k)? {
                visit(index, frame)?;
                index += 1;
            }
        }
        Ok(())
    }

    /// The frames of chunk `k`, each as its arrays and as whole polygons.
    /// Errors name the chunk when it is missing, damaged or lacks the
    /// polarities the scene's cells have.
    pub fn chunk_frames(&self, k: usize) -> Result<Vec<(ShapeFrame, TissueFrame)>> {
        let c = self
            .chunks
            .get(k)
            .with_context(|| format!("no trajectory chunk {k}"))?;
        if self.scene.model.has_polarity() && !c.join("polarity.npy").exists() {
            bail!(
                "{}: polarity.npy is missing (the scene's cells have polarities)",
                c.display()
            );
        }
        read_chunk_shapes(c)?
            .into_iter()
            .map(|f| {
                let frame = TissueFrame::new(
                    f.time,
                    f.box_sides,
                    &f.snapshot,
                    f.polarity.as_deref(),
                    &self.marks,
                )
                .with_context(|| format!("{}", c.display()))?;
                Ok((f, frame))
            })
            .collect()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn dying_follows_apoptosis_and_removal() {
        let text = "event,event_time,step,time,kind,tag,daughter_tag,x,y,axis_x,axis_y\n\
            0,1.0,100,1.0,apoptosis,7,,0.5,0.5,,\n\
            1,2.0,200,2.0,division,3,9,1.5,0.5,1,0\n\
            2,2.5,250,2.5,apoptosis_skipped,,,,,,\n\
            0,1.0,300,3.0,removal,7,,0.6,0.5,,\n";
        let marks = RunMarks {
            tracers: vec![],
            events: parse_events(text).unwrap(),
        };
        assert_eq!(marks.events.len(), 3);
        assert!(marks.dying_at(0.5).is_empty());
        assert_eq!(marks.dying_at(1.0), vec![7]);
        assert_eq!(marks.dying_at(2.9), vec![7]);
        assert!(marks.dying_at(3.0).is_empty());
        let kinds: Vec<&str> = marks.between(1.0, 3.0).map(|e| e.kind.as_str()).collect();
        assert_eq!(kinds, ["division", "removal"]);
    }

    /// A unit square cell (tag 4) centred on the corner of a 4 x 4 box,
    /// its corners wrapped into the box.
    pub(crate) fn corner_square() -> Snapshot {
        Snapshot {
            vertices: vec![
                Vec2::new(3.5, 3.5),
                Vec2::new(0.5, 3.5),
                Vec2::new(0.5, 0.5),
                Vec2::new(3.5, 0.5),
            ],
            cell_offsets: vec![0, 4],
            cell_vertices: vec![0, 1, 2, 3],
            centres: vec![Vec2::new(0.0, 0.0)],
            tags: vec![4],
        }
    }

    #[test]
    fn a_cell_across_the_edge_is_whole() {
        let snap = corner_square();
        let f = TissueFrame::new(0.0, [4.0, 4.0], &snap, None, &RunMarks::default()).unwrap();
        assert!((f.cells[0].area() - 1.0).abs() < 1e-12);
        assert!((f.cells[0].shape_index() - 4.0).abs() < 1e-12);
        assert!(f.cells[0].centroid().norm() < 1e-12);
    }

    #[test]
    fn a_damaged_snapshot_is_an_error() {
        let snap = Snapshot {
            vertices: vec![Vec2::new(0.0, 0.0)],
            cell_offsets: vec![0, 3],
            cell_vertices: vec![0, 1, 2],
            centres: vec![Vec2::new(0.0, 0.0)],
            tags: vec![0],
        };
        let e = TissueFrame::new(0.0, [4.0, 4.0], &snap, None, &RunMarks::default());
        assert!(e.unwrap_err().to_string().contains("which vertices.npy"));
    }
}
