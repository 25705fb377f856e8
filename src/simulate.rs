//! `fluidbed simulate CASE --out RUN`: run a case and write the run directory.

use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use crate::progress::bar;
use clap::Args;
use fluidbed_sim::case_file::{load_case, to_toml};
use fluidbed_sim::run::{SimError, Simulation};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Case file (TOML, ARCHITECTURE.md §4). Keys left out take the paper's values.
    pub case: PathBuf,
    /// Run directory to write (elements.csv, spheres.csv, bed.csv, particles/*.vtp, run.pvd,
    /// case.toml). Must be empty or absent unless --force.
    #[arg(long)]
    pub out: PathBuf,
    /// Override a case key, e.g. `--set particles.count=150` or `--set fluid.enabled=false`
    /// (repeatable; values in SI units).
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
    /// Worker threads for the DEM (the same count gives identical output). Default 1: on
    /// 2 cores the threaded step is not yet faster (see README, Speed).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Overwrite a non-empty --out directory.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: &SimulateArgs) -> CliResult {
    let case = load_case(&args.case, &args.set).map_err(|e| CliError::Input(e.to_string()))?;
    let threads = args.threads.max(1);
    let mut sim = Simulation::new(&case, threads).map_err(sim_error)?;
    prepare_out_dir(&args.out, args.force)?;
    let end_ms = (case.time.end_s * 1000.0).round() as u64;
    let pb = bar(
        Some(end_ms),
        "{spinner} simulated {pos} / {len} ms [{bar:30}] {msg} ETA {eta}",
        args.quiet,
    );
    let summary = sim
        .run_to_dir(&args.out, &to_toml(&case), &mut |p| {
            pb.set_position((p.time_s * 1000.0).round() as u64);
            let dp = p
                .pressure_drop_pa
                .map_or(String::new(), |d| format!(", Δp {d:.0} Pa"));
            pb.set_message(format!("bed {:.4} m{dp}", p.bed.height_m));
        })
        .map_err(sim_error)?;
    pb.finish_and_clear();
    let us_per_step = summary.wall_s * 1e6 / summary.steps.max(1) as f64;
    println!(
        "{}: {} {}s, {:.3} s simulated in {:.1} s wall ({us_per_step:.1} µs/step, {threads} threads)",
        args.out.display(),
        case.particles.count,
        case.particles.shape.name(),
        case.time.end_s,
        summary.wall_s
    );
    println!(
        "bed height {:.4} m, packing fraction {:.3} (N V_p / (A H)), bulk solids fraction {:.3}",
        summary.bed.height_m, summary.bed.packing_fraction, summary.bed.bulk_fraction
    );
    Ok(())
}

fn sim_error(e: SimError) -> CliError {
    match e {
        SimError::Insertion { .. } | SimError::Unsupported(_) => CliError::Input(e.to_string()),
        SimError::BlowUp { .. } | SimError::Io(_) => CliError::Failed(e.to_string()),
    }
}
