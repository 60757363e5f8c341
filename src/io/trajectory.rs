//! The trajectory writer (scene table `[trajectory]`) and reader.
//!
//! Frames are written every `trajectory.every` time units in chunks of
//! `trajectory.chunk_frames` frames, each chunk a directory
//! `trajectory/chunk_NNNNNN/` of `.npy` files that numpy reads alone:
//!
//! * `time` (F): frame times;
//! * `frame_cells` (F + 1): frame `f` owns cells `frame_cells[f]..frame_cells[f+1]`
//!   of the per-cell arrays;
//! * `tags` (cells), `centres` (cells x 2, wrapped), `polarity` (cells, active
//!   models only);
//! * `frame_vertices` (F + 1) and `vertices` (vertices x 2, wrapped): polygon
//!   corners of each frame;
//! * `cell_offsets` (cells + 1) and `cell_vertices`: compressed rows, cell
//!   `a`'s corners are `cell_vertices[cell_offsets[a]..cell_offsets[a+1]]`,
//!   counter-clockwise, indices into its frame's block of `vertices`;
//! * `box` (2): the box sides.
//!
//! A chunk is assembled in `chunk_NNNNNN.partial/` and renamed when complete,
//! so a killed run leaves only whole chunks (the frames of the chunk in
//! progress are lost). The box is in `final/box.npy` and `scene.toml`.

use crate::io::run_dir::{read_npy, unflatten, write_npy};
use crate::trigger::Trigger;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use tissue_models::{Tissue, Vec2};

/// Buffers frames and writes them chunk by chunk. Its state (the chunk
/// count and the frames of the chunk in progress) goes into checkpoints, so a
/// resumed run writes the same chunks as an uninterrupted one.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryWriter {
    /// Set again on resume ([`TrajectoryWriter::in_run_dir`]).
    #[serde(skip)]
    dir: PathBuf,
    trigger: Trigger,
    chunk_frames: usize,
    chunk: usize,
    buffer: Chunk,
}

#[derive(Clone, Default, serde::Serialize, serde::Deserialize)]
struct Chunk {
    time: Vec<f64>,
    frame_cells: Vec<u64>,
    tags: Vec<u64>,
    centres: Vec<f64>,
    polarity: Vec<f64>,
    frame_vertices: Vec<u64>,
    vertices: Vec<f64>,
    cell_offsets: Vec<u64>,
    cell_vertices: Vec<u64>,
    box_sides: [f64; 2],
}

impl TrajectoryWriter {
    /// A writer into `run_dir/trajectory`, a frame whenever `trigger` fires.
    pub fn new(run_dir: &Path, trigger: Trigger, chunk_frames: usize) -> Result<Self> {
        let dir = run_dir.join("trajectory");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Self {
            dir,
            trigger,
            chunk_frames: chunk_frames.max(1),
            chunk: 0,
            buffer: Chunk::default(),
        })
    }

    /// Whether a frame is due at `step`.
    pub fn due(&self, step: u64) -> bool {
        self.trigger.fires(step)
    }

    /// The chunks written so far (complete, renamed into place).
    pub fn chunks_written(&self) -> usize {
        self.chunk
    }

    /// Writes into `run_dir/trajectory` from now on (after a resume).
    pub fn set_run_dir(&mut self, run_dir: &Path) {
        self.dir = run_dir.join("trajectory");
    }

    /// Records a frame at `step` (time `time`) if one is due.
    pub fn sample(
        &mut self,
        step: u64,
        time: f64,
        model: &dyn Tissue,
        polarity: Option<&[f64]>,
    ) -> Result<()> {
        if !self.due(step) {
            return Ok(());
        }
        let snap = model.snapshot();
        let b = &mut self.buffer;
        if b.frame_cells.is_empty() {
            b.frame_cells.push(0);
            b.frame_vertices.push(0);
            b.cell_offsets.push(0);
            let bx = model.periodic_box();
            b.box_sides = [bx.lx(), bx.ly()];
        }
        b.time.push(time);
        b.tags.extend_from_slice(&snap.tags);
        b.centres
            .extend(snap.centres.iter().flat_map(|p| [p.x, p.y]));
        if let Some(p) = polarity {
            b.polarity.extend_from_slice(p);
        }
        b.vertices
            .extend(snap.vertices.iter().flat_map(|p| [p.x, p.y]));
        let base = b.cell_vertices.len() as u64;
        b.cell_offsets
            .extend(snap.cell_offsets[1..].iter().map(|o| base + o));
        b.cell_vertices.extend_from_slice(&snap.cell_vertices);
        b.frame_cells.push(b.tags.len() as u64);
        b.frame_vertices.push((b.vertices.len() / 2) as u64);
        if b.time.len() >= self.chunk_frames {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the buffered frames as a chunk (nothing if there are none).
    /// A chunk of that number already on disk was written after the
    /// checkpoint this run resumed from (by the same deterministic run, so
    /// with the same frames): it is replaced. On an error (a full disk) the
    /// partial chunk is removed and the frames stay buffered.
    pub fn flush(&mut self) -> Result<()> {
        if self.buffer.time.is_empty() {
            return Ok(());
        }
        let name = format!("chunk_{:06}", self.chunk);
        let partial = self.dir.join(format!("{name}.partial"));
        let chunk = self.dir.join(&name);
        let written = write_chunk(&partial, &self.buffer).and_then(|()| {
            if chunk.exists() {
                std::fs::remove_dir_all(&chunk)
                    .with_context(|| format!("cannot replace {}", chunk.display()))?;
            }
            std::fs::rename(&partial, &chunk)
                .with_context(|| format!("cannot write {}", chunk.display()))
        });
        if written.is_err() {
            let _ = std::fs::remove_dir_all(&partial);
        }
        written?;
        self.buffer = Chunk::default();
        self.chunk += 1;
        Ok(())
    }
}

/// Writes the arrays of `b` into the directory `dir` (created).
fn write_chunk(dir: &Path, b: &Chunk) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let f = |n: &str| dir.join(format!("{n}.npy"));
    write_npy(&f("time"), &[b.time.len()], &b.time)?;
    write_npy(&f("frame_cells"), &[b.frame_cells.len()], &b.frame_cells)?;
    write_npy(&f("tags"), &[b.tags.len()], &b.tags)?;
    write_npy(&f("centres"), &[b.tags.len(), 2], &b.centres)?;
    if !b.polarity.is_empty() {
        write_npy(&f("polarity"), &[b.polarity.len()], &b.polarity)?;
    }
    write_npy(
        &f("frame_vertices"),
        &[b.frame_vertices.len()],
        &b.frame_vertices,
    )?;
    write_npy(&f("vertices"), &[b.vertices.len() / 2, 2], &b.vertices)?;
    write_npy(&f("cell_offsets"), &[b.cell_offsets.len()], &b.cell_offsets)?;
    write_npy(&f("box"), &[2], &b.box_sides)?;
    write_npy(
        &f("cell_vertices"),
        &[b.cell_vertices.len()],
        &b.cell_vertices,
    )
}

