//! `tissue render RUN_DIR`: pictures of a run's trajectory, one PNG per
//! chosen frame (`frame_NNNNNN.png`, N the frame's index in the trajectory)
//! and an animated GIF of them (`tissue.gif`, the pure-Rust `gif` encoder),
//! into `OUT` (default `RUN_DIR/render`), assembled in a hidden partial
//! directory and renamed when complete.
//!
//! Colours: shape index, area, tracers (others keep a tint by tag, so the
//! flow shows), number of neighbours, or the drift-removed displacement
//! since the first frame (each cell followed by tag from the frame it
//! appears in; every frame is read for the unwrapping, also those not
//! drawn). Events of `events.csv` since the previous drawn frame are marked
//! where they happened.

use super::{count_bar, input_error, make_room, read_or_write_error};
use crate::io::colours::{area_fills, bar_fills, neighbour_fills, shape_fills, tracer_fills};
use crate::io::frames::{RunTrajectory, TissueFrame};
use crate::io::movie::{gif_frame, png_bytes};
use crate::io::picture::{render_rgb, Picture, BOX_PIXELS};
use crate::io::run_dir::PartialDir;
use crate::io::snapshot::title;
use anyhow::{Context, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use tissue_models::{PeriodicBox, Vec2};

/// What the cells' fill shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Colour {
    /// Shape index P / sqrt(A), s0 marked on the bar.
    Shape,
    /// Area, 0 to twice the mean.
    Area,
    /// Tracers in orange, other cells a pale tint by tag.
    Tracer,
    /// Number of neighbours (polygon sides).
    Neighbours,
    /// Drift-removed displacement since the first frame.
    Displacement,
}

/// Arguments of `tissue render`.
#[derive(clap::Args)]
pub struct Args {
    /// Run directory with a `trajectory/`.
    run_dir: PathBuf,
    /// Draw every K-th frame (1 = all).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// What the cells' colour shows.
    #[arg(long, value_enum, default_value_t = Colour::Shape)]
    colour: Colour,
    /// Draw each cell's drift-removed displacement since the first frame as
    /// an arrow ending at its centre.
    #[arg(long)]
    arrows: bool,
    /// Pixels of the longer box side (100 to 4000).
    #[arg(long, default_value_t = BOX_PIXELS, value_parser = clap::value_parser!(u32).range(100..=4000))]
    size: u32,
    /// Time between GIF frames, in hundredths of a second (1 to 1000).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..=1000))]
    delay: u16,
    /// Output directory (must not exist or be empty); default RUN_DIR/render.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the frames and movie of an earlier `tissue render` there.
    #[arg(long)]
    force: bool,
}

/// What `tissue render` writes into its directory (for `--force`).
fn owns(name: &str) -> bool {
    name == "tissue.gif"
        || name.contains(".partial.")
        || (name.starts_with("frame_") && name.ends_with(".png"))
}

