//! `fluidbed waves INPUT --out DIR`: bed waves from the solids-fraction field φ(z, t) — bed
//! height H(t), c_up, c_down, plugs and λ, the top's frequency (Table 3 of the paper) — and the
//! spatio-temporal φ diagram. INPUT is a run directory (its spheres.csv) or a phi.csv (from
//! this command or from image analysis). The analysis is `fluidbed_tracking::waves`.

use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use crate::run_spheres::for_each_snapshot;
use clap::Args;
use fluidbed_sim::case::Case;
use fluidbed_sim::case_file::load_case;
use fluidbed_sim::output::atomic::write_atomic;
use fluidbed_tracking::diagram::phi_diagram;
use fluidbed_tracking::phi_field::PhiField;
use fluidbed_tracking::waves::{
    analyse_waves, grain_top_m, top_celerities, Celerities, WaveParams, WaveSummary,
};
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct WavesArgs {
    /// A simulation RUN directory (reads spheres.csv — or spheres.csv.part of a run still
    /// writing, up to its last complete frame — and case.toml) or a phi.csv
    /// (`time_s,z_m,solids_fraction`, e.g. from image analysis or an earlier `waves`).
    pub input: PathBuf,
    /// Output directory: phi.csv, height.csv, plugs.csv, waves.toml, phi.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Axial bin of φ (mm) [default: the run's sphere diameter d, 4.8 mm in the paper]. A
    /// phi.csv keeps its own bins.
    #[arg(long)]
    pub bin_mm: Option<f64>,
    /// Analyse from this time (s) [default: for a run, time.settle_s + fluid.ramp_s, when the
    /// inlet has reached U (time.settle_s for a dry run); for a phi.csv, its first frame].
    #[arg(long)]
    pub from: Option<f64>,
    /// Analyse up to this time (s) [default: the last frame].
    #[arg(long)]
    pub to: Option<f64>,
    /// Tube inner diameter D (mm): φ's cross-section and the axes in D [default: the run's
    /// pipe.diameter_m, else 25.4 mm].
    #[arg(long)]
    pub pipe_diameter_mm: Option<f64>,
    /// Sphere diameter d (mm): smoothing of the bed height [default: the run's, else 4.8 mm].
    #[arg(long)]
    pub sphere_diameter_mm: Option<f64>,
    /// Overwrite a non-empty --out directory.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Options of [`waves_of_run`]; `None` takes the run's value (see [`WavesArgs`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunWaveOptions {
    pub bin_m: Option<f64>,
    pub from_s: Option<f64>,
    pub to_s: Option<f64>,
    pub pipe_diameter_m: Option<f64>,
    pub sphere_diameter_m: Option<f64>,
    pub quiet: bool,
}

/// The bed-wave analysis of a run, with what it was made from.
#[derive(Debug, Clone)]
pub struct RunWaves {
    /// The run's case (as resolved in its case.toml).
    pub case: Case,
    /// φ over the analysed window.
    pub field: PhiField,
    pub summary: WaveSummary,
    pub params: WaveParams,
    /// c_up, c_down and the swing of the grains' top ([`grain_top_m`]) over the same window
    /// and legs' rules: the top of the grains moves with them, where the half-bulk H of
    /// `summary` jumps when a thinning top plug falls below half the bulk φ.
    pub grain_top: Celerities,
    /// Tube inner diameter used (m).
    pub pipe_diameter_m: f64,
    /// Where reading stopped early in a spheres.csv.part (a run still writing).
    pub note: Option<String>,
}

fn input_err(e: impl ToString) -> CliError {
    CliError::Input(e.to_string())
}

/// What [`run_field`] reads from a run.
struct RunField {
    field: PhiField,
    /// (time s, the grains' top m) of every frame.
    grain_tops: Vec<(f64, f64)>,
    note: Option<String>,
}

