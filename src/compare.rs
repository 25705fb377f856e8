//! `fluidbed compare A B --out FIG.png`: two θ analyses (experiment and simulation, or two
//! simulations) on identical axes and colour scale, their time-averaged profiles and the
//! difference, and a table of summary numbers (also written as FIG.csv).

use crate::error::{CliError, CliResult};
use clap::Args;
use fluidbed_tracking::diagram::{draw, register_fonts, DiagramScale};
use fluidbed_tracking::report::{Report, Table, REPORT_FILE};
use fluidbed_tracking::theta::{
    frame_interval, mean_db_profile, read_theta_csv, theta_db, ThetaRow,
};
use plotters::prelude::*;
use std::fmt::Write;
use std::path::PathBuf;

/// report.html beside the figure: the figure and the table.
fn write_report(a: &CompareArgs, labels: &[String; 2], table: &str) -> Result<PathBuf, CliError> {
    let name = |p: &std::path::Path| {
        p.file_name()
            .map_or(String::new(), |f| f.to_string_lossy().to_string())
    };
    let command = format!(
        "fluidbed compare {} {} --out {} --labels {},{} --tube-diameter-mm {}",
        a.a.display(),
        a.b.display(),
        a.out.display(),
        labels[0],
        labels[1],
        a.tube_diameter_mm
    );
    let mut r = Report::new(
        &format!("θ comparison: {} and {}", labels[0], labels[1]),
        &command,
        env!("CARGO_PKG_VERSION"),
    );
    r.section("10 log θ diagrams on one scale")
        .paragraph(&format!(
            "First: {} ({}). Second: {} ({}). Time from each record's start; axial position in tube diameters from the inlet.",
            labels[0],
            a.a.display(),
            labels[1],
            a.b.display()
        ))
        .figure(&name(&a.out), "both diagrams, time-averaged profiles and their difference");
    let t = Table::from_csv("time-averaged 10 log θ (dB)", table).map_err(CliError::Failed)?;
    r.section("Numbers").table(t);
    let page = match a.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(REPORT_FILE),
        _ => PathBuf::from(REPORT_FILE),
    };
    r.write(&page).map_err(CliError::Failed)?;
    Ok(page)
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// First analysis directory (from `fluidbed theta`).
    pub a: PathBuf,
    /// Second analysis directory.
    pub b: PathBuf,
    /// Figure to write (PNG); a table of the numbers goes beside it as .csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Panel labels, comma separated [default: the directory names].
    #[arg(long, value_delimiter = ',')]
    pub labels: Vec<String>,
    /// Tube diameter D (mm) for the axial axis.
    #[arg(long, default_value_t = 25.4)]
    pub tube_diameter_mm: f64,
}

fn load(dir: &std::path::Path) -> Result<Vec<ThetaRow>, CliError> {
    let rows = read_theta_csv(&dir.join("theta.csv")).map_err(CliError::Input)?;
    if rows.is_empty() {
        return Err(CliError::Input(format!(
            "{}: theta.csv has no rows",
            dir.display()
        )));
    }
    Ok(rows)
}

fn frame_dt(rows: &[ThetaRow]) -> f64 {
    frame_interval(rows.iter().map(|r| r.time_s))
}