/// Runs `tissue render`.
pub fn main(args: Args) -> ExitCode {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join("render"));
    let run = match RunTrajectory::open(&args.run_dir, "`tissue render`") {
        Ok(r) => r,
        Err(e) => return input_error(e),
    };
    if let Err(e) = make_room(&out, args.force, owns) {
        return input_error(e);
    }
    let start = Instant::now();
    match render(&run, &args, &out) {
        Ok(r) => {
            let ms = |s: f64| 1e3 * s / r.frames.max(1) as f64;
            println!(
                "{} frames of {} x {} pixels in {:.2} s; per frame: drawing {:.1} ms, PNG {:.1} \
                 ms, GIF {:.1} ms; results in {}",
                r.frames,
                r.size.0,
                r.size.1,
                start.elapsed().as_secs_f64(),
                ms(r.cost.draw),
                ms(r.cost.png),
                ms(r.cost.gif),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => read_or_write_error(e),
    }
}

/// Drift-removed displacements since each cell's first frame, by frame.
struct Tracker {
    bx: PeriodicBox,
    /// tag -> (last wrapped centre, unwrapped centre, first centre)
    cells: HashMap<u64, (Vec2, Vec2, Vec2)>,
    /// Tags of the first frame (the drift is their mean displacement).
    first: Vec<u64>,
}

impl Tracker {
    fn new(bx: PeriodicBox) -> Self {
        Self {
            bx,
            cells: HashMap::new(),
            first: Vec::new(),
        }
    }

    /// Follows the frame and returns each cell's displacement (frame order).
    fn follow(&mut self, frame: &TissueFrame) -> Vec<Vec2> {
        let start = self.cells.is_empty();
        for c in &frame.cells {
            let e = self
                .cells
                .entry(c.tag)
                .or_insert((c.centre, c.centre, c.centre));
            e.1 += self.bx.delta(e.0, c.centre);
            e.0 = c.centre;
            if start {
                self.first.push(c.tag);
            }
        }
        let present: Vec<Vec2> = self
            .first
            .iter()
            .filter_map(|t| self.cells.get(t))
            .map(|e| e.1 - e.2)
            .collect();
        let drift = if present.is_empty() {
            Vec2::zeros()
        } else {
            present.iter().sum::<Vec2>() / present.len() as f64
        };
        frame
            .cells
            .iter()
            .map(|c| {
                let e = self.cells[&c.tag];
                e.1 - e.2 - drift
            })
            .collect()
    }
}

/// Seconds spent per stage, summed over frames.
#[derive(Default)]
struct Cost {
    draw: f64,
    png: f64,
    gif: f64,
}

/// What [`render`] made.
struct Rendered {
    frames: usize,
    size: (u32, u32),
    cost: Cost,
}

/// Renders the chosen frames into `out`.
fn render(run: &RunTrajectory, args: &Args, out: &Path) -> Result<Rendered> {
    let total = run.frame_count()?;
    let chosen = total.div_ceil(args.every as usize);
    let (lx, ly) = run.scene.box_sides();
    let needs_displacement = args.colour == Colour::Displacement || args.arrows;
    // Pass 1 (only for displacements): follow every frame, keep the chosen
    // frames' displacements and the largest, so one bar serves the movie.
    let mut displacements: Vec<Vec<Vec2>> = Vec::new();
    if needs_displacement {
        let mut tracker = Tracker::new(PeriodicBox::new(lx, ly));
        run.for_each(|i, frame| {
            let d = tracker.follow(&frame);
            if (i as u64).is_multiple_of(args.every) {
                displacements.push(d);
            }
            Ok(())
        })?;
    }
    let largest = displacements
        .iter()
        .flatten()
        .map(|d| d.norm())
        .fold(0.0, f64::max)
        .max(1e-9);
    let partial = PartialDir::new(out)?;
    let work = partial.path();
    let bar = count_bar(chosen as u64, "frames");
    let gif_path = work.join("tissue.gif");
    let mut gif: Option<gif::Encoder<std::io::BufWriter<std::fs::File>>> = None;
    let mut size = (0, 0);
    let mut drawn = 0;
    let mut previous: Option<f64> = None;
    let mut cost = Cost::default();
    run.for_each(|i, frame| {
        if !(i as u64).is_multiple_of(args.every) {
            return Ok(());
        }
        let d = displacements.get(drawn).map(Vec::as_slice).unwrap_or(&[]);
        let (fills, legend) = match args.colour {
            Colour::Shape => shape_fills(&frame, run.scene.model.s0),
            Colour::Area => area_fills(&frame),
            Colour::Tracer => tracer_fills(&frame),
            Colour::Neighbours => neighbour_fills(&frame),
            Colour::Displacement => {
                let m: Vec<f64> = d.iter().map(|v| v.norm()).collect();
                bar_fills(&m, 0.0, largest, "displacement (drift removed)", None)
            }
        };
        let arrows = if args.arrows {
            frame
                .cells
                .iter()
                .zip(d)
                .map(|(c, v)| [c.centre.x, c.centre.y, v.x, v.y])
                .collect()
        } else {
            Vec::new()
        };
        let events = match previous {
            Some(t) => run.marks.between(t, frame.time).cloned().collect(),
            None => Vec::new(),
        };
        previous = Some(frame.time);
        let picture = Picture {
            frame: &frame,
            title: title(&run.scene, &frame),
            fills,
            legend,
            events,
            arrows,
            box_pixels: args.size,
        };
        let clock = Instant::now();
        let (layout, rgb) = render_rgb(&picture)?;
        size = layout.size;
        cost.draw += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let png = work.join(format!("frame_{i:06}.png"));
        std::fs::write(&png, png_bytes(size, &rgb)?)
            .with_context(|| format!("cannot write {}", png.display()))?;
        cost.png += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let encoder = match &mut gif {
            Some(e) => e,
            None => {
                let file = std::io::BufWriter::new(
                    std::fs::File::create(&gif_path)
                        .with_context(|| format!("cannot create {}", gif_path.display()))?,
                );
                let mut e = gif::Encoder::new(file, size.0 as u16, size.1 as u16, &[])?;
                e.set_repeat(gif::Repeat::Infinite)?;
                gif.insert(e)
            }
        };
        encoder.write_frame(&gif_frame((size.0 as u16, size.1 as u16), &rgb, args.delay))?;
        cost.gif += clock.elapsed().as_secs_f64();
        drawn += 1;
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    if let Some(e) = gif {
        e.into_inner()?
            .into_inner()
            .map_err(|e| e.into_error())?
            .sync_all()?;
    }
    partial.finish()?;
    Ok(Rendered {
        frames: drawn,
        size,
        cost,
    })
}
