//! `fluidbed simulate CASE --out RUN` runs a case and writes the run directory;
//! `fluidbed simulate --resume RUN` continues it from its last checkpoint.

use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use crate::progress::bar;
use clap::Args;
use fluidbed_sim::case::Case;
use fluidbed_sim::case_file::{load_case, parse_case, to_toml};
use fluidbed_sim::output::atomic::write_atomic;
use fluidbed_sim::output::remove_run_temporaries;
use fluidbed_sim::run::{RunSummary, SimError, Simulation};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Case keys a resume may change; every other key is fixed by the checkpoint.
/// `time.coupling_interval` changes the fluid step from the checkpoint on (CFDEM users
/// coarsen or refine the coupling on a restart in the same way).
const RESUMABLE_KEYS: [&str; 3] = [
    "time.end_s",
    "output.checkpoint_s",
    "time.coupling_interval",
];

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Case file (TOML, ARCHITECTURE.md §4). Keys left out take the paper's values. Not
    /// given with --resume (the run keeps its own case).
    pub case: Option<PathBuf>,
    /// Run directory to write (elements.csv, spheres.csv, bed.csv, particles/*.vtp, run.pvd,
    /// fluid/*.vti + fluid.pvd every output.fluid_vtk_s (0.5 s), case.toml, log.txt,
    /// checkpoint/). Must be empty or absent unless --force.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in RUN from its last checkpoint (written every output.checkpoint_s
    /// of simulated time, default 1 s, and at the end); frames written after it are dropped
    /// and written again, identically. With `--set time.end_s=T` a finished run is extended.
    #[arg(long, value_name = "RUN")]
    pub resume: Option<PathBuf>,
    /// Override a case key, e.g. `--set particles.count=150` or `--set fluid.enabled=false`
    /// (repeatable; values in SI units). With --resume only time.end_s,
    /// output.checkpoint_s and time.coupling_interval (DEM steps per fluid step, from the
    /// checkpoint on) may be set.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
    /// Threads. With the fluid on, 2 or more run the fluid step on a thread of its own beside
    /// the DEM, which gets the rest (1 and 2 give identical output); without, the DEM's workers
    /// (the same count gives identical output). Default 0 = 2 with the fluid on, 1 without
    /// (see README, Speed).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Overwrite a non-empty --out directory.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: &SimulateArgs) -> CliResult {
    let threads = args.threads;
    let (dir, case, summary) = match (&args.resume, &args.case) {
        (Some(_), Some(_)) => {
            return Err(CliError::Input(
                "give either CASE --out RUN (a new run) or --resume RUN (the run keeps its case)"
                    .into(),
            ))
        }
        (Some(run_dir), None) => {
            if let Some(out) = &args.out {
                if out != run_dir {
                    return Err(CliError::Input(format!(
                        "--resume writes into its own run directory {}; drop --out {}",
                        run_dir.display(),
                        out.display()
                    )));
                }
            }
            resume(run_dir, &args.set, threads, args.quiet)?
        }
        (None, Some(case_path)) => {
            let Some(out) = &args.out else {
                return Err(CliError::Input(
                    "--out RUN is required: the run directory to write".into(),
                ));
            };
            let case =
                load_case(case_path, &args.set).map_err(|e| CliError::Input(e.to_string()))?;
            prepare_out_dir(out, args.force)?;
            // case.toml first: from here on a killed run can be resumed.
            let case_path = out.join("case.toml");
            write_atomic(&case_path, to_toml(&case).as_bytes())
                .map_err(|e| CliError::Failed(format!("{}: {e}", case_path.display())))?;
            let mut sim = Simulation::new(&case, threads).map_err(sim_error)?;
            let summary = with_bar(&case, out, 0.0, args.quiet, |cb| {
                sim.run_to_dir(out, &to_toml(&case), cb)
            })?;
            (out.clone(), case, summary)
        }
        (None, None) => {
            return Err(CliError::Input(
                "give a case file (fluidbed simulate CASE.toml --out RUN) or --resume RUN".into(),
            ))
        }
    };
    let us_per_step = summary.wall_s * 1e6 / summary.steps.max(1) as f64;
    let threads = match fluidbed_sim::run::split_threads(&case, threads) {
        (dem, true) => format!("{dem} DEM + 1 fluid"),
        (dem, false) => dem.to_string(),
    };
    println!(
        "{}: {} {}s, {:.3} s simulated ({} steps this call) in {:.1} s wall ({us_per_step:.1} µs/step, {threads} threads)",
        dir.display(),
        case.particles.count,
        case.particles.shape.name(),
        case.time.end_s,
        summary.steps,
        summary.wall_s
    );
    println!(
        "bed height {:.4} m, packing fraction {:.3} (N V_p / (A H)), bulk solids fraction {:.3}",
        summary.bed.height_m, summary.bed.packing_fraction, summary.bed.bulk_fraction
    );
    let dem = &summary.dem_phases;
    if dem.steps > 0 {
        let dem_s = dem.total_s();
        println!(
            "DEM steps {:.1} s of the wall time ({:.1} µs/step): {}",
            dem_s,
            dem_s * 1e6 / dem.steps as f64,
            dem.summary()
        );
    }
    if summary.exchanges.exchanges > 0 {
        println!("fluid: {}", summary.exchanges.summary());
    }
    Ok(())
}