/// φ of every frame of a run's spheres.csv (or spheres.csv.part, up to its last complete
/// frame), and each frame's grains' top of `grain_top_spheres`.
fn run_field(
    run: &Path,
    case: &Case,
    pipe_diameter_m: f64,
    bin_m: f64,
    grain_top_spheres: usize,
    quiet: bool,
) -> Result<RunField, CliError> {
    let mut field = PhiField::new(case.pipe.length_m, bin_m);
    let mut grain_tops = Vec::new();
    // One buffer of the frame's heights for every frame.
    let mut z = Vec::new();
    let note = for_each_snapshot(run, case, quiet, |s| {
        field.push_snapshot(s, pipe_diameter_m);
        z.clear();
        z.extend(s.spheres.iter().map(|r| r.position[2]));
        if let Some(top) = grain_top_m(&mut z, grain_top_spheres) {
            grain_tops.push((s.time_s, top));
        }
    })?;
    Ok(RunField {
        field,
        grain_tops,
        note,
    })
}

fn check_positive(name: &str, v: Option<f64>) -> Result<(), CliError> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(CliError::Input(format!(
            "{name}: expected a positive number, got {x}"
        ))),
        _ => Ok(()),
    }
}

fn window(
    field: &PhiField,
    from_s: Option<f64>,
    to_s: Option<f64>,
    src: &Path,
) -> Result<PhiField, CliError> {
    if let (Some(a), Some(b)) = (from_s, to_s) {
        if a >= b {
            return Err(CliError::Input(format!(
                "--from {a} s must be before --to {b} s"
            )));
        }
    }
    let w = field.window(from_s, to_s);
    if w.frames() < 2 {
        let (t0, t1) = (
            field.times_s.first().copied().unwrap_or(f64::NAN),
            field.times_s.last().copied().unwrap_or(f64::NAN),
        );
        return Err(CliError::Input(format!(
            "{}: {} frames between {} and {} s: expected at least 2 (the record spans {t0}–{t1} s)",
            src.display(),
            w.frames(),
            from_s.map_or("the start".into(), |v| v.to_string()),
            to_s.map_or("the end".into(), |v| v.to_string()),
        )));
    }
    Ok(w)
}

/// The analysis parameters for spheres of diameter `d` (m): the defaults, with every length
/// that is a sphere diameter (or half of one) in `WaveParams::default` scaled to `d`.
pub fn wave_params(d: f64) -> WaveParams {
    WaveParams {
        sphere_diameter_m: d,
        min_swing_m: 0.5 * d,
        min_plug_m: d,
        bottom_margin_m: d,
        ..WaveParams::default()
    }
}

/// The bed-wave analysis of a run directory (for `waves` and `reproduce`).
pub fn waves_of_run(run: &Path, o: &RunWaveOptions) -> Result<RunWaves, CliError> {
    let case = load_case(&run.join("case.toml"), &[]).map_err(input_err)?;
    let pipe_diameter_m = o.pipe_diameter_m.unwrap_or(case.pipe.diameter_m);
    let d = o
        .sphere_diameter_m
        .unwrap_or(case.particles.sphere_diameter_m);
    let bin_m = o.bin_m.unwrap_or(d);
    let params = wave_params(d);
    let RunField {
        field,
        grain_tops,
        note,
    } = run_field(
        run,
        &case,
        pipe_diameter_m,
        bin_m,
        params.grain_top_spheres,
        o.quiet,
    )?;
    let from_s = o.from_s.or(Some(
        case.time.settle_s
            + if case.fluid.enabled {
                case.fluid.ramp_s
            } else {
                0.0
            },
    ));
    let field = window(&field, from_s, o.to_s, run)?;
    let summary = analyse_waves(&field, &params);
    let (t0, t1) = (
        field.times_s.first().copied().unwrap_or(f64::NAN),
        field.times_s.last().copied().unwrap_or(f64::NAN),
    );
    let (times, heights): (Vec<f64>, Vec<f64>) = grain_tops
        .into_iter()
        .filter(|&(t, _)| t >= t0 && t <= t1)
        .unzip();
    let grain_top = top_celerities(&times, &heights, params.smooth_s, params.min_swing_m);
    Ok(RunWaves {
        case,
        field,
        summary,
        params,
        grain_top,
        pipe_diameter_m,
        note,
    })
}

