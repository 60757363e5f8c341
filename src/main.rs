//! The `tissue` command line: clap only. Each subcommand's arguments and
//! body live in `tissue::commands`; exit status 0 on success, 2 on bad input
//! (nothing written), 1 when a run fails, 130 when interrupted.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use tissue::commands;

#[derive(Parser)]
#[command(
    name = "tissue",
    version,
    about = "Simulator and benchmark of 2D confluent tissues"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The first paragraph of each command's doc is its one-line summary in
/// `tissue --help` and the first line of its own help; the README's command
/// table says the same (`tests/readme.rs` compares them).
#[derive(Subcommand)]
enum Command {
    /// One run (or run.replicas in parallel) into a run directory.
    ///
    /// The scene is a TOML file, or the embedded default AVM scene when none
    /// is given; --resume continues a stopped or interrupted run from its
    /// checkpoint, bit for bit.
    Run(commands::run::Args),
    /// Several scenes one after the other, one table and overlaid MSD and Q(t).
    ///
    /// For example configs/avm.toml configs/spv.toml, each single-threaded.
    Compare(commands::compare::Args),
    /// Weak errors of each integrator and dt in the stationary state,
    /// statistical errors against run length, the cheapest run for a target
    /// error; --transient: strong errors from the relaxed minimum.
    Accuracy(commands::accuracy::Args),
    /// Largest stable dt per model, integrator and stiff case.
    ///
    /// Found by bisection, with what breaks first above it.
    Stability(commands::stability::Args),
    /// Single-event experiments: one division or death, the displacement
    /// field around it, the cycling diffusion it predicts.
    ///
    /// Equilibrates the scene's bare model, makes one random cell divide or
    /// die, follows the others, and bins their displacements around the
    /// event (mean field and fluctuations) over many realisations.
    Events(commands::events::Args),
    /// The dynamics observables again, from a run's trajectory.
    Analyze(commands::analyze::Args),
    /// A PNG per frame of a run's trajectory and an animated GIF.
    ///
    /// Cells coloured by shape, area, tracer, neighbours or displacement.
    Render(commands::render::Args),
    /// The trajectory as ParaView files: a .vtp per frame and a .pvd time
    /// series.
    Export(commands::export::Args),
    /// Validate a scene and build its initial state; run nothing, write
    /// nothing.
    Check(commands::check::Args),
    /// Many runs over axes of scene parameters, here or on a Slurm cluster.
    ///
    /// Actions: plan, run, slurm, collect.
    Sweep(commands::sweep::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = commands::choose_lanes() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    commands::install_signal_handler();
    match cli.command {
        Command::Run(a) => commands::run::main(a),
        Command::Compare(a) => commands::compare::main(a),
        Command::Accuracy(a) => commands::accuracy::main(a),
        Command::Stability(a) => commands::stability::main(a),
        Command::Events(a) => commands::events::main(a),
        Command::Analyze(a) => commands::analyze::main(a),
        Command::Render(a) => commands::render::main(a),
        Command::Export(a) => commands::export::main(a),
        Command::Check(a) => commands::check::main(a),
        Command::Sweep(a) => commands::sweep::main(a),
    }
}
