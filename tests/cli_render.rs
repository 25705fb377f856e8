//! `fluidbed render` end to end on a synthetic run written by the test.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fluidbed(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
        .args(args)
        .output()
        .expect("run fluidbed")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// RUN/spheres.csv: 6 duos rising at 0.1 m/s, outputs every 10 ms for 30 ms.
fn write_run(root: &Path) -> PathBuf {
    let run = root.join("run");
    std::fs::create_dir_all(&run).unwrap();
    let mut s = String::from("frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s\n");
    for f in 0..4 {
        let t = f as f64 * 0.01;
        for e in 0..6 {
            for k in 0..2 {
                let z = 0.03 + 0.03 * e as f64 + 0.0048 * k as f64 + 0.1 * t;
                s += &format!("{f},{t},{e},{k},0.002,-0.001,{z},0.0024,0,0,0.1\n");
            }
        }
    }
    std::fs::write(run.join("spheres.csv"), s).unwrap();
    run
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn renders_frames_camera_and_truth() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let out = dir.path().join("movie");
    let o = fluidbed(&[
        "render",
        s(&run),
        "--out",
        s(&out),
        "--format",
        "png",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 30 ms at 200 Hz: 7 frames.
    let frames: Vec<_> = std::fs::read_dir(out.join("frames")).unwrap().collect();
    assert_eq!(frames.len(), 7);
    assert!(out.join("frames/000006.png").is_file());
    assert!(out.join("camera.toml").is_file());
    let truth = std::fs::read_to_string(out.join("truth.csv")).unwrap();
    let mut lines = truth.lines();
    assert_eq!(
        lines.next(),
        Some("frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass,visible_fraction")
    );
    assert_eq!(lines.count(), 7 * 12);
    // No temporary directory is left beside the result.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".fluidbed"))
        .collect();
    assert!(left.is_empty());

    // A non-empty --out is refused without --force, replaced with it.
    let o = fluidbed(&[
        "render",
        s(&run),
        "--out",
        s(&out),
        "--format",
        "png",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    let o = fluidbed(&[
        "render",
        s(&run),
        "--out",
        s(&out),
        "--format",
        "tiff",
        "--from",
        "0.01",
        "--to",
        "0.02",
        "--camera",
        "conventional",
        "--force",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // From 10 to 20 ms at 60 Hz: the next frame (26.7 ms) is past --to, so one frame.
    let frames: Vec<_> = std::fs::read_dir(out.join("frames")).unwrap().collect();
    assert_eq!(frames.len(), 1);
    assert!(out.join("frames/000000.tiff").is_file());
}

#[cfg(feature = "video")]
#[test]
fn renders_an_avi_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let out = dir.path().join("movie");
    let o = fluidbed(&["render", s(&run), "--out", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("movie.avi").metadata().unwrap().len() > 1000);
    assert!(!out.join("frames").exists());
}

#[test]
fn bad_input_exits_2_with_a_one_line_message() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let out = dir.path().join("m");
    let check = |args: &[&str], needles: &[&str]| {
        let o = fluidbed(args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
        for n in needles {
            assert!(e.contains(n), "{args:?}: `{n}` not in {e}");
        }
    };
    // Missing run.
    let missing = dir.path().join("nope");
    check(
        &["render", s(&missing), "--out", s(&out)],
        &["nope", "no such run"],
    );
    // Garbled spheres.csv: names the file, the line and the column.
    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(
        bad.join("spheres.csv"),
        "frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s\n0,0,0,0,0,0,0.1,0.0024,0,0,0\n0,0,0,1,0,zero,0.1,0.0024,0,0,0\n",
    )
    .unwrap();
    check(
        &["render", s(&bad), "--out", s(&out)],
        &["spheres.csv", "line 3", "`y_m`", "`zero`"],
    );
    // Missing column.
    std::fs::write(bad.join("spheres.csv"), "frame,time_s,element\n").unwrap();
    check(
        &["render", s(&bad), "--out", s(&out)],
        &["line 1", "missing column `sphere`"],
    );
    // Bad camera file: names the file and the field.
    let cam = dir.path().join("cam.toml");
    std::fs::write(&cam, "fps = -5.0\n").unwrap();
    check(
        &["render", s(&run), "--out", s(&out), "--camera", s(&cam)],
        &["cam.toml", "fps"],
    );
    std::fs::write(&cam, "fps = 200.0\nwidht_px = 5\n").unwrap();
    check(
        &["render", s(&run), "--out", s(&out), "--camera", s(&cam)],
        &["cam.toml", "line 2", "widht_px"],
    );
    check(
        &["render", s(&run), "--out", s(&out), "--camera", "fancy"],
        &["high-speed", "conventional"],
    );
    // from > to, and a window outside the run.
    check(
        &[
            "render",
            s(&run),
            "--out",
            s(&out),
            "--from",
            "0.02",
            "--to",
            "0.01",
        ],
        &["--from", "--to"],
    );
    check(
        &["render", s(&run), "--out", s(&out), "--to", "9"],
        &["--to", "outside"],
    );
    assert!(!out.exists(), "nothing is written on bad input");
}

#[test]
fn help_states_units_and_defaults() {
    let o = fluidbed(&["render", "--help"]);
    assert!(o.status.success());
    let h = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "high-speed",
        "conventional",
        "(s)",
        "px",
        "mm",
        "default",
        "avi",
        "truth.csv",
    ] {
        assert!(h.contains(needle), "`{needle}` not in --help");
    }
}
