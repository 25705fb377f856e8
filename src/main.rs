//! `fluidbed`: the command-line front end. One module per subcommand, each thin: parse,
//! call the crates, report (ARCHITECTURE.md §1, §3).

mod camera;
mod error;
mod track;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "fluidbed",
    version,
    about = "CFD-DEM simulation, rendering, tracking and analysis of narrow liquid-fluidized beds of bonded spheres"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print a camera preset as camera.toml.
    Camera(camera::CameraArgs),
    /// Find and link the beads of a movie; write tracks.csv.
    Track(Box<track::TrackArgs>),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Camera(a) => camera::run(a),
        Command::Track(a) => track::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