/// Incipient-fluidization velocity U_if of the run's bed (Table 1), when the paper has it.
fn u_if_m_s(case: &Case) -> Option<f64> {
    fluidbed_sim::paper::table1_row(case.particles.shape.name(), case.particles.count)
        .map(|r| r.u_if_m_s)
}

/// waves.toml text.
fn summary_toml(
    input: &Path,
    field: &PhiField,
    s: &WaveSummary,
    p: &WaveParams,
    d_pipe: f64,
    case: Option<&Case>,
    grain_top: Option<&Celerities>,
) -> String {
    let mut t = String::from(
        "# fluidbed waves: bed structure as Table 3 of Cúñez, Lima & Franklin (2021)\n",
    );
    let _ = writeln!(t, "input = {:?}", input.display().to_string());
    let _ = writeln!(t, "frames = {}", field.frames());
    let _ = writeln!(
        t,
        "from_s = {}",
        field.times_s.first().copied().unwrap_or(0.0)
    );
    let _ = writeln!(t, "to_s = {}", field.times_s.last().copied().unwrap_or(0.0));
    let _ = writeln!(t, "bin_m = {}", field.bin_m);
    let _ = writeln!(t, "pipe_diameter_m = {d_pipe}");
    let _ = writeln!(t, "sphere_diameter_m = {}", p.sphere_diameter_m);
    let _ = writeln!(t, "H_m = {}", s.mean_height_m);
    let _ = writeln!(t, "H_over_D = {}", s.mean_height_m / d_pipe);
    let opt = |t: &mut String, key: &str, v: Option<f64>, why: &str| match v {
        Some(x) => {
            let _ = writeln!(t, "{key} = {x}");
        }
        None => {
            let _ = writeln!(t, "# {key}: not measured ({why})");
        }
    };
    let c = &s.celerities;
    opt(
        &mut t,
        "c_up_m_s",
        c.c_up_m_s,
        "no full rising leg of the top",
    );
    opt(
        &mut t,
        "c_down_m_s",
        c.c_down_m_s,
        "no full falling leg of the top",
    );
    opt(
        &mut t,
        "top_swing_m",
        c.swing_m,
        "no full rising leg of the top",
    );
    let _ = writeln!(t, "rises = {}\nfalls = {}", c.rises, c.falls);
    if let Some(g) = grain_top {
        let _ = writeln!(
            t,
            "# the grains' top: mean centre height of the {} highest spheres",
            p.grain_top_spheres
        );
        opt(
            &mut t,
            "grain_top_c_up_m_s",
            g.c_up_m_s,
            "no full rising leg",
        );
        opt(
            &mut t,
            "grain_top_c_down_m_s",
            g.c_down_m_s,
            "no full falling leg",
        );
        opt(&mut t, "grain_top_swing_m", g.swing_m, "no full rising leg");
    }
    opt(&mut t, "lambda_m", s.lambda_m, "no plugs");
    opt(
        &mut t,
        "lambda_over_D",
        s.lambda_m.map(|l| l / d_pipe),
        "no plugs",
    );
    opt(
        &mut t,
        "plug_spacing_m",
        s.plug_spacing_m,
        "fewer than two plugs in any frame",
    );
    opt(
        &mut t,
        "plug_phi",
        s.plug_phi,
        "φ inside the bed too uniform for plugs",
    );
    opt(
        &mut t,
        "gap_phi",
        s.gap_phi,
        "φ inside the bed too uniform for plugs",
    );
    let _ = writeln!(t, "plugs = {}", s.plugs.len());
    opt(
        &mut t,
        "top_frequency_hz",
        s.top_frequency_hz,
        "record too short or flat top",
    );
    if let Some(case) = case {
        let u = case.fluid.superficial_velocity_m_s;
        if case.fluid.enabled {
            let _ = writeln!(t, "U_m_s = {u}");
        }
        match u_if_m_s(case) {
            Some(uif) => {
                let _ = writeln!(t, "U_if_m_s = {uif}");
                if case.fluid.enabled {
                    let _ = writeln!(t, "U_over_U_if = {}", u / uif);
                }
                let per_uif = |t: &mut String, prefix: &str, c: &Celerities| {
                    let up = c.c_up_m_s.map(|v| v / uif);
                    opt(t, &format!("{prefix}c_up_over_U_if"), up, "no c_up");
                    let down = c.c_down_m_s.map(|v| v / uif);
                    opt(t, &format!("{prefix}c_down_over_U_if"), down, "no c_down");
                };
                per_uif(&mut t, "", c);
                if let Some(g) = grain_top {
                    per_uif(&mut t, "grain_top_", g);
                }
            }
            None => {
                let _ = writeln!(t, "# U_if: not in Table 1 for this bed");
            }
        }
    }
    t
}

