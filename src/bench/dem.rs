//! `fluidbed bench dem`: the LIGGGHTS reference benchmarks run by fluidbed and, when the
//! `liggghts` binary is installed, by LIGGGHTS in the same invocation, side by side.

use super::which;
use crate::error::{CliError, CliResult};
use clap::Args;
use fluidbed_sim::bench::{BenchResult, SettleBench};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[derive(Debug, Args)]
pub struct DemBenchArgs {
    /// Folder with LIGGGHTS' in.settle600 and in.settle300duos.
    #[arg(long, default_value = "../shared/bench/liggghts")]
    pub inputs: PathBuf,
    /// Settling steps before the timed segment (dt = 1e-6 s).
    #[arg(long, default_value_t = 300_000)]
    pub steps: u64,
    /// Timed steps in the settled state, per segment.
    #[arg(long, default_value_t = 20_000)]
    pub timed_steps: u64,
    /// Timed segments, one after another, for fluidbed and for LIGGGHTS alike; each side's
    /// fastest is compared (a segment's cost only rises with what else the machine does).
    #[arg(long, default_value_t = 5)]
    pub segments: u32,
    /// fluidbed worker threads to measure (comma list).
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Skip the LIGGGHTS runs.
    #[arg(long)]
    pub no_reference: bool,
    /// Skip the duo benchmark.
    #[arg(long)]
    pub spheres_only: bool,
    /// Also settle 191 trios against LIGGGHTS multisphere (`sim/benches/liggghts/in.settle200trios`):
    /// a check of the settled trio bed, not a timing.
    #[arg(long)]
    pub trios: bool,
}

/// LIGGGHTS' figures from its log: µs/step of the fastest timed segment and the settled
/// z_max, z_mean.
#[derive(Debug, Clone)]
struct Reference {
    us_per_step: f64,
    /// µs/step of every timed segment, in order.
    segment_us_per_step: Vec<f64>,
    /// Spheres ("atoms") in the timed run: insert/pack may place fewer than asked.
    atoms: usize,
    z_max_m: Option<f64>,
    z_mean_m: Option<f64>,
}

