//! Filming a synthetic run: frame count, size and fps of the movie read back; truth
//! velocities equal the run's at output times and follow the interpolation between them.

use fluidbed_tracking::camera::Camera;
use fluidbed_tracking::movie_writer::MovieFormat;
use fluidbed_tracking::render::movie::{render_movie, MovieRequest, MovieRunError};
use fluidbed_tracking::render::RenderSettings;
use fluidbed_tracking::truth;
use std::fmt::Write as _;
use std::path::Path;

/// Sphere `i`'s trajectory: a cubic in time (m), and its velocity (m/s).
fn motion(i: usize, t: f64) -> ([f64; 3], [f64; 3]) {
    let k = i as f64;
    let p0 = [
        0.006 * (k * 1.3).sin(),
        0.006 * (k * 1.3).cos(),
        0.02 + 0.025 * k,
    ];
    let a = [0.05 * (k * 0.7).cos(), 0.02, 0.1 + 0.01 * k];
    let b = [0.4, -0.3, 1.5 - 0.2 * k];
    let c = [-3.0, 2.0, 10.0 * (k * 0.5).sin()];
    let mut p = [0.0; 3];
    let mut v = [0.0; 3];
    for d in 0..3 {
        p[d] = p0[d] + a[d] * t + b[d] * t * t + c[d] * t * t * t;
        v[d] = a[d] + 2.0 * b[d] * t + 3.0 * c[d] * t * t;
    }
    (p, v)
}

const SPHERES: usize = 12;
const OUTPUT_DT: f64 = 0.01;
const OUTPUTS: usize = 5;

/// Writes a run's spheres.csv: 12 spheres (6 duos' worth of ids) every 10 ms for 40 ms.
fn write_run(dir: &Path) -> std::path::PathBuf {
    let mut s = String::from("frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s\n");
    for f in 0..OUTPUTS {
        let t = f as f64 * OUTPUT_DT;
        for i in 0..SPHERES {
            let (p, v) = motion(i, t);
            writeln!(
                s,
                "{f},{t},{},{},{:e},{:e},{:e},0.0024,{:e},{:e},{:e}",
                i / 2,
                i % 2,
                p[0],
                p[1],
                p[2],
                v[0],
                v[1],
                v[2]
            )
            .unwrap();
        }
    }
    let path = dir.join("spheres.csv");
    std::fs::write(&path, s).unwrap();
    path
}

fn film(spheres: &Path, out: &Path, format: MovieFormat, seed: u64) -> Result<u64, MovieRunError> {
    std::fs::create_dir_all(out).unwrap();
    let cam = Camera::high_speed();
    let mut settings = RenderSettings::for_camera(&cam);
    settings.sensor.seed = seed;
    let req = MovieRequest {
        spheres_csv: spheres,
        camera: &cam,
        settings,
        from_s: None,
        to_s: None,
        format,
    };
    render_movie(&req, out, &mut |_, _| {}).map(|s| s.frames)
}

