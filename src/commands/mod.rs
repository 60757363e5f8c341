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

pub(crate) use crate::io::run_dir::owns_run_entry;
use crate::io::run_dir::{check_fresh_run_dir, utc_now};
use crate::runner::INTERRUPTED;
use crate::scene::{Scene, SceneError, DEFAULT_SCENE};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The instruction set of the kernels from the environment variable
/// `TISSUE_SIMD` (`auto`, the default: the fastest the CPU has;
/// `portable`; `avx2`). Every path writes the same outputs, byte for byte
/// (`tests/lanes.rs`); the variable is for checking that, and for timing
/// the paths against each other. An unknown value or a path the CPU cannot
/// take is refused with the reason.
pub fn choose_lanes() -> Result<(), String> {
    use tissue_models::lanes::{force, Path as Lanes};
    let Ok(value) = std::env::var("TISSUE_SIMD") else {
        return Ok(());
    };
    if value.is_empty() || value == "auto" {
        return Ok(());
    }
    let path = Lanes::from_name(&value).ok_or_else(|| {
        let names: Vec<&str> = Lanes::ALL.iter().map(|p| p.name()).collect();
        format!(
            "TISSUE_SIMD = `{value}` is not allowed: must be auto, {}",
            names.join(" or ")
        )
    })?;
    force(path).map_err(|e| format!("TISSUE_SIMD = `{value}`: {e}"))
}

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
    /// Replace the output directory of an earlier run of this command
    /// (only when it holds nothing but what the command writes).
    #[arg(long)]
    pub force: bool,
}

impl SceneArgs {
    /// The scene with its overrides, and a name for its source.
    pub(crate) fn load(&self) -> Result<(Scene, String), SceneError> {
        load(self.scene.as_deref(), &self.set)
    }
}

/// The scene at `scene` (the embedded default when `None`) with the
/// `--set` overrides, and a name for its source; what it sets that will
/// do nothing is said on stderr as warnings.
pub(crate) fn load(scene: Option<&Path>, set: &[String]) -> Result<(Scene, String), SceneError> {
    let (loaded, text) = match scene {
        Some(p) => (
            (Scene::from_file(p, set)?, p.display().to_string()),
            std::fs::read_to_string(p).unwrap_or_default(),
        ),
        None => (
            (
                Scene::from_text(DEFAULT_SCENE, "embedded default scene", set)?,
                "embedded default scene".into(),
            ),
            DEFAULT_SCENE.to_string(),
        ),
    };
    for w in loaded.0.warnings(&text, set) {
        eprintln!("warning: {w}");
    }
    Ok(loaded)
}

/// A new directory `runs/<prefix>-<UTC time>` (`-2`, `-3`, ... after it
/// when that is taken), created here so that two commands started in the
/// same second cannot take the same one.
fn claim_default_out(prefix: &str) -> Result<PathBuf, String> {
    let stamp = utc_now().replace([':', '-'], "");
    let runs = PathBuf::from("runs");
    std::fs::create_dir_all(&runs).map_err(|e| format!("cannot create {}: {e}", runs.display()))?;
    for k in 1u32.. {
        let name = match k {
            1 => format!("{prefix}-{stamp}"),
            k => format!("{prefix}-{stamp}-{k}"),
        };
        let dir = runs.join(name);
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(format!("cannot create {}: {e}", dir.display())),
        }
    }
    unreachable!("a free name exists")
}

/// What a command writes into its output directory: the names of the
/// entries it creates there, for `--force`.
pub(crate) type Owns = fn(&str) -> bool;

/// `out`, or a new default directory for `prefix`, ready for a command
/// whose outputs are the entries `owns` accepts: a given `out` must be
/// fresh, or, with `force`, an earlier output of the command, which is
/// removed. Bad input (exit status 2) when it is neither.
pub(crate) fn fresh_out(
    out: Option<PathBuf>,
    prefix: &str,
    force: bool,
    owns: Owns,
) -> Result<PathBuf, ExitCode> {
    match out {
        None => claim_default_out(prefix).map_err(input_error),
        Some(out) => {
            make_room(&out, force, owns).map_err(input_error)?;
            Ok(out)
        }
    }
}

/// Checks that `out` may receive a command's outputs, removing it first
/// with `force` when every entry in it is one the command writes (`owns`):
/// `--force` replaces an earlier output of the same command and never
/// deletes anything else (a foreign entry is refused, named).
pub(crate) fn make_room(out: &Path, force: bool, owns: Owns) -> Result<(), String> {
    if force && out.is_dir() {
        let entries =
            std::fs::read_dir(out).map_err(|e| format!("cannot read {}: {e}", out.display()))?;
        for entry in entries {
            let name = entry
                .map_err(|e| format!("cannot read {}: {e}", out.display()))?
                .file_name()
                .to_string_lossy()
                .to_string();
            if !owns(&name) {
                return Err(format!(
                    "--force replaces only an earlier output of this command, and {} holds \
                     `{name}`, which the command does not write; remove it or choose another --out",
                    out.display()
                ));
            }
        }
        std::fs::remove_dir_all(out)
            .map_err(|e| format!("cannot remove {}: {e}", out.display()))?;
    }
    check_fresh_run_dir(out)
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
