//! `fluidbed montage`, `trajectories` and `movie` end to end on a small synthetic run: layout
//! size, strips equal to the frame regions they came from, one path per element, movies that
//! read back with the expected frame count and fps, bad input → exit 2.

mod common;

use common::{fluidbed, stderr};
use fluidbed_tracking::frames;
use std::path::{Path, PathBuf};
use std::process::Output;

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// RUN/spheres.csv: 8 duos rising at 0.1 m/s and drifting across, outputs every 20 ms for
/// 0.2 s.
fn write_run(root: &Path) -> PathBuf {
    let run = root.join("run");
    std::fs::create_dir_all(&run).unwrap();
    let mut text =
        String::from("frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s\n");
    for f in 0..=10 {
        let t = f as f64 * 0.02;
        for e in 0..8 {
            let x = -0.006 + 0.0015 * e as f64 + 0.01 * t;
            for k in 0..2 {
                let z = 0.02 + 0.025 * e as f64 + 0.0048 * k as f64 + 0.1 * t;
                text += &format!("{f},{t},{e},{k},{x},-0.002,{z},0.0024,0.01,0,0.1\n");
            }
        }
    }
    std::fs::write(run.join("spheres.csv"), text).unwrap();
    run
}

/// A rendered PNG-frame movie of the run: 0.2 s at 200 Hz = 41 frames.
fn render(root: &Path, run: &Path) -> PathBuf {
    let movie = root.join("movie");
    let o = fluidbed(&[
        "render",
        s(run),
        "--out",
        s(&movie),
        "--format",
        "png",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    movie
}

#[test]
fn montage_layout_and_strips_are_the_frame_regions() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let movie = render(dir.path(), &run);
    let fig = dir.path().join("montage.png");
    // Native scale: a strip is 2496 px tall.
    let o = fluidbed(&[
        "montage",
        s(&movie),
        s(&run),
        "--out",
        s(&fig),
        "--every",
        "0.05",
        "--span",
        "0.2",
        "--strip-height-px",
        "2496",
        "--look",
        "projection",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("2 panel(s) × 4 strips"),
        "{}",
        stdout(&o)
    );
    let img = image::open(&fig).unwrap().to_rgb8();
    // The high-speed camera: 6.895 px/mm, tube axis at row 107.5, D = 25.4 mm → rows 20–195.
    let (px_per_mm, axis): (f64, f64) = (2496.0 / 362.0, 107.5);
    let half = 0.5 * 25.4 * px_per_mm;
    let (r0, r1) = ((axis - half).ceil() as u32, (axis + half).floor() as u32);
    let strip_w = r1 - r0 + 1;
    assert_eq!(strip_w, 176);
    let (left, right, label, axis_band, gap) = (64, 14, 30, 44, 2);
    assert_eq!(
        (img.width(), img.height()),
        (
            left + 4 * strip_w + 3 * gap + right,
            2 * (label + 2496 + axis_band)
        )
    );
    for k in 0..4u32 {
        // Strip k at 0.05·k s: frame 10·k of the 200 Hz movie.
        let frame = image::open(movie.join(format!("frames/{:06}.png", 10 * k)))
            .unwrap()
            .to_luma8();
        let x0 = left + k * (strip_w + gap);
        for r in (0..2496u32).step_by(7) {
            for j in 0..strip_w {
                // Inlet (column 0) at the bottom; −x (row r1) on the left.
                let want = frame.get_pixel(2495 - r, r1 - j).0[0];
                let got = img.get_pixel(x0 + j, label + r).0;
                assert_eq!(got, [want; 3], "strip {k}, row {r}, column {j}");
            }
        }
    }
    // The second panel (the projection) has beads: bright pixels in its first strip.
    let y0 = label + 2496 + axis_band + label;
    let bright = (0..2496)
        .flat_map(|r| (0..strip_w).map(move |j| (r, j)))
        .filter(|&(r, j)| img.get_pixel(left + j, y0 + r).0[0] > 100)
        .count();
    assert!(bright > 1000, "{bright}");
}

#[test]
fn montage_refuses_a_long_span_and_inputs_without_frames() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let fig = dir.path().join("m.png");
    let o = fluidbed(&["montage", s(&run), "--out", s(&fig), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--span 14 s") && stderr(&o).contains("longer than"),
        "{}",
        stderr(&o)
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("camera.toml"), "").unwrap();
    let o = fluidbed(&["montage", s(&empty), "--out", s(&fig), "--span", "0.1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let only_elements = dir.path().join("run2");
    std::fs::create_dir_all(&only_elements).unwrap();
    std::fs::write(only_elements.join("elements.csv"), "frame\n").unwrap();
    let o = fluidbed(&["montage", s(&only_elements), "--out", s(&fig)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no frames"), "{}", stderr(&o));
    assert!(!fig.exists());
}

#[test]
fn trajectories_draw_one_path_per_element_and_check_ids_and_span() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let fig = dir.path().join("t.png");
    let o = fluidbed(&["trajectories", s(&run), "--out", s(&fig), "--ids", "1,3,6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("3 paths (ids 1, 3, 6)"),
        "{}",
        stdout(&o)
    );
    assert!(image::open(&fig).is_ok());
    let o = fluidbed(&[
        "trajectories",
        s(&run),
        "--out",
        s(&fig),
        "--elements",
        "4",
        "--view",
        "time",
        "--span",
        "0.1",
    ]);
    assert!(stdout(&o).contains("4 paths"), "{}", stderr(&o));
    let o = fluidbed(&["trajectories", s(&run), "--out", s(&fig), "--ids", "2,99"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown element id(s) 99"),
        "{}",
        stderr(&o)
    );
    let o = fluidbed(&["trajectories", s(&run), "--out", s(&fig), "--span", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("longer than the input"),
        "{}",
        stderr(&o)
    );
    // Tracks: truth.csv carries the tracks.csv columns.
    let movie = render(dir.path(), &run);
    let o = fluidbed(&[
        "trajectories",
        s(&movie.join("truth.csv")),
        "--out",
        s(&fig),
        "--elements",
        "5",
    ]);
    assert!(stdout(&o).contains("5 paths"), "{}", stderr(&o));
}

#[cfg(feature = "video")]
#[test]
fn movies_read_back_with_the_frame_count_and_fps() {
    let dir = tempfile::tempdir().unwrap();
    let run = write_run(dir.path());
    let movie = render(dir.path(), &run);
    for name in ["replay.avi", "replay.mp4"] {
        let out = dir.path().join(name);
        let o = fluidbed(&[
            "movie",
            s(&movie),
            "--out",
            s(&out),
            "--overlay",
            s(&movie.join("truth.csv")),
            "--quiet",
        ]);
        if name.ends_with("mp4") && o.status.code() == Some(2) {
            // No MP4 encoder on this system: refused as bad input, with the way out.
            assert!(stderr(&o).contains(".avi"), "{}", stderr(&o));
            continue;
        }
        assert!(o.status.success(), "{}", stderr(&o));
        let dec = frames::open(&out).unwrap();
        assert_eq!(dec.size(), (2496, 216));
        assert_eq!(dec.frame_count(), Some(41), "{name}");
        assert!((dec.fps().unwrap() - 20.0).abs() < 1e-6, "{:?}", dec.fps());
    }
    // A run filmed on the fly, at 0.5× from 0.1 s: 21 frames at 100 fps.
    let out = dir.path().join("run.avi");
    let o = fluidbed(&[
        "movie",
        s(&run),
        "--out",
        s(&out),
        "--speed",
        "0.5",
        "--from",
        "0.1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dec = frames::open(&out).unwrap();
    assert_eq!(dec.frame_count(), Some(21));
    assert!((dec.fps().unwrap() - 100.0).abs() < 1e-6);
    // Bad input: an unknown container, a window past the end.
    let o = fluidbed(&["movie", s(&movie), "--out", s(&dir.path().join("x.gif"))]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = fluidbed(&["movie", s(&movie), "--out", s(&out), "--to", "5"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
