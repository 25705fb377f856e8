//! `fluidbed trajectories RUN|tracks.csv --out FIG.png`: centroid paths of chosen elements
//! (tracks of a tracks.csv), one colour each (tracking/src/trajectories.rs).

use crate::error::{CliError, CliResult};
use clap::{Args, ValueEnum};
use fluidbed_tracking::trajectories::{
    choose, draw_trajectories, paths_from_spheres, paths_from_tracks, Selection, View,
};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ViewArg {
    /// Axial position (D) against transverse position x (D): the tube as the camera sees it.
    Side,
    /// Axial position (D) against time (s).
    Time,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Elements: a run's rigid elements (centroid = mean of its sphere centres \
in spheres.csv, world x across, z up), or the tracks (`particle`) of a tracks.csv (transverse_mm \
across, axial_mm up). Lengths in tube diameters D, times in s."
)]
pub struct TrajectoriesArgs {
    /// A run directory (with spheres.csv) or a tracks.csv.
    pub input: PathBuf,
    /// Figure to write (PNG).
    #[arg(long, value_name = "FIG.png")]
    pub out: PathBuf,
    /// How many elements to draw, spread evenly over the ids present.
    #[arg(long, default_value_t = 6, value_name = "N", conflicts_with = "ids")]
    pub elements: usize,
    /// Draw exactly these element (or track) ids, comma separated.
    #[arg(long, value_delimiter = ',', value_name = "ID,ID,…")]
    pub ids: Vec<u64>,
    /// Start (s) [default: the input's first time].
    #[arg(long, value_name = "S")]
    pub from: Option<f64>,
    /// Time shown (s); longer than the input is an error [default: the rest of the input].
    /// Paper: 14 s.
    #[arg(long, value_name = "S")]
    pub span: Option<f64>,
    /// Axes.
    #[arg(long, value_enum, default_value = "side")]
    pub view: ViewArg,
    /// Tube diameter D (mm).
    #[arg(long, default_value_t = 25.4, value_name = "MM")]
    pub tube_diameter_mm: f64,
}

pub fn run(a: &TrajectoriesArgs) -> CliResult {
    let paths = if a.input.is_dir() {
        let spheres = crate::render::spheres_csv(&a.input)?;
        paths_from_spheres(&spheres).map_err(|e| CliError::Input(e.to_string()))?
    } else if a.input.is_file() {
        let rows = fluidbed_tracking::tracks::read_csv(&a.input).map_err(CliError::Input)?;
        paths_from_tracks(&rows)
    } else {
        return Err(CliError::Input(format!(
            "{}: no such run directory or tracks.csv",
            a.input.display()
        )));
    };
    if !(a.tube_diameter_mm.is_finite() && a.tube_diameter_mm > 0.0) {
        return Err(CliError::Input(format!(
            "--tube-diameter-mm {}: expected a positive length",
            a.tube_diameter_mm
        )));
    }
    let selection = if a.ids.is_empty() {
        Selection::Count(a.elements)
    } else {
        Selection::Ids(a.ids.clone())
    };
    let chosen = choose(&paths, &selection, a.from, a.span)
        .map_err(|e| CliError::Input(format!("{}: {e}", a.input.display())))?;
    let view = match a.view {
        ViewArg::Side => View::Side,
        ViewArg::Time => View::Time,
    };
    let (t0, t1) = chosen
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.time_s))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    let title = format!(
        "centroid trajectories, {:.2} s to {:.2} s — {}",
        t0,
        t1,
        a.input
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into())
    );
    let drawn = draw_trajectories(&chosen, view, a.tube_diameter_mm, &title, &a.out)
        .map_err(CliError::Failed)?;
    let ids: Vec<String> = chosen.iter().map(|c| c.0.to_string()).collect();
    println!(
        "wrote {}: {drawn} paths (ids {})",
        a.out.display(),
        ids.join(", ")
    );
    Ok(())
}