/// Resumes `run_dir`: from its checkpoint, or from the start when it has none yet.
fn resume(
    run_dir: &Path,
    sets: &[String],
    threads: usize,
    quiet: bool,
) -> Result<(PathBuf, Case, RunSummary), CliError> {
    for s in sets {
        let key = s.split('=').next().unwrap_or("").trim();
        if !RESUMABLE_KEYS.contains(&key) {
            return Err(CliError::Input(format!(
                "--set {s}: a resumed run keeps its case; only {} may change",
                RESUMABLE_KEYS.join(", ")
            )));
        }
    }
    let case_path = run_dir.join("case.toml");
    match Simulation::resume_dir(run_dir, threads).map_err(sim_error)? {
        Some((mut sim, out, done)) => {
            let source = format!("{} (as checkpointed)", case_path.display());
            let case = parse_case(&to_toml(&sim.case), &source, sets)
                .map_err(|e| CliError::Input(e.to_string()))?;
            sim.case.time.end_s = case.time.end_s;
            sim.case.output.checkpoint_s = case.output.checkpoint_s;
            sim.set_coupling_interval(case.time.coupling_interval);
            write_atomic(&case_path, to_toml(&sim.case).as_bytes())
                .map_err(|e| CliError::Failed(format!("{}: {e}", case_path.display())))?;
            let t0 = sim.dem.time_s;
            let summary = with_bar(&case, run_dir, t0, quiet, |cb| {
                sim.continue_in_dir(run_dir, out, done, cb)
            })?;
            Ok((run_dir.to_path_buf(), case, summary))
        }
        None => {
            // Killed before its first checkpoint: only case.toml (and maybe partial tables).
            if !case_path.exists() {
                return Err(CliError::Input(format!(
                    "{}: not a run directory (no case.toml, no checkpoint/state.bin)",
                    run_dir.display()
                )));
            }
            let case = load_case(&case_path, sets).map_err(|e| CliError::Input(e.to_string()))?;
            // A run killed before its first checkpoint may have been writing one, or a
            // particle frame: clean the subdirectories too, not only the run's own.
            remove_run_temporaries(run_dir)
                .map_err(|e| CliError::Failed(format!("{}: {e}", run_dir.display())))?;
            let mut sim = Simulation::new(&case, threads).map_err(sim_error)?;
            let summary = with_bar(&case, run_dir, 0.0, quiet, |cb| {
                sim.run_to_dir(run_dir, &to_toml(&case), cb)
            })?;
            Ok((run_dir.to_path_buf(), case, summary))
        }
    }
}

/// Runs `f` with a progress bar in simulated milliseconds from `from_s` to the case's end.
/// Runs `f` under a progress bar, printing a line per output (simulated time, bed height,
/// Δp, wall time) above it unless `quiet`, and appending the same lines to RUN/log.txt.
fn with_bar(
    case: &Case,
    dir: &Path,
    from_s: f64,
    quiet: bool,
    f: impl FnOnce(&mut dyn FnMut(&fluidbed_sim::run::Progress)) -> Result<RunSummary, SimError>,
) -> Result<RunSummary, CliError> {
    let log_path = dir.join("log.txt");
    let log_err = |e: std::io::Error| CliError::Failed(format!("{}: {e}", log_path.display()));
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(log_err)?;
    let verb = if from_s > 0.0 { "resumed" } else { "started" };
    writeln!(log, "# {verb} at t = {from_s} s (case {})", case.name).map_err(log_err)?;
    let end_ms = (case.time.end_s * 1000.0).round() as u64;
    let pb = bar(
        Some(end_ms),
        "{spinner} simulated {pos} / {len} ms [{bar:30}] {msg} ETA {eta}",
        quiet,
    );
    pb.set_position((from_s * 1000.0).round() as u64);
    pb.reset_eta();
    let summary = f(&mut |p| {
        pb.set_position((p.time_s * 1000.0).round() as u64);
        let dp = p
            .pressure_drop_pa
            .map_or(String::new(), |d| format!(", Δp {d:.0} Pa"));
        pb.set_message(format!("bed {:.4} m{dp}", p.bed.height_m));
        let line = format!(
            "t {:.4} s  bed {:.4} m{dp}  wall {:.1} s",
            p.time_s, p.bed.height_m, p.wall_s
        );
        // A full disk must not stop the run: the log is a convenience.
        let _ = writeln!(log, "{line}");
        if !quiet {
            pb.suspend(|| println!("{line}"));
        }
    })
    .map_err(sim_error)?;
    pb.finish_and_clear();
    Ok(summary)
}

fn sim_error(e: SimError) -> CliError {
    match e {
        SimError::Insertion { .. } | SimError::Unsupported(_) | SimError::Checkpoint(_) => {
            CliError::Input(e.to_string())
        }
        SimError::BlowUp { .. } | SimError::Io(_) => CliError::Failed(e.to_string()),
    }
}
