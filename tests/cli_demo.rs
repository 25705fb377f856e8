//! `fluidbed demo` runs the whole chain (shortened here) and makes every artefact it lists.

mod common;

use std::process::Command;

#[test]
fn demo_makes_every_artefact() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let o = Command::new(env!("CARGO_BIN_EXE_fluidbed"))
        .args([
            "demo",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "time.end_s=0.4",
            "--set",
            "time.settle_s=0.2",
            "--set",
            "fluid.ramp_s=0.1",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "case.toml",
        "run/elements.csv",
        "run/spheres.csv",
        "run/bed.csv",
        "movie/movie.avi",
        "movie/truth.csv",
        "tracks.csv",
        "analysis_tracked/theta.png",
        "analysis_direct/theta.csv",
        "compare.png",
        "compare.csv",
        "montage.png",
        "trajectories.png",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // The report shows the figures, and references only files that exist.
    let refs = common::report_references(&out.join("report.html"));
    for f in ["montage.png", "trajectories.png", "compare.png"] {
        assert!(refs.iter().any(|r| r == f), "{refs:?}");
    }
    // The fluid ran: bed.csv carries a pressure drop.
    let bed = std::fs::read_to_string(out.join("run/bed.csv")).unwrap();
    let last = bed.lines().last().unwrap();
    let dp: f64 = last.split(',').nth(3).unwrap().parse().unwrap();
    assert!(dp.is_finite() && dp > 0.0, "{last}");
}