/// One frame as read back: time, tags and wrapped centres.
pub struct Frame {
    /// Time.
    pub time: f64,
    /// Stable cell tags.
    pub tags: Vec<u64>,
    /// Wrapped cell centres.
    pub centres: Vec<Vec2>,
}

/// The complete chunks of `run_dir/trajectory`, in order (partial chunks of
/// a killed run are skipped).
pub fn chunk_dirs(run_dir: &Path) -> Result<Vec<PathBuf>> {
    let dir = run_dir.join("trajectory");
    let mut chunks: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| {
            format!(
                "{} has no trajectory (add a [trajectory] table to the scene)",
                run_dir.display()
            )
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("chunk_") && !n.ends_with(".partial"))
        })
        .collect();
    chunks.sort();
    Ok(chunks)
}

/// The directory of chunk `k` of the trajectory in `run_dir`.
pub fn chunk_dir(run_dir: &Path, k: usize) -> PathBuf {
    run_dir.join("trajectory").join(format!("chunk_{k:06}"))
}

/// Checks that `offsets` (of the array `name` of `chunk`) start at 0, never
/// decrease and end at `end`, the length of what they index (`of`).
fn check_offsets(chunk: &Path, name: &str, offsets: &[u64], end: usize, of: &str) -> Result<()> {
    let ordered = offsets.first() == Some(&0) && offsets.windows(2).all(|w| w[0] <= w[1]);
    if !ordered || offsets.last().copied() != Some(end as u64) {
        anyhow::bail!(
            "{}: {name}.npy does not fit {of}.npy: its offsets must rise from 0 to {end}",
            chunk.display()
        );
    }
    Ok(())
}

/// Checks that an array `name` of `chunk` holds `expected` values, which
/// `why` explains.
fn check_len(chunk: &Path, name: &str, len: usize, expected: usize, why: &str) -> Result<()> {
    if len != expected {
        anyhow::bail!(
            "{}: {name}.npy holds {len} values, {expected} expected ({why})",
            chunk.display()
        );
    }
    Ok(())
}

/// Reads the frames of one chunk. Errors name the chunk and its arrays
/// that do not fit together or hold impossible values (a damaged file);
/// never panics.
pub fn read_chunk(chunk: &Path) -> Result<Vec<Frame>> {
    let (_, time) = read_npy::<f64>(&chunk.join("time.npy"))?;
    let (_, offsets) = read_npy::<u64>(&chunk.join("frame_cells.npy"))?;
    let (_, tags) = read_npy::<u64>(&chunk.join("tags.npy"))?;
    let (_, centres) = read_npy::<f64>(&chunk.join("centres.npy"))?;
    if time.is_empty()
        || !time.iter().all(|t| t.is_finite())
        || time.windows(2).any(|w| w[0] >= w[1])
    {
        anyhow::bail!(
            "{}: time.npy does not hold increasing finite times",
            chunk.display()
        );
    }
    check_len(
        chunk,
        "frame_cells",
        offsets.len(),
        time.len() + 1,
        "one more than the frames of time.npy",
    )?;
    check_offsets(chunk, "frame_cells", &offsets, tags.len(), "tags")?;
    check_len(
        chunk,
        "centres",
        centres.len(),
        2 * tags.len(),
        "two per cell of tags.npy",
    )?;
    if let Some(k) = centres.iter().position(|c| !c.is_finite()) {
        anyhow::bail!("{}: centres.npy value {k} is not finite", chunk.display());
    }
    Ok(time
        .iter()
        .enumerate()
        .map(|(f, &t)| {
            let (a, b) = (offsets[f] as usize, offsets[f + 1] as usize);
            Frame {
                time: t,
                tags: tags[a..b].to_vec(),
                centres: unflatten(&centres[2 * a..2 * b]),
            }
        })
        .collect())
}

