//! `fluidbed theta`: θ of a prescribed fluctuation field, and bad tables → exit 2.

use std::fmt::Write;
use std::path::Path;
use std::process::{Command, Output};

fn fluidbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
}

/// `fluidbed theta INPUT --out OUT EXTRA…`.
fn theta(input: &Path, out: &Path, extra: &[&str]) -> Output {
    fluidbed()
        .arg("theta")
        .arg(input)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn theta_of_a_prescribed_field_and_its_files() {
    // 3 bins of 2 D; in bin b four beads move at the bin's mean (0.05, 0) m/s plus ±a_b in u
    // and ±a_b in v (zero sample mean): θ = ½(a² + a²) = a² exactly (tolerance 1e-9).
    let tmp = tempfile::tempdir().unwrap();
    let mut csv =
        String::from("frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass\n");
    let mut id = 0;
    for f in 0..40 {
        for b in 0..3 {
            let a = 0.01 * (b + 1) as f64;
            for (k, s) in [1.0, -1.0, 1.0, -1.0].iter().enumerate() {
                let axial = (b as f64 + 0.2 + 0.2 * k as f64) * 50.8;
                let _ = writeln!(
                    csv,
                    "{f},{},{id},0,0,{axial},{},{},{},1",
                    f as f64 * 0.005,
                    if k < 2 { 11.0 } else { -11.0 },
                    0.05 + s * a,
                    -s * a
                );
                id += 1;
            }
        }
    }
    let tracks = tmp.path().join("tracks.csv");
    std::fs::write(&tracks, csv).unwrap();
    let out = tmp.path().join("an");
    let st = theta(&tracks, &out, &[]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in [
        "theta.csv",
        "theta.png",
        "vrms.csv",
        "jams.csv",
        "summary.toml",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let text = std::fs::read_to_string(out.join("theta.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("frame,time_s,bin,axial_lo_mm,axial_hi_mm,n,theta_m2_s2")
    );
    let mut rows = 0;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        let b: usize = c[2].parse().unwrap();
        let th: f64 = c[6].parse().unwrap();
        let a = 0.01 * (b + 1) as f64;
        assert!((th / (a * a) - 1.0).abs() < 1e-9, "{l}");
        rows += 1;
    }
    assert_eq!(rows, 40 * 3);
    // Wall band: beads at |transverse| = 11 mm are within 2 mm of the 12.7 mm wall.
    let st = theta(&tracks, &tmp.path().join("band"), &["--wall-band-mm", "1"]);
    assert_eq!(st.status.code(), Some(2), "band of 1 mm keeps nobody");
}

#[test]
fn bad_tracks_exit_2_naming_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let head = "frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass\n";
    let cases = [
        (
            "frame,time_s,particle\n0,0,0\n".to_string(),
            "line 1: missing column `x`",
        ),
        (
            format!("{head}0,0,0,1,2,3,4,fast,0,1\n"),
            "line 2, column `u_m_s`",
        ),
        (
            format!("{head}2,0,0,1,2,3,4,0,0,1\n1,0,0,1,2,3,4,0,0,1\n"),
            "line 3, column `frame`",
        ),
    ];
    for (i, (text, words)) in cases.iter().enumerate() {
        let p = tmp.path().join(format!("bad{i}.csv"));
        std::fs::write(&p, text).unwrap();
        let out = theta(&p, &tmp.path().join(format!("o{i}")), &[]);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(words) && err.contains(&format!("bad{i}.csv")),
            "{err}"
        );
        assert!(
            !tmp.path().join(format!("o{i}")).exists(),
            "nothing written"
        );
    }
}

#[test]
fn theta_straight_from_a_simulation_run() {
    // A dry run of a few falling trios: the direct analysis reads RUN/spheres.csv and writes
    // the same files; θ of wall spheres is finite and ≥ 0.
    let tmp = tempfile::tempdir().unwrap();
    let case = tmp.path().join("c.toml");
    std::fs::write(&case, "[pipe]\nlength_m = 0.06\n[fluid]\nenabled = false\n[particles]\nshape = \"trio\"\ncount = 12\n[time]\nend_s = 0.08\noutput_interval_s = 0.005\n").unwrap();
    let run = tmp.path().join("run");
    let st = fluidbed()
        .args([
            "simulate",
            case.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
            "--quiet",
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let out = tmp.path().join("an");
    let o = theta(&run, &out, &["--bin-mm", "20"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("theta.csv")).unwrap();
    assert!(text.lines().count() > 5, "{text}");
    for l in text.lines().skip(1) {
        let th: f64 = l.rsplit(',').next().unwrap().parse().unwrap();
        assert!(th.is_finite() && th >= 0.0);
    }
    // A thicker wall layer (--wall-gap-d 1: surfaces within a diameter of the wall) holds
    // more spheres: theta.csv's sample counts `n` sum to more; a negative gap is refused.
    let samples = |gap: &str| {
        let out = tmp.path().join(format!("an{gap}"));
        let o = theta(&run, &out, &["--bin-mm", "20", "--wall-gap-d", gap]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(out.join("theta.csv")).unwrap();
        let n_col = text
            .lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == "n")
            .unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').nth(n_col).unwrap().parse::<usize>().unwrap())
            .sum::<usize>()
    };
    let (touching, within_d) = (samples("0.1"), samples("1"));
    assert!(within_d > touching, "{within_d} vs {touching} samples");
    let o = theta(&run, &tmp.path().join("bad"), &["--wall-gap-d=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--wall-gap-d"));
    // A run still writing: its spheres.csv.part, cut inside the last line, is read up to the
    // frame before the one being written, with a note; those frames give the same θ rows.
    let full = std::fs::read_to_string(run.join("spheres.csv")).unwrap();
    std::fs::remove_file(run.join("spheres.csv")).unwrap();
    std::fs::write(run.join("spheres.csv.part"), &full[..full.len() - 7]).unwrap();
    let part_out = tmp.path().join("part");
    let o = theta(&run, &part_out, &["--bin-mm", "20"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("still writing"), "{err}");
    let rows = |dir: &Path| {
        let text = std::fs::read_to_string(dir.join("theta.csv")).unwrap();
        text.lines().skip(1).map(str::to_string).collect::<Vec<_>>()
    };
    let (whole, cut) = (rows(&out), rows(&part_out));
    assert!(
        !cut.is_empty() && cut.len() <= whole.len(),
        "{} of {}",
        cut.len(),
        whole.len()
    );
    assert_eq!(cut[..], whole[..cut.len()]);
}
