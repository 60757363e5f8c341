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

#[derive(Subcommand)]
enum Command {
    /// Run a scene (the embedded default AVM scene when none is given).
    Run(commands::run::Args),
    /// Run several scenes (for example configs/avm.toml configs/spv.toml) one
    /// after the other, single-threaded, and write one comparison table and
    /// overlaid MSD and Q(t) plots.
    Compare(commands::compare::Args),
    /// Work-precision report: strong error of each integrator at a ladder of
    /// time steps against a fine reference on the same Brownian path.
    Accuracy(commands::accuracy::Args),
    /// Largest stable time step per model, integrator and stiff or extreme
    /// case (bisection), and what breaks first above it.
    Stability(commands::stability::Args),
    /// Single-event experiments: equilibrate the scene's bare model, make one
    /// random cell divide or die, follow the others, and bin their
    /// displacements around the event (mean field, fluctuations, and the
    /// cycling diffusion they predict), over many realisations.
    Events(commands::events::Args),
    /// Recompute the dynamics observables of a run from its trajectory.
    Analyze(commands::analyze::Args),
    /// Pictures of a run's trajectory: a PNG per frame and an animated GIF,
    /// coloured by shape, area, tracer, neighbours or displacement.
    Render(commands::render::Args),
    /// Export a run's trajectory for other programs: ParaView (.vtp frames
    /// and a .pvd time series).
    Export(commands::export::Args),
    /// Validate a scene and build its initial state; run nothing, write nothing.
    Check(commands::check::Args),
    /// Many runs over axes of scene parameters, here or on a Slurm cluster:
    /// plan, run, slurm, collect.
    Sweep(commands::sweep::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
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
