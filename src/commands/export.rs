//! `tissue export RUN_DIR --vtk`: a run's trajectory as ParaView files, one
//! `frame_NNNNNN.vtp` per chosen frame (N its index in the trajectory) and
//! `tissue.pvd` listing them with their times, into `OUT` (default
//! `RUN_DIR/vtk`), assembled under a hidden name and renamed when complete.
//! Open `tissue.pvd` in ParaView to get the run as a time series.

use super::{input_error, make_room, read_or_write_error};
use crate::io::frames::RunTrajectory;
use crate::io::run_dir::PartialDir;
use crate::io::vtk::{collection, polydata};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `tissue export`.
#[derive(clap::Args)]
pub struct Args {
    /// Run directory with a `trajectory/`.
    run_dir: PathBuf,
    /// Write VTK XML PolyData (.vtp) frames and a .pvd collection (the one
    /// format so far; required so that a later one is a choice).
    #[arg(long, required = true)]
    vtk: bool,
    /// Export every K-th frame (1 = all).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// Output directory (must not exist or be empty); default RUN_DIR/vtk.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the files of an earlier `tissue export` there.
    #[arg(long)]
    force: bool,
}

/// What `tissue export` writes into its directory (for `--force`).
fn owns(name: &str) -> bool {
    name == "tissue.pvd" || name.ends_with(".vtp") || name.contains(".partial.")
}

/// Runs `tissue export`.
pub fn main(args: Args) -> ExitCode {
    let out = args.out.clone().unwrap_or_else(|| args.run_dir.join("vtk"));
    let run = match RunTrajectory::open(&args.run_dir, "`tissue export`") {
        Ok(r) => r,
        Err(e) => return input_error(e),
    };
    if let Err(e) = make_room(&out, args.force, owns) {
        return input_error(e);
    }
    match export(&run, args.every, &out) {
        Ok(n) => {
            println!(
                "{n} frames; open {} in ParaView",
                out.join("tissue.pvd").display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => read_or_write_error(e),
    }
}

/// Writes the chosen frames and the collection; returns the frame count.
fn export(run: &RunTrajectory, every: u64, out: &Path) -> Result<usize> {
    let partial = PartialDir::new(out)?;
    let mut listed = Vec::new();
    run.for_each(|i, frame| {
        if !(i as u64).is_multiple_of(every) {
            return Ok(());
        }
        let name = format!("frame_{i:06}.vtp");
        let path = partial.path().join(&name);
        std::fs::write(&path, polydata(&frame))
            .with_context(|| format!("cannot write {}", path.display()))?;
        listed.push((frame.time, name));
        Ok(())
    })?;
    let pvd = partial.path().join("tissue.pvd");
    std::fs::write(&pvd, collection(&listed))
        .with_context(|| format!("cannot write {}", pvd.display()))?;
    partial.finish()?;
    Ok(listed.len())
}
