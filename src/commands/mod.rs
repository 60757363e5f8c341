//! The commands of the `tissue` program, one module each with its clap
//! arguments and its body. A command imports the layers (scene, dynamics,
//! cycling, observe, io, runner, stats) and the helpers below, never another
//! command.

pub mod accuracy;
pub mod analyze;
pub mod check;
pub mod compare;
pub mod events;
pub mod export;
pub mod render;
pub mod run;
pub mod stability;
pub mod sweep;

use crate::io::run_dir::{check_fresh_run_dir, utc_now};
use crate::runner::INTERRUPTED;
use crate::scene::{Scene, SceneError, DEFAULT_SCENE};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// SIGINT and SIGTERM: the running loop checkpoints and stops. Without a
/// handler (it cannot be installed) the default of dying stays.
pub fn install_signal_handler() {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed));
}

/// The scene, output directory and overrides that most commands take.
#[derive(clap::Args)]
pub struct SceneArgs {
    /// Scene file (TOML); the embedded default scene when none is given.
    pub scene: Option<PathBuf>,
    /// Output directory (must not exist or be empty); default
    /// runs/<model or command>-<UTC time>.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a scene field, for example --set model.s0=3.9 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SceneArgs {
    /// The scene with its overrides, and a name for its source.
    pub(crate) fn load(&self) -> Result<(Scene, String), SceneError> {
        load(self.scene.as_deref(), &self.set)
    }
}

/// The scene at `scene` (the embedded default when `None`) with the
/// `--set` overrides, and a name for its source.
pub(crate) fn load(scene: Option<&Path>, set: &[String]) -> Result<(Scene, String), SceneError> {
    match scene {
        Some(p) => Ok((Scene::from_file(p, set)?, p.display().to_string())),
        None => Ok((
            Scene::from_text(DEFAULT_SCENE, "embedded default scene", set)?,
            "embedded default scene".into(),
        )),
    }
}

/// `runs/<prefix>-<UTC time>`.
pub(crate) fn default_out(prefix: &str) -> PathBuf {
    let stamp = utc_now().replace([':', '-'], "");
    PathBuf::from("runs").join(format!("{prefix}-{stamp}"))
}

/// `out`, or the default for `prefix`, checked to be fresh (bad input when
/// it is not).
pub(crate) fn fresh_out(out: Option<PathBuf>, prefix: &str) -> Result<PathBuf, ExitCode> {
    let out = out.unwrap_or_else(|| default_out(prefix));
    check_fresh_run_dir(&out).map_err(input_error)?;
    Ok(out)
}

/// Prints the table of a finished command and where its results are, or
/// its error (exit status 1).
pub(crate) fn report_table<T>(
    out: &Path,
    result: anyhow::Result<T>,
    table: impl Fn(&T) -> String,
) -> ExitCode {
    match result {
        Ok(r) => {
            print!("{}", table(&r));
            println!("results in {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => failure(e),
    }
}

/// A progress bar over `total` items called `unit` (points, frames) with
/// an ETA, drawn on stderr only when it is a terminal.
pub(crate) fn count_bar(total: u64, unit: &str) -> indicatif::ProgressBar {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar
}

/// Bad input: one line, exit status 2.
pub(crate) fn input_error(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// A failure after the input was accepted: one line, exit status 1.
pub(crate) fn failure(e: anyhow::Error) -> ExitCode {
    eprintln!("error: {e:#}");
    ExitCode::from(1)
}

/// An error of a command that reads what a user gave it (a run or sweep
/// directory) and writes results: one line, exit status 1 when the machine
/// failed (a read or write the system refused: no space, no permission),
/// 2 when the input is at fault (a missing, damaged or foreign file).
pub(crate) fn read_or_write_error(e: anyhow::Error) -> ExitCode {
    let system = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() != std::io::ErrorKind::NotFound)
    });
    if system {
        failure(e)
    } else {
        input_error(format!("{e:#}"))
    }
}