pub fn run(a: &DemBenchArgs) -> CliResult {
    let have_liggghts = !a.no_reference && which("liggghts");
    let have_mpi = have_liggghts && which("mpirun");
    println!(
        "DEM benchmark: settle {} steps, time {} steps (dt 1e-6 s)",
        a.steps, a.timed_steps
    );
    let mut cases = vec![(
        a.inputs.join("in.settle600"),
        SettleBench::spheres600(),
        "sphere",
    )];
    if !a.spheres_only {
        cases.push((
            a.inputs.join("in.settle300duos"),
            SettleBench::duos300(),
            "duo",
        ));
    }
    if a.trios {
        let own = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("sim/benches/liggghts/in.settle200trios");
        cases.push((own, SettleBench::trios191(), "trio"));
    }
    for (path, base, unit) in cases {
        let input = path
            .file_name()
            .map_or("?".into(), |f| f.to_string_lossy().to_string());
        let (steps, timed_steps, segments) = if unit == "trio" {
            (base.settle_steps, base.timed_steps, 1)
        } else {
            (a.steps, a.timed_steps, a.segments.max(1))
        };
        println!("\n== {input} ({} {unit}s) ==", base.count);
        let mut best_ours: Option<(usize, BenchResult)> = None;
        for &t in &a.threads {
            let b = SettleBench {
                settle_steps: steps,
                timed_steps,
                segments,
                threads: t,
                ..base.clone()
            };
            let r = b.run();
            println!(
                "fluidbed {t} thread(s): {:.1} µs/step{}, {:.2} M {unit}-steps/s, z_max {:.4} m, z_mean {:.4} m ({} pairs; settling took {:.1} s)",
                r.us_per_step,
                segment_spread(&r.segment_us_per_step),
                r.element_steps_per_s / 1e6,
                r.z_max_m,
                r.z_mean_m,
                r.pairs,
                r.settle_wall_s
            );
            if let Some(p) = &r.phases {
                println!(
                    "  by phase ({} more steps, clock on): {}",
                    p.steps,
                    p.summary()
                );
            }
            if best_ours
                .as_ref()
                .is_none_or(|(_, o)| r.us_per_step < o.us_per_step)
            {
                best_ours = Some((t, r));
            }
        }
        if !have_liggghts {
            println!("LIGGGHTS: not run (binary `liggghts` not found or --no-reference)");
            continue;
        }
        if !path.is_file() {
            return Err(CliError::Input(format!(
                "{}: LIGGGHTS input not found (set --inputs)",
                path.display()
            )));
        }
        let mut refs: Vec<(String, Reference)> = Vec::new();
        let mut runs = vec![("serial".to_string(), 1usize)];
        if have_mpi {
            runs.push(("mpirun -np 2".to_string(), 2));
        }
        for (label, np) in runs {
            match liggghts(&path, np, steps, (timed_steps, segments)) {
                Ok(r) => {
                    let per_element = base.shape.spheres() as f64;
                    println!(
                        "LIGGGHTS {label}: {:.1} µs/step{} with {} spheres, {:.2} M {unit}-steps/s, z_max {}, z_mean {}",
                        r.us_per_step,
                        segment_spread(&r.segment_us_per_step),
                        r.atoms,
                        r.atoms as f64 / per_element / r.us_per_step,
                        r.z_max_m.map_or("-".into(), |z| format!("{z:.4} m")),
                        r.z_mean_m.map_or("-".into(), |z| format!("{z:.4} m"))
                    );
                    refs.push((label, r));
                }
                Err(e) => println!("LIGGGHTS {label}: failed: {e}"),
            }
        }
        // Each ratio against LIGGGHTS's best run by that measure: its runs may place different
        // numbers of multisphere elements, so the fastest step is not always the most
        // element-steps per second.
        let element_steps =
            |r: &Reference| r.atoms as f64 / base.shape.spheres() as f64 / r.us_per_step * 1e6;
        let best_step = refs
            .iter()
            .min_by(|a, b| a.1.us_per_step.total_cmp(&b.1.us_per_step));
        let best_rate = refs
            .iter()
            .max_by(|a, b| element_steps(&a.1).total_cmp(&element_steps(&b.1)));
        if let (Some((t, ours)), Some((step_label, rs)), Some((rate_label, rr))) =
            (&best_ours, best_step, best_rate)
        {
            println!(
                "ratio: fluidbed ({t} threads) is {:.2}× faster per step than LIGGGHTS ({step_label}; it placed {} {unit}s) and {:.2}× in {unit}-steps/s ({rate_label}; {} {unit}s)",
                rs.us_per_step / ours.us_per_step,
                rs.atoms / base.shape.spheres().max(1),
                ours.element_steps_per_s / element_steps(rr),
                rr.atoms / base.shape.spheres().max(1)
            );
        }
        if let Some((_, ours)) = &best_ours {
            // LIGGGHTS' multisphere runs print no heights.
            for (label, r) in refs
                .iter()
                .filter(|(_, r)| r.z_mean_m.or(r.z_max_m).is_some())
            {
                println!("{}", settled_height_line(ours, label, r));
            }
        }
    }
    Ok(())
}

/// The settled bed against one LIGGGHTS run: the mean centre height (about half the bed's
/// height, and a mean over all spheres: the measure the ± 2 % is meant for) and the highest
/// centre, one sphere's place, which differs by ≈ 2 % between LIGGGHTS' own serial and
/// `-np 2` runs of the same input (0.1333 / 0.1307 m on 2026-12-21).
fn settled_height_line(ours: &BenchResult, label: &str, r: &Reference) -> String {
    let rel = |a: f64, b: Option<f64>| {
        b.map_or("-".to_string(), |b| {
            format!("{:+.1} %", 100.0 * (a / b - 1.0))
        })
    };
    format!(
        "settled bed vs LIGGGHTS {label}: z_mean {:.4} m ({}), z_max {:.4} m ({}); target ± 2 % on the bed height",
        ours.z_mean_m,
        rel(ours.z_mean_m, r.z_mean_m),
        ours.z_max_m,
        rel(ours.z_max_m, r.z_max_m),
    )
}

