//! `fluidbed demo [--out DIR]`: the whole chain on the embedded default case (60 duos, 0.15 m
//! pipe; `data/cases/default.toml`): simulate → render → track → θ from the tracks and θ
//! straight from the simulation → compare. One pipeline of the other subcommands.

use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// The embedded default case.
pub const DEFAULT_CASE: &str = include_str!("../data/cases/default.toml");

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// Overwrite a non-empty --out directory.
    #[arg(long)]
    pub force: bool,
    /// Override a key of the default case (as `simulate --set`), e.g. `--set time.end_s=2`.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
}

pub fn run(a: &DemoArgs) -> CliResult {
    let start = Instant::now();
    prepare_out_dir(&a.out, a.force)?;
    let p = |name: &str| a.out.join(name).to_string_lossy().to_string();
    let case = a.out.join("case.toml");
    fluidbed_sim::output::atomic::write_atomic(&case, DEFAULT_CASE.as_bytes())
        .map_err(|e| CliError::Failed(format!("{}: {e}", case.display())))?;
    let mut sim = vec![
        "simulate".to_string(),
        p("case.toml"),
        "--out".into(),
        p("run"),
        "--force".into(),
    ];
    for s in &a.set {
        sim.push("--set".into());
        sim.push(s.clone());
    }
    let steps: Vec<(&str, Vec<String>)> = vec![
        ("simulate (CFD-DEM)", sim),
        (
            "render (high-speed camera)",
            words(&["render", &p("run"), "--out", &p("movie"), "--force"]),
        ),
        (
            "track",
            words(&[
                "track",
                &p("movie/movie.avi"),
                "--camera",
                &p("movie/camera.toml"),
                "--out",
                &p("tracks.csv"),
            ]),
        ),
        (
            "theta from the tracks",
            words(&[
                "theta",
                &p("tracks.csv"),
                "--out",
                &p("analysis_tracked"),
                "--force",
            ]),
        ),
        (
            "theta from the simulation",
            words(&[
                "theta",
                &p("run"),
                "--out",
                &p("analysis_direct"),
                "--force",
            ]),
        ),
        (
            "compare",
            words(&[
                "compare",
                &p("analysis_tracked"),
                &p("analysis_direct"),
                "--out",
                &p("compare.png"),
                "--labels",
                "tracked from the rendered movie,direct from the simulation",
            ]),
        ),
    ];
    for (i, (what, argv)) in steps.iter().enumerate() {
        eprintln!(
            "[{}/{}] {what} ({:.0} s so far)",
            i + 1,
            steps.len(),
            start.elapsed().as_secs_f64()
        );
        crate::run_words(argv)?;
    }
    println!(
        "\ndemo finished in {:.0} s; made in {}:",
        start.elapsed().as_secs_f64(),
        a.out.display()
    );
    for (f, what) in [
        ("case.toml", "the case"),
        (
            "run/",
            "simulation: elements.csv, spheres.csv, bed.csv (bed height, Δp)",
        ),
        (
            "movie/",
            "rendered high-speed movie: movie.avi, camera.toml, truth.csv",
        ),
        ("tracks.csv", "tracked beads"),
        ("analysis_tracked/theta.png", "10 log θ from the tracks"),
        (
            "analysis_direct/theta.png",
            "10 log θ straight from the simulation's wall layer",
        ),
        (
            "compare.png",
            "both on one scale, with profiles and difference (table: compare.csv)",
        ),
    ] {
        println!("  {:<28} {what}", f);
    }
    Ok(())
}

fn words(w: &[&str]) -> Vec<String> {
    w.iter().map(|s| s.to_string()).collect()
}
