//! `fluidbed`: the command-line front end. One module per subcommand, each thin: parse,
//! call the crates, report (ARCHITECTURE.md §1, §3).

mod bed_csv;
mod bench;
mod camera;
mod compare;
mod demo;
mod error;
mod figure_input;
mod fluidization;
mod montage;
mod movie;
mod outdir;
mod paper_cases;
mod progress;
mod render;
mod reproduce;
mod run_spheres;
mod simulate;
mod theta;
mod track;
mod trajectories;
mod waves;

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
    /// Run a case — CFD-DEM, or dry DEM with fluid.enabled=false — and write a run directory.
    Simulate(simulate::SimulateArgs),
    /// Print a camera preset as camera.toml.
    Camera(camera::CameraArgs),
    /// Benchmarks against the reference codes (LIGGGHTS for the DEM, OpenFOAM for the fluid).
    Bench(bench::BenchArgs),
    /// Film a run's spheres with a virtual camera: movie, camera.toml and truth.csv.
    Render(render::RenderArgs),
    /// Find and link the beads of a movie; write tracks.csv.
    Track(Box<track::TrackArgs>),
    /// Granular temperature of wall particles (Eq. 3), 10·log θ diagram, V_rms, jams.
    Theta(theta::ThetaArgs),
    /// Bed waves from the solids fraction φ(z, t) of a run or a phi.csv: bed height H, c_up,
    /// c_down, plugs and λ, top frequency (Table 3), and the spatio-temporal φ diagram.
    Waves(waves::WavesArgs),
    /// Fluidization curve of a slow-ramp run: Δp and bed height against U, U_if, the
    /// plateau against the buoyant weight, the Richardson–Zaki exponent n.
    Fluidization(fluidization::FluidizationArgs),
    /// The paper's case matrix (Tables 1, 3, 4): run each case (resumable), analyse it and
    /// print ours beside the paper's Num and Exp; --slurm writes a job array, --collect gathers.
    Reproduce(reproduce::ReproduceArgs),
    /// Two θ analyses side by side on identical axes and colour scale, with the difference.
    Compare(compare::CompareArgs),
    /// The main job on the embedded default case: simulate → render → track → θ (tracked and
    /// direct from the simulation) → compare; prints what it made and where.
    Demo(demo::DemoArgs),
    /// Snapshot montage: tube strips every --every s over --span s, one panel per input.
    Montage(montage::MontageArgs),
    /// Centroid trajectories of chosen elements (or tracks), one colour each.
    Trajectories(trajectories::TrajectoriesArgs),
    /// A playable movie (MP4/AVI) of a run or movie at --speed × real time, with track overlays.
    Movie(movie::MovieArgs),
}

/// Runs one subcommand.
fn dispatch(command: &Command) -> error::CliResult {
    match command {
        Command::Simulate(a) => simulate::run(a),
        Command::Camera(a) => camera::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Render(a) => render::run(a),
        Command::Track(a) => track::run(a),
        Command::Theta(a) => theta::run(a),
        Command::Waves(a) => waves::run(a),
        Command::Fluidization(a) => fluidization::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Montage(a) => montage::run(a),
        Command::Trajectories(a) => trajectories::run(a),
        Command::Movie(a) => movie::run(a),
    }
}

/// Runs a subcommand given as command-line words (for pipelines such as `demo`).
fn run_words(words: &[String]) -> error::CliResult {
    let cli =
        Cli::try_parse_from(std::iter::once("fluidbed".to_string()).chain(words.iter().cloned()))
            .map_err(|e| error::CliError::Failed(format!("internal: {e}")))?;
    dispatch(&cli.command)
}

fn main() {
    let cli = Cli::parse();
    let result = dispatch(&cli.command);
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
