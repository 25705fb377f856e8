//! `fluidbed demo [--out DIR]`: the whole chain on the embedded default case (60 duos, 0.15 m
//! pipe; `data/cases/default.toml`): simulate → render (beads shadowing each other, the
//! paper's lamps) → track → θ from the tracks and θ straight from the simulation → compare.
//! One pipeline of the other subcommands.

use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use clap::Args;
use fluidbed_tracking::report::{Report, Table, REPORT_FILE};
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

/// Tracks kept by `demo`: seen whole on at least this many frames (0.4 s at the high-speed
/// camera's 200 fps; README "θ from images": 80 against 40 over ten realizations of the bed).
const MIN_SEEN_FRAMES: usize = 80;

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
    // θ, tracked and direct, over the bed under its full flow (after settling and the inlet
    // ramp), the same window for both: the settling fall is not a fluidized bed, and beads
    // inserted at rest have θ = 0 (−120 dB) in the simulation but not in a measurement.
    let resolved = fluidbed_sim::case_file::load_case(&case, &a.set)
        .map_err(|e| CliError::Input(e.to_string()))?;
    let from_s = resolved.time.settle_s
        + if resolved.fluid.enabled {
            resolved.fluid.ramp_s
        } else {
            0.0
        };
    let from = format!("{from_s}");
    let min_seen = MIN_SEEN_FRAMES.to_string();
    let steps: Vec<(&str, Vec<String>)> = vec![
        ("simulate (CFD-DEM)", sim),
        (
            "render (high-speed camera)",
            words(&[
                "render",
                &p("run"),
                "--out",
                &p("movie"),
                "--shadows",
                "--force",
            ]),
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
                // The beads nothing hides, as the paper's "grains in contact with the tube
                // wall": the camera also sees beads further in, through the wall layer's gaps.
                "--min-visible",
                "0.95",
                // …and stay in view (trackpy's filter_stubs): a bead glimpsed through a gap
                // moves more than the wall layer.
                "--min-seen-frames",
                &min_seen,
            ]),
        ),
        (
            "theta from the tracks",
            words(&[
                "theta",
                &p("tracks.csv"),
                "--out",
                &p("analysis_tracked"),
                "--from",
                &from,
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
                "--from",
                &from,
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
    let n_steps = steps.len() + 3;
    let announce = |i: usize, what: &str| {
        eprintln!(
            "[{i}/{n_steps}] {what} ({:.0} s so far)",
            start.elapsed().as_secs_f64()
        )
    };
    for (i, (what, argv)) in steps.iter().enumerate() {
        announce(i + 1, what);
        crate::run_words(argv)?;
    }
    // Snapshot montage of the movie over the whole run, about a dozen strips.
    announce(
        steps.len() + 1,
        "montage of the movie and of the run's side projection",
    );
    let outputs = fluidbed_tracking::spheres::scan(&a.out.join("run/spheres.csv"))
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let duration_s = match (outputs.first(), outputs.last()) {
        (Some(f), Some(l)) => l.time_s - f.time_s,
        _ => 0.0,
    };
    let every_s = ((duration_s / 12.0 / 0.05).round() * 0.05).max(0.05);
    let span_s = every_s * (duration_s / every_s + 1e-9).floor();
    crate::run_words(&words(&[
        "montage",
        &p("movie"),
        &p("run"),
        "--look",
        "projection",
        "--out",
        &p("montage.png"),
        "--every",
        &format!("{every_s}"),
        "--span",
        &format!("{span_s}"),
        "--axial-max-mm",
        "76.2",
        "--strip-height-px",
        "420",
        "--labels",
        "rendered high-speed movie,side projection of the simulated spheres",
        "--quiet",
    ]))?;
    announce(steps.len() + 2, "trajectories");
    crate::run_words(&words(&[
        "trajectories",
        &p("run"),
        "--out",
        &p("trajectories.png"),
        "--elements",
        "6",
    ]))?;
    announce(steps.len() + 3, "report.html");
    write_report(a, every_s)?;
    println!(
        "\ndemo finished in {:.0} s; made in {}:",
        start.elapsed().as_secs_f64(),
        a.out.display()
    );
    let tracks_what = format!("tracked beads (seen ≥ 95 % on ≥ {MIN_SEEN_FRAMES} frames)");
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
        ("tracks.csv", tracks_what.as_str()),
        ("analysis_tracked/theta.png", "10 log θ from the tracks"),
        (
            "analysis_direct/theta.png",
            "10 log θ straight from the simulation's wall layer",
        ),
        (
            "compare.png",
            "both on one scale, with profiles and difference (table: compare.csv)",
        ),
        (
            "montage.png",
            "snapshot strips of the movie and the simulation",
        ),
        ("trajectories.png", "centroid paths of 6 elements"),
        ("report.html", "all of it on one page"),
    ] {
        println!("  {:<28} {what}", f);
    }
    Ok(())
}

/// DIR/report.html: the figures and tables of the demo on one page.
fn write_report(a: &DemoArgs, every_s: f64) -> CliResult {
    let mut command = format!("fluidbed demo --out {}", a.out.display());
    for s in &a.set {
        command += &format!(" --set {s}");
    }
    let mut r = Report::new(
        "fluidbed demo: the default case end to end",
        &command,
        env!("CARGO_PKG_VERSION"),
    );
    r.section("The case").paragraph(
        "60 duos of the paper's aluminium beads (4.8 mm) in a 0.15 m pipe of water (D = 25.4 mm) \
         at U = 0.16 m/s, CFD-DEM with a coarse fluid grid (case.toml). The paper has no run of \
         this small case; the paper's cases are in `fluidbed reproduce`.",
    );
    let mut t = Table::new("settings (case.toml; --set overrides)", &["key", "value"]);
    t.row(vec!["particles".into(), "60 duos, Al, d = 4.8 mm".into()]);
    for s in &a.set {
        let (k, v) = s.split_once('=').unwrap_or((s.as_str(), ""));
        t.row(vec![k.into(), v.into()]);
    }
    r.section("Snapshots").figure(
        "montage.png",
        &format!(
            "tube strips every {every_s} s: top, the rendered high-speed movie; bottom, the simulated spheres projected (axial position in D from the distributor)"
        ),
    );
    r.section("Trajectories").figure(
        "trajectories.png",
        "centroid paths of 6 elements, one colour each",
    );
    let cmp = std::fs::read_to_string(a.out.join("compare.csv"))
        .map_err(|e| CliError::Failed(format!("{}: {e}", a.out.join("compare.csv").display())))?;
    r.section("Granular temperature θ of wall particles (Eq. 3)")
        .paragraph("Tracked from the rendered movie against straight from the simulation's wall layer, on one scale.")
        .figure("compare.png", "10 log θ: tracked (top), direct (middle), profiles and difference (bottom)")
        .figure("analysis_tracked/theta.png", "10 log θ from the tracks")
        .figure("analysis_direct/theta.png", "10 log θ straight from the simulation")
        .table(Table::from_csv("time-averaged 10 log θ (dB), compare.csv", &cmp).map_err(CliError::Failed)?);
    r.sections[0].tables.push(t);
    r.write(&a.out.join(REPORT_FILE)).map_err(CliError::Failed)
}

fn words(w: &[&str]) -> Vec<String> {
    w.iter().map(|s| s.to_string()).collect()
}
