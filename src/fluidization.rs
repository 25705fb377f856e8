//! `fluidbed fluidization RUN --out DIR`: the fluidization curve of a slow-ramp run — Δp and
//! bed height against U, U_if (by height, the paper's, and by pressure), the plateau against
//! the bed's buoyant weight, and the Richardson–Zaki exponent n. The analysis is
//! `fluidbed_tracking::fluidization`.

use crate::bed_csv::read_bed_csv;
use crate::error::{CliError, CliResult};
use crate::outdir::prepare_out_dir;
use clap::Args;
use fluidbed_sim::case_file::load_case;
use fluidbed_sim::output::atomic::write_atomic;
use fluidbed_tracking::fluidization::{
    draw_fluidization, fluidization_curve, FluidizationCurve, FluidizationParams, RampSample,
};
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct FluidizationArgs {
    /// A run directory of `fluidbed simulate` whose inlet ramps slowly past fluidization, e.g.
    /// `--set fluid.superficial_velocity_m_s=0.22 --set fluid.ramp_s=28 --set time.end_s=29`
    /// (reads bed.csv — or bed.csv.part of a run still writing — and case.toml).
    pub run: PathBuf,
    /// Output directory: fluidization.csv, fluidization.toml, fluidization.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Velocity bin (m/s).
    #[arg(long, default_value_t = 0.004)]
    pub bin_m_s: f64,
    /// Rise of the bed over its starting height that marks the onset (fraction).
    #[arg(long, default_value_t = 0.02)]
    pub onset: f64,
    /// Overwrite a non-empty --out directory.
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: &FluidizationArgs) -> CliResult {
    if !(a.bin_m_s.is_finite() && a.bin_m_s > 0.0) {
        return Err(CliError::Input(format!(
            "--bin-m-s: expected a positive velocity in m/s, got {}",
            a.bin_m_s
        )));
    }
    if !(a.onset.is_finite() && a.onset > 0.0 && a.onset < 1.0) {
        return Err(CliError::Input(format!(
            "--onset: expected a fraction in (0, 1), got {}",
            a.onset
        )));
    }
    let case =
        load_case(&a.run.join("case.toml"), &[]).map_err(|e| CliError::Input(e.to_string()))?;
    if !case.fluid.enabled {
        return Err(CliError::Input(format!(
            "{}: a dry run (fluid.enabled = false) has no fluidization curve",
            a.run.join("case.toml").display()
        )));
    }
    let (t0, t1) = (case.time.settle_s, case.time.settle_s + case.fluid.ramp_s);
    // The ramp only: U rises with t, so each sample is one point of the curve.
    let samples: Vec<RampSample> = read_bed_csv(&a.run)?
        .into_iter()
        .filter(|r| r.time_s > t0 && r.time_s <= t1 && r.pressure_drop_pa.is_finite())
        .map(|r| RampSample {
            velocity_m_s: case.inlet_velocity_m_s(r.time_s),
            bed_height_m: r.bed_height_m,
            pressure_drop_pa: r.pressure_drop_pa,
            walls_pa: r.walls_force_z_n.map(|f| f / case.pipe_area()),
        })
        .collect();
    let params = FluidizationParams {
        bin_m_s: a.bin_m_s,
        onset_rise: a.onset,
        solid_volume_m3: case.solid_volume(),
        area_m2: case.pipe_area(),
        ..FluidizationParams::default()
    };
    let curve = fluidization_curve(&samples, &params).map_err(|e| {
        CliError::Input(format!(
            "{}: ramp {t0}–{t1} s: {e}",
            a.run.join("bed.csv").display()
        ))
    })?;
    let weight_pa = case.buoyant_weight_pa();
    let paper_u_if =
        fluidbed_sim::paper::table1_row(case.particles.shape.name(), case.particles.count)
            .filter(|_| (case.particles.density - 2760.0).abs() < 1.0)
            .map(|r| r.u_if_m_s);
    prepare_out_dir(&a.out, a.force)?;
    let fail = |e: String| CliError::Failed(e);
    write_atomic(
        &a.out.join("fluidization.csv"),
        csv_text(&curve, weight_pa).as_bytes(),
    )
    .map_err(|e| fail(e.to_string()))?;
    let summary = summary_toml(&curve, weight_pa, paper_u_if, &params);
    write_atomic(&a.out.join("fluidization.toml"), summary.as_bytes())
        .map_err(|e| fail(e.to_string()))?;
    draw_fluidization(
        &curve,
        weight_pa,
        paper_u_if,
        &a.out.join("fluidization.png"),
    )
    .map_err(fail)?;
    print!("{summary}");
    println!(
        "wrote {}/fluidization.csv, fluidization.toml, fluidization.png",
        a.out.display()
    );
    Ok(())
}