/// " (fastest of N timed segments; median M, slowest S)" when there were several.
fn segment_spread(us: &[f64]) -> String {
    if us.len() < 2 {
        return String::new();
    }
    let mut sorted = us.to_vec();
    sorted.sort_by(f64::total_cmp);
    format!(
        " (fastest of {} timed segments; median {:.1}, slowest {:.1})",
        sorted.len(),
        sorted[sorted.len() / 2],
        sorted[sorted.len() - 1]
    )
}

/// The input with its timed run (`run ${NSTEPS2}`) repeated `segments` times.
fn with_segments(input: &str, segments: u32) -> Result<String, String> {
    let is_timed = |l: &str| {
        let w: Vec<&str> = l.split_whitespace().collect();
        w == ["run", "${NSTEPS2}"]
    };
    if !input.lines().any(is_timed) {
        return Err("the input has no `run ${NSTEPS2}` line (the timed segment)".into());
    }
    let mut out = String::with_capacity(input.len() + 32 * segments as usize);
    for line in input.lines() {
        let copies = if is_timed(line) { segments.max(1) } else { 1 };
        for _ in 0..copies {
            out.push_str(line);
            out.push('\n');
        }
    }
    Ok(out)
}

fn liggghts(
    input: &Path,
    np: usize,
    steps: u64,
    (timed, segments): (u64, u32),
) -> Result<Reference, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(input).map_err(|e| format!("{}: {e}", input.display()))?;
    let text = with_segments(&text, segments).map_err(|e| format!("{}: {e}", input.display()))?;
    let input = dir.path().join("in.bench");
    std::fs::write(&input, text).map_err(|e| e.to_string())?;
    let mut cmd = if np > 1 {
        let mut c = Command::new("mpirun");
        c.args([
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
            &np.to_string(),
            "liggghts",
        ]);
        c
    } else {
        Command::new("liggghts")
    };
    let t0 = Instant::now();
    let out = cmd
        .current_dir(dir.path())
        .arg("-in")
        .arg(&input)
        .args([
            "-var",
            "NSTEPS",
            &steps.to_string(),
            "-var",
            "NSTEPS2",
            &timed.to_string(),
            "-var",
            "DUMP",
            "settled.dump",
        ])
        .output()
        .map_err(|e| e.to_string())?;
    let log = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!(
            "exit {:?} after {:.0} s",
            out.status.code(),
            t0.elapsed().as_secs_f64()
        ));
    }
    parse_log(&log, (timed, segments))
        .ok_or_else(|| "no `Loop time` for the timed segment in its log".into())
}