pub fn run(a: &CompareArgs) -> CliResult {
    let (ra, rb) = (load(&a.a)?, load(&a.b)?);
    let name = |p: &PathBuf| {
        p.file_name()
            .map_or("?".into(), |f| f.to_string_lossy().to_string())
    };
    let labels = match a.labels.as_slice() {
        [x, y] => [x.clone(), y.clone()],
        [] => [name(&a.a), name(&a.b)],
        _ => {
            return Err(CliError::Input(
                "--labels: expected two labels, e.g. --labels exp,num".into(),
            ))
        }
    };
    let d = a.tube_diameter_mm;
    let (dta, dtb) = (frame_dt(&ra), frame_dt(&rb));
    let (Some(sa), Some(sb)) = (
        DiagramScale::covering(&ra, d, dta),
        DiagramScale::covering(&rb, d, dtb),
    ) else {
        return Err(CliError::Input("no θ rows to compare".into()));
    };
    // One scale for both: the union of the ranges, time measured from each record's start.
    let shift = |r: &[ThetaRow], t0: f64| -> Vec<ThetaRow> {
        r.iter()
            .map(|x| ThetaRow {
                time_s: x.time_s - t0,
                ..*x
            })
            .collect()
    };
    let (ra0, rb0) = (shift(&ra, sa.t0_s), shift(&rb, sb.t0_s));
    let scale = DiagramScale {
        t0_s: 0.0,
        t1_s: (sa.t1_s - sa.t0_s).max(sb.t1_s - sb.t0_s),
        z0_d: sa.z0_d.min(sb.z0_d),
        z1_d: sa.z1_d.max(sb.z1_d),
        db_lo: sa.db_lo.min(sb.db_lo),
        db_hi: sa.db_hi.max(sb.db_hi),
    };
    let (pa, pb) = (mean_db_profile(&ra), mean_db_profile(&rb));
    register_fonts();
    let tmp = a.out.with_extension("part.png");
    {
        let root = BitMapBackend::new(&tmp, (1000, 1100)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| CliError::Failed(format!("{}: {x}", a.out.display()));
        root.fill(&WHITE).map_err(e)?;
        let parts = root.split_evenly((3, 1));
        draw(
            &parts[0],
            &ra0,
            d,
            dta,
            &scale,
            &format!("{} — 10 log θ", labels[0]),
        )
        .map_err(CliError::Failed)?;
        draw(
            &parts[1],
            &rb0,
            d,
            dtb,
            &scale,
            &format!("{} — 10 log θ", labels[1]),
        )
        .map_err(CliError::Failed)?;
        let lo = pa.iter().chain(&pb).map(|p| p.3).fold(f64::MAX, f64::min);
        let hi = pa.iter().chain(&pb).map(|p| p.3).fold(f64::MIN, f64::max);
        let diff: Vec<(f64, f64)> = pa
            .iter()
            .filter_map(|x| {
                pb.iter()
                    .find(|y| y.0 == x.0)
                    .map(|y| (0.5 * (x.1 + x.2) / d, y.3 - x.3))
            })
            .collect();
        let dlo = diff.iter().map(|p| p.1).fold(0.0, f64::min);
        let dhi = diff.iter().map(|p| p.1).fold(0.0, f64::max);
        let (ylo, yhi) = (lo.min(dlo) - 2.0, hi.max(dhi) + 2.0);
        let mut chart = ChartBuilder::on(&parts[2])
            .caption(
                "time-averaged 10 log θ per bin and the difference (dB)",
                ("sans-serif", 18),
            )
            .margin(10)
            .margin_right(120)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(scale.z0_d..scale.z1_d, ylo..yhi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("axial position (D from the inlet)")
            .y_desc("dB")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        let series = [
            (
                &labels[0],
                pa.iter()
                    .map(|p| (0.5 * (p.1 + p.2) / d, p.3))
                    .collect::<Vec<_>>(),
                BLUE,
            ),
            (
                &labels[1],
                pb.iter()
                    .map(|p| (0.5 * (p.1 + p.2) / d, p.3))
                    .collect::<Vec<_>>(),
                RED,
            ),
            (&"difference (2nd − 1st)".to_string(), diff.clone(), BLACK),
        ];
        for (label, pts, color) in series {
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(e)?;
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    std::fs::rename(&tmp, &a.out)
        .map_err(|e| CliError::Failed(format!("{}: {e}", a.out.display())))?;
    let mean =
        |r: &[ThetaRow]| r.iter().map(|x| theta_db(x.theta_m2_s2)).sum::<f64>() / r.len() as f64;
    let mut table = String::from("quantity,");
    let _ = writeln!(table, "{},{},difference", labels[0], labels[1]);
    let (ma, mb) = (mean(&ra), mean(&rb));
    let _ = writeln!(table, "mean_10logtheta_db,{ma},{mb},{}", mb - ma);
    for (x, y) in pa
        .iter()
        .filter_map(|x| pb.iter().find(|y| y.0 == x.0).map(|y| (x, y)))
    {
        let _ = writeln!(
            table,
            "bin{}_{:.0}_{:.0}mm_db,{},{},{}",
            x.0,
            x.1,
            x.2,
            x.3,
            y.3,
            y.3 - x.3
        );
    }
    let csv = a.out.with_extension("csv");
    fluidbed_sim::output::atomic::write_atomic(&csv, table.as_bytes())
        .map_err(|e| CliError::Failed(format!("{}: {e}", csv.display())))?;
    println!(
        "{:<28} {:>12} {:>12} {:>10}",
        "quantity", labels[0], labels[1], "diff"
    );
    for l in table.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        let f = |s: &str| {
            s.parse::<f64>()
                .map_or(s.to_string(), |v| format!("{v:.2}"))
        };
        println!(
            "{:<28} {:>12} {:>12} {:>10}",
            c[0],
            f(c[1]),
            f(c[2]),
            f(c[3])
        );
    }
    let page = write_report(a, &labels, &table)?;
    println!(
        "wrote {}, {} and {}",
        a.out.display(),
        csv.display(),
        page.display()
    );
    Ok(())
}