fn csv_text(c: &FluidizationCurve, weight_pa: f64) -> String {
    let mut t = String::from(
        "u_m_s,bed_height_m,pressure_drop_pa,pressure_over_buoyant_weight,walls_pa,solids_fraction,samples\n",
    );
    for q in &c.points {
        let _ = writeln!(
            t,
            "{},{},{},{},{},{},{}",
            q.velocity_m_s,
            q.bed_height_m,
            q.pressure_drop_pa,
            q.pressure_drop_pa / weight_pa,
            if q.walls_pa.is_finite() {
                q.walls_pa.to_string()
            } else {
                String::new()
            },
            q.solids_fraction,
            q.samples
        );
    }
    t
}

fn summary_toml(
    c: &FluidizationCurve,
    weight_pa: f64,
    paper_u_if: Option<f64>,
    p: &FluidizationParams,
) -> String {
    let mut t = String::from("# fluidbed fluidization: the curve of a velocity ramp\n");
    let opt = |v: Option<f64>| v.map_or("nan".to_string(), |x| format!("{x:.5}"));
    let _ = writeln!(t, "bins = {}", c.points.len());
    let _ = writeln!(t, "bin_m_s = {}", p.bin_m_s);
    let _ = writeln!(t, "start_height_m = {:.5}", c.start_height_m);
    let _ = writeln!(
        t,
        "# U_if: where the Richardson-Zaki line meets the starting height (the paper's, from images)"
    );
    let _ = writeln!(t, "u_if_height_m_s = {}", opt(c.u_if_height_m_s));
    let _ = writeln!(
        t,
        "# the bed first stood {} % above its start at",
        100.0 * p.onset_rise
    );
    let _ = writeln!(t, "onset_m_s = {}", opt(c.onset_m_s));
    let _ = writeln!(
        t,
        "# U_if: where the fixed-bed branch aU + bU² meets the plateau"
    );
    let _ = writeln!(t, "u_if_pressure_m_s = {}", opt(c.u_if_pressure_m_s));
    if let Some(u) = paper_u_if {
        let _ = writeln!(t, "paper_u_if_m_s = {u}");
        let rel = |v: Option<f64>| v.map_or("nan".to_string(), |x| format!("{:.4}", x / u - 1.0));
        let _ = writeln!(t, "u_if_height_vs_paper = {}", rel(c.u_if_height_m_s));
        let _ = writeln!(t, "u_if_pressure_vs_paper = {}", rel(c.u_if_pressure_m_s));
    }
    let _ = writeln!(t, "plateau_pa = {:.2}", c.plateau_pa);
    let _ = writeln!(t, "buoyant_weight_pa = {weight_pa:.2}");
    let _ = writeln!(
        t,
        "plateau_over_buoyant_weight = {:.4}",
        c.plateau_pa / weight_pa
    );
    if c.plateau_with_walls_pa.is_finite() {
        let _ = writeln!(
            t,
            "# Δp plus the walls' axial force per area (bed.csv's wall and distributor columns)"
        );
        let _ = writeln!(
            t,
            "plateau_with_walls_over_buoyant_weight = {:.4}",
            c.plateau_with_walls_pa / weight_pa
        );
    }
    match c.richardson_zaki {
        Some(rz) => {
            let _ = writeln!(t, "richardson_zaki_n = {:.4}", rz.n);
            let _ = writeln!(t, "richardson_zaki_u_t_m_s = {:.5}", rz.u_t_m_s);
            let _ = writeln!(t, "richardson_zaki_r_squared = {:.4}", rz.r_squared);
            let _ = writeln!(t, "richardson_zaki_points = {}", rz.points);
        }
        None => {
            let _ = writeln!(t, "# no Richardson-Zaki fit: the bed did not expand");
        }
    }
    t
}