#[test]
fn truth_velocities_equal_the_runs() {
    // Tolerance: 1e-12 m/s at output times (the run's own velocities), 1e-9 m/s and m
    // between them (cubic Hermite reproduces the cubic trajectories exactly).
    let dir = tempfile::tempdir().unwrap();
    let spheres = write_run(dir.path());
    let out = dir.path().join("movie");
    let frames = film(&spheres, &out, MovieFormat::Png, 0).unwrap();
    // 40 ms at 200 Hz: frames at 0, 5, …, 40 ms.
    assert_eq!(frames, 9);
    let rows = truth::read(&out.join("truth.csv")).unwrap();
    let cam = Camera::from_file(&out.join("camera.toml")).unwrap();
    assert_eq!(cam, Camera::high_speed());
    assert_eq!(rows.len(), 9 * SPHERES, "all spheres are in the picture");
    let mut last = (0, 0);
    for r in &rows {
        assert!((r.frame, r.particle) > last || r.frame == 0 && r.particle == 0);
        last = (r.frame, r.particle);
        let i = (r.particle / 16 * 2 + r.particle % 16) as usize;
        let (p, v) = motion(i, r.time_s);
        let at_output = r.frame % 2 == 0;
        let tol = if at_output { 1e-12 } else { 1e-9 };
        assert!((r.time_s - r.frame as f64 / 200.0).abs() < 1e-12);
        assert!((r.u_m_s - v[2]).abs() < tol, "{r:?} vs {v:?}");
        assert!((r.v_m_s - v[0]).abs() < tol, "{r:?} vs {v:?}");
        assert!(
            (r.axial_mm - 1e3 * p[2]).abs() < 1e3 * tol.max(1e-12),
            "{r:?}"
        );
        assert!(
            (r.transverse_mm - 1e3 * p[0]).abs() < 1e3 * tol.max(1e-12),
            "{r:?}"
        );
        let (x, y) = cam.project(p).unwrap();
        assert!((r.x - x).abs() < 1e-6 && (r.y - y).abs() < 1e-6);
        assert!(r.visible_fraction > 0.0 && r.visible_fraction <= 1.0);
    }
    // The PNG frames read back.
    for f in 0..9 {
        let img = image::open(out.join(format!("frames/{f:06}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (2496, 216));
    }
    assert!(!out.join("frames/000009.png").exists());
}

#[test]
fn noise_is_fixed_by_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let spheres = write_run(dir.path());
    let read = |name: &str| std::fs::read(dir.path().join(name).join("frames/000003.png")).unwrap();
    film(&spheres, &dir.path().join("a"), MovieFormat::Png, 7).unwrap();
    film(&spheres, &dir.path().join("b"), MovieFormat::Png, 7).unwrap();
    film(&spheres, &dir.path().join("c"), MovieFormat::Png, 8).unwrap();
    assert_eq!(read("a"), read("b"));
    assert_ne!(read("a"), read("c"));
}

#[test]
fn window_outside_the_run_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let spheres = write_run(dir.path());
    let cam = Camera::high_speed();
    for (from, to) in [
        (Some(0.03), Some(0.02)),
        (Some(-1.0), None),
        (None, Some(0.5)),
    ] {
        let req = MovieRequest {
            spheres_csv: &spheres,
            camera: &cam,
            settings: RenderSettings::for_camera(&cam),
            from_s: from,
            to_s: to,
            format: MovieFormat::Png,
        };
        let out = dir.path().join("w");
        std::fs::create_dir_all(&out).unwrap();
        match render_movie(&req, &out, &mut |_, _| {}) {
            Err(MovieRunError::Input(m)) => assert!(m.contains("spheres.csv"), "{m}"),
            other => panic!("{from:?}..{to:?}: {other:?}"),
        }
    }
}

#[cfg(feature = "video")]
#[test]
fn avi_reads_back_with_the_stated_frames_size_and_fps() {
    // Exact frame count, size and fps; decoded frames within 2 grey levels (mean absolute
    // difference) of the PNG frames of the same render (MJPG, FFmpeg's default quality).
    use opencv::prelude::*;
    use opencv::videoio::{
        VideoCapture, CAP_ANY, CAP_PROP_FPS, CAP_PROP_FRAME_COUNT, CAP_PROP_FRAME_HEIGHT,
        CAP_PROP_FRAME_WIDTH,
    };
    let dir = tempfile::tempdir().unwrap();
    let spheres = write_run(dir.path());
    let out = dir.path().join("avi");
    assert_eq!(film(&spheres, &out, MovieFormat::Avi, 0).unwrap(), 9);
    film(&spheres, &dir.path().join("png"), MovieFormat::Png, 0).unwrap();
    let mut cap =
        VideoCapture::from_file(out.join("movie.avi").to_str().unwrap(), CAP_ANY).unwrap();
    assert!(cap.is_opened().unwrap());
    assert_eq!(cap.get(CAP_PROP_FRAME_COUNT).unwrap(), 9.0);
    assert_eq!(cap.get(CAP_PROP_FRAME_WIDTH).unwrap(), 2496.0);
    assert_eq!(cap.get(CAP_PROP_FRAME_HEIGHT).unwrap(), 216.0);
    assert!((cap.get(CAP_PROP_FPS).unwrap() - 200.0).abs() < 1e-6);
    let mut frame = opencv::core::Mat::default();
    let mut n = 0;
    while cap.read(&mut frame).unwrap() && !frame.empty() {
        let png = image::open(dir.path().join(format!("png/frames/{n:06}.png")))
            .unwrap()
            .to_luma8();
        let (mut diff, mut count) = (0.0, 0.0);
        for r in (0..216).step_by(3) {
            for c in (0..2496).step_by(3) {
                let px: f64 = match frame.channels() {
                    1 => f64::from(*frame.at_2d::<u8>(r, c).unwrap()),
                    _ => f64::from(frame.at_2d::<opencv::core::Vec3b>(r, c).unwrap()[1]),
                };
                diff += (px - f64::from(png.get_pixel(c as u32, r as u32)[0])).abs();
                count += 1.0;
            }
        }
        println!("frame {n}: mean |Δ| = {:.3}", diff / count);
        assert!(diff / count < 2.0, "frame {n}: mean |Δ| = {}", diff / count);
        n += 1;
    }
    assert_eq!(n, 9);
}
