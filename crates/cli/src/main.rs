//! `activepose`: the command-line tool.
//!
//! Thin subcommands over the library crates. Run `activepose --help` for the list and
//! `activepose <command> --help` for each command's options and file formats.

mod bench;
mod calibrate_command;
mod ctcr_command;
mod curves_command;
mod eval_command;
mod flags;
mod input;
mod output;
mod place_command;
mod planesweep_command;
mod rig_triangulate;
mod simulate_command;
mod synth_command;
mod train_command;
mod triangulate_command;
mod view_command;

use std::process::ExitCode;

/// With the `mimalloc` feature, mimalloc serves every allocation (see the feature's note in
/// Cargo.toml).
#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::{Parser, Subcommand};

/// Flying cameras that learn to capture 3D human pose together: geometry, triangulation and
/// the CTCR reward on your own multi-view data.
#[derive(Debug, Parser)]
#[command(name = "activepose", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Triangulate 3D joints from calibrated multi-view 2D keypoints.
    #[command(long_about = triangulate_command::LONG_ABOUT)]
    Triangulate(triangulate_command::Args),
    /// Score each camera's contribution (Shapley value and CTCR) to a reconstruction.
    #[command(long_about = ctcr_command::LONG_ABOUT)]
    Ctcr(ctcr_command::Args),
    /// Find where one more camera would help a real rig most (CTCR over a grid of places).
    #[command(long_about = place_command::LONG_ABOUT)]
    Place(place_command::Args),
    Eval(eval_command::Args),
    /// Run scripted cameras in the simulated crowd and report the paper's metrics.
    Simulate(simulate_command::Args),
    Synth(synth_command::Args),
    Train(train_command::Args),
    TrainPlanesweep(planesweep_command::Args),
    Curves(curves_command::Args),
    Calibrate(calibrate_command::Args),
    /// Measure the speed of the core computations.
    Bench(bench::Args),
    /// Show a recording in the Rerun viewer (builds with the `viewer` feature).
    #[command(long_about = view_command::LONG_ABOUT)]
    View(view_command::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Triangulate(args) => triangulate_command::run(&args),
        Command::Ctcr(args) => ctcr_command::run(&args),
        Command::Place(args) => place_command::run(&args),
        Command::Eval(args) => eval_command::run(&args),
        Command::Simulate(args) => simulate_command::run(&args),
        Command::Synth(args) => synth_command::run(&args),
        Command::Train(args) => train_command::run(&args),
        Command::TrainPlanesweep(args) => planesweep_command::run(&args),
        Command::Curves(args) => curves_command::run(&args),
        Command::Calibrate(args) => calibrate_command::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::View(args) => view_command::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            // Bad input is the user's to fix (exit 2, like a bad flag); anything else is ours.
            if error.downcast_ref::<input::InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
