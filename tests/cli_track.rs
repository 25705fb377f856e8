//! `fluidbed track` end to end: a synthetic movie in each container, and bad input.

#[path = "../tracking/tests/support/mod.rs"]
mod support;

use fluidbed_tracking::camera::Polarity;
use std::path::Path;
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

fn scene(
    frames: usize,
) -> (
    support::Scene,
    Vec<ndarray::Array2<f32>>,
    Vec<support::Truth>,
) {
    let mut spec = support::SceneSpec::high_speed(Polarity::Bright);
    spec.frames = frames;
    let scene = support::Scene::new(spec);
    let (f, t) = scene.render_all();
    (scene, f, t)
}

fn check_tracks(csv_path: &Path, scene: &support::Scene, truth: &[support::Truth]) {
    let text = std::fs::read_to_string(csv_path).unwrap();
    assert!(text.starts_with("frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass\n"));
    let rows = fluidbed_tracking::tracks::read_csv(csv_path).unwrap();
    assert!(rows
        .windows(2)
        .all(|w| (w[0].frame, w[0].particle) < (w[1].frame, w[1].particle)));
    let s = support::score(
        truth,
        &support::obs_of_rows(&rows),
        &scene.camera,
        0.3 * scene.diameter_px(),
        0.5,
    );
    println!("{s}");
    assert!(
        s.recall > 0.97 && s.precision > 0.99 && s.rms_px < 0.35,
        "{s}"
    );
}