/// One frame with its geometry, as pictures and exports read it.
pub struct ShapeFrame {
    /// Time.
    pub time: f64,
    /// The cells' polygons, centres and tags.
    pub snapshot: tissue_models::Snapshot,
    /// Polarity angles (active models only).
    pub polarity: Option<Vec<f64>>,
    /// Box sides.
    pub box_sides: [f64; 2],
}

/// Reads the frames of one chunk with their polygons. Errors name the chunk
/// when its arrays do not fit together.
pub fn read_chunk_shapes(chunk: &Path) -> Result<Vec<ShapeFrame>> {
    let frames = read_chunk(chunk)?;
    let f64s = |n: &str| read_npy::<f64>(&chunk.join(format!("{n}.npy"))).map(|r| r.1);
    let u64s = |n: &str| read_npy::<u64>(&chunk.join(format!("{n}.npy"))).map(|r| r.1);
    let frame_vertices = u64s("frame_vertices")?;
    let vertices = f64s("vertices")?;
    let cell_offsets = u64s("cell_offsets")?;
    let cell_vertices = u64s("cell_vertices")?;
    let box_sides = f64s("box")?;
    let polarity = chunk
        .join("polarity.npy")
        .exists()
        .then(|| f64s("polarity"))
        .transpose()?;
    let n_cells: usize = frames.iter().map(|f| f.tags.len()).sum();
    check_len(
        chunk,
        "frame_vertices",
        frame_vertices.len(),
        frames.len() + 1,
        "one more than the frames of time.npy",
    )?;
    check_len(chunk, "vertices", vertices.len() % 2, 0, "two per vertex")?;
    check_offsets(
        chunk,
        "frame_vertices",
        &frame_vertices,
        vertices.len() / 2,
        "vertices",
    )?;
    check_len(
        chunk,
        "cell_offsets",
        cell_offsets.len(),
        n_cells + 1,
        "one more than the cells of tags.npy",
    )?;
    check_offsets(
        chunk,
        "cell_offsets",
        &cell_offsets,
        cell_vertices.len(),
        "cell_vertices",
    )?;
    check_len(chunk, "box", box_sides.len(), 2, "the two box sides")?;
    let bx = tissue_models::PeriodicBox::try_new(box_sides[0], box_sides[1])
        .map_err(|e| anyhow::anyhow!("{}: box.npy: {e}", chunk.display()))?;
    let inside = |x: f64, side: f64| (0.0..=side).contains(&x);
    if let Some(k) = (0..vertices.len() / 2)
        .find(|&k| !inside(vertices[2 * k], bx.lx()) || !inside(vertices[2 * k + 1], bx.ly()))
    {
        anyhow::bail!(
            "{}: vertices.npy: vertex {k} at ({}, {}) is not in the box of box.npy",
            chunk.display(),
            vertices[2 * k],
            vertices[2 * k + 1]
        );
    }
    if let Some(p) = &polarity {
        check_len(
            chunk,
            "polarity",
            p.len(),
            n_cells,
            "one per cell of tags.npy",
        )?;
    }
    let bad = || {
        format!(
            "{}: frame_vertices.npy, cell_offsets.npy and cell_vertices.npy do not fit together",
            chunk.display()
        )
    };
    let mut first_cell = 0;
    let mut out = Vec::with_capacity(frames.len());
    for (f, frame) in frames.into_iter().enumerate() {
        let n = frame.tags.len();
        let (v0, v1) = (frame_vertices[f] as usize, frame_vertices[f + 1] as usize);
        let offsets = &cell_offsets[first_cell..=first_cell + n];
        let (c0, c1) = (offsets[0] as usize, offsets[n] as usize);
        let corners = cell_vertices.get(c0..c1).with_context(bad)?;
        let verts = vertices.get(2 * v0..2 * v1).with_context(bad)?;
        let snapshot = tissue_models::Snapshot {
            vertices: unflatten(verts),
            cell_offsets: offsets
                .iter()
                .map(|o| o.saturating_sub(offsets[0]))
                .collect(),
            cell_vertices: corners.to_vec(),
            centres: frame.centres,
            tags: frame.tags,
        };
        out.push(ShapeFrame {
            time: frame.time,
            snapshot,
            polarity: polarity
                .as_ref()
                .map(|p| p[first_cell..first_cell + n].to_vec()),
            box_sides: [box_sides[0], box_sides[1]],
        });
        first_cell += n;
    }
    Ok(out)
}
