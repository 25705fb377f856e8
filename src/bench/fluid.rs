//! `fluidbed bench fluid`: `shared/bench/openfoam/pipe36k` run by fluidbed's single-phase
//! solver and, when `pisoFoam` is installed, by OpenFOAM (the case's own `run.sh`, on a copy)
//! in the same invocation. Both are held to a mass balance measured the same way: OpenFOAM's
//! "time step continuity errors: sum local" (Δt × mean |∇·u|).

use super::which;
use crate::error::{CliError, CliResult};
use clap::Args;
use fluidbed_sim::bench::{PipeFlowBench, PipeFlowResult};
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Debug, Args)]
pub struct FluidBenchArgs {
    /// The OpenFOAM case folder (copied to a temporary folder before it runs).
    #[arg(long, default_value = "../shared/bench/openfoam/pipe36k")]
    pub case: PathBuf,
    /// Time steps of 5e-5 s (OpenFOAM's endTime is set to match).
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// fluidbed cells across the diameter (13: 38 497 cells, OpenFOAM's mesh has 36 250).
    #[arg(long, default_value_t = 13)]
    pub cells_across: usize,
    /// fluidbed pressure-solve relative tolerances to measure (comma list). The ratio is taken
    /// at the loosest one whose continuity error stays at or below OpenFOAM's.
    #[arg(long, default_value = "1e-4,1e-5,1e-6", value_delimiter = ',')]
    pub tolerances: Vec<f64>,
    /// OpenFOAM MPI rank counts to run (comma list; >1 needs mpirun).
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    pub ranks: Vec<usize>,
    /// Skip the OpenFOAM runs.
    #[arg(long)]
    pub no_reference: bool,
}

/// OpenFOAM's figures from run.sh's summary and the solver log.
#[derive(Debug, Clone, Default)]
struct Reference {
    /// Whole pisoFoam wall time per step, start-up included (s).
    s_per_step: f64,
    /// Steady-state wall time per step from ClockTime (1 s resolution).
    steady_s_per_step: Option<f64>,
    cells: usize,
    p_iterations_per_step: Option<f64>,
    /// Last and largest "sum local" of the final corrector.
    continuity_last: f64,
    continuity_max: f64,
    centreline: Vec<f64>,
}

pub fn run(a: &FluidBenchArgs) -> CliResult {
    let base = PipeFlowBench {
        steps: a.steps,
        cells_across: a.cells_across,
        ..PipeFlowBench::default()
    };
    println!(
        "Fluid benchmark: pipe {} m × {} mm, inlet {} m/s from rest, {} steps of {} s",
        base.length_m,
        base.diameter_m * 1e3,
        base.inlet_m_s,
        base.steps,
        base.dt_s
    );
    let mut ours: Vec<(f64, PipeFlowResult)> = Vec::new();
    for &tol in &a.tolerances {
        let r = PipeFlowBench {
            pressure_tolerance: tol,
            ..base.clone()
        }
        .run();
        println!(
            "fluidbed (tol {tol:.0e}): {:.2} ms/step ({:.0} wall s per simulated s), {} cells, {:.2} PCG iterations/step (max {}), continuity sum local last {:.2e} max {:.2e}, centreline w {} m/s, outlet mean {:.4} m/s",
            r.s_per_step * 1e3,
            r.s_per_step / base.dt_s,
            r.cells,
            r.mean_pressure_iterations,
            r.max_pressure_iterations,
            r.continuity_sum_local,
            r.max_continuity_sum_local,
            r.centreline
                .iter()
                .map(|(_, w)| format!("{w:.4}"))
                .collect::<Vec<_>>()
                .join(" "),
            r.outlet_mean_m_s
        );
        ours.push((tol, r));
    }
    if a.no_reference || !which("pisoFoam") {
        println!("OpenFOAM: not run (pisoFoam not on PATH or --no-reference)");
        return Ok(());
    }
    let run_sh = a.case.join("run.sh");
    if !run_sh.is_file() {
        return Err(CliError::Input(format!(
            "{}: OpenFOAM case not found (set --case)",
            run_sh.display()
        )));
    }
    let mut best_ref: Option<(usize, Reference)> = None;
    for &np in &a.ranks {
        if np > 1 && !which("mpirun") {
            println!("OpenFOAM {np} ranks: not run (mpirun not on PATH)");
            continue;
        }
        match openfoam(&a.case, np, a.steps as f64 * base.dt_s) {
            Ok(r) => {
                println!(
                    "OpenFOAM pisoFoam {np} rank(s): {:.2} ms/step incl. start-up ({:.0} wall s per simulated s; steady {}), {} cells, {} GAMG iterations/step, continuity sum local last {:.2e} max {:.2e}, centreline Uz {} m/s",
                    r.s_per_step * 1e3,
                    r.s_per_step / base.dt_s,
                    r.steady_s_per_step
                        .map_or("-".into(), |s| format!("{:.2} ms/step", s * 1e3)),
                    r.cells,
                    r.p_iterations_per_step
                        .map_or("-".into(), |x| format!("{x:.2}")),
                    r.continuity_last,
                    r.continuity_max,
                    r.centreline
                        .iter()
                        .map(|w| format!("{w:.4}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                );
                if best_ref
                    .as_ref()
                    .is_none_or(|(_, o)| r.s_per_step < o.s_per_step)
                {
                    best_ref = Some((np, r));
                }
            }
            Err(e) => println!("OpenFOAM {np} rank(s): failed: {e}"),
        }
    }
    let Some((np, r)) = best_ref else {
        return Ok(());
    };
    // Same mass balance: the fastest of our runs whose worst continuity error is no larger
    // than OpenFOAM's; failing that, the tightest.
    let same_tolerance = ours
        .iter()
        .filter(|(_, o)| o.max_continuity_sum_local <= r.continuity_max)
        .min_by(|a, b| a.1.s_per_step.total_cmp(&b.1.s_per_step))
        .or_else(|| ours.iter().min_by(|a, b| a.0.total_cmp(&b.0)));
    if let Some((tol, ours)) = same_tolerance {
        println!(
            "ratio: fluidbed (1 thread, tol {tol:.0e}) is {:.1}× faster per step than OpenFOAM pisoFoam ({np} rank(s)); per cell {:.1}×; continuity sum local {:.1e} vs {:.1e}",
            r.s_per_step / ours.s_per_step,
            (r.s_per_step / r.cells as f64) / (ours.s_per_step / ours.cells as f64),
            ours.max_continuity_sum_local,
            r.continuity_max
        );
    }
    Ok(())
}

/// Copies the case (text files only) into a temporary folder and runs its run.sh there.
fn openfoam(case: &Path, np: usize, end_time_s: f64) -> Result<Reference, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    copy_tree(case, dir.path()).map_err(|e| format!("copying {}: {e}", case.display()))?;
    let out = Command::new("bash")
        .arg("run.sh")
        .current_dir(dir.path())
        .env("NP", np.to_string())
        .env("END_TIME", format!("{end_time_s:.6}"))
        .output()
        .map_err(|e| e.to_string())?;
    let summary = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!(
            "run.sh exit {:?}: {}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let log = std::fs::read_to_string(dir.path().join("log.pisoFoam")).unwrap_or_default();
    parse_run(&summary, &log).ok_or_else(|| "no RESULT line in run.sh's summary".into())
}

fn copy_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            std::fs::create_dir_all(&target)?;
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target)?;
        }
    }
    Ok(())
}

