//! `fluidbed theta tracks.csv --out ANALYSIS`: granular temperature of wall particles per
//! frame and axial bin (Eq. 3), the 10·log θ diagram, V_rms per bin (Eq. 4), jams, and the
//! bed height and waves from the beads seen (φ estimated from the detections, through the
//! same bed-wave code as a simulation's: `fluidbed_tracking::waves`).

use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use crate::run_spheres::for_each_snapshot;
use crate::waves::wave_params;
use clap::Args;
use fluidbed_sim::case_file::load_case;
use fluidbed_sim::output::atomic::write_atomic;
use fluidbed_tracking::diagram::{theta_diagram, DiagramScale};
use fluidbed_tracking::jam::{jams, JamParams};
use fluidbed_tracking::phi_field::PhiField;
use fluidbed_tracking::theta::{frame_interval, theta, theta_db, Sample, ThetaParams};
use fluidbed_tracking::tracks::read_csv;
use fluidbed_tracking::wall_layer::{wall_layer_samples, WallSide};
use fluidbed_tracking::waves::{analyse_waves, WaveSummary};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct ThetaArgs {
    /// tracks.csv (ARCHITECTURE.md §4), from `fluidbed track` or any trackpy-style table — or
    /// a simulation RUN directory: then its wall-layer spheres facing the camera (surface
    /// within `--wall-gap-d` of the wall, world y < 0) are analysed directly, without camera or
    /// tracker (its spheres.csv, or the spheres.csv.part of a run still writing, up to its last
    /// complete frame).
    pub tracks: PathBuf,
    /// Analysis directory to write: theta.csv, theta.png, vrms.csv, jams.csv, bed.csv (bed
    /// height from the beads seen; packing fraction and Δp empty: images do not give them),
    /// phi.csv (φ of the beads seen, for `fluidbed waves`), summary.toml.
    #[arg(long)]
    pub out: PathBuf,
    /// Axial bin length (mm) [default: 2 D = 50.8 mm].
    #[arg(long, default_value_t = 50.8)]
    pub bin_mm: f64,
    /// Keep only beads within this distance (mm) of the tube wall in the picture
    /// (|transverse| ≥ D/2 − band) [default: all tracked beads — the camera sees the wall layer].
    #[arg(long)]
    pub wall_band_mm: Option<f64>,
    /// RUN input: a sphere is in the wall layer when its surface lies within this many sphere
    /// diameters of the wall [default 0.1: in contact, the paper's "grains in contact with
    /// the tube wall"; the gap distribution's contact peak ends there]. A camera also sees
    /// beads further in; larger values show how much they change θ.
    #[arg(long, default_value_t = 0.1)]
    pub wall_gap_d: f64,
    /// Tube inner diameter D (mm), for the axes in D and the wall band.
    #[arg(long, default_value_t = 25.4)]
    pub tube_diameter_mm: f64,
    /// Analyse from this time (s) [default: the first frame]. Tracked and direct θ compare
    /// only over the same window.
    #[arg(long)]
    pub from: Option<f64>,
    /// Analyse up to this time (s) [default: the last frame].
    #[arg(long)]
    pub to: Option<f64>,
    /// Bead (sphere) diameter d (mm): each detection counts as a sphere of d in φ, bins of d
    /// [default: a RUN's particles.sphere_diameter_m, else the paper's 4.8 mm].
    #[arg(long)]
    pub sphere_diameter_mm: Option<f64>,
    /// A bin is jammed while its mean speed stays below this (m/s).
    #[arg(long, default_value_t = 0.005)]
    pub jam_speed_m_s: f64,
    /// Shortest jam (s).
    #[arg(long, default_value_t = 1.0)]
    pub jam_min_s: f64,
    /// Overwrite a non-empty --out directory.
    #[arg(long)]
    pub force: bool,
}

/// Wall-layer samples (surface within `wall_gap_d` diameters of the wall) of every output of
/// a simulation run (spheres.csv, or the spheres.csv.part of a run still writing up to its
/// last complete frame), and its sphere diameter (m).
fn run_samples(run: &Path, wall_gap_d: f64) -> Result<(Vec<Sample>, f64), CliError> {
    let case =
        load_case(&run.join("case.toml"), &[]).map_err(|e| CliError::Input(e.to_string()))?;
    let r_pipe = 0.5 * case.pipe.diameter_m;
    let gap = wall_gap_d * case.particles.sphere_diameter_m;
    let mut out = Vec::new();
    let note = for_each_snapshot(run, &case, false, |snap| {
        wall_layer_samples(snap, r_pipe, gap, WallSide::Front, &mut out)
    })?;
    if let Some(n) = note {
        eprintln!("note: {}: {n}", run.display());
    }
    Ok((out, case.particles.sphere_diameter_m))
}