pub fn run(a: &WavesArgs) -> CliResult {
    check_positive("--bin-mm", a.bin_mm)?;
    check_positive("--pipe-diameter-mm", a.pipe_diameter_mm)?;
    check_positive("--sphere-diameter-mm", a.sphere_diameter_mm)?;
    let mm = |v: Option<f64>| v.map(|x| 1e-3 * x);
    let (field, summary, params, d_pipe, case, grain_top, note) = if a.input.is_dir() {
        let o = RunWaveOptions {
            bin_m: mm(a.bin_mm),
            from_s: a.from,
            to_s: a.to,
            pipe_diameter_m: mm(a.pipe_diameter_mm),
            sphere_diameter_m: mm(a.sphere_diameter_mm),
            quiet: a.quiet,
        };
        let r = waves_of_run(&a.input, &o)?;
        (
            r.field,
            r.summary,
            r.params,
            r.pipe_diameter_m,
            Some(r.case),
            Some(r.grain_top),
            r.note,
        )
    } else if a.input.is_file() {
        let field = PhiField::read_csv(&a.input).map_err(input_err)?;
        let note = a
            .bin_mm
            .map(|_| "--bin-mm ignored: a phi.csv keeps its own bins".to_string());
        let field = window(&field, a.from, a.to, &a.input)?;
        let d = mm(a.sphere_diameter_mm).unwrap_or(4.8e-3);
        let params = wave_params(d);
        let summary = analyse_waves(&field, &params);
        let d_pipe = mm(a.pipe_diameter_mm).unwrap_or(25.4e-3);
        (field, summary, params, d_pipe, None, None, note)
    } else {
        return Err(CliError::Input(format!(
            "{}: not found: expected a run directory or a phi.csv",
            a.input.display()
        )));
    };
    if let Some(n) = &note {
        eprintln!("note: {}: {n}", a.input.display());
    }
    prepare_out_dir(&a.out, a.force)?;
    let failed = |e: std::io::Error| CliError::Failed(format!("{}: {e}", a.out.display()));
    field.write_csv(&a.out.join("phi.csv")).map_err(failed)?;
    let mut h = String::from("time_s,bed_height_m\n");
    for (t, z) in summary.times_s.iter().zip(&summary.height_m) {
        let _ = writeln!(h, "{t},{z}");
    }
    write_atomic(&a.out.join("height.csv"), h.as_bytes()).map_err(failed)?;
    let mut pc = String::from("time_s,z_lo_m,z_hi_m,length_m\n");
    for p in &summary.plugs {
        let _ = writeln!(
            pc,
            "{},{},{},{}",
            p.time_s,
            p.z_lo_m,
            p.z_hi_m,
            p.length_m()
        );
    }
    write_atomic(&a.out.join("plugs.csv"), pc.as_bytes()).map_err(failed)?;
    let toml = summary_toml(
        &a.input,
        &field,
        &summary,
        &params,
        d_pipe,
        case.as_ref(),
        grain_top.as_ref(),
    );
    write_atomic(&a.out.join("waves.toml"), toml.as_bytes()).map_err(failed)?;
    let png = a.out.join("phi.png");
    let tmp = a.out.join(".phi.png.part.png");
    let title = match &case {
        Some(c) => format!("solids fraction φ and bed height — {}", c.name),
        None => "solids fraction φ and bed height".to_string(),
    };
    phi_diagram(&tmp, &field, &summary.height_m, d_pipe, &title).map_err(CliError::Failed)?;
    std::fs::rename(&tmp, &png).map_err(failed)?;
    let show = |v: Option<f64>, k: f64, unit: &str| {
        v.map_or("–".to_string(), |x| format!("{:.3}{unit}", x * k))
    };
    println!(
        "{}: {} frames {}–{} s; H = {:.1} mm ({:.2} D), c_up = {}, c_down = {}, top swing {}, λ = {} ({} plugs), top at {}; phi.csv height.csv plugs.csv waves.toml phi.png",
        a.out.display(),
        field.frames(),
        field.times_s.first().copied().unwrap_or(0.0),
        field.times_s.last().copied().unwrap_or(0.0),
        1e3 * summary.mean_height_m,
        summary.mean_height_m / d_pipe,
        show(summary.celerities.c_up_m_s, 1.0, " m/s"),
        show(summary.celerities.c_down_m_s, 1.0, " m/s"),
        show(summary.celerities.swing_m, 1.0 / d_pipe, " D"),
        show(summary.lambda_m, 1.0 / d_pipe, " D"),
        summary.plugs.len(),
        show(summary.top_frequency_hz, 1.0, " Hz"),
    );
    if let Some(g) = &grain_top {
        println!(
            "  the grains' top ({} highest spheres): c_up = {}, c_down = {}, swing {}",
            params.grain_top_spheres,
            show(g.c_up_m_s, 1.0, " m/s"),
            show(g.c_down_m_s, 1.0, " m/s"),
            show(g.swing_m, 1.0 / d_pipe, " D"),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use fluidbed_tracking::phi_field::PhiField;
    use fluidbed_tracking::spheres::{Snapshot, SphereRecord};
    use nalgebra::Vector3;

    #[test]
    fn bed_height_agrees_with_the_simulators() {
        // A loose random column of 4.8 mm spheres in the paper's pipe: the tracking bed height
        // on bins of d/8 (the simulator's) agrees with sim::bed::measure_bed within d/10, and
        // on bins of d (the waves default) within d/2.
        let (d_pipe, r) = (0.0254, 0.0024);
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pos = Vec::new();
        for i in 0..300 {
            let (a, rr) = (2.0 * std::f64::consts::PI * rnd(), 0.0103 * rnd().sqrt());
            let z = r + 0.12 * (i as f64 / 300.0) + 0.004 * rnd();
            pos.push(Vector3::new(rr * a.cos(), rr * a.sin(), z));
        }
        let radius = vec![r; pos.len()];
        let area = 0.25 * std::f64::consts::PI * d_pipe * d_pipe;
        let sim = fluidbed_sim::bed::measure_bed(&pos, &radius, area, 0.55).height_m;
        let snap = Snapshot {
            frame: 0,
            time_s: 0.0,
            spheres: pos
                .iter()
                .enumerate()
                .map(|(i, p)| SphereRecord {
                    element: i as u64,
                    sphere: 0,
                    position: [p.x, p.y, p.z],
                    radius: r,
                    velocity: [0.0; 3],
                })
                .collect(),
        };
        for (bin, tol) in [(2.0 * r / 8.0, 0.1), (2.0 * r, 0.5)] {
            let f = PhiField::from_spheres([&snap], d_pipe, 0.55, bin);
            let h = f.bed_heights_m(2.0 * r)[0];
            assert!(
                (h - sim).abs() < tol * 2.0 * r,
                "bin {bin}: {h} vs sim {sim}"
            );
        }
    }
}