/// Reads run.sh's summary (RESULT, seconds per step, cells, GAMG iterations, centreline) and
/// the final corrector's "sum local" of every step in log.pisoFoam.
fn parse_run(summary: &str, log: &str) -> Option<Reference> {
    let mut r = Reference::default();
    let mut result = None;
    let mut lines = summary.lines();
    while let Some(line) = lines.next() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if line.starts_with("RESULT wall seconds per simulated second:") {
            result = w.get(6).and_then(|x| x.parse::<f64>().ok());
        } else if line.starts_with("seconds per step") {
            // "... wall 0.0226 (ClockTime, ...)   CPU 0.0210 (ExecutionTime)   wall incl. start-up 0.0233"
            r.steady_s_per_step = w.get(4).and_then(|x| x.parse().ok());
            r.s_per_step = w.last().and_then(|x| x.parse().ok())?;
        } else if line.starts_with("cells") {
            r.cells = w.get(1).and_then(|x| x.parse().ok()).unwrap_or(0);
        } else if line.starts_with("p (GAMG)") {
            // "... 3.74 per step (...)": the number before "per step".
            let i = w.windows(2).position(|p| p == ["per", "step"])?;
            r.p_iterations_per_step = w.get(i.checked_sub(1)?).and_then(|x| x.parse().ok());
        } else if line.starts_with("centreline Uz") {
            r.centreline = lines
                .next()
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
        }
    }
    result?;
    // Two correctors per step: the second "sum local" of each step is the final one.
    let errs: Vec<f64> = log
        .lines()
        .filter(|l| l.contains("continuity errors"))
        .filter_map(|l| {
            let (_, rest) = l.split_once("sum local = ")?;
            rest.split(',').next()?.trim().parse().ok()
        })
        .collect();
    let finals: Vec<f64> = errs.iter().skip(1).step_by(2).copied().collect();
    r.continuity_last = finals.last().copied().unwrap_or(f64::NAN);
    r.continuity_max = finals.iter().copied().fold(0.0, f64::max);
    Some(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_openfoam_summary_and_log() {
        let summary = "steps                     1000 (deltaT 5e-05 s, end time 0.05 s)\ncells                     36250\np (GAMG)                  2000 solves, mean 1.87 iterations per solve, 3.74 per step (corrector 1: 1.60, final corrector: 2.14), max 39\nseconds per step          wall 0.0226 (ClockTime, steps 2..1000, 1 s resolution)   CPU 0.0210 (ExecutionTime)   wall incl. start-up 0.0233\nRESULT wall seconds per simulated second: 466  (whole pisoFoam run incl. start-up; 36250 cells, 2 ranks, deltaT 5e-05 s, 1000 steps)\ncentreline Uz at z = 0.0011 0.1001 0.2749 0.4499 0.5489 m:\n 0.1370 0.1386 0.1386 0.1386 0.1386  m/s\n";
        let log = "time step continuity errors : sum local = 3e-07, global = 1e-9, cumulative = 1e-9\ntime step continuity errors : sum local = 2e-09, global = 1e-10, cumulative = 1e-9\ntime step continuity errors : sum local = 1e-08, global = 1e-9, cumulative = 1e-9\ntime step continuity errors : sum local = 5e-10, global = 1e-10, cumulative = 1e-9\n";
        let r = parse_run(summary, log).unwrap();
        assert!((r.s_per_step - 0.0233).abs() < 1e-12);
        assert_eq!(r.steady_s_per_step, Some(0.0226));
        assert_eq!(r.cells, 36250);
        assert_eq!(r.p_iterations_per_step, Some(3.74));
        assert_eq!(r.centreline.len(), 5);
        assert_eq!(r.continuity_max, 2e-9);
        assert_eq!(r.continuity_last, 5e-10);
        assert!(parse_run("no result here", log).is_none());
    }
}