/// φ(z, t) of the beads seen, bins of `d_m` (see `PhiField::from_detections`).
fn detected_phi(samples: &[Sample], tube_diameter_m: f64, d_m: f64) -> PhiField {
    let mut frames: BTreeMap<u64, (f64, Vec<f64>)> = BTreeMap::new();
    for s in samples {
        let f = frames.entry(s.frame).or_insert((s.time_s, Vec::new()));
        f.1.push(s.axial_mm * 1e-3);
    }
    let top_m = samples
        .iter()
        .map(|s| s.axial_mm * 1e-3)
        .fold(0.0, f64::max);
    PhiField::from_detections(
        frames.into_values(),
        tube_diameter_m,
        top_m + 2.0 * d_m,
        d_m,
        0.5 * d_m,
    )
}

/// bed.csv of an image analysis: the height per frame; packing fraction and Δp unknown.
fn bed_csv(w: &WaveSummary) -> String {
    let mut t = String::from("time_s,bed_height_m,packing_fraction,pressure_drop_pa\n");
    for (time, h) in w.times_s.iter().zip(&w.height_m) {
        let _ = writeln!(t, "{time},{h},,");
    }
    t
}

pub fn run(a: &ThetaArgs) -> CliResult {
    let positive = [
        ("--bin-mm", a.bin_mm),
        ("--tube-diameter-mm", a.tube_diameter_mm),
        ("--jam-min-s", a.jam_min_s),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(CliError::Input(format!(
                "{name}: expected a positive number, got {v}"
            )));
        }
    }
    if !(a.wall_gap_d.is_finite() && a.wall_gap_d >= 0.0) {
        return Err(CliError::Input(format!(
            "--wall-gap-d: expected a number ≥ 0 of sphere diameters, got {}",
            a.wall_gap_d
        )));
    }
    if let Some(d) = a.sphere_diameter_mm {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Input(format!(
                "--sphere-diameter-mm: expected a positive number, got {d}"
            )));
        }
    }
    let (samples, run_d_m) = if a.tracks.is_dir() {
        let (s, d) = run_samples(&a.tracks, a.wall_gap_d)?;
        (s, Some(d))
    } else {
        let half = 0.5 * a.tube_diameter_mm;
        let s = read_csv(&a.tracks)
            .map_err(CliError::Input)?
            .iter()
            .filter(|r| {
                a.wall_band_mm
                    .is_none_or(|b| r.transverse_mm.abs() >= half - b)
            })
            .map(|r| Sample {
                frame: r.frame as u64,
                time_s: r.time_s,
                axial_mm: r.axial_mm,
                transverse_mm: r.transverse_mm,
                u_m_s: r.u_m_s,
                v_m_s: r.v_m_s,
            })
            .collect();
        (s, None)
    };
    for (name, v) in [("--from", a.from), ("--to", a.to)] {
        if v.is_some_and(|t| !t.is_finite()) {
            return Err(CliError::Input(format!(
                "{name}: expected a time in seconds, got {}",
                v.unwrap_or_default()
            )));
        }
    }
    let (from_s, to_s) = (
        a.from.unwrap_or(f64::NEG_INFINITY),
        a.to.unwrap_or(f64::INFINITY),
    );
    // Half a microsecond of slack: frame times are sums of 1/fps steps.
    let samples: Vec<Sample> = samples
        .into_iter()
        .filter(|s| s.time_s >= from_s - 5e-7 && s.time_s <= to_s + 5e-7)
        .collect();
    if samples.is_empty() {
        return Err(CliError::Input(format!(
            "{}: no tracked beads{}{}",
            a.tracks.display(),
            if a.wall_band_mm.is_some() {
                " inside --wall-band-mm"
            } else {
                ""
            },
            if a.from.is_some() || a.to.is_some() {
                " between --from and --to"
            } else {
                ""
            }
        )));
    }
    let tp = ThetaParams {
        bin_mm: a.bin_mm,
        ..ThetaParams::default()
    };
    let th = theta(&samples, &tp);
    let jp = JamParams {
        bin_mm: a.bin_mm,
        speed_threshold_m_s: a.jam_speed_m_s,
        min_duration_s: a.jam_min_s,
        ..JamParams::default()
    };
    let jm = jams(&samples, &jp);
    let d_m = a
        .sphere_diameter_mm
        .map(|d| d * 1e-3)
        .or(run_d_m)
        .unwrap_or(4.8e-3);
    let phi = detected_phi(&samples, a.tube_diameter_mm * 1e-3, d_m);
    let bed = analyse_waves(&phi, &wave_params(d_m));
    prepare_out_dir(&a.out, a.force)?;
    let failed = |e: std::io::Error| CliError::Failed(format!("{}: {e}", a.out.display()));

    let mut csv = String::from("frame,time_s,bin,axial_lo_mm,axial_hi_mm,n,theta_m2_s2\n");
    for r in &th {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{}",
            r.frame, r.time_s, r.bin, r.axial_lo_mm, r.axial_hi_mm, r.n, r.theta_m2_s2
        );
    }
    write_atomic(&a.out.join("theta.csv"), csv.as_bytes()).map_err(failed)?;

    // V_rms per bin over all its samples (Eq. 4 with the ensemble of the whole record).
    let nbins = th.iter().map(|r| r.bin + 1).max().unwrap_or(0);
    let mut sums = vec![(0.0, 0usize); nbins];
    for s in &samples {
        let b = (s.axial_mm / a.bin_mm).floor();
        if b >= 0.0 && (b as usize) < nbins {
            let e = &mut sums[b as usize];
            e.0 += s.u_m_s * s.u_m_s + s.v_m_s * s.v_m_s;
            e.1 += 1;
        }
    }
    let mut vr = String::from("bin,axial_lo_mm,axial_hi_mm,vrms_m_s\n");
    for (b, (sum, n)) in sums.iter().enumerate() {
        if *n > 0 {
            let lo = b as f64 * a.bin_mm;
            let _ = writeln!(
                vr,
                "{b},{lo},{},{}",
                lo + a.bin_mm,
                (sum / *n as f64).sqrt()
            );
        }
    }
    write_atomic(&a.out.join("vrms.csv"), vr.as_bytes()).map_err(failed)?;

    let mut jc = String::from("start_s,end_s,axial_lo_mm,axial_hi_mm\n");
    for j in &jm {
        let _ = writeln!(
            jc,
            "{},{},{},{}",
            j.start_s, j.end_s, j.axial_lo_mm, j.axial_hi_mm
        );
    }
    write_atomic(&a.out.join("jams.csv"), jc.as_bytes()).map_err(failed)?;
    write_atomic(&a.out.join("bed.csv"), bed_csv(&bed).as_bytes()).map_err(failed)?;
    write_atomic(&a.out.join("phi.csv"), phi.to_csv().as_bytes()).map_err(failed)?;

    let frame_dt = frame_interval(samples.iter().map(|s| s.time_s));
    let frames = samples
        .iter()
        .map(|s| s.frame)
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let mean_theta = th.iter().map(|r| r.theta_m2_s2).sum::<f64>() / th.len().max(1) as f64;
    let mean_db = th.iter().map(|r| theta_db(r.theta_m2_s2)).sum::<f64>() / th.len().max(1) as f64;
    let mut summary = format!(
        "# fluidbed theta summary\ntracks = \"{}\"\nsamples = {}\nframes = {}\nbins = {nbins}\nbin_mm = {}\nmean_theta_m2_s2 = {mean_theta}\nmean_theta_db = {mean_db}\njams = {}\n",
        a.tracks.display(),
        samples.len(),
        frames,
        a.bin_mm,
        jm.len()
    );
    let opt = |v: Option<f64>| v.map_or("nan".to_string(), |x| x.to_string());
    let _ = write!(
        summary,
        "# bed from the beads seen (bed.csv, phi.csv; spheres of {d_m} m)\nmean_bed_height_m = {}\nc_up_m_s = {}\nc_down_m_s = {}\nlambda_m = {}\ntop_frequency_hz = {}\n",
        bed.mean_height_m,
        opt(bed.celerities.c_up_m_s),
        opt(bed.celerities.c_down_m_s),
        opt(bed.lambda_m),
        opt(bed.top_frequency_hz)
    );
    write_atomic(&a.out.join("summary.toml"), summary.as_bytes()).map_err(failed)?;
    if let Some(scale) = DiagramScale::covering(&th, a.tube_diameter_mm, frame_dt) {
        let png = a.out.join("theta.png");
        let tmp = a.out.join(".theta.png.part.png");
        theta_diagram(
            &tmp,
            &th,
            a.tube_diameter_mm,
            frame_dt,
            &scale,
            "10 log θ of wall particles",
        )
        .map_err(CliError::Failed)?;
        std::fs::rename(&tmp, &png).map_err(failed)?;
    }
    println!(
        "{}: θ for {} frame-bins ({} bins of {} mm), mean 10 log θ = {mean_db:.1} dB, {} jams, mean bed height {:.1} mm; theta.csv theta.png vrms.csv jams.csv bed.csv phi.csv summary.toml",
        a.out.display(),
        th.len(),
        nbins,
        a.bin_mm,
        jm.len(),
        bed.mean_height_m * 1e3
    );
    Ok(())
}
