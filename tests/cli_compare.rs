//! `fluidbed compare`: two analyses on one scale; the table holds their difference.

mod common;

use std::fmt::Write;
use std::process::Command;

fn fluidbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
}

/// An analysis of beads fluctuating by ±a around the mean (θ = a²) in 3 bins.
fn analysis(dir: &std::path::Path, a: f64) -> std::path::PathBuf {
    let mut csv =
        String::from("frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass\n");
    for f in 0..20 {
        for b in 0..3 {
            for (k, s) in [1.0, -1.0].iter().enumerate() {
                let _ = writeln!(
                    csv,
                    "{f},{},{},0,0,{},0,{},{},1",
                    f as f64 * 0.005,
                    b * 2 + k,
                    (b as f64 + 0.5) * 50.8,
                    s * a,
                    s * a
                );
            }
        }
    }
    let tracks = dir.join(format!("tracks{a}.csv"));
    std::fs::write(&tracks, csv).unwrap();
    let out = dir.join(format!("an{a}"));
    let st = fluidbed()
        .args([
            "theta",
            tracks.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    out
}

#[test]
fn compare_draws_both_and_tabulates_the_difference() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (analysis(tmp.path(), 0.01), analysis(tmp.path(), 0.02));
    let fig = tmp.path().join("cmp.png");
    let o = fluidbed()
        .args([
            "compare",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            fig.to_str().unwrap(),
            "--labels",
            "exp,num",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&fig).unwrap();
    assert_eq!((img.width(), img.height()), (1000, 1100));
    // report.html beside the figure: the figure, the table, the command.
    let page = tmp.path().join("report.html");
    assert_eq!(
        common::report_references(&page),
        vec!["cmp.png".to_string()]
    );
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<td>mean_10logtheta_db</td>") && html.contains("fluidbed compare"));
    // θ ratio 4 → 10 log 4 = 6.02 dB everywhere (tolerance 1e-6 dB).
    let table = std::fs::read_to_string(tmp.path().join("cmp.csv")).unwrap();
    let mean = table
        .lines()
        .find(|l| l.starts_with("mean_10logtheta_db"))
        .unwrap();
    let diff: f64 = mean.rsplit(',').next().unwrap().parse().unwrap();
    assert!((diff - 10.0 * 4f64.log10()).abs() < 1e-6, "{mean}");
    // A directory without theta.csv is bad input.
    let o = fluidbed()
        .args([
            "compare",
            a.to_str().unwrap(),
            tmp.path().to_str().unwrap(),
            "--out",
            fig.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The report loads in headless Chromium (scripts/report-screenshot.sh) — where Chromium is
/// installed; elsewhere the test only checks the page's references.
#[test]
fn compare_report_loads_in_headless_chromium() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (analysis(tmp.path(), 0.01), analysis(tmp.path(), 0.03));
    let fig = tmp.path().join("cmp.png");
    let o = fluidbed()
        .args([
            "compare",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            fig.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = tmp.path().join("report.html");
    common::report_references(&page);
    let has_chromium = Command::new("chromium")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_chromium {
        eprintln!("chromium not installed: screenshot check skipped");
        return;
    }
    let shot = tmp.path().join("shot.png");
    let o = Command::new("bash")
        .args([
            concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/report-screenshot.sh"),
            page.to_str().unwrap(),
            shot.to_str().unwrap(),
            "1000",
            "1400",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (1000, 1400));
    // The figure shows: the page is not blank white.
    let coloured = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(coloured > 50_000, "{coloured}");
}