#[test]
fn tracks_a_directory_of_png_frames_with_preview() {
    let (scene, frames, truth) = scene(10);
    let dir = tempfile::tempdir().unwrap();
    let movie = dir.path().join("frames");
    support::write_png_frames(&movie, &frames);
    let out = dir.path().join("tracks.csv");
    let png = dir.path().join("preview.png");
    let o = fluidbed(&[
        "track",
        movie.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--camera",
        "high-speed",
        "--polarity",
        "auto",
        "--preview",
        "5",
        "--preview-out",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("tracked 10 frames"), "{}", stderr(&o));
    check_tracks(&out, &scene, &truth);
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (2496, 216));
    // No temporary files left beside the outputs.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

#[cfg(feature = "video")]
#[test]
fn tracks_a_video_with_scale_flags_and_frame_range() {
    let (scene, frames, truth) = scene(14);
    let dir = tempfile::tempdir().unwrap();
    let movie = dir.path().join("movie.avi");
    support::write_mjpeg_avi(&movie, &frames, 200);
    let out = dir.path().join("tracks.csv");
    let px = format!("{}", scene.camera.px_per_mm);
    let o = fluidbed(&[
        "track",
        movie.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--px-per-mm",
        &px,
        "--fps",
        "200",
        "--frames",
        "2..12",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "quiet: {}", stderr(&o));
    let rows = fluidbed_tracking::tracks::read_csv(&out).unwrap();
    assert!(rows.iter().all(|r| (2..12).contains(&r.frame)));
    assert!((rows[0].time_s - rows[0].frame as f64 / 200.0).abs() < 1e-9);
    let truth: Vec<_> = truth
        .into_iter()
        .filter(|t| (2..12).contains(&t.frame))
        .collect();
    check_tracks(&out, &scene, &truth);
}

#[test]
fn a_corrupt_frame_is_skipped_with_a_warning() {
    let (_, frames, _) = scene(9);
    let dir = tempfile::tempdir().unwrap();
    support::write_png_frames(dir.path(), &frames);
    std::fs::write(dir.path().join("frame_00004.png"), b"\x89PNG truncated").unwrap();
    let out = dir.path().join("t.csv");
    let o = fluidbed(&[
        "track",
        dir.path().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--camera",
        "high-speed",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("warning:") && err.contains("frame_00004.png") && err.contains("skipped"),
        "{err}"
    );
    let rows = fluidbed_tracking::tracks::read_csv(&out).unwrap();
    assert!(rows.iter().any(|r| r.frame == 3) && rows.iter().any(|r| r.frame == 5));
    assert!(rows.iter().all(|r| r.frame != 4));
}

fn expect_input_error(args: &[&str], needle: &str) {
    let o = fluidbed(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.starts_with("error: ") && err.contains(needle),
        "{args:?}: {err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "one-line error: {err}");
}

#[test]
fn bad_input_exits_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let out = d("t.csv");
    let cam = ["--camera", "high-speed"];
    // Missing input.
    expect_input_error(
        &["track", &d("missing.avi"), "--out", &out, cam[0], cam[1]],
        "missing.avi",
    );
    // Empty directory.
    std::fs::create_dir(d("empty")).unwrap();
    expect_input_error(
        &["track", &d("empty"), "--out", &out, cam[0], cam[1]],
        "no frames",
    );
    // Frames of mixed size.
    std::fs::create_dir(d("mixed")).unwrap();
    let blank = |w: usize| ndarray::Array2::<f32>::zeros((216, w));
    support::write_png_frames(Path::new(&d("mixed")), &[blank(2496), blank(2496)]);
    image::save_buffer(
        Path::new(&d("mixed")).join("frame_00002.png"),
        &vec![0u8; 2400 * 216],
        2400,
        216,
        image::ExtendedColorType::L8,
    )
    .unwrap();
    expect_input_error(
        &["track", &d("mixed"), "--out", &out, cam[0], cam[1]],
        "mixed size",
    );
    // Output into a directory that does not exist.
    expect_input_error(
        &[
            "track",
            &d("empty"),
            "--out",
            &d("no/such/dir/t.csv"),
            cam[0],
            cam[1],
        ],
        "does not exist",
    );
    // No scale at all.
    support::write_png_frames(Path::new(&d("ok")), &[blank(2496), blank(2496)]);
    expect_input_error(&["track", &d("ok"), "--out", &out], "--px-per-mm");
    // Frame size that contradicts the camera.
    expect_input_error(
        &["track", &d("ok"), "--out", &out, "--camera", "conventional"],
        "1910×116",
    );
    // A bad camera file names the field.
    std::fs::write(d("camera.toml"), "px_per_mm = -3\n").unwrap();
    expect_input_error(
        &[
            "track",
            &d("ok"),
            "--out",
            &out,
            "--camera",
            &d("camera.toml"),
        ],
        "px_per_mm",
    );
    // Options out of range: a velocity kernel of no width, a share of the disc above 1.
    for (flag, value) in [("--velocity-width", "0"), ("--min-visible", "1.5")] {
        expect_input_error(
            &[
                "track",
                &d("ok"),
                "--out",
                &out,
                cam[0],
                cam[1],
                flag,
                value,
            ],
            flag,
        );
    }
    // Nothing was written by any of these.
    assert!(!Path::new(&out).exists());
}

#[cfg(feature = "video")]
#[test]
fn unreadable_or_truncated_video_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let out = d("t.csv");
    let cam = ["--camera", "high-speed"];
    // Not a video.
    std::fs::write(d("junk.mp4"), vec![0x42u8; 4096]).unwrap();
    expect_input_error(
        &["track", &d("junk.mp4"), "--out", &out, cam[0], cam[1]],
        "junk.mp4",
    );
    // Truncated video.
    let (_, frames, _) = scene(30);
    support::write_mjpeg_avi(Path::new(&d("full.avi")), &frames, 200);
    let bytes = std::fs::read(d("full.avi")).unwrap();
    std::fs::write(d("cut.avi"), &bytes[..bytes.len() / 2]).unwrap();
    expect_input_error(
        &[
            "track",
            &d("cut.avi"),
            "--out",
            &out,
            cam[0],
            cam[1],
            "--quiet",
        ],
        "cut.avi",
    );
    // Frame size that contradicts the camera.
    expect_input_error(
        &[
            "track",
            &d("full.avi"),
            "--out",
            &out,
            "--camera",
            "conventional",
        ],
        "1910×116",
    );
    assert!(!Path::new(&out).exists());
}

#[test]
fn help_states_units_and_defaults() {
    let o = fluidbed(&["track", "--help"]);
    assert!(o.status.success());
    let h = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "px/mm",
        "Hz",
        "(mm)",
        "A..B",
        "bright",
        "default",
        "tracks.csv",
        "--preview-out",
    ] {
        assert!(h.contains(needle), "help lacks {needle}:\n{h}");
    }
}
