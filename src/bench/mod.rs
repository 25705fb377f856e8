//! `fluidbed bench`: fluidbed against the reference codes of `shared/bench/`, each measured in
//! the same invocation on the same machine.

mod dem;
mod fluid;

use crate::error::CliResult;
use clap::{Args, Subcommand};

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub which: BenchWhich,
}

#[derive(Debug, Subcommand)]
pub enum BenchWhich {
    /// DEM: in.settle600 (600 spheres) and in.settle300duos (300 duos), µs per step in the
    /// settled state, against LIGGGHTS serial and `mpirun -np 2` when available; then the
    /// time by phase (kick-drift, neighbour list, contact forces, final kick).
    Dem(dem::DemBenchArgs),
    /// Single-phase fluid: the pipe36k case (water, 25.4 mm × 0.55 m pipe, inlet 0.137 m/s,
    /// 1000 steps of 5e-5 s), wall s per step against OpenFOAM's pisoFoam serial and
    /// `mpirun -np 2` when available.
    Fluid(fluid::FluidBenchArgs),
}

pub fn run(args: &BenchArgs) -> CliResult {
    match &args.which {
        BenchWhich::Dem(a) => dem::run(a),
        BenchWhich::Fluid(a) => fluid::run(a),
    }
}

/// Whether `bin` is an executable on PATH.
fn which(bin: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(bin).is_file()))
}