/// Reads "Loop time of T on P procs for N steps" of the last `segments` runs of `timed` steps
/// (the timed runs end the input: a settling run of as many steps before them is not one) and
/// the last thermo row's c_zmax/c_zavg columns (when the input prints them).
fn parse_log(log: &str, (timed, segments): (u64, u32)) -> Option<Reference> {
    let mut segment_us_per_step = Vec::new();
    let mut header: Vec<&str> = vec![];
    let mut zmax = None;
    let mut zavg = None;
    let mut atoms = 0;
    for line in log.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.first() == Some(&"Step") {
            header = w.clone();
            continue;
        }
        if line.starts_with("Loop time of") {
            let t: f64 = w.get(3)?.parse().ok()?;
            let n: u64 = w.get(8)?.parse().ok()?;
            if n == timed {
                segment_us_per_step.push(t * 1e6 / n as f64);
                atoms = w.get(11).and_then(|a| a.parse().ok()).unwrap_or(0);
            }
            header.clear();
            continue;
        }
        if !header.is_empty() && w.len() == header.len() && w[0].parse::<u64>().is_ok() {
            for (h, v) in header.iter().zip(&w) {
                match *h {
                    "c_zmax" | "zmax" => zmax = v.parse().ok(),
                    "c_zavg" | "zavg" => zavg = v.parse().ok(),
                    _ => {}
                }
            }
        }
    }
    let before = segment_us_per_step.len().saturating_sub(segments as usize);
    segment_us_per_step.drain(..before);
    let us_per_step = segment_us_per_step.iter().copied().reduce(f64::min)?;
    Some(Reference {
        us_per_step,
        segment_us_per_step,
        atoms,
        z_max_m: zmax,
        z_mean_m: zavg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_liggghts_log() {
        let log = "    Step    Atoms  KinEng  rke  zmax  zavg  CPU \n  300001 600 1e-9 1e-10 0.1333 0.0670 30.1 \nLoop time of 2.032 on 1 procs for 20000 steps with 600 atoms, finish time x\n";
        let r = parse_log(log, (20000, 1)).unwrap();
        assert!((r.us_per_step - 101.6).abs() < 1e-9);
        assert_eq!(r.z_max_m, Some(0.1333));
        assert_eq!(r.z_mean_m, Some(0.0670));
        assert_eq!(r.atoms, 600);
    }

    #[test]
    fn the_fastest_of_the_timed_segments_is_the_figure() {
        let log = "Loop time of 30.0 on 1 procs for 300000 steps with 600 atoms\n\
                   Loop time of 2.4 on 1 procs for 20000 steps with 600 atoms\n\
                   Loop time of 2.0 on 1 procs for 20000 steps with 600 atoms\n\
                   Loop time of 2.2 on 1 procs for 20000 steps with 600 atoms\n";
        let r = parse_log(log, (20000, 3)).unwrap();
        assert!((r.us_per_step - 100.0).abs() < 1e-9);
        assert_eq!(r.segment_us_per_step.len(), 3);
        assert!(segment_spread(&r.segment_us_per_step).contains("median 110.0, slowest 120.0"));
        // Settling as long as a timed segment (`--steps` = `--timed-steps`) is not one of them.
        let log = "Loop time of 1.0 on 1 procs for 20000 steps with 600 atoms\n\
                   Loop time of 2.4 on 1 procs for 20000 steps with 600 atoms\n\
                   Loop time of 2.2 on 1 procs for 20000 steps with 600 atoms\n";
        let r = parse_log(log, (20000, 2)).unwrap();
        assert_eq!(r.segment_us_per_step, vec![120.0, 110.0]);
        assert!((r.us_per_step - 110.0).abs() < 1e-9);
    }

    #[test]
    fn the_timed_run_is_repeated_and_nothing_else() {
        let input = "run  1\nrun  ${NSTEPS}\n# timing\nrun  ${NSTEPS2}\ndump d1 all\nrun 0\n";
        let out = with_segments(input, 3).unwrap();
        assert_eq!(out.matches("${NSTEPS2}").count(), 3);
        assert_eq!(out.matches("${NSTEPS}\n").count(), 1);
        assert!(out.ends_with("dump d1 all\nrun 0\n"));
        assert!(with_segments("run 1\n", 3).is_err());
    }

    #[test]
    fn the_settled_bed_is_compared_by_mean_and_top_height() {
        let ours = BenchResult {
            us_per_step: 60.0,
            segment_us_per_step: vec![60.0],
            element_steps_per_s: 1e7,
            z_max_m: 0.1337,
            z_mean_m: 0.0668,
            pairs: 1846,
            settle_wall_s: 13.0,
            phases: None,
        };
        let r = Reference {
            us_per_step: 122.2,
            segment_us_per_step: vec![122.2],
            atoms: 600,
            z_max_m: Some(0.1307),
            z_mean_m: Some(0.0658),
        };
        let line = settled_height_line(&ours, "mpirun -np 2", &r);
        assert!(line.contains("z_mean 0.0668 m (+1.5 %)"), "{line}");
        assert!(line.contains("z_max 0.1337 m (+2.3 %)"), "{line}");
        let none = Reference {
            z_mean_m: None,
            ..r
        };
        assert!(settled_height_line(&ours, "serial", &none).contains("(-)"));
    }
}
